//! A general discrete state-space controller (`controller.kind = "state-space"`):
//! `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k] + D u[k]`, sampled at
//! `controller.rate_hz` (the matrices' own sample time), its input vector `u`
//! built from named signals ([`Signal`]), its outputs driving the joints listed in
//! `joints`. With an `[actuator]` section the outputs are currents (A), turned into
//! torques with its torque constants (and clipped at its current limit by the
//! plant); without one they are torques (N m). It runs the rig's LQR gains (a
//! static `D`) and its LQG and H-infinity controllers (docs/validation.md).
//!
//! The deflection signals of the rig are filtered: `gauge_filtered` is link 2's
//! strain-gauge angle through `wc^2 / (s^2 + 2 zeta wc s + wc^2)` and
//! `gauge_rate_filtered` through `s wc^2 / (s^2 + 2 zeta wc s + wc^2)` (the rig's
//! deflection and deflection-rate filters, both 2 Hz, zeta 0.9 by default): one
//! second-order filter whose two states are the two signals, discretised exactly
//! for an input held over the control period (zero-order hold) and started at rest
//! at the first sample's value. `gauge1_filtered` and `gauge1_rate_filtered` are
//! link 1's gauge through the same filter. `theta1_dot_filtered` and
//! `theta2_dot_filtered` are the joint angles through the rate filter
//! `s wr^2 / (s^2 + 2 zeta_r wr s + wr^2)` (the rig's hub-rate filter, 40 Hz, zeta
//! 0.9 by default), discretised the same way at the control rate.

use super::{Controller, LambdaForm, Report, Sensors};
use crate::angle_file::AngleHistory;
use crate::error::{Error, ScenarioError};
use crate::model::Model;
use crate::scenario::{Settings, Validator};
use serde::{Deserialize, Serialize};

/// The signals a state-space controller's input vector is built from (scenario
/// names in [`Signal::NAMES`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// `theta1`, `theta2` (rad).
    Theta(usize),
    /// `theta1_dot`, `theta2_dot` (rad/s).
    ThetaDot(usize),
    /// `gauge`: the strain-gauge angle, unfiltered (rad).
    Gauge,
    /// `gauge_filtered`: through the deflection filter (rad).
    GaugeFiltered,
    /// `gauge_rate_filtered`: through the deflection-rate filter (rad/s).
    GaugeRateFiltered,
    /// `gauge1`: link 1's strain-gauge angle, unfiltered (rad).
    Gauge1,
    /// `gauge1_filtered`: link 1's, through the deflection filter (rad).
    Gauge1Filtered,
    /// `gauge1_rate_filtered`: link 1's, through the deflection-rate filter (rad/s).
    Gauge1RateFiltered,
    /// `theta1_dot_filtered`, `theta2_dot_filtered`: the joint angle through the
    /// rate filter (rad/s).
    ThetaDotFiltered(usize),
    /// `ref_theta1`, `ref_theta2`: the reference history's angles (rad).
    Ref(usize),
    /// `ref_theta1_dot`, `ref_theta2_dot`: its rates (rad/s).
    RefDot(usize),
    /// `zero`: 0.
    Zero,
}

impl Signal {
    /// The names accepted in `controller.state_space.inputs`.
    pub const NAMES: &'static [&'static str] = &[
        "theta1",
        "theta2",
        "theta1_dot",
        "theta2_dot",
        "gauge",
        "gauge_filtered",
        "gauge_rate_filtered",
        "gauge1",
        "gauge1_filtered",
        "gauge1_rate_filtered",
        "theta1_dot_filtered",
        "theta2_dot_filtered",
        "ref_theta1",
        "ref_theta2",
        "ref_theta1_dot",
        "ref_theta2_dot",
        "zero",
    ];

    /// The signal of a name in [`Signal::NAMES`].
    pub fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "theta1" => Signal::Theta(0),
            "theta2" => Signal::Theta(1),
            "theta1_dot" => Signal::ThetaDot(0),
            "theta2_dot" => Signal::ThetaDot(1),
            "gauge" => Signal::Gauge,
            "gauge_filtered" => Signal::GaugeFiltered,
            "gauge_rate_filtered" => Signal::GaugeRateFiltered,
            "gauge1" => Signal::Gauge1,
            "gauge1_filtered" => Signal::Gauge1Filtered,
            "gauge1_rate_filtered" => Signal::Gauge1RateFiltered,
            "theta1_dot_filtered" => Signal::ThetaDotFiltered(0),
            "theta2_dot_filtered" => Signal::ThetaDotFiltered(1),
            "ref_theta1" => Signal::Ref(0),
            "ref_theta2" => Signal::Ref(1),
            "ref_theta1_dot" => Signal::RefDot(0),
            "ref_theta2_dot" => Signal::RefDot(1),
            "zero" => Signal::Zero,
            _ => return None,
        })
    }

    /// Whether the signal needs the reference history.
    pub fn needs_reference(self) -> bool {
        matches!(self, Signal::Ref(_) | Signal::RefDot(_))
    }
}

