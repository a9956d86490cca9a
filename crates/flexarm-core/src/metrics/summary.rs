//! The run summary's figures that are not comparison metrics ([`super::Metrics`]):
//! the energy balance and drift, the multiplier errors in the law's own form, the
//! joint-angle error against the law's own reference, the contact force's mean and
//! last value, the gap and friction peaks, the tip deflection in metres
//! (docs/comparison.md, "The run summary's other figures", defines each).
//!
//! [`SummaryAccumulator`] takes a run's rows in pieces (each row once, in order),
//! so that `flexarm run` need not keep them: the same numbers, to the bit, as from
//! the whole log at once ([`Summary::of`], [`Balance::of`]: the sums add the rows
//! in the same order). Its memory is bounded: running sums and peaks, and the
//! joint errors of the last [`STEADY_WINDOW_S`].

use super::{raise_peak, STEADY_WINDOW_S};
use crate::control::{ControllerKind, Phase};
use crate::scenario::{ContactModel, ShapeKind};
use crate::sim::Log;
use crate::Scenario;
use serde::Serialize;
use std::collections::VecDeque;

/// The energy balance of a run at its last row, J ([`crate::energy`]):
/// `energy_change = work_torque - dissipation_modal - dissipation_friction -
/// dissipation_impact - contact_stored - dissipation_contact + residual`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Balance {
    /// H_final - H_initial.
    pub energy_change_j: f64,
    /// Work of the joint torques on the arm.
    pub work_torque_j: f64,
    /// Dissipated by the modal damping.
    pub dissipation_modal_j: f64,
    /// Dissipated by friction.
    pub dissipation_friction_j: f64,
    /// Lost in impacts.
    pub dissipation_impact_j: f64,
    /// Change of the spring energy stored in a compliant surface.
    pub contact_stored_j: f64,
    /// Dissipated by a compliant surface.
    pub dissipation_contact_j: f64,
    /// What the terms leave unexplained: the integrator's error.
    pub residual_j: f64,
    /// max |residual| over the rows.
    pub residual_max_j: f64,
}

impl Balance {
    /// The balance at the last row of a whole `log` (zeros for an empty log, or
    /// one without the balance's columns).
    pub fn of(log: &Log) -> Self {
        let Some(last) = log.len().checked_sub(1) else {
            return Self::default();
        };
        if log.residual.len() != log.len() {
            return Self::default();
        }
        Self {
            energy_change_j: log.energy[last] - log.energy[0],
            work_torque_j: log.work_torque[last],
            dissipation_modal_j: log.dissipation_modal[last],
            dissipation_friction_j: log.dissipation_friction[last],
            dissipation_impact_j: log.dissipation_impact[last],
            contact_stored_j: log.contact_potential[last] - log.contact_potential[0],
            dissipation_contact_j: log.dissipation_contact[last],
            residual_j: log.residual[last],
            residual_max_j: log.residual.iter().fold(0.0, |m, r| m.max(r.abs())),
        }
    }
}

/// Whether `scenario` conserves energy: its law applies no torque, and no damping,
/// friction or surface takes energy out of H or stores it (no surface, or a
/// frictionless one: rigid with restitution 1, or compliant without damping). Only
/// then is the energy's change a drift.
pub fn conserves_energy(scenario: &Scenario) -> bool {
    let f = &scenario.file;
    let (mu_s, mu_k) = f.contact.friction();
    let surface = f.surface.shape == ShapeKind::None
        || (mu_s == 0.0
            && mu_k == 0.0
            && match f.contact.model {
                ContactModel::Compliant => f.contact.damping == 0.0,
                ContactModel::Rigid => f.contact.restitution == 1.0,
            });
    f.controller.kind == ControllerKind::None
        && f.arm.link2.damping_ratio == 0.0
        && f.arm.link1.damping_ratio.unwrap_or(0.0) == 0.0
        && f.arm.joint_damping == [0.0; 2]
        && f.arm.joint_coulomb == [0.0; 2]
        && surface
}

