"""Every snippet in README.md and docs/*.md runs as pasted (issue 29, item 3).

- ```python blocks: a page's blocks, in order, are one script (a later block goes on
  from the earlier ones, as the pages read), run with this Python in a fresh
  directory where `examples/` is the repository's, the flexarm binary under test
  first on PATH.
- ```sh and ```bash blocks: the commands that are flexarm's own (`flexarm ...`,
  split at `&&`, `;` and line ends) run in order in such a directory with the
  binary under test; any other command (cargo, pip, git, scripts) is not run here.
- ```toml blocks: a whole scenario (a `[sim]` table with `[arm.link2]` or
  `name =`) is checked with `flexarm check`; a fragment must parse as TOML.

SKIP lists the blocks not run, each with its reason (the rig's data, a network,
minutes of CPU, a synopsis with placeholders); every entry must still name a
block, so that the list cannot go stale.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import flexarm_bin

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: (page, a line of the block that tells it from the page's others): why it is not run.
SKIP = {
    ("docs/comparison.md", "flexarm compare SCENARIO --controllers hamiltonian,none,hamiltonian-literal [-o DIR] [--json] [--force] [-j N]"):
        "a synopsis: SCENARIO and DIR are placeholders",
    ("docs/scenario.md", "flexarm run SCENARIO --torques FILE.csv"): "a synopsis: SCENARIO and FILE are placeholders",
    ("README.md", "flexarm modes examples/choi1998.toml           # beta*l, omega (rad/s), Hz per mode"):
        "the command list: a placeholder (X.toml), a --live run paced at half speed, two six-law comparisons "
        "and a sweep (minutes of CPU); crates/flexarm-cli/tests runs each command",
    ("docs/comparison.md", "python3 scripts/comparison_study.py OUTDIR"):
        "the comparison study: minutes of CPU (tests/python/test_comparison_study.py runs its --quick)",
    ("docs/identify.md", "import numpy as np"): "an identification of the rig's parameters: minutes of CPU",
    ("docs/identify.md", "model = flexarm.Model(sc)"): "goes on from the identification above",
    ("docs/identify.md", "def locked_second_mode(values):"): "goes on from the identification above",
    ("docs/identify.md", 'prof = res.profile("arm.link2.youngs_modulus", n=7)'): "goes on from the identification above",
    ("docs/sweeps.md", "res = flexarm.sweep(sc, s)                         # every core of this machine"):
        "two sweeps of 1000 paper-case runs: minutes of CPU",
    ("docs/gym.md", "from stable_baselines3 import SAC"):
        "trains with Stable-Baselines3 (and PyTorch), not test requirements; and minutes of CPU",
    ("docs/gym.md", "from stable_baselines3 import PPO"):
        "trains with Stable-Baselines3, an optional extra (tests/python/test_gym_sb3.py tests the adapter when it is installed)",
    ("docs/reliability.md", "flexarm export choi1998.mcap.partial --csv part.csv   # also flexarm plot, flexarm.read_log"):
        "needs the partial log of an interrupted run",
    ("docs/network.md", "flexarm serve-controller examples/choi1998.toml --bind 127.0.0.1:5700"):
        "a server that waits for its simulator in another terminal; crates/flexarm-cli/tests/remote.rs runs both ends",
    ("docs/network.md", "flexarm run examples/choi1998.toml --remote-controller 127.0.0.1:5700 -o remote.mcap"):
        "needs the server of the block above, in another terminal; crates/flexarm-cli/tests/remote.rs runs both ends",
}


@dataclass
class Block:
    page: str
    line: int
    lang: str
    text: str

    @property
    def first(self) -> str:
        return self.text.strip().splitlines()[0] if self.text.strip() else ""

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def blocks() -> list[Block]:
    out = []
    for page in PAGES:
        text = page.read_text()
        for m in re.finditer(r"^```(python|sh|bash|toml)\n(.*?)^```", text, flags=re.S | re.M):
            line = text.count("\n", 0, m.start()) + 1
            out.append(Block(str(page.relative_to(ROOT)), line, m.group(1), m.group(2)))
    return out


#: (page, a line of the block): the optional module it needs; the block is skipped,
#: with a message, where the module cannot be imported.
NEEDS = {
    ("docs/fmi.md", "from fmpy.fmi2 import FMU2Slave"): "fmpy",
    ("docs/fmi.md", "from fmpy import simulate_fmu"): "fmpy",
}


def skipped(b: Block) -> str | None:
    lines = {line.strip() for line in b.text.splitlines()}
    for (page, line), module in NEEDS.items():
        if page == b.page and line.strip() in lines and importlib.util.find_spec(module) is None:
            return f"needs the optional {module} (pip install -r tests/python/requirements.txt)"
    return next((why for (page, line), why in SKIP.items() if page == b.page and line.strip() in lines), None)


def workdir(tmp_path: Path) -> Path:
    """A fresh directory where `examples/` and `benches/` (and `docs/` for outputs) resolve
    as from the repository's root, without writing into the checkout."""
    for name in ("examples", "benches"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "docs").mkdir()
    return tmp_path