/// The state-space law. Matrices row-major: `a` n x n, `b` n x m, `c` p x n, `d`
/// p x m, with m inputs and p outputs.
#[derive(Clone, Debug)]
pub struct StateSpace {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    n: usize,
    inputs: Vec<Signal>,
    /// Joint (0 or 1) each output drives.
    joints: Vec<usize>,
    /// Output to torque: the actuator's torque constant per joint (1 without one).
    gain: [f64; 2],
    reference: Option<AngleHistory>,
    cursor: usize,
    /// The filters' ZOH transition matrices and input vectors over one period,
    /// row-major 2 x 2 and 2: the deflection filter's and the rate filter's.
    filter_phi: [f64; 4],
    filter_gamma: [f64; 2],
    rate_phi: [f64; 4],
    rate_gamma: [f64; 2],
    /// Filter states (output, its rate) of link 2's gauge, link 1's gauge, theta1
    /// and theta2, from the first sample on.
    filters: Option<[[f64; 2]; 4]>,
    x: Vec<f64>,
    u: Vec<f64>,
    lambda_form: LambdaForm,
}

/// The state-space law's settings, the `[controller.state_space]` table
/// (`kind = "state-space"`, docs/scenario.md).
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StateSpaceSettings {
    /// n x n, as rows (n = 0: write `a = []`, a static gain `d`).
    pub a: Vec<Vec<f64>>,
    /// n x m.
    pub b: Vec<Vec<f64>>,
    /// p x n.
    pub c: Vec<Vec<f64>>,
    /// p x m.
    pub d: Vec<Vec<f64>>,
    /// The m input signals by name ([`Signal::NAMES`]).
    pub inputs: Vec<String>,
    /// The joint (1 or 2) each of the p outputs drives.
    pub joints: Vec<i64>,
    /// The controller's state at the first sample (n values; absent: zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state: Option<Vec<f64>>,
    /// Angle file of the `ref_*` inputs (as `controller.servo.reference`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// Corner of the deflection filters of `gauge_filtered` and
    /// `gauge_rate_filtered`, Hz (the rig's 2).
    #[serde(default = "default_filter_hz")]
    pub deflection_filter_hz: f64,
    /// Their damping ratio (the rig's 0.9).
    #[serde(default = "default_filter_damping")]
    pub deflection_filter_damping: f64,
    /// Corner of the rate filter of `theta1_dot_filtered` and
    /// `theta2_dot_filtered`, Hz (the rig's hub-rate filter: 40).
    #[serde(default = "default_rate_filter_hz")]
    pub rate_filter_hz: f64,
    /// Its damping ratio (the rig's 0.9).
    #[serde(default = "default_filter_damping")]
    pub rate_filter_damping: f64,
}

fn default_rate_filter_hz() -> f64 {
    40.0
}

fn default_filter_hz() -> f64 {
    2.0
}

fn default_filter_damping() -> f64 {
    0.9
}

impl Settings for StateSpaceSettings {
    fn validate(&self, v: &Validator, active: bool) -> Result<(), ScenarioError> {
        let n = self.a.len();
        let (m, p) = (self.inputs.len(), self.joints.len());
        for (key, rows, nr, nc, what) in
            [("a", &self.a, n, n, "n x n"), ("b", &self.b, n, m, "n x m"), ("c", &self.c, p, n, "p x n"), ("d", &self.d, p, m, "p x m")]
        {
            let bad_row = rows.iter().position(|r| r.len() != nc);
            if rows.len() != nr || bad_row.is_some() {
                return Err(v.err(
                    key,
                    format!(
                        "must be {what} = {nr} x {nc} (n = {n} states from a, m = {m} inputs, p = {p} joints); found {} rows{}",
                        rows.len(),
                        bad_row.map(|i| format!(", row {} with {} values", i + 1, rows[i].len())).unwrap_or_default()
                    ),
                ));
            }
            if rows.iter().flatten().any(|x| !x.is_finite()) {
                return Err(v.err(key, "must hold finite numbers"));
            }
        }
        if let Some(x0) = &self.initial_state {
            v.length("initial_state", x0, n, "one value per state (the rows of a)")?;
        }
        if n > 32 {
            return Err(v.err("a", format!("at most 32 states, found {n}")));
        }
        if p == 0 || m == 0 {
            return Err(v.err("joints", "needs at least one input and one output"));
        }
        if let Some(name) = self.inputs.iter().find(|s| Signal::parse(s).is_none()) {
            return Err(v.err("inputs", format!("unknown signal \"{name}\": one of {}", Signal::NAMES.join(", "))));
        }
        if let Some(name) = self.inputs.iter().find(|s| s.starts_with("gauge1")) {
            if v.file().arm.link1.modes.is_none() {
                return Err(v.err(
                    "inputs",
                    format!("\"{name}\" is link 1's strain gauge: it needs a flexible link 1 (arm.link1.modes)"),
                ));
            }
        }
        if self.inputs.iter().any(|s| s.starts_with("ref_")) && self.reference.is_none() {
            return Err(v.err("reference", "the ref_* inputs need an angle file here"));
        }
        if let Some(j) = self.joints.iter().find(|j| !(1..=2).contains(*j)) {
            return Err(v.err("joints", format!("each output drives joint 1 or 2, found {j}")));
        }
        v.positive("deflection_filter_hz", self.deflection_filter_hz)?;
        v.positive("deflection_filter_damping", self.deflection_filter_damping)?;
        v.positive("rate_filter_hz", self.rate_filter_hz)?;
        v.positive("rate_filter_damping", self.rate_filter_damping)?;
        if active && v.file().controller.rate_hz == 0.0 {
            return Err(v.root().err(
                "controller.rate_hz",
                "must be > 0 for controller.kind = \"state-space\": the matrices are discrete, sampled at this rate",
            ));
        }
        Ok(())
    }
}

