"""Shared scenarios of the Python tests: the paper's arm (Choi, Lee and Thompson
1998, Table 1) written as scenario TOML."""

import functools
import importlib.util
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

import flexarm

# Table 1 of the paper, SI units.
PAPER = {
    "l1": 0.5,
    "m1": 10.0,
    "i1": 1.6,
    "r1": 0.25,
    "l2": 0.5,
    "rho": 2800.0,
    "area": 1.43e-4,
    "area_moment": 4.77e-11,
    "youngs_modulus": 70.0e9,
    "tip_mass": 0.02,
}


def paper_toml(boundary: str = "clamped-mass", modes: int = 2, extra: str = "") -> str:
    """Scenario text of the paper's arm; `extra` is appended (more tables)."""
    p = PAPER
    return f"""
name = "paper-arm"

[arm.link1]
mass = {p["m1"]}
length = {p["l1"]}
inertia = {p["i1"]}
com = {p["r1"]}

[arm.link2]
length = {p["l2"]}
density = {p["rho"]}
area = {p["area"]}
area_moment = {p["area_moment"]}
youngs_modulus = {p["youngs_modulus"]}
tip_mass = {p["tip_mass"]}
modes = {modes}
boundary = "{boundary}"
{extra}
"""


@pytest.fixture
def make_scenario() -> Callable[..., flexarm.Scenario]:
    """`make_scenario(boundary=..., modes=..., extra=...)` -> Scenario."""

    def make(**kwargs: object) -> flexarm.Scenario:
        return flexarm.Scenario.from_toml(paper_toml(**kwargs))  # type: ignore[arg-type]

    return make


@pytest.fixture
def model() -> flexarm.Model:
    """The paper's arm, clamped-mass boundary, 2 modes."""
    return flexarm.Model(flexarm.Scenario.from_toml(paper_toml()))


@pytest.fixture(scope="module")
def dask_client() -> Iterator[Any]:
    """A local Dask cluster of two worker processes bound to 127.0.0.1 (no
    dashboard), one per test module that asks for it, closed after it."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    )
    client = distributed.Client(cluster, timeout=60)
    yield client
    client.close()
    cluster.close()


@functools.cache
def flexarm_bin() -> Path:
    """The flexarm binary under test: `$FLEXARM_BIN` (what scripts/test.sh exports:
    the binary it has just built), else the workspace's debug build, brought up to
    date with `cargo build -p flexarm-cli` first (so that a stale binary is never
    tested; cargo does nothing when it is current)."""
    env = os.environ.get("FLEXARM_BIN")
    if env:
        if not Path(env).is_file():
            pytest.fail(f"FLEXARM_BIN={env} is not a file")
        return Path(env)
    root = Path(__file__).resolve().parents[2]
    if shutil.which("cargo") is None:
        pytest.skip("no FLEXARM_BIN and no cargo to build the flexarm binary (cargo build -p flexarm-cli)")
    done = subprocess.run(["cargo", "build", "-p", "flexarm-cli", "--quiet"], cwd=root, capture_output=True, text=True,
                          timeout=1800)
    if done.returncode != 0:
        pytest.fail(f"cargo build -p flexarm-cli failed:\n{done.stderr}")
    target = Path(os.environ.get("CARGO_TARGET_DIR", root / "target"))
    return target / "debug" / "flexarm"


#: The one-line skip message of a test that needs the rig's measurements.
RIG_DATA = ("needs the Quanser 2 DOF Serial Flexible Link measurements (params_2dsfl.json and the "
            "runs of the MIT-licensed GitHub repository basta/quanser-2-dof-serial-flexible-link): "
            "set FLEXARM_VALIDATION_DIR to their folder (docs/validation.md, 'The data')")


def validation_script(name: str) -> ModuleType:
    """scripts/validation/<name>.py as a module (its directory on sys.path, for
    the scripts' imports of each other)."""
    folder = Path(__file__).resolve().parents[2] / "scripts" / "validation"
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    spec = importlib.util.spec_from_file_location(name, folder / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
