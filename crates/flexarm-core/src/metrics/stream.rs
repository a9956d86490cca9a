//! The streaming form of [`Metrics::of`]: an accumulator fed a run's rows in
//! pieces, as a simulator logs them and a caller drops them (`flexarm run` streams
//! its log, the Gymnasium task steps), whose [`Accumulator::metrics`] equals
//! `Metrics::of` on the same rows to the bit.
//!
//! Memory is bounded whatever the duration: the rows of the last
//! [`STEADY_WINDOW_S`] (the steady-state figures and the ripple are known only
//! once the run's end is), the settling band's last violation, running peaks and
//! sums. Every sum adds the same terms in the same order as the batch functions
//! (from -0.0, the neutral element of `f64`'s `Sum`), every peak folds them in the
//! same order, and the windowed figures are the batch functions themselves on the
//! kept rows: hence the equality to the bit, tested on every example.
//!
//! The first touch: a row's figures depend on whether it is at or after the first
//! touch t_c, which the simulator knows at the end of the control period in which
//! the touch happens. The rows of the last instant fed are therefore held back
//! until a later row arrives (by then t_c is known if it is at or before them),
//! and [`Accumulator::add_rows`] and [`Accumulator::add_contact`] take what the
//! simulator knows so far (`Simulator::stats().first_touch`).

use super::{
    raise_peak,
    ripple, steady_error, ContactTrace, Metrics, Task, IMPACT_WINDOW_S, SETTLING_BAND, STEADY_WINDOW_S,
};
use crate::sim::Log;
use std::collections::VecDeque;

/// One row, as much of it as the metrics read.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row {
    t: f64,
    /// Normal force F, N.
    f: f64,
    /// The set force F*, N (NaN: none).
    fd: f64,
    in_contact: bool,
    gap: f64,
    tip: [f64; 2],
    /// Joint angles, rad.
    theta: [f64; 2],
    /// The energy balance's impact term plus its contact dissipation, J (NaN
    /// without the balance's columns).
    lost: f64,
    /// Tip deflection, mm.
    deflection_mm: f64,
    tau: [f64; 2],
}

impl Row {
    fn of(log: &Log, i: usize) -> Self {
        Self {
            t: log.t[i],
            f: log.normal_force[i],
            fd: log.force_desired.get(i).copied().unwrap_or(f64::NAN),
            in_contact: log.in_contact[i],
            gap: log.gap[i],
            tip: [log.tip[2 * i], log.tip[2 * i + 1]],
            theta: super::theta_of(log, i),
            lost: match (log.residual.len() == log.len(), log.dissipation_impact.get(i), log.dissipation_contact.get(i)) {
                (true, Some(a), Some(b)) => a + b,
                _ => f64::NAN,
            },
            deflection_mm: 1e3 * log.tip_deflection[i],
            tau: [log.tau[2 * i], log.tau[2 * i + 1]],
        }
    }
}

