//! Many runs of one scenario, each with some keys replaced: the engine of
//! `flexarm sweep` and `flexarm.sweep` (docs/sweeps.md).
//!
//! One run ([`run_one`]) is the base scenario with its edits ([`Scenario::replace`]),
//! simulated to its end or its failure, and measured ([`RunMetrics`]: the figures
//! of [`crate::metrics::Metrics`] with the simulator's counters). A run never
//! fails the batch: a refused edit, a refused scenario, a simulation failure and
//! even a panic (a bug) become the run's `error`. [`run_batch`] runs a list of
//! them on a pool of threads, whole runs per thread, and returns them in input
//! order; each run is independent of the others and of the thread that ran it,
//! so the numbers are the same to the bit whatever the thread count.

use crate::metrics::{ContactTrace, Metrics, Task};
use crate::sim::{ContactMode, Log, RunStats, Simulator};
use crate::Scenario;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// One value of [`RunMetrics::values`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MetricValue {
    /// A measured number (SI units, or those the metric's name says).
    Float(f64),
    /// A count.
    Int(u64),
    /// A yes/no figure (`beyond_linear_range`).
    Bool(bool),
    /// Not defined for this run (e.g. no settling time of a run that never touched).
    Missing,
}

/// Names of the metrics of [`RunMetrics::values`], in their order. The figures of
/// [`Metrics`] (docs/comparison.md; `tau_peak_nm` and `tau_rms_nm` split per
/// joint), then: the mean and the last normal force over the rows in contact (N,
/// as `flexarm run` prints them), the largest |gap| logged in rigid contact
/// (`radius_error_max_m`, on a circle |tip - c| - R), the simulated time reached,
/// the integrator's accepted and rejected steps, its right-hand-side evaluations,
/// and the contact events (touches and releases); last the model's range of
/// validity: the largest tip deflection over link length, its link (1 or 2) and
/// whether it passed `sim.deflection_warn`; then the impact as an impulse (the
/// first touch's and the run's sum, N s) and the energy lost in the first touch
/// (J), the tracking error of the rigid-tip estimate and of the joint angles
/// against the same reference point, and the force noise floor with its flags
/// (docs/comparison.md).
pub const METRIC_NAMES: [&str; METRIC_COUNT] = [
    "first_touch_s",
    "impact_peak_n",
    "lift_offs",
    "lift_off_time_s",
    "force_overshoot_pct",
    "settling_time_s",
    "steady_force_error_mean_n",
    "steady_force_error_rms_n",
    "tracking_error_rms_m",
    "tracking_error_max_m",
    "constraint_drift_max_m",
    "tip_deflection_peak_mm",
    "tip_deflection_ripple_mm",
    "tau1_peak_nm",
    "tau2_peak_nm",
    "tau1_rms_nm",
    "tau2_rms_nm",
    "normal_force_mean_n",
    "normal_force_final_n",
    "radius_error_max_m",
    "t_end_s",
    "steps",
    "rejected_steps",
    "rhs_evals",
    "contact_events",
    "deflection_ratio_max",
    "deflection_ratio_link",
    "beyond_linear_range",
    "impact_impulse_ns",
    "impact_impulse_total_ns",
    "impact_energy_loss_j",
    "tracking_error_rigid_rms_m",
    "tracking_error_rigid_max_m",
    "joint1_error_rms_rad",
    "joint2_error_rms_rad",
    "joint1_error_max_rad",
    "joint2_error_max_rad",
    "force_noise_floor_n",
    "steady_force_error_mean_at_noise_floor",
    "steady_force_error_rms_at_noise_floor",
    "force_overshoot_at_noise_floor",
    "settling_time_at_noise_floor",
];

/// The number of [`METRIC_NAMES`].
pub const METRIC_COUNT: usize = 42;

/// The figures of one run: [`Metrics`] and the simulator's counters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunMetrics {
    /// The comparison's figures of merit.
    pub metrics: Metrics,
    /// Mean normal force over the logged rows in contact, N (`None`: never in contact).
    pub normal_force_mean_n: Option<f64>,
    /// Normal force at the last logged row, N (`None` without a surface or rows).
    pub normal_force_final_n: Option<f64>,
    /// The simulator's counters (`None`: the simulator was never built).
    pub stats: Option<RunStats>,
}

