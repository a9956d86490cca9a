//! Geometric stiffening of link 2 (`arm.link2.geometric_stiffening`,
//! docs/model.md "Geometric stiffening"): the Southwell check on a uniform clamped
//! cantilever spun about its root, its convergence in the number of modes, the
//! spurious softening of the linear model without it, energy conservation of free
//! motion with it, and the consistency of the Hamiltonian's gradient with H.
//!
//! The spinning cantilever: joint 1 locked at rest (joint 2 fixed in space, so the
//! rotation axis is the clamp: zero hub radius), joint 2 spinning freely at the
//! steady rate Omega on a hub of inertia J_h much larger than the beam's (1e6 of
//! it: the hub's rate barely moves, the beam is clamped to 1e-6), linearised about
//! the steady spin `q = 0, theta2_dot = Omega` (an exact steady state).

use flexarm_core::analysis::linearize_locked;
use flexarm_core::beam::Boundary;
use flexarm_core::integrate::{IntegratorKind, IntegratorOptions};
use flexarm_core::model::{ArmParams, Data, Model};
use flexarm_core::sim::Simulator;

/// Southwell coefficient of the first flapwise (out-of-plane) mode of a uniform
/// clamped-free Euler-Bernoulli beam, zero hub radius: `omega^2 ~ omega_0^2 + K1
/// Omega^2` (Wright, Smith, Thresher and Wang 1982; Hodges and Rutkowski 1981).
/// In the plane of rotation (this arm's plane) the centrifugal softening `-Omega^2`
/// of the lateral motion adds: `S = K1 - 1`.
const K1_PUBLISHED: f64 = 1.1933;

/// The uniform cantilever (no tip mass, clamped-free shapes) on a heavy hub.
fn cantilever(modes: usize, stiffening: bool) -> Model {
    let mut p = ArmParams::choi1998(modes);
    p.link2.tip_mass = 0.0;
    p.link2.boundary = Boundary::ClampedFree;
    let b = &p.link2;
    p.hub_inertia = 1e6 * b.beam_mass() * b.length * b.length / 3.0;
    p.geometric_stiffening = stiffening;
    Model::new(p).unwrap()
}

/// Lowest beam frequency (rad/s) of the cantilever spinning at `omega` rad/s
/// about joint 2, or None when no oscillatory pair is left (buckled).
fn spinning_frequency(m: &Model, omega: f64) -> Option<f64> {
    let d = m.dof();
    let a = vec![0.0; d];
    let mut ad = vec![0.0; d];
    ad[1] = omega;
    let lin = linearize_locked(m, &a, &ad, [0.0; 2], [true, false]).unwrap();
    lin.oscillatory
        .first()
        .map(|o| o.frequency_hz * 2.0 * std::f64::consts::PI)
}

/// Southwell's coefficient from its definition, independently of the model:
/// `K1 = int N phi'^2 dx / int rho A phi^2 dx` with the exact first clamped-free
/// mode `phi = cosh bx - cos bx - sigma (sinh bx - sin bx)` and the axial load
/// `N = rho A (l^2 - x^2) / 2` (dimensionless, l = 1, rho A = 1), by composite
/// Simpson on 20000 panels. First-order perturbation of the eigenvalue in Omega^2,
/// so this is `d omega^2 / d Omega^2` at Omega = 0 for the flapwise problem.
fn southwell_k1_from_the_exact_mode() -> f64 {
    let bl: f64 = 1.875_104_068_711_961;
    let sigma = (bl.sinh() - bl.sin()) / (bl.cosh() + bl.cos());
    let phi =
        |x: f64| (bl * x).cosh() - (bl * x).cos() - sigma * ((bl * x).sinh() - (bl * x).sin());
    let dphi = |x: f64| {
        bl * ((bl * x).sinh() + (bl * x).sin() - sigma * ((bl * x).cosh() - (bl * x).cos()))
    };
    let simpson = |f: &dyn Fn(f64) -> f64| {
        let n = 20000;
        let h = 1.0 / n as f64;
        (0..=n)
            .map(|i| {
                f(i as f64 * h)
                    * if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    }
            })
            .sum::<f64>()
            * h
            / 3.0
    };
    simpson(&|x| 0.5 * (1.0 - x * x) * dphi(x).powi(2)) / simpson(&|x| phi(x).powi(2))
}

