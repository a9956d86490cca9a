//! Scenario files: one TOML file is one experiment (format in `docs/scenario.md`).
//!
//! Parsing is strict: unknown keys, wrong types and out-of-range values are errors
//! that name the file, the dotted key, its line and column and what would be valid.
//!
//! The stages, one file each: [`file`](mod@file) (the file's tables as written, kinds as
//! enums), [`locate`] (where a key is in the text), [`validate`] (each section's
//! values; the controller's tables check themselves through [`Settings`]),
//! [`physics`] (what needs the built model) and [`experiment`] (the compiled
//! value a simulator is built from, [`Experiment`]).

pub mod experiment;
pub mod file;
pub mod locate;
pub(crate) mod messages;
pub mod physics;
pub mod validate;
#[cfg(test)]
mod tests;

pub use crate::control::{ArcRamp, ControllerKind, ControllerSettings, ElbowSetting, Ramp};
pub use experiment::{Actuator, Clock, Experiment, InitialState};
pub use file::{
    ActuatorSection, ArmSection, ContactModel, ContactSection, InitialSection, Link1Section, Link2Section, ScenarioFile,
    ShapeKind, SimSection, SurfaceSection, DEFAULT_DT, DEFAULT_FRICTION_SPEED,
};
pub use validate::{Settings, Validator};

use crate::error::ScenarioError;
use crate::model::Model;
use locate::{key_at, line_col, missing_field, table_prefix, Locator};
use serde::de::{self, Deserialize, Deserializer, Visitor};
use std::marker::PhantomData;
use std::path::Path;

/// A parsed and validated scenario: the file's contents as written, its text and
/// where it came from, and the experiment compiled from it.
///
/// The derived `PartialEq` compares every field (text and provenance included);
/// [`Scenario::same_experiment`] compares the contents alone.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The sections as written (defaults filled in).
    pub file: ScenarioFile,
    /// The TOML text it was parsed from: the file's text, or after
    /// [`Scenario::replace`] the text that replace wrote.
    pub text: String,
    /// The path it was read from, if any; kept by [`Scenario::replace`].
    pub path: Option<String>,
    /// The dotted keys set by [`Scenario::replace`] since the text was read, in the
    /// order first set (empty for [`Scenario::load`] and [`Scenario::parse`]). When
    /// not empty, `text` is generated, so errors name the source as
    /// [`replaced_source`] does and carry no line or column.
    pub replaced: Vec<String>,
    /// The experiment compiled from `file` when it was parsed: what a simulator is
    /// built from (a later change to `file` does not reach it; [`Scenario::replace`]
    /// makes a new scenario).
    pub experiment: Experiment,
}

/// Why serialising the sections cannot fail.
const PLAIN_VALUES: &str = "the sections hold strings, integers, floats and arrays only";

/// How errors name a scenario edited by [`Scenario::replace`]: its path (or
/// `<scenario>`) and the replaced keys, e.g.
/// `examples/choi1998.toml (replaced: surface.radius, controller.kind)`.
pub fn replaced_source(path: Option<&str>, keys: &[String]) -> String {
    format!("{} (replaced: {})", path.unwrap_or("<scenario>"), keys.join(", "))
}

impl Scenario {
    /// True when the run has no control periods: `controller.kind = "none"`
    /// (zero torque, nothing to sample), so that the integrator's steps are not cut
    /// at period boundaries and `Simulator::step` advances one integrator step.
    pub fn free_running(&self) -> bool {
        self.file.free_running()
    }

    /// The largest step of the adaptive integrators, s (infinite: unbounded):
    /// `sim.max_step` if set; else `sim.dt` if the file sets it (its meaning
    /// before `max_step` existed, kept so that old files run as they did); else
    /// the control period `1 / controller.rate_hz` with a sampled law, and
    /// unbounded without periods (`controller.kind = "none"`) or with a
    /// continuous-time law (whose periods of `sim.dt` cut the steps anyway).
    pub fn max_step(&self) -> f64 {
        self.file.max_step()
    }

