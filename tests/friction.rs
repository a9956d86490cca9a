//! Coulomb friction on the rigid and compliant surfaces: a static push ends in
//! balance with the logged contact force, a tangential torque ramp makes a
//! sticking tip slip at |F_t| = mu_s F_n and then feel mu_k F_n, the energy lost
//! equals the friction work integrated from the log, and the Painlevé case stops
//! the run with a message naming the time and the quantity.

use flexarm::constraint::{Shape, Side, Surface};
use flexarm::contact::{ContactLaw, Friction};
use flexarm::control::{Controller, Sensors};
use flexarm::integrate::{IntegratorKind, IntegratorOptions};
use flexarm::model::{ArmParams, Model};
use flexarm::sim::{Log, Simulator, SurfaceContact};
use flexarm::Error;

/// Joint torques pushing the tip with the force `f_app(t) = -push n + (pull +
/// pull_rate t) t_s` on the surface (n the normal into the free side, t_s the
/// tangent at the start), by the joint rows of the tip Jacobian at the start,
/// `tau = J_theta^T f_app`: the torques that hold a rigid arm in balance with
/// the wall force `-f_app`. Held over each control period.
#[derive(Clone, Debug)]
struct Push {
    jt: [[f64; 2]; 2],
    push: f64,
    pull: f64,
    pull_rate: f64,
    /// The pull grows from this time on, s.
    pull_start: f64,
    n: [f64; 2],
    t: [f64; 2],
}

impl Push {
    fn new(model: &Model, surface: &Surface, a: &[f64], push: f64, pull: f64, pull_rate: f64) -> Self {
        let d = model.dof();
        let mut j = vec![0.0; 2 * d];
        model.tip_jacobian_into(a, &mut j);
        let (n, t) = surface.frame(model.tip_position(a));
        Push { jt: [[j[0], j[d]], [j[1], j[d + 1]]], push, pull, pull_rate, pull_start: 0.0, n, t }
    }

    fn torque(&self, time: f64) -> [f64; 2] {
        let ft = self.pull + self.pull_rate * (time - self.pull_start).max(0.0);
        let f = [-self.push * self.n[0] + ft * self.t[0], -self.push * self.n[1] + ft * self.t[1]];
        [0, 1].map(|i| self.jt[i][0] * f[0] + self.jt[i][1] * f[1])
    }
}

impl Controller for Push {
    fn name(&self) -> &str {
        "push"
    }
    fn sample(&mut self, _model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        Ok(self.torque(s.t))
    }
}

fn rigid(surface: Surface) -> Option<SurfaceContact> {
    Some(SurfaceContact { surface, law: ContactLaw::Rigid { restitution: 0.0 } })
}

fn coulomb(mu_s: f64, mu_k: f64) -> Friction {
    Friction { static_coefficient: mu_s, kinetic_coefficient: mu_k, ..Friction::NONE }
}

fn tight() -> IntegratorOptions {
    IntegratorOptions { rtol: 1e-10, atol: 1e-12, dt: 1e-3, ..Default::default() }
}

/// The wall through the tip at `a`, perpendicular to its radius, free on the side
/// of joint 1 (the arm reaches out to it).
fn wall_facing_joint_1(model: &Model, a: &[f64]) -> Surface {
    let p = model.tip_position(a);
    let r = p[0].hypot(p[1]);
    Surface { shape: Shape::Line { point: p, normal: [-p[0] / r, -p[1] / r] }, side: Side::Outside }
}

/// The arm at theta = [0.3, 1.2] rad at rest, undeformed, its tip on the wall
/// facing joint 1, with modal damping `zeta`.
fn pushing_on_a_wall(n: usize, zeta: f64) -> (Model, Surface, Vec<f64>) {
    let mut params = ArmParams::choi1998(n);
    params.damping_ratio = zeta;
    let model = Model::new(params).unwrap();
    let mut a = vec![0.0; model.dof()];
    a[0] = 0.3;
    a[1] = 1.2;
    let surface = wall_facing_joint_1(&model, &a);
    (model, surface, a)
}

fn row(_log: &Log, v: &[f64], k: usize, w: usize) -> Vec<f64> {
    v[w * k..w * (k + 1)].to_vec()
}

