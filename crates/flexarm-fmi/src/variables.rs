//! The units' variables: one table, read by the model description
//! ([`crate::description`]) and by the shared library ([`crate::unit`]), so that
//! the value references the XML declares are the ones the library serves.
//!
//! The signals are the plant's sensor sample, the one the simulator hands a law
//! at each control period's start ([`flexarm_core::control::Sensors`]), named as
//! the CSV export names them (`flexarm export`): outputs of the plant unit,
//! inputs of the controller unit. The torques `tau_1`, `tau_2` go the other way.
//! Beside the nine signals the law's sample holds the modal coordinates
//! and rates (`q_1..q_n`, `q_dot_1..q_dot_n`), the tip deflection and, with a
//! flexible link 1, its gauge: the shipped laws read them (the Hamiltonian law's
//! modal damping terms), so they are signals of both units too (docs/fmi.md).

use flexarm_core::{Model, Scenario};

/// Which half of the loop a unit is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The arm, its contact and (with `[sensors]`, `[actuator]`) its sensor and
    /// actuator chains: torques in, the sensor sample out.
    Plant,
    /// The scenario's law: the sensor sample in, torques out.
    Controller,
}

impl Part {
    /// `plant` or `controller`.
    pub fn name(self) -> &'static str {
        match self {
            Part::Plant => "plant",
            Part::Controller => "controller",
        }
    }

    /// The part named `s` (`plant` or `controller`).
    pub fn parse(s: &str) -> Option<Part> {
        match s {
            "plant" => Some(Part::Plant),
            "controller" => Some(Part::Controller),
            _ => None,
        }
    }

    /// The FMU's model identifier: the shared library's file name
    /// (`binaries/linux64/<id>.so`) and the C identifier FMI requires.
    pub fn model_identifier(self) -> &'static str {
        match self {
            Part::Plant => "flexarm_plant",
            Part::Controller => "flexarm_controller",
        }
    }
}

/// A variable's FMI causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the master before each step.
    Input,
    /// Read by the master at each communication point.
    Output,
    /// Set before initialisation ends (variability `fixed`): a scenario key.
    Parameter,
}

/// A variable's FMI type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `fmi2Real`.
    Real,
    /// `fmi2Boolean`.
    Boolean,
}

/// What a variable is in the unit.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    /// A joint torque, index 0 or 1 (N m).
    Torque(usize),
    /// A signal of the sensor sample.
    Signal(Signal),
    /// A scenario key (dotted, as in docs/scenario.md), its value as the scenario has it.
    Parameter { key: String, value: f64 },
}

/// The signals of the sensor sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Joint angle `i` (rad).
    Theta(usize),
    /// Joint rate `i` (rad/s).
    ThetaDot(usize),
    /// Modal coordinate `j` (m).
    Q(usize),
    /// Modal rate `j` (m/s).
    QDot(usize),
    /// Tip position, x (0) or y (1) (m).
    Tip(usize),
    /// Tip deflection in link 2's frame (m).
    TipDeflection,
    /// Link 2's strain-gauge angle (rad).
    StrainGauge,
    /// A flexible link 1's strain-gauge angle (rad).
    Link1StrainGauge,
    /// Normal contact force (N).
    NormalForce,
    /// The tip touches the surface.
    InContact,
}

/// One model variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Its name (the CSV export's for signals, the dotted scenario key for parameters).
    pub name: String,
    /// Its value reference (unique within the unit).
    pub vr: u32,
    pub causality: Causality,
    pub kind: Kind,
    /// Its unit (empty: none).
    pub unit: &'static str,
    pub description: String,
    pub role: Role,
}

/// The value references of the torques, the signals and the parameters start
/// here, so that a reference says what it is at a glance.
const VR_TORQUE: u32 = 0;
const VR_SIGNAL: u32 = 100;
const VR_PARAMETER: u32 = 1000;

