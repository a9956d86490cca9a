"""flexarm.identify (docs/identify.md) on synthetic data that flexarm makes with
known parameters and known noise:

- coverage: over 80 noise seeds of a free vibration (Young's modulus and the
  structural damping ratio from the strain-gauge angle), each true value lies in
  its 95 % interval in at least 68 of them (85 %: a 95 % procedure fails this with
  probability 1.6e-4, a 70 % one passes it with probability 1.5e-3), the estimates'
  scatter matches the reported standard errors, and the reduced chi-square is 1 on
  average;
- closed forms: a clamped beam's frequency is proportional to sqrt(E), so the
  modal fit's estimate, standard error and interval are known exactly;
- the other paths: torques replayed through the external law, angles imposed by
  the servo law, the sampled closed loop, a gauge calibration gain;
- a non-identifiable pair (E and the area moment enter only as EI) is flagged
  with the combination named; a parameter at its bound is flagged;
- bad keys, bounds and data raise ValueError naming them; no scipy raises an
  ImportError naming the extra;
- the executors (threads, a process pool, a local Dask cluster on 127.0.0.1) give
  the same numbers to the bit;
- profiles and predictions against the linearised intervals;
- the guide's example runs as pasted.
"""

import concurrent.futures as cf
import math
import pathlib
import re
import sys

import numpy as np
import pytest

import flexarm

scipy_stats = pytest.importorskip("scipy.stats")

ROOT = pathlib.Path(__file__).resolve().parents[2]
E_KEY, Z_KEY = "arm.link2.youngs_modulus", "arm.link2.damping_ratio"

# The paper's arm swinging freely from a 2 mm bend of link 2 (its first flexible
# mode with both joints free, about 16 Hz), 0.6 s logged at 200 Hz. A fixed-step
# integrator: the outputs are then smooth functions of the parameters, which the
# finite-difference Jacobian needs (an adaptive one changes its steps with them).
FREE = flexarm.Scenario.load(ROOT / "examples" / "free-vibration.toml").replace(
    {
        "sim.duration": 0.6,
        "sim.integrator": "rk4",
        "sim.dt": 1e-3,
        "sim.log_rate_hz": 200.0,
        "initial.theta_dot": [0.0, 0.0],
        Z_KEY: 0.02,
    }
)
TRUE = {E_KEY: 70e9, Z_KEY: 0.02}
BOUNDS = {E_KEY: (20e9, 200e9), Z_KEY: (1e-3, 0.2)}


def gauge_data(scenario, noise_fraction, seed):
    """The strain-gauge angle of a run with Gaussian noise of the given fraction
    of its largest value; the measured dict and the noise level."""
    log = flexarm.Simulator(scenario).run()
    y = np.asarray(log["strain_gauge_angle"])
    sigma = noise_fraction * float(np.abs(y).max())
    rng = np.random.default_rng(seed)
    return {"t": np.asarray(log["t"]), "strain_gauge_angle": y + sigma * rng.standard_normal(y.size)}, sigma


# -- the statistics -------------------------------------------------------------------


