//! A unit's behaviour in safe Rust: the plant (a simulator whose law takes its
//! torques from the master) and the controller (the scenario's law on the
//! master's sensor sample), their FMI state machine, parameters, steps and
//! errors. The C API ([`crate::api`]) only converts arguments and statuses.

use crate::variables::{variables, Causality, Kind, Part, Role, Signal, Variable};
use flexarm_core::control::{registry, Controller, External, Sensors};
use flexarm_core::sim::{SensorReading, Simulator};
use flexarm_core::{Model, Scenario};

/// An error of a call: the message the logger gets; the call returns `fmi2Error`.
pub type Fail = String;

/// Where an instance is in FMI 2.0's co-simulation state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// After fmi2Instantiate (and fmi2Reset): parameters and inputs may be set.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    Initialization,
    /// Stepping.
    StepMode,
    /// After fmi2Terminate.
    Terminated,
    /// After a call returned fmi2Error: only fmi2Reset and fmi2FreeInstance.
    Error,
}

/// The relative tolerance on the step size and the communication point (of the
/// control period): a master that adds the step up in floating point drifts by
/// far less (15 000 additions of 1 ms: about 1e-11 s).
const TIME_TOLERANCE: f64 = 1e-6;

/// One instance of a unit.
pub struct Unit {
    pub part: Part,
    /// The scenario as the FMU ships it (resources/scenario.toml).
    base: Scenario,
    /// Parameter values set by the master, applied when initialisation ends.
    edits: Vec<(String, toml::Value)>,
    /// The stop time of fmi2SetupExperiment, if given.
    stop: Option<f64>,
    start: f64,
    pub mode: Mode,
    pub variables: Vec<Variable>,
    /// Input values set before the unit is built (initialisation mode).
    real: Vec<f64>,
    boolean: Vec<bool>,
    core: Option<Core>,
}

/// The built half of the loop (one per instance, built once: the variants'
/// sizes do not matter).
#[allow(clippy::large_enum_variant)]
enum Core {
    Plant(Box<PlantCore>),
    Controller(ControllerCore),
}

/// The plant: the simulator with an external law.
struct PlantCore {
    sim: Simulator,
    /// The sensor sample at the current communication point.
    reading: SensorReading,
}

/// The controller: the law before and after this point's sample.
struct ControllerCore {
    model: Model,
    /// The law's state at the start of the current communication point.
    law: Box<dyn Controller>,
    /// The law after sampling the current inputs, and its torques (`None`: the
    /// inputs changed since, or nothing sampled yet).
    sampled: Option<(Box<dyn Controller>, [f64; 2])>,
    t0: f64,
    period: f64,
    duration: f64,
    /// Steps taken.
    k: u64,
    a: Vec<f64>,
    a_dot: Vec<f64>,
}

impl Unit {
    /// The unit of `part` for `scenario`; checks that it can be built (the law,
    /// the period) so that fmi2Instantiate fails at once on a scenario it cannot run.
    pub fn new(part: Part, scenario: Scenario) -> Result<Self, Fail> {
        let model = scenario.model().map_err(|e| e.to_string())?;
        let variables = variables(part, &scenario, &model);
        let n = variables.len();
        let mut unit = Self {
            part,
            base: scenario,
            edits: Vec::new(),
            stop: None,
            start: 0.0,
            mode: Mode::Instantiated,
            variables,
            real: vec![0.0; n],
            boolean: vec![false; n],
            core: None,
        };
        unit.build()?;
        unit.core = None;
        for (i, v) in unit.variables.iter().enumerate() {
            if let Role::Parameter { value, .. } = v.role {
                unit.real[i] = value;
            }
        }
        Ok(unit)
    }

    fn index(&self, vr: u32, kind: Kind) -> Result<usize, Fail> {
        self.variables
            .iter()
            .position(|v| v.vr == vr && v.kind == kind)
            .ok_or_else(|| format!("no {kind:?} variable has value reference {vr} in the {} unit", self.part.name()))
    }

    /// The scenario with the master's parameters and stop time.
    fn scenario(&self) -> Result<Scenario, Fail> {
        let mut edits = self.edits.clone();
        if let Some(stop) = self.stop {
            if stop != self.base.experiment.clock.duration {
                edits.push(("sim.duration".into(), toml::Value::Float(stop)));
            }
        }
        self.base.replace(&edits).map_err(|e| e.to_string())
    }

