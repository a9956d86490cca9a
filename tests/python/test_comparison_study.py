"""scripts/comparison_study.py's --quick setting on three laws (composite among them)
under the ideal loop:
the outputs are there and honest (tuning never worsens the training objective,
the held-out set is judged and disjoint from the training set, runs past the
linear range are never counted as ok, the Pareto set is non-dominated)."""

import csv
import importlib.util
import json
import math
from pathlib import Path

import pytest

import flexarm

pytest.importorskip("scipy")

ROOT = Path(__file__).resolve().parents[2]
LAWS = ["pd", "hybrid", "composite"]


def load_study():
    spec = importlib.util.spec_from_file_location("comparison_study", ROOT / "scripts" / "comparison_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    mod = load_study()
    out = tmp_path_factory.mktemp("study")
    summary = mod.main([str(out), "--quick", "--laws", ",".join(LAWS), "--loops", "ideal",
                        "--cases", "tune,heldout,pareto,stability,robust"])
    return mod, out, summary


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_outputs_exist(study):
    _, out, summary = study
    assert summary["laws"] == LAWS and summary["loops"] == ["ideal"]
    assert summary["wall_time_s"] > 0
    for law in LAWS:
        for p in [f"tuned/ideal-{law}.toml", f"history/ideal-{law}.json", f"stability/ideal-{law}.csv"]:
            assert (out / p).is_file(), p
    for p in ["objectives.csv", "objectives.json", "runs.csv", "pareto.csv", "pareto_all.csv", "robust.csv",
              "tables.md", "summary.json"]:
        assert (out / p).is_file(), p
    tables = (out / "tables.md").read_text()
    for head in ["Tuning with equal effort", "Pareto fronts", "Gain-stability maps", "Robustness", "Wall time"]:
        assert head in tables


def test_tuned_toml_is_the_tuned_scenario(study):
    mod, out, _ = study
    hist = json.loads((out / "history" / "ideal-pd.json").read_text())
    sc = flexarm.Scenario.from_toml((out / "tuned" / "ideal-pd.toml").read_text())
    d = sc.to_dict()
    assert d["controller"]["kind"] == "pd"
    assert d["arm"]["link2"]["hub_inertia"] == mod.HUB_INERTIA > 0
    for key, v in hist["best"].items():
        base, i = key.rsplit("[", 1)
        assert mod._get(d, base)[int(i[:-1])] == v


def test_composite_tunes_its_fast_gain(study):
    """The composite law is tuned over its fast gain and its slow (hybrid) law's
    gains, and the tuned TOML carries every one of them."""
    mod, out, _ = study
    hist = json.loads((out / "history" / "ideal-composite.json").read_text())
    assert set(hist["params"]) == set(mod.TUNED["composite"])
    assert "controller.composite.fast_gain" in hist["params"]
    assert set(mod.TUNED["hybrid"]) < set(hist["params"])
    # the own gains are the law's defaults (fast_gain 0.2 N s/m, docs/controller.md 5a)
    assert hist["baseline"]["controller.composite.fast_gain"] == 0.2
    # the candidates differ in fast_gain (it is searched, not held)
    assert len({h["params"]["controller.composite.fast_gain"] for h in hist["history"]}) > 1
    sc = flexarm.Scenario.from_toml((out / "tuned" / "ideal-composite.toml").read_text())
    d = sc.to_dict()
    assert d["controller"]["kind"] == "composite"
    for key, v in hist["best"].items():
        assert mod._get(d, key) == v, key


def test_contact_torque_from_the_log():
    """The peak torque after the touch, on a synthetic log: the approach's larger
    peak before the first contact row does not count; none without a touch."""
    mod = load_study()
    log = {"t": [0.0, 0.1, 0.2, 0.3, 0.4],
           "in_contact": [False, False, True, False, True],
           "tau": [[11.0, 0.1], [-9.0, 0.2], [0.5, -0.7], [0.3, 0.6], [-0.4, 0.1]]}
    assert mod.tau_peak_after_touch(log) == 0.7
    assert math.isnan(mod.tau_peak_after_touch({**log, "in_contact": [False] * 5}))


def test_contact_torque_in_every_table(study):
    mod, out, _ = study
    rows = read_csv(out / "runs.csv")
    ok = [r for r in rows if r["status"] == "ok"]
    assert ok
    for r in ok:
        after, whole = float(r[mod.CONTACT_TORQUE]), max(float(r["tau1_peak_nm"]), float(r["tau2_peak_nm"]))
        assert 0 < after <= whole
    # the tuning history keeps it too (tune's metrics=), so the Pareto axis is it
    hist = json.loads((out / "history" / "ideal-hybrid.json").read_text())
    figs = [f for h in hist["history"] for f in h["figures"] if f["status"] == "ok"]
    assert figs and all(mod.CONTACT_TORQUE in f for f in figs)
    assert "torque_contact_nm" in mod.PARETO_AXES


def test_bounds_and_unfilter():
    mod = load_study()
    assert mod.at_bound(0.99, (0.01, 1.0)) == "**high**"
    assert mod.at_bound(0.0101, (0.01, 1.0)) == "**low**"
    assert mod.at_bound(0.1, (0.01, 1.0)) == ""
    # every law's own gains lie inside its (widened) bounds
    for law, params in mod.TUNED.items():
        sc = mod.law_scenario(mod.loop_base("ideal", 1.0), law)
        d = sc.to_dict()
        for key, (lo, hi) in params.items():
            m = mod.re.fullmatch(r"(.+)\[(\d+)\]", key)
            if key == "controller.composite.fast_gain":
                v = d["controller"].get("composite", {}).get("fast_gain", 0.2)  # written only off its default
            else:
                v = mod._get(d, m.group(1))[int(m.group(2))] if m else mod._get(d, key)
            assert lo < v < hi, (law, key, v)
    # the rig loop without its rate filter: cutoff 0, no damping, the rest kept
    sc = mod.loop_base("rig", 1.0, unfiltered=True)
    jr = sc.to_dict()["sensors"]["joint_rate"]
    assert jr["cutoff_hz"] == 0.0 and jr.get("damping") is None and jr["source"] == "difference"
    assert sc.to_dict()["sensors"]["strain_gauge"]["noise_std"] == 5.0e-4


def test_tuning_never_worse_than_own_gains_on_training_set(study):
    _, out, _ = study
    objs = json.loads((out / "objectives.json").read_text())
    assert {o["law"] for o in objs} == set(LAWS)
    for o in objs:
        assert o["tuned_train_objective"] <= o["untuned_train_objective"], o
        hist = json.loads((out / "history" / f"ideal-{o['law']}.json").read_text())
        assert hist["budget"] == 10 and hist["seed"] == 0
        assert math.isclose(o["tuned_train_objective"], hist["best_objective"], rel_tol=1e-12)
        assert min(h["objective"] for h in hist["history"]) == hist["best_objective"]


def test_heldout_rows_present_and_disjoint(study):
    mod, out, summary = study
    rows = read_csv(out / "runs.csv")
    train, held = set(summary["train"]["ideal"]), set(summary["heldout"]["ideal"])
    assert train and held and not (train & held)
    for law in LAWS:
        for gains in ("tuned", "untuned"):
            got = {r["member"] for r in rows if r["law"] == law and r["gains"] == gains and r["set"] == "heldout"}
            assert got == held, (law, gains)
            got = {r["member"] for r in rows if r["law"] == law and r["gains"] == gains and r["set"] == "train"}
            assert got == train, (law, gains)


def _check_statuses(rows):
    for r in rows:
        beyond = r["deflection_ratio_max"] not in ("",) and r["status"] != "failed" and \
            float(r["deflection_ratio_max"]) > 0.1
        if beyond:
            assert r["status"] == "beyond-range", r
        if r["status"] == "ok":
            assert r["first_touch_s"] != ""
            assert float(r["deflection_ratio_max"]) <= 0.1
            assert float(r["objective"]) <= 1000.0


def test_beyond_range_never_ok(study):
    mod, out, _ = study
    _check_statuses(read_csv(out / "runs.csv"))
    _check_statuses(read_csv(out / "robust.csv"))
    for law in LAWS:
        _check_statuses(read_csv(out / "stability" / f"ideal-{law}.csv"))
    # the counts of the objective table agree with the statuses of the rows
    rows = read_csv(out / "runs.csv")
    for o in json.loads((out / "objectives.json").read_text()):
        sel = [r for r in rows if r["law"] == o["law"] and r["gains"] == "tuned" and r["set"] == "heldout"]
        assert o["tuned_heldout_ok"] == sum(r["status"] == "ok" for r in sel)
        assert o["tuned_heldout_beyond-range"] == sum(r["status"] == "beyond-range" for r in sel)
    # and the classifier itself: a run past the range that ran to the end is not ok
    row = {"ok": True, "beyond_linear_range": True, "first_touch_s": 0.5, "deflection_ratio_max": 0.3}
    assert mod.status(row) == "beyond-range"
    assert mod.status({**row, "beyond_linear_range": False}) == "ok"
    assert mod.status({**row, "ok": False}) == "failed"


def test_pareto_set_non_dominated(study):
    mod, out, _ = study
    front = read_csv(out / "pareto.csv")
    allp = read_csv(out / "pareto_all.csv")
    axes = mod.PARETO_AXES
    for law in LAWS:
        fr = [{k: float(r[k]) for k in axes} for r in front if r["law"] == law]
        pts = [{k: float(r[k]) for k in axes} for r in allp if r["law"] == law]
        assert len(fr) >= 1 or not pts
        for p in fr:
            assert not any(mod.dominates(q, p) for q in pts), p
        # every point off the front is dominated by one on it or equal to one
        for p in pts:
            assert any(mod.dominates(q, p) or q == p for q in fr), p
    # the helper on a known set
    pts = [{"force_error_rel": a, "tracking_rms_m": b, "torque_contact_nm": c}
           for a, b, c in [(1, 1, 1), (2, 2, 2), (0.5, 3, 1), (1, 1, 1)]]
    assert mod.pareto_front(pts) == [pts[0], pts[2]]


def test_stability_map_grid(study):
    mod, out, _ = study
    for law in LAWS:
        rows = read_csv(out / "stability" / f"ideal-{law}.csv")
        assert len(rows) == 9
        assert {r["status"] for r in rows} <= {"ok", "beyond-range", "failed", "no-touch"}
        k1, k2 = list(mod.TUNED[law])[:2]
        assert len({r[k1] for r in rows}) == 3 and len({r[k2] for r in rows}) == 3


def test_robust_cases_with_tuned_gains(study):
    mod, out, _ = study
    rows = read_csv(out / "robust.csv")
    for law in LAWS:
        sel = [r for r in rows if r["law"] == law]
        assert len(sel) == 4 and {r["gains"] for r in sel} == {"tuned"}
        assert all(r[mod.CONTACT_TORQUE] != "" for r in sel if r["status"] == "ok")


def test_unknown_law_refused():
    mod = load_study()
    with pytest.raises(SystemExit, match="--laws"):
        mod.main(["unused", "--laws", "nonsense"])
    with pytest.raises(SystemExit, match="fixed-gain study"):
        mod.main(["unused", "--cases", "wall"])


def test_verdicts_and_status_cells():
    mod = load_study()
    assert mod.verdict(0.99) == "stable"
    assert mod.verdict(1.0 + 1e-9).startswith("marginal")
    assert mod.verdict(1.001) == "**unstable**"
    row = {"status": "ok", "settling_time_s": None, "lift_offs": 12}
    assert "never settles" in mod.status_cell(row)
    assert mod.status_cell({**row, "settling_time_s": 0.4}) == "ok"
    assert "beyond range" in mod.status_cell({"status": "beyond-range", "deflection_ratio_max": 0.2})