/// A static push: constant torques press the tip onto the wall with a tangential
/// part inside the friction cone (1 N against 5 N, mu_s = 0.5), damping on the
/// modes; after 3 s the arm is at rest, sticking. At rest p_dot = 0 in
/// `p_dot = -dV/da + [tau, 0] + J^T f` (no gravity, V = 1/2 q^T K q), f the wall's
/// force on the tip, `f = F_n n + F_t t` (n into the free side, t the tangent,
/// both from the log), so the joint torques and the modal forces balance it:
/// `tau = -J_theta^T f` and `K q = J_q^T f`.
#[test]
fn static_push_balances_joint_torques_and_modal_forces() {
    for n in [1, 2, 3] {
        let (model, surface, a) = pushing_on_a_wall(n, 0.3);
        let d = model.dof();
        let law = Push::new(&model, &surface, &a, 5.0, 1.0, 0.0);
        let mut sim = Simulator::from_parts(model.clone(), IntegratorKind::Rk45, &tight(), &a, &vec![0.0; d], 3.0, 1e-3, 1e-3).unwrap();
        sim.set_surface(rigid(surface)).unwrap();
        sim.set_friction(coulomb(0.5, 0.5)).unwrap();
        sim.set_control(Box::new(law), false).unwrap();
        sim.run().unwrap();
        let log = sim.log();
        let k = log.len() - 1;
        assert!(log.stick[k] && log.in_contact[k], "n={n}: sticking at the end");
        // (The torques first lift the tip off, as they drive the joints only:
        // it touches again after a few ms, slips and comes to stick.)
        assert!(sim.stats().contact_events >= 1);
        let (theta, q) = (row(log, &log.theta, k, 2), row(log, &log.q, k, n));
        let a_end: Vec<f64> = theta.iter().chain(&q).copied().collect();
        let rates = row(log, &log.theta_dot, k, 2).iter().chain(&row(log, &log.q_dot, k, n)).fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(rates < 1e-9, "n={n}: at rest, rates {rates:e}");
        let mut j = vec![0.0; 2 * d];
        model.tip_jacobian_into(&a_end, &mut j);
        let (nf, tf) = surface.frame(model.tip_position(&a_end));
        let (fn_, ft) = (log.normal_force[k], log.tangential_force[k]);
        let f = [fn_ * nf[0] + ft * tf[0], fn_ * nf[1] + ft * tf[1]];
        let tau = row(log, &log.tau, k, 2);
        let kmat = model.stiffness_matrix();
        let jtf = |i: usize| j[i] * f[0] + j[d + i] * f[1];
        let tau_scale = tau[0].abs().max(tau[1].abs());
        for i in 0..2 {
            let r = tau[i] + jtf(i);
            assert!(r.abs() < 1e-8 * tau_scale, "n={n}: joint {i}: tau {} vs -J^T f {}", tau[i], -jtf(i));
        }
        for m in 0..n {
            let kq: f64 = (0..d).map(|c| kmat[(2 + m) * d + c] * a_end[c]).sum();
            let r = kq - jtf(2 + m);
            assert!(r.abs() < 1e-8 * kq.abs().max(1e-6), "n={n}: mode {m}: K q {kq} vs J_q^T f {}", jtf(2 + m));
        }
        // Inside the friction cone, pushing.
        assert!(fn_ > 0.0 && ft.abs() <= 0.5 * fn_, "n={n}: F_n {fn_}, F_t {ft}");
        println!("n={n}: F_n {fn_:.6} N, F_t {ft:.6} N, rates {rates:e}");
    }
}

