"""flexarm.tune (docs/sweeps.md, "Tuning a law"): on a small case it improves the
objective over the scenario's own gains, the result is recomputed independently
from fresh runs, a seed gives the same history on threads and on a local Dask
cluster, the default objective's terms and penalties on synthetic rows, bad
parameters raise naming the key, and to_toml() round-trips.

The case: the joint PD law ("pd") on the paper's arm, started near the circle
(it touches at about 0.07 s) with theta1*(t) starting at the initial theta1, for
2 s. Its own joint-1 gains (11.5 N m/rad, 11.5 N m s/rad) let the tip lag the
moving reference by 23 to 25 mm RMS on the set's two radii, the largest term of
its objective, so a stiffer joint 1 is a clear improvement. A run is about 10 ms."""

import math
import pathlib

import pytest

import flexarm
from flexarm import tuning

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = flexarm.Scenario.load(ROOT / "examples" / "choi1998.toml")

CASE = PAPER.replace({
    "controller.kind": "pd",
    "controller.force_desired": 2.0,
    "controller.theta1_desired": {"offset": 1.5, "rate": 0.5},
    "initial.theta": [1.5, 2.0],
    "sim.duration": 2.0,
})
GAINS = {"controller.pd.stiffness[0]": (2.0, 200.0), "controller.pd.damping[0]": (1.0, 100.0)}
SET = flexarm.grid({"surface.radius": [0.48, 0.52]})


def without_wall_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


@pytest.fixture(scope="module")
def tuned():
    return flexarm.tune(CASE, GAINS, scenarios=SET, budget=30, seed=1)


def objective_of(sc, overrides):
    """The default objective of ``sc`` on the set, recomputed from a fresh sweep
    (not tune's code path: the set force read from the scenario)."""
    rows = flexarm.sweep(sc, overrides, threads=1)
    force = sc.to_dict()["controller"]["force_desired"]
    return sum(tuning.default_objective({**r, "force_desired_n": force}) for r in rows) / len(rows)


# -- it improves, and says so truly ------------------------------------------------


def test_tune_improves_the_untuned_gains(tuned):
    assert tuned.best_objective < tuned.baseline_objective
    # Clearly: the untuned tip lags the reference by 23 to 25 mm.
    assert tuned.best_objective < 0.5 * tuned.baseline_objective
    assert tuned.baseline == {"controller.pd.stiffness[0]": 11.5, "controller.pd.damping[0]": 11.5}
    for key, (lo, hi) in GAINS.items():
        assert lo <= tuned.best[key] <= hi
    # The gain the case needs went up, and the tracking error went down.
    assert tuned.best["controller.pd.stiffness[0]"] > 11.5
    base_track = [r["tracking_error_rms_m"] for r in tuned.baseline_rows]
    best_track = [r["tracking_error_rms_m"] for r in tuned.best_rows]
    assert all(b < 0.5 * a for a, b in zip(base_track, best_track))


def test_the_objectives_are_those_of_fresh_runs(tuned):
    assert tuned.baseline_objective == objective_of(CASE, SET)
    best = CASE.replace({
        "controller.pd.stiffness": [tuned.best["controller.pd.stiffness[0]"], 1.0],
        "controller.pd.damping": [tuned.best["controller.pd.damping[0]"], 0.1],
    })
    assert tuned.best_objective == objective_of(best, SET)
    assert tuned.scenario == best


def test_the_budget_and_the_history(tuned):
    # 2 parameters, budget 30: a population of max(5, min(30, 30 // 5)) = 6, 5 generations.
    assert (tuned.population, tuned.generations, tuned.candidates) == (6, 4, 30)
    assert len(tuned.history) == 30 and tuned.runs == (30 + 1) * 2
    assert [h["candidate"] for h in tuned.history] == list(range(30))
    assert [h["generation"] for h in tuned.history] == [g for g in range(5) for _ in range(6)]
    # The initial population's first member is the scenario's own gains, to the bit
    # (both are on a log scale here: ln then exp must not move them), so its runs are
    # the baseline's runs.
    first = tuned.history[0]
    assert first["params"] == tuned.baseline
    assert first["objective"] == tuned.baseline_objective
    for h in tuned.history:
        assert len(h["rows"]) == 2 and [r["scenario"] for r in h["rows"]] == [0, 1]
        assert [r["surface.radius"] for r in h["rows"]] == [0.48, 0.52]
        assert h["objective"] == sum(h["objectives"]) / 2
    assert tuned.best_objective == min(h["objective"] for h in tuned.history)
    text = repr(tuned)
    assert "controller.pd.stiffness[0]" in text and "baseline" in text and "log [2, 200]" in text