def test_95_percent_intervals_cover_the_true_values_in_about_95_percent_of_seeds():
    start = FREE.replace({E_KEY: 60e9, Z_KEY: 0.01})
    seeds = range(80)
    inside = {k: 0 for k in TRUE}
    z = {k: [] for k in TRUE}
    rc = []
    for seed in seeds:
        meas, sigma = gauge_data(FREE, 0.01, seed)
        res = flexarm.identify(start, BOUNDS, data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
        assert res.success, res.message
        assert res.scale == "reduced chi-square"
        for k, v in TRUE.items():
            lo, hi = res.ci95[k]
            inside[k] += lo <= v <= hi
            z[k].append((res.estimate[k] - v) / res.stderr[k])
        rc.append(res.reduced_chi2)
    n = len(seeds)
    # 68 of 80: a 95 % procedure falls short with probability P(X <= 67 | p = 0.95)
    # = 1.6e-4, a 70 % one reaches it with P(X >= 68 | p = 0.70) = 1.5e-3.
    p95 = scipy_stats.binom.cdf(67, n, 0.95)
    p70 = scipy_stats.binom.sf(67, n, 0.70)
    assert p95 < 2e-4 and p70 < 2e-3
    for k in TRUE:
        assert inside[k] >= 68, (k, inside[k], n)
        # The standard errors are the estimates' scatter: (estimate - true) / stderr
        # has unit standard deviation (its sampling error over 80 seeds is 8 %) and
        # no bias beyond its standard error (0.11).
        zs = np.asarray(z[k])
        assert 0.8 < zs.std(ddof=1) < 1.25, (k, zs.std(ddof=1))
        assert abs(zs.mean()) < 0.35, (k, zs.mean())
    # Noise levels given: the reduced chi-square is 1 on average (119 degrees of
    # freedom: its standard deviation 0.13 per seed, 0.015 over 80).
    assert np.mean(rc) == pytest.approx(1.0, abs=0.06)


def test_a_frequency_proportional_to_sqrt_e_gives_the_closed_form_estimate_and_interval():
    # Both joints locked: link 2 is a clamped beam with a tip mass, its frequencies
    # sqrt(E) times those at E = 1 (K is proportional to E, M does not depend on it).
    f0 = float(flexarm.Model(FREE).linearize([0, 0, 0, 0], [0] * 4, [0, 0], locked=(True, True))["frequencies_hz"][0])
    target, sigma = 1.1 * f0, 0.01 * f0
    res = flexarm.identify(
        FREE, {E_KEY: (10e9, 300e9)}, modes=[{"hz": target, "sigma_hz": sigma, "locked": (True, True)}], absolute_sigma=True
    )
    e_exact = 70e9 * (target / f0) ** 2
    assert res.estimate[E_KEY] == pytest.approx(e_exact, rel=1e-7)
    # ln E = 2 ln f + const: se(ln E) = 2 sigma / f; the delta method gives E se(ln E).
    se_ln = 2 * sigma / target
    assert res.stderr[E_KEY] == pytest.approx(e_exact * se_ln, rel=1e-5)
    q = scipy_stats.norm.ppf(0.975)
    lo, hi = res.ci95[E_KEY]
    assert lo == pytest.approx(e_exact * math.exp(-q * se_ln), rel=1e-5)
    assert hi == pytest.approx(e_exact * math.exp(q * se_ln), rel=1e-5)
    assert res.log_scale[E_KEY] and res.dof == 0 and res.modal[0]["model_hz"] == pytest.approx(target, rel=1e-9)
    # One residual, one parameter: with absolute_sigma the given noise sets the scale.
    assert res.scale.startswith("given noise")
    # Without absolute_sigma and no degrees of freedom left, the given noise still
    # sets it, and the result says so.
    res2 = flexarm.identify(FREE, {E_KEY: (10e9, 300e9)}, modes=[{"hz": target, "sigma_hz": sigma, "locked": (True, True)}])
    assert res2.stderr[E_KEY] == pytest.approx(res.stderr[E_KEY], rel=1e-9)
    assert any("no degrees of freedom" in w for w in res2.warnings)


def test_a_locked_modes_damping_ratio_is_the_structural_one():
    # With both joints locked the clamped-mass modes are the eigenmodes, so the
    # damping ratio of every mode is arm.link2.damping_ratio exactly.
    modes = [{"hz": 5.6, "sigma_hz": 0.5, "zeta": 0.031, "sigma_zeta": 0.001, "locked": (True, True), "index": 0}]
    res = flexarm.identify(FREE, {Z_KEY: (1e-3, 0.2)}, modes=modes, absolute_sigma=True)
    assert res.estimate[Z_KEY] == pytest.approx(0.031, rel=1e-6)
    assert res.stderr[Z_KEY] == pytest.approx(0.001, rel=1e-4)
    assert res.modal[0]["model_zeta"] == pytest.approx(0.031, rel=1e-6)


# -- the other inputs ----------------------------------------------------------------


def test_torques_replayed_through_the_external_law_identify_the_tip_mass():
    sc = FREE.replace({"initial.q": [0.0, 0.0], "sim.duration": 0.5, "controller.rate_hz": 500.0})
    t = np.arange(0, 0.5, 0.002)
    tau = np.stack([t, 0.0 * t, 0.2 * np.sin(2 * np.pi * 4 * t) * (t < 0.25)], axis=1)
    truth = sc.replace({"arm.link2.tip_mass": 0.03, "controller.kind": "external"})
    sim = flexarm.Simulator(truth)
    while not sim.finished:
        k = int(np.searchsorted(t, sim.t + 1e-12, side="right")) - 1
        sim.step(tau[k, 1:])
    log = sim.log()
    y, th = np.asarray(log["strain_gauge_angle"]), np.asarray(log["theta"])[:, 1]
    rng = np.random.default_rng(3)
    sy, st = 0.01 * np.abs(y).max(), 0.01 * np.abs(th).max()
    meas = {"t": log["t"], "strain_gauge_angle": y + sy * rng.standard_normal(y.size),
            "theta_2": th + st * rng.standard_normal(th.size)}
    res = flexarm.identify(sc, {"arm.link2.tip_mass": (0.005, 0.1)},
                           data=[{"torques": tau, "measured": meas, "noise": {"strain_gauge_angle": sy, "theta_2": st}}])
    lo, hi = res.ci95["arm.link2.tip_mass"]
    assert lo <= 0.03 <= hi and hi - lo < 0.01
    assert set(res.residuals[0]["channels"]) == {"strain_gauge_angle", "theta_2"}
    # The same torques from a CSV file.
    path = pathlib.Path(__import__("tempfile").mkdtemp()) / "tau.csv"
    np.savetxt(path, tau, delimiter=",", header="t,tau_1,tau_2", comments="")
    res2 = flexarm.identify(sc, {"arm.link2.tip_mass": (0.005, 0.1)},
                            data=[{"torques": path, "measured": meas, "noise": {"strain_gauge_angle": sy, "theta_2": st}}])
    assert res2.estimate == res.estimate


def servo_scenario(tmp_path, angles):
    path = tmp_path / "ref.csv"
    np.savetxt(path, angles, delimiter=",", header="t,theta1,theta2", comments="")
    return FREE.replace({
        "initial.q": [0.0, 0.0], "sim.duration": 0.5, "sim.dt": 5e-4, "controller.kind": "servo", "controller.rate_hz": 2000.0,
        "arm.link2.hub_inertia": 0.01,
        "controller.servo": {"reference": str(path), "stiffness": [4e3, 50.0], "damping": [200.0, 0.5]},
    })


def test_angles_imposed_by_the_servo_law_identify_the_stiffness(tmp_path):
    t = np.linspace(0, 0.5, 251)
    ang = np.stack([t, 0 * t, 0.3 * (1 - np.cos(2 * np.pi * 3 * t)) * (t < 1 / 3)], axis=1)
    truth = servo_scenario(tmp_path, ang).replace({E_KEY: 80e9})
    log = flexarm.Simulator(truth).run()
    y = np.asarray(log["strain_gauge_angle"])
    s = 0.01 * np.abs(y).max()
    meas = {"t": log["t"], "strain_gauge_angle": y + s * np.random.default_rng(5).standard_normal(y.size)}
    # The servo's gains in the experiment, on a scenario without a servo law.
    base = FREE.replace({"initial.q": [0.0, 0.0], "sim.dt": 5e-4, "arm.link2.hub_inertia": 0.01})
    res = flexarm.identify(base, {E_KEY: (20e9, 200e9)}, data=[{
        "angles": ang, "servo": {"stiffness": [4e3, 50.0], "damping": [200.0, 0.5], "rate_hz": 2000.0},
        "measured": meas, "noise": {"strain_gauge_angle": s}}])
    # The replay starts at the first row and the reference's own rate there: zero
    # here, as in the run that made the data (whose initial state is at rest).
    assert res.scenario is not None
    lo, hi = res.ci95[E_KEY]
    assert lo <= 80e9 <= hi and (hi - lo) / 80e9 < 0.05
    # Angles without a servo to impose them are refused.
    with pytest.raises(ValueError, match="servo"):
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)}, data=[{"angles": ang, "measured": meas}])