    /// Reads and validates a scenario file: UTF-8 text of at most
    /// [`MAX_SCENARIO_BYTES`](crate::text_file::MAX_SCENARIO_BYTES)
    /// ([`crate::text_file::read_text`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = crate::text_file::read_text(path, crate::text_file::MAX_SCENARIO_BYTES).map_err(|e| {
            let (line, column) = e.location().unzip();
            ScenarioError { file: Some(name.clone()), key: None, line, column, message: e.to_string() }
        })?;
        Self::parse(&text, Some(name))
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(text: &str, file: Option<String>) -> Result<Self, ScenarioError> {
        Self::from_parts(text, file, Vec::new())
    }

    /// Rebuilds a scenario from its `text`, `path` and `replaced` keys (the fields
    /// that [`Scenario::parse`] and [`Scenario::replace`] set), without reading any
    /// file: what unpickling does. With `replaced` empty this is
    /// `Scenario::parse(text, path)`; otherwise errors are named as replace names
    /// them.
    pub fn from_parts(text: &str, path: Option<String>, replaced: Vec<String>) -> Result<Self, ScenarioError> {
        if replaced.is_empty() {
            return Self::parse_text(text, path);
        }
        let source = replaced_source(path.as_deref(), &replaced);
        let mut s = Self::parse_text(text, Some(source.clone())).map_err(|e| unlocated(e, &source))?;
        s.path = path;
        s.replaced = replaced;
        Ok(s)
    }

    /// A new scenario with the values at dotted keys replaced, validated as a file
    /// would be; `self` is unchanged.
    ///
    /// Each edit `(key, value)` sets the key to the value: `"surface.radius"` to a
    /// number, `"controller.theta1_desired"` to a whole table (which replaces the
    /// table: keys not in it take their defaults), creating the tables on the way.
    /// Edits apply in order. The keys are dotted names as in `docs/scenario.md`
    /// (no quoted parts). The new scenario's `text` is the current text with the
    /// edits applied, written anew (comments dropped, keys sorted); `path` stays.
    /// With no edits, a clone.
    ///
    /// Errors (an unknown key, a wrong type, an out-of-range or non-finite value, a
    /// key inside a value that is not a table) carry the message a file would get,
    /// with `file` = [`replaced_source`] and no line or column.
    ///
    /// ```
    /// # use flexarm_core::Scenario;
    /// let sc = Scenario::load("../../examples/choi1998.toml").unwrap();
    /// let edited = sc.replace(&[("sim.duration".into(), toml::Value::Float(0.5))]).unwrap();
    /// assert_eq!(edited.file.sim.duration, 0.5);
    /// assert_eq!(sc.file.sim.duration, 15.0);
    /// let e = sc.replace(&[("surface.radius".into(), toml::Value::Integer(-1))]).unwrap_err();
    /// assert_eq!(
    ///     e.to_string(),
    ///     "../../examples/choi1998.toml (replaced: surface.radius): key `surface.radius`: \
    ///      must be a finite number > 0, found -1"
    /// );
    /// ```
    pub fn replace(&self, edits: &[(String, toml::Value)]) -> Result<Scenario, ScenarioError> {
        if edits.is_empty() {
            return Ok(self.clone());
        }
        let mut replaced = self.replaced.clone();
        for (key, _) in edits {
            if !replaced.contains(key) {
                replaced.push(key.clone());
            }
        }
        let source = replaced_source(self.path.as_deref(), &replaced);
        // The text parsed before, so a table; the error is for form's sake.
        let mut root: toml::Table = self.text.parse().map_err(|e: toml::de::Error| ScenarioError {
            file: Some(source.clone()),
            key: None,
            line: None,
            column: None,
            message: format!("cannot re-read the scenario text: {}", e.message()),
        })?;
        for (key, value) in edits {
            set_dotted(&mut root, key, value.clone()).map_err(|message| ScenarioError {
                file: Some(source.clone()),
                key: Some(key.clone()),
                line: None,
                column: None,
                message,
            })?;
        }
        let text = toml::to_string(&root).map_err(|e| ScenarioError {
            file: Some(source.clone()),
            key: None,
            line: None,
            column: None,
            message: format!("cannot write the edited scenario as TOML: {e}"),
        })?;
        Self::from_parts(&text, self.path.clone(), replaced)
    }

    /// The error [`Scenario::replace`] gives for edit `key` when its value is
    /// refused before any parsing (a value with no TOML form): named after `self`
    /// and all the edit `keys`, as replace names it.
    pub fn replace_error(&self, keys: &[String], key: &str, message: impl Into<String>) -> ScenarioError {
        let mut replaced = self.replaced.clone();
        for k in keys {
            if !replaced.contains(k) {
                replaced.push(k.clone());
            }
        }
        ScenarioError {
            file: Some(replaced_source(self.path.as_deref(), &replaced)),
            key: Some(key.to_string()),
            line: None,
            column: None,
            message: message.into(),
        }
    }

    /// The sections with every optional key filled in with the value the model
    /// uses: `arm.link1.com` = length / 2, `initial.theta` and `initial.theta_dot`
    /// = [0, 0], `initial.q` and `initial.q_dot` = n zeros.
    pub fn resolved_file(&self) -> ScenarioFile {
        let mut f = self.file.clone();
        let n = self.modes();
        let arm = &self.experiment.arm;
        f.arm.link1.com = Some(arm.link1.com);
        if let Some(fb) = &arm.link1_beam {
            f.arm.link1.boundary = Some(fb.boundary);
            f.arm.link1.damping_ratio = Some(fb.damping_ratio);
            f.arm.link1.gauge_position = Some(fb.gauge_position);
        }
        let init = &mut f.initial;
        init.theta.get_or_insert_with(|| vec![0.0; 2]);
        init.theta_dot.get_or_insert_with(|| vec![0.0; 2]);
        init.q.get_or_insert_with(|| vec![0.0; n]);
        init.q_dot.get_or_insert_with(|| vec![0.0; n]);
        f
    }

    /// True when both describe the same experiment: equal [`Scenario::resolved_file`]s
    /// (so `com` left out equals `com = length / 2`). Text, path and `replaced` are
    /// not compared.
    pub fn same_experiment(&self, other: &Scenario) -> bool {
        self.resolved_file() == other.resolved_file()
    }

    /// [`Scenario::resolved_file`] as TOML text: every section and key, defaults
    /// filled in. [`Scenario::parse`] reads it back into the same experiment, float
    /// for float.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.resolved_file()).expect(PLAIN_VALUES)
    }

    /// [`Scenario::resolved_file`] as a TOML table (keys sorted).
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self.resolved_file()).expect(PLAIN_VALUES)
    }

    /// [`Scenario::parse`]'s work, `file` naming the text in errors and stored as
    /// the path.
    fn parse_text(text: &str, file: Option<String>) -> Result<Self, ScenarioError> {
        let raw: ScenarioFile = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unzip();
            // serde's type names in plain words.
            let mut message = e
                .message()
                .trim()
                .replace("expected f64", "expected a number")
                .replace("expected i64", "expected an integer");
            let mut key = e.span().and_then(|s| key_at(text, s.start));
            if toml::de::DeTable::parse(text).is_err() {
                // Not TOML at all: no key to speak of, the syntax explained.
                return ScenarioError { file: file.clone(), key: None, line, column, message: messages::syntax(&message) };
            }

            // A missing key is reported at its table: name the key itself.
            if let Some(missing) = missing_field(&message) {
                // The root table's span is empty; another table's is its header.
                let root = e.span().is_none_or(|s| s.is_empty());
                let table = match key.as_deref() {
                    Some(k) if !root => table_prefix(text, k),
                    _ => String::new(),
                };
                key = Some(if table.is_empty() { missing.to_string() } else { format!("{table}.{missing}") });
                let place = if table.is_empty() { "at the top of the file".to_string() } else { format!("in [{table}]") };
                message = format!("missing key `{missing}`: a required key, write it {place}");
            }
            // A section written as something else than a table ([`table`]).
            let found = message.strip_prefix(NOT_A_TABLE).map(str::to_string).or_else(|| {
                message.contains(TOML_DATETIME).then(|| "datetime".to_string())
            });
            match (found, key.as_deref()) {
                (Some(found), Some(k)) => message = format!("must be a table ([{k}] or {{ ... }}), found {found}"),
                _ => message = messages::deserialize(&message, key.as_deref()),
            }
            ScenarioError { file: file.clone(), key, line, column, message }
        })?;
        let v = Validator::new(Locator { text, file: &file }, &raw);
        let arm = validate::validate(&raw, &v)?;
        physics::check_physics(&raw, &arm, &v)?;
        let experiment = experiment::compile(&raw, arm);
        Ok(Self { file: raw, text: text.to_string(), path: file, replaced: Vec::new(), experiment })
    }

    /// Builds the model of the arm.
    pub fn model(&self) -> Result<Model, ScenarioError> {
        Model::new(self.experiment.arm.clone()).map_err(|e| ScenarioError {
            file: self.path.clone(),
            key: None,
            line: None,
            column: None,
            message: e.to_string(),
        })
    }

    /// Checks that the whole log of a run fits the in-memory limit,
    /// `sim.duration * sim.log_rate_hz` at most [`MAX_LOG_SAMPLES`]: for the callers
    /// that keep every row (Python's `Simulator`, `flexarm compare`). `flexarm run`
    /// streams its log to the file and has no such limit.
    pub fn check_log_fits_in_memory(&self) -> Result<(), ScenarioError> {
        let sim = &self.file.sim;
        let samples = sim.log_rate_hz * sim.duration;
        if samples > MAX_LOG_SAMPLES {
            return Err(self.error_at(
                "sim.log_rate_hz",
                format!(
                    "sim.duration * sim.log_rate_hz = {samples:e} log samples, more than the {MAX_LOG_SAMPLES:e} \
                     an in-memory log may hold (each sample is kept in memory; `flexarm run` streams its log \
                     and has no such limit): use a log rate <= {} Hz or a shorter duration",
                    MAX_LOG_SAMPLES / sim.duration
                ),
            ));
        }
        Ok(())
    }

    /// Number of modal coordinates n: link 1's modes (0 when rigid) plus link 2's,
    /// the length of `initial.q`.
    pub fn modes(&self) -> usize {
        let arm = &self.experiment.arm;
        arm.link2.modes + arm.link1_beam.as_ref().map_or(0, |f| f.modes)
    }

    /// Initial state `(a, a_dot)`, each of length 2 + n.
    pub fn initial_state(&self) -> (Vec<f64>, Vec<f64>) {
        experiment::initial_state(&self.file.initial, self.modes())
    }

    /// The error for `key`, located in the text; after [`Scenario::replace`] named
    /// as replace names its errors, with no line or column (the text is generated).
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        let e = Locator { text: &self.text, file: &self.path }.err(key, message);
        if self.replaced.is_empty() {
            e
        } else {
            unlocated(e, &replaced_source(self.path.as_deref(), &self.replaced))
        }
    }
}