/// Stick, then slip: the push holds 5 N onto the wall (0.5 s to settle: the
/// step of the torques first rings the link, lifts the tip and makes it slip)
/// and then a tangential pull grows at 2 N/s, mu_s = 0.5, mu_k = 0.3. The tip
/// sticks while |F_t| < mu_s F_n; slip starts where the logged ratio |F_t| / F_n
/// reaches mu_s (the torques are held over 1 ms periods, so the ratio grows in
/// steps of 2 N/s x 1 ms / 5 N = 4e-4: the last sticking row is within one step
/// of mu_s); while slipping F_t = -mu_k F_n sign(v_s) to rounding.
#[test]
fn stick_slip_under_a_tangential_torque_ramp() {
    let (model, surface, a) = pushing_on_a_wall(2, 0.3);
    let d = model.dof();
    let mut law = Push::new(&model, &surface, &a, 5.0, 0.0, 2.0);
    law.pull_start = 0.5;
    let (mu_s, mu_k) = (0.5, 0.3);
    let mut sim = Simulator::from_parts(model.clone(), IntegratorKind::Rk45, &tight(), &a, &vec![0.0; d], 2.0, 1e-3, 1e-4).unwrap();
    sim.set_surface(rigid(surface)).unwrap();
    sim.set_friction(coulomb(mu_s, mu_k)).unwrap();
    sim.set_control(Box::new(law), false).unwrap();
    sim.run().unwrap();
    let log = sim.log();
    let ratio = |k: usize| log.tangential_force[k].abs() / log.normal_force[k];
    let settled = log.t.iter().position(|t| *t >= 0.5).unwrap();
    assert!(log.stick[settled], "sticking when the pull starts");
    let onset = (settled..log.len()).find(|&k| !log.stick[k]).expect("slips");
    println!("slip from {} s; ratio at the last stick row {:.6}, events {}", log.t[onset], ratio(onset - 1), sim.stats().contact_events);
    assert!((1.5..2.0).contains(&log.t[onset]), "slip at {} s (0.5 s + 2.5 N / 2 N/s = 1.75 s for a rigid arm)", log.t[onset]);
    for k in settled..onset {
        assert!(ratio(k) <= mu_s * (1.0 + 1e-12), "t = {}: stick with |F_t|/F_n = {}", log.t[k], ratio(k));
        assert!(log.slip_speed[k].abs() < 1e-8, "t = {}: stick with slip speed {}", log.t[k], log.slip_speed[k]);
    }
    let last = ratio(onset - 1);
    assert!(last > mu_s - 4.5e-4, "the last sticking row's ratio {last} is not at mu_s");
    let slipping: Vec<usize> = (onset..log.len()).filter(|&k| log.in_contact[k]).collect();
    assert!(slipping.len() > 100, "slips in contact for {} rows", slipping.len());
    for &k in &slipping {
        assert!(!log.stick[k]);
        let (ft, fn_, vs) = (log.tangential_force[k], log.normal_force[k], log.slip_speed[k]);
        assert!((ft.abs() - mu_k * fn_).abs() <= 1e-12 * fn_, "t = {}: slip with |F_t| {ft} vs mu_k F_n {}", log.t[k], mu_k * fn_);
        assert!(ft * vs < 0.0, "t = {}: friction {ft} N against the slip speed {vs} m/s", log.t[k]);
    }
}

/// The arm at theta = [0.3, 1.2] rad, undeformed, spinning about joint 1 at `w`
/// rad/s, and `surface(tip)` through its tip, along which the tip starts.
fn spinning(n: usize, w: f64) -> (Vec<f64>, Vec<f64>, [f64; 2]) {
    let model = Model::new(ArmParams::choi1998(n)).unwrap();
    let d = model.dof();
    let mut a = vec![0.0; d];
    a[0] = 0.3;
    a[1] = 1.2;
    let mut ad = vec![0.0; d];
    ad[0] = w;
    let p = model.tip_position(&a);
    (a, ad, p)
}

/// Sliding under zero torque without damping, the modes first settled by a
/// frictionless run with heavily damped modes (see tests/surfaces.rs), then
/// `duration` s with friction mu: the free Hamiltonian's loss equals the work of
/// the logged friction force, `W = integral of F_t v_s dt` (trapezoid on the log).
/// Returns (H_end - H_0, W, slip rows, stick rows).
fn energy_and_friction_work(n: usize, surface: Surface, a: &[f64], ad: &[f64], mu: f64, duration: f64, log_period: f64) -> (f64, f64, usize, usize) {
    let opts = IntegratorOptions { rtol: 1e-11, atol: 1e-13, dt: 1e-3, ..Default::default() };
    let mut damped = ArmParams::choi1998(n);
    damped.damping_ratio = 0.7;
    let mut pre = Simulator::from_parts(Model::new(damped).unwrap(), IntegratorKind::Rk45, &opts, a, ad, 0.1, 1e-3, 1e-3).unwrap();
    pre.set_surface(rigid(surface)).unwrap();
    pre.run().unwrap();
    let (a1, ad1) = (pre.a().to_vec(), pre.a_dot().unwrap());
    let model = Model::new(ArmParams::choi1998(n)).unwrap();
    let mut sim = Simulator::from_parts(model, IntegratorKind::Rk45, &opts, &a1, &ad1, duration, 1e-3, log_period).unwrap();
    sim.set_surface(rigid(surface)).unwrap();
    sim.set_friction(coulomb(mu, mu)).unwrap();
    sim.run().unwrap();
    let log = sim.log();
    let power: Vec<f64> = (0..log.len()).map(|k| log.tangential_force[k] * log.slip_speed[k]).collect();
    // From the second row: the first, at t = 0, is before the touch (at the first
    // step, where the tip has sunk 1e-10 m into the surface).
    assert!(log.in_contact[1] && !log.in_contact[0]);
    let work: f64 = (2..log.len()).map(|k| 0.5 * (power[k] + power[k - 1]) * (log.t[k] - log.t[k - 1])).sum();
    let de = log.energy[log.len() - 1] - log.energy[1];
    let slip = (0..log.len()).filter(|&k| log.in_contact[k] && !log.stick[k]).count();
    let stick = log.stick.iter().filter(|s| **s).count();
    (de, work, slip, stick)
}