impl RunMetrics {
    /// The values named by [`METRIC_NAMES`], in that order.
    pub fn values(&self) -> [MetricValue; METRIC_COUNT] {
        use MetricValue::{Bool, Float, Int, Missing};
        let f = |x: Option<f64>| x.map_or(Missing, Float);
        let m = &self.metrics;
        let pair = |x: Option<[f64; 2]>, k: usize| x.map_or(Missing, |v| Float(v[k]));
        let s = self.stats.as_ref();
        [
            f(m.first_touch_s),
            f(m.impact_peak_n),
            m.lift_offs.map_or(Missing, Int),
            f(m.lift_off_time_s),
            f(m.force_overshoot_pct),
            f(m.settling_time_s),
            f(m.steady_force_error_mean_n),
            f(m.steady_force_error_rms_n),
            f(m.tracking_error_rms_m),
            f(m.tracking_error_max_m),
            f(m.constraint_drift_max_m),
            f(m.tip_deflection_peak_mm),
            f(m.tip_deflection_ripple_mm),
            pair(m.tau_peak_nm, 0),
            pair(m.tau_peak_nm, 1),
            pair(m.tau_rms_nm, 0),
            pair(m.tau_rms_nm, 1),
            f(self.normal_force_mean_n),
            f(self.normal_force_final_n),
            s.map_or(Missing, |s| Float(s.max_contact_radius_error)),
            s.map_or(Missing, |s| Float(s.t)),
            s.map_or(Missing, |s| Int(s.integrator.steps)),
            s.map_or(Missing, |s| Int(s.integrator.rejected)),
            s.map_or(Missing, |s| Int(s.integrator.rhs_evals)),
            s.map_or(Missing, |s| Int(s.contact_events)),
            f(m.deflection_ratio_max),
            m.deflection_ratio_link.map_or(Missing, Int),
            m.beyond_linear_range.map_or(Missing, Bool),
            f(m.impact_impulse_ns),
            f(m.impact_impulse_total_ns),
            f(m.impact_energy_loss_j),
            f(m.tracking_error_rigid_rms_m),
            f(m.tracking_error_rigid_max_m),
            pair(m.joint_error_rms_rad, 0),
            pair(m.joint_error_rms_rad, 1),
            pair(m.joint_error_max_rad, 0),
            pair(m.joint_error_max_rad, 1),
            f(m.force_noise_floor_n),
            m.steady_force_error_mean_at_noise_floor.map_or(Missing, Bool),
            m.steady_force_error_rms_at_noise_floor.map_or(Missing, Bool),
            m.force_overshoot_at_noise_floor.map_or(Missing, Bool),
            m.settling_time_at_noise_floor.map_or(Missing, Bool),
        ]
    }
}

/// What one run of a batch left.
#[derive(Clone, Debug, Default)]
pub struct RunOutput {
    /// Why the run failed: the refused edit or scenario (the message names the
    /// key), the simulation failure (with its time), or an internal error (a
    /// panic, a bug in flexarm). `None`: it reached `sim.duration`.
    pub error: Option<String>,
    /// The figures of what was simulated (up to the failure, if any).
    pub metrics: RunMetrics,
    /// Wall time of the run, s (its replace, build, simulation and metrics).
    pub wall_time_s: f64,
    /// The whole log, when asked for.
    pub log: Option<Log>,
}

impl RunOutput {
    /// The run reached its duration.
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }
}

/// Simulates `scenario` to its end (or its failure) and measures it; keeps the
/// log in the output if `keep_log`.
pub fn evaluate(scenario: &Scenario, keep_log: bool) -> RunOutput {
    let t0 = Instant::now();
    let mut out = RunOutput::default();
    let mut sim = match Simulator::new(scenario) {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(format!("the scenario is refused: {e}"));
            out.wall_time_s = t0.elapsed().as_secs_f64();
            return out;
        }
    };
    // One control period a step, the contact mode traced at each period's end
    // (as `flexarm compare` does, for the lift-off figures).
    let in_contact = |sim: &Simulator| sim.plant().mode != ContactMode::Free;
    let mut trace = ContactTrace::default();
    trace.t.push(sim.t());
    trace.in_contact.push(in_contact(&sim));
    while !sim.finished() {
        let stepped = sim.step();
        trace.t.push(sim.t());
        trace.in_contact.push(in_contact(&sim));
        if let Err(e) = stepped {
            out.error = Some(e.to_string());
            break;
        }
    }
    let stats = sim.stats();
    let log = sim.take_log();
    let task = Task::of(scenario);
    let metrics = Metrics::of(&log, &trace, stats.first_touch, out.error.is_none(), &task).with_stats(&stats);
    let surface = task.surface.is_some();
    out.metrics = RunMetrics {
        metrics,
        normal_force_mean_n: if surface {
            crate::metrics::summary::normal_force_mean_n(&log.in_contact, &log.normal_force)
        } else {
            None
        },
        normal_force_final_n: if surface {
            log.normal_force.last().copied()
        } else {
            None
        },
        stats: Some(stats),
    };
    if keep_log {
        out.log = Some(log);
    }
    out.wall_time_s = t0.elapsed().as_secs_f64();
    out
}

/// The text of a panic's payload.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".into())
}