def test_a_budget_short_of_two_generations_is_refused():
    with pytest.raises(ValueError, match="budget must be at least two generations"):
        flexarm.tune(CASE, GAINS, budget=9)


# -- reproducible ------------------------------------------------------------------


def test_the_same_seed_gives_the_same_history_and_best(tuned):
    again = flexarm.tune(CASE, GAINS, scenarios=SET, budget=30, seed=1)
    assert again.best == tuned.best and again.best_objective == tuned.best_objective
    assert again.history == tuned.history
    other = flexarm.tune(CASE, GAINS, scenarios=SET, budget=30, seed=2)
    assert [h["params"] for h in other.history[1:]] != [h["params"] for h in tuned.history[1:]]


def test_a_dask_cluster_gives_the_same_history_and_best(tuned, dask_client):
    dask = flexarm.tune(CASE, GAINS, scenarios=SET, budget=30, seed=1, executor=dask_client)
    assert dask.best == tuned.best and dask.best_objective == tuned.best_objective
    assert dask.history == tuned.history


def test_a_process_pool_gives_the_same_history_and_best(tuned):
    import concurrent.futures as cf
    import multiprocessing

    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        res = flexarm.tune(CASE, GAINS, scenarios=SET, budget=30, seed=1, executor=pool)
    assert res.best == tuned.best and res.history == tuned.history


# -- the scenario set --------------------------------------------------------------


def test_a_list_of_scenarios_is_the_same_set_as_its_overrides(tuned):
    scs = [CASE.replace({"surface.radius": r}) for r in (0.48, 0.52)]
    res = flexarm.tune(CASE, GAINS, scenarios=scs, budget=30, seed=1)
    assert res.best == tuned.best and res.best_objective == tuned.best_objective
    assert [h["objectives"] for h in res.history] == [h["objectives"] for h in tuned.history]


def test_a_set_that_sets_a_tuned_key_is_refused():
    with pytest.raises(ValueError, match=r"scenarios\[0\] sets 'controller.pd.stiffness', which is tuned"):
        flexarm.tune(CASE, GAINS, scenarios=[{"controller.pd.stiffness": [20.0, 1.0]}], budget=10)


# -- the objective -----------------------------------------------------------------


def good_row(**kw):
    row = {
        "ok": True,
        "error": None,
        "beyond_linear_range": False,
        "deflection_ratio_max": 0.05,
        "force_desired_n": 2.0,
        "steady_force_error_rms_n": 0.2,
        "steady_force_error_mean_n": -0.1,
        "tracking_error_rms_m": 0.005,
        "tau1_peak_nm": 12.0,
        "tau2_peak_nm": 3.0,
        "settling_time_s": 0.4,
        "first_touch_s": 0.1,
        "t_end_s": 2.0,
    }
    row.update(kw)
    return row


def test_the_default_objective_is_its_documented_weighted_sum():
    # 0.2/2 + |-0.1|/2 + 0.005/0.01 + 0.1 * 12/10 + 0.5 * 0.4/1
    assert tuning.default_objective(good_row()) == pytest.approx(0.1 + 0.05 + 0.5 + 0.12 + 0.2, rel=1e-15)
    # Never settled into the band: the time from the touch to the end counts.
    unsettled = tuning.default_objective(good_row(settling_time_s=None))
    assert unsettled == pytest.approx(0.1 + 0.05 + 0.5 + 0.12 + 0.5 * 1.9, rel=1e-15)
    # A dict of weights replaces the defaults; a metric by name is taken raw.
    assert tuning.default_objective(good_row(), {"tracking": 2.0}) == pytest.approx(1.0)
    assert tuning.default_objective(good_row(), {"tau2_peak_nm": 0.5}) == pytest.approx(1.5)


