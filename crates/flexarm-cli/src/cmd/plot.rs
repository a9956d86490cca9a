//! `flexarm plot LOG.mcap [-o DIR]`: PNG figures of a run's log, after the figures of
//! Choi, Lee and Thompson (1998):
//!
//! | file | shows | paper |
//! | --- | --- | --- |
//! | `joint_angles.png` | theta1, theta2 (rad) and their references theta* vs t, two panels | Fig. 3 |
//! | `tip_path.png` | tip path X-Y (m) and the surface (a circle about its centre, a line clipped to the window), equal axis scales | Fig. 4a |
//! | `contact_force.png` | normal force (N); lambda1 and lambda1* (N m in the joint form, N in the cartesian one); lambda2 and lambda2* (N m s, N s) unless both are zero throughout (a legend note then) vs t; a lambda1 that is the normal force to the bit shares its panel | Fig. 4b |
//! | `tip_deflection.png` | tip deflection (mm) vs t | Fig. 5 |
//! | `torques.png` | tau1, tau2 (N m) vs t, two panels | Fig. 6 |
//! | `radius_error.png` | circles: tip radius minus surface radius, \|tip - c\| - R (mm) vs t; its magnitude from the contact phase on, log axis | |
//! | `gap.png` | every surface: the gap, the tip's signed distance from the surface (mm) vs t; its magnitude from the contact phase on, log axis | |
//! | `friction.png` | with friction: tangential force and +-mu Fn (N); slip speed (m/s) vs t | |
//! | `energy.png` | free Hamiltonian (J) vs t | |
//! | `energy_balance.png` | H - H0, the torque work, the energy dissipated (and stored in a compliant surface) (J); the balance's residual (J) vs t | |
//!
//! A dashed vertical line marks the switch from approach to contact (the first row
//! whose phase is "contact"). `contact_force.png`, `radius_error.png`, `gap.png` and
//! `friction.png` need the signals they show: without a controller (every phase
//! "free") and without a surface (no `/arm/contact` channel) they are not drawn, nor
//! `radius_error.png` on a line (no radius there: `gap.png` is its measure on every
//! shape), nor `friction.png` for a frictionless scenario whose tangential force is
//! zero throughout; a note says so on stderr. The references theta* and lambda* are
//! drawn only with a controller.
//!
//! The contact phase starts at the controller's switch or, without a controller, at
//! the first touch. Dashed lines are references and bounds, and their legend swatches
//! are dashed; a legend goes where it hides no curve (panel.rs).
//!
//! The figures are drawn into memory by plotters and encoded by png; text uses the
//! DejaVu Sans font compiled into the binary, so no system font is needed, set glyph
//! by glyph by flexarm (text.rs: plotters' own text misplaces glyphs).

use crate::error::CliError;
use crate::log_file::{self, LogFile};
use crate::output;
use flexarm_core::constraint::{Region, Surface};
use flexarm_core::sim::{Log, Phase};
use flexarm_core::Scenario;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

pub(crate) mod panel;
mod text;
use panel::{Axes, Entry, Line, Occupancy, Scale, Stroke, Swatch, YAxis, DASHED, DESC_SIZE, LABEL_SIZE, MARKER};
pub(crate) use text::Typeset;

/// Arguments of `flexarm plot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MCAP log written by `flexarm run`.
    pub log: PathBuf,
    /// Directory for the figures, created if missing [default: `<log stem>-plots/`
    /// next to the log].
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: Option<PathBuf>,
}

/// Size of a figure of one or two time panels, px.
const TIME_FIGURE: (u32, u32) = (1000, 750);
/// Size of the tip-path figure, px.
const PATH_FIGURE: (u32, u32) = (850, 850);
pub(crate) const FONT: &str = "sans-serif";
/// Colours of the first, second, ... signal of a panel, and of its reference.
const COLOURS: [RGBColor; 4] = [RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(148, 103, 189), RGBColor(140, 86, 75)];
const REFERENCE: RGBColor = RGBColor(214, 39, 40);
const SWITCH: RGBColor = RGBColor(90, 90, 90);
/// Colour of the surface in `tip_path.png` (a shade no other curve uses, so that the
/// tests can find it).
pub(crate) const SURFACE: RGBColor = RGBColor(255, 127, 14);

/// Vertices of a closed surface in `tip_path.png` (one a degree on a circle; an open
/// surface is sampled as finely, a line is its two ends).
const SURFACE_VERTICES: usize = 360;

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let file = log_file::read(&args.log)?;
    let name = args.log.display().to_string();
    if file.log.is_empty() {
        return Err(CliError::Input(format!("{name}: the log holds no samples to plot")));
    }
    let scenario = scenario_of(&file, &name);
    let dir = match &args.output {
        Some(d) => d.clone(),
        None => default_dir(&args.log),
    };
    std::fs::create_dir_all(&dir)
        .map_err(|e| CliError::Input(format!("{}: cannot create the directory for the figures: {e}", dir.display())))?;

    let figures = Figures::new(&file, scenario.as_ref());
    for note in figures.skipped() {
        output::note(&note);
    }
    let written = write_figures(&figures, &dir)?;
    let lines: Vec<String> = written.iter().map(|(p, bytes)| format!("{} ({bytes} bytes)\n", p.display())).collect();
    output::print(&lines.concat())
}