/// The figures of [`Metrics`] of a run fed to it in pieces: each row once, in
/// order ([`Accumulator::add_rows`]), and the contact trace's entries in order
/// ([`Accumulator::add_contact`]).
///
/// ```
/// use flexarm_core::metrics::{Accumulator, Task};
/// use flexarm_core::sim::{ContactMode, Simulator};
/// use flexarm_core::Scenario;
///
/// let scenario = Scenario::load("../../examples/choi1998.toml")
///     .unwrap()
///     .replace(&[("sim.duration".to_string(), toml::Value::Float(4.0))])
///     .unwrap();
/// let task = Task::of(&scenario);
/// let mut sim = Simulator::new(&scenario).unwrap();
/// let mut acc = Accumulator::new(task);
/// let contact = |sim: &Simulator| sim.plant().mode != ContactMode::Free;
/// acc.add_contact(sim.t(), contact(&sim), None);
/// while !sim.finished() {
///     sim.step().unwrap();
///     let touch = sim.stats().first_touch;
///     acc.add_contact(sim.t(), contact(&sim), touch);
///     // Each period's rows, then dropped: the run never holds its whole log.
///     acc.add_rows(sim.log(), touch);
///     sim.clear_log();
/// }
/// // The range-of-validity monitor follows the state, not the rows: the
/// // simulator's, given at the end.
/// let m = acc.metrics(true).with_stats(&sim.stats());
/// assert!(m.deflection_ratio_max.is_some_and(|r| r > 0.0 && r < 0.1));
/// assert!(m.first_touch_s.is_some() && m.settling_time_s.is_some());
/// // The same figures as from the whole log (`batch::evaluate` keeps it), to the bit.
/// let whole = flexarm_core::batch::evaluate(&scenario, false).metrics.metrics;
/// assert_eq!(format!("{m:?}"), format!("{whole:?}"));
/// ```
#[derive(Clone, Debug)]
pub struct Accumulator {
    task: Task,
    first_touch: Option<f64>,
    rows: usize,
    /// The rows of the latest instant fed, not yet taken in (see the module's
    /// documentation).
    held: Vec<Row>,
    /// The rows with t >= (latest t) - STEADY_WINDOW_S, taken in.
    window: VecDeque<Row>,
    /// The set force of the last row taken in.
    fd_last: f64,
    /// max F over the impact window.
    impact_peak: f64,
    impact_rows: usize,
    /// After the impact window: max (F - F*), whether a set force was NaN.
    overshoot_peak: Option<f64>,
    overshoot_nan: bool,
    /// The time of the first row after the last row outside the settling band
    /// (or before the touch); `None` when the last row was outside.
    settled_from: Option<f64>,
    /// max |gap| over the rows in contact, and their count.
    drift_max: f64,
    drift_rows: usize,
    /// Sum of e^2, max |e| and count of the tracking errors at t >= t_c.
    tracking_sq: f64,
    tracking_max: f64,
    tracking_rows: usize,
    /// The same of the rigid-tip estimate's error, and of the joint errors.
    rigid_sq: f64,
    rigid_max: f64,
    joint_sq: [f64; 2],
    joint_max: [f64; 2],
    /// The balance's loss at the last row before the touch, and at the last row
    /// of the impact window.
    loss_before: f64,
    loss_end: Option<f64>,
    deflection_peak: f64,
    tau_peak: [f64; 2],
    tau_sq: [f64; 2],
    /// The previous trace entry, lift-offs and time off the surface after t_c.
    previous_contact: Option<(f64, bool)>,
    lift_offs: u64,
    lift_off_time: f64,
}

impl Accumulator {
    /// An accumulator of the figures of a run of `task`, no rows yet.
    pub fn new(task: Task) -> Self {
        Self {
            task,
            first_touch: None,
            rows: 0,
            held: Vec::new(),
            window: VecDeque::new(),
            fd_last: f64::NAN,
            impact_peak: f64::NEG_INFINITY,
            impact_rows: 0,
            overshoot_peak: None,
            overshoot_nan: false,
            settled_from: None,
            drift_max: 0.0,
            drift_rows: 0,
            // -0.0: the neutral element of f64's `Sum`, as the batch sums start.
            tracking_sq: -0.0,
            tracking_max: 0.0,
            tracking_rows: 0,
            rigid_sq: -0.0,
            rigid_max: 0.0,
            joint_sq: [-0.0; 2],
            joint_max: [0.0; 2],
            loss_before: 0.0,
            loss_end: None,
            deflection_peak: 0.0,
            tau_peak: [0.0; 2],
            tau_sq: [-0.0; 2],
            previous_contact: None,
            lift_offs: 0,
            lift_off_time: 0.0,
        }
    }

    /// The task the figures are measured against.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// The first touch known so far.
    pub fn first_touch(&self) -> Option<f64> {
        self.first_touch
    }

    /// Rows fed so far.
    pub fn rows(&self) -> usize {
        self.rows + self.held.len()
    }

    /// Takes in every row of `log` (the rows after those of earlier calls);
    /// `first_touch` is what the simulator knows after logging them.
    pub fn add_rows(&mut self, log: &Log, first_touch: Option<f64>) {
        self.touch(first_touch);
        for i in 0..log.len() {
            let row = Row::of(log, i);
            // A later instant: the held rows' t_c is known now, if it is theirs.
            if self.held.last().is_some_and(|h| row.t > h.t) {
                for h in std::mem::take(&mut self.held) {
                    self.take(h);
                }
            }
            self.held.push(row);
        }
    }