/// `e` named after `source`, without a line or column: for errors in generated text.
fn unlocated(e: ScenarioError, source: &str) -> ScenarioError {
    ScenarioError { file: Some(source.to_string()), line: None, column: None, ..e }
}

/// Sets dotted `key` of `root` to `value`, creating the tables on the way. The
/// error says why the key cannot be set.
fn set_dotted(root: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("is not a dotted key: write names joined by single dots, e.g. `surface.radius`".into());
    }
    let (last, parents) = parts.split_last().expect("split gives at least one part");
    let mut table = root;
    for (i, part) in parents.iter().enumerate() {
        match table.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())) {
            toml::Value::Table(t) => table = t,
            other => {
                let parent = parts[..=i].join(".");
                return Err(format!(
                    "`{parent}` holds {}, not a table, so no key can be set inside it; replace `{parent}` itself",
                    article(other.type_str())
                ));
            }
        }
    }
    table.insert(last.to_string(), value);
    Ok(())
}

/// "a string", "an integer": a TOML type name with its article.
fn article(type_name: &str) -> String {
    let an = type_name.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {type_name}", if an { "an" } else { "a" })
}


impl Scenario {
    /// The arc-length reference `(offset, rate)` of `controller.arc_length_desired`
    /// (m, m/s), its absent offset resolved to the arc length of the initial tip's
    /// foot on the surface; `None` without a surface.
    pub fn arc_length_reference(&self) -> Option<(f64, f64)> {
        let surface = self.file.surface.surface()?;
        let r = &self.file.controller.arc_length_desired;
        let offset = match r.offset {
            Some(o) => o,
            None => {
                let model = self.model().ok()?;
                let (a, _) = self.initial_state();
                surface.arc_length(model.tip_position(&a))
            }
        };
        Some((offset, r.rate))
    }
}