def test_the_penalties_rank_failed_beyond_range_no_touch_above_any_success():
    obj = tuning.default_objective
    awful = obj(good_row(steady_force_error_rms_n=1e9, tracking_error_rms_m=1e6))
    assert awful == tuning.SUCCESS_CAP
    no_touch = good_row(first_touch_s=None, settling_time_s=None, steady_force_error_rms_n=None,
                        steady_force_error_mean_n=None, tracking_error_rms_m=None)
    assert obj(no_touch) == tuning.PENALTY_NO_FIGURES
    assert obj(good_row(force_desired_n=math.nan)) == tuning.PENALTY_NO_FIGURES  # a law with no set force
    beyond = obj(good_row(beyond_linear_range=True, deflection_ratio_max=0.25))
    assert beyond == tuning.PENALTY_BEYOND_RANGE + 250.0
    assert obj(good_row(beyond_linear_range=True, deflection_ratio_max=0.5)) > beyond
    assert obj(good_row(beyond_linear_range=True, deflection_ratio_max=3.0)) == tuning.PENALTY_BEYOND_RANGE + 1000.0
    failed = obj(good_row(ok=False, error="simulation failed at t = 0.3 s"))
    assert failed == tuning.PENALTY_FAILED
    assert awful < obj(no_touch) < beyond < failed
    # A weight naming a term that has no figure is what is penalised, not the others.
    assert obj(good_row(settling_time_s=None, first_touch_s=None), {"tracking": 1.0}) == pytest.approx(0.5)


def test_every_default_term_reads_metrics_of_this_build():
    names = set(flexarm.metric_names())
    for term in tuning.DEFAULT_WEIGHTS:
        assert set(tuning._TERM_METRICS[term]) <= names, term
    assert set(tuning.DEFAULT_WEIGHTS) == set(tuning.SCALES)


def test_bad_weights_are_refused():
    with pytest.raises(ValueError, match="no term 'force'"):
        tuning.default_objective(good_row(), {"force": 1.0})
    with pytest.raises(ValueError, match="the weight of 'tracking' must be a finite number >= 0"):
        flexarm.tune(CASE, GAINS, objective={"tracking": -1.0}, budget=10)


def test_a_callable_objective_is_given_the_rows():
    seen = []

    def settling(row):
        seen.append(row)
        return row["settling_time_s"] if row["ok"] and row["settling_time_s"] is not None else math.inf

    res = flexarm.tune(CASE, {"controller.pd.damping[0]": (1.0, 100.0)}, objective=settling, budget=10, seed=3)
    assert len(seen) == 1 + 10
    assert res.best_objective == min(r["settling_time_s"] or tuning.PENALTY_FAILED for r in seen[1:])
    assert all("force_desired_n" in r and r["scenario"] == 0 for r in seen)


def test_extra_metrics_are_kept_in_the_rows_and_not_in_the_objective():
    """metrics= adds figures (a callable of the log) to every row of the history
    and the baseline; the default objective, and so the search, is unchanged."""
    def tau_last(log):
        return float(abs(log["tau"][-1][0]))

    gains = {"controller.pd.damping[0]": (1.0, 100.0)}
    res = flexarm.tune(CASE, gains, budget=10, seed=3, metrics={"tau1_last_nm": tau_last})
    plain = flexarm.tune(CASE, gains, budget=10, seed=3)
    rows = [r for h in res.history for r in h["rows"]] + list(res.baseline_rows)
    assert all(math.isfinite(r["tau1_last_nm"]) for r in rows)
    assert [h["objective"] for h in res.history] == [h["objective"] for h in plain.history]
    assert res.best == plain.best
    with pytest.raises(ValueError, match="force_desired_n"):
        flexarm.tune(CASE, gains, budget=10, metrics={"force_desired_n": tau_last})


def test_a_default_left_out_of_the_scenario_is_its_own_value():
    """[controller.composite] is written only off its defaults: tune reads the
    law's own fast_gain as that default (not NaN), so the search starts from it;
    the default is the one the scenario leaves out."""
    sc = PAPER.replace({"controller.kind": "composite", "sim.duration": 0.2})
    for key, v in tuning._DEFAULTS_LEFT_OUT.items():
        table = key.rsplit(".", 1)[0].split(".")[1]
        assert table not in sc.replace({key: v}).to_dict()["controller"], key
        assert table in sc.replace({key: v * 1.5}).to_dict()["controller"], key
    res = flexarm.tune(sc, {"controller.composite.fast_gain": (0.01, 2.0)}, budget=10, seed=0)
    assert res.baseline["controller.composite.fast_gain"] == 0.2
    # the first candidate is the own gain (to the last bit or so: the optimiser
    # scales ln x to [0, 1] and back)
    assert math.isclose(res.history[0]["params"]["controller.composite.fast_gain"], 0.2, rel_tol=1e-12)
    assert math.isclose(res.history[0]["objective"], res.baseline_objective, rel_tol=1e-9)


