#!/usr/bin/env bash
# The whole test suite: Rust tests (unit, integration, doc examples), then the
# Python module built from source and its pytest suite. Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each step's header says when it starts (seconds since the start of the command),
# so that a slow run shows which step took the time.
step() { echo "== [$(date -u +%H:%M:%S), ${SECONDS} s] $*"; }
# The Rust tests' cargo invocation: also the one the Python tests' binary comes
# from (below), so that nothing is compiled twice.
RUST_TESTS=(--workspace --exclude flexarm-py --features flexarm-cli/live)
# Its own Python environment (.venv in the checkout) unless one is active.
. scripts/venv.sh

step "Python test dependencies"
python3 -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
# Optional, not in requirements.txt so that a platform without its wheel still runs
# the suite: Exudyn, the geometrically exact beam of the axial-shortening check.
step "Exudyn (optional: tests/python/test_exudyn_axial.py, the axial shortening against a geometrically exact beam)"
python3 -m pip install --quiet --disable-pip-version-check "exudyn>=1.13" \
    || echo "   exudyn could not be installed: tests/python/test_exudyn_axial.py will be skipped"

step "Rust tests (workspace, doc examples included; flexarm-cli's default feature live: flexarm run --live and tests/live.rs)"
cargo test "${RUST_TESTS[@]}"

# The Rust tests that need the rig's measurements are #[ignore]d (reported as
# ignored, not passed, on a checkout without them); with the data they run here.
if [ -n "${FLEXARM_VALIDATION_DIR:-}" ]; then
    step "Rig-data tests (FLEXARM_VALIDATION_DIR=$FLEXARM_VALIDATION_DIR)"
    cargo test --test fe_frequencies -- --ignored
else
    step "Rig-data tests: skipped (set FLEXARM_VALIDATION_DIR to the Quanser 2DSFL data: docs/validation.md, \"The data\")"
fi

step "flexarm-cli builds without the live feature (no Foxglove server, --live refused)"
cargo check -p flexarm-cli --no-default-features

# Type-checked, not built: `cargo check` finds what would not compile in every
# bench target without the optimised build of `cargo bench --no-run` (about 3 min
# of a cold run on 2 cores).
step "Benches compile (cargo check --benches, every bench target of the root package)"
cargo check -p flexarm --benches

step "Python module (pip install ./crates/flexarm-py)"
python3 -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./crates/flexarm-py

step "Python tests (the CLI's logs are read back with the mcap package)"
# The flexarm binary the Rust tests built and ran (crates/flexarm-cli/tests), its
# path from cargo's own account of that build (the same invocation: nothing to
# compile). A `cargo build -p flexarm-cli` here would resolve the dependencies'
# features without the rest of the workspace and rebuild them (1 min 19 s cold).
FLEXARM_BIN="$(cargo test "${RUST_TESTS[@]}" --no-run --message-format=json 2>/dev/null | python3 -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    t = m.get("target", {})
    if m.get("reason") == "compiler-artifact" and t.get("name") == "flexarm" and "bin" in t.get("kind", ()) \
            and not m["profile"]["test"] and m.get("executable"):
        print(m["executable"])
        break
')"
if [ ! -x "$FLEXARM_BIN" ]; then
    echo "the Rust tests' build named no flexarm binary (cargo test ${RUST_TESTS[*]} --no-run --message-format=json)" >&2
    exit 1
fi
echo "   FLEXARM_BIN=$FLEXARM_BIN"
FLEXARM_BIN="$FLEXARM_BIN" python3 -m pytest tests/python -q

step "Type stub matches the module (mypy.stubtest)"
python3 -m mypy.stubtest flexarm --allowlist crates/flexarm-py/stubtest-allowlist.txt
step "done"