    /// Builds the plant or the controller from the scenario as parameterised.
    fn build(&mut self) -> Result<(), Fail> {
        let scenario = self.scenario()?;
        let ex = &scenario.experiment;
        if ex.clock.free_running || ex.controller.rate_hz == 0.0 {
            return Err(format!(
                "{}: an FMU steps at the control period: controller.rate_hz must be > 0 and controller.kind not \"none\"",
                scenario.path.as_deref().unwrap_or("the scenario")
            ));
        }
        let period = ex.clock.period;
        if !(self.start >= 0.0 && self.start < ex.clock.duration) {
            return Err(format!("the start time {} s must be in [0, sim.duration = {} s)", self.start, ex.clock.duration));
        }
        self.core = Some(match self.part {
            Part::Plant => {
                let law = Box::new(External::new(ex.controller.lambda_form));
                let mut sim = Simulator::with_controller(&scenario, law).map_err(|e| e.to_string())?;
                if self.start != 0.0 {
                    sim.reset(None, None, self.start).map_err(|e| e.to_string())?;
                }
                let reading = sim.sensors().map_err(|e| e.to_string())?;
                Core::Plant(Box::new(PlantCore { sim, reading }))
            }
            Part::Controller => {
                let model = scenario.model().map_err(|e| e.to_string())?;
                let law = registry::from_scenario(&scenario, &model, ex.surface.map(|s| s.surface)).map_err(|e| e.to_string())?;
                if law.takes_commands() {
                    return Err(format!(
                        "controller.kind = \"{}\" takes its torques from the caller: a controller unit needs a law that computes them",
                        law.name()
                    ));
                }
                let d = model.dof();
                Core::Controller(ControllerCore {
                    model,
                    law,
                    sampled: None,
                    t0: self.start,
                    period,
                    duration: ex.clock.duration,
                    k: 0,
                    a: vec![0.0; d],
                    a_dot: vec![0.0; d],
                })
            }
        });
        Ok(())
    }