/// Why `controller.kind = "external"` refuses `controller.rate_hz = 0`.
pub const EXTERNAL_NEEDS_RATE: &str = "must be > 0 for controller.kind = \"external\": the caller's torques are \
     held one control period each (zero-order hold), and a rate of 0 (continuous time) has no periods";

/// Smallest `sim.dt`, s: the resolution of MCAP log time (integer nanoseconds).
pub const MIN_DT: f64 = 1e-9;
/// Largest `sim.log_rate_hz`, Hz.
pub const MAX_LOG_RATE_HZ: f64 = 1e6;
/// Largest number of log samples, `sim.duration * sim.log_rate_hz`, of a log kept
/// whole in memory (about 250 bytes a sample with 2 modes): Python's `Simulator`
/// and `flexarm compare` ([`Scenario::check_log_fits_in_memory`]); `flexarm run`
/// streams its log and has no limit.
pub const MAX_LOG_SAMPLES: f64 = 1e7;
/// Largest |theta1_desired.offset| (rad) and |theta1_desired.rate| (rad/s).
pub const MAX_REFERENCE: f64 = 1e3;

/// Bound on |controller.surface_error|, m (exclusive).
pub const MAX_SURFACE_ERROR: f64 = 0.1;
/// Largest Coulomb coefficient `contact.friction_static` / `friction_kinetic` accepts.
pub const MAX_FRICTION: f64 = 10.0;
/// Distance of the initial tip from the surface within which it counts as on the
/// surface (in contact) rather than penetrating it, m.
pub const ON_SURFACE_TOL: f64 = 1e-9;