#[test]
fn southwell_coefficient_of_the_spinning_cantilever() {
    let k1 = southwell_k1_from_the_exact_mode();
    println!("K1 from the exact mode: {k1:.6} (published {K1_PUBLISHED})");
    assert!((k1 - K1_PUBLISHED).abs() < 1e-4, "{k1}");
    let s_published = K1_PUBLISHED - 1.0;

    let m = cantilever(6, true);
    // omega_0 at zero spin on the same hub (within 1e-6 of the clamped beam's;
    // measured, so that the hub's share does not enter S at low spin).
    let w0 = spinning_frequency(&m, 0.0).unwrap();
    assert!((m.natural_frequencies()[0] - w0).abs() < 1e-5 * w0);
    // S(Omega) = (omega^2 - omega_0^2) / Omega^2 over Omega up to 3 omega_0.
    let mut prev_s = f64::INFINITY;
    let mut prev_w = w0;
    for r in [0.05, 0.25, 0.5, 1.0, 2.0, 3.0] {
        let om = r * w0;
        let w = spinning_frequency(&m, om).unwrap();
        let s = (w * w - w0 * w0) / (om * om);
        println!("stiffened: Omega/omega0 = {r:4}: omega1/omega0 = {:.6}, S = {s:.5} (S + 1 = {:.5}, K1 {K1_PUBLISHED})", w / w0, s + 1.0);
        // The frequency rises with the spin rate.
        assert!(w > prev_w, "{w} after {prev_w}");
        // Southwell's form is a Rayleigh quotient with the non-rotating mode: an
        // upper bound of omega^2, exact as Omega -> 0, so S falls from S(0).
        assert!(s < prev_s && s <= s_published + 2e-3, "S {s} at {r}");
        // Above, the mode stiffens and S (+1, the flapwise coefficient's share)
        // stays within 6 % of K1 up to 3 omega_0 (the flapwise exact frequency
        // at Omega = 10.5 sqrt(EI / rho A l^4) is 2.5 % below Southwell's form).
        assert!(
            ((s + 1.0) - K1_PUBLISHED).abs() < 0.06 * K1_PUBLISHED,
            "S {s} at {r}"
        );
        if r <= 0.05 {
            // The slope at low spin is the Southwell coefficient.
            assert!(
                (s - s_published).abs() < 0.01 * s_published,
                "S {s} vs {s_published}"
            );
            assert!(
                (s - (k1 - 1.0)).abs() < 2e-4,
                "S {s} vs the exact mode's {}",
                k1 - 1.0
            );
        }
        prev_s = s;
        prev_w = w;
    }
}

/// `arm.link2.axial_shortening` contains the Southwell term: on the spinning
/// cantilever (joint 1 locked at rest, so joint 2 does not move and the terms of
/// joint 2's own motion vanish) it gives the frequencies of `geometric_stiffening`
/// to rounding, and so the same Southwell coefficient; both set are the new key.
#[test]
fn the_axial_shortening_recovers_the_southwell_coefficient() {
    let k1 = southwell_k1_from_the_exact_mode();
    let axial = |both: bool| {
        let mut p = cantilever(6, both).params;
        p.axial_shortening = true;
        Model::new(p).unwrap()
    };
    let (gs, ax, both) = (cantilever(6, true), axial(false), axial(true));
    let w0 = spinning_frequency(&ax, 0.0).unwrap();
    for r in [0.05, 0.5, 1.0, 3.0] {
        let om = r * w0;
        let (wg, wa, wb) = (spinning_frequency(&gs, om).unwrap(), spinning_frequency(&ax, om).unwrap(), spinning_frequency(&both, om).unwrap());
        let s = (wa * wa - w0 * w0) / (om * om);
        println!("axial_shortening: Omega/omega0 = {r:4}: omega1/omega0 = {:.6}, S = {s:.5}; geometric_stiffening {:.6}", wa / w0, wg / w0);
        assert!((wa - wg).abs() < 1e-9 * w0, "{wa} vs geometric_stiffening {wg}");
        assert_eq!(wa, wb, "both keys are axial_shortening alone");
        if r <= 0.05 {
            assert!((s - (k1 - 1.0)).abs() < 2e-4, "S {s} vs the exact mode's {}", k1 - 1.0);
        }
    }
}

