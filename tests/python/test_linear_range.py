"""The model's range of validity in Python's sweep rows: ``deflection_ratio_max``
(the largest tip deflection over link length), its link and
``beyond_linear_range`` (past ``sim.deflection_warn``), checked against the log's
own tip deflection and the threshold (docs/comparison.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import flexarm

PAPER = str(Path(__file__).resolve().parents[2] / "examples" / "choi1998.toml")


def test_sweep_rows_carry_the_ratio_its_link_and_the_flag():
    sc = flexarm.Scenario.load(PAPER).replace({"sim.duration": 1.0})
    names = ["deflection_ratio_max", "deflection_ratio_link", "beyond_linear_range", "tip_deflection_peak_mm"]
    assert set(names[:3]) <= set(flexarm.metric_names())
    rows = flexarm.sweep(sc, flexarm.grid({"controller.kind": ["hamiltonian", "pd"], "sim.deflection_warn": [0.1, 0.5]}), metrics=names)
    assert len(rows) == 4
    for r in rows:
        assert r["ok"], r["error"]
        assert r["deflection_ratio_link"] == 2
        assert isinstance(r["beyond_linear_range"], bool)
        # The logged rows are states the monitor saw: their peak over l2 = 0.5 m
        # is at most the ratio, and close to it.
        logged = r["tip_deflection_peak_mm"] * 1e-3 / 0.5
        assert logged * (1 - 1e-12) <= r["deflection_ratio_max"] < 1.01 * logged
        assert r["beyond_linear_range"] == (r["deflection_ratio_max"] > r["sim.deflection_warn"])
    # pd hits the circle swinging (a sixth of the link), hamiltonian approaches slowly.
    flagged = {(r["controller.kind"], r["sim.deflection_warn"]): r["beyond_linear_range"] for r in rows}
    assert flagged == {("hamiltonian", 0.1): False, ("hamiltonian", 0.5): False, ("pd", 0.1): True, ("pd", 0.5): False}
    # A finished run past the range is not a success: counted apart.
    succeeded = {(r["controller.kind"], r["sim.deflection_warn"]) for r in rows.succeeded}
    assert succeeded == {("hamiltonian", 0.1), ("hamiltonian", 0.5), ("pd", 0.5)}
    assert [(r["controller.kind"], r["sim.deflection_warn"]) for r in rows.beyond_linear_range] == [("pd", 0.1)]
    assert "3 ok, 1 beyond the linear range, 0 failed" in repr(rows)


def test_sweep_rows_carry_the_impact_tracking_and_noise_floor_figures():
    sc = flexarm.Scenario.load(PAPER).replace({"sim.duration": 4.0})
    new = [
        "impact_impulse_ns",
        "impact_impulse_total_ns",
        "impact_energy_loss_j",
        "tracking_error_rigid_rms_m",
        "tracking_error_rigid_max_m",
        "joint1_error_rms_rad",
        "joint2_error_rms_rad",
        "joint1_error_max_rad",
        "joint2_error_max_rad",
        "force_noise_floor_n",
        "steady_force_error_mean_at_noise_floor",
        "steady_force_error_rms_at_noise_floor",
        "force_overshoot_at_noise_floor",
        "settling_time_at_noise_floor",
    ]
    assert set(new) <= set(flexarm.metric_names())
    (ideal, noisy) = flexarm.sweep(sc, [{}, {"sensors.force.noise_std": 0.05}], metrics=new)
    assert ideal["ok"] and noisy["ok"], (ideal["error"], noisy["error"])
    # The rigid circle: an impulse at the touch, the energy the touch took out.
    assert ideal["impact_impulse_ns"] > 0 and ideal["impact_impulse_total_ns"] >= ideal["impact_impulse_ns"]
    assert ideal["impact_energy_loss_j"] > 0
    assert ideal["force_noise_floor_n"] is None and ideal["steady_force_error_rms_at_noise_floor"] is False
    # One reading's floor: 2 sigma.
    assert abs(noisy["force_noise_floor_n"] - 0.1) < 1e-15
    assert isinstance(noisy["steady_force_error_rms_at_noise_floor"], bool)
    # The simulator's own counters carry the impulses.
    sim = flexarm.Simulator(sc)
    sim.run()
    stats = sim.stats()
    assert stats["impact_impulse"] == ideal["impact_impulse_ns"] and stats["impacts"] >= 1
    assert stats["impulse_normal_sum"] == ideal["impact_impulse_total_ns"]


def test_a_bad_threshold_is_a_failed_row_naming_the_key():
    sc = flexarm.Scenario.load(PAPER).replace({"sim.duration": 0.1})
    (row,) = flexarm.sweep(sc, [{"sim.deflection_warn": -1.0}], metrics=["deflection_ratio_max"])
    assert not row["ok"] and "sim.deflection_warn" in row["error"] and "ratio > 0" in row["error"]
    assert row["deflection_ratio_max"] is None or np.isnan(row["deflection_ratio_max"])
