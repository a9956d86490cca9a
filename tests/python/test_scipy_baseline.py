"""The SciPy baseline (benches/scipy_baseline.py) is an independent model of the
same arm: it must agree with flexarm, model and trajectory, on a short run."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def baseline():
    path = ROOT / "benches" / "scipy_baseline.py"
    spec = importlib.util.spec_from_file_location("scipy_baseline", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["scipy_baseline"] = mod  # dataclasses look the module up by name
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("scenario", ["examples/free-vibration.toml", "benches/paper-free.toml"])
def test_baseline_agrees_with_flexarm(baseline, scenario: str) -> None:
    r = baseline.bench_scenario(ROOT / scenario, repeat=1, duration=0.2, quiet=True)
    mc = r["model_check"]
    assert mc["omega_rel"] < 1e-12 and mc["mass_matrix_rel"] < 1e-12 and mc["stiffness_rel"] < 1e-10, mc
    bad = {k: g for k, g in r["agreement"].items() if not g["ok"]}
    assert not bad, bad
    assert r["samples"] == 101
    # Energy of the undamped, torque-free arm is conserved by the SciPy run too.
    assert r["scipy_energy_rel_drift"] < 1e-6


def test_with_duration_rewrites_only_sim_duration(baseline) -> None:
    text = "[arm]\nduration = 1\n[sim]\nrtol = 1e-8\nduration = 5.0\n[initial]\n"
    out = baseline.with_duration(text, 0.2)
    assert "[arm]\nduration = 1\n" in out and "duration = 0.2" in out and "5.0" not in out
    assert baseline.with_duration("[sim]\nrtol = 1e-8\n", 0.2).endswith("duration = 0.2\n")
    assert baseline.with_duration("name = 'x'\n", 0.2).endswith("[sim]\nduration = 0.2\n")


def test_baseline_runs_the_paper_case_like_flexarm(baseline) -> None:
    """examples/choi1998.toml, first 4 s: approach, the touch at 3.64 s (plastic
    impact, a release and a second touch), pressing contact. The SciPy model, its
    realisable controller and its rigid circle agree with flexarm: trajectory,
    touch time, events, final normal force and tip deflection."""
    r = baseline.bench_scenario(ROOT / "examples" / "choi1998.toml", repeat=1, duration=4.0, quiet=True)
    bad = {k: g for k, g in r["agreement"].items() if not g["ok"]}
    assert not bad, bad
    g, c = r["agreement"], r["contact"]
    assert r["samples"] == 2001
    assert abs(c["flexarm_first_touch_s"] - 3.641) < 1e-3
    assert g["contact_events"]["peak"] >= 2  # touch, release, touch again
    # Tighter than the general bounds (measured 2026-12-12: 1.4e-7 s, 3.0e-8 rad,
    # 5.5e-8 N, 2.1e-10 m): the touch moves by the free-motion position error
    # (3e-8 m) over the radial speed at the touch (~0.1 m/s).
    assert g["first_touch"]["max_diff"] < 1e-5
    assert g["theta"]["max_diff"] < 1e-6
    assert g["final_normal_force"]["max_diff"] < 1e-5 * abs(c["flexarm_final_normal_force_N"])
    assert g["final_tip_deflection"]["max_diff"] < 1e-8
    assert c["scipy_max_contact_radius_error_m"] < 1e-9