# -- bad parameters ----------------------------------------------------------------


@pytest.mark.parametrize(
    "params, message",
    [
        ({}, "params must be a non-empty mapping"),
        ({"controller.pd.stifness[0]": (1.0, 2.0)}, r"params\['controller.pd.stifness\[0\]'\]: not a key of the scenario: .*did you mean `stiffness`"),
        ({"controller.pd.stiffness[0]": (2.0, 2.0)}, r"params\['controller.pd.stiffness\[0\]'\]: bounds need low < high"),
        ({"controller.pd.stiffness[0]": (5.0, 1.0)}, r"bounds need low < high, got \(5.0, 1.0\)"),
        ({"controller.pd.stiffness[0]": (1.0, math.inf)}, "bounds must be two finite numbers"),
        ({"controller.pd.stiffness[0]": ("cubic", 1.0, 2.0)}, "scale must be 'auto', 'log' or 'linear', got 'cubic'"),
        ({"controller.pd.stiffness[0]": ("log", 0.0, 2.0)}, "a log scale needs low > 0"),
        ({"controller.pd.stiffness[0]": {"bounds": (1.0, 2.0), "initial": 1.5}}, r"unknown field\(s\) \['initial'\]"),
        ({"controller.pd.stiffness[2]": (1.0, 2.0)}, "is not a list with an element 2"),
        ({"controller.pd.stiffness": (1.0, 2.0)}, r"is a list of 2; tune its elements as 'controller.pd.stiffness\[0\]'"),
        ({"controller.hybrid.force_gain": (0.0, 0.1)}, r"\(controller.kind = 'pd'\) does not read this key: \[controller.hybrid\] is read by controller.kind = 'hybrid' only"),
        ({"controller.ki[0]": (1.0, 9.0)}, "controller.ki is not read by this law"),
        ({"controller.joint2_damping": (0.0, 1.0)}, "read by the Hamiltonian laws only"),
        ({"controller.kind": (0.0, 1.0)}, "the scenario has no number at this key"),
        ({"controller.pd.stiffness[1]": (-1.0, 2.0)}, r"params\['controller.pd.stiffness\[1\]'\] = -1.0 is refused by the scenario"),
    ],
)
def test_bad_params_raise_naming_the_key(params, message):
    with pytest.raises(ValueError, match=message):
        flexarm.tune(CASE, params, budget=10)


def test_the_shared_approach_reads_two_gains_of_ki():
    hybrid = CASE.replace({"controller.kind": "hybrid"})
    with pytest.raises(ValueError, match=r"reads controller.ki\[0\] to \[1\] only"):
        flexarm.tune(hybrid, {"controller.ki[2]": (1.0, 9.0)}, budget=10)


def test_the_scale_is_log_where_the_bounds_span_a_decade():
    ps = tuning._params({"a": (1.0, 10.0), "b": (1.0, 9.0), "c": (0.0, 100.0), "d": ("linear", 1.0, 100.0),
                         "e": {"bounds": (1.0, 2.0), "scale": "log"}})
    assert [p.log for p in ps] == [True, False, False, False, True]


# -- to_toml -----------------------------------------------------------------------


def test_to_toml_round_trips(tuned, tmp_path):
    text = tuned.to_toml()
    assert text.startswith("# Tuned by flexarm.tune")
    loaded = flexarm.Scenario.from_toml(text)
    assert loaded == tuned.scenario
    assert loaded.to_dict()["controller"]["pd"]["stiffness"][0] == tuned.best["controller.pd.stiffness[0]"]
    assert objective_of(loaded, SET) == tuned.best_objective
    path = tmp_path / "tuned.toml"
    path.write_text(text)
    assert flexarm.Scenario.load(path) == tuned.scenario


# -- python -m flexarm tune TUNE.toml ------------------------------------------------


