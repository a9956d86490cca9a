//! Validation of the scenario's values, one function per section: ranges, lengths
//! and the keys that go together, each error naming the file, the key, its line
//! and column and what would be valid. The `[controller]` table and each law's
//! own table check themselves ([`Settings`], implemented beside each type in
//! `control`); what needs the built model is in [`super::physics`].

use super::file::{ScenarioFile, ShapeKind};
use super::locate::Locator;
use super::{MAX_FRICTION, MAX_LOG_RATE_HZ, MIN_DT};
use crate::beam::{BeamParams, Boundary, MAX_MODES};
use crate::error::ScenarioError;
use crate::metrics::DEFAULT_DEFLECTION_WARN;
use crate::model::{ArmParams, Link1Beam, Link1Params};
use crate::reach;

/// A table of settings that checks its own values: a law's table
/// (`[controller.hybrid]`, ...) or `[controller]` itself.
pub trait Settings {
    /// Checks the values, `v` scoped to the table's key (so that `v.err("x", ..)`
    /// names `controller.hybrid.x`); `active` is true when `controller.kind`
    /// selects the law these settings belong to (a check such as "pd.press needs
    /// kp2 > 0" applies only then). The whole file is `v.file()`.
    fn validate(&self, v: &Validator, active: bool) -> Result<(), ScenarioError>;
}

/// Checks values at dotted keys of one scenario file and makes the errors,
/// located in the text. Scoped to a table ([`Validator::scope`]), it takes keys
/// relative to it.
#[derive(Clone, Debug)]
pub struct Validator<'a> {
    at: Locator<'a>,
    file: &'a ScenarioFile,
    /// The table's dotted key ("" at the root).
    prefix: String,
}

impl<'a> Validator<'a> {
    /// A validator of `file` parsed from the text `at` locates in.
    pub(crate) fn new(at: Locator<'a>, file: &'a ScenarioFile) -> Self {
        Self { at, file, prefix: String::new() }
    }

    /// The whole file, as written (for checks across sections).
    pub fn file(&self) -> &'a ScenarioFile {
        self.file
    }

    /// The validator of the table `table` inside this one's.
    pub fn scope(&self, table: &str) -> Validator<'a> {
        Validator { at: self.at, file: self.file, prefix: self.key(table) }
    }

    /// The validator of the whole file (keys from the root).
    pub fn root(&self) -> Validator<'a> {
        Validator { at: self.at, file: self.file, prefix: String::new() }
    }

    /// The dotted key of `name` in this table.
    pub fn key(&self, name: &str) -> String {
        if self.prefix.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.prefix)
        }
    }

    /// The error at `key` (in this table), located at its value in the text.
    pub fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        self.at.err(&self.key(key), message)
    }

    /// `v` finite and > 0.
    pub fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a finite number > 0, found {v}")))
        }
    }

    /// `v` finite and >= 0.
    pub fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a finite number >= 0, found {v}")))
        }
    }

    /// Every `(key, value)` finite and >= 0, in order.
    pub fn non_negative_each(&self, values: &[(&str, f64)]) -> Result<(), ScenarioError> {
        values.iter().try_for_each(|&(key, v)| self.non_negative(key, v))
    }

    /// Every value finite.
    pub fn finite(&self, key: &str, v: &[f64]) -> Result<(), ScenarioError> {
        match v.iter().find(|x| !x.is_finite()) {
            Some(x) => Err(self.err(key, format!("must hold finite numbers, found {x}"))),
            None => Ok(()),
        }
    }

    /// `want` finite values (`why` says what they are).
    pub fn length(&self, key: &str, v: &[f64], want: usize, why: &str) -> Result<(), ScenarioError> {
        if v.len() == want {
            self.finite(key, v)
        } else {
            Err(self.err(key, format!("must have {want} values ({why}), found {}", v.len())))
        }
    }

    /// `want` gains, finite and >= 0 (`why` says what they are).
    pub fn gains(&self, key: &str, v: &[f64], want: usize, why: &str) -> Result<(), ScenarioError> {
        self.length(key, v, want, why)?;
        if v.iter().any(|g| *g < 0.0) {
            return Err(self.err(key, format!("gains must be >= 0, found {v:?}")));
        }
        Ok(())
    }
}

/// Checks that each named field of a table is finite and >= 0, each key the
/// field's name in the validator's table: `non_negative_fields!(v, settings,
/// position_gain, velocity_gain)`.
#[macro_export]
macro_rules! non_negative_fields {
    ($v:expr, $table:expr, $($field:ident),+ $(,)?) => {
        $v.non_negative_each(&[$((stringify!($field), $table.$field)),+])
    };
}

