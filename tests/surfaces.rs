//! The rigid and compliant contact on surfaces other than the circle about joint 1
//! (a straight wall, an off-centre circle), frictionless: the free Hamiltonian is
//! conserved while the tip slides along a wall, and the compliant wall tends to the
//! rigid one as its stiffness grows.

use flexarm::constraint::{Shape, Side, Surface};
use flexarm::contact::{ContactLaw, Friction};
use flexarm::integrate::{IntegratorKind, IntegratorOptions};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::{Simulator, SurfaceContact};

/// The wall through the tip at `a` perpendicular to the tip's radius, free on the
/// far side from joint 1 (outward normal along the radius): a guide the tip rides
/// on from outside.
fn wall_through_tip(model: &Model, a: &[f64]) -> Surface {
    let p = model.tip_position(a);
    let r = p[0].hypot(p[1]);
    Surface { shape: Shape::Line { point: p, normal: [p[0] / r, p[1] / r] }, side: Side::Outside }
}

/// The arm at theta = [0.3, 1.2] rad, undeformed, spinning about joint 1 at `w`
/// rad/s: the tip starts along the wall through it (normal speed zero); its
/// free path curves towards joint 1, so the wall must push it outward.
fn spinning_on_a_wall(model: &Model, w: f64) -> (Surface, Vec<f64>, Vec<f64>) {
    let d = model.dof();
    let mut a = vec![0.0; d];
    a[0] = 0.3;
    a[1] = 1.2;
    let mut ad = vec![0.0; d];
    ad[0] = w;
    (wall_through_tip(model, &a), a, ad)
}

fn rigid(surface: Surface) -> Option<SurfaceContact> {
    Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.0 } })
}

/// The tip sliding along `surface` under zero torque, its modes settled first: a
/// run with heavily damped modes (damping ratio 0.7) from `a`, `ad` for
/// `settle` s, whose final state starts the returned undamped simulator (rk45,
/// tight tolerances). Started undeformed, the beam would ring about its loaded
/// shape with an amplitude as large as the load and lift the tip off.
fn settled_slider(n: usize, surface: Surface, a: &[f64], ad: &[f64], settle: f64, duration: f64, log_period: f64) -> Simulator {
    settled_on(n, rigid(surface), surface, a, ad, settle, duration, log_period)
}

/// [`settled_slider`] with the contact `contact` in the returned simulator (the
/// settling run is on the rigid `surface`).
#[allow(clippy::too_many_arguments)]
fn settled_on(
    n: usize,
    contact: Option<SurfaceContact>,
    surface: Surface,
    a: &[f64],
    ad: &[f64],
    settle: f64,
    duration: f64,
    log_period: f64,
) -> Simulator {
    let opts = IntegratorOptions { rtol: 1e-11, atol: 1e-13, dt: 1e-3, ..Default::default() };
    let mut damped = ArmParams::choi1998(n);
    damped.damping_ratio = 0.7;
    let mut pre = Simulator::from_parts(Model::new(damped).unwrap(), IntegratorKind::Rk45, &opts, a, ad, settle, 1e-3, 1e-3).unwrap();
    pre.set_surface(rigid(surface)).unwrap();
    pre.run().unwrap();
    let (a1, ad1) = (pre.a().to_vec(), pre.a_dot().unwrap());
    let model = Model::new(ArmParams::choi1998(n)).unwrap();
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a1, &ad1, duration, 1e-3, log_period).unwrap();
    sim.set_surface(contact).unwrap();
    sim
}

