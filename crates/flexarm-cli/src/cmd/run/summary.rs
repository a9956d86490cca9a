//! The run summary: what `flexarm run` prints (text) or serialises (`--json`),
//! rendered from the core's figures (`flexarm_core::metrics`: the comparison's
//! metrics, computed by the same code as `flexarm compare` and the sweeps, and the
//! summary's other figures, docs/comparison.md).

use crate::interrupt::Signal;
use crate::output::{num, Report};
use flexarm_core::metrics::summary::{conserves_energy, Balance, Summary, SummaryAccumulator};
use flexarm_core::metrics::{Accumulator, Metrics, STEADY_WINDOW_S};
use flexarm_core::sim::{ContactMode, Simulator};
use flexarm_core::Scenario;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Duration;

use super::files::Target;

/// The figures of a run fed its rows as they are logged: the comparison's
/// metrics and the summary's other figures (both the core's streaming forms, equal
/// to the bit to their batch forms on the whole log).
pub(super) struct Figures {
    /// The metrics of `flexarm compare` and the sweeps.
    pub(super) metrics: Accumulator,
    /// The energy balance and drift, the multiplier and joint errors, the force
    /// mean, the peaks.
    pub(super) summary: SummaryAccumulator,
}

impl Figures {
    /// No rows yet: the figures of a run of `scenario`.
    pub(super) fn new(scenario: &Scenario) -> Self {
        Self {
            metrics: Accumulator::new(flexarm_core::metrics::Task::of(scenario)),
            summary: SummaryAccumulator::new(
                scenario.experiment.controller.kind.is_hamiltonian(),
                scenario.experiment.surface.is_some(),
            ),
        }
    }

    /// Takes in the simulator's log rows (those after the earlier calls').
    pub(super) fn add_rows(&mut self, sim: &Simulator) {
        self.metrics.add_rows(sim.log(), sim.stats().first_touch);
        self.summary.add(sim.log());
    }

    /// Takes in the simulator's contact mode now (one entry of the contact trace
    /// of the lift-off figures: at the start of the run and at the end of every
    /// control period, as `flexarm compare` and the sweeps trace it).
    pub(super) fn add_contact(&mut self, sim: &Simulator) {
        let in_contact = sim.plant().mode != ContactMode::Free;
        self.metrics.add_contact(sim.t(), in_contact, sim.stats().first_touch);
    }
}

/// What `run` prints (and serialises for `--json`).
#[derive(Debug, Serialize)]
pub(super) struct RunSummary {
    /// The scenario file.
    pub(super) scenario: String,
    /// The scenario's `name`.
    name: String,
    /// `"ok"`, `"failed"` when the simulation stopped with an error, or
    /// `"interrupted"` by SIGINT or SIGTERM.
    status: &'static str,
    /// The simulation error, when `status = "failed"`; the signal, when
    /// `"interrupted"`.
    error: Option<String>,
    /// The MCAP log written.
    pub(super) log: String,
    /// Size of the log, bytes.
    log_bytes: u64,
    /// Messages per topic.
    messages: BTreeMap<String, u64>,
    /// `sim.integrator`.
    integrator: String,
    /// Simulated time reached, s.
    pub(super) t_end_s: f64,
    /// `sim.duration`, s.
    pub(super) duration_s: f64,
    /// Accepted integrator steps.
    steps: u64,
    /// Rejected step attempts.
    rejected_steps: u64,
    /// Right-hand-side evaluations.
    rhs_evals: u64,
    /// Log rows (sample instants).
    samples: usize,
    /// Wall time of the whole command, s.
    wall_time_s: f64,
    /// Wall time spent in the simulator's steps alone, s.
    simulation_time_s: f64,
    /// Wall time the run loop spent on the log, s: taking each period's rows into
    /// the summary's figures and handing them to the writer thread (waiting when
    /// it is behind), then waiting for it to finish the file.
    logging_time_s: f64,
    /// Wall time the run loop waited to hold `--live --speed` (0 without
    /// `--live`), s: the simulation ran ahead of the requested pace by that much.
    paced_time_s: f64,
    /// Wall time the writer thread spent encoding, compressing and writing the
    /// log (messages, flushes, summary), s; concurrent with the simulation.
    log_writer_time_s: f64,
    /// The writer thread's CPU time, s (null where the platform has no per-thread
    /// CPU clock): what the log costs, whatever the machine's other load.
    log_writer_cpu_s: Option<f64>,
    /// Simulated seconds per wall second of the whole command.
    real_time_factor: f64,
    /// Free Hamiltonian at the first and last sample, J.
    energy_initial_j: f64,
    energy_final_j: f64,
    /// Whether the scenario conserves energy
    /// (`flexarm_core::metrics::summary::conserves_energy`). Only then is the
    /// energy's change a drift.
    energy_conserved: bool,
    /// With `energy_conserved` (else null): (E_final - E_initial) / |E_initial| (or
    /// absolute, J, when E_initial = 0), E = H plus a compliant surface's spring
    /// energy.
    energy_drift: Option<f64>,
    /// With `energy_conserved` (else null): max |E - E_initial| / |E_initial| over
    /// the samples.
    energy_drift_max: Option<f64>,
    /// The energy balance at the last sample (every run).
    energy_balance: Balance,
    /// `sim.deflection_warn`: the bound on `deflection_ratio_max` (a ratio of the
    /// link length) past which the run is `beyond_linear_range`.
    deflection_warn: f64,
    /// Why the run left the beam model's linear range, if it did (null within it).
    linear_range_warning: Option<String>,
    /// With `--remote-controller`: the network loop's counts (samples, timeouts
    /// with zero torque held, dropped packets; docs/network.md); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    remote_controller: Option<crate::cmd::remote::RemoteSummary>,
    /// The summary's other figures: joint and multiplier errors, the force's mean
    /// and last value, gap and friction peaks, the tip deflection in metres.
    #[serde(flatten)]
    summary: Summary,
    /// The comparison's figures (`flexarm compare`'s columns, docs/comparison.md),
    /// the first touch among them.
    #[serde(flatten)]
    metrics: Metrics,
}

