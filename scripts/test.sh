#!/usr/bin/env bash
# The whole test suite: Rust tests (unit, integration, doc examples), then the
# Python module built from source and its pytest suite. Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
# Its own Python environment (.venv in the checkout) unless one is active.
. scripts/venv.sh

echo "== Python test dependencies"
python3 -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
# Optional, not in requirements.txt so that a platform without its wheel still runs
# the suite: Exudyn, the geometrically exact beam of the axial-shortening check.
echo "== Exudyn (optional: tests/python/test_exudyn_axial.py, the axial shortening against a geometrically exact beam)"
python3 -m pip install --quiet --disable-pip-version-check "exudyn>=1.13" \
    || echo "   exudyn could not be installed: tests/python/test_exudyn_axial.py will be skipped"

echo "== Rust tests (workspace, doc examples included; flexarm-cli's default feature live: flexarm run --live and tests/live.rs)"
cargo test --workspace --exclude flexarm-py --features flexarm-cli/live

# The Rust tests that need the rig's measurements are #[ignore]d (reported as
# ignored, not passed, on a checkout without them); with the data they run here.
if [ -n "${FLEXARM_VALIDATION_DIR:-}" ]; then
    echo "== Rig-data tests (FLEXARM_VALIDATION_DIR=$FLEXARM_VALIDATION_DIR)"
    cargo test --test fe_frequencies -- --ignored
else
    echo "== Rig-data tests: skipped (set FLEXARM_VALIDATION_DIR to the Quanser 2DSFL data: docs/validation.md, \"The data\")"
fi

echo "== flexarm-cli builds without the live feature (no Foxglove server, --live refused)"
cargo check -p flexarm-cli --no-default-features

# Type-checked, not built: `cargo check` finds what would not compile in every
# bench target without the optimised build of `cargo bench --no-run` (about 3 min
# of a cold run on 2 cores).
echo "== Benches compile (cargo check --benches, every bench target of the root package)"
cargo check -p flexarm --benches

echo "== Python module (pip install ./crates/flexarm-py)"
python3 -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./crates/flexarm-py

echo "== Python tests (the CLI's logs are read back with the mcap package)"
cargo build -p flexarm-cli
# The binary cargo just built: in $CARGO_TARGET_DIR when it is set.
FLEXARM_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/flexarm" python3 -m pytest tests/python -q

echo "== Type stub matches the module (mypy.stubtest)"
python3 -m mypy.stubtest flexarm --allowlist crates/flexarm-py/stubtest-allowlist.txt
