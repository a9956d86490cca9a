//! The figures of merit of one run, shared by `flexarm compare`, `flexarm sweep`
//! and `flexarm.sweep` (docs/comparison.md gives each definition; the functions
//! here are those definitions, one each, on plain slices so that they can be
//! checked on synthetic signals). [`Task::of`] says what a scenario's run is
//! measured against; [`crate::batch`] runs scenarios and measures them.
//!
//! Inputs: the core's [`Log`] (one row per sample instant, with the set normal
//! force the law was asked for at that instant, `force_desired`), the contact
//! trace (the simulator's contact mode at the end of every control period) and
//! the exact first-touch time from the simulator's contact events. The force
//! figures judge each run against its own law's set point, row by row; a law
//! with none (NaN) has none.

use crate::constraint::Surface;
use crate::control::task::rigid_ik_lengths;
use crate::reach::elbow_angle_on_circle;
use crate::sim::{ImpulseStats, Log, RunStats};
use crate::Scenario;
use serde::Serialize;

mod deflection;
mod stream;
pub mod summary;

pub use deflection::{DeflectionMonitor, DEFAULT_DEFLECTION_WARN};
pub use stream::Accumulator;

/// Window after the first touch that holds the impact, s: its largest force is the
/// impact peak, and the overshoot is measured after it.
pub const IMPACT_WINDOW_S: f64 = 0.2;
/// Length of the final window of the steady-state figures, s.
pub const STEADY_WINDOW_S: f64 = 3.0;
/// Half-width of the settling band, as a fraction of the set force.
pub const SETTLING_BAND: f64 = 0.05;
/// The force noise floor's multiple of the sensor's noise standard deviation: a
/// reading within 2 sigma of the truth is 95 % of white Gaussian noise.
pub const NOISE_FLOOR_SIGMAS: f64 = 2.0;

/// What the metrics need to know of the task besides the log (whose rows carry
/// the set normal force F*).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Task {
    /// The plant's surface (the true one); `None` without a surface.
    pub surface: Option<Surface>,
    /// On the circle about joint 1: radius R (m) and the polar angle of the
    /// undeformed tip relative to theta1 when the elbow is on the circle, beta
    /// (rad); `None` on every other surface and without one.
    pub circle: Option<Circle>,
    /// theta1*(t) = offset + rate t (rad, rad/s), the reference on the circle
    /// about joint 1.
    pub theta1_offset: f64,
    /// See `theta1_offset`.
    pub theta1_rate: f64,
    /// s*(t) = offset + rate t (m, m/s), the arc-length reference on every other
    /// surface.
    pub arc_offset: f64,
    /// See `arc_offset`.
    pub arc_rate: f64,
    /// Link lengths l1, l2, m: the rigid-tip estimate (the tip from the joint
    /// angles alone) and the undeformed arm's inverse kinematics of the reference
    /// point.
    pub links: [f64; 2],
    /// The elbow branch sigma (+1 or -1) of that inverse kinematics.
    pub branch: f64,
    /// The force sensor's error model (`[sensors.force]`), `None` for an ideal
    /// sensor: the force figures' noise floor ([`NoiseFloor`]).
    pub force_sensor: Option<ForceSensorError>,
    /// Control rate, Hz (0: continuous time): the readings the law averages over
    /// the steady window.
    pub control_rate_hz: f64,
}

/// What of the force sensor's errors sets the noise floor of the force figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceSensorError {
    /// Standard deviation of the noise of one reading, N (before any low-pass:
    /// the floor is an upper bound when `cutoff_hz` filters the readings).
    pub noise_std: f64,
    /// Offset, N.
    pub bias: f64,
    /// Relative gain error.
    pub gain_error: f64,
}

/// The force noise floor of a run with a force sensor (docs/comparison.md,
/// "The noise floor"): the force error the law cannot tell from none, N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseFloor {
    /// Of one reading: |bias| + |gain_error| F* + 2 sigma (the floor of the RMS
    /// error, of the overshoot's peak F - F* and of the settling band).
    pub reading_n: f64,
    /// Of the mean over the steady window: |bias| + |gain_error| F* + 2 sigma /
    /// sqrt(N), N the control periods in [`STEADY_WINDOW_S`] (the readings the law
    /// averaged; 1 in continuous time).
    pub mean_n: f64,
}

impl NoiseFloor {
    /// The floor of `sensor` at the set force `f_set` (N) with the control rate
    /// `rate_hz` (0: continuous).
    pub fn of(sensor: &ForceSensorError, f_set: f64, rate_hz: f64) -> Self {
        let systematic = sensor.bias.abs() + sensor.gain_error.abs() * f_set.abs();
        let readings = (STEADY_WINDOW_S * rate_hz).floor().max(1.0);
        Self {
            reading_n: systematic + NOISE_FLOOR_SIGMAS * sensor.noise_std,
            mean_n: systematic + NOISE_FLOOR_SIGMAS * sensor.noise_std / readings.sqrt(),
        }
    }
}

/// The surface circle of the task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Radius R, m.
    pub radius: f64,
    /// beta = atan2(l2 sin theta2*, l1 + l2 cos theta2*), rad: the tip's polar angle
    /// is theta1 + beta with the undeformed arm's elbow at theta2* on the circle.
    pub beta: f64,
    /// theta2*, rad: the undeformed arm's elbow with its tip on the circle (the
    /// sign of the elbow branch).
    pub elbow: f64,
}

/// The contact mode at the end of each control period: `(t, in contact)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactTrace {
    /// Period end times, s, increasing.
    pub t: Vec<f64>,
    /// The simulator's contact mode is not free at `t`.
    pub in_contact: Vec<bool>,
}

