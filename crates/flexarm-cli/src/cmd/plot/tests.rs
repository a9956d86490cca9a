//! The figure list's choices (which figures and panels a log gets) and the axes'
//! helpers, on hand-made logs.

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
    LogFile { log, has_control: vec![true; rows], has_contact: vec![true; rows], contact_channel: true, energy_channel: true, impact_channel: false, scenario_text: None, recovery: None }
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