/// Mean normal force over the rows in contact, N; `None` for none.
pub fn normal_force_mean_n(in_contact: &[bool], normal_force: &[f64]) -> Option<f64> {
    let touching: Vec<f64> = in_contact.iter().zip(normal_force).filter(|(c, _)| **c).map(|(_, f)| *f).collect();
    (!touching.is_empty()).then(|| touching.iter().sum::<f64>() / touching.len() as f64)
}

/// The run summary's other figures (JSON `null` where the run has no
/// Hamiltonian controller or no surface).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// max |theta_i - theta_i*| over the rows of the last [`STEADY_WINDOW_S`], rad,
    /// against the law's own joint reference (with a Hamiltonian law).
    pub theta_error_max_rad: Option<[f64; 2]>,
    /// Time of the first row in the contact phase, s (with a Hamiltonian law that
    /// reached the surface).
    pub contact_time_s: Option<f64>,
    /// Mean normal force over the rows in contact, N (with a surface the tip touched).
    pub normal_force_mean_n: Option<f64>,
    /// Normal force at the last row, N (with a surface).
    pub normal_force_final_n: Option<f64>,
    /// Smallest gap (signed distance of the tip from the surface) over the rows, m
    /// (with a surface; negative: the largest penetration).
    pub gap_min_m: Option<f64>,
    /// max |tangential (friction) force| over the rows, N (with a surface).
    pub tangential_force_peak_n: Option<f64>,
    /// Mean |lambda_i - lambda_i*| over the contact phase (with a Hamiltonian law
    /// that reached the surface); units of lambda (joint form: N m).
    pub lambda_error_mean: Option<[f64; 2]>,
    /// lambda_i - lambda_i* at the last row (with a Hamiltonian law).
    pub lambda_error_final: Option<[f64; 2]>,
    /// max |tip deflection|, m (the comparison's `tip_deflection_peak_mm` in metres).
    pub tip_deflection_peak_m: f64,
    /// |tip deflection| at the last row, m.
    pub tip_deflection_final_m: f64,
}

impl Summary {
    /// The figures of a whole `log`; `controller` (a Hamiltonian law, whose
    /// phases, joint reference and multipliers the log carries) and `surface` say
    /// what the scenario has. An empty log gives the defaults (zeros and nulls).
    pub fn of(log: &Log, controller: bool, surface: bool) -> Self {
        let mut f = SummaryAccumulator::new(controller, surface);
        f.add(log);
        f.summary()
    }
}

/// The summary's figures (and the energy's) of a log fed to it in pieces
/// ([`SummaryAccumulator::add`], each row once, in order).
#[derive(Clone, Debug)]
pub struct SummaryAccumulator {
    controller: bool,
    surface: bool,
    rows: usize,
    /// Per row of the last STEADY_WINDOW_S: (t, |theta_i - theta_i*|).
    joint_window: VecDeque<(f64, [f64; 2])>,
    contact_time: Option<f64>,
    contact_rows: usize,
    lambda_error_sum: [f64; 2],
    lambda_error_last: [f64; 2],
    touching_rows: usize,
    touching_force_sum: f64,
    normal_force_last: f64,
    gap_min: f64,
    tangential_peak: f64,
    tip_deflection_peak: f64,
    tip_deflection_last: f64,
    energy_first: f64,
    energy_last: f64,
    /// The conserved energy E = H plus a compliant surface's spring energy, at the
    /// first and the last row, J.
    total_first: f64,
    total_last: f64,
    /// |E_first|, or 1 J when E_first = 0: the scale of the energy drift.
    total_scale: f64,
    /// max |E - E_first| / total_scale over the rows.
    total_drift_max: f64,
    /// Every row so far had the energy balance's columns.
    balance_complete: bool,
    /// The balance's columns at the last row (`contact_potential` also at the
    /// first), and max |residual| over the rows.
    potential_first: f64,
    potential_last: f64,
    work_torque_last: f64,
    dissipation_modal_last: f64,
    dissipation_friction_last: f64,
    dissipation_impact_last: f64,
    dissipation_contact_last: f64,
    residual_last: f64,
    residual_max: f64,
}