/// One comparison row's figures (`None`: not defined for this run, an empty cell).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Metrics {
    /// Time of the first touch, s.
    pub first_touch_s: Option<f64>,
    /// Largest normal force within [`IMPACT_WINDOW_S`] after the first touch, N:
    /// on a compliant surface the force peak of the first touch; on a rigid one
    /// the largest row of the constraint force after the impact, not the impact
    /// (an impulse: [`Metrics::impact_impulse_ns`]).
    pub impact_peak_n: Option<f64>,
    /// The normal impulse the rigid contact's impact map applied at the first
    /// touch, N s (`None` on a compliant surface, which applies none).
    pub impact_impulse_ns: Option<f64>,
    /// The sum of the normal impulses of every impact and stick impulse of the
    /// run, N s (rigid surface, at least one impact).
    pub impact_impulse_total_ns: Option<f64>,
    /// Energy lost in the first touch, J: the energy balance's contact
    /// dissipation (compliant surface) plus its impact term (rigid surface) over
    /// [`IMPACT_WINDOW_S`] after the touch ([`impact_energy_loss`]).
    pub impact_energy_loss_j: Option<f64>,
    /// Contact-to-free transitions after the first touch.
    pub lift_offs: Option<u64>,
    /// Time off the surface after the first touch, s.
    pub lift_off_time_s: Option<f64>,
    /// The largest F - F* after the impact window over F* at the end of the run,
    /// %.
    pub force_overshoot_pct: Option<f64>,
    /// Time from the first touch to the instant from which |F - F*| <= 5 % F*
    /// holds (row by row) to the end, s.
    pub settling_time_s: Option<f64>,
    /// Mean of F - F* over the last [`STEADY_WINDOW_S`], N.
    pub steady_force_error_mean_n: Option<f64>,
    /// RMS of F - F* over the last [`STEADY_WINDOW_S`], N.
    pub steady_force_error_rms_n: Option<f64>,
    /// The force noise floor of one reading, N ([`NoiseFloor::reading_n`];
    /// `None` with an ideal force sensor or no surface).
    pub force_noise_floor_n: Option<f64>,
    /// |steady_force_error_mean_n| <= [`NoiseFloor::mean_n`].
    pub steady_force_error_mean_at_noise_floor: Option<bool>,
    /// steady_force_error_rms_n <= [`NoiseFloor::reading_n`].
    pub steady_force_error_rms_at_noise_floor: Option<bool>,
    /// The overshoot's peak F - F* <= [`NoiseFloor::reading_n`].
    pub force_overshoot_at_noise_floor: Option<bool>,
    /// The settling band's half-width, 5 % F*, <= [`NoiseFloor::reading_n`]
    /// (entering the band is chance); with a touch, in a finished run.
    pub settling_time_at_noise_floor: Option<bool>,
    /// RMS of the tangential (arc-length) tracking error of the true (deflected)
    /// tip against the task's reference point after the first touch, m.
    pub tracking_error_rms_m: Option<f64>,
    /// Largest |tangential tracking error| of the true tip after the first touch, m.
    pub tracking_error_max_m: Option<f64>,
    /// RMS of the same error of the rigid-tip estimate (the tip from the joint
    /// angles alone, as a rig computes it) after the first touch, m.
    pub tracking_error_rigid_rms_m: Option<f64>,
    /// Largest |that error|, m.
    pub tracking_error_rigid_max_m: Option<f64>,
    /// RMS of theta_i - theta_i^ref after the first touch, rad: theta^ref the
    /// undeformed arm's inverse kinematics of the reference point.
    pub joint_error_rms_rad: Option<[f64; 2]>,
    /// Largest |theta_i - theta_i^ref| after the first touch, rad.
    pub joint_error_max_rad: Option<[f64; 2]>,
    /// Largest |gap| (the tip's signed distance from the surface) over the rows in
    /// contact, m.
    pub constraint_drift_max_m: Option<f64>,
    /// Largest |tip deflection|, mm.
    pub tip_deflection_peak_mm: Option<f64>,
    /// max - min of the tip deflection over the last [`STEADY_WINDOW_S`], mm.
    pub tip_deflection_ripple_mm: Option<f64>,
    /// Largest |tau1|, |tau2|, N m.
    pub tau_peak_nm: Option<[f64; 2]>,
    /// RMS of tau1, tau2, N m.
    pub tau_rms_nm: Option<[f64; 2]>,
    /// The largest tip deflection over link length, max_i max_t |w_i(l_i)| / l_i
    /// over the flexible links, from the state at the end of every control period
    /// ([`DeflectionMonitor`]); `None` until [`Metrics::with_deflection`] gives it.
    pub deflection_ratio_max: Option<f64>,
    /// The link (1 or 2) of `deflection_ratio_max`.
    pub deflection_ratio_link: Option<u64>,
    /// `deflection_ratio_max > sim.deflection_warn`: the run left the
    /// small-deflection beam model's range.
    pub beyond_linear_range: Option<bool>,
}

impl Metrics {
    /// These figures with the range-of-validity monitor's (`deflection_ratio_max`,
    /// its link, `beyond_linear_range`): the simulator's
    /// [`RunStats::deflection`](crate::sim::RunStats::deflection).
    pub fn with_deflection(mut self, monitor: &DeflectionMonitor) -> Self {
        self.deflection_ratio_max = Some(monitor.ratio_max());
        self.deflection_ratio_link = Some(monitor.link());
        self.beyond_linear_range = Some(monitor.beyond_linear_range());
        self
    }

    /// These figures with the impulses of the rigid contact's events
    /// (`impact_impulse_ns`, `impact_impulse_total_ns`).
    pub fn with_impulses(mut self, impulses: &ImpulseStats) -> Self {
        self.impact_impulse_ns = impulses.first;
        self.impact_impulse_total_ns = (impulses.impacts > 0).then_some(impulses.normal_sum);
        self
    }

    /// These figures with the simulator's: [`Metrics::with_deflection`] and
    /// [`Metrics::with_impulses`].
    pub fn with_stats(self, stats: &RunStats) -> Self {
        self.with_deflection(&stats.deflection).with_impulses(&stats.impulses)
    }