/// One run: `base` with `edits` replaced, evaluated ([`evaluate`]). Never panics:
/// a panic inside is the run's error (`internal error: ... (a bug in flexarm)`).
pub fn run_one(base: &Scenario, edits: &[(String, toml::Value)], keep_log: bool) -> RunOutput {
    let t0 = Instant::now();
    let ran =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match base.replace(edits) {
            Ok(scenario) => evaluate(&scenario, keep_log),
            Err(e) => RunOutput {
                error: Some(e.to_string()),
                ..RunOutput::default()
            },
        }));
    let mut out = ran.unwrap_or_else(|payload| RunOutput {
        error: Some(format!(
            "internal error: {} (a bug in flexarm)",
            panic_message(payload.as_ref())
        )),
        ..RunOutput::default()
    });
    out.wall_time_s = t0.elapsed().as_secs_f64();
    out
}

/// Runs `base` once per entry of `edits` on `threads` threads (0: the machine's
/// available parallelism; never more threads than runs), each thread taking the
/// next run not yet started, and returns the outputs in the order of `edits`.
/// `done` is called (from the worker threads) after each run with its index.
pub fn run_batch(
    base: &Scenario,
    edits: &[Vec<(String, toml::Value)>],
    threads: usize,
    keep_logs: bool,
    done: &(dyn Fn(usize, &RunOutput) + Sync),
) -> Vec<RunOutput> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    let threads = threads.min(edits.len()).max(1);
    let slots: Mutex<Vec<Option<RunOutput>>> = Mutex::new(vec![None; edits.len()]);
    let next = AtomicUsize::new(0);
    let work = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= edits.len() {
            break;
        }
        let out = run_one(base, &edits[i], keep_logs);
        done(i, &out);
        if let Ok(mut s) = slots.lock() {
            s[i] = Some(out);
        }
    };
    if threads == 1 {
        work();
    } else {
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(work);
            }
        });
    }
    let slots = slots.into_inner().unwrap_or_else(|p| p.into_inner());
    slots
        .into_iter()
        .map(|o| {
            o.unwrap_or_else(|| RunOutput {
                error: Some("internal error: the run did not report (a bug in flexarm)".into()),
                ..RunOutput::default()
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short() -> Scenario {
        let text = include_str!("../../../examples/choi1998.toml");
        let sc = Scenario::parse(text, None).unwrap();
        sc.replace(&[("sim.duration".into(), toml::Value::Float(0.3))])
            .unwrap()
    }

    #[test]
    fn a_batch_is_the_runs_one_by_one_in_input_order_whatever_the_threads() {
        let base = short();
        let edits: Vec<Vec<(String, toml::Value)>> = [0.02, 0.03, -1.0, 0.05]
            .iter()
            .map(|m| vec![("arm.link2.tip_mass".to_string(), toml::Value::Float(*m))])
            .collect();
        let serial = run_batch(&base, &edits, 1, false, &|_, _| {});
        let threaded = run_batch(&base, &edits, 3, false, &|_, _| {});
        for (i, (a, b)) in serial.iter().zip(&threaded).enumerate() {
            assert_eq!(a.error, b.error, "run {i}");
            assert_eq!(a.metrics, b.metrics, "run {i}");
            let alone = run_one(&base, &edits[i], false);
            assert_eq!(alone.metrics, a.metrics, "run {i}");
        }
        // The negative tip mass is that run's error, naming the key; the others ran.
        let bad = serial[2].error.as_deref().unwrap();
        assert!(bad.contains("arm.link2.tip_mass"), "{bad}");
        assert!(serial[2].metrics.stats.is_none());
        for i in [0, 1, 3] {
            assert!(serial[i].ok(), "{:?}", serial[i].error);
            let s = serial[i].metrics.stats.as_ref().unwrap();
            assert!((s.t - 0.3).abs() < 1e-12 && s.integrator.steps > 0);
        }
        // A heavier tip deflects the beam more during the same swing.
        let peak = |i: usize| serial[i].metrics.metrics.tip_deflection_peak_mm.unwrap();
        assert!(peak(0) < peak(1) && peak(1) < peak(3));
    }

    #[test]
    fn the_values_follow_the_names() {
        let out = run_one(&short(), &[], true);
        let v = out.metrics.values();
        assert_eq!(v.len(), METRIC_NAMES.len());
        let s = out.metrics.stats.as_ref().unwrap();
        let at = |name: &str| v[METRIC_NAMES.iter().position(|n| *n == name).unwrap()];
        assert_eq!(at("steps"), MetricValue::Int(s.integrator.steps));
        assert_eq!(at("rhs_evals"), MetricValue::Int(s.integrator.rhs_evals));
        // The arm starts 0.5 m off the surface: no touch in 0.3 s.
        assert_eq!(at("first_touch_s"), MetricValue::Missing);
        let log = out.log.unwrap();
        let peak = log
            .tip_deflection
            .iter()
            .fold(0.0f64, |m, d| m.max(d.abs()));
        assert_eq!(at("tip_deflection_peak_mm"), MetricValue::Float(1e3 * peak));
    }
}