/// Checks every section of `s` on its own and together; returns the arm's
/// parameters.
pub(super) fn validate(s: &ScenarioFile, v: &Validator) -> Result<ArmParams, ScenarioError> {
    if s.name.trim().is_empty() {
        return Err(v.err("name", "must be a non-empty string (it names the default log, `<name>.mcap`)"));
    }
    let arm = arm(s, v)?;
    surface(s, v)?;
    contact(s, v)?;
    s.controller.validate(&v.scope("controller"), true)?;
    actuator(s, v)?;
    if let Some(sensors) = &s.sensors {
        sensors.validate(&v.scope("sensors"), true)?;
    }
    initial(s, &arm, v)?;
    sim(s, v)?;
    Ok(arm)
}

/// `[arm]`, `[arm.link1]` and `[arm.link2]`: the arm's parameters.
fn arm(s: &ScenarioFile, v: &Validator) -> Result<ArmParams, ScenarioError> {
    let l1 = &s.arm.link1;
    let l2 = &s.arm.link2;
    let link1_beam = link1_beam(s, v)?;
    if link1_beam.is_some() {
        v.non_negative("arm.link1.mass", l1.mass)?;
    } else {
        v.positive("arm.link1.mass", l1.mass)?;
    }
    v.positive("arm.link1.length", l1.length)?;
    v.non_negative("arm.link1.inertia", l1.inertia)?;
    v.non_negative("arm.link1.tip_inertia", l1.tip_inertia)?;
    let com = l1.com.unwrap_or(0.5 * l1.length);
    v.non_negative("arm.link1.com", com)?;
    v.positive("arm.link2.length", l2.length)?;
    v.positive("arm.link2.density", l2.density)?;
    v.positive("arm.link2.area", l2.area)?;
    v.positive("arm.link2.area_moment", l2.area_moment)?;
    v.positive("arm.link2.youngs_modulus", l2.youngs_modulus)?;
    crate::non_negative_fields!(v.scope("arm.link2"), l2, tip_mass, tip_inertia, damping_ratio, hub_inertia, hub_mass, gauge_position)?;
    if l2.gauge_position >= l2.length {
        return Err(v.err(
            "arm.link2.gauge_position",
            format!("must be in [0, arm.link2.length = {}) m (from the clamp), found {}", l2.length, l2.gauge_position),
        ));
    }
    v.non_negative("arm.gravity", s.arm.gravity)?;
    for (key, values, what) in [
        ("arm.joint_damping", s.arm.joint_damping, "N m s/rad, viscous friction"),
        ("arm.joint_coulomb", s.arm.joint_coulomb, "N m, Coulomb friction"),
    ] {
        if let Some((i, b)) = values.iter().enumerate().find(|(_, b)| !(b.is_finite() && **b >= 0.0)) {
            return Err(v.err(
                key,
                format!("must be two finite values >= 0 ({what} at joints 1 and 2), found {b} at joint {}", i + 1),
            ));
        }
    }
    v.positive("arm.joint_coulomb_speed", s.arm.joint_coulomb_speed)?;
    if l2.modes < 1 || l2.modes > MAX_MODES as i64 {
        return Err(v.err("arm.link2.modes", format!("must be an integer in 1..={MAX_MODES}, found {}", l2.modes)));
    }
    if l2.geometric_stiffening && !l2.axial_shortening {
        // The tip kinematics (contact gap, its Jacobian) and gravity's potential
        // omit the axial shortening that the stiffened kinetic energy keeps: refuse
        // them rather than mix orders (docs/model.md, "Geometric stiffening").
        // With axial_shortening (which contains it) the model is whole.
        if s.surface.shape != ShapeKind::None {
            return Err(v.err(
                "arm.link2.geometric_stiffening",
                format!("= true needs surface.shape = \"none\" (free motion only: the contact kinematics omit the beam's axial shortening), found surface.shape = \"{}\"", s.surface.shape),
            ));
        }
        if s.arm.gravity != 0.0 {
            return Err(v.err(
                "arm.link2.geometric_stiffening",
                format!("= true needs arm.gravity = 0 (gravity's potential omits the beam's axial shortening), found arm.gravity = {}", s.arm.gravity),
            ));
        }
    }
    Ok(ArmParams {
        link1: Link1Params { mass: l1.mass, length: l1.length, inertia: l1.inertia, com },
        link2: BeamParams {
            length: l2.length,
            density: l2.density,
            area: l2.area,
            area_moment: l2.area_moment,
            youngs_modulus: l2.youngs_modulus,
            tip_mass: l2.tip_mass,
            tip_inertia: l2.tip_inertia,
            modes: l2.modes as usize,
            boundary: l2.boundary,
        },
        damping_ratio: l2.damping_ratio,
        hub_inertia: l2.hub_inertia,
        hub_mass: l2.hub_mass,
        link1_tip_inertia: s.arm.link1.tip_inertia,
        gravity: s.arm.gravity,
        joint_damping: s.arm.joint_damping,
        joint_coulomb: s.arm.joint_coulomb,
        joint_coulomb_speed: s.arm.joint_coulomb_speed,
        geometric_stiffening: l2.geometric_stiffening,
        axial_shortening: l2.axial_shortening,
        gauge_position: l2.gauge_position,
        link1_beam,
    })
}