    /// One entry of the contact trace (the simulator's contact mode at the end of
    /// a control period, and at the start of the run); `first_touch` as in
    /// [`Accumulator::add_rows`].
    pub fn add_contact(&mut self, t: f64, in_contact: bool, first_touch: Option<f64>) {
        self.touch(first_touch);
        // super::lift_offs, one entry at a time (an entry at or before t_c, or
        // while no touch is known, is skipped there too).
        if let (Some((t_prev, c_prev)), Some(tc)) = (self.previous_contact, self.first_touch) {
            if t > tc && !in_contact {
                if c_prev {
                    self.lift_offs += 1;
                }
                self.lift_off_time += t - t_prev.max(tc);
            }
        }
        self.previous_contact = Some((t, in_contact));
    }

    /// Every entry of `trace`, in order ([`Accumulator::add_contact`]).
    pub fn add_trace(&mut self, trace: &ContactTrace, first_touch: Option<f64>) {
        for (t, c) in trace.t.iter().zip(&trace.in_contact) {
            self.add_contact(*t, *c, first_touch);
        }
    }

    fn touch(&mut self, first_touch: Option<f64>) {
        if self.first_touch.is_none() {
            self.first_touch = first_touch;
        }
    }

    /// Takes in one row (its instant no longer the latest, or the end).
    fn take(&mut self, r: Row) {
        self.rows += 1;
        let tc = self.first_touch;
        let after = tc.is_some_and(|tc| r.t >= tc);
        self.fd_last = r.fd;
        if tc.is_none_or(|tc| r.t < tc) {
            self.loss_before = r.lost;
        }
        if self.task.surface.is_some() {
            if let Some(tc) = tc {
                if r.t >= tc && r.t <= tc + IMPACT_WINDOW_S {
                    self.impact_peak = self.impact_peak.max(r.f);
                    self.impact_rows += 1;
                    self.loss_end = Some(r.lost);
                }
                if r.t > tc + IMPACT_WINDOW_S {
                    self.overshoot_nan |= r.fd.is_nan();
                    let e = r.f - r.fd;
                    self.overshoot_peak = Some(self.overshoot_peak.map_or(e, |p| p.max(e)));
                }
            }
            let inside = (r.f - r.fd).abs() <= SETTLING_BAND * r.fd;
            if after && inside {
                self.settled_from.get_or_insert(r.t);
            } else {
                self.settled_from = None;
            }
            if r.in_contact {
                raise_peak(&mut self.drift_max, r.gap);
                self.drift_rows += 1;
            }
        }
        if after {
            if let Some(e) = self.task.tracking_error_at(r.t, r.tip) {
                self.tracking_sq += e * e;
                raise_peak(&mut self.tracking_max, e);
                self.tracking_rows += 1;
                if let (Some(e), Some(j)) = (self.task.rigid_tracking_error_at(r.t, r.theta), self.task.joint_errors_at(r.t, r.theta)) {
                    self.rigid_sq += e * e;
                    raise_peak(&mut self.rigid_max, e);
                    for (k, e) in j.into_iter().enumerate() {
                        self.joint_sq[k] += e * e;
                        raise_peak(&mut self.joint_max[k], e);
                    }
                }
            }
        }
        raise_peak(&mut self.deflection_peak, r.deflection_mm);
        for k in 0..2 {
            raise_peak(&mut self.tau_peak[k], r.tau[k]);
            self.tau_sq[k] += r.tau[k] * r.tau[k];
        }
        // The window of the steady-state figures: every row that may still be in
        // the last STEADY_WINDOW_S of the run.
        self.window.push_back(r);
        while self.window.front().is_some_and(|w| w.t < r.t - STEADY_WINDOW_S) {
            self.window.pop_front();
        }
    }

    /// The figures of the rows so far, as [`Metrics::of`] their whole log with
    /// the trace fed, the first touch known and `finished` (whether the run
    /// reached its duration).
    pub fn metrics(&self, finished: bool) -> Metrics {
        let mut a = self.clone();
        for h in std::mem::take(&mut a.held) {
            a.take(h);
        }
        a.result(finished)
    }

