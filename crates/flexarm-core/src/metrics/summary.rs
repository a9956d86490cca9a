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

use super::STEADY_WINDOW_S;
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
            self.total_drift_max = self.total_drift_max.max((total - self.total_first).abs() / self.total_scale);
            if balance {
                self.potential_last = log.contact_potential[i];
                self.work_torque_last = log.work_torque[i];
                self.dissipation_modal_last = log.dissipation_modal[i];
                self.dissipation_friction_last = log.dissipation_friction[i];
                self.dissipation_impact_last = log.dissipation_impact[i];
                self.dissipation_contact_last = log.dissipation_contact[i];
                self.residual_last = log.residual[i];
                self.residual_max = self.residual_max.max(log.residual[i].abs());
            }
            self.tip_deflection_peak = self.tip_deflection_peak.max(log.tip_deflection[i].abs());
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
                self.tangential_peak = self.tangential_peak.max(log.tangential_force[i].abs());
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