def test_a_gain_on_a_channel_identifies_a_gauge_calibration():
    meas, sigma = gauge_data(FREE, 0.01, 11)
    scaled = {"t": meas["t"], "strain_gauge_angle": 1.3 * meas["strain_gauge_angle"]}
    res = flexarm.identify(FREE, {"gauge_gain": (0.5, 2.0), E_KEY: (20e9, 200e9)},
                           data=[{"measured": scaled, "noise": {"strain_gauge_angle": 1.3 * sigma},
                                  "gains": {"strain_gauge_angle": "gauge_gain"}}])
    lo, hi = res.ci95["gauge_gain"]
    assert lo <= 1.3 <= hi and hi - lo < 0.05
    # The gain is the data's: the identified scenario has the fitted E and no new key.
    assert "gauge_gain" not in res.to_toml()


def test_the_sampled_closed_loop_matches_an_independent_root_find(tmp_path):
    ang = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    sc = servo_scenario(tmp_path, ang).replace({"sim.duration": 1.0})
    key = "controller.servo.stiffness[1]"

    def loop_hz(kp):
        s = sc.replace({"controller.servo.stiffness": [4e3, kp]})
        lin = flexarm.Simulator(s).linearize()
        return sorted(float(f) for f, z in zip(lin["frequencies_hz"], lin["damping_ratios"]) if z < 0.5)[0]

    target = loop_hz(80.0)
    res = flexarm.identify(sc, {key: (10.0, 500.0)}, modes=[{"hz": target, "sigma_hz": 0.01, "loop": True, "max_zeta": 0.5}])
    assert res.estimate[key] == pytest.approx(80.0, rel=1e-5)
    # stderr = sigma / |df/dkp| (the reduced chi-square cannot be estimated from one
    # residual: the given noise sets the scale), df/dkp by differences here.
    dfdk = (loop_hz(80.0 * 1.001) - loop_hz(80.0 / 1.001)) / (80.0 * (1.001 - 1 / 1.001))
    assert res.stderr[key] == pytest.approx(0.01 / abs(dfdk), rel=1e-3)
    # The list element went back into its list.
    assert res.scenario.to_dict()["controller"]["servo"]["stiffness"] == [4e3, res.estimate[key]]