impl StateSpace {
    /// The law of `settings` (checked by the scenario; the sizes here too, as an
    /// argument error), sampled every `period` s, its outputs times `gain` per
    /// joint (an actuator's torque constants; 1 for torques), the `ref_*` inputs
    /// read from `reference`; the log writes the multipliers in `lambda_form`.
    pub fn new(
        settings: &StateSpaceSettings,
        period: f64,
        gain: [f64; 2],
        reference: Option<AngleHistory>,
        lambda_form: LambdaForm,
    ) -> Result<Self, Error> {
        let flat = |m: &Vec<Vec<f64>>| m.iter().flatten().copied().collect::<Vec<f64>>();
        let (a, b, c, d) = (flat(&settings.a), flat(&settings.b), flat(&settings.c), flat(&settings.d));
        let n = settings.a.len();
        let inputs: Vec<Signal> = settings.inputs.iter().filter_map(|s| Signal::parse(s)).collect();
        let joints: Vec<usize> = settings.joints.iter().map(|&j| (j - 1) as usize).collect();
        let (m, p) = (inputs.len(), joints.len());
        if a.len() != n * n || b.len() != n * m || c.len() != p * n || d.len() != p * m || joints.iter().any(|&j| j > 1) {
            return Err(Error::InvalidArgument(format!(
                "state-space sizes: a {} (want {n}x{n}), b {} (want {n}x{m}), c {} (want {p}x{n}), d {} (want {p}x{m}), joints {:?}",
                a.len(),
                b.len(),
                c.len(),
                d.len(),
                settings.joints
            )));
        }
        let two_pi = 2.0 * std::f64::consts::PI;
        let (phi, gamma) = filter_zoh(two_pi * settings.deflection_filter_hz, settings.deflection_filter_damping, period);
        let (rate_phi, rate_gamma) = filter_zoh(two_pi * settings.rate_filter_hz, settings.rate_filter_damping, period);
        let mut law = Self {
            a,
            b,
            c,
            d,
            n,
            inputs,
            joints,
            gain,
            reference,
            cursor: 0,
            filter_phi: phi,
            filter_gamma: gamma,
            rate_phi,
            rate_gamma,
            filters: None,
            x: vec![0.0; n],
            u: vec![0.0; m],
            lambda_form,
        };
        if let Some(x0) = &settings.initial_state {
            law.set_state(x0)?;
        }
        Ok(law)
    }

    /// Sets the controller's state (n values).
    pub fn set_state(&mut self, x: &[f64]) -> Result<(), Error> {
        super::check_internal_state("state-space", x, self.n)?;
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// The controller's state `x[k]` (before the coming update).
    pub fn state(&self) -> &[f64] {
        &self.x
    }
}

/// Names of the law's states in [`Controller::internal_state`] (at most 32).
const STATE_NAMES: [&str; 32] = [
    "x[0]", "x[1]", "x[2]", "x[3]", "x[4]", "x[5]", "x[6]", "x[7]", "x[8]", "x[9]", "x[10]", "x[11]", "x[12]", "x[13]",
    "x[14]", "x[15]", "x[16]", "x[17]", "x[18]", "x[19]", "x[20]", "x[21]", "x[22]", "x[23]", "x[24]", "x[25]", "x[26]",
    "x[27]", "x[28]", "x[29]", "x[30]", "x[31]",
];

/// Names of the filters' states in [`Controller::internal_state`].
const FILTER_NAMES: [&str; 8] = [
    "gauge_filtered (rad)",
    "gauge_rate_filtered (rad/s)",
    "gauge1_filtered (rad)",
    "gauge1_rate_filtered (rad/s)",
    "theta1 through the rate filter (rad)",
    "theta1_dot_filtered (rad/s)",
    "theta2 through the rate filter (rad)",
    "theta2_dot_filtered (rad/s)",
];

// The filters' discretisation and update: one implementation, shared with the
// sensors' rate filter.
use crate::sensors::filter::{filter_zoh, zoh_step};

impl Controller for StateSpace {
    fn name(&self) -> &str {
        "state-space"
    }