    /// Sets the noise-floor figures from the task's force sensor, the set force at
    /// the last row `f_end` and whether the run `finished` (the settling flag is
    /// that of a finished run with a touch); the same for the whole log and the
    /// streaming form.
    pub(crate) fn set_noise_floor(&mut self, task: &Task, f_end: f64, finished: bool) {
        if task.surface.is_none() {
            return;
        }
        let floor = task.force_sensor.filter(|_| f_end.is_finite()).map(|s| NoiseFloor::of(&s, f_end, task.control_rate_hz));
        self.force_noise_floor_n = floor.map(|f| f.reading_n);
        let below = |x: f64, limit: fn(&NoiseFloor) -> f64| floor.is_some_and(|f| x <= limit(&f));
        self.steady_force_error_mean_at_noise_floor = self.steady_force_error_mean_n.map(|e| below(e.abs(), |f| f.mean_n));
        self.steady_force_error_rms_at_noise_floor = self.steady_force_error_rms_n.map(|e| below(e, |f| f.reading_n));
        self.force_overshoot_at_noise_floor = self.force_overshoot_pct.map(|o| below(o / 100.0 * f_end, |f| f.reading_n));
        self.settling_time_at_noise_floor =
            (finished && self.first_touch_s.is_some() && f_end.is_finite()).then(|| below(SETTLING_BAND * f_end, |f| f.reading_n));
    }

    /// The figures of a run: `log` and `trace` up to where it stopped, `first_touch`
    /// from the simulator, `finished` whether it reached its duration (the
    /// steady-state figures and the settling time need the whole run).
    pub fn of(log: &Log, trace: &ContactTrace, first_touch: Option<f64>, finished: bool, task: &Task) -> Self {
        let mut m = Self { first_touch_s: first_touch, ..Self::default() };
        if log.is_empty() {
            return m;
        }
        let t = &log.t;
        let f = &log.normal_force;
        // The set force of each row (NaN where the log has none: an older log).
        let fd: Vec<f64> = (0..t.len()).map(|i| log.force_desired.get(i).copied().unwrap_or(f64::NAN)).collect();
        let fd = &fd[..];
        let surface = task.surface.is_some();
        let t_end = t[t.len() - 1];

        if surface {
            if let Some(tc) = first_touch {
                m.impact_peak_n = impact_peak(t, f, tc);
                if log.residual.len() == log.len() {
                    let lost: Vec<f64> =
                        log.dissipation_impact.iter().zip(&log.dissipation_contact).map(|(a, b)| a + b).collect();
                    m.impact_energy_loss_j = impact_energy_loss(t, &lost, tc).filter(|x| !x.is_nan());
                }
                let (n, off) = lift_offs(&trace.t, &trace.in_contact, tc);
                m.lift_offs = Some(n);
                m.lift_off_time_s = Some(off);
                m.force_overshoot_pct = overshoot_pct(t, f, fd, tc);
                if finished {
                    m.settling_time_s = settling_time(t, f, fd, tc);
                }
            }
            if finished {
                let (mean, rms) = steady_error(t, f, fd, t_end);
                m.steady_force_error_mean_n = mean;
                m.steady_force_error_rms_n = rms;
            }
            m.constraint_drift_max_m = constraint_drift(&log.in_contact, &log.gap);
        }
        if let (Some(e), Some(tc)) = (task.tracking_errors(log), first_touch) {
            let after = |e: &[f64]| -> Vec<f64> { t.iter().zip(e).filter(|(ti, _)| **ti >= tc).map(|(_, e)| *e).collect() };
            let true_tip = after(&e);
            m.tracking_error_rms_m = rms(&true_tip);
            m.tracking_error_max_m = abs_max(&true_tip);
            let rigid: Vec<f64> = (0..t.len()).map(|i| task.rigid_tracking_error_at(t[i], theta_of(log, i)).unwrap_or(f64::NAN)).collect();
            let rigid = after(&rigid);
            m.tracking_error_rigid_rms_m = rms(&rigid);
            m.tracking_error_rigid_max_m = abs_max(&rigid);
            let joint: Vec<[f64; 2]> = (0..t.len()).map(|i| task.joint_errors_at(t[i], theta_of(log, i)).unwrap_or([f64::NAN; 2])).collect();
            let joint = |k: usize| after(&joint.iter().map(|e| e[k]).collect::<Vec<f64>>());
            let (j1, j2) = (joint(0), joint(1));
            if let (Some(r1), Some(r2), Some(p1), Some(p2)) = (rms(&j1), rms(&j2), abs_max(&j1), abs_max(&j2)) {
                m.joint_error_rms_rad = Some([r1, r2]);
                m.joint_error_max_rad = Some([p1, p2]);
            }
        }
        let deflection_mm: Vec<f64> = log.tip_deflection.iter().map(|d| 1e3 * d).collect();
        m.tip_deflection_peak_mm = abs_max(&deflection_mm);
        if finished {
            m.tip_deflection_ripple_mm = ripple(t, &deflection_mm, t_end);
        }
        let tau = |k: usize| -> Vec<f64> { log.tau.iter().skip(k).step_by(2).copied().collect() };
        let (tau1, tau2) = (tau(0), tau(1));
        if let (Some(p1), Some(p2), Some(r1), Some(r2)) = (abs_max(&tau1), abs_max(&tau2), rms(&tau1), rms(&tau2)) {
            m.tau_peak_nm = Some([p1, p2]);
            m.tau_rms_nm = Some([r1, r2]);
        }
        m.set_noise_floor(task, fd[fd.len() - 1], finished);
        m
    }
}

/// The joint angles of row `i` of `log`.
/// (NaN where a log made by hand lacks them).
pub(crate) fn theta_of(log: &Log, i: usize) -> [f64; 2] {
    [0, 1].map(|k| log.theta.get(2 * i + k).copied().unwrap_or(f64::NAN))
}

/// Raises the running peak `peak` to `|x|` if it is larger: the one update of every
/// "max |x| over the rows" figure a run is fed into row by row (a NaN `x` leaves
/// the peak as it is, as `f64::max` does).
#[inline]
pub(crate) fn raise_peak(peak: &mut f64, x: f64) {
    *peak = peak.max(x.abs());
}

/// Largest |x|; `None` for no values.
pub fn abs_max(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().map(|v| v.abs()).fold(0.0, f64::max))
}