# -- identifiability and bounds -------------------------------------------------------


def test_a_non_identifiable_pair_is_flagged_with_its_combination():
    meas, sigma = gauge_data(FREE, 0.01, 2)
    res = flexarm.identify(FREE, {E_KEY: (20e9, 200e9), "arm.link2.area_moment": (1e-11, 2e-10)},
                           data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    # The dynamics and the gauge see E I only: the product is fixed, the ratio not.
    assert res.condition_number > 1e3
    assert abs(res.correlation[0, 1]) > 0.999
    flagged = [w for w in res.warnings if "cannot separate" in w]
    assert flagged and E_KEY in flagged[0] and "arm.link2.area_moment" in flagged[0]
    weak = res.directions[0]
    assert weak[E_KEY] == pytest.approx(-weak["arm.link2.area_moment"], abs=0.02)
    ei = res.estimate[E_KEY] * res.estimate["arm.link2.area_moment"]
    assert ei == pytest.approx(70e9 * 4.77e-11, rel=0.02)
    # A well-posed pair is not flagged.
    ok = flexarm.identify(FREE, BOUNDS, data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    assert ok.condition_number < 10 and not [w for w in ok.warnings if "cannot separate" in w]


def test_fewer_residuals_than_parameters_leave_a_direction_undetermined():
    # One frequency cannot fix E and the tip mass both: the missing singular value
    # is a zero, not a direction left out of the covariance.
    f0 = float(flexarm.Model(FREE).linearize([0, 0, 0, 0], [0] * 4, [0, 0], locked=(True, True))["frequencies_hz"][0])
    res = flexarm.identify(FREE, {E_KEY: (10e9, 300e9), "arm.link2.tip_mass": (0.005, 0.1)},
                           modes=[{"hz": 1.05 * f0, "sigma_hz": 0.01 * f0, "locked": (True, True)}])
    assert res.condition_number == math.inf and res.singular_values[-1] == 0
    assert all(se / abs(res.estimate[k]) > 1e3 for k, se in res.stderr.items())
    assert any("cannot separate" in w and E_KEY in w and "tip_mass" in w for w in res.warnings)


def test_a_parameter_at_its_bound_is_flagged():
    meas, sigma = gauge_data(FREE, 0.01, 4)
    res = flexarm.identify(FREE.replace({Z_KEY: 0.06}), {Z_KEY: (0.05, 0.2)},
                           data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    assert res.estimate[Z_KEY] == pytest.approx(0.05, rel=1e-6)
    assert any(Z_KEY in w and "lower bound" in w for w in res.warnings)
    # A prediction there differences on the inside only: the parameter itself
    # comes back with its own standard error.
    seen = []
    pred = res.predict(lambda v: seen.append(v[Z_KEY]) or v[Z_KEY])
    assert min(seen) >= 0.05
    assert pred["value"][0] == res.estimate[Z_KEY]
    assert pred["stderr"][0] == pytest.approx(res.stderr[Z_KEY], rel=1e-3)


def test_residuals_larger_than_the_given_noise_are_reported():
    meas, sigma = gauge_data(FREE, 0.05, 6)
    res = flexarm.identify(FREE, BOUNDS, data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma / 5}}])
    assert res.reduced_chi2 == pytest.approx(25, rel=0.3) and res.p_value < 1e-3
    assert any("larger than the given noise" in w for w in res.warnings)
    # absolute_sigma ignores it: the intervals are sqrt(25) times narrower.
    ab = flexarm.identify(FREE, BOUNDS, data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma / 5}}], absolute_sigma=True)
    assert ab.stderr[E_KEY] * math.sqrt(res.reduced_chi2) == pytest.approx(res.stderr[E_KEY], rel=1e-3)