/// Draws every figure of `figures` into `dir` (which exists); returns the files
/// written and their sizes, bytes.
fn write_figures(figures: &Figures, dir: &Path) -> Result<Vec<(PathBuf, usize)>, CliError> {
    register_font();
    let mut written = Vec::new();
    for (file_name, figure) in figures.list() {
        let path = dir.join(file_name);
        let fail = |what: &str, e: String| CliError::Output(std::io::Error::other(format!("{}: cannot {what} the figure: {e}", path.display())));
        let (w, h) = figure.size();
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        figure.draw(figures, Typeset(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area()).map_err(|e| fail("draw", e))?;
        let png = encode_png(&rgb, (w, h)).map_err(|e| fail("encode", e.to_string()))?;
        std::fs::write(&path, &png)
            .map_err(|e| CliError::Input(format!("{}: cannot write the figure: {e}", path.display())))?;
        written.push((path, png.len()));
    }
    Ok(written)
}

/// `<dir of log>/<log stem>-plots`.
fn default_dir(log: &Path) -> PathBuf {
    let stem = log.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "flexarm".into());
    log.with_file_name(format!("{stem}-plots"))
}

/// The scenario in the log's metadata (its surface, friction coefficients and the
/// form of the multipliers), when it has one. A scenario that does not parse (a log
/// of another version) is noted, and the surface not drawn.
fn scenario_of(file: &LogFile, name: &str) -> Option<Scenario> {
    let text = file.scenario_text.as_deref()?;
    match Scenario::parse(text, Some(format!("{name} (metadata `scenario`)"))) {
        Ok(s) => Some(s),
        Err(e) => {
            output::warn(&format!("the surface is not drawn, the multipliers' units not known: {e}"));
            None
        }
    }
}

/// Registers DejaVu Sans as plotters' "sans-serif" (once per process).
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font shipped by the dejavu crate.
        if plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_err() {
            output::warn("the bundled font did not load: the figures have no text");
        }
    });
}

/// 8-bit RGB pixels as a PNG file.
pub(crate) fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// One curve of a time panel (an empty label: no legend entry).
struct Curve {
    label: String,
    y: Vec<f64>,
    colour: RGBColor,
    stroke: Stroke,
}

impl Curve {
    fn solid(label: &str, y: Vec<f64>, k: usize) -> Self {
        Self { label: label.into(), y, colour: COLOURS[k % COLOURS.len()], stroke: Stroke::Solid }
    }
    fn reference(label: &str, y: Vec<f64>, colour: RGBColor) -> Self {
        Self { label: label.into(), y, colour, stroke: DASHED }
    }
}

/// One panel of a time figure: curves against t, the y axis label, and notes for
/// its legend.
struct Panel {
    y_desc: String,
    curves: Vec<Curve>,
    scale: Scale,
    notes: Vec<String>,
}

impl Panel {
    fn new(y_desc: impl Into<String>, curves: Vec<Curve>) -> Self {
        Self { y_desc: y_desc.into(), curves, scale: Scale::Linear, notes: Vec::new() }
    }
}

/// A figure to draw.
enum Figure {
    /// Panels stacked vertically against t, under a title.
    Time { title: String, panels: Vec<Panel> },
    /// The tip path on the surface.
    TipPath,
}

impl Figure {
    fn size(&self) -> (u32, u32) {
        match self {
            Figure::Time { panels, .. } if panels.len() == 1 => (TIME_FIGURE.0, TIME_FIGURE.1 * 2 / 3),
            Figure::Time { panels, .. } => (TIME_FIGURE.0, TIME_FIGURE.1 * panels.len().max(2) as u32 / 2),
            Figure::TipPath => PATH_FIGURE,
        }
    }

    fn draw<DB: DrawingBackend>(&self, figs: &Figures, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        match self {
            Figure::Time { title, panels } => figs.draw_time(&root, title, panels),
            Figure::TipPath => figs.draw_tip_path(&root),
        }
        .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The form of the logged multipliers, which sets their units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Form {
    /// The paper's joint form on the circle about joint 1: lambda1 of
    /// Phi1 = k (theta2 - f(dE)) (rad), N m; lambda2 of Phi2 = dPhi1/dt, N m s.
    Joint,
    /// Cartesian (asked for, or any surface but the circle about joint 1): lambda1
    /// of the gap (m), the normal force, N; lambda2 of its rate, N s.
    Cartesian,
    /// The log holds no scenario that says.
    Unknown,
}

impl Form {
    /// The form the log's multipliers are in, from the scenario's
    /// `controller.lambda_form` and its surface (docs/controller.md, "What is
    /// reported").
    fn of(scenario: Option<&Scenario>) -> Self {
        match scenario {
            None => Form::Unknown,
            Some(s) if s.file.controller.lambda_form == flexarm_core::control::LambdaForm::Joint && s.file.surface.surface().is_some_and(|c| c.centred().is_some()) => {
                Form::Joint
            }
            Some(_) => Form::Cartesian,
        }
    }

    /// The y label of lambda_k (k = 1, 2).
    fn desc(self, k: usize) -> String {
        match (self, k) {
            (Form::Joint, 1) => "λ1 (N m), joint form".into(),
            (Form::Joint, _) => "λ2 (N m s), joint form".into(),
            (Form::Cartesian, 1) => "λ1 (N), cartesian form".into(),
            (Form::Cartesian, _) => "λ2 (N s), cartesian form".into(),
            (Form::Unknown, k) => format!("λ{k} (form unknown: no scenario in the log)"),
        }
    }
}

/// The figures of one log and what they share.
struct Figures<'a> {
    log: &'a Log,
    /// The log has an `/arm/contact` channel.
    contact: bool,
    /// Some row has a controller phase ("approach" or "contact").
    controlled: bool,
    /// Time of the first "contact" row, s.
    switch: Option<f64>,
    /// Index of that row.
    switch_row: Option<usize>,
    /// The scenario's surface, when the log names one.
    surface: Option<Surface>,
    /// Coulomb coefficients (mu_s, mu_k) of the scenario (0 without friction).
    friction: (f64, f64),
    /// The form of the multipliers.
    form: Form,
}

impl<'a> Figures<'a> {
    fn new(file: &'a LogFile, scenario: Option<&Scenario>) -> Self {
        let log = &file.log;
        let switch_row = log.phase.iter().position(|p| *p == Phase::Contact);
        Self {
            log,
            contact: file.contact_channel,
            controlled: log.phase.iter().any(|p| *p != Phase::Free),
            switch: switch_row.map(|i| log.t[i]),
            switch_row,
            surface: scenario.and_then(|s| s.file.surface.surface()),
            friction: scenario.map(|s| s.file.contact.friction()).unwrap_or((0.0, 0.0)),
            form: Form::of(scenario),
        }
    }