    fn sample(&mut self, model: &Model, s: &Sensors, _dt: f64) -> Result<[f64; 2], Error> {
        let _ = model;
        let g = s.strain_gauge_angle;
        let g1 = s.link1_strain_gauge_angle;
        let inputs = [g, g1, s.a[0], s.a[1]];
        // The filters' outputs at this sample (their states before this sample's
        // input is taken in), started at rest at the first sample's values.
        let f = *self.filters.get_or_insert(inputs.map(|x| [x, 0.0]));
        let (r, w) = match &self.reference {
            Some(h) => h.at(s.t, &mut self.cursor),
            None => ([0.0; 2], [0.0; 2]),
        };
        for (u, sig) in self.u.iter_mut().zip(&self.inputs) {
            *u = match *sig {
                Signal::Theta(i) => s.a[i],
                Signal::ThetaDot(i) => s.a_dot[i],
                Signal::Gauge => g,
                Signal::GaugeFiltered => f[0][0],
                Signal::GaugeRateFiltered => f[0][1],
                Signal::Gauge1 => g1,
                Signal::Gauge1Filtered => f[1][0],
                Signal::Gauge1RateFiltered => f[1][1],
                Signal::ThetaDotFiltered(i) => f[2 + i][1],
                Signal::Ref(i) => r[i],
                Signal::RefDot(i) => w[i],
                Signal::Zero => 0.0,
            };
        }
        let (n, m) = (self.n, self.u.len());
        let mut tau = [0.0; 2];
        for (k, &j) in self.joints.iter().enumerate() {
            let mut y = 0.0;
            for i in 0..n {
                y += self.c[k * n + i] * self.x[i];
            }
            for i in 0..m {
                y += self.d[k * m + i] * self.u[i];
            }
            tau[j] += self.gain[j] * y;
        }
        // x[k+1] = A x[k] + B u[k], in place through a small stack copy when n is small.
        let mut next = [0.0; 32];
        let buf: &mut [f64] =
            if n <= 32 { &mut next[..n] } else { return Err(Error::InvalidArgument("more than 32 states".into())) };
        for i in 0..n {
            let mut v = 0.0;
            for j in 0..n {
                v += self.a[i * n + j] * self.x[j];
            }
            for j in 0..m {
                v += self.b[i * m + j] * self.u[j];
            }
            buf[i] = v;
        }
        self.x.copy_from_slice(buf);
        let mut next = f;
        for (k, (fk, u)) in next.iter_mut().zip(inputs).enumerate() {
            let (p, gm) = if k < 2 { (&self.filter_phi, &self.filter_gamma) } else { (&self.rate_phi, &self.rate_gamma) };
            *fk = zoh_step(p, gm, *fk, u);
        }
        self.filters = Some(next);
        Ok(tau)
    }

    /// The law's states `x` and the filters' (output and rate of link 2's gauge,
    /// link 1's gauge, theta1 and theta2), n + 8 values. Before the first sample
    /// the filters have not started (they start at rest at that sample's values):
    /// they are listed as 0, and [`Controller::set_internal_state`] then starts
    /// them at the values given.
    fn internal_state(&self) -> Vec<(&'static str, f64)> {
        let mut v: Vec<(&'static str, f64)> = STATE_NAMES[..self.n].iter().copied().zip(self.x.iter().copied()).collect();
        let f = self.filters.unwrap_or([[0.0; 2]; 4]);
        v.extend(FILTER_NAMES.iter().copied().zip(f.iter().flatten().copied()));
        v
    }

    fn set_internal_state(&mut self, x: &[f64]) -> Result<(), Error> {
        super::check_internal_state(self.name(), x, self.n + 8)?;
        self.x.copy_from_slice(&x[..self.n]);
        let w = &x[self.n..];
        self.filters = Some([[w[0], w[1]], [w[2], w[3]], [w[4], w[5]], [w[6], w[7]]]);
        Ok(())
    }

    fn report(&self, _model: &Model, t: f64, _a: &[f64]) -> Report {
        let theta_desired = match &self.reference {
            Some(h) => {
                let mut c = self.cursor;
                h.at(t, &mut c).0
            }
            None => [0.0; 2],
        };
        Report { theta_desired, lambda_form: self.lambda_form, ..Report::default() }
    }
}