impl SummaryAccumulator {
    /// No rows yet; `controller` and `surface` as in [`Summary::of`].
    pub fn new(controller: bool, surface: bool) -> Self {
        Self {
            controller,
            surface,
            rows: 0,
            joint_window: VecDeque::new(),
            contact_time: None,
            contact_rows: 0,
            // -0.0: the neutral element of f64's `Sum`, as the sums of a whole log.
            lambda_error_sum: [-0.0; 2],
            lambda_error_last: [0.0; 2],
            touching_rows: 0,
            touching_force_sum: -0.0,
            normal_force_last: 0.0,
            gap_min: f64::INFINITY,
            tangential_peak: 0.0,
            tip_deflection_peak: 0.0,
            tip_deflection_last: 0.0,
            energy_first: f64::NAN,
            energy_last: f64::NAN,
            total_first: f64::NAN,
            total_last: f64::NAN,
            total_scale: f64::NAN,
            total_drift_max: 0.0,
            balance_complete: true,
            potential_first: f64::NAN,
            potential_last: f64::NAN,
            work_torque_last: f64::NAN,
            dissipation_modal_last: f64::NAN,
            dissipation_friction_last: f64::NAN,
            dissipation_impact_last: f64::NAN,
            dissipation_contact_last: f64::NAN,
            residual_last: f64::NAN,
            residual_max: 0.0,
        }
    }

    /// Rows taken in so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The free Hamiltonian H at the first and the last row so far, J (NaN
    /// without rows).
    pub fn energy(&self) -> (f64, f64) {
        (self.energy_first, self.energy_last)
    }

    /// Takes in every row of `log` (the rows after those of earlier calls).
    pub fn add(&mut self, log: &Log) {
        let balance = log.residual.len() == log.len();
        if !balance {
            self.balance_complete = false;
        }
        for i in 0..log.len() {
            let t = log.t[i];
            // The conserved energy: H and a compliant surface's spring energy.
            let total = log.energy[i] + log.contact_potential.get(i).copied().unwrap_or(0.0);
            if self.rows == 0 {
                self.energy_first = log.energy[i];
                self.total_first = total;
                self.total_scale = if total != 0.0 { total.abs() } else { 1.0 };
                if balance {
                    self.potential_first = log.contact_potential[i];
                }
            }
            self.rows += 1;
            self.energy_last = log.energy[i];
            self.total_last = total;
            // total_scale > 0: |x / s| is |x| / s to the bit.
            raise_peak(&mut self.total_drift_max, (total - self.total_first) / self.total_scale);
            if balance {
                self.potential_last = log.contact_potential[i];
                self.work_torque_last = log.work_torque[i];
                self.dissipation_modal_last = log.dissipation_modal[i];
                self.dissipation_friction_last = log.dissipation_friction[i];
                self.dissipation_impact_last = log.dissipation_impact[i];
                self.dissipation_contact_last = log.dissipation_contact[i];
                self.residual_last = log.residual[i];
                raise_peak(&mut self.residual_max, log.residual[i]);
            }
            raise_peak(&mut self.tip_deflection_peak, log.tip_deflection[i]);
            self.tip_deflection_last = log.tip_deflection[i].abs();
            if self.controller {
                let e = |k: usize| (log.theta[2 * i + k] - log.theta_desired[2 * i + k]).abs();
                self.joint_window.push_back((t, [e(0), e(1)]));
                while self.joint_window.front().is_some_and(|&(tf, _)| tf < t - STEADY_WINDOW_S) {
                    self.joint_window.pop_front();
                }
                let error = |k: usize| log.lambda[2 * i + k] - log.lambda_desired[2 * i + k];
                if log.phase[i] == Phase::Contact {
                    self.contact_time.get_or_insert(t);
                    self.contact_rows += 1;
                    for k in 0..2 {
                        self.lambda_error_sum[k] += error(k).abs();
                    }
                }
                self.lambda_error_last = [error(0), error(1)];
            }
            if self.surface {
                if log.in_contact[i] {
                    self.touching_rows += 1;
                    self.touching_force_sum += log.normal_force[i];
                }
                self.normal_force_last = log.normal_force[i];
                self.gap_min = self.gap_min.min(log.gap[i]);
                raise_peak(&mut self.tangential_peak, log.tangential_force[i]);
            }
        }
    }