    /// The surface has no radius, a line (known from the scenario, or from a log
    /// whose `radius_error` is absent throughout).
    fn on_line(&self) -> bool {
        match self.surface {
            Some(s) => s.radius().is_none(),
            None => !self.log.radius_error.is_empty() && self.log.radius_error.iter().all(|e| e.is_nan()),
        }
    }

    /// The run has friction: the scenario's coefficients, or a non-zero logged
    /// tangential force.
    fn has_friction(&self) -> bool {
        self.contact && (self.friction.0 > 0.0 || self.friction.1 > 0.0 || self.log.tangential_force.iter().any(|f| *f != 0.0))
    }

    /// The log has the energy balance (`/arm/energy`, one entry per row).
    fn has_balance(&self) -> bool {
        !self.log.is_empty() && self.log.residual.len() == self.log.len()
    }

    /// Column `k` of a field with 2 values per row, scaled.
    fn col2(v: &[f64], k: usize, scale: f64) -> Vec<f64> {
        v.chunks_exact(2).map(|r| scale * r[k]).collect()
    }

    /// The first row of the contact phase: the controller's switch, or without a
    /// controller the first touch.
    fn contact_from(&self) -> Option<usize> {
        self.switch_row.or_else(|| self.log.in_contact.iter().position(|c| *c))
    }

    /// A figure of a distance to the surface, mm (the radius error, the gap): the
    /// whole run on a linear axis, and its magnitude from the contact phase on, on a
    /// log axis, where the micrometres of a compliant surface's penetration and the
    /// picometres of a rigid contact's drift show beside the millimetres of a
    /// rebound (a linear axis that holds the approach shows them as zero).
    fn distance_figure(&self, title: &str, name: &str, metres: &[f64]) -> Figure {
        let mm: Vec<f64> = metres.iter().map(|e| 1e3 * e).collect();
        let mut panels = vec![Panel::new(format!("{name} (mm)"), vec![Curve::solid(name, mm.clone(), 0)])];
        if let Some(from) = self.contact_from() {
            let y: Vec<f64> = mm.iter().enumerate().map(|(i, v)| if i >= from { v.abs() } else { f64::NAN }).collect();
            let zeros = y.iter().filter(|v| **v == 0.0).count();
            let mut panel = Panel::new(format!("|{name}| (mm), log scale"), vec![Curve::solid(&format!("|{name}|, contact phase"), y, 0)]);
            panel.scale = Scale::Log;
            if zeros > 0 {
                panel.notes.push(format!("exactly 0 at {zeros} of {} rows (not drawn)", self.log.len() - from));
            }
            panels.push(panel);
        }
        Figure::Time { title: title.into(), panels }
    }