/// Root mean square; `None` for no values.
pub fn rms(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt())
}

/// Largest force `f` at the rows with `tc <= t <= tc + IMPACT_WINDOW_S`.
pub fn impact_peak(t: &[f64], f: &[f64], tc: f64) -> Option<f64> {
    let w: Vec<f64> = t.iter().zip(f).filter(|(ti, _)| **ti >= tc && **ti <= tc + IMPACT_WINDOW_S).map(|(_, f)| *f).collect();
    (!w.is_empty()).then(|| w.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

/// Energy lost in the first touch at `tc`, J, from the energy balance's
/// cumulative loss `lost` of each row (its impact term plus its contact
/// dissipation): the loss at the last row with `t <= tc + IMPACT_WINDOW_S` minus
/// that at the last row before `tc` (0 without one: nothing is lost before the
/// first touch, the first contact event); `None` when no row lies in
/// `[tc, tc + IMPACT_WINDOW_S]`.
pub fn impact_energy_loss(t: &[f64], lost: &[f64], tc: f64) -> Option<f64> {
    let before = (0..t.len()).rfind(|&i| t[i] < tc).map_or(0.0, |i| lost[i]);
    let end = (0..t.len()).rfind(|&i| t[i] >= tc && t[i] <= tc + IMPACT_WINDOW_S)?;
    Some(lost[end] - before)
}

/// Lift-offs after the first touch `tc` in a contact trace: the number of entries
/// after `tc` in contact at the previous entry and free at this one, and the time
/// off the surface, the sum of the intervals after `tc` ending free.
pub fn lift_offs(t: &[f64], in_contact: &[bool], tc: f64) -> (u64, f64) {
    let (mut n, mut off) = (0, 0.0);
    for k in 1..t.len().min(in_contact.len()) {
        if t[k] <= tc || in_contact[k] {
            continue;
        }
        if in_contact[k - 1] {
            n += 1;
        }
        off += t[k] - t[k - 1].max(tc);
    }
    (n, off)
}

/// The largest `F - F*` over the rows after the impact window, over `F*` at the
/// last row, %: `None` when that `F*` is not > 0, a set force there is NaN (a law
/// with none) or no row follows the window. (With a constant F*: (max F - F*) /
/// F*.)
pub fn overshoot_pct(t: &[f64], f: &[f64], fd: &[f64], tc: f64) -> Option<f64> {
    let after = || (0..t.len()).filter(|&i| t[i] > tc + IMPACT_WINDOW_S);
    if after().any(|i| fd[i].is_nan()) {
        return None;
    }
    let peak = after().map(|i| f[i] - fd[i]).reduce(f64::max)?;
    let f_end = *fd.last()?;
    (f_end > 0.0).then(|| 100.0 * peak / f_end)
}

/// Time from `tc` to the first row at or after `tc` from which every row to the
/// end has |F - F*| <= 5 % F* (each row against its own set force); `None` when
/// the last row is outside the band (or has no set force).
pub fn settling_time(t: &[f64], f: &[f64], fd: &[f64], tc: f64) -> Option<f64> {
    let inside = |i: usize| (f[i] - fd[i]).abs() <= SETTLING_BAND * fd[i];
    let mut first = None;
    for i in (0..t.len()).rev() {
        if t[i] < tc || !inside(i) {
            break;
        }
        first = Some(i);
    }
    first.map(|i| t[i] - tc)
}

/// Mean and RMS of F - F* (each row's own F*) over the rows with `t >= t_end -
/// STEADY_WINDOW_S`; `None` when a set force there is NaN (a law with none).
pub fn steady_error(t: &[f64], f: &[f64], fd: &[f64], t_end: f64) -> (Option<f64>, Option<f64>) {
    let e: Vec<f64> = (0..t.len()).filter(|&i| t[i] >= t_end - STEADY_WINDOW_S).map(|i| f[i] - fd[i]).collect();
    if e.iter().any(|e| e.is_nan()) {
        return (None, None);
    }
    let mean = (!e.is_empty()).then(|| e.iter().sum::<f64>() / e.len() as f64);
    (mean, rms(&e))
}

/// max - min of `x` over the rows with `t >= t_end - STEADY_WINDOW_S`.
pub fn ripple(t: &[f64], x: &[f64], t_end: f64) -> Option<f64> {
    let w: Vec<f64> = t.iter().zip(x).filter(|(ti, _)| **ti >= t_end - STEADY_WINDOW_S).map(|(_, x)| *x).collect();
    let (lo, hi) = w.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    (!w.is_empty()).then_some(hi - lo)
}

/// Largest |gap| over the rows in contact.
pub fn constraint_drift(in_contact: &[bool], gap: &[f64]) -> Option<f64> {
    let e: Vec<f64> = in_contact.iter().zip(gap).filter(|(c, _)| **c).map(|(_, e)| *e).collect();
    abs_max(&e)
}

impl Task {
    /// The task the metrics measure a run of `scenario` against: the plant's
    /// (true) surface and the scenario's tangential reference, theta1*(t) on the
    /// circle about joint 1, s*(t) elsewhere (the set force is in the log).
    pub fn of(scenario: &Scenario) -> Task {
        let f = &scenario.file;
        let surface = f.surface.surface();
        let circle = surface.and_then(|s| s.centred()).map(|_| {
            let (l1, l2) = (f.arm.link1.length, f.arm.link2.length);
            let (a0, _) = scenario.initial_state();
            // The scenario has checked that the circle is reachable and not singular.
            let elbow =
                f.controller.elbow.branch(a0[1]) * elbow_angle_on_circle(l1, l2, f.surface.radius).unwrap_or(0.0);
            Circle { radius: f.surface.radius, beta: (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos()), elbow }
        });
        let (arc_offset, arc_rate) = scenario.arc_length_reference().unwrap_or((0.0, 0.0));
        let (a0, _) = scenario.initial_state();
        let force_sensor = f.sensors.as_ref().map(|s| &s.force).and_then(|fs| {
            let e = ForceSensorError { noise_std: fs.noise_std, bias: fs.bias, gain_error: fs.gain_error };
            (e.noise_std != 0.0 || e.bias != 0.0 || e.gain_error != 0.0).then_some(e)
        });
        Task {
            surface,
            circle,
            theta1_offset: f.controller.theta1_desired.offset,
            theta1_rate: f.controller.theta1_desired.rate,
            arc_offset,
            arc_rate,
            links: [f.arm.link1.length, f.arm.link2.length],
            branch: f.controller.elbow.branch(a0[1]),
            force_sensor,
            control_rate_hz: f.controller.rate_hz,
        }
    }

    /// The desired tip point at `t`, m (base frame): the point of the surface
    /// the task's time law gives, the same for every law. On the circle about
    /// joint 1, at the polar angle phi*(t) = theta1*(t) + beta (the undeformed
    /// arm's tip with theta1 = theta1*(t) and its elbow at theta2* on the circle);
    /// on every other surface, at the arc length s*(t). `None` without a surface.
    pub fn reference_point(&self, t: f64) -> Option<[f64; 2]> {
        match (self.circle, self.surface) {
            (Some(c), _) => {
                let phi = self.theta1_offset + self.theta1_rate * t + c.beta;
                Some([c.radius * phi.cos(), c.radius * phi.sin()])
            }
            (None, Some(surface)) => Some(surface.point_at(self.arc_offset + self.arc_rate * t)),
            (None, None) => None,
        }
    }

    /// The joint angles of the reference point at `t` under the undeformed arm's
    /// inverse kinematics on the task's elbow branch, rad (on the circle about
    /// joint 1 exactly [theta1*(t), theta2*]); `None` without a surface.
    pub fn reference_angles(&self, t: f64) -> Option<[f64; 2]> {
        match self.circle {
            Some(c) => Some([self.theta1_offset + self.theta1_rate * t, c.elbow]),
            None => self.reference_point(t).map(|p| rigid_ik_lengths(self.links[0], self.links[1], p, self.branch).0),
        }
    }

    /// The rigid-tip estimate at the joint angles `theta`: the tip of the
    /// undeformed arm, m.
    pub fn rigid_tip(&self, theta: [f64; 2]) -> [f64; 2] {
        let [l1, l2] = self.links;
        let a = theta[0] + theta[1];
        [l1 * theta[0].cos() + l2 * a.cos(), l1 * theta[0].sin() + l2 * a.sin()]
    }

    /// The tangential tracking error of the rigid-tip estimate at the joint
    /// angles `theta` at `t`, m ([`Task::tracking_error_at`] of
    /// [`Task::rigid_tip`]).
    pub fn rigid_tracking_error_at(&self, t: f64, theta: [f64; 2]) -> Option<f64> {
        self.tracking_error_at(t, self.rigid_tip(theta))
    }

    /// theta_i - theta_i^ref at `t` ([`Task::reference_angles`]), wrapped to
    /// (-pi, pi], rad; `None` without a surface.
    pub fn joint_errors_at(&self, t: f64, theta: [f64; 2]) -> Option<[f64; 2]> {
        self.reference_angles(t).map(|r| [wrap_angle(theta[0] - r[0]), wrap_angle(theta[1] - r[1])])
    }

    /// The tangential tracking error of each row, m ([`tracking_errors`] on the
    /// circle about joint 1, [`arc_errors`] on every other surface); `None`
    /// without a surface.
    pub fn tracking_errors(&self, log: &Log) -> Option<Vec<f64>> {
        match (self.circle, self.surface) {
            (Some(circle), _) => Some(tracking_errors(log, self, circle)),
            (None, Some(surface)) => Some(arc_errors(log, self, &surface)),
            (None, None) => None,
        }
    }

    /// The tangential tracking error of one row (time `t`, s; logged tip, m), m:
    /// [`Task::tracking_errors`] of that row, the one definition both the batch
    /// and the streaming form ([`Accumulator`]) use; `None` without a surface.
    pub fn tracking_error_at(&self, t: f64, tip: [f64; 2]) -> Option<f64> {
        match (self.circle, self.surface) {
            (Some(circle), _) => Some(circle_error(self, circle, t, tip)),
            (None, Some(surface)) => Some(arc_error(self, &surface, t, tip)),
            (None, None) => None,
        }
    }
}

/// The tangential tracking error of each row on a surface other than the circle
/// about joint 1, m: the arc length of the tip's foot on the surface minus s*(t)
/// (the shortest way round on a circle), positive when the tip leads.
pub fn arc_errors(log: &Log, task: &Task, surface: &Surface) -> Vec<f64> {
    log.t.iter().zip(log.tip.chunks_exact(2)).map(|(t, tip)| arc_error(task, surface, *t, [tip[0], tip[1]])).collect()
}

/// [`arc_errors`] of one row.
fn arc_error(task: &Task, surface: &Surface, t: f64, tip: [f64; 2]) -> f64 {
    surface.arc_difference(surface.arc_length(tip), task.arc_offset + task.arc_rate * t)
}

/// The tangential tracking error of each row, m: R (phi - phi*(t)) wrapped to
/// (-pi R, pi R], with phi the tip's polar angle and phi*(t) = theta1*(t) + beta.
pub fn tracking_errors(log: &Log, task: &Task, circle: Circle) -> Vec<f64> {
    log.t.iter().zip(log.tip.chunks_exact(2)).map(|(t, tip)| circle_error(task, circle, *t, [tip[0], tip[1]])).collect()
}

/// [`tracking_errors`] of one row.
fn circle_error(task: &Task, circle: Circle, t: f64, tip: [f64; 2]) -> f64 {
    let phi = tip[1].atan2(tip[0]);
    let phi_ref = task.theta1_offset + task.theta1_rate * t + circle.beta;
    circle.radius * wrap_angle(phi - phi_ref)
}

/// `a` wrapped to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a - TAU * ((a + PI) / TAU).floor();
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// t = 0, 0.1, ..., 10 s.
    fn times() -> Vec<f64> {
        (0..=100).map(|i| i as f64 / 10.0).collect()
    }

    #[test]
    fn impact_peak_is_the_largest_force_in_the_window_after_touch() {
        let t = times();
        // Touch at 2.0 s, a 9 N spike at 2.1 s, 5 N at 2.3 s (after the window).
        let f: Vec<f64> = t.iter().map(|&t| if (t - 2.1).abs() < 1e-9 { 9.0 } else if (t - 2.3).abs() < 1e-9 { 5.0 } else if t >= 2.0 { 1.0 } else { 0.0 }).collect();
        assert_eq!(impact_peak(&t, &f, 2.0), Some(9.0));
        assert_eq!(impact_peak(&t, &f, 20.0), None);
        // The overshoot ignores the impact window: 5 N against 2 N is +150 %.
        let set = |fd: f64| vec![fd; t.len()];
        assert_eq!(overshoot_pct(&t, &f, &set(2.0), 2.0), Some(150.0));
        // Never above the set force: a negative overshoot; F* = 0 or none: none.
        assert_eq!(overshoot_pct(&t, &vec![1.0; t.len()], &set(4.0), 2.0), Some(-75.0));
        assert_eq!(overshoot_pct(&t, &f, &set(0.0), 2.0), None);
        assert_eq!(overshoot_pct(&t, &f, &set(f64::NAN), 2.0), None);
        // Against a set force that changes (here 4 N until 2.3 s, 2 N after): the
        // largest F - F* row by row, over the final F*: the 5 N at 2.3 s is 3 N
        // above its 2 N.
        let ramp: Vec<f64> = t.iter().map(|&t| if t < 2.3 - 1e-9 { 4.0 } else { 2.0 }).collect();
        assert_eq!(overshoot_pct(&t, &f, &ramp, 2.0), Some(150.0));
    }

    #[test]
    fn settling_time_is_from_the_touch_to_the_last_entry_into_the_band() {
        let t = times();
        // F* = 2 N: outside the 5 % band (1.9..=2.1 N) until 4.0 s, except a
        // passage through it at 3.0 s, inside from 4.0 s on.
        let f: Vec<f64> = t
            .iter()
            .map(|&t| if t < 1.0 { 0.0 } else if (t - 3.0).abs() < 1e-9 { 2.0 } else if t < 4.0 - 1e-9 { 2.5 } else { 2.05 })
            .collect();
        let set = vec![2.0; t.len()];
        let s = settling_time(&t, &f, &set, 1.0).unwrap();
        assert!((s - 3.0).abs() < 1e-12, "{s}");
        // The last row outside the band: never settled.
        let mut g = f.clone();
        *g.last_mut().unwrap() = 2.2;
        assert_eq!(settling_time(&t, &g, &set, 1.0), None);
        // In the band from before the touch: settled at the touch.
        assert_eq!(settling_time(&t, &vec![2.0; t.len()], &set, 1.0), Some(0.0));
        // Each row against its own set force: a law asked for 2.5 N until 4 s is in
        // its band from 1 s on (but for the 2 N at 3 s, 20 % below its 2.5 N).
        let own: Vec<f64> = t.iter().map(|&t| if t < 4.0 - 1e-9 { 2.5 } else { 2.05 }).collect();
        let s = settling_time(&t, &f, &own, 1.0).unwrap();
        assert!((s - 2.1).abs() < 1e-12, "{s}");
        // No set force: no settling time.
        assert_eq!(settling_time(&t, &f, &vec![f64::NAN; t.len()], 1.0), None);
    }

    #[test]
    fn lift_offs_count_contact_to_free_after_the_touch_and_their_time() {
        let t = times();
        // Contact from 1.0 s, off over (3.0, 3.5], on again, off over (6.0, 6.2]
        // then on to the end; a release before the touch time is not counted.
        let c: Vec<bool> = t
            .iter()
            .map(|&t| {
                let off = (t > 3.0 + 1e-9 && t < 3.5 + 1e-9) || (t > 6.0 + 1e-9 && t < 6.2 + 1e-9);
                (0.45..0.55).contains(&t) || (t >= 1.0 - 1e-9 && !off)
            })
            .collect();
        let (n, off) = lift_offs(&t, &c, 1.0);
        assert_eq!(n, 2);
        assert!((off - 0.7).abs() < 1e-12, "{off}");
        assert_eq!(lift_offs(&t, &vec![true; t.len()], 1.0), (0, 0.0));
    }

    #[test]
    fn steady_error_and_ripple_use_the_last_three_seconds() {
        let t = times();
        // F = 3 N before 7 s, then 1.5 and 2.5 alternating around F* = 2 N.
        let f: Vec<f64> = t.iter().enumerate().map(|(i, &t)| if t < 7.0 - 1e-9 { 3.0 } else if i % 2 == 0 { 2.5 } else { 1.5 }).collect();
        let (mean, rms) = steady_error(&t, &f, &vec![2.0; t.len()], 10.0);
        // Rows 70..=100: 16 even (2.5), 15 odd (1.5).
        assert!((mean.unwrap() - (16.0 * 0.5 - 15.0 * 0.5) / 31.0).abs() < 1e-12);
        assert!((rms.unwrap() - 0.5).abs() < 1e-12);
        // Deflection: a sine of 0.4 mm amplitude after 7 s, larger before.
        let d: Vec<f64> = t.iter().map(|&t| if t < 7.0 - 1e-9 { 5.0 } else { 0.4 * (std::f64::consts::FRAC_PI_2 * 10.0 * t).sin() }).collect();
        let r = ripple(&t, &d, 10.0).unwrap();
        assert!((r - 0.8).abs() < 1e-9, "{r}");
        assert_eq!(abs_max(&d), Some(5.0));
    }

    /// The task of the tests on the circle R = 0.5 m about joint 1: beta = 0.25 rad,
    /// theta1*(t) = 0.1 + 0.5 t.
    pub(super) fn circle_task() -> Task {
        Task {
            surface: Some(Surface::centred_circle(0.5, crate::constraint::Side::Outside)),
            circle: Some(Circle { radius: 0.5, beta: 0.25, elbow: 0.5 }),
            theta1_offset: 0.1,
            theta1_rate: 0.5,
            arc_offset: 0.0,
            arc_rate: 0.0,
            links: [0.3, 0.3],
            branch: 1.0,
            force_sensor: None,
            control_rate_hz: 1000.0,
        }
    }

    #[test]
    fn drift_tracking_and_torques_on_a_small_log() {
        let task = circle_task();
        let circle = task.circle.unwrap();
        let mut log = Log { modes: 1, ..Log::default() };
        for (i, t) in [0.0, 1.0, 2.0, 3.0].into_iter().enumerate() {
            // The tip 0.01 rad ahead of its reference, then 0.02 rad behind.
            let lag = if i < 2 { 0.01 } else { -0.02 };
            let phi = 0.1 + 0.5 * t + 0.25 + lag;
            log.t.push(t);
            log.tip.extend([0.5 * phi.cos(), 0.5 * phi.sin()]);
            log.tip_deflection.push(1e-3 * i as f64);
            log.tau.extend([i as f64, -2.0]);
            log.in_contact.push(i >= 1);
            log.gap.push([5e-3, 1e-9, -3e-9, 2e-9][i]);
            log.normal_force.push(if i >= 1 { 1.0 } else { 0.0 });
            log.force_desired.push(1.0);
            log.theta.extend([0.0; 2]);
        }
        let e = tracking_errors(&log, &task, circle);
        assert!((e[0] - 0.005).abs() < 1e-12 && (e[3] + 0.01).abs() < 1e-12, "{e:?}");
        assert_eq!(constraint_drift(&log.in_contact, &log.gap), Some(3e-9));
        let trace = ContactTrace { t: log.t.clone(), in_contact: log.in_contact.clone() };
        let m = Metrics::of(&log, &trace, Some(1.0), true, &task);
        // After the touch: errors 0.005, -0.01, -0.01.
        assert!((m.tracking_error_max_m.unwrap() - 0.01).abs() < 1e-12);
        assert!((m.tracking_error_rms_m.unwrap() - (0.000225f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(m.tau_peak_nm, Some([3.0, 2.0]));
        assert!((m.tau_rms_nm.unwrap()[0] - (14.0f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(m.tip_deflection_peak_mm, Some(3.0));
        assert_eq!((m.lift_offs, m.lift_off_time_s), (Some(0), Some(0.0)));
        // A run that did not finish has no steady-state figures.
        let m = Metrics::of(&log, &trace, Some(1.0), false, &task);
        assert_eq!((m.settling_time_s, m.steady_force_error_mean_n, m.tip_deflection_ripple_mm), (None, None, None));
        // Never touched: no touch figures; the force error still stands.
        let m = Metrics::of(&log, &trace, None, true, &task);
        assert_eq!((m.first_touch_s, m.impact_peak_n, m.lift_offs, m.tracking_error_rms_m), (None, None, None, None));
        assert!(m.steady_force_error_mean_n.is_some());
    }

    #[test]
    fn arc_length_errors_along_a_wall() {
        use crate::constraint::{Shape, Side};
        // The wall X = 0.7 m, free side inside: arc length = Y; s*(t) = -0.25 + 0.1 t.
        let wall = Surface { shape: Shape::Line { point: [0.7, 0.0], normal: [1.0, 0.0] }, side: Side::Inside };
        let task = Task {
            surface: Some(wall),
            circle: None,
            theta1_offset: 0.0,
            theta1_rate: 0.0,
            arc_offset: -0.25,
            arc_rate: 0.1,
            links: [0.5, 0.5],
            branch: 1.0,
            force_sensor: None,
            control_rate_hz: 1000.0,
        };
        let mut log = Log { modes: 1, ..Log::default() };
        // At t = 1 s the tip lags 10 mm, at 2 s 2 mm.
        for (t, y) in [(0.0, -0.25), (1.0, -0.16), (2.0, -0.052)] {
            log.t.push(t);
            // The tip 1 mm inside the wall: X does not enter the arc length.
            log.tip.extend([0.699, y]);
        }
        let e = task.tracking_errors(&log).unwrap();
        assert!(e[0].abs() < 1e-12 && (e[1] + 0.01).abs() < 1e-12 && (e[2] + 0.002).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn impact_energy_loss_is_the_balance_loss_over_the_window() {
        let t = times();
        // Loss 0 before the touch at 2.0 s, 0.3 J at it, then 0.5 J/s: over
        // [2.0, 2.2] the loss is 0.3 + 0.1 J; a later loss is not the touch's.
        let lost: Vec<f64> = t.iter().map(|&t| if t < 2.0 - 1e-9 { 0.0 } else { 0.3 + 0.5 * (t - 2.0) }).collect();
        assert!((impact_energy_loss(&t, &lost, 2.0).unwrap() - 0.4).abs() < 1e-12);
        // A loss before the touch (a run cut from a longer one) is subtracted.
        let offset: Vec<f64> = lost.iter().map(|l| l + 1.0).collect();
        assert!((impact_energy_loss(&t, &offset, 2.0).unwrap() - 0.4).abs() < 1e-12);
        // A touch between rows: from the row before it.
        assert!((impact_energy_loss(&t, &lost, 1.95).unwrap() - (0.3 + 0.5 * 0.1)).abs() < 1e-12);
        assert_eq!(impact_energy_loss(&t, &lost, 20.0), None);
    }

    #[test]
    fn impulses_come_from_the_simulator() {
        let stats = ImpulseStats { first: Some(0.25), impacts: 3, normal_sum: 0.4, tangential_sum: 0.0 };
        let m = Metrics::default().with_impulses(&stats);
        assert_eq!((m.impact_impulse_ns, m.impact_impulse_total_ns), (Some(0.25), Some(0.4)));
        let m = Metrics::default().with_impulses(&ImpulseStats::default());
        assert_eq!((m.impact_impulse_ns, m.impact_impulse_total_ns), (None, None));
    }

    /// A log on `task`'s circle whose joints are at the reference angles plus
    /// `offset` (rad) at t = 0, 0.5, ..., 5 s, the true tip at the rigid tip.
    fn joint_log(task: &Task, offset: [f64; 2]) -> Log {
        let mut log = Log { modes: 1, ..Log::default() };
        for i in 0..=10 {
            let t = 0.5 * i as f64;
            let r = task.reference_angles(t).unwrap();
            let theta = [r[0] + offset[0], r[1] + offset[1]];
            log.t.push(t);
            log.theta.extend(theta);
            log.tip.extend(task.rigid_tip(theta));
            log.tip_deflection.push(0.0);
            log.tau.extend([0.0; 2]);
            log.in_contact.push(true);
            log.gap.push(0.0);
            log.normal_force.push(1.0);
            log.force_desired.push(1.0);
        }
        log
    }

    #[test]
    fn a_law_on_the_reference_has_no_error_and_an_offset_law_its_offset() {
        // The circle R = 0.5 m about joint 1 with l1 = l2 = 0.3 m: theta2* and beta
        // of the undeformed arm with its tip on the circle.
        let (l1, l2, r) = (0.3f64, 0.3f64, 0.5f64);
        let elbow = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
        let mut task = circle_task();
        task.circle = Some(Circle { radius: r, beta: (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos()), elbow });
        let trace = ContactTrace::default();
        let exact = Metrics::of(&joint_log(&task, [0.0; 2]), &trace, Some(0.0), true, &task);
        for e in [exact.tracking_error_rms_m, exact.tracking_error_rigid_max_m] {
            assert!(e.unwrap() < 1e-12, "{exact:?}");
        }
        assert!(exact.joint_error_max_rad.unwrap().iter().all(|e| *e < 1e-12));
        // theta1 ahead by 0.01 rad: the tip turns by 0.01 rad about joint 1, R 0.01 m
        // of arc, for the true tip (here the rigid one) and the estimate alike.
        let ahead = Metrics::of(&joint_log(&task, [0.01, 0.0]), &trace, Some(0.0), true, &task);
        for e in [ahead.tracking_error_rms_m, ahead.tracking_error_max_m, ahead.tracking_error_rigid_rms_m] {
            assert!((e.unwrap() - r * 0.01).abs() < 1e-12, "{ahead:?}");
        }
        let [j1, j2] = ahead.joint_error_rms_rad.unwrap();
        assert!((j1 - 0.01).abs() < 1e-12 && j2 < 1e-12);
        // On a wall, the inverse kinematics of the point s*(t): exact gives 0.
        use crate::constraint::{Shape, Side};
        let wall = Surface { shape: Shape::Line { point: [0.5, 0.0], normal: [1.0, 0.0] }, side: Side::Inside };
        let task = Task { circle: None, surface: Some(wall), arc_offset: -0.1, arc_rate: 0.05, ..circle_task() };
        let mut log = joint_log(&task, [0.0; 2]);
        let m = Metrics::of(&log, &trace, Some(0.0), true, &task);
        assert!(m.tracking_error_rigid_max_m.unwrap() < 1e-12 && m.joint_error_max_rad.unwrap().iter().all(|e| *e < 1e-12), "{m:?}");
        // The true tip 3 mm along the wall ahead of the rigid one: the true-tip
        // error is 3 mm, the estimate's still 0.
        for k in 0..log.len() {
            log.tip[2 * k + 1] += 3e-3;
        }
        let m = Metrics::of(&log, &trace, Some(0.0), true, &task);
        assert!((m.tracking_error_max_m.unwrap() - 3e-3).abs() < 1e-12 && m.tracking_error_rigid_max_m.unwrap() < 1e-12);
    }

    #[test]
    fn force_figures_below_the_noise_floor_are_flagged() {
        let sensor = ForceSensorError { noise_std: 0.1, bias: 0.05, gain_error: 0.01 };
        // F* = 10 N at 1 kHz: one reading 0.05 + 0.1 + 0.2 = 0.35 N; the 3 s mean
        // over 3000 readings 0.15 + 0.2 / sqrt(3000).
        let floor = NoiseFloor::of(&sensor, 10.0, 1000.0);
        assert!((floor.reading_n - 0.35).abs() < 1e-12);
        assert!((floor.mean_n - (0.15 + 0.2 / 3000f64.sqrt())).abs() < 1e-12);
        let mut task = circle_task();
        task.force_sensor = Some(sensor);
        let mut m = Metrics {
            first_touch_s: Some(1.0),
            steady_force_error_mean_n: Some(-0.152),
            steady_force_error_rms_n: Some(0.3),
            force_overshoot_pct: Some(4.0),
            settling_time_s: Some(0.5),
            ..Metrics::default()
        };
        m.set_noise_floor(&task, 10.0, true);
        assert_eq!(m.force_noise_floor_n, Some(floor.reading_n));
        // |mean| 0.152 <= 0.1537; RMS 0.3 <= 0.35; overshoot 0.4 N > 0.35 N; band 0.5 N > 0.35 N.
        assert_eq!(m.steady_force_error_mean_at_noise_floor, Some(true));
        assert_eq!(m.steady_force_error_rms_at_noise_floor, Some(true));
        assert_eq!(m.force_overshoot_at_noise_floor, Some(false));
        assert_eq!(m.settling_time_at_noise_floor, Some(false));
        // At F* = 5 N the band is 0.25 N, inside one reading's 0.3 N floor.
        m.set_noise_floor(&task, 5.0, true);
        assert_eq!(m.settling_time_at_noise_floor, Some(true));
        // An ideal sensor: every figure stands (false), no floor.
        task.force_sensor = None;
        m.set_noise_floor(&task, 10.0, true);
        assert_eq!((m.force_noise_floor_n, m.steady_force_error_rms_at_noise_floor), (None, Some(false)));
    }

    #[test]
    fn angles_wrap_into_the_half_open_interval() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(0.5), 0.5);
        assert!((wrap_angle(2.0 * PI + 0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.5 * PI) + 0.5 * PI).abs() < 1e-12);
    }
}