def test_the_tuning_file_gives_the_result_of_the_call(tuned, tmp_path):
    import subprocess
    import sys

    out, hist = tmp_path / "pd-tuned.toml", tmp_path / "history.json"
    proc = subprocess.run(
        [sys.executable, "-m", "flexarm", "tune", str(ROOT / "examples" / "tune" / "pd.toml"), "-o", str(out), "--history", str(hist)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "controller.pd.stiffness[0]" in proc.stdout and proc.stderr == ""
    # examples/tune/pd.toml is this file's CASE, GAINS and SET.
    assert out.read_text() == tuned.to_toml()
    import json

    doc = json.loads(hist.read_text())
    assert doc["best"] == tuned.best and doc["best_objective"] == tuned.best_objective
    assert [h["objective"] for h in doc["history"]] == [h["objective"] for h in tuned.history]


@pytest.mark.parametrize(
    "text, message",
    [
        ('scenario = "{sc}"\nbudgt = 10\n[params]\n"controller.pd.damping[0]" = [1.0, 9.0]\n', "key `budgt`: unknown key"),
        ('scenario = "missing.toml"\n[params]\n"controller.pd.damping[0]" = [1.0, 9.0]\n', "key `scenario`: .*missing.toml: cannot read"),
        ('scenario = "{sc}"\n', "key `params`: a table of dotted keys"),
        ('scenario = "{sc}"\n[replace]\n"controller.kind" = "pdd"\n[params]\n"x" = [1.0, 2.0]\n', "key `replace`: .*controller.kind"),
        ('scenario = "{sc}"\nbudget = 10\n[params]\n"controller.pd.damping[0]" = [9.0, 1.0]\n', r"tune: params\['controller.pd.damping\[0\]'\]: bounds need low < high"),
        ('scenario = "{sc}"\n[params]\n"controller.pd.damping[0]" = [1.0, 9.0]\n[scenarios.sample]\n"surface.radius" = {{ uniform = [0.4, 0.5] }}\n',
         "goes with `scenarios.samples` and `scenarios.seed`"),
        ('scenario = "{sc}"\n[params]\n"controller.pd.damping[0]" = [1.0, 9.0]\n[scenarios]\nsamples = 2\nseed = 1\n[scenarios.sample]\n"surface.radius" = {{ uniform = [0.5, 0.4] }}\n',
         r"key `scenarios.sample.surface.radius`.uniform: .*low <= high"),
        ('scenario = "{sc}"\nbudget = 10\n[params]\n"controller.pd.damping[0]" = [1.0, 9.0]\n[objective]\nforce = 1.0\n', "no term 'force'"),
        ("scenario = [", "tune.toml: "),
    ],
)
def test_a_bad_tuning_file_exits_2_naming_the_file_and_key(text, message, tmp_path, capsys):
    from flexarm import _tune_file

    sc = tmp_path / "case.toml"
    sc.write_text(CASE.text)
    path = tmp_path / "tune.toml"
    path.write_text(text.format(sc=sc.name))
    assert _tune_file.main([str(path), "-o", str(tmp_path / "out.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}") and err.count("\n") == 1
    import re

    assert re.search(message, err), err
    assert not (tmp_path / "out.toml").exists()


def test_unquoted_dotted_keys_in_a_tuning_file_mean_the_keys(tmp_path):
    from flexarm import _tune_file

    (tmp_path / "tune.toml").write_text(f"""
scenario = "{ROOT / 'examples' / 'choi1998.toml'}"
budget = 30
seed = 1
[replace]
controller.kind = "pd"
controller.force_desired = 2.0
controller.theta1_desired = {{ offset = 1.5, rate = 0.5 }}
initial.theta = [1.5, 2.0]
sim.duration = 2.0
[params]
"controller.pd.stiffness[0]" = [2.0, 200.0]
"controller.pd.damping[0]" = {{ bounds = [1.0, 100.0], scale = "log" }}
[scenarios.grid]
surface.radius = [0.48, 0.52]
""")
    sc, kw = _tune_file.load(tmp_path / "tune.toml")
    ref_sc, ref_kw = _tune_file.load(ROOT / "examples" / "tune" / "pd.toml")
    assert sc == ref_sc == CASE
    assert kw == ref_kw
    assert list(kw["scenarios"]) == list(SET)