    /// The figures this log has the signals for, with their file names.
    fn list(&self) -> Vec<(&'static str, Figure)> {
        let log = self.log;
        let mut figs = Vec::new();

        // Joint angles and references (Fig. 3).
        let angle_panel = |k: usize| {
            let mut curves = vec![Curve::solid(&format!("θ{}", k + 1), Self::col2(&log.theta, k, 1.0), 0)];
            if self.controlled {
                curves.push(Curve::reference(&format!("θ{}*", k + 1), Self::col2(&log.theta_desired, k, 1.0), REFERENCE));
            }
            Panel::new(format!("θ{} (rad)", k + 1), curves)
        };
        figs.push(("joint_angles.png", Figure::Time { title: "Joint angles".into(), panels: vec![angle_panel(0), angle_panel(1)] }));

        // Tip path on the surface (Fig. 4a).
        figs.push(("tip_path.png", Figure::TipPath));

        // Normal force and multipliers (Fig. 4b).
        let panels = self.force_panels();
        if !panels.is_empty() {
            figs.push(("contact_force.png", Figure::Time { title: "Contact force and multipliers".into(), panels }));
        }

        // Tip deflection (Fig. 5).
        let deflection: Vec<f64> = log.tip_deflection.iter().map(|d| 1e3 * d).collect();
        figs.push((
            "tip_deflection.png",
            Figure::Time {
                title: "Tip deflection".into(),
                panels: vec![Panel::new("tip deflection (mm)", vec![Curve::solid("deflection", deflection, 0)])],
            },
        ));

        // Joint torques (Fig. 6): applied, and commanded where the actuators changed it.
        let commanded = log.tau_cmd.len() == log.tau.len() && log.tau_cmd.iter().zip(&log.tau).any(|(c, t)| c.to_bits() != t.to_bits());
        let torque_panel = |k: usize| {
            let mut curves = vec![Curve::solid(&format!("τ{} applied", k + 1), Self::col2(&log.tau, k, 1.0), 0)];
            if commanded {
                curves.push(Curve::reference(&format!("τ{} commanded", k + 1), Self::col2(&log.tau_cmd, k, 1.0), REFERENCE));
            }
            Panel::new(format!("τ{} (N m)", k + 1), curves)
        };
        figs.push(("torques.png", Figure::Time { title: "Joint torques".into(), panels: vec![torque_panel(0), torque_panel(1)] }));

        // What the law read against the truth (a run with [sensors]).
        if log.theta_measured.len() == log.theta.len() && !log.theta.is_empty() {
            let pair = |desc: String, name: &str, truth: Vec<f64>, measured: Vec<f64>| {
                Panel::new(desc, vec![Curve::solid(&format!("{name} true"), truth, 0), Curve::reference(&format!("{name} measured"), measured, REFERENCE)])
            };
            let mut panels = Vec::new();
            for k in 0..2 {
                panels.push(pair(format!("θ{} (rad)", k + 1), &format!("θ{}", k + 1), Self::col2(&log.theta, k, 1.0), Self::col2(&log.theta_measured, k, 1.0)));
            }
            for k in 0..2 {
                panels.push(pair(
                    format!("θ̇{} (rad/s)", k + 1),
                    &format!("θ̇{}", k + 1),
                    Self::col2(&log.theta_dot, k, 1.0),
                    Self::col2(&log.theta_dot_measured, k, 1.0),
                ));
            }
            panels.push(pair("gauge (rad)".into(), "gauge", log.strain_gauge_angle.clone(), log.strain_gauge_angle_measured.clone()));
            if self.contact {
                panels.push(pair("normal force (N)".into(), "force", log.normal_force.clone(), log.normal_force_measured.clone()));
            }
            figs.push(("sensors.png", Figure::Time { title: "Measured (what the law read) against true".into(), panels }));
        }

        // Radius error (circles), gap (every surface), friction, energy.
        if self.contact && !self.on_line() {
            figs.push(("radius_error.png", self.distance_figure("Radius error (tip radius - surface radius)", "radius error", &log.radius_error)));
        }
        if self.contact {
            figs.push(("gap.png", self.distance_figure("Gap (signed distance of the tip from the surface, >= 0 free)", "gap", &log.gap)));
        }
        if self.has_friction() {
            let (mu_s, mu_k) = self.friction;
            let mut curves = vec![Curve::solid("tangential force", log.tangential_force.clone(), 0)];
            let mut bound = |mu: f64, name: &str, colour: RGBColor| {
                if mu > 0.0 {
                    let f: Vec<f64> = log.normal_force.iter().map(|n| mu * n).collect();
                    curves.push(Curve::reference(&format!("±{name} Fn ({name} = {})", output::num(mu, 4)), f.clone(), colour));
                    curves.push(Curve { label: String::new(), y: f.iter().map(|x| -x).collect(), colour, stroke: DASHED });
                }
            };
            if mu_k == mu_s {
                bound(mu_s, "μ", REFERENCE);
            } else {
                bound(mu_s, "μs", REFERENCE);
                bound(mu_k, "μk", COLOURS[3]);
            }
            figs.push((
                "friction.png",
                Figure::Time {
                    title: "Friction".into(),
                    panels: vec![
                        Panel::new("tangential force (N)", curves),
                        Panel::new("slip speed (m/s)", vec![Curve::solid("slip speed", log.slip_speed.clone(), 1)]),
                    ],
                },
            ));
        }
        figs.push((
            "energy.png",
            Figure::Time { title: "Free Hamiltonian".into(), panels: vec![Panel::new("H (J)", vec![Curve::solid("H", log.energy.clone(), 0)])] },
        ));
        if self.has_balance() {
            // H - H0 = W_tau - dissipated - stored + residual (flexarm_core::energy).
            let rows = 0..log.len();
            let dh: Vec<f64> = rows.clone().map(|i| log.energy[i] - log.energy[0]).collect();
            let dissipated: Vec<f64> = rows
                .clone()
                .map(|i| log.dissipation_modal[i] + log.dissipation_friction[i] + log.dissipation_impact[i] + log.dissipation_contact[i])
                .collect();
            let mut curves = vec![
                Curve::solid("H - H0", dh, 0),
                Curve::solid("torque work", log.work_torque.clone(), 1),
                Curve::solid("dissipated", dissipated, 2),
            ];
            if log.contact_potential.iter().any(|v| *v != 0.0) {
                let stored = rows.map(|i| log.contact_potential[i] - log.contact_potential[0]).collect();
                curves.push(Curve::solid("stored in the contact", stored, 3));
            }
            figs.push((
                "energy_balance.png",
                Figure::Time {
                    title: "Energy balance: H - H0 = torque work - dissipated - stored + residual".into(),
                    panels: vec![
                        Panel::new("energy (J)", curves),
                        Panel::new("residual (J)", vec![Curve::solid("residual", log.residual.clone(), 0)]),
                    ],
                },
            ));
        }
        figs
    }