/// How the run loop ended.
pub(super) enum Stop {
    /// At `sim.duration`.
    Finished,
    /// The simulation failed (the error's text).
    Failed(String),
    /// SIGINT or SIGTERM.
    Interrupted(Signal),
}

/// Wall times of a run: the whole command, the simulator's steps, the loop's
/// share of the log, the writer thread's work.
pub(super) struct Times {
    pub(super) wall: Duration,
    pub(super) sim: Duration,
    pub(super) log: Duration,
    /// Waited to hold `--live --speed`.
    pub(super) paced: Duration,
    pub(super) writer: flexarm_log::WriterTimes,
}

pub(super) fn summarise(
    scenario: &Scenario,
    sim: &Simulator,
    figures: &Figures,
    target: &Target,
    messages: BTreeMap<String, u64>,
    stop: &Stop,
    times: Times,
) -> RunSummary {
    let Times { wall, sim: t_sim, log: t_log, paced: t_paced, writer: t_writer } = times;
    let stats = sim.stats();
    let (e0, e1) = figures.summary.energy();
    let conserved = conserves_energy(scenario);
    let (drift, drift_max) = match figures.summary.drift() {
        Some((drift, max)) if conserved => (Some(drift), Some(max)),
        _ => (None, None),
    };
    let wall_s = wall.as_secs_f64();
    RunSummary {
        scenario: args_name(scenario),
        name: scenario.file.name.clone(),
        status: match stop {
            Stop::Finished => "ok",
            Stop::Failed(_) => "failed",
            Stop::Interrupted(_) => "interrupted",
        },
        error: match stop {
            Stop::Finished => None,
            Stop::Failed(e) => Some(e.clone()),
            Stop::Interrupted(sig) => Some(format!("interrupted by {}", sig.name())),
        },
        log: target.path.display().to_string(),
        log_bytes: std::fs::metadata(&target.path).map(|m| m.len()).unwrap_or(0),
        messages,
        integrator: scenario.experiment.integrator.to_string(),
        t_end_s: stats.t,
        duration_s: sim.duration(),
        steps: stats.integrator.steps,
        rejected_steps: stats.integrator.rejected,
        rhs_evals: stats.integrator.rhs_evals,
        samples: stats.samples,
        wall_time_s: wall_s,
        simulation_time_s: t_sim.as_secs_f64(),
        logging_time_s: t_log.as_secs_f64(),
        paced_time_s: t_paced.as_secs_f64(),
        log_writer_time_s: t_writer.busy.as_secs_f64(),
        log_writer_cpu_s: t_writer.cpu.map(|c| c.as_secs_f64()),
        real_time_factor: if wall_s > 0.0 { stats.t / wall_s } else { f64::INFINITY },
        energy_initial_j: e0,
        energy_final_j: e1,
        energy_conserved: conserved,
        energy_drift: drift,
        energy_drift_max: drift_max,
        energy_balance: figures.summary.balance(),
        summary: figures.summary.summary(),
        deflection_warn: stats.deflection.warn,
        linear_range_warning: stats.deflection.warning(),
        remote_controller: crate::cmd::remote::summary(sim),
        metrics: figures.metrics.metrics(matches!(stop, Stop::Finished)).with_stats(&stats),
    }
}

