//! The model's range of validity (`deflection_ratio_max`, `sim.deflection_warn`,
//! `beyond_linear_range`), checked against beam theory and known runs: a static
//! tip load P on the modal beam deflects its tip by P l^3 / (3 E I) as the mode
//! count grows; the paper case stays within a tenth of the link length; a law
//! known to bend the beam by 127 mm (pd on the paper's circle, docs/comparison.md)
//! is flagged; a flexible link 1 past the bound is named.

use flexarm::batch::{evaluate, MetricValue, METRIC_NAMES};
use flexarm::linalg::{cholesky_in_place, cholesky_solve_in_place};
use flexarm::metrics::DeflectionMonitor;
use flexarm::model::{ArmParams, Model};
use flexarm::Scenario;

fn example(name: &str, edits: &[(&str, toml::Value)]) -> Scenario {
    let sc = Scenario::load(format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let edits: Vec<(String, toml::Value)> = edits.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    sc.replace(&edits).unwrap()
}

/// The static equilibrium of link 2's modes under a tip load P (N): the stiffness
/// K q = P phi(l) (the Ritz solution of 1/2 q^T K q - P w(l) on the modes), placed
/// in a state of the paper's arm with `modes` modes.
fn statically_loaded(modes: usize, p: f64) -> (Model, Vec<f64>) {
    let model = Model::new(ArmParams::choi1998(modes)).unwrap();
    let beam = &model.beam;
    let mut k = beam.k.clone();
    assert!(cholesky_in_place(&mut k, modes));
    let mut q: Vec<f64> = beam.tip.iter().map(|phi| p * phi).collect();
    cholesky_solve_in_place(&k, modes, &mut q);
    let mut a = vec![0.4, 0.9];
    a.extend(q);
    (model, a)
}

#[test]
fn a_static_tip_load_deflects_the_tip_by_p_l3_over_3_ei_as_the_modes_converge() {
    let p = 0.5;
    let arm = ArmParams::choi1998(1).link2;
    let (l, ei) = (arm.length, arm.youngs_modulus * arm.area_moment);
    // Euler-Bernoulli cantilever, tip load: w(l) = P l^3 / (3 E I).
    let exact = p * l.powi(3) / (3.0 * ei) / l;
    let mut errors = vec![];
    for modes in 1..=8 {
        let (model, a) = statically_loaded(modes, p);
        let mut m = DeflectionMonitor::new(&model, 0.1);
        m.observe(&model, &a);
        let ratio = m.ratio_max();
        assert_eq!(m.link(), 2);
        // The Ritz solution is stiffer than the beam: it converges from below.
        assert!(ratio <= exact * (1.0 + 1e-12), "{modes} modes: {ratio} > {exact}");
        errors.push((exact - ratio) / exact);
    }
    // One mode holds about 98.5 % of the tip flexibility (the error of the series
    // sum_j phi_j(l)^2 / K_jj falls about as n^-3 with the modes' K_jj ~ j^4): a
    // per cent or two with one mode, under 1e-5 with eight.
    assert!(errors[0] > 1e-3 && errors[0] < 0.05, "{errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < w[0], "not converging: {errors:?}");
    }
    assert!(errors[7] < 1e-5 && errors[3] / errors[7] > 8.0, "{errors:?}");
    // The bound: the load that puts the tip at a tenth of the length is flagged,
    // the one just under is not.
    let p_warn = 0.1 * 3.0 * ei / l.powi(2);
    for (load, beyond) in [(1.05 * p_warn, true), (0.95 * p_warn, false)] {
        let (model, a) = statically_loaded(8, load);
        let mut m = DeflectionMonitor::new(&model, 0.1);
        m.observe(&model, &a);
        assert_eq!(m.beyond_linear_range(), beyond, "P = {load} N: ratio {}", m.ratio_max());
    }
}

#[test]
fn the_paper_case_stays_within_the_linear_range() {
    // The realisable Hamiltonian law on the paper's circle: a 31.9 mm peak on a
    // 0.5 m link (docs/comparison.md), 6 % of its length. Through the impact
    // (first touch 3.64 s) and the settling.
    let sc = example("choi1998.toml", &[("sim.duration", toml::Value::Float(5.0))]);
    let out = evaluate(&sc, true);
    assert!(out.ok(), "{:?}", out.error);
    let m = &out.metrics.metrics;
    let ratio = m.deflection_ratio_max.unwrap();
    assert_eq!((m.deflection_ratio_link, m.beyond_linear_range), (Some(2), Some(false)));
    // The monitor reads the state at every period end (1 ms); the log's rows (500 Hz,
    // every other period end) are among those states: at most its peak, and near it.
    let log = out.log.unwrap();
    let logged = log.tip_deflection.iter().fold(0.0_f64, |p, d| p.max(d.abs())) / 0.5;
    assert!(ratio >= logged * (1.0 - 1e-12) && ratio < logged * 1.01, "monitor {ratio}, log rows {logged}");
    assert!(ratio > 0.05 && ratio < 0.1, "{ratio}");
}

#[test]
fn a_run_known_to_bend_past_a_tenth_of_the_link_is_flagged() {
    // pd on the paper's circle hits the surface at 0.21 s with the arm still
    // swinging (docs/comparison.md, case 1): the beam bends by some 85 mm, a sixth
    // of the 0.5 m link, where the baselines that approach slowly stay near 30 mm.
    let sc = example("choi1998.toml", &[("controller.kind", toml::Value::String("pd".into()))]);
    let out = evaluate(&sc, false);
    assert!(out.ok(), "{:?}", out.error);
    let m = &out.metrics.metrics;
    let ratio = m.deflection_ratio_max.unwrap();
    let logged = m.tip_deflection_peak_mm.unwrap() * 1e-3 / 0.5;
    assert!(ratio >= logged * (1.0 - 1e-12) && ratio < logged * 1.01, "monitor {ratio}, log rows {logged}");
    assert!(ratio > 0.15 && ratio < 0.3, "{ratio}");
    assert_eq!((m.deflection_ratio_link, m.beyond_linear_range), (Some(2), Some(true)));
    // The sweep row says so too.
    let values = out.metrics.values();
    let at = |name: &str| values[METRIC_NAMES.iter().position(|n| *n == name).unwrap()];
    assert_eq!(at("beyond_linear_range"), MetricValue::Bool(true));
    assert_eq!(at("deflection_ratio_max"), MetricValue::Float(ratio));
    // A threshold above it: the same run within the (looser) bound.
    let loose = sc.replace(&[("sim.deflection_warn".into(), toml::Value::Float(0.3))]).unwrap();
    assert_eq!(evaluate(&loose, false).metrics.metrics.beyond_linear_range, Some(false));
}

#[test]
fn bad_thresholds_are_refused_naming_the_key() {
    let sc = example("choi1998.toml", &[]);
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let e = sc.replace(&[("sim.deflection_warn".into(), toml::Value::Float(bad))]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("sim.deflection_warn"), "{bad}: {e}");
        assert!(e.message.contains("ratio > 0"), "{e}");
    }
    let e = sc.replace(&[("sim.deflection_warn".into(), toml::Value::String("a tenth".into()))]).unwrap_err();
    assert!(e.to_string().contains("deflection_warn"), "{e}");
}