/// Frictionless sliding on a line with zero torque and no damping: the contact
/// force is normal to the tip's velocity, so the free Hamiltonian stays constant.
#[test]
fn frictionless_sliding_on_a_line_conserves_energy() {
    for n in [1, 2, 3] {
        let (surface, a, ad) = spinning_on_a_wall(&Model::new(ArmParams::choi1998(n)).unwrap(), 1.0);
        let mut sim = settled_slider(n, surface, &a, &ad, 0.1, 1.0, 1e-3);
        let stats = sim.run().unwrap();
        let log = sim.log();
        let rows = log.len();
        let in_contact = log.in_contact.iter().filter(|c| **c).count();
        let h0 = log.energy[0];
        let drift = log.energy.iter().map(|h| (h - h0).abs() / h0).fold(0.0, f64::max);
        let gap = log.gap.iter().zip(&log.in_contact).filter(|(_, c)| **c).map(|(g, _)| g.abs()).fold(0.0, f64::max);
        let slid = (log.tip[2 * (rows - 1)] - log.tip[0]).hypot(log.tip[2 * rows - 1] - log.tip[1]);
        println!("n={n}: drift {drift:e}, gap {gap:e} m, slid {slid:.3} m, events {}, in contact {in_contact}/{rows}", stats.contact_events);
        assert!(in_contact >= rows - 2, "n={n}: in contact for {in_contact} of {rows} rows");
        assert!(slid > 0.1, "n={n}: the tip slid only {slid} m");
        assert!(drift < 1e-6, "n={n}: energy drift {drift:e}");
        assert!(gap < 1e-9, "n={n}: |gap| {gap:e} m in contact");
        assert!(log.radius_error.iter().all(|r| r.is_nan()), "radius_error is NaN on a line");
        assert!(log.tangential_force.iter().all(|f| *f == 0.0));
        assert!(log.stick.iter().all(|s| !*s));
    }
}

/// The compliant wall tends to the rigid one as its stiffness grows: the settled
/// slider of [`frictionless_sliding_on_a_line_conserves_energy`] for 0.3 s on the
/// rigid wall and on compliant walls of k = 1e4, 1e5, 1e6 N/m (damping `c = 2
/// sqrt(k m)` with m = 0.1 kg, about critical for the tip's effective mass),
/// frictionless and with mu = 0.3 (regularised at 1e-3 m/s on the compliant
/// wall, the tip slipping at about 0.5 m/s). The largest tip distance from the
/// rigid run's falls like 1/k, as the penetration F_n / k does (measured 7.0e-6,
/// 8.9e-7, 9.2e-8 m: each decade of k by at least 5 times). The mean normal
/// force over the run (its impulse / 0.3 s) converges too, more slowly: besides
/// the O(1/k) penetration it misses the compliant wall's engagement, a force
/// build-up over about sqrt(m / k), a deficit falling like 1/sqrt(k) (measured
/// 2.1e-3, 3.5e-4, 7.1e-5 relative: each decade by at least 3 times).
#[test]
fn compliant_wall_tends_to_the_rigid_one() {
    let n = 2;
    let (surface, a, ad) = spinning_on_a_wall(&Model::new(ArmParams::choi1998(n)).unwrap(), 1.0);
    for mu in [0.0, 0.3] {
        let friction = Friction { static_coefficient: mu, kinetic_coefficient: mu, ..Friction::NONE };
        let run = |contact: Option<SurfaceContact>| {
            let mut sim = settled_on(n, contact, surface, &a, &ad, 0.1, 0.3, 1e-4);
            sim.set_friction(friction).unwrap();
            sim.run().unwrap();
            sim.log().clone()
        };
        let reference = run(rigid(surface));
        let rows = reference.len();
        let mean = |f: &[f64]| f.iter().sum::<f64>() / f.len() as f64;
        let steady = 1;
        let f_ref = mean(&reference.normal_force[steady..]);
        let mut errors = Vec::new();
        for k in [1e4, 1e5, 1e6] {
            let law = ContactLaw::Compliant { stiffness: k, damping: 2.0 * (k * 0.1f64).sqrt() };
            let log = run(Some(SurfaceContact { surface, law }));
            assert_eq!(log.len(), rows);
            let path = (0..rows)
                .map(|r| (log.tip[2 * r] - reference.tip[2 * r]).hypot(log.tip[2 * r + 1] - reference.tip[2 * r + 1]))
                .fold(0.0, f64::max);
            let f = mean(&log.normal_force[steady..]);
            let force = (f - f_ref).abs() / f_ref;
            println!("mu = {mu}, k = {k:e}: tip path {path:.3e} m, mean normal force {f:.6} N vs {f_ref:.6} N (relative {force:.3e})");
            errors.push((path, force));
        }
        for w in errors.windows(2) {
            assert!(w[1].0 < w[0].0 / 5.0, "mu = {mu}: tip path error {:e} -> {:e}", w[0].0, w[1].0);
            assert!(w[1].1 < w[0].1 / 3.0, "mu = {mu}: normal force error {:e} -> {:e}", w[0].1, w[1].1);
        }
    }
}