# -- bad input ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"arm.link2.youngs_modulu": (1e9, 1e11)}, "youngs_modulu"),
        ({E_KEY: (2e11, 1e10)}, re.escape(f"params['{E_KEY}']") + ".*low < high"),
        ({E_KEY: (1e9, math.inf)}, re.escape(f"params['{E_KEY}']")),
        ({E_KEY: (80e9, 90e9)}, re.escape(f"params['{E_KEY}']") + ".*outside the bounds"),
        ({"arm.link2.density": {"bounds": (-1.0, 5000.0), "scale": "log"}}, "arm.link2.density.*log scale needs low > 0"),
        ({Z_KEY: (-0.1, 0.5)}, re.escape(f"params['{Z_KEY}']") + ".*refused by the scenario"),
        ({"arm.joint_damping[5]": (0.0, 1.0)}, "joint_damping.*element 5"),
        ({}, "non-empty"),
    ],
)
def test_a_bad_key_or_bound_raises_naming_it(params, match):
    meas, sigma = gauge_data(FREE, 0.01, 0)
    with pytest.raises(ValueError, match=match):
        flexarm.identify(FREE, params, data=[{"measured": meas}])


@pytest.mark.parametrize(
    ("experiment", "match"),
    [
        ({"measured": {"t": [0.0, 0.1], "strain_gauge_angl": [0.0, 0.0]}}, "unknown column 'strain_gauge_angl'"),
        ({"measured": {"t": [0.0, 0.1]}}, "no channel"),
        ({"measured": {"t": [0.1, 0.0], "theta_1": [0.0, 0.0]}}, "increasing"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0]}}, r"\['theta_1'\].*as long as 't'"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0, 0.0]}, "noise": {"theta_1": 0.0}}, r"\['noise'\]\['theta_1'\]"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0, 0.0]}, "noise": {"theta_2": 1.0}}, r"\['noise'\].*theta_2"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0, 0.0]}, "noisy": {}}, "unknown key.*noisy"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0, 0.0]}, "gains": {"theta_1": "g"}}, r"'g' is not one of the parameters"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0, 0.0]}, "torques": [[0.0, 1.0]]}, r"\['torques'\].*\(N, 3\)"),
        ({"measured": {"t": [0.0, 0.1], "theta_1": [0.0, 0.0]}, "windows": [(0.5, 0.6)]}, "no sample"),
    ],
)
def test_bad_data_raises_naming_the_experiment_and_the_column(experiment, match):
    with pytest.raises(ValueError, match="data\\[0\\].*" + match):
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)}, data=[experiment])