/// With friction the energy lost equals the friction work, on a wall and on an
/// off-centre circle. The trapezoid's error on the log (1e-4 s) is of order
/// dt^2 / 12 times the power's second derivative (the modes ring at hundreds of
/// Hz): measured 2.4e-7 (wall) and 1.6e-7 (circle) relative, 8.7e-7 and 6.5e-7
/// at 2e-4 s, so the check is < 1e-6 and a fall of more than 2.5 times (4 for a
/// second-order rule) from 2e-4 s to 1e-4 s.
#[test]
fn energy_lost_equals_friction_work() {
    let n = 2;
    let (a, ad, p) = spinning(n, 1.0);
    let r = p[0].hypot(p[1]);
    let wall = Surface { shape: Shape::Line { point: p, normal: [p[0] / r, p[1] / r] }, side: Side::Outside };
    // Free inside, tangent to the tip's circle about joint 1 at the tip, curving more.
    let rc = 0.6 * r;
    let c = [p[0] * (1.0 - rc / r), p[1] * (1.0 - rc / r)];
    let circle = Surface { shape: Shape::Circle { center: c, radius: rc }, side: Side::Inside };
    for (name, surface) in [("wall", wall), ("off-centre circle", circle)] {
        let (de, w, slip, stick) = energy_and_friction_work(n, surface, &a, &ad, 0.3, 0.5, 1e-4);
        let (de2, w2, _, _) = energy_and_friction_work(n, surface, &a, &ad, 0.3, 0.5, 2e-4);
        let (err, err2) = ((de - w).abs() / w.abs(), (de2 - w2).abs() / w2.abs());
        println!("{name}: dH {de:.9e} J, W {w:.9e} J, relative {err:e} (at 2e-4 s: {err2:e}), slip rows {slip}, stick rows {stick}");
        assert!(slip > 1000, "{name}: slips for {slip} rows only");
        assert!(w < 0.0 && de < 0.0, "{name}: friction takes energy out");
        assert!(err < 1e-6, "{name}: dH {de} vs W {w}: relative {err:e}");
        // The rest is the trapezoid's: second order in the log period.
        assert!(err2 > 2.5 * err, "{name}: halving the log period took the error from {err2:e} to {err:e} only");
    }
}

/// `X = G M^-1 T^T / (G M^-1 G^T)` at `a` on `surface`, by a dense solve with
/// the mass matrix and the tip Jacobian (independent of the plant's factored
/// path): slip with sigma and mu_k has the denominator `G M^-1 G^T (1 - sigma
/// mu_k X)`.
fn coupling(model: &Model, surface: &Surface, a: &[f64]) -> f64 {
    let d = model.dof();
    let m = model.mass_matrix(a).unwrap();
    let mut j = vec![0.0; 2 * d];
    model.tip_jacobian_into(a, &mut j);
    let (nf, tf) = surface.frame(model.tip_position(a));
    let g: Vec<f64> = (0..d).map(|i| nf[0] * j[i] + nf[1] * j[d + i]).collect();
    let t: Vec<f64> = (0..d).map(|i| tf[0] * j[i] + tf[1] * j[d + i]).collect();
    let mm = nalgebra::DMatrix::from_row_slice(d, d, &m);
    let w = mm.lu().solve(&nalgebra::DVector::from_column_slice(&g)).unwrap();
    let dot = |x: &[f64]| x.iter().zip(w.iter()).map(|(a, b)| a * b).sum::<f64>();
    dot(&t) / dot(&g)
}