/// The beam of a flexible link 1 (`arm.link1.modes` given), or None for the rigid
/// link; refuses beam keys without `modes` and what is not derived with it.
fn link1_beam(s: &ScenarioFile, v: &Validator) -> Result<Option<Link1Beam>, ScenarioError> {
    let l1 = &s.arm.link1;
    let beam_keys = [
        ("arm.link1.density", l1.density.is_some()),
        ("arm.link1.area", l1.area.is_some()),
        ("arm.link1.area_moment", l1.area_moment.is_some()),
        ("arm.link1.youngs_modulus", l1.youngs_modulus.is_some()),
        ("arm.link1.boundary", l1.boundary.is_some()),
        ("arm.link1.damping_ratio", l1.damping_ratio.is_some()),
        ("arm.link1.gauge_position", l1.gauge_position.is_some()),
        ("arm.link1.axial_shortening", l1.axial_shortening.is_some()),
    ];
    let Some(modes) = l1.modes else {
        if let Some((key, _)) = beam_keys.iter().find(|(_, given)| *given) {
            return Err(v.err(key, "is a key of a flexible link 1: give arm.link1.modes too (without it link 1 is rigid)"));
        }
        return Ok(None);
    };
    if modes < 1 || modes > MAX_MODES as i64 {
        return Err(v.err("arm.link1.modes", format!("must be an integer in 1..={MAX_MODES}, found {modes}")));
    }
    let need = |key: &str, x: Option<f64>| -> Result<f64, ScenarioError> {
        let x = x.ok_or_else(|| v.err(key, format!("is required with arm.link1.modes (link 1 is a beam): write {key} in [arm.link1]")))?;
        v.positive(key, x)?;
        Ok(x)
    };
    let density = need("arm.link1.density", l1.density)?;
    let area = need("arm.link1.area", l1.area)?;
    let area_moment = need("arm.link1.area_moment", l1.area_moment)?;
    let youngs_modulus = need("arm.link1.youngs_modulus", l1.youngs_modulus)?;
    let boundary = l1.boundary.unwrap_or(Boundary::ClampedMass);
    let damping_ratio = l1.damping_ratio.unwrap_or(0.0);
    v.non_negative("arm.link1.damping_ratio", damping_ratio)?;
    let gauge_position = l1.gauge_position.unwrap_or(0.0);
    v.non_negative("arm.link1.gauge_position", gauge_position)?;
    if gauge_position >= l1.length {
        return Err(v.err(
            "arm.link1.gauge_position",
            format!("must be in [0, arm.link1.length = {}) m (from the clamp), found {gauge_position}", l1.length),
        ));
    }
    let not_derived = |what: &str| v.err("arm.link1.modes", format!("a flexible link 1 is not derived with {what}; leave arm.link1.modes out (rigid link 1) or change that key"));
    if s.arm.link2.geometric_stiffening && !s.arm.link2.axial_shortening {
        return Err(not_derived(
            "arm.link2.geometric_stiffening = true alone (link 2's Southwell term without the rest of its shortening on a moving, turning base; \
             arm.link2.axial_shortening = true has it all)",
        ));
    }
    if s.arm.gravity != 0.0 {
        return Err(not_derived("arm.gravity > 0 (the beams' gravity potential)"));
    }
    if s.surface.shape != ShapeKind::None {
        return Err(not_derived(&format!(
            "a surface (surface.shape = \"{}\"; the contact stage's gap and constraint terms assume link 2's modes at a[2..]): use surface.shape = \"none\"",
            s.surface.shape
        )));
    }
    if s.controller.kind.is_hamiltonian() {
        return Err(not_derived(&format!(
            "controller.kind = \"{}\" (the paper's law is written for a rigid link 1): use \"none\" or \"external\" (the other laws need a surface)",
            s.controller.kind
        )));
    }
    let axial_shortening = l1.axial_shortening.unwrap_or(false);
    Ok(Some(Link1Beam {
        density,
        area,
        area_moment,
        youngs_modulus,
        modes: modes as usize,
        boundary,
        damping_ratio,
        gauge_position,
        axial_shortening,
    }))
}