def test_bad_modal_targets_and_options_raise():
    with pytest.raises(ValueError, match=r"modes\[0\].*sigma_hz"):
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)}, modes=[{"hz": 5.0}])
    with pytest.raises(ValueError, match=r"modes\[0\].*sigma_zeta"):
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)}, modes=[{"hz": 5.0, "sigma_hz": 0.1, "zeta": 0.1}])
    with pytest.raises(ValueError, match="absolute_sigma=True needs a noise level"):
        meas, _ = gauge_data(FREE, 0.01, 0)
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)}, data=[{"measured": meas}], absolute_sigma=True)
    with pytest.raises(ValueError, match="nothing to fit"):
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)})


def test_without_scipy_the_import_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "scipy", None)
    monkeypatch.setitem(sys.modules, "scipy.optimize", None)
    with pytest.raises(ImportError, match=re.escape("flexarm[identify]")):
        flexarm.identify(FREE, {E_KEY: (20e9, 200e9)}, modes=[{"hz": 5.0, "sigma_hz": 0.1}])


# -- executors ------------------------------------------------------------------------


def executor_problem():
    meas, sigma = gauge_data(FREE, 0.01, 9)
    start = FREE.replace({E_KEY: 60e9, Z_KEY: 0.01})
    return start, [{"measured": meas, "noise": {"strain_gauge_angle": sigma}},
                   {"measured": meas, "noise": {"strain_gauge_angle": 2 * sigma}, "windows": [(0.0, 0.3)]}]


def same_numbers(a, b):
    assert a.estimate == b.estimate and a.stderr == b.stderr and a.ci95 == b.ci95 and a.nfev == b.nfev
    np.testing.assert_array_equal(a.jacobian, b.jacobian)


def test_threads_and_a_process_pool_give_the_same_bits():
    start, data = executor_problem()
    ref = flexarm.identify(start, BOUNDS, data=data)
    with cf.ThreadPoolExecutor(2) as pool:
        same_numbers(flexarm.identify(start, BOUNDS, data=data, executor=pool), ref)
    with cf.ProcessPoolExecutor(2) as pool:
        same_numbers(flexarm.identify(start, BOUNDS, data=data, executor=pool), ref)


def test_a_dask_cluster_gives_the_same_bits():
    distributed = pytest.importorskip("distributed")
    start, data = executor_problem()
    ref = flexarm.identify(start, BOUNDS, data=data)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster, \
            distributed.Client(cluster, timeout=60) as client:
        same_numbers(flexarm.identify(start, BOUNDS, data=data, executor=client), ref)


# -- profiles, predictions, the identified scenario ------------------------------------


