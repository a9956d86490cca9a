# Sourced by scripts/test.sh (and usable on its own: `. scripts/venv.sh`): puts the
# test command's Python environment first on PATH.
#
# An active virtual environment ($VIRTUAL_ENV) is used as it is. Otherwise the
# environment is `.venv` in the checkout (git ignores it), made on first use with
# `python3 -m venv`; the user's own Python is never installed into. Where the
# system Python's venv module comes without pip (Debian's python3 without the
# python3-venv package), the environment is made without pip and pip is
# bootstrapped from its wheel on PyPI.
flexarm_venv() {
    if [ -n "${VIRTUAL_ENV:-}" ]; then
        echo "== Python environment: the active one, $VIRTUAL_ENV"
        return 0
    fi
    local root venv
    root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
    venv="${FLEXARM_VENV:-$root/.venv}"
    if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -m pip --version >/dev/null 2>&1; then
        echo "== Python environment: making $venv (python3 -m venv)"
        rm -rf "$venv"
        if ! python3 -m venv "$venv" >/dev/null 2>&1; then
            echo "   python3 -m venv failed (no ensurepip?): making it without pip and bootstrapping pip from PyPI"
            rm -rf "$venv"
            python3 -m venv --without-pip "$venv"
            "$venv/bin/python" - <<'PY'
import json, pathlib, subprocess, sys, tempfile, urllib.request
import urllib.parse
index = "https://pypi.org/pypi/pip/json"
meta = json.load(urllib.request.urlopen(index, timeout=60))
wheel = next(f for f in meta["urls"] if f["filename"].endswith(".whl"))
path = pathlib.Path(tempfile.mkdtemp()) / wheel["filename"]
# A mirror may give the file's address relative to the index.
url = urllib.parse.urljoin(index, wheel["url"])
path.write_bytes(urllib.request.urlopen(url, timeout=120).read())
# pip runs from its own wheel to install itself.
subprocess.check_call([sys.executable, str(path / "pip"), "install", "--quiet", str(path)])
PY
        fi
    else
        echo "== Python environment: $venv"
    fi
    export VIRTUAL_ENV="$venv"
    export PATH="$venv/bin:$PATH"
    hash -r
}
flexarm_venv