/// The parameters a unit declares: scenario keys (dotted), their unit and what
/// they are. Only those the scenario's sections hold as numbers are declared.
/// The plant's are the arm and its contact; the controller's the arm as the law
/// knows it (its model) and the law's scalar settings.
const ARM_PARAMETERS: &[(&str, &str, &str)] = &[
    ("arm.link1.mass", "kg", "link 1's mass"),
    ("arm.link1.length", "m", "link 1's length"),
    ("arm.link1.inertia", "kg.m2", "link 1's moment of inertia about its centre of mass"),
    ("arm.link1.com", "m", "joint 1 to link 1's centre of mass"),
    ("arm.link2.length", "m", "link 2's length"),
    ("arm.link2.density", "kg/m3", "link 2's density"),
    ("arm.link2.area", "m2", "link 2's cross-section area"),
    ("arm.link2.area_moment", "m4", "link 2's second moment of area"),
    ("arm.link2.youngs_modulus", "Pa", "link 2's Young's modulus"),
    ("arm.link2.tip_mass", "kg", "the mass at link 2's tip"),
    ("arm.link2.damping_ratio", "1", "link 2's modal damping ratio"),
    ("arm.link2.hub_inertia", "kg.m2", "inertia at joint 2 turning with link 2"),
];
const PLANT_PARAMETERS: &[(&str, &str, &str)] = &[
    ("surface.radius", "m", "the circle's radius"),
    ("contact.stiffness", "N/m", "the compliant surface's stiffness (contact.model = \"compliant\")"),
    ("contact.damping", "N.s/m", "the compliant surface's damping (contact.model = \"compliant\")"),
];
const CONTROLLER_PARAMETERS: &[(&str, &str, &str)] = &[
    ("controller.force_desired", "N", "the law's normal force set point"),
    ("controller.approach_margin", "m", "the Hamiltonian laws' approach margin off the surface"),
    ("controller.surface_error", "m", "the surface the law believes in, moved along its outward normal"),
];