def test_the_profile_interval_agrees_with_the_linearised_one_on_a_near_linear_problem():
    meas, sigma = gauge_data(FREE, 0.01, 8)
    res = flexarm.identify(FREE, BOUNDS, data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    pr = res.profile(E_KEY, n=9)
    i = int(np.argmin(pr["chi2"]))
    assert pr["chi2"][i] >= res.chi2 - 1e-6 * res.chi2
    lo, hi = pr["interval"]
    wlo, whi = res.ci95[E_KEY]
    assert lo == pytest.approx(wlo, rel=3e-3) and hi == pytest.approx(whi, rel=3e-3)
    # The other parameter moved with it (refitted, not held).
    zs = [o[Z_KEY] for o in pr["others"]]
    assert max(zs) > min(zs)


def test_a_prediction_carries_the_delta_method_interval():
    f0 = float(flexarm.Model(FREE).linearize([0, 0, 0, 0], [0] * 4, [0, 0], locked=(True, True))["frequencies_hz"][0])
    res = flexarm.identify(FREE, {E_KEY: (10e9, 300e9)},
                           modes=[{"hz": 1.05 * f0, "sigma_hz": 0.02 * f0, "locked": (True, True)}], absolute_sigma=True)

    def second_mode(values):
        sc = FREE.replace({E_KEY: values[E_KEY]})
        return flexarm.Model(sc).linearize([0, 0, 0, 0], [0] * 4, [0, 0], locked=(True, True))["frequencies_hz"][1]

    pred = res.predict(second_mode)
    f1 = float(flexarm.Model(FREE).linearize([0, 0, 0, 0], [0] * 4, [0, 0], locked=(True, True))["frequencies_hz"][1])
    # f2 is proportional to sqrt(E) too: f2 = 1.05 f1 with the relative error of f1, 2 %.
    assert pred["value"][0] == pytest.approx(1.05 * f1, rel=1e-7)
    assert pred["stderr"][0] == pytest.approx(0.02 * f1, rel=1e-4)


def test_to_toml_is_the_scenario_with_the_estimates():
    meas, sigma = gauge_data(FREE, 0.01, 1)
    res = flexarm.identify(FREE, BOUNDS, data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    back = flexarm.Scenario.from_toml(res.to_toml()).to_dict()["arm"]["link2"]
    assert back["youngs_modulus"] == res.estimate[E_KEY] and back["damping_ratio"] == res.estimate[Z_KEY]
    assert "arm.link2.youngs_modulus" in res.summary() and repr(res).startswith("IdentifyResult(")


def test_a_builder_and_list_elements_are_parameters():
    meas, sigma = gauge_data(FREE.replace({"arm.joint_damping": [0.0, 0.02]}), 0.01, 12)

    def build(v):
        return FREE.replace({"arm.joint_damping": [0.0, v["b2"]], E_KEY: v["E"]})

    res = flexarm.identify(build, {"b2": {"bounds": (0.001, 0.2), "initial": 0.05}, "E": {"bounds": (20e9, 200e9), "initial": 60e9}},
                           data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    res2 = flexarm.identify(FREE, {"arm.joint_damping[1]": {"bounds": (0.001, 0.2), "initial": 0.05},
                                   E_KEY: {"bounds": (20e9, 200e9), "initial": 60e9}},
                            data=[{"measured": meas, "noise": {"strain_gauge_angle": sigma}}])
    assert res.estimate["b2"] == pytest.approx(res2.estimate["arm.joint_damping[1]"], rel=1e-12)
    lo, hi = res.ci95["b2"]
    assert lo <= 0.02 <= hi


def test_the_guides_examples_run_as_pasted(monkeypatch):
    monkeypatch.chdir(ROOT)
    text = (ROOT / "docs" / "identify.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    ns: dict = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/identify.md, python block {i + 1}", "exec"), ns)
    res = ns["res"]
    for k, v in TRUE.items():
        lo, hi = res.ci95[k]
        assert lo <= v <= hi
    # The printed table is the one the guide shows.
    assert f"{res.estimate[E_KEY]:13.6g}".strip() in text
    fit = ns["fit"]
    assert fit.estimate[E_KEY] / 70e9 == pytest.approx(1.1025, rel=1e-6)
    assert fit.stderr[E_KEY] / fit.estimate[E_KEY] == pytest.approx(2 * 0.01 / 1.05, rel=1e-4)
    assert ns["pred"]["stderr"][0] > 0
    lo, hi = ns["prof"]["interval"]
    assert lo == pytest.approx(res.ci95[E_KEY][0], rel=3e-3) and hi == pytest.approx(res.ci95[E_KEY][1], rel=3e-3)