/// `[surface]`: the shape's keys, and a surface the undeformed arm reaches.
fn surface(s: &ScenarioFile, v: &Validator) -> Result<(), ScenarioError> {
    let v = v.scope("surface");
    let sf = &s.surface;
    v.positive("radius", sf.radius)?;
    v.finite("center", &sf.center)?;
    if sf.shape == ShapeKind::Line {
        let point = sf.point.ok_or_else(|| {
            v.root().err("surface", "shape = \"line\" needs `point = [x, y]` (m, a point of the line) and `normal = [nx, ny]` (its outward normal)")
        })?;
        v.finite("point", &point)?;
        let normal =
            sf.normal.ok_or_else(|| v.root().err("surface", "shape = \"line\" needs `normal = [nx, ny]`, the line's outward normal"))?;
        v.finite("normal", &normal)?;
        let n = normal[0].hypot(normal[1]);
        if !(n.is_finite() && n > 1e-12) {
            return Err(v.err("normal", format!("must be a non-zero vector (any length; it is normalised), found {normal:?}")));
        }
        if point.iter().any(|x| x.abs() > 1e3) {
            return Err(v.err("point", format!("must lie within 1e3 m of joint 1, found {point:?}")));
        }
    } else {
        for (key, given) in [("point", sf.point.is_some()), ("normal", sf.normal.is_some())] {
            if given {
                return Err(v.err(key, format!("is a key of shape = \"line\" (this surface is shape = \"{}\")", sf.shape)));
            }
        }
        if sf.center.iter().any(|x| x.abs() > 1e3) {
            return Err(v.err("center", format!("must lie within 1e3 m of joint 1, found {:?}", sf.center)));
        }
    }
    if let Some(surface) = sf.surface() {
        // Reachable by the undeformed tip, away from the straight and folded elbow.
        let key = match sf.shape {
            ShapeKind::Line => "surface.point",
            _ if sf.center == [0.0, 0.0] => "surface.radius",
            _ => "surface",
        };
        let (l1, l2) = (s.arm.link1.length, s.arm.link2.length);
        reach::surface_reach(l1, l2, &surface).map_err(|e| v.root().err(key, e.to_string()))?;
    }
    Ok(())
}

/// `[contact]`: the contact law and the Coulomb coefficients.
fn contact(s: &ScenarioFile, v: &Validator) -> Result<(), ScenarioError> {
    let v = v.scope("contact");
    let ct = &s.contact;
    v.positive("stiffness", ct.stiffness)?;
    v.non_negative("damping", ct.damping)?;
    if !(0.0..=1.0).contains(&ct.restitution) {
        return Err(v.err("restitution", format!("must be in 0..=1, found {}", ct.restitution)));
    }
    for (key, mu) in [("friction_static", ct.friction_static), ("friction_kinetic", ct.friction_kinetic)] {
        if let Some(mu) = mu {
            if !(mu.is_finite() && (0.0..=MAX_FRICTION).contains(&mu)) {
                return Err(v.err(key, format!("must be a Coulomb coefficient in 0..={MAX_FRICTION}, found {mu}")));
            }
        }
    }
    let (mu_s, mu_k) = ct.friction();
    if mu_k > mu_s {
        return Err(v.err(
            "friction_kinetic",
            format!("must not exceed contact.friction_static ({mu_s}): kinetic friction is at most static friction, found {mu_k}"),
        ));
    }
    v.positive("friction_speed", ct.friction_speed)
}

/// `[actuator]`: two torque constants and two current limits, > 0.
fn actuator(s: &ScenarioFile, v: &Validator) -> Result<(), ScenarioError> {
    let Some(act) = &s.actuator else { return Ok(()) };
    let v = v.scope("actuator");
    for (key, x, what) in [("torque_constant", &act.torque_constant, "Kt1, Kt2 (N m/A)"), ("current_limit", &act.current_limit, "I1, I2 (A)")] {
        v.length(key, x, 2, what)?;
        if x.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(v.err(key, format!("must be finite and > 0, found {x:?}")));
        }
    }
    for (key, x, what) in [("rate_limit", &act.rate_limit, "r1, r2 (N m/s; 0 = none)"), ("bandwidth_hz", &act.bandwidth_hz, "f1, f2 (Hz; 0 = none)")] {
        v.length(key, x, 2, what)?;
        if x.iter().any(|x| *x < 0.0) {
            return Err(v.err(key, format!("must be finite and >= 0 (0 = none), found {x:?}")));
        }
    }
    crate::sensors::check_delay(&v, "delay_periods", act.delay_periods)?;
    let dynamic = act.delay_periods > 0 || act.rate_limit.iter().chain(&act.bandwidth_hz).any(|x| *x > 0.0);
    if dynamic && (s.free_running() || s.controller.rate_hz == 0.0) {
        return Err(v.root().err(
            "actuator",
            "delay_periods, rate_limit and bandwidth_hz need a sampled law (controller.rate_hz > 0 and controller.kind other than \"none\"): they act per control period",
        ));
    }
    Ok(())
}

