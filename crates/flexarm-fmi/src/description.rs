//! The model description (`modelDescription.xml`, FMI 2.0 co-simulation) of a
//! unit, from the scenario and the variable table ([`crate::variables`]).

use crate::variables::{variables, Causality, Kind, Part, Role, Variable, UNITS};
use flexarm_core::{Model, Scenario};
use std::fmt::Write as _;

/// The generation tool named in the description.
pub const GENERATION_TOOL: &str = concat!("flexarm ", env!("CARGO_PKG_VERSION"));

/// What the description is made from.
#[derive(Clone, Debug)]
pub struct Description {
    pub part: Part,
    /// The unit's GUID (`{8-4-4-4-12}` hex), a digest of the scenario text, the part
    /// and the tool's version: the same inputs give the same FMU.
    pub guid: String,
    pub variables: Vec<Variable>,
    pub model_name: String,
    pub start: f64,
    pub stop: f64,
    pub step: f64,
}

impl Description {
    /// The description of `part`'s unit for `scenario` (model `model`).
    pub fn new(part: Part, scenario: &Scenario, model: &Model) -> Self {
        let ex = &scenario.experiment;
        Self {
            part,
            guid: guid(&[part.name().as_bytes(), scenario.text.as_bytes(), GENERATION_TOOL.as_bytes()]),
            variables: variables(part, scenario, model),
            model_name: format!("{} ({})", scenario.file.name, part.name()),
            start: 0.0,
            stop: ex.clock.duration,
            step: ex.clock.period,
        }
    }