    /// fmi2SetupExperiment.
    pub fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), Fail> {
        self.expect(&[Mode::Instantiated], "fmi2SetupExperiment")?;
        if !start.is_finite() || stop.is_some_and(|s| !(s.is_finite() && s > start)) {
            return Err(format!("fmi2SetupExperiment: start {start} s and stop {stop:?} s must be finite, stop > start"));
        }
        self.start = start;
        self.stop = stop;
        Ok(())
    }

    fn expect(&self, modes: &[Mode], call: &str) -> Result<(), Fail> {
        if modes.contains(&self.mode) {
            Ok(())
        } else {
            Err(format!("{call} is not allowed in the {:?} state (allowed: {modes:?})", self.mode))
        }
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization(&mut self) -> Result<(), Fail> {
        self.expect(&[Mode::Instantiated], "fmi2EnterInitializationMode")?;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// fmi2ExitInitializationMode: the parameters are applied and the unit built;
    /// the inputs set so far are its inputs at the start.
    pub fn exit_initialization(&mut self) -> Result<(), Fail> {
        self.expect(&[Mode::Initialization], "fmi2ExitInitializationMode")?;
        self.build()?;
        for i in 0..self.variables.len() {
            if self.variables[i].causality == Causality::Input {
                let v = self.variables[i].clone();
                match v.kind {
                    Kind::Real => self.set_input(&v, self.real[i])?,
                    Kind::Boolean => self.set_bool_input(&v, self.boolean[i])?,
                }
            }
        }
        self.mode = Mode::StepMode;
        Ok(())
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Result<(), Fail> {
        self.expect(&[Mode::StepMode], "fmi2Terminate")?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// fmi2Reset: back to just instantiated (parameters, inputs and the
    /// experiment's times as the FMU ships them).
    pub fn reset(&mut self) {
        let n = self.variables.len();
        self.edits.clear();
        self.stop = None;
        self.start = 0.0;
        self.core = None;
        self.real = vec![0.0; n];
        self.boolean = vec![false; n];
        for (i, v) in self.variables.iter().enumerate() {
            if let Role::Parameter { value, .. } = v.role {
                self.real[i] = value;
            }
        }
        self.mode = Mode::Instantiated;
    }

    /// fmi2SetReal.
    pub fn set_real(&mut self, vr: u32, x: f64) -> Result<(), Fail> {
        self.expect(&[Mode::Instantiated, Mode::Initialization, Mode::StepMode], "fmi2SetReal")?;
        let i = self.index(vr, Kind::Real)?;
        let v = self.variables[i].clone();
        if !x.is_finite() {
            return Err(format!("{} must be finite, got {x}", v.name));
        }
        match v.causality {
            Causality::Output => Err(format!("{} is an output: it cannot be set", v.name)),
            Causality::Parameter => {
                if self.mode == Mode::StepMode {
                    return Err(format!("{} is a fixed parameter: set it before fmi2ExitInitializationMode", v.name));
                }
                let Role::Parameter { key, .. } = &v.role else { unreachable!("a parameter's role") };
                self.edits.retain(|(k, _)| k != key);
                self.edits.push((key.clone(), toml::Value::Float(x)));
                self.real[i] = x;
                Ok(())
            }
            Causality::Input => {
                self.real[i] = x;
                if self.mode == Mode::StepMode {
                    self.set_input(&v, x)?;
                }
                Ok(())
            }
        }
    }

    /// fmi2SetBoolean.
    pub fn set_boolean(&mut self, vr: u32, x: bool) -> Result<(), Fail> {
        self.expect(&[Mode::Instantiated, Mode::Initialization, Mode::StepMode], "fmi2SetBoolean")?;
        let i = self.index(vr, Kind::Boolean)?;
        let v = self.variables[i].clone();
        if v.causality != Causality::Input {
            return Err(format!("{} is an output: it cannot be set", v.name));
        }
        self.boolean[i] = x;
        if self.mode == Mode::StepMode {
            self.set_bool_input(&v, x)?;
        }
        Ok(())
    }

    fn set_input(&mut self, v: &Variable, x: f64) -> Result<(), Fail> {
        match (self.core.as_mut(), &v.role) {
            (Some(Core::Plant(_)), Role::Torque(_)) => Ok(()),
            (Some(Core::Controller(c)), Role::Signal(s)) => {
                c.sampled = None;
                match *s {
                    Signal::Theta(i) => c.a[i] = x,
                    Signal::ThetaDot(i) => c.a_dot[i] = x,
                    Signal::Q(j) => c.a[2 + j] = x,
                    Signal::QDot(j) => c.a_dot[2 + j] = x,
                    _ => {}
                }
                Ok(())
            }
            _ => Err(format!("{} is not an input of the {} unit", v.name, self.part.name())),
        }
    }

    fn set_bool_input(&mut self, v: &Variable, _x: bool) -> Result<(), Fail> {
        if let Some(Core::Controller(c)) = self.core.as_mut() {
            c.sampled = None;
            return Ok(());
        }
        Err(format!("{} is not an input of the {} unit", v.name, self.part.name()))
    }

    /// The real input value of the signal `s` as last set.
    fn signal_input(&self, s: Signal) -> f64 {
        let i = self.variables.iter().position(|v| v.role == Role::Signal(s));
        i.map_or(0.0, |i| self.real[i])
    }

    /// The controller's torques at this point (sampled once for the inputs as set).
    fn controller_torques(&mut self) -> Result<[f64; 2], Fail> {
        let sg = self.signal_input(Signal::StrainGauge);
        let sg1 = self.signal_input(Signal::Link1StrainGauge);
        let tip = [self.signal_input(Signal::Tip(0)), self.signal_input(Signal::Tip(1))];
        let de = self.signal_input(Signal::TipDeflection);
        let force = self.signal_input(Signal::NormalForce);
        let contact = self.variables.iter().position(|v| v.role == Role::Signal(Signal::InContact)).is_some_and(|i| self.boolean[i]);
        let Some(Core::Controller(c)) = self.core.as_mut() else { return Err("the controller is not initialised".into()) };
        if let Some((_, tau)) = &c.sampled {
            return Ok(*tau);
        }
        let t = (c.t0 + c.k as f64 * c.period).min(c.duration);
        let s = Sensors {
            t,
            a: &c.a,
            a_dot: &c.a_dot,
            tip,
            tip_deflection: de,
            strain_gauge_angle: sg,
            link1_strain_gauge_angle: sg1,
            normal_force: force,
            in_contact: contact,
        };
        let mut law = c.law.clone();
        let tau = law.sample(&c.model, &s, c.period).map_err(|e| format!("the {} law at t = {t} s: {e}", c.law.name()))?;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(format!("the {} law returned non-finite torques [{}, {}] at t = {t} s", c.law.name(), tau[0], tau[1]));
        }
        c.sampled = Some((law, tau));
        Ok(tau)
    }

    /// fmi2GetReal.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, Fail> {
        let i = self.index(vr, Kind::Real)?;
        let role = self.variables[i].role.clone();
        let causality = self.variables[i].causality;
        if causality != Causality::Output {
            return Ok(self.real[i]);
        }
        if self.mode != Mode::StepMode && self.mode != Mode::Initialization {
            return Err(format!("{}: outputs can be read from initialisation mode on", self.variables[i].name));
        }
        if self.core.is_none() {
            // In initialisation mode the outputs come from the unit as set so far.
            self.build()?;
            for j in 0..self.variables.len() {
                if self.variables[j].causality == Causality::Input && self.variables[j].kind == Kind::Real {
                    let v = self.variables[j].clone();
                    self.set_input(&v, self.real[j])?;
                }
            }
        }
        match role {
            Role::Torque(k) => Ok(self.controller_torques()?[k]),
            Role::Signal(s) => {
                let Some(Core::Plant(p)) = &self.core else { return Err("not a plant".into()) };
                let r = &p.reading;
                Ok(match s {
                    Signal::Theta(i) => r.a[i],
                    Signal::ThetaDot(i) => r.a_dot[i],
                    Signal::Q(j) => r.a[2 + j],
                    Signal::QDot(j) => r.a_dot[2 + j],
                    Signal::Tip(i) => r.tip[i],
                    Signal::TipDeflection => r.tip_deflection,
                    Signal::StrainGauge => r.strain_gauge_angle,
                    Signal::Link1StrainGauge => r.link1_strain_gauge_angle,
                    Signal::NormalForce => r.normal_force,
                    Signal::InContact => f64::from(u8::from(r.in_contact)),
                })
            }
            Role::Parameter { .. } => Ok(self.real[i]),
        }
    }

    /// fmi2GetBoolean.
    pub fn get_boolean(&mut self, vr: u32) -> Result<bool, Fail> {
        let i = self.index(vr, Kind::Boolean)?;
        if self.variables[i].causality == Causality::Output {
            return self.get_real_of_bool(i);
        }
        Ok(self.boolean[i])
    }

    fn get_real_of_bool(&mut self, i: usize) -> Result<bool, Fail> {
        if self.mode != Mode::StepMode && self.mode != Mode::Initialization {
            return Err(format!("{}: outputs can be read from initialisation mode on", self.variables[i].name));
        }
        if self.core.is_none() {
            self.build()?;
        }
        match &self.core {
            Some(Core::Plant(p)) => Ok(p.reading.in_contact),
            _ => Err(format!("{} is not an output of the {} unit", self.variables[i].name, self.part.name())),
        }
    }

    /// fmi2DoStep from `t` (s) over `h` (s): the control period only.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), Fail> {
        self.expect(&[Mode::StepMode], "fmi2DoStep")?;
        let tau = [self.torque_input(0), self.torque_input(1)];
        let part = self.part;
        if let Some(Core::Controller(_)) = &self.core {
            // The sample of this point, if the master did not read the torques.
            self.controller_torques()?;
        }
        let core = self.core.as_mut().expect("a stepping unit is built");
        let (now, period, end) = match core {
            Core::Plant(p) => (p.sim.t(), p.sim.period(), p.sim.duration()),
            Core::Controller(c) => ((c.t0 + c.k as f64 * c.period).min(c.duration), c.period, c.duration),
        };
        if !(h.is_finite() && (h - period).abs() <= TIME_TOLERANCE * period) {
            return Err(format!(
                "the communication step must be the control period {period} s (1 / controller.rate_hz), got {h} s"
            ));
        }
        if !(t.is_finite() && (t - now).abs() <= TIME_TOLERANCE * period) {
            return Err(format!("the communication point {t} s is not this unit's time {now} s (one step of {period} s after the last)"));
        }
        if now >= end {
            return Err(format!("the {} unit's run ends at sim.duration = {end} s: no step from {t} s", part.name()));
        }
        match core {
            Core::Plant(p) => {
                p.sim.step_with_torque(tau).map_err(|e| format!("the step from t = {now} s: {e}"))?;
                // The log is not read: emptied every step, it stays bounded.
                p.sim.clear_log();
                p.reading = p.sim.sensors().map_err(|e| e.to_string())?;
            }
            Core::Controller(c) => {
                let (law, _) = c.sampled.take().expect("sampled above");
                c.law = law;
                c.k += 1;
            }
        }
        Ok(())
    }

    fn torque_input(&self, k: usize) -> f64 {
        self.variables.iter().position(|v| v.role == Role::Torque(k) && v.causality == Causality::Input).map_or(0.0, |i| self.real[i])
    }

    /// The unit's current time, s (fmi2LastSuccessfulTime).
    pub fn time(&self) -> f64 {
        match &self.core {
            Some(Core::Plant(p)) => p.sim.t(),
            Some(Core::Controller(c)) => (c.t0 + c.k as f64 * c.period).min(c.duration),
            None => self.start,
        }
    }

    /// Whether the run has reached its end (fmi2Terminated).
    pub fn finished(&self) -> bool {
        match &self.core {
            Some(Core::Plant(p)) => p.sim.finished(),
            Some(Core::Controller(c)) => self.time() >= c.duration,
            None => false,
        }
    }
}