    /// The panels of `contact_force.png`: the normal force (with a surface), then the
    /// multipliers and their set points in the units of their form (with a
    /// controller). A lambda1 that is the normal force itself (the cartesian form of a
    /// rigid contact) is not drawn twice: its set point joins the force's panel. A
    /// lambda2 and lambda2* that are zero throughout (the physical plant's, always)
    /// get a note, not a panel.
    fn force_panels(&self) -> Vec<Panel> {
        let log = self.log;
        let mut panels = Vec::new();
        if self.contact {
            panels.push(Panel::new("normal force (N)", vec![Curve::solid("normal force", log.normal_force.clone(), 0)]));
        }
        if !self.controlled {
            return panels;
        }
        let lambda = |k: usize| Self::col2(&log.lambda, k, 1.0);
        let desired = |k: usize| Self::col2(&log.lambda_desired, k, 1.0);
        let (l1, l1_star) = (lambda(0), desired(0));
        let is_force = self.contact && self.form == Form::Cartesian && l1.iter().zip(&log.normal_force).all(|(a, b)| a.to_bits() == b.to_bits());
        if is_force {
            let force = &mut panels[0];
            force.y_desc = "normal force = λ1 (N)".into();
            force.curves[0].label = "normal force = λ1 (cartesian form)".into();
            force.curves.push(Curve::reference("λ1*", l1_star, REFERENCE));
        } else {
            panels.push(Panel::new(
                self.form.desc(1),
                vec![Curve::solid("λ1", l1, 1), Curve::reference("λ1*", l1_star, REFERENCE)],
            ));
        }
        let (l2, l2_star) = (lambda(1), desired(1));
        if l2.iter().chain(&l2_star).all(|v| *v == 0.0) {
            if let Some(last) = panels.last_mut() {
                last.notes.push("λ2 = λ2* = 0 throughout (not drawn)".into());
            }
        } else {
            panels.push(Panel::new(self.form.desc(2), vec![Curve::solid("λ2", l2, 2), Curve::reference("λ2*", l2_star, REFERENCE)]));
        }
        panels
    }

    /// Notes on the figures not drawn.
    fn skipped(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if !self.contact && !self.controlled {
            notes.push("contact_force.png not drawn: the log has no surface contact and no controller".to_string());
        }
        if !self.contact {
            notes.push("radius_error.png not drawn: the scenario has no surface".to_string());
            notes.push("gap.png not drawn: the scenario has no surface".to_string());
        } else if self.on_line() {
            notes.push("radius_error.png not drawn: the surface is a line (gap.png shows the signed distance)".to_string());
        }
        if self.contact && !self.has_friction() {
            notes.push("friction.png not drawn: the contact is frictionless".to_string());
        }
        if !self.has_balance() {
            notes.push("energy_balance.png not drawn: the log has no energy balance (no /arm/energy: written before the balance was logged)".to_string());
        }
        notes
    }

