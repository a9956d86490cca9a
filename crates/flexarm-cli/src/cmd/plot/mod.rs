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
//! are dashed; a legend goes where it hides no curve (panel.rs). This file chooses
//! the figures and their panels; draw.rs draws them.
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

mod draw;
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
mod tests;