#[test]
fn with_two_flexible_links_each_is_monitored_and_the_larger_named() {
    let sc = example("two-flexible-links.toml", &[]);
    let model = sc.model().unwrap();
    let (n1, n2) = (model.link1_modes(), model.link2_modes());
    assert!(n1 > 0);
    let beam1 = model.link1_beam().unwrap();
    let (l1, l2) = (model.params.link1.length, model.params.link2.length);
    let mut a = vec![0.0; model.dof()];
    // Link 1 bent to 0.15 l1 by its first mode, link 2 to 0.05 l2.
    a[2] = 0.15 * l1 / beam1.tip[0];
    a[2 + n1] = 0.05 * l2 / model.beam.tip[0];
    let mut m = DeflectionMonitor::new(&model, sc.file.sim.deflection_warn());
    m.observe(&model, &a);
    let [r1, r2] = m.ratios();
    assert!((r1 - 0.15).abs() < 1e-12 && (r2 - 0.05).abs() < 1e-12, "{r1} {r2}");
    assert_eq!((m.link(), m.beyond_linear_range()), (1, true));
    assert!(m.warning().unwrap().contains("link 1"));
    // Link 2 alone past it.
    a[2] = 0.0;
    a[2 + n1] = -0.12 * l2 / model.beam.tip[0];
    let mut m = DeflectionMonitor::new(&model, 0.1);
    m.observe(&model, &a);
    assert_eq!((m.link(), m.beyond_linear_range()), (2, true));
    assert!(n2 > 0);
    // And a short run of the example reports both links' monitor.
    let run = evaluate(&sc.replace(&[("sim.duration".into(), toml::Value::Float(0.5))]).unwrap(), false);
    assert!(run.ok(), "{:?}", run.error);
    let d = run.metrics.stats.unwrap().deflection;
    assert!(d.link1_flexible && d.peak_m[0] > 0.0 && d.peak_m[1] > 0.0, "{d:?}");
}