fn args_name(scenario: &Scenario) -> String {
    scenario.path.clone().unwrap_or_else(|| scenario.file.name.clone())
}

/// The human-readable summary.
pub(super) fn render(s: &RunSummary) -> String {
    let mut rep = Report::default();
    rep.line("scenario", format!("{} ({})", s.name, s.scenario));
    let status = match &s.error {
        None if s.metrics.beyond_linear_range == Some(true) => {
            format!("ok, BEYOND THE LINEAR RANGE: simulated {} s (see \"linear range\")", num(s.t_end_s, 6))
        }
        None => format!("ok: simulated {} s", num(s.t_end_s, 6)),
        Some(e) if s.status == "interrupted" => {
            format!("INTERRUPTED at t = {} s of {} s: {e}", num(s.t_end_s, 6), num(s.duration_s, 6))
        }
        Some(e) => format!("FAILED at t = {} s of {} s: {e}", num(s.t_end_s, 6), num(s.duration_s, 6)),
    };
    rep.line("result", status);
    rep.line(
        "integrator",
        format!(
            "{}: {} steps ({} rejected), {} RHS evaluations, {} samples",
            s.integrator, s.steps, s.rejected_steps, s.rhs_evals, s.samples
        ),
    );
    let paced = if s.paced_time_s > 0.0 {
        format!(", {} s waiting to hold the live view's pace", num(s.paced_time_s, 3))
    } else {
        String::new()
    };
    rep.line(
        "wall time",
        format!(
            "{} s ({} s simulating, {} s handing rows to the log writer{paced}; the writer thread {} s); \
             real-time factor {}",
            num(s.wall_time_s, 3),
            num(s.simulation_time_s, 3),
            num(s.logging_time_s, 3),
            num(s.log_writer_time_s, 3),
            num(s.real_time_factor, 3)
        ),
    );
    let b = &s.energy_balance;
    rep.line(
        "energy",
        match (s.energy_drift, s.energy_drift_max) {
            (Some(drift), Some(max)) => format!(
                "H = {} J -> {} J, drift {} (largest {})",
                num(s.energy_initial_j, 10),
                num(s.energy_final_j, 10),
                num(drift, 3),
                num(max, 3)
            ),
            _ => format!(
                "H = {} J -> {} J: change {} J = torque work {} J\n\
                 - dissipated: modal {} J, friction {} J, impacts {} J, contact {} J\n\
                 - stored in the contact {} J\n\
                 + residual {} J (largest |residual| {} J)",
                num(s.energy_initial_j, 10),
                num(s.energy_final_j, 10),
                num(b.energy_change_j, 6),
                num(b.work_torque_j, 6),
                num(b.dissipation_modal_j, 4),
                num(b.dissipation_friction_j, 4),
                num(b.dissipation_impact_j, 4),
                num(b.dissipation_contact_j, 4),
                num(b.contact_stored_j, 4),
                num(b.residual_j, 3),
                num(b.residual_max_j, 3)
            ),
        },
    );
    let (p, m) = (&s.summary, &s.metrics);
    let dash = || "-".to_string();
    let pair = |v: [f64; 2], digits| format!("{}, {}", num(v[0], digits), num(v[1], digits));
    let opt = |x: Option<f64>, unit: &str| x.map_or_else(dash, |x| format!("{} {unit}", num(x, 4)));
    // The tracking error: the comparison's (docs/comparison.md), one definition.
    rep.line(
        "tracking",
        match (m.tracking_error_rms_m, m.tracking_error_max_m) {
            (None, None) => dash(),
            (rms, max) => {
                let mut line = format!("tangential error after the first touch: RMS {}, max {}", opt(rms, "m"), opt(max, "m"));
                if let (Some(rigid), Some(joint)) = (m.tracking_error_rigid_rms_m, m.joint_error_rms_rad) {
                    line.push_str(&format!(
                        "\nrigid-tip estimate: RMS {}, max {}; joints: RMS [{}] rad",
                        opt(Some(rigid), "m"),
                        opt(m.tracking_error_rigid_max_m, "m"),
                        pair(joint, 4)
                    ));
                }
                line
            }
        },
    );
    let window = num(STEADY_WINDOW_S, 3);
    rep.line(
        "joint error",
        p.theta_error_max_rad.map_or_else(dash, |e| {
            format!("max |theta - theta*| (the law's own reference) over the last {window} s: {} rad", pair(e, 3))
        }),
    );
    let mut contact = match (p.contact_time_s, p.normal_force_mean_n, p.normal_force_final_n) {
        (None, None, None) => dash(),
        (t, mean, last) => {
            format!("from t = {}; normal force mean {}, final {}", opt(t, "s"), opt(mean, "N"), opt(last, "N"))
        }
    };
    if p.gap_min_m.is_some() {
        contact.push_str(&format!(
            "\nfirst touch at t = {}; gap min {}; friction peak {}; drift max {}",
            opt(m.first_touch_s, "s"),
            opt(p.gap_min_m, "m"),
            opt(p.tangential_force_peak_n, "N"),
            opt(m.constraint_drift_max_m, "m")
        ));
        if let (Some(n), Some(off)) = (m.lift_offs, m.lift_off_time_s) {
            contact.push_str(&format!("\nlift-offs after the touch {n} ({} off the surface)", opt(Some(off), "s")));
        }
    }
    rep.line("contact", contact);
    if m.first_touch_s.is_some() && p.gap_min_m.is_some() {
        rep.line(
            "force",
            {
                // A figure below the force sensor's noise floor is not a number to rank.
                let floored = |x: Option<f64>, unit: &str, at_floor: Option<bool>| {
                    if at_floor == Some(true) {
                        "at noise floor".to_string()
                    } else {
                        opt(x, unit)
                    }
                };
                let mut text = format!(
                    "impact peak {}; overshoot {}; settling time {}\nF - F* over the last {window} s: mean {}, RMS {}",
                    opt(m.impact_peak_n, "N"),
                    floored(m.force_overshoot_pct, "%", m.force_overshoot_at_noise_floor),
                    floored(m.settling_time_s, "s", m.settling_time_at_noise_floor),
                    floored(m.steady_force_error_mean_n, "N", m.steady_force_error_mean_at_noise_floor),
                    floored(m.steady_force_error_rms_n, "N", m.steady_force_error_rms_at_noise_floor)
                );
                if m.impact_impulse_ns.is_some() || m.impact_energy_loss_j.is_some() {
                    text.push_str(&format!(
                        "\nimpact impulse {} (run total {}); energy lost in the first touch {}",
                        opt(m.impact_impulse_ns, "N s"),
                        opt(m.impact_impulse_total_ns, "N s"),
                        opt(m.impact_energy_loss_j, "J")
                    ));
                }
                if let Some(floor) = m.force_noise_floor_n {
                    text.push_str(&format!("\nforce noise floor (one reading) {}", opt(Some(floor), "N")));
                }
                text
            },
        );
    }
    rep.line(
        "multipliers",
        match (p.lambda_error_mean, p.lambda_error_final) {
            (None, None) => dash(),
            (mean, last) => format!(
                "lambda - lambda*: mean |.| over contact {}, final {}",
                mean.map_or_else(dash, |m| format!("[{}]", pair(m, 3))),
                last.map_or_else(dash, |l| format!("[{}]", pair(l, 3)))
            ),
        },
    );
    rep.line(
        "deflection",
        format!(
            "tip |deflection| peak {} mm, final {} mm, ripple over the last {window} s {}",
            num(1e3 * p.tip_deflection_peak_m, 4),
            num(1e3 * p.tip_deflection_final_m, 4),
            opt(m.tip_deflection_ripple_mm, "mm")
        ),
    );
    if let (Some(ratio), Some(link)) = (m.deflection_ratio_max, m.deflection_ratio_link) {
        rep.line(
            "linear range",
            match &s.linear_range_warning {
                Some(w) => w.clone(),
                None => format!(
                    "largest tip deflection over link length {} (link {link}), within sim.deflection_warn = {}",
                    num(ratio, 4),
                    s.deflection_warn
                ),
            },
        );
    }
    let torques = match (m.tau_peak_nm, m.tau_rms_nm) {
        (Some(peak), Some(rms)) => format!("|tau1|, |tau2| peak {} N m, RMS {} N m", pair(peak, 4), pair(rms, 4)),
        _ => dash(),
    };
    rep.line("torques", torques);
    if let Some(r) = &s.remote_controller {
        crate::cmd::remote::render(r, &mut rep);
    }
    let topics: Vec<String> = s.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
    rep.line("log", format!("{} ({} bytes)\n{}", s.log, s.log_bytes, topics.join(", ")));
    rep.render()
}