#: Files a page's snippets read that an earlier command of the docs makes (the
#: README's first command writes choi1998.mcap): made first, with the binary under
#: test, when a page's Python names them.
PREREQUISITES = {
    "choi1998.mcap": ["run", "examples/choi1998.toml", "-o", "choi1998.mcap"],
    # docs/fmi.md's FMPy snippets run the units its first commands write.
    "plant.fmu": ["fmu", "examples/choi1998.toml", "--part", "plant", "-o", "plant.fmu"],
    "controller.fmu": ["fmu", "examples/choi1998.toml", "--part", "controller", "-o", "controller.fmu"],
}


def make_prerequisites(work: Path, text: str) -> None:
    for name, args in PREREQUISITES.items():
        if name in text:
            done = subprocess.run([str(flexarm_bin()), *args], cwd=work, capture_output=True, text=True, timeout=600)
            assert done.returncode == 0, f"flexarm {' '.join(args)}: {done.stderr}"


def env_with_binary() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{flexarm_bin().parent}{os.pathsep}{env.get('PATH', '')}"
    env["FLEXARM_BIN"] = str(flexarm_bin())
    env.setdefault("MPLBACKEND", "Agg")
    return env


def test_every_skip_names_one_block():
    for page, line in [*SKIP, *NEEDS]:
        found = [b.where for b in blocks() if b.page == page and line.strip() in {x.strip() for x in b.text.splitlines()}]
        assert len(found) == 1, f"SKIP entry ({page}, {line!r}) names {len(found)} blocks (update the list): {found}"


def test_the_docs_have_snippets_of_each_kind():
    langs = {b.lang for b in blocks()}
    assert {"python", "sh", "toml"} <= langs, langs


# -- Python ---------------------------------------------------------------------

def python_pages() -> list[str]:
    return sorted({b.page for b in blocks() if b.lang == "python"})


@pytest.mark.parametrize("page", python_pages())
def test_python_snippets_run(page: str, tmp_path: Path) -> None:
    script, spans = [], []
    lineno = 1
    for b in blocks():
        if b.page != page or b.lang != "python":
            continue
        if skipped(b):
            continue
        header = f"# --- {b.where}\n"
        script.append(header + b.text)
        n = (header + b.text).count("\n")
        spans.append((lineno, lineno + n, b.where))
        lineno += n
    if not script:
        pytest.skip(f"{page}: every Python block is in SKIP")
    work = workdir(tmp_path)
    path = work / "snippet.py"
    path.write_text("".join(script))
    make_prerequisites(work, path.read_text())
    done = subprocess.run([sys.executable, str(path)], cwd=work, env=env_with_binary(), capture_output=True,
                          text=True, timeout=600)
    if done.returncode != 0:
        # The block of the failing line: the last `snippet.py", line N` of the traceback.
        lines = [int(x) for x in re.findall(r'snippet\.py", line (\d+)', done.stderr)]
        where = next((w for lo, hi, w in spans if lines and lo <= lines[-1] < hi), page)
        pytest.fail(f"{where}: the snippet fails as pasted:\n{done.stderr[-3000:]}")


# -- Shell ----------------------------------------------------------------------

def flexarm_commands(text: str) -> list[str]:
    """The block's commands that are flexarm's own, comments dropped."""
    joined = text.replace("\\\n", " ")
    out = []
    for line in joined.splitlines():
        line = line.split(" #")[0].strip() if not line.lstrip().startswith("#") else ""
        for cmd in re.split(r"&&|;", line):
            cmd = cmd.strip()
            if cmd.startswith("flexarm "):
                out.append(cmd)
    return out


def shell_blocks() -> list[Block]:
    return [b for b in blocks() if b.lang in ("sh", "bash") and flexarm_commands(b.text)]


@pytest.mark.parametrize("block", shell_blocks(), ids=lambda b: b.where)
def test_flexarm_commands_in_shell_snippets_run(block: Block, tmp_path: Path) -> None:
    if why := skipped(block):
        pytest.skip(f"{block.where}: {why}")
    work = workdir(tmp_path)
    env = env_with_binary()
    for cmd in flexarm_commands(block.text):
        args = shlex.split(cmd)
        args[0] = str(flexarm_bin())
        done = subprocess.run(args, cwd=work, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{block.where}: `{cmd}` exits {done.returncode}:\n{done.stderr[-3000:]}"


# -- TOML -----------------------------------------------------------------------

def toml_blocks() -> list[Block]:
    return [b for b in blocks() if b.lang == "toml"]


def whole_scenario(text: str) -> bool:
    return "[sim]" in text and ("[arm.link2]" in text or re.search(r"^name\s*=", text, flags=re.M) is not None)


@pytest.mark.parametrize("block", toml_blocks(), ids=lambda b: b.where)
def test_toml_snippets_parse(block: Block, tmp_path: Path) -> None:
    if why := skipped(block):
        pytest.skip(f"{block.where}: {why}")
    try:
        tomllib.loads(block.text)
    except tomllib.TOMLDecodeError as e:
        pytest.fail(f"{block.where}: not TOML: {e}")
    if whole_scenario(block.text):
        work = workdir(tmp_path)
        path = work / "snippet.toml"
        path.write_text(block.text)
        done = subprocess.run([str(flexarm_bin()), "check", str(path)], cwd=work, capture_output=True, text=True,
                              timeout=120)
        assert done.returncode == 0, f"{block.where}: flexarm check refuses it:\n{done.stderr}"