#[test]
fn without_stiffening_the_linear_model_softens_as_omega0_squared_minus_omega_squared() {
    let m = cantilever(4, false);
    let w0 = m.natural_frequencies()[0];
    for r in [0.25, 0.5, 0.9] {
        let om = r * w0;
        let w = spinning_frequency(&m, om).unwrap();
        println!(
            "linear: Omega/omega0 = {r}: omega1/omega0 = {:.6}, closed form {:.6}",
            w / w0,
            (1.0 - r * r).sqrt()
        );
        assert!(w < w0);
        assert!((w * w - (w0 * w0 - om * om)).abs() < 1e-5 * w0 * w0, "{w}");
    }
    // Past omega_0 the spinning beam "buckles": no oscillatory beam pair is left
    // (a real positive eigenvalue), whereas the stiffened one keeps vibrating.
    let om = 1.5 * w0;
    let d = m.dof();
    let mut ad = vec![0.0; d];
    ad[1] = om;
    let lin = linearize_locked(&m, &vec![0.0; d], &ad, [0.0; 2], [true, false]).unwrap();
    assert!(
        lin.eigenvalues
            .iter()
            .any(|&(re, im)| im == 0.0 && re > 0.1 * w0),
        "{:?}",
        lin.eigenvalues
    );
    assert!(spinning_frequency(&cantilever(4, true), om).unwrap() > w0);
}

#[test]
fn southwell_coefficient_converges_in_the_number_of_modes() {
    // S at Omega = 0.05 omega_0 by mode count (clamped-free shapes, the table in
    // docs/model.md): one mode already has the first mode exact (the Rayleigh
    // quotient K1 - 1); more modes lower it slightly (Ritz: the rotating mode
    // shape adapts).
    let s_published = K1_PUBLISHED - 1.0;
    let mut table = Vec::new();
    for n in [1, 2, 3, 4, 6, 8] {
        let m = cantilever(n, true);
        let w0 = spinning_frequency(&m, 0.0).unwrap();
        let om = 0.05 * w0;
        let s = {
            let w = spinning_frequency(&m, om).unwrap();
            (w * w - w0 * w0) / (om * om)
        };
        let s3 = {
            let w = spinning_frequency(&m, 3.0 * w0).unwrap();
            (w * w - w0 * w0) / (9.0 * w0 * w0)
        };
        println!("modes {n}: S(0.05 omega0) = {s:.6}, S(3 omega0) = {s3:.6}");
        table.push((n, s, s3));
    }
    // Converged: 6 and 8 modes agree to 1e-5 at low spin and to 5e-4 (0.4 %) at
    // 3 omega_0, where the rotating shape departs most from the static modes.
    let (_, s6, s36) = table[table.len() - 2];
    let (_, s8, s38) = table[table.len() - 1];
    assert!(
        (s6 - s8).abs() < 1e-5 && (s36 - s38).abs() < 5e-4,
        "{table:?}"
    );
    assert!((s8 - s_published).abs() < 0.01 * s_published, "{s8}");
    // Ritz from above: more modes never raise the frequency.
    for w in table.windows(2) {
        assert!(
            w[1].1 <= w[0].1 + 1e-6 && w[1].2 <= w[0].2 + 1e-6,
            "{table:?}"
        );
    }
}