    /// Panels stacked vertically, sharing the time axis; the x label under the last,
    /// the phase switch marked in each and named in the first one's legend.
    fn draw_time<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, title: &str, panels: &[Panel]) -> DrawResult<DB> {
        let t = &self.log.t;
        let area = root.titled(title, (FONT, 26))?;
        let areas = area.split_evenly((panels.len(), 1));
        let drawn: Vec<panel::Panel> = panels
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut legend: Vec<Entry> = p.curves.iter().filter(|c| !c.label.is_empty()).map(|c| Entry::line(&c.label, c.colour, c.stroke)).collect();
                if let Some(ts) = self.switch.filter(|_| i == 0) {
                    legend.push(Entry::line(format!("contact phase from t = {} s", output::num(ts, 4)), SWITCH, MARKER));
                }
                legend.extend(p.notes.iter().map(Entry::note));
                panel::Panel {
                    axes: Axes {
                        t: padded_range(t.iter().copied(), 0.0),
                        y: YAxis::fit(p.scale, p.curves.iter().flat_map(|c| c.y.iter().copied())),
                        y_desc: &p.y_desc,
                        t_desc: (i + 1 == panels.len()).then_some("t (s)"),
                        marker: self.switch.map(|ts| (ts, SWITCH)),
                    },
                    lines: p.curves.iter().map(|c| Line::new(t, c.y.iter().copied(), c.colour, c.stroke)).collect(),
                    legend,
                }
            })
            .collect();
        panel::draw_stack(&areas, &drawn).map(|_| ())
    }

    /// The tip path (approach and contact parts) and the surface (a circle about its
    /// centre, or a line clipped to the window), X and Y on the same scale; the
    /// legend where it hides none of them, or in a strip kept free for it.
    fn draw_tip_path<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let log = self.log;
        let tip: Vec<(f64, f64)> =
            log.tip.chunks_exact(2).map(|r| (r[0], r[1])).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        // The points the window must hold besides the path: a closed surface whole (a
        // circle); for an open one, the feet of the path's ends on it (so that a line
        // crosses the window).
        let outline: Vec<(f64, f64)> =
            self.surface.and_then(|s| s.outline(SURFACE_VERTICES)).map(|d| pairs(&d.path())).unwrap_or_default();
        let feet: Vec<(f64, f64)> = match self.surface.filter(|_| outline.is_empty()) {
            Some(s) => pairs(&tip.first().into_iter().chain(tip.last()).map(|&(x, y)| s.foot([x, y])).collect::<Vec<_>>()),
            None => Vec::new(),
        };
        // Bounds of the path and of the surface, the base (joint 1) included.
        let all = || tip.iter().chain(&outline).chain(&feet).copied().chain([(0.0, 0.0)]);
        let (x0, x1) = padded_range(all().map(|p| p.0), 0.05);
        let (y0, y1) = padded_range(all().map(|p| p.1), 0.05);

        let area = root.titled("Tip path", (FONT, 26))?;
        let (margin, x_label, y_label) = (12u32, 50u32, 70u32);
        // The chart, X and Y on equal scales (metres per pixel the same along both),
        // the data in its plotting area less `(right, top)` px kept free along the
        // right or the top edge; its window [x0, x1, y0, y1] and the window's spans.
        let build = |(right, top): (u32, u32)| {
            let (w, h) = area.dim_in_pixel();
            let (pw, ph) = (w.saturating_sub(2 * margin + y_label).max(1) as f64, h.saturating_sub(2 * margin + x_label).max(1) as f64);
            let (dw, dh) = ((pw - right as f64).max(1.0), (ph - top as f64).max(1.0));
            let scale = ((x1 - x0) / dw).max((y1 - y0) / dh);
            // The data centred in its part; the window reaches over the kept strip.
            let (left, bottom) = (0.5 * (x0 + x1) - 0.5 * scale * dw, 0.5 * (y0 + y1) - 0.5 * scale * dh);
            let (xr, yr) = (left..left + scale * pw, bottom..bottom + scale * ph);
            let window = [xr.start, xr.end, yr.start, yr.end];
            let chart = ChartBuilder::on(&area).margin(margin).x_label_area_size(x_label).y_label_area_size(y_label).build_cartesian_2d(xr, yr);
            chart.map(|c| (c, window, (scale * pw, scale * ph), scale))
        };
        let surface_line = |window: [f64; 4]| -> Vec<(f64, f64)> {
            match self.surface {
                Some(_) if !outline.is_empty() => outline.clone(),
                Some(s) => pairs(&s.drawing(&Region::Window(window), SURFACE_VERTICES).path()),
                None => Vec::new(),
            }
        };
        let split = self.switch_row.unwrap_or(tip.len()).min(tip.len());
        let parts: Vec<(&[(f64, f64)], RGBColor, &str)> = [(&tip[..split], COLOURS[0], "tip (approach)"), (&tip[split.saturating_sub(1)..], COLOURS[1], "tip (contact)")]
            .into_iter()
            .enumerate()
            .filter(|(_, (p, _, _))| p.len() >= 2)
            .map(|(k, (p, c, label))| (p, c, if self.switch_row.is_none() && k == 0 { "tip" } else { label }))
            .collect();
        let ends: Vec<((f64, f64), RGBColor, &str)> = match (tip.first(), tip.last()) {
            (Some(first), Some(last)) => vec![(*first, BLACK, "start"), (*last, REFERENCE, "end")],
            _ => Vec::new(),
        };
        let mut legend = Vec::new();
        if let Some(s) = self.surface.filter(|_| surface_line([x0, x1, y0, y1]).len() >= 2) {
            legend.push(Entry::line(s.label(), SURFACE, Stroke::Solid));
        }
        legend.extend(parts.iter().map(|(_, c, label)| Entry::line(*label, *c, Stroke::Solid)));
        legend.extend(ends.iter().map(|(_, c, label)| Entry { label: (*label).into(), swatch: Swatch::Dot(*c) }));

        let (mut chart, mut window, mut span, _) = build((0, 0))?;
        let mut place = None;
        if let Some(size) = panel::legend_size(&area, &legend) {
            // The cells the surface, the path and the end dots take on `chart`.
            let occupied = |chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, window: [f64; 4]| {
                let plot = chart.plotting_area();
                let base = plot.get_base_pixel();
                let px = |p: &(f64, f64)| {
                    let (x, y) = chart.backend_coord(p);
                    (x - base.0, y - base.1)
                };
                let mut o = Occupancy::new(plot.dim_in_pixel());
                o.add_path(surface_line(window).iter().map(px));
                for (points, _, _) in &parts {
                    o.add_path(points.iter().map(px));
                }
                for (p, _, _) in &ends {
                    o.add_blob(px(p), 6);
                }
                o
            };
            let (mut at, cost) = occupied(&chart, window).best(size, panel::Places::Edges);
            if cost > 0 {
                // A strip kept free for it along the top or the right edge, whichever
                // shrinks the drawing less; the box in the upper right corner.
                let strips = [(0, (size.1 + 2 * panel::INSET) as u32), ((size.0 + 2 * panel::INSET) as u32, 0)];
                let (top, side) = (build(strips[0])?, build(strips[1])?);
                (chart, window, span, _) = if top.3 <= side.3 { top } else { side };
                at = (chart.plotting_area().dim_in_pixel().0 as i32 - panel::INSET - size.0, panel::INSET);
            }
            let (base, plot) = (area.get_base_pixel(), chart.plotting_area().get_base_pixel());
            place = Some(((plot.0 - base.0 + at.0, plot.1 - base.1 + at.1), size));
        }
        let (x_fmt, y_fmt) = (label_formatter(span.0), label_formatter(span.1));
        chart
            .configure_mesh()
            .x_desc("X (m)")
            .y_desc("Y (m)")
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .light_line_style(WHITE)
            .draw()?;
        let line = surface_line(window);
        if self.surface.is_some() && line.len() >= 2 {
            chart.draw_series(LineSeries::new(line, ShapeStyle::from(SURFACE).stroke_width(2)))?;
        }
        for (points, colour, _) in &parts {
            chart.draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))?;
        }
        for (p, colour, _) in &ends {
            chart.draw_series([Circle::new(*p, 5, colour.filled())])?;
        }
        if let Some((at, size)) = place {
            panel::draw_legend(&area, &legend, at, size)?;
        }
        Ok(())
    }
}