    /// The XML text.
    pub fn xml(&self) -> String {
        let mut x = String::new();
        let w = &mut x;
        let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let what = match self.part {
            Part::Plant => "the flexible two-link arm in contact (flexarm's plant): joint torques in, the sensor sample out",
            Part::Controller => "flexarm's control law: the sensor sample in, joint torques out (direct feedthrough)",
        };
        let _ = writeln!(
            w,
            r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="{}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
            esc(&self.model_name),
            self.guid,
            esc(what),
            esc(GENERATION_TOOL)
        );
        // Fixed steps of the control period only; no state get/set, no
        // derivatives, no interpolation of inputs.
        let _ = writeln!(
            w,
            r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#,
            self.part.model_identifier()
        );
        let used: Vec<&str> = UNITS.iter().map(|u| u.0).filter(|u| self.variables.iter().any(|v| v.unit == *u)).collect();
        let _ = writeln!(w, "  <UnitDefinitions>");
        for (name, e) in UNITS.iter().filter(|u| used.contains(&u.0)) {
            let names = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];
            let mut attrs = String::new();
            for (n, p) in names.iter().zip(e) {
                if *p != 0 {
                    let _ = write!(attrs, r#" {n}="{p}""#);
                }
            }
            let _ = writeln!(w, r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#, esc(name));
        }
        let _ = writeln!(w, "  </UnitDefinitions>");
        let _ = writeln!(w, r#"  <LogCategories>"#);
        let _ = writeln!(w, r#"    <Category name="logStatusError" description="errors: bad calls, bad inputs, a failed step"/>"#);
        let _ = writeln!(w, r#"    <Category name="logAll" description="every message, the informational ones included"/>"#);
        let _ = writeln!(w, r#"  </LogCategories>"#);
        let _ = writeln!(w, r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#, num(self.start), num(self.stop), num(self.step));
        let _ = writeln!(w, "  <ModelVariables>");
        for (i, v) in self.variables.iter().enumerate() {
            // The torques are held over the step (zero-order hold) and the contact
            // flag is a switch: discrete (a master such as FMPy then holds a torque
            // table's rows rather than interpolating them); the sampled signals are
            // continuous in time.
            let held = v.kind == Kind::Boolean || matches!(v.role, Role::Torque(_));
            let variability = if held { "discrete" } else { "continuous" };
            let (causality, variability, initial) = match v.causality {
                Causality::Input => ("input", variability, ""),
                Causality::Output => ("output", variability, ""),
                Causality::Parameter => ("parameter", "fixed", r#" initial="exact""#),
            };
            let _ = writeln!(
                w,
                r#"    <!-- {} --><ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}"{initial}>"#,
                i + 1,
                esc(&v.name),
                v.vr,
                esc(&v.description),
            );
            let start = match (&v.causality, &v.role) {
                (Causality::Output, _) => None,
                (_, Role::Parameter { value, .. }) => Some(*value),
                _ => Some(0.0),
            };
            match v.kind {
                Kind::Real => {
                    let unit = if v.unit.is_empty() { String::new() } else { format!(r#" unit="{}""#, esc(v.unit)) };
                    let start = start.map_or(String::new(), |s| format!(r#" start="{}""#, num(s)));
                    let _ = writeln!(w, "      <Real{unit}{start}/>");
                }
                Kind::Boolean => {
                    let start = start.map_or(String::new(), |_| r#" start="false""#.to_string());
                    let _ = writeln!(w, "      <Boolean{start}/>");
                }
            }
            let _ = writeln!(w, "    </ScalarVariable>");
        }
        let _ = writeln!(w, "  </ModelVariables>");
        // The controller's outputs depend on its inputs at the same point (direct
        // feedthrough); the plant's outputs at a point do not depend on the torques
        // set there (they act over the coming step): no dependencies.
        let index = |c: Causality| -> Vec<usize> {
            self.variables.iter().enumerate().filter(|(_, v)| v.causality == c).map(|(i, _)| i + 1).collect()
        };
        let outputs = index(Causality::Output);
        let deps = match self.part {
            Part::Plant => String::new(),
            Part::Controller => index(Causality::Input).iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" "),
        };
        let _ = writeln!(w, "  <ModelStructure>");
        let _ = writeln!(w, "    <Outputs>");
        for i in &outputs {
            let _ = writeln!(w, r#"      <Unknown index="{i}" dependencies="{deps}"/>"#);
        }
        let _ = writeln!(w, "    </Outputs>");
        let _ = writeln!(w, "    <InitialUnknowns>");
        for i in &outputs {
            let _ = writeln!(w, r#"      <Unknown index="{i}" dependencies="{deps}"/>"#);
        }
        let _ = writeln!(w, "    </InitialUnknowns>");
        let _ = writeln!(w, "  </ModelStructure>");
        let _ = writeln!(w, "</fmiModelDescription>");
        x
    }
}

/// A number as XML text: the shortest form that reads back to the same f64.
fn num(x: f64) -> String {
    format!("{x:?}")
}

/// Text escaped for an XML attribute.
fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 => {
                let _ = write!(o, "&#{};", c as u32);
            }
            c => o.push(c),
        }
    }
    o
}

/// A GUID-shaped digest of `parts` (two FNV-1a 64-bit hashes with different
/// offsets): stable across runs and machines, so an FMU rebuilt from the same
/// scenario is the same file.
pub fn guid(parts: &[&[u8]]) -> String {
    let hash = |offset: u64| {
        let mut h = offset;
        for p in parts {
            for b in p.iter().chain(&[0xff]) {
                h ^= u64::from(*b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        h
    };
    let (a, b) = (hash(0xcbf2_9ce4_8422_2325), hash(0x6c62_272e_07bb_0142));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn paper() -> Scenario {
        Scenario::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/choi1998.toml")).unwrap()
    }

    /// The element names opened and closed in `xml`, checked to nest.
    fn check_well_formed(xml: &str) {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = xml;
        while let Some(i) = rest.find('<') {
            rest = &rest[i + 1..];
            let end = rest.find('>').expect("an unclosed tag");
            let tag = &rest[..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with("!--") {
                assert!(tag.ends_with('?') || tag.ends_with("--"), "bad tag <{tag}>");
                continue;
            }
            assert_eq!(tag.matches('"').count() % 2, 0, "unbalanced quotes in <{tag}>");
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(stack.pop().as_deref(), Some(name), "</{name}> closes another element");
            } else if !tag.ends_with('/') {
                stack.push(tag.split_whitespace().next().unwrap().to_string());
            }
        }
        assert!(stack.is_empty(), "unclosed elements {stack:?}");
    }

    #[test]
    fn both_units_are_well_formed_with_unique_value_references() {
        let sc = paper();
        let model = sc.model().unwrap();
        for part in [Part::Plant, Part::Controller] {
            let d = Description::new(part, &sc, &model);
            let xml = d.xml();
            check_well_formed(&xml);
            let vrs: HashSet<u32> = d.variables.iter().map(|v| v.vr).collect();
            assert_eq!(vrs.len(), d.variables.len(), "{part:?}: value references not unique");
            let names: HashSet<&str> = d.variables.iter().map(|v| v.name.as_str()).collect();
            assert_eq!(names.len(), d.variables.len(), "{part:?}: names not unique");
            assert!(xml.contains(r#"stepSize="0.001""#) && xml.contains(r#"stopTime="15.0""#), "{xml}");
            assert!(xml.contains(&format!(r#"modelIdentifier="{}""#, part.model_identifier())));
        }
    }

    #[test]
    fn the_issues_signals_are_declared_with_their_causality() {
        let sc = paper();
        let model = sc.model().unwrap();
        let plant = Description::new(Part::Plant, &sc, &model);
        let controller = Description::new(Part::Controller, &sc, &model);
        let names = [
            "theta_1", "theta_2", "theta_dot_1", "theta_dot_2", "strain_gauge_angle", "tip_x", "tip_y", "normal_force",
            "in_contact", "q_1", "q_2", "q_dot_1", "q_dot_2",
        ];
        for name in names {
            let p = plant.variables.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("plant: no {name}"));
            let c = controller.variables.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("controller: no {name}"));
            assert_eq!((p.causality, c.causality), (Causality::Output, Causality::Input), "{name}");
            assert_eq!(p.vr, c.vr, "{name}: the two units' references differ");
        }
        for name in ["tau_1", "tau_2"] {
            let p = plant.variables.iter().find(|v| v.name == name).unwrap();
            let c = controller.variables.iter().find(|v| v.name == name).unwrap();
            assert_eq!((p.causality, c.causality, p.unit), (Causality::Input, Causality::Output, "N.m"));
        }
        // A rigid link 1: no link-1 gauge.
        assert!(!plant.variables.iter().any(|v| v.name == "link1_strain_gauge_angle"));
        // The controller's outputs depend on every input; the plant's on none.
        let cx = controller.xml();
        let inputs = controller.variables.iter().filter(|v| v.causality == Causality::Input).count();
        let deps = cx.split("<Outputs>").nth(1).unwrap().split("dependencies=\"").nth(1).unwrap().split('"').next().unwrap();
        assert_eq!(deps.split(' ').count(), inputs);
        assert!(plant.xml().contains(r#"dependencies="""#));
        // Parameters carry the scenario's value and a unit.
        let e = plant.variables.iter().find(|v| v.name == "arm.link2.youngs_modulus").unwrap();
        assert_eq!((e.unit, &e.role), ("Pa", &Role::Parameter { key: "arm.link2.youngs_modulus".into(), value: 70.0e9 }));
    }

    #[test]
    fn the_guid_follows_the_scenario_and_the_part() {
        let sc = paper();
        let model = sc.model().unwrap();
        let a = Description::new(Part::Plant, &sc, &model).guid;
        assert_eq!(a, Description::new(Part::Plant, &sc, &model).guid);
        assert_ne!(a, Description::new(Part::Controller, &sc, &model).guid);
        assert_eq!(a.len(), 38);
        assert_eq!(esc("a<\"b\">&"), "a&lt;&quot;b&quot;&gt;&amp;");
    }
}
