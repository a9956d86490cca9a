//! The strain-gauge deflection angle `theta_sg = ((l - x_g)/3) w''(x_g)` of link 2
//! (`Model::strain_gauge_angle`) against physics: a static tip force F on the
//! clamped beam, solved in the modes (`K q = phi(l) F`), against the cantilever's
//! closed form `w''(x) = F (l - x) / EI` (so a gauge at the clamp reads
//! `F l^2 / (3 EI) = w(l) / l`), its convergence as modes are added, and the mode
//! shapes' curvature against finite differences of the shapes themselves.

use flexarm_core::beam::Boundary;
use flexarm_core::model::{ArmParams, Model};

fn model(n: usize, x_g: f64, boundary: Boundary) -> Model {
    let mut p = ArmParams::choi1998(n);
    p.gauge_position = x_g;
    p.link2.boundary = boundary;
    Model::new(p).unwrap()
}

/// Modal amplitudes of the static equilibrium under a tip force F (N) normal to
/// the undeformed link: `K q = phi(l) F`, solved densely here.
fn static_tip_load(m: &Model, f: f64) -> Vec<f64> {
    let n = m.beam.len();
    let k = nalgebra::DMatrix::from_row_slice(n, n, &m.beam.k);
    let rhs = nalgebra::DVector::from_iterator(n, m.beam.tip.iter().map(|p| p * f));
    k.lu().solve(&rhs).unwrap().iter().copied().collect()
}

fn ei(m: &Model) -> f64 {
    m.params.link2.youngs_modulus * m.params.link2.area_moment
}

/// `theta_sg` from the static equilibrium, with the joints at rest.
fn gauge_reading(m: &Model, f: f64) -> f64 {
    let q = static_tip_load(m, f);
    let mut a = vec![0.0, 0.0];
    a.extend_from_slice(&q);
    m.strain_gauge_angle(&a)
}

#[test]
fn a_static_tip_load_reads_the_cantilever_curvature() {
    let f = 0.5; // N: a tip deflection of about 1 cm on the paper's link
    for boundary in [Boundary::ClampedFree, Boundary::ClampedMass] {
        for x_g in [0.0, 0.05, 0.2] {
            let m = model(20, x_g, boundary);
            let l = m.params.link2.length;
            let exact = (l - x_g) / 3.0 * f * (l - x_g) / ei(&m);
            let got = gauge_reading(&m, f);
            let rel = (got - exact).abs() / exact;
            eprintln!("{boundary:?} x_g = {x_g}: theta_sg {got:.6e} rad, closed form {exact:.6e}, rel {rel:.2e}");
            // A tip force's curvature is a ramp, its modal series converges slowly
            // (measured with 20 modes: 5e-4 clamped-free, 7e-5 clamped-mass).
            assert!(
                rel < 1e-3,
                "{boundary:?} x_g = {x_g}: theta_sg {got} vs closed form {exact} (rel {rel:e})"
            );
            if x_g == 0.0 {
                // At the clamp the gauge reads the tip deflection as an angle.
                let w_l = m.beam.tip_deflection(&static_tip_load(&m, f));
                let tip_exact = f * l.powi(3) / (3.0 * ei(&m));
                // Deflection converges faster than curvature (measured: 5e-6 with 20
                // modes, for either boundary condition).
                assert!(
                    (w_l - tip_exact).abs() / tip_exact < 2e-5,
                    "tip deflection {w_l} vs {tip_exact}"
                );
            }
        }
    }
}

#[test]
fn the_gauge_reading_converges_to_the_closed_form_as_modes_are_added() {
    let f = 0.5;
    for x_g in [0.0, 0.1] {
        let mut errors = Vec::new();
        for n in [1, 2, 4, 8, 16] {
            let m = model(n, x_g, Boundary::ClampedFree);
            let l = m.params.link2.length;
            let exact = (l - x_g) / 3.0 * f * (l - x_g) / ei(&m);
            errors.push(((gauge_reading(&m, f) - exact) / exact).abs());
        }
        // Each doubling of the modes cuts the error (measured: by about 4 at the
        // clamp, 1/n^2), and one mode alone is off by percent.
        eprintln!("x_g = {x_g}: relative errors for 1, 2, 4, 8, 16 modes {errors:?}");
        for w in errors.windows(2) {
            assert!(
                w[1] < w[0],
                "x_g = {x_g}: errors {errors:?} do not decrease"
            );
        }
        assert!(
            errors[0] > 1e-2,
            "x_g = {x_g}: one mode already exact? {errors:?}"
        );
        let ratio = errors[3] / errors[4];
        assert!(
            ratio > 3.0,
            "x_g = {x_g}: 8 -> 16 modes cut the error by only {ratio} ({errors:?})"
        );
    }
}

#[test]
fn the_gauge_angle_is_the_curvature_of_the_deflection_shape() {
    // Independent recomputation: ((l - x_g)/3) times the central second difference of
    // w(x) = sum phi_j(x) q_j, for an arbitrary q.
    let m = model(4, 0.07, Boundary::ClampedMass);
    // The calibration's lever: the gauge-to-tip distance.
    let l = m.params.link2.length - 0.07;
    let q = [3e-3, -1e-3, 4e-4, -2e-4];
    let a = [0.3, -0.2, q[0], q[1], q[2], q[3]];
    let (x, h) = (0.07, 1e-4);
    let w = |x: f64| m.beam.deflection(x, &q);
    let fd = (w(x + h) - 2.0 * w(x) + w(x - h)) / (h * h);
    let got = m.strain_gauge_angle(&a);
    assert!(
        (got - l / 3.0 * fd).abs() < 1e-5 * (l / 3.0 * fd).abs().max(1e-3),
        "{got} vs {}",
        l / 3.0 * fd
    );
    let direct = l / 3.0 * m.beam.curvature(x, &q);
    assert!((got - direct).abs() <= 1e-14 * direct.abs(), "{got} vs {direct}");
    // Rigid joints do not strain the gauge.
    assert_eq!(m.strain_gauge_angle(&[1.0, 2.0, 0.0, 0.0, 0.0, 0.0]), 0.0);
}

#[test]
fn a_gauge_off_the_beam_is_refused() {
    for x_g in [0.5, 0.7, -0.01, f64::NAN] {
        let mut p = ArmParams::choi1998(2);
        p.gauge_position = x_g;
        let e = Model::new(p).unwrap_err().to_string();
        assert!(e.contains("arm.link2.gauge_position"), "{x_g}: {e}");
    }
}