/// `[initial]`: the lengths of the given values (omitted ones are zeros).
fn initial(s: &ScenarioFile, arm: &ArmParams, v: &Validator) -> Result<(), ScenarioError> {
    let v = v.scope("initial");
    let init = &s.initial;
    let n = arm.link2.modes;
    let n_all = n + arm.link1_beam.as_ref().map_or(0, |f| f.modes);
    let mode_why = match &arm.link1_beam {
        None => format!("one per mode: arm.link2.modes = {n}"),
        Some(f) => format!("one per mode, link 1's then link 2's: arm.link1.modes + arm.link2.modes = {} + {n}", f.modes),
    };
    for (key, x, want, why) in [
        ("theta", &init.theta, 2, "theta1, theta2"),
        ("theta_dot", &init.theta_dot, 2, "theta1, theta2"),
        ("q", &init.q, n_all, mode_why.as_str()),
        ("q_dot", &init.q_dot, n_all, mode_why.as_str()),
    ] {
        if let Some(x) = x {
            v.length(key, x, want, why)?;
        }
    }
    Ok(())
}

/// `[sim]`: duration, tolerances, steps and the log rate.
fn sim(s: &ScenarioFile, v: &Validator) -> Result<(), ScenarioError> {
    let v = v.scope("sim");
    let sim = &s.sim;
    v.positive("duration", sim.duration)?;
    for (key, x, lo, hi) in [("rtol", sim.rtol, 1e-14, 1e-1), ("atol", sim.atol, 1e-18, 1.0)] {
        if !(x.is_finite() && x >= lo && x <= hi) {
            return Err(v.err(key, format!("must be in {lo:e}..={hi:e}, found {x}")));
        }
    }
    // The step: at least the log's time resolution (1 ns), at most the control
    // period (the torques change at period boundaries; a longer fixed step would be
    // cut there anyway) and the duration.
    let rate = s.controller.rate_hz;
    let (dt_max, dt_limit) = if rate > 0.0 && 1.0 / rate < sim.duration {
        (1.0 / rate, format!("the control period 1 / controller.rate_hz = {} s", 1.0 / rate))
    } else {
        (sim.duration, format!("sim.duration = {} s", sim.duration))
    };
    let dt = sim.dt();
    if !(dt.is_finite() && dt >= MIN_DT && dt <= dt_max) {
        return Err(v.err("dt", format!("must be in {MIN_DT:e} s ..= {dt_limit}, found {dt}")));
    }
    // The largest adaptive step: any length the log's time resolution can tell
    // (a step longer than a control period is cut at the period's end anyway).
    if let Some(m) = sim.max_step {
        if !(m.is_finite() && m >= MIN_DT) {
            return Err(v.err(
                "max_step",
                format!("must be a finite step >= {MIN_DT:e} s (the largest step of the adaptive integrators; leave it out for the default), found {m}"),
            ));
        }
    }
    if !(sim.log_rate_hz.is_finite() && sim.log_rate_hz > 0.0 && sim.log_rate_hz <= MAX_LOG_RATE_HZ) {
        return Err(v.err("log_rate_hz", format!("must be in (0, {MAX_LOG_RATE_HZ:e}] Hz, found {}", sim.log_rate_hz)));
    }
    if let Some(w) = sim.deflection_warn {
        if !(w.is_finite() && w > 0.0) {
            return Err(v.err(
                "deflection_warn",
                format!("must be a finite ratio > 0 (the bound on the tip deflection over the link length; default {DEFAULT_DEFLECTION_WARN}), found {w}"),
            ));
        }
    }
    if sim.log_rate_hz * sim.duration < 1.0 {
        return Err(v.err(
            "log_rate_hz",
            format!(
                "must be >= 1 / sim.duration = {} Hz, so that the log has a sample after t = 0, found {}",
                1.0 / sim.duration,
                sim.log_rate_hz
            ),
        ));
    }
    Ok(())
}