    fn result(&self, finished: bool) -> Metrics {
        let tc = self.first_touch;
        let mut m = Metrics { first_touch_s: tc, ..Metrics::default() };
        if self.rows == 0 {
            return m;
        }
        let t_end = self.window.back().map_or(f64::NAN, |r| r.t);
        let column = |x: fn(&Row) -> f64| -> Vec<f64> { self.window.iter().map(x).collect() };
        let t = column(|r| r.t);
        if self.task.surface.is_some() {
            if let Some(tc) = tc {
                m.impact_peak_n = (self.impact_rows > 0).then_some(self.impact_peak);
                m.impact_energy_loss_j = self.loss_end.map(|e| e - self.loss_before).filter(|x| !x.is_nan());
                m.lift_offs = Some(self.lift_offs);
                m.lift_off_time_s = Some(self.lift_off_time);
                m.force_overshoot_pct = match self.overshoot_peak {
                    Some(peak) if !self.overshoot_nan && self.fd_last > 0.0 => Some(100.0 * peak / self.fd_last),
                    _ => None,
                };
                if finished {
                    m.settling_time_s = self.settled_from.map(|t| t - tc);
                }
            }
            if finished {
                let (mean, rms) = steady_error(&t, &column(|r| r.f), &column(|r| r.fd), t_end);
                m.steady_force_error_mean_n = mean;
                m.steady_force_error_rms_n = rms;
            }
            m.constraint_drift_max_m = (self.drift_rows > 0).then_some(self.drift_max);
        }
        if self.tracking_rows > 0 {
            m.tracking_error_rms_m = Some((self.tracking_sq / self.tracking_rows as f64).sqrt());
            m.tracking_error_max_m = Some(self.tracking_max);
            let n = self.tracking_rows as f64;
            m.tracking_error_rigid_rms_m = Some((self.rigid_sq / n).sqrt());
            m.tracking_error_rigid_max_m = Some(self.rigid_max);
            m.joint_error_rms_rad = Some(self.joint_sq.map(|s| (s / n).sqrt()));
            m.joint_error_max_rad = Some(self.joint_max);
        }
        m.tip_deflection_peak_mm = Some(self.deflection_peak);
        if finished {
            m.tip_deflection_ripple_mm = ripple(&t, &column(|r| r.deflection_mm), t_end);
        }
        let n = self.rows as f64;
        m.tau_peak_nm = Some(self.tau_peak);
        m.tau_rms_nm = Some(self.tau_sq.map(|s| (s / n).sqrt()));
        m.set_noise_floor(&self.task, self.fd_last, finished);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 101 rows, t = 0, 0.1, ..., 10 s, on the circle R = 0.5 m: the tip lagging its
    /// reference by a varying angle, a force that overshoots its 2 N and settles,
    /// contact from 2 s (the touch) with a lift-off over (5, 5.3]; joint angles
    /// off their reference, the balance's losses growing from the touch, a force
    /// sensor with noise.
    fn case() -> (Log, ContactTrace, Task) {
        let mut task = super::super::tests::circle_task();
        task.force_sensor = Some(super::super::ForceSensorError { noise_std: 0.05, bias: 0.01, gain_error: 0.0 });
        let mut log = Log { modes: 1, ..Log::default() };
        let mut trace = ContactTrace::default();
        for i in 0..=100 {
            let t = i as f64 / 10.0;
            let contact = t >= 2.0 - 1e-9 && !(t > 5.0 + 1e-9 && t < 5.3 + 1e-9);
            let phi = 0.1 + 0.5 * t + 0.25 + 0.01 * (3.0 * t).sin();
            log.t.push(t);
            log.tip.extend([0.5 * phi.cos(), 0.5 * phi.sin()]);
            log.tip_deflection.push(1e-3 * (7.0 * t).cos());
            log.tau.extend([(2.0 * t).sin(), -0.5 * t]);
            log.in_contact.push(contact);
            log.gap.push(if contact { 1e-9 * (i % 7) as f64 } else { 0.01 });
            log.normal_force.push(if contact { 2.0 + 3.0 * (-(t - 2.0)).exp() * (9.0 * t).cos() } else { 0.0 });
            log.force_desired.push(2.0);
            log.theta.extend([0.1 + 0.5 * t + 0.02 * (2.0 * t).sin(), 0.5 + 0.01 * t.cos()]);
            log.dissipation_impact.push(if t >= 2.0 - 1e-9 { 0.05 } else { 0.0 });
            log.dissipation_contact.push(if t >= 2.0 - 1e-9 { 0.1 * (t - 2.0) } else { 0.0 });
            log.residual.push(0.0);
            trace.t.push(t);
            trace.in_contact.push(contact);
        }
        (log, trace, task)
    }

    fn same(a: &Metrics, b: &Metrics) {
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }

    #[test]
    fn fed_in_any_pieces_the_figures_equal_the_whole_logs() {
        let (log, trace, task) = case();
        for finished in [true, false] {
            let whole = Metrics::of(&log, &trace, Some(2.0), finished, &task);
            assert!(whole.settling_time_s.is_some() == finished && whole.lift_offs == Some(1), "{whole:?}");
            // The new figures are there to compare: the loss over (2, 2.2 s], the
            // rigid-tip and joint errors, the floor's flags.
            assert!((whole.impact_energy_loss_j.unwrap() - (0.05 + 0.1 * 0.2)).abs() < 1e-12, "{whole:?}");
            assert!(whole.tracking_error_rigid_rms_m.is_some() && whole.joint_error_max_rad.is_some());
            assert!(whole.force_noise_floor_n.is_some() && whole.steady_force_error_rms_at_noise_floor.is_some() == finished);
            for piece in [1, 3, 17, 101] {
                let mut acc = Accumulator::new(task);
                let mut i = 0;
                while i < log.len() {
                    let j = (i + piece).min(log.len());
                    // The simulator reports the touch once its period is run.
                    let touch = (log.t[j - 1] >= 2.0 - 1e-9).then_some(2.0);
                    for k in i..j {
                        acc.add_contact(trace.t[k], trace.in_contact[k], touch);
                    }
                    acc.add_rows(&rows(&log, i..j), touch);
                    i = j;
                }
                same(&acc.metrics(finished), &whole);
            }
        }
    }

    #[test]
    fn a_touch_at_a_row_fed_before_it_was_known_counts_that_row() {
        // The touch at exactly 2.0 s, the time of row 20, reported only with the
        // rows after it: row 20 is held back until then, and counted after the touch.
        let (log, trace, task) = case();
        let whole = Metrics::of(&log, &trace, Some(2.0), true, &task);
        let mut acc = Accumulator::new(task);
        acc.add_trace(&ContactTrace { t: trace.t[..21].to_vec(), in_contact: trace.in_contact[..21].to_vec() }, None);
        acc.add_rows(&rows(&log, 0..21), None);
        assert_eq!(acc.first_touch(), None);
        acc.add_trace(&ContactTrace { t: trace.t[21..].to_vec(), in_contact: trace.in_contact[21..].to_vec() }, Some(2.0));
        acc.add_rows(&rows(&log, 21..101), Some(2.0));
        assert_eq!(acc.rows(), 101);
        same(&acc.metrics(true), &whole);
        // Never touched: as the batch with no touch.
        let mut none = Accumulator::new(task);
        none.add_trace(&trace, None);
        none.add_rows(&log, None);
        same(&none.metrics(true), &Metrics::of(&log, &trace, None, true, &task));
        same(&Accumulator::new(task).metrics(true), &Metrics::of(&Log::default(), &trace, None, true, &task));
    }

    /// Rows `r` of the columns [`case`] fills.
    fn rows(log: &Log, r: std::ops::Range<usize>) -> Log {
        let one = |v: &[f64]| v[r.clone()].to_vec();
        let two = |v: &[f64]| v[2 * r.start..2 * r.end].to_vec();
        Log {
            modes: 1,
            t: one(&log.t),
            tip: two(&log.tip),
            tip_deflection: one(&log.tip_deflection),
            tau: two(&log.tau),
            in_contact: log.in_contact[r.clone()].to_vec(),
            gap: one(&log.gap),
            normal_force: one(&log.normal_force),
            force_desired: one(&log.force_desired),
            theta: two(&log.theta),
            dissipation_impact: one(&log.dissipation_impact),
            dissipation_contact: one(&log.dissipation_contact),
            residual: one(&log.residual),
            ..Log::default()
        }
    }
}