/// Every unit a variable can carry, for the model description's UnitDefinitions:
/// (name, SI base-unit exponents kg, m, s, A, K, mol, cd, rad).
pub const UNITS: &[(&str, [i32; 8])] = &[
    ("N.m", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("rad", [0, 0, 0, 0, 0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 0, 0, 0, 0, 1]),
    ("m", [0, 1, 0, 0, 0, 0, 0, 0]),
    ("m/s", [0, 1, -1, 0, 0, 0, 0, 0]),
    ("N", [1, 1, -2, 0, 0, 0, 0, 0]),
    ("kg", [1, 0, 0, 0, 0, 0, 0, 0]),
    ("kg.m2", [1, 2, 0, 0, 0, 0, 0, 0]),
    ("kg/m3", [1, -3, 0, 0, 0, 0, 0, 0]),
    ("m2", [0, 2, 0, 0, 0, 0, 0, 0]),
    ("m4", [0, 4, 0, 0, 0, 0, 0, 0]),
    ("Pa", [1, -1, -2, 0, 0, 0, 0, 0]),
    ("1", [0, 0, 0, 0, 0, 0, 0, 0]),
    ("N/m", [1, 0, -2, 0, 0, 0, 0, 0]),
    ("N.s/m", [1, 0, -1, 0, 0, 0, 0, 0]),
];

/// The signals of `model`'s sensor sample, in the order the units declare them,
/// with their name, unit and description.
pub fn signals(model: &Model) -> Vec<(String, Signal, &'static str, String)> {
    let n = model.modes();
    let n1 = model.link1_modes();
    let mut out = Vec::new();
    for i in 0..2 {
        out.push((format!("theta_{}", i + 1), Signal::Theta(i), "rad", format!("joint {} angle", i + 1)));
    }
    for i in 0..2 {
        out.push((format!("theta_dot_{}", i + 1), Signal::ThetaDot(i), "rad/s", format!("joint {} rate", i + 1)));
    }
    let mode = |j: usize| if j < n1 { format!("link 1's mode {}", j + 1) } else { format!("link 2's mode {}", j - n1 + 1) };
    for j in 0..n {
        out.push((format!("q_{}", j + 1), Signal::Q(j), "m", format!("modal coordinate {} ({})", j + 1, mode(j))));
    }
    for j in 0..n {
        out.push((format!("q_dot_{}", j + 1), Signal::QDot(j), "m/s", format!("modal rate {} ({})", j + 1, mode(j))));
    }
    out.push(("tip_x".into(), Signal::Tip(0), "m", "tip position x in the base frame (joint 1 at the origin)".into()));
    out.push(("tip_y".into(), Signal::Tip(1), "m", "tip position y in the base frame".into()));
    out.push(("tip_deflection".into(), Signal::TipDeflection, "m", "tip deflection in link 2's rotating frame".into()));
    out.push(("strain_gauge_angle".into(), Signal::StrainGauge, "rad", "link 2's strain-gauge deflection angle".into()));
    if n1 > 0 {
        out.push((
            "link1_strain_gauge_angle".into(),
            Signal::Link1StrainGauge,
            "rad",
            "the flexible link 1's strain-gauge deflection angle".into(),
        ));
    }
    out.push(("normal_force".into(), Signal::NormalForce, "N", "normal contact force on the tip (0 off the surface)".into()));
    out.push(("in_contact".into(), Signal::InContact, "", "the tip touches the surface".into()));
    out
}

/// The variables of `part`'s unit for `scenario` (built model `model`): torques,
/// signals, parameters; value references unique.
pub fn variables(part: Part, scenario: &Scenario, model: &Model) -> Vec<Variable> {
    let (sig_causality, tau_causality) = match part {
        Part::Plant => (Causality::Output, Causality::Input),
        Part::Controller => (Causality::Input, Causality::Output),
    };
    let mut out = Vec::new();
    for i in 0..2 {
        let description = match part {
            Part::Plant => format!("joint {} torque, held over the step (zero-order hold)", i + 1),
            Part::Controller => format!("joint {} torque the law commands for the coming step", i + 1),
        };
        out.push(Variable {
            name: format!("tau_{}", i + 1),
            vr: VR_TORQUE + i as u32,
            causality: tau_causality,
            kind: Kind::Real,
            unit: "N.m",
            description,
            role: Role::Torque(i),
        });
    }
    for (k, (name, signal, unit, description)) in signals(model).into_iter().enumerate() {
        let kind = if signal == Signal::InContact { Kind::Boolean } else { Kind::Real };
        out.push(Variable {
            name,
            vr: VR_SIGNAL + k as u32,
            causality: sig_causality,
            kind,
            unit,
            description,
            role: Role::Signal(signal),
        });
    }
    let sections = toml::Value::try_from(&scenario.file).ok();
    let extra = match part {
        Part::Plant => PLANT_PARAMETERS,
        Part::Controller => CONTROLLER_PARAMETERS,
    };
    let mut k = 0;
    for (key, unit, description) in ARM_PARAMETERS.iter().chain(extra) {
        let Some(value) = sections.as_ref().and_then(|s| number_at(s, key)) else { continue };
        out.push(Variable {
            name: (*key).to_string(),
            vr: VR_PARAMETER + k,
            causality: Causality::Parameter,
            kind: Kind::Real,
            unit,
            description: format!("{description} (scenario key {key}; settable before initialisation ends)"),
            role: Role::Parameter { key: (*key).to_string(), value },
        });
        k += 1;
    }
    out
}

/// The number at dotted `key` in `root`, if there is one (a float, or an integer
/// read as one).
fn number_at(root: &toml::Value, key: &str) -> Option<f64> {
    let mut v = root;
    for part in key.split('.') {
        v = v.get(part)?;
    }
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}