/// The Painlevé case: on the wall through the tip whose normal makes the
/// friction couple most strongly into the normal direction (|X| = |G M^-1 T^T| /
/// G M^-1 G^T = 7.9 at theta = [0.3, 1.2] rad, of 72 normal directions), rigid slip with mu_k = 2 / |X| in the direction
/// sigma = sign(X) has the denominator `G M^-1 G^T (1 - sigma mu_k X) < 0`: no
/// consistent normal force. The tip is thrown onto the wall sliding that way:
/// the run stops at the touch with `Error::Diverged` naming the time and the
/// quantity, the log so far kept. With mu_k = 0.5 / |X| it slides on.
#[test]
fn painleve_case_stops_the_run() {
    let model = Model::new(ArmParams::choi1998(2)).unwrap();
    let d = model.dof();
    let mut a = vec![0.0; d];
    a[0] = 0.3;
    a[1] = 1.2;
    let p = model.tip_position(&a);
    // The wall normal (free side along it) with the strongest coupling.
    let (x, surface) = (0..72)
        .map(|k| {
            let ang = k as f64 * std::f64::consts::PI / 36.0;
            let s = Surface { shape: Shape::Line { point: p, normal: [ang.cos(), ang.sin()] }, side: Side::Outside };
            (coupling(&model, &s, &a), s)
        })
        .fold((0.0, None), |best: (f64, Option<Surface>), (x, s)| if x.abs() > best.0.abs() { (x, Some(s)) } else { best });
    let surface = surface.unwrap();
    assert!(x.abs() > 1.0, "coupling {x}");
    let sigma = x.signum();
    // Joint rates that move the tip along the wall (slip sign sigma) at 0.1 m/s
    // and into it at 0.05 m/s.
    let mut j = vec![0.0; 2 * d];
    model.tip_jacobian_into(&a, &mut j);
    let (nf, tf) = surface.frame(p);
    let v_tip = [0.1 * sigma * tf[0] - 0.05 * nf[0], 0.1 * sigma * tf[1] - 0.05 * nf[1]];
    let det = j[0] * j[d + 1] - j[1] * j[d];
    let mut ad = vec![0.0; d];
    ad[0] = (v_tip[0] * j[d + 1] - j[1] * v_tip[1]) / det;
    ad[1] = (j[0] * v_tip[1] - j[d] * v_tip[0]) / det;
    let run = |mu_k: f64| {
        let mut sim = Simulator::from_parts(model.clone(), IntegratorKind::Rk45, &tight(), &a, &ad, 0.02, 1e-3, 1e-4).unwrap();
        sim.set_surface(rigid(surface)).unwrap();
        sim.set_friction(coulomb(mu_k, mu_k)).unwrap();
        let r = sim.run();
        (r, sim)
    };
    let mu_k = 2.0 / x.abs();
    let (result, sim) = run(mu_k);
    let Err(Error::Diverged { t, reason }) = result else { panic!("the Painlevé case ran on: {result:?}") };
    println!("X = {x:.4}, mu_k = {mu_k:.4}: {reason}");
    let touch = sim.stats().first_touch.expect("touched");
    assert_eq!(t, touch, "stops at the touch");
    assert!(t > 0.0 && t < 0.01, "t = {t}");
    assert!(reason.contains("Painlevé") && reason.contains(&format!("t = {} s", flexarm_core::error::Time(t))), "{reason}");
    assert!(reason.contains("G M^-1 (G - sigma mu_k T)^T") && reason.contains(&format!("mu_k = {mu_k}")), "{reason}");
    assert!(!sim.log().is_empty(), "the log so far is kept");
    // The plant's denominator is the dense one: G M^-1 G^T (1 - sigma mu_k X) < 0.
    let num = |s: &str| s.split_whitespace().find_map(|w| w.parse::<f64>().ok());
    let den = num(reason.split("(G - sigma mu_k T)^T = ").nth(1).unwrap()).unwrap();
    let gmg = num(reason.split("G M^-1 G^T = ").nth(1).unwrap()).unwrap() / 1e-3;
    let x_end = coupling(&model, &surface, sim.a());
    assert!(den < 0.0, "denominator {den}");
    assert!((den / gmg - (1.0 - sigma * mu_k * x_end)).abs() < 1e-5, "ratio {} vs dense {}", den / gmg, 1.0 - sigma * mu_k * x_end);
    // Below the bound it slides on.
    let (result, sim) = run(0.5 / x.abs());
    assert!(result.is_ok(), "{result:?}");
    // (No torque holds it: it slides for about 5 ms, then leaves the wall.)
    let rows = sim.log().in_contact.iter().filter(|c| **c).count();
    assert!(rows > 20 && sim.stats().first_touch.is_some(), "in contact for {rows} rows");
}