/// Points as plotters' `(x, y)` pairs.
fn pairs(points: &[[f64; 2]]) -> Vec<(f64, f64)> {
    points.iter().map(|p| (p[0], p[1])).collect()
}

/// Axis labels with 4 significant digits, values within 1e-9 of the axis span of 0
/// printed as "0" (not "-0.0").
pub(crate) fn label_formatter(span: f64) -> impl Fn(&f64) -> String {
    move |v: &f64| {
        if v.abs() <= 1e-9 * span || *v == 0.0 {
            "0".to_string()
        } else {
            output::num(*v, 4)
        }
    }
}

/// The range of the finite values, widened by `pad` of its span on each side; a
/// single value v gives v -+ 10 % (or -+ 1 for 0), no finite value gives 0..1.
pub(crate) fn padded_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span > 1e-12 * lo.abs().max(hi.abs()) && span > 0.0 {
        (lo - pad * span, hi + pad * span)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_never_empty() {
        assert_eq!(padded_range([0.0, 0.0].into_iter(), 0.05), (-1.0, 1.0));
        assert_eq!(padded_range([2.0].into_iter(), 0.05), (1.8, 2.2));
        assert_eq!(padded_range([f64::NAN].into_iter(), 0.05), (0.0, 1.0));
        let (lo, hi) = padded_range([0.0, 10.0, f64::INFINITY].into_iter(), 0.1);
        assert_eq!((lo, hi), (-1.0, 11.0));
    }

    /// A log of a made-up controlled run with a surface: approach until t = 0.4 s,
    /// then contact, so that every figure and the phase switch are drawn (the
    /// simulator does not run controllers yet).
    fn controlled_log() -> LogFile {
        let rows = 501;
        let mut log = Log { modes: 1, ..Log::default() };
        for i in 0..rows {
            let t = i as f64 / 500.0;
            let touching = t >= 0.4;
            let r = if touching { 0.5 } else { 1.0 - 1.25 * t };
            let th1 = 1.5 + 0.5 * (t - 0.4).max(0.0);
            log.t.push(t);
            log.theta.extend([th1, (1.0 - r).acos().min(2.0)]);
            log.theta_dot.extend([0.5, 0.0]);
            log.q.push(1e-3 * (40.0 * t).sin());
            log.q_dot.push(0.04 * (40.0 * t).cos());
            log.tip.extend([r * th1.cos(), r * th1.sin()]);
            log.tip_deflection.push(1.2e-3 * (40.0 * t).sin());
            log.energy.push(1.0 + 0.1 * t);
            log.tau.extend([0.3 * (3.0 * t).sin(), -0.1]);
            log.theta_desired.extend([1.5 + 0.5 * t, 1.0]);
            log.lambda.extend([if touching { 1.0 - (-(t - 0.4) * 10.0).exp() } else { 0.0 }, 0.0]);
            log.lambda_desired.extend([1.0, 0.0]);
            log.phase.push(if touching { Phase::Contact } else { Phase::Approach });
            log.in_contact.push(touching);
            log.normal_force.push(if touching { 2.0 } else { 0.0 });
            log.radius_error.push(r - 0.5);
            log.gap.push(r - 0.5);
            log.tangential_force.push(if touching { -0.5 } else { 0.0 });
            log.slip_speed.push(if touching { 0.25 } else { -0.5 });
            log.stick.push(false);
            log.work_torque.push(0.2 * t);
            log.dissipation_modal.push(0.0);
            log.dissipation_friction.push(0.05 * t);
            log.dissipation_impact.push(if touching { 0.05 } else { 0.0 });
            log.contact_potential.push(0.0);
            log.dissipation_contact.push(0.0);
            log.residual.push(1e-9 * t);
        }
        LogFile { log, has_control: vec![true; rows], has_contact: vec![true; rows], contact_channel: true, energy_channel: true, scenario_text: None, recovery: None }
    }

    #[test]
    fn a_controlled_run_in_contact_gets_every_figure() {
        let file = controlled_log();
        let mut figures = Figures::new(&file, None);
        figures.surface = Some(Surface::centred_circle(0.5, flexarm_core::constraint::Side::Outside));
        figures.friction = (0.3, 0.2);
        figures.form = Form::Joint;
        assert_eq!(figures.switch, Some(0.4));
        assert!(figures.skipped().is_empty());
        let dir = std::env::temp_dir().join(format!("flexarm-plot-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let written = write_figures(&figures, &dir).unwrap();
        let names: Vec<String> =
            written.iter().map(|(p, _)| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(
            names,
            [
                "joint_angles.png",
                "tip_path.png",
                "contact_force.png",
                "tip_deflection.png",
                "torques.png",
                "radius_error.png",
                "gap.png",
                "friction.png",
                "energy.png",
                "energy_balance.png"
            ]
        );
        for (path, bytes) in &written {
            let png = std::fs::read(path).unwrap();
            assert_eq!(png.len(), *bytes);
            assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{}", path.display());
        }
        // FLEXARM_KEEP_PLOTS=1 keeps them to look at.
        if std::env::var_os("FLEXARM_KEEP_PLOTS").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }

    /// The y labels of the panels of `contact_force.png`, with their legend notes.
    fn force_panels(figures: &Figures) -> Vec<(String, Vec<String>, Vec<String>)> {
        figures
            .force_panels()
            .into_iter()
            .map(|p| (p.y_desc, p.curves.into_iter().map(|c| c.label).collect(), p.notes))
            .collect()
    }

    #[test]
    fn the_multipliers_have_the_units_of_their_form() {
        let example = |name: &str, form: &str| {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(name);
            let text = std::fs::read_to_string(path).unwrap();
            let text = text.replace("lambda_form = \"joint\"", &format!("lambda_form = \"{form}\"")).replace("lambda_form = \"cartesian\"", &format!("lambda_form = \"{form}\""));
            Scenario::parse(&text, None)
        };
        // The joint form exists on the circle about joint 1 only.
        assert_eq!(Form::of(Some(&example("choi1998.toml", "joint").unwrap())), Form::Joint);
        assert_eq!(Form::of(Some(&example("choi1998.toml", "cartesian").unwrap())), Form::Cartesian);
        assert_eq!(Form::of(Some(&example("offset-circle.toml", "cartesian").unwrap())), Form::Cartesian);
        if let Ok(s) = example("wall.toml", "joint") {
            assert_eq!(Form::of(Some(&s)), Form::Cartesian, "the log's lambda1 is the cartesian one off the circle about joint 1");
        }
        assert_eq!(Form::of(None), Form::Unknown);
        assert_eq!(Form::Joint.desc(1), "λ1 (N m), joint form");
        assert_eq!(Form::Joint.desc(2), "λ2 (N m s), joint form");
        assert_eq!(Form::Cartesian.desc(1), "λ1 (N), cartesian form");
        assert_eq!(Form::Cartesian.desc(2), "λ2 (N s), cartesian form");
    }

    #[test]
    fn a_zero_lambda2_is_a_note_and_a_lambda1_that_is_the_force_shares_its_panel() {
        let mut file = controlled_log();
        let mut figures = Figures::new(&file, None);
        figures.form = Form::Joint;
        // The joint form: the force, then lambda1 in N m; lambda2 = lambda2* = 0.
        let note = "λ2 = λ2* = 0 throughout (not drawn)".to_string();
        assert_eq!(
            force_panels(&figures),
            [
                ("normal force (N)".to_string(), vec!["normal force".to_string()], vec![]),
                ("λ1 (N m), joint form".to_string(), vec!["λ1".to_string(), "λ1*".to_string()], vec![note.clone()]),
            ]
        );
        // Cartesian, lambda1 a different signal from the force (a compliant
        // contact's): its own panel, in N.
        figures.form = Form::Cartesian;
        assert_eq!(force_panels(&figures)[1].0, "λ1 (N), cartesian form");
        // Cartesian, lambda1 the normal force to the bit: one panel for both.
        file.log.lambda = file.log.normal_force.iter().flat_map(|f| [*f, 0.0]).collect();
        let mut figures = Figures::new(&file, None);
        figures.form = Form::Cartesian;
        assert_eq!(
            force_panels(&figures),
            [("normal force = λ1 (N)".to_string(), vec!["normal force = λ1 (cartesian form)".to_string(), "λ1*".to_string()], vec![note])]
        );
        // A lambda2 that is not zero gets its panel, in N s.
        file.log.lambda_desired.iter_mut().skip(1).step_by(2).for_each(|v| *v = 0.5);
        let mut figures = Figures::new(&file, None);
        figures.form = Form::Cartesian;
        let panels = force_panels(&figures);
        assert_eq!(panels.len(), 2);
        assert_eq!(panels[1].0, "λ2 (N s), cartesian form");
        assert!(panels.iter().all(|p| p.2.is_empty()));
    }

    #[test]
    fn distances_get_a_log_panel_from_the_contact_phase_on() {
        let mut file = controlled_log();
        // Picometres of drift in contact (the fixture's gap is 0 there), and exact
        // zeros, which are counted, not drawn.
        let from = file.log.phase.iter().position(|p| *p == Phase::Contact).unwrap();
        for (i, g) in file.log.gap.iter_mut().enumerate().skip(from) {
            *g = if i >= 300 && i % 10 == 0 { 0.0 } else { -1e-12 * (1 + i % 3) as f64 };
        }
        let figures = Figures::new(&file, None);
        let Figure::Time { panels, .. } = figures.distance_figure("Gap", "gap", &file.log.gap) else { unreachable!() };
        assert_eq!(panels.len(), 2);
        assert_eq!((panels[0].scale, panels[1].scale), (Scale::Linear, Scale::Log));
        assert_eq!(panels[1].y_desc, "|gap| (mm), log scale");
        assert_eq!(figures.switch_row, Some(from));
        let y = &panels[1].curves[0].y;
        // The magnitude, mm, from the switch on.
        assert!(y[..from].iter().all(|v| v.is_nan()));
        assert!(y[from..].iter().zip(&file.log.gap[from..]).all(|(v, g)| *v == 1e3 * g.abs()));
        assert_eq!(y[from..].iter().filter(|v| **v == 0.0).count(), 21);
        assert_eq!(panels[1].notes, [format!("exactly 0 at 21 of {} rows (not drawn)", file.log.len() - from)]);
    }

    #[test]
    fn default_directory_is_next_to_the_log() {
        assert_eq!(default_dir(Path::new("runs/free.mcap")), PathBuf::from("runs/free-plots"));
        assert_eq!(default_dir(Path::new("free.mcap")), PathBuf::from("free-plots"));
    }
}