    /// The energy balance at the last row so far (zeros without rows, or when a
    /// row lacked the balance's columns), as [`Balance::of`] the whole log.
    pub fn balance(&self) -> Balance {
        if self.rows == 0 || !self.balance_complete {
            return Balance::default();
        }
        Balance {
            energy_change_j: self.energy_last - self.energy_first,
            work_torque_j: self.work_torque_last,
            dissipation_modal_j: self.dissipation_modal_last,
            dissipation_friction_j: self.dissipation_friction_last,
            dissipation_impact_j: self.dissipation_impact_last,
            contact_stored_j: self.potential_last - self.potential_first,
            dissipation_contact_j: self.dissipation_contact_last,
            residual_j: self.residual_last,
            residual_max_j: self.residual_max,
        }
    }

    /// The drift of E = H plus a compliant surface's spring energy over the rows
    /// so far, (final, largest), relative to |E_first| (absolute, J, when E_first
    /// = 0); `None` without rows. A drift only where [`conserves_energy`].
    pub fn drift(&self) -> Option<(f64, f64)> {
        (self.rows > 0).then(|| ((self.total_last - self.total_first) / self.total_scale, self.total_drift_max))
    }

    /// The figures of the rows so far.
    pub fn summary(&self) -> Summary {
        if self.rows == 0 {
            return Summary::default();
        }
        let mut s = Summary {
            tip_deflection_peak_m: self.tip_deflection_peak,
            tip_deflection_final_m: self.tip_deflection_last,
            ..Summary::default()
        };
        if self.controller {
            // The window holds the rows of the last STEADY_WINDOW_S (the last row
            // at least); a NaN error is skipped.
            let t_end = self.joint_window.back().map_or(f64::NAN, |w| w.0);
            s.theta_error_max_rad = Some([0, 1].map(|k| {
                self.joint_window.iter().filter(|w| w.0 >= t_end - STEADY_WINDOW_S).fold(0.0, |m, w| f64::max(m, w.1[k]))
            }));
            s.contact_time_s = self.contact_time;
            if self.contact_rows > 0 {
                let n = self.contact_rows as f64;
                s.lambda_error_mean = Some(self.lambda_error_sum.map(|x| x / n));
            }
            s.lambda_error_final = Some(self.lambda_error_last);
        }
        if self.surface {
            if self.touching_rows > 0 {
                s.normal_force_mean_n = Some(self.touching_force_sum / self.touching_rows as f64);
            }
            s.normal_force_final_n = Some(self.normal_force_last);
            s.gap_min_m = Some(self.gap_min);
            s.tangential_force_peak_n = Some(self.tangential_peak);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3-row log by hand: t = 0, 1, 2 s, contact phase from the second row.
    fn log() -> Log {
        Log {
            modes: 1,
            t: vec![0.0, 1.0, 2.0],
            theta: vec![0.0, 0.0, 1.0, 1.0, 2.0, 0.5],
            theta_dot: vec![0.0; 6],
            q: vec![0.0; 3],
            q_dot: vec![0.0; 3],
            tip: vec![0.0; 6],
            tip_deflection: vec![0.001, -0.004, 0.002],
            strain_gauge_angle: vec![0.0; 3],
            link1_strain_gauge_angle: vec![0.0; 3],
            energy: vec![1.0; 3],
            tau: vec![1.0, -3.0, -2.0, 0.5, 0.0, 0.0],
            theta_desired: vec![0.0, 0.0, 1.5, 1.0, 2.25, 0.0],
            lambda: vec![0.0, 0.0, 0.5, 0.1, 0.75, -0.1],
            lambda_desired: vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
            phase: vec![Phase::Approach, Phase::Contact, Phase::Contact],
            in_contact: vec![false, true, true],
            normal_force: vec![0.0, 2.0, 4.0],
            radius_error: vec![0.0; 3],
            gap: vec![0.2, 0.0, -1e-9],
            tangential_force: vec![0.0, -0.5, 0.25],
            slip_speed: vec![0.0; 3],
            stick: vec![false; 3],
            ..Log::default()
        }
    }

    /// Rows `r` of `log` as a log of their own (the balance's columns where the log
    /// has them).
    fn rows(log: &Log, r: std::ops::Range<usize>) -> Log {
        let n = log.modes;
        let one = |v: &[f64]| v.get(r.clone()).map_or(Vec::new(), <[f64]>::to_vec);
        let two = |v: &[f64]| v[2 * r.start..2 * r.end].to_vec();
        Log {
            modes: n,
            t: one(&log.t),
            theta: two(&log.theta),
            theta_dot: two(&log.theta_dot),
            q: log.q[n * r.start..n * r.end].to_vec(),
            q_dot: log.q_dot[n * r.start..n * r.end].to_vec(),
            tip: two(&log.tip),
            tip_deflection: one(&log.tip_deflection),
            strain_gauge_angle: one(&log.strain_gauge_angle),
            link1_strain_gauge_angle: one(&log.link1_strain_gauge_angle),
            energy: one(&log.energy),
            tau: two(&log.tau),
            theta_desired: two(&log.theta_desired),
            lambda: two(&log.lambda),
            lambda_desired: two(&log.lambda_desired),
            force_desired: one(&log.force_desired),
            phase: log.phase[r.clone()].to_vec(),
            in_contact: log.in_contact[r.clone()].to_vec(),
            normal_force: one(&log.normal_force),
            radius_error: one(&log.radius_error),
            gap: one(&log.gap),
            tangential_force: one(&log.tangential_force),
            slip_speed: one(&log.slip_speed),
            stick: log.stick[r.clone()].to_vec(),
            work_torque: one(&log.work_torque),
            dissipation_modal: one(&log.dissipation_modal),
            dissipation_friction: one(&log.dissipation_friction),
            dissipation_impact: one(&log.dissipation_impact),
            contact_potential: one(&log.contact_potential),
            dissipation_contact: one(&log.dissipation_contact),
            residual: one(&log.residual),
            ..Log::default()
        }
    }

    #[test]
    fn summary_with_controller_and_surface() {
        let s = Summary::of(&log(), true, true);
        // The whole 2 s log is within the last 3 s: errors [0, 0], [0.5, 0], [0.25, 0.5].
        assert_eq!(s.theta_error_max_rad, Some([0.5, 0.5]));
        assert_eq!(s.contact_time_s, Some(1.0));
        assert_eq!(s.normal_force_mean_n, Some(3.0));
        assert_eq!(s.normal_force_mean_n, normal_force_mean_n(&log().in_contact, &log().normal_force));
        assert_eq!(s.normal_force_final_n, Some(4.0));
        assert_eq!((s.gap_min_m, s.tangential_force_peak_n), (Some(-1e-9), Some(0.5)));
        assert_eq!(s.lambda_error_mean, Some([0.375, 0.1]));
        assert_eq!(s.lambda_error_final, Some([-0.25, -0.1]));
        assert_eq!(s.tip_deflection_peak_m, 0.004);
        assert_eq!(s.tip_deflection_final_m, 0.002);
    }

    #[test]
    fn the_joint_error_is_over_the_last_three_seconds() {
        // t = 0, 0.5, ..., 6 s: a 1 rad error of joint 1 at 2.5 s, 0.2 rad at 3 s
        // (exactly T - 3 s: in the window), 0.1 rad at the end.
        let joint = |last: usize| {
            let mut l = Log { modes: 1, ..Log::default() };
            for i in 0..=last {
                let e = if i == 5 { 1.0 } else if i == 6 { 0.2 } else if i == 12 { 0.1 } else { 0.0 };
                l.t.push(0.5 * i as f64);
                l.theta.extend([e, 0.0]);
                l.theta_desired.extend([0.0, -0.05]);
                l.tip_deflection.push(0.0);
                l.energy.push(1.0);
                l.lambda.extend([0.0; 2]);
                l.lambda_desired.extend([0.0; 2]);
                l.phase.push(Phase::Approach);
            }
            l
        };
        let l = joint(12);
        let s = Summary::of(&l, true, false);
        assert_eq!(s.theta_error_max_rad, Some([0.2, 0.05]));
        // Cut at 5 s (T - 3 = 2 s): the 1 rad error is in the window.
        assert_eq!(Summary::of(&joint(10), true, false).theta_error_max_rad, Some([1.0, 0.05]));
        // Without a Hamiltonian law: none.
        assert_eq!(Summary::of(&l, false, false).theta_error_max_rad, None);
    }

    #[test]
    fn the_energy_balance_and_drift_fed_row_by_row_equal_the_whole_logs() {
        let mut l = log();
        l.energy = vec![2.0, 1.5, 1.25];
        l.work_torque = vec![0.0, 0.1, 0.3];
        l.dissipation_modal = vec![0.0, 0.2, 0.5];
        l.dissipation_friction = vec![0.0, 0.05, 0.125];
        l.dissipation_impact = vec![0.0, 0.25, 0.25];
        l.contact_potential = vec![0.5, 0.75, 0.625];
        l.dissipation_contact = vec![0.0, 0.01, 0.02];
        l.residual = vec![0.0, -3e-9, 1e-9];
        let mut f = SummaryAccumulator::new(true, true);
        for i in 0..l.len() {
            f.add(&rows(&l, i..i + 1));
        }
        let b = f.balance();
        assert_eq!(b, Balance::of(&l));
        assert_eq!((b.energy_change_j, b.contact_stored_j, b.residual_j, b.residual_max_j), (-0.75, 0.125, 1e-9, 3e-9));
        // E = H + spring energy: 2.5, 2.25, 1.875 against 2.5.
        assert_eq!(f.drift(), Some(((1.875 - 2.5) / 2.5, 0.625 / 2.5)));
        assert_eq!(f.energy(), (2.0, 1.25));
        // In two pieces, as the run streams them: the same, to the bit.
        let mut g = SummaryAccumulator::new(true, true);
        g.add(&rows(&l, 0..1));
        g.add(&rows(&l, 1..3));
        assert_eq!((g.balance(), g.drift()), (b, f.drift()));
        assert_eq!(g.summary(), f.summary());
        // A log without the balance's columns (read back from an older file): zeros.
        let mut h = SummaryAccumulator::new(false, false);
        h.add(&log());
        assert_eq!(h.balance(), Balance::default());
        assert_eq!(SummaryAccumulator::new(false, false).drift(), None);
    }

    #[test]
    fn summary_without_controller_or_surface_has_no_joint_or_force_figures() {
        let s = Summary::of(&log(), false, false);
        assert_eq!(
            (s.theta_error_max_rad, s.contact_time_s, s.normal_force_mean_n, s.lambda_error_final),
            (None, None, None, None)
        );
        // A surface the tip never touched: a final force, no mean.
        let mut l = log();
        l.in_contact = vec![false; 3];
        let s = Summary::of(&l, false, true);
        assert_eq!((s.normal_force_mean_n, s.normal_force_final_n), (None, Some(4.0)));
        assert_eq!(Summary::of(&log(), false, false).gap_min_m, None);
        assert_eq!(Summary::of(&Log::default(), true, true), Summary::default());
    }
}