/// The message of a section written as something else than a table, before
/// [`Scenario::parse`] names the key in it: `must be a table ([key] or { ... }),
/// found array`.
const NOT_A_TABLE: &str = "must be a table, found ";
/// The field through which toml hands a datetime to a table's deserializer.
const TOML_DATETIME: &str = "$__toml_private_datetime";

/// Deserializes a section (`deserialize_with = "table"` on the field that holds
/// it), refusing a value of any other type: serde would otherwise take a table's
/// fields from an array by position (`sim = [0.001]` as `sim.duration = 0.001`;
/// found by the property test).
pub fn table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
    struct TableVisitor<T>(PhantomData<T>);
    impl<'de, T: Deserialize<'de>> Visitor<'de> for TableVisitor<T> {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a table")
        }
        fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(de::value::MapAccessDeserializer::new(map))
        }
        fn visit_seq<A: de::SeqAccess<'de>>(self, _: A) -> Result<T, A::Error> {
            Err(de::Error::custom(format!("{NOT_A_TABLE}array")))
        }
        fn visit_str<E: de::Error>(self, _: &str) -> Result<T, E> {
            Err(E::custom(format!("{NOT_A_TABLE}string")))
        }
        fn visit_i64<E: de::Error>(self, _: i64) -> Result<T, E> {
            Err(E::custom(format!("{NOT_A_TABLE}integer")))
        }
        fn visit_u64<E: de::Error>(self, _: u64) -> Result<T, E> {
            Err(E::custom(format!("{NOT_A_TABLE}integer")))
        }
        fn visit_f64<E: de::Error>(self, _: f64) -> Result<T, E> {
            Err(E::custom(format!("{NOT_A_TABLE}float")))
        }
        fn visit_bool<E: de::Error>(self, _: bool) -> Result<T, E> {
            Err(E::custom(format!("{NOT_A_TABLE}boolean")))
        }
    }
    d.deserialize_map(TableVisitor(PhantomData))
}

/// [`table`] for an optional section (with `default` for its absence).
pub fn table_opt<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    table(d).map(Some)
}