#[test]
fn stiffened_free_motion_conserves_the_hamiltonian() {
    // The whole arm, both joints free, link 2 spinning fast (a few times its first
    // frequency per radian... ~90 rad/s vs omega_1 = 34 rad/s) and vibrating.
    let mut p = ArmParams::choi1998(3);
    p.geometric_stiffening = true;
    p.link2.tip_inertia = 1e-5;
    let model = Model::new(p).unwrap();
    let (a, ad) = (
        vec![0.3, 0.2, 2e-3, -1e-4, 1e-5],
        vec![10.0, 80.0, 0.0, 5e-2, 0.0],
    );
    let opts = IntegratorOptions {
        rtol: 1e-11,
        atol: 1e-14,
        dt: 0.01,
        ..Default::default()
    };
    let mut sim = Simulator::from_parts(
        model.clone(),
        IntegratorKind::Rk45,
        &opts,
        &a,
        &ad,
        2.0,
        0.01,
        0.01,
    )
    .unwrap();
    sim.run().unwrap();
    let e = &sim.log().energy;
    let drift = e
        .iter()
        .map(|x| ((x - e[0]) / e[0]).abs())
        .fold(0.0, f64::max);
    println!("stiffened, rk45 rtol 1e-11 atol 1e-14: H0 = {:.6} J, max |H - H0| / H0 over 2 s = {drift:.3e}", e[0]);
    assert!(drift < 1e-9, "{drift:e}");
    // The stiffening is in the energy: the same state has a different H without it.
    let mut q = ArmParams::choi1998(3);
    q.link2.tip_inertia = 1e-5;
    let plain = Model::new(q).unwrap();
    let h = |m: &Model| {
        let mut data = Data::new(m);
        let mut p = vec![0.0; 5];
        m.momentum_into(&mut data, &a, &ad, &mut p).unwrap();
        m.hamiltonian(&mut data, &a, &p).unwrap()
    };
    // T differs by -1/2 Omega^2 q^T G q.
    let om = ad[0] + ad[1];
    let qgq: f64 = (0..3)
        .map(|i| {
            (0..3)
                .map(|j| a[2 + i] * model.beam.g[i * 3 + j] * a[2 + j])
                .sum::<f64>()
        })
        .sum();
    let dh = h(&model) - h(&plain);
    println!(
        "H(stiffened) - H(plain) = {dh:.6e} J, -1/2 Omega^2 q^T G q = {:.6e} J",
        -0.5 * om * om * qgq
    );
    assert!((dh + 0.5 * om * om * qgq).abs() < 1e-9 * qgq * om * om);
}

#[test]
fn stiffened_hamiltonian_gradient_matches_differences_of_h() {
    let mut p = ArmParams::choi1998(3);
    p.geometric_stiffening = true;
    let m = Model::new(p).unwrap();
    let a = [0.3, 0.9, 3e-3, -4e-4, 1e-4];
    let mut data = Data::new(&m);
    let mut pm = vec![0.0; 5];
    m.momentum_into(&mut data, &a, &[2.0, 40.0, 0.1, -0.3, 0.2], &mut pm)
        .unwrap();
    let (mut ga, mut gp) = (vec![0.0; 5], vec![0.0; 5]);
    m.hamiltonian_gradient_into(&mut data, &a, &pm, &mut ga, &mut gp)
        .unwrap();
    for k in 0..5 {
        let h = if k < 2 { 1e-5 } else { 1e-7 };
        let (mut ap, mut am) = (a.to_vec(), a.to_vec());
        ap[k] += h;
        am[k] -= h;
        let fd = (m.hamiltonian(&mut data, &ap, &pm).unwrap()
            - m.hamiltonian(&mut data, &am, &pm).unwrap())
            / (2.0 * h);
        println!("dH/da_{k}: {:.9e} vs difference {fd:.9e}", ga[k]);
        assert!(
            (ga[k] - fd).abs() < 1e-6 * ga[k].abs().max(1.0),
            "k {k}: {} vs {fd}",
            ga[k]
        );
    }
}
