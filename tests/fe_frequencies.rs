//! The natural frequencies of flexarm's assumed-modes model against an independent
//! finite-element model (tests/support/fe.rs: Hermite cubic beam and axial bar
//! elements, consistent mass, exactly inextensible links, lumped bodies, locked or
//! pinned joints). The FE model is first checked against closed forms (the
//! cantilever, the cantilever with a tip body, a beam on a free hub), its
//! convergence with the element count and with the axial stiffness; then
//! compared with flexarm (rigid link 1, flexible link 2) at several elbow angles
//! with the joints locked and free, and on the Quanser 2DSFL's stage 1 of
//! docs/validation.md section 3. docs/validation.md, "An independent
//! finite-element check", has the table; `cargo test --test fe_frequencies --
//! --nocapture` prints it.

#[path = "support/fe.rs"]
mod fe;
#[path = "support/roots.rs"]
mod roots;

use fe::{Axial, Beam, Body, Joint, Kind, TwoLinkArm};
use flexarm::analysis::linearize_locked;
use flexarm::model::{ArmParams, Link1Params, Model};
use std::f64::consts::PI;

// ---------------------------------------------------------------------------
// Closed forms, written here (the hub equation is the one of crates/flexarm-core/tests/linearize_plant.rs,
// with a tip rotary inertia added).

/// The frequency determinant of a uniform beam, in `lambda = beta l`, with
/// `y = c1 cosh + c2 sinh + c3 cos + c4 sin (beta x)` and `omega^2 = beta^4 EI / rho A`:
/// at x = 0 clamped (`hub = None`) or pinned on a hub of inertia ratio
/// `hub = Some(J_h / (rho A l^3))` (`y = 0`, `EI y'' = -J_h omega^2 y'`); at x = l a
/// body of mass ratio `mu = m / (rho A l)` and inertia ratio `j = J / (rho A l^3)`
/// (`EI y'' = J omega^2 y'`, `EI y''' = -m omega^2 y`). Tip rows divided by cosh.
fn determinant(lambda: f64, hub: Option<f64>, mu: f64, j: f64) -> f64 {
    let (ch, sh, c, s) = (lambda.cosh(), lambda.sinh(), lambda.cos(), lambda.sin());
    let (m1, j3) = (mu * lambda, j * lambda.powi(3));
    let root2 = match hub {
        None => [0.0, 1.0, 0.0, 1.0],
        Some(jh) => {
            let h3 = jh * lambda.powi(3);
            [1.0, h3, -1.0, h3]
        }
    };
    let r = [
        [1.0, 0.0, 1.0, 0.0],
        root2,
        [(ch - j3 * sh) / ch, (sh - j3 * ch) / ch, (-c + j3 * s) / ch, (-s - j3 * c) / ch],
        [(sh + m1 * ch) / ch, (ch + m1 * sh) / ch, (s + m1 * c) / ch, (-c + m1 * s) / ch],
    ];
    nalgebra::Matrix4::from_fn(|i, k| r[i][k]).determinant()
}

/// The closed-form frequencies (Hz) of `beam` with the given root and tip body.
fn closed_form_hz(beam: &Beam, count: usize, hub: Option<f64>, tip: Body) -> Vec<f64> {
    let (l, rho_a) = (beam.length, beam.mass_per_length);
    let scale = (beam.bending_stiffness / rho_a).sqrt() / (l * l) / (2.0 * PI);
    let (mu, j) = (tip.mass / (rho_a * l), tip.inertia / (rho_a * l.powi(3)));
    let hub = hub.map(|jh| jh / (rho_a * l.powi(3)));
    roots::roots(count, 1e-3, |x| determinant(x, hub, mu, j)).iter().map(|x| x * x * scale).collect()
}

// ---------------------------------------------------------------------------
// The arms.

/// The paper's link 2 (Choi, Lee and Thompson 1998, Table 1) as an FE beam.
fn paper_beam() -> Beam {
    let b = ArmParams::choi1998(1).link2;
    Beam { length: b.length, mass_per_length: b.mass_per_length(), bending_stiffness: b.youngs_modulus * b.area_moment }
}

/// The FE frequencies' round-off floor (relative) up to 64 elements a link: the
/// assembled stiffness's rounding moves omega_1^2 by up to about eps n^4 (its
/// entries are ~EI / h^3 while the mode's strain energy is ~EI / l^3), seen as a
/// -1e-9 error of the cantilever's first mode at 64 elements.
const FLOOR: f64 = 5e-9;

fn sci(x: &[f64]) -> String {
    x.iter().map(|v| format!("{v:.2e}")).collect::<Vec<_>>().join(", ")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

#[test]
fn the_closed_forms_reproduce_the_textbook_roots() {
    // Clamped-free (Blevins table 8-1) and pinned-free (a free hub of no inertia:
    // tan = tanh, 3.9266, 7.0686) from the same determinant.
    let cf = roots::roots(3, 1e-3, |x| determinant(x, None, 0.0, 0.0));
    for (got, want) in cf.iter().zip([1.875104068711961, 4.694091132974175, 7.854757438237613]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    let pf = roots::roots(2, 1e-3, |x| determinant(x, Some(0.0), 0.0, 0.0));
    for (got, want) in pf.iter().zip([3.926602312047919, 7.068582745628732]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    // A heavy tip mass: the massless cantilever's sqrt(3 EI / (m l^3)), lambda^4 = 3 / mu.
    let mu = 1e4;
    let l1 = roots::roots(1, 1e-3, |x| determinant(x, None, mu, 0.0))[0];
    assert!(rel(l1.powi(4), 3.0 / mu).abs() < 1e-3, "{l1}");
}

#[test]
fn the_fe_cantilever_converges_to_beta_l_at_the_fourth_power_of_the_element_size() {
    let beam = paper_beam();
    let want = closed_form_hz(&beam, 3, None, Body::default());
    let mut last = [f64::INFINITY; 3];
    for n in [2, 4, 8, 16, 32, 64] {
        let f = fe::frequencies_hz(&fe::single_link(beam, n, Joint::Locked, 0.0, Body::default()));
        let err: Vec<f64> = (0..3).map(|k| rel(f[k], want[k])).collect();
        println!("cantilever, {n:2} elements: {:?} Hz, rel. errors {}", &f[..3], sci(&err));
        for k in 0..3 {
            // Conforming elements with consistent mass: an upper bound, falling on refinement.
            assert!(
                err[k] > -FLOOR && (err[k] < last[k] || err[k].abs() < FLOOR),
                "mode {}: {} after {}",
                k + 1,
                err[k],
                last[k]
            );
            // h^4 (the energy error is h^2 in the bending moment, squared): halving h
            // divides the error by about 16 once the mode is resolved (error < 2e-4).
            if last[k] < 2e-4 && err[k] > 10.0 * FLOOR {
                let ratio = last[k] / err[k];
                assert!((13.0..19.0).contains(&ratio), "mode {} n = {n}: ratio {ratio}", k + 1);
            }
            last[k] = err[k];
        }
    }
    assert!(last[0].abs() < FLOOR && last[1] < 1e-7 && last[2] < 1e-6, "{last:?}");
}

#[test]
fn the_fe_cantilever_with_a_tip_body_solves_the_tip_body_frequency_equation() {
    // The paper's tip mass with a tip inertia, and a Quanser-like heavy body
    // (100 times the beam's mass, its inertia 1.4 beam masses l^2).
    let beam = paper_beam();
    let mb = beam.mass_per_length * beam.length;
    for tip in [Body { mass: 0.02, inertia: 1e-5 }, Body { mass: 100.0 * mb, inertia: 1.4 * mb * beam.length.powi(2) }]
    {
        let want = closed_form_hz(&beam, 3, None, tip);
        let f = fe::frequencies_hz(&fe::single_link(beam, 64, Joint::Locked, 0.0, tip));
        for k in 0..3 {
            println!(
                "tip {tip:?}: mode {} FE {:.9} Hz, equation {:.9} Hz, rel. {:.1e}",
                k + 1,
                f[k],
                want[k],
                rel(f[k], want[k])
            );
            assert!(rel(f[k], want[k]) > -FLOOR && rel(f[k], want[k]) < 1e-6, "mode {}", k + 1);
        }
    }
}

#[test]
fn the_fe_beam_on_a_free_hub_solves_the_hub_frequency_equation() {
    // Joint pinned, hub inertia J_h turning with the root, tip mass and inertia:
    // one zero-frequency rotation, then the hub equation's roots.
    let beam = paper_beam();
    for (jh, tip) in [(2e-3, Body { mass: 0.02, inertia: 0.0 }), (5e-3, Body { mass: 0.05, inertia: 2e-5 })] {
        let want = closed_form_hz(&beam, 3, Some(jh), tip);
        let all = fe::eigenvalues(&fe::single_link(beam, 64, Joint::Free, jh, tip));
        assert!(all[0].abs() < 1e-8 * all[1], "the rigid rotation: {}", all[0]);
        let f = fe::frequencies_hz(&fe::single_link(beam, 64, Joint::Free, jh, tip));
        for k in 0..3 {
            println!("hub {jh}, tip {tip:?}: mode {} FE {:.9} Hz, equation {:.9} Hz", k + 1, f[k], want[k]);
            assert!(rel(f[k], want[k]) > -FLOOR && rel(f[k], want[k]) < 1e-6, "mode {}", k + 1);
        }
    }
}

#[test]
fn a_finite_axial_stiffness_tends_to_the_exactly_inextensible_links() {
    // Two flexible links at a 1 rad elbow, joint 1 clamped, joint 2 locked: link
    // 2's bending pushes link 1's tip along link 1, so the axial stiffness matters.
    // The bar's frequencies rise to the inextensible ones, the gap falling as 1/EA.
    let beam = paper_beam();
    let arm = |axial: Axial| TwoLinkArm {
        link1: Kind::Flexible { beam, elements: 16, axial },
        hub_body: Body { mass: 0.3, inertia: 1e-4 },
        link2: Kind::Flexible { beam, elements: 16, axial },
        tip_body: Body { mass: 0.02, inertia: 1e-5 },
        hub_inertia: [0.0, 2e-3],
        elbow: 1.0,
        joints: [Joint::Locked, Joint::Locked],
    };
    let exact = arm(Axial::Inextensible).frequencies_hz();
    // EA in units of EI / l^2 (the paper's aluminium bar, E A = 1.0e7 N, is 7.5e5 of them).
    let unit = beam.bending_stiffness / beam.length.powi(2);
    let mut last = f64::INFINITY;
    for ratio in [1e2, 1e3, 1e4, 1e5, 1e6] {
        let f = arm(Axial::Stiffness(ratio * unit)).frequencies_hz();
        let gap: Vec<f64> = (0..3).map(|k| rel(exact[k], f[k])).collect();
        println!("EA = {ratio:.0e} EI/l^2: {:?} Hz, (inextensible - f) / f = {}", &f[..3], sci(&gap));
        for (k, g) in gap.iter().enumerate() {
            assert!(*g > -FLOOR, "the bar is more flexible: mode {}", k + 1);
        }
        if ratio >= 1e4 {
            // 1/EA: ten times stiffer, ten times closer (first mode).
            assert!((8.0..12.0).contains(&(last / gap[0])), "{} then {}", last, gap[0]);
        }
        last = gap[0];
    }
    assert!(last < 1e-5, "{last}");
    // At 1 rad the coupling is real: a straight arm's first frequency differs.
    let straight = TwoLinkArm { elbow: 0.0, ..arm(Axial::Inextensible) }.frequencies_hz();
    println!("elbow 0: {:?} Hz; elbow 1 rad: {:?} Hz", &straight[..3], &exact[..3]);
    assert!((straight[0] - exact[0]).abs() > 1e-3 * exact[0]);
}

// ---------------------------------------------------------------------------
// flexarm (rigid link 1, flexible link 2) against the FE model.

/// The arm of the comparisons: the paper's link 2 and tip mass with a tip inertia,
/// motor 2 at joint 2 (`hub_mass`, `hub_inertia`), and a light rigid link 1 so that
/// a free joint 1 couples with link 2 (the paper's 10 kg link 1 hardly moves).
fn comparison_params(modes: usize) -> ArmParams {
    let mut p = ArmParams::choi1998(modes);
    p.link1 = Link1Params { mass: 1.0, length: 0.4, inertia: 0.015, com: 0.2 };
    p.hub_mass = 0.3;
    p.hub_inertia = 2e-3;
    p.link2.tip_inertia = 1e-5;
    p
}

/// The same arm in the FE model: link 1 a rigid body, motor 2's mass carried at
/// its tip, its hub inertia turning with link 2, link 2 meshed with `elements`.
fn fe_arm(p: &ArmParams, elbow: f64, joints: [Joint; 2], elements: usize) -> TwoLinkArm {
    let b = &p.link2;
    let beam = Beam {
        length: b.length,
        mass_per_length: b.mass_per_length(),
        bending_stiffness: b.youngs_modulus * b.area_moment,
    };
    TwoLinkArm {
        link1: Kind::Rigid {
            length: p.link1.length,
            body: Body { mass: p.link1.mass, inertia: p.link1.inertia },
            com: p.link1.com,
        },
        hub_body: Body { mass: p.hub_mass, inertia: 0.0 },
        link2: fe::flexible(beam, elements),
        tip_body: Body { mass: b.tip_mass, inertia: b.tip_inertia },
        hub_inertia: [0.0, p.hub_inertia],
        elbow,
        joints,
    }
}

/// flexarm's flexible frequencies (Hz) at the pose (0.3, elbow) at rest, through
/// the public linearisation with the joints of `locked` held.
fn flexarm_hz(p: &ArmParams, elbow: f64, locked: [bool; 2]) -> Vec<f64> {
    let m = Model::new(p.clone()).unwrap();
    let d = m.dof();
    let mut a = vec![0.0; d];
    a[0] = 0.3;
    a[1] = elbow;
    let lin = linearize_locked(&m, &a, &vec![0.0; d], [0.0; 2], locked).unwrap();
    // Free joints' zero eigenvalues are real pairs, not oscillatory ones.
    assert_eq!(lin.oscillatory.len(), m.modes(), "{:?}", lin.eigenvalues);
    lin.oscillatory.iter().map(|o| o.frequency_hz).collect()
}

fn joints(locked: [bool; 2]) -> [Joint; 2] {
    locked.map(|l| if l { Joint::Locked } else { Joint::Free })
}

fn case_name(locked: [bool; 2]) -> &'static str {
    match locked {
        [true, true] => "both locked",
        [true, false] => "joint 1 locked, joint 2 free",
        [false, true] => "joint 1 free, joint 2 locked",
        [false, false] => "both free",
    }
}

/// Modes compared, flexarm's mode counts (coarse, fine) and the FE meshes (coarse, fine).
const MODES: usize = 3;
const AM: [usize; 2] = [10, 20];
const FE: [usize; 2] = [32, 64];

/// Mode `k` of a converged comparison, the coarse and fine FE frequencies `fe` and
/// the coarse and fine assumed-modes ones `am` (Hz), at `elbow` with the joints
/// `locked`: both are Ritz approximations of the same continuum, so the fine ones
/// must agree within the sum of their convergence increments, plus the FE's
/// round-off floor and 1e-8 for the linearisation's differences; that tolerance
/// must be below `cap` (the check is not vacuous). Prints the table row; returns
/// the relative difference.
fn agree_within_increments(locked: [bool; 2], elbow: f64, k: usize, fe: [&[f64]; 2], am: [&[f64]; 2], cap: f64) -> f64 {
    let ([fe_c, fe_f], [am_c, am_f]) = (fe, am);
    let tol = (am_c[k] - am_f[k]).abs() / am_f[k] + (fe_c[k] - fe_f[k]).abs() / fe_f[k] + FLOOR + 1e-8;
    let diff = rel(am_f[k], fe_f[k]);
    println!(
        "| {} | {elbow:.3} | {} | {:.7} | {:.7} | {:.7} | {diff:.1e} | {tol:.1e} |",
        case_name(locked),
        k + 1,
        fe_f[k],
        am_c[k],
        am_f[k]
    );
    assert!(diff.abs() <= tol, "{}, elbow {elbow}, mode {}: {diff:e} > {tol:e}", case_name(locked), k + 1);
    assert!(tol < cap, "{tol}");
    diff
}

#[test]
fn flexarm_s_frequencies_equal_the_fe_model_s_with_rigid_link_1() {
    // Both are Ritz approximations of the same continuum, so each is within its own
    // convergence increment of the limit (for flexarm the change from 10 to 20
    // modes, errors falling at least as 1/n; for the FE from 32 to 64 elements,
    // h^4, plus its round-off floor), and they must agree within the sum, plus
    // 1e-8 for the linearisation's Richardson-extrapolated differences (checked
    // below against the exact linearized_frequencies where both joints are alike).
    let (pc, pf) = (comparison_params(AM[0]), comparison_params(AM[1]));
    let mut worst: f64 = 0.0;
    println!(
        "| joints | elbow (rad) | mode | FE {} el. (Hz) | flexarm {} modes (Hz) | flexarm {} modes (Hz) | rel. diff | tolerance |",
        FE[1], AM[0], AM[1]
    );
    for locked in [[true, true], [true, false], [false, true], [false, false]] {
        let mut by_elbow = Vec::new();
        for elbow in [0.0, 0.6, PI / 2.0, 2.4] {
            let fe_c = fe_arm(&pf, elbow, joints(locked), FE[0]).frequencies_hz();
            let fe_f = fe_arm(&pf, elbow, joints(locked), FE[1]).frequencies_hz();
            let (am_c, am_f) = (flexarm_hz(&pc, elbow, locked), flexarm_hz(&pf, elbow, locked));
            for k in 0..MODES {
                // Not vacuous: every tolerance is well under the differences between cases.
                let diff = agree_within_increments(locked, elbow, k, [&fe_c, &fe_f], [&am_c, &am_f], 2e-4);
                worst = worst.max(diff.abs());
            }
            by_elbow.push(fe_f[0]);
        }
        // With joint 1 free the elbow angle moves the frequencies (link 2's bending
        // turns link 1 through its axial and transverse components); otherwise not.
        let spread = (by_elbow.iter().copied().fold(f64::MIN, f64::max)
            - by_elbow.iter().copied().fold(f64::MAX, f64::min))
            / by_elbow[0];
        println!("{}: first frequency over the elbow angles spreads by {spread:.1e}", case_name(locked));
        // (At pi/2 link 1 pushes link 2 only along its length: both-free equals
        // joint-1-locked there.) The spread is 1000 times the tolerances.
        if locked[0] {
            assert!(spread < 1e-9, "{spread}");
        } else {
            assert!(spread > 3e-5, "{spread}");
        }
    }
    println!("worst |flexarm - FE| / FE over the cases: {worst:.1e}");
}

#[test]
fn the_linearisation_s_frequencies_equal_the_exact_eigenproblem() {
    // Model::linearized_frequencies solves det(K - w^2 M) = 0 without differences;
    // linearize_locked differentiates the right-hand side. Their gap bounds the 1e-8
    // allowed for the differences above.
    let p = comparison_params(AM[1]);
    let m = Model::new(p.clone()).unwrap();
    for elbow in [0.0, 0.6, PI / 2.0, 2.4] {
        let mut a = vec![0.0; m.dof()];
        a[0] = 0.3;
        a[1] = elbow;
        for (locked, both) in [([true, true], true), ([false, false], false)] {
            let exact = m.linearized_frequencies(&a, both).unwrap();
            let exact: Vec<f64> = exact.iter().filter(|&&w| w > 1e-6).map(|w| w / (2.0 * PI)).collect();
            let lin = flexarm_hz(&p, elbow, locked);
            for k in 0..MODES {
                assert!(
                    rel(lin[k], exact[k]).abs() < 1e-8,
                    "{elbow} {locked:?} mode {}: {} vs {}",
                    k + 1,
                    lin[k],
                    exact[k]
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------
// The Quanser 2 DOF Serial Flexible Link (docs/validation.md): its numbers are
// read from params_2dsfl.json at test time, never copied here.

/// Where the rig's data live: `$FLEXARM_VALIDATION_DIR` (docs/validation.md, "The
/// data"). The tests that need them are `#[ignore]`d, so that a checkout without
/// the data reports them as ignored, not passed; `cargo test --test fe_frequencies
/// -- --ignored` (scripts/test.sh, when the variable is set) runs them, and then a
/// missing file fails.
fn validation_dir() -> std::path::PathBuf {
    std::env::var_os("FLEXARM_VALIDATION_DIR").map_or_else(|| panic!("{}", NO_DATA), Into::into)
}

/// The one-line message of a missing data set.
const NO_DATA: &str = "the Quanser 2 DOF Serial Flexible Link measurements (params_2dsfl.json and \
    the CSV runs of the MIT-licensed repository basta/quanser-2-dof-serial-flexible-link) are needed: \
    set FLEXARM_VALIDATION_DIR to their folder (docs/validation.md, \"The data\")";

/// The rig's values used here, SI units (params_2dsfl.json's "value" fields).
#[derive(Clone, Copy, Debug)]
struct Rig {
    /// Young's modulus and (assumed) density of the steel strips.
    youngs_modulus: f64,
    density: f64,
    /// Stage 1's and stage 2's strips: length, width, thickness.
    strip: [[f64; 3]; 2],
    /// Joint 1's hub inertia J11 (rotor through the gear, fixture).
    j11: f64,
    /// The stage-2 assembly lumped at stage 1's tip: M12 and its rotary inertia
    /// about its centre of mass (J12 - M12 L1^2, the JSON's first J_tip value).
    m12: f64,
    j12_tip: f64,
    /// Joint 2's hub inertia J21, turning with link 2.
    j21: f64,
    /// Link 2's tip body: M22 and its inertia about its own centre of mass.
    m22: f64,
    j22_own: f64,
}

impl Rig {
    /// The rig's values from `$FLEXARM_VALIDATION_DIR/params_2dsfl.json`; a missing
    /// file is a failure naming the path and the data.
    fn load() -> Rig {
        let path = validation_dir().join("params_2dsfl.json");
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}; {NO_DATA}", path.display()));
        let j: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let v = |group: &str, key: &str| -> f64 {
            j[group][key]["value"]
                .as_f64()
                .unwrap_or_else(|| panic!("{}: {group}.{key}.value is not a number", path.display()))
        };
        let strip = |g: &str| [v(g, "length_m"), v(g, "width_m"), v(g, "thickness_m")];
        let body = "stage2_body_on_link1_tip";
        let j_tip = j[body]["J_tip_about_link1_tip_kgm2"]["value"][0].as_f64().unwrap_or_else(|| {
            panic!("{}: {body}.J_tip_about_link1_tip_kgm2.value[0] is not a number", path.display())
        });
        Rig {
            youngs_modulus: v("material", "E_Pa"),
            density: v("material", "density_kg_m3"),
            strip: [strip("link1"), strip("link2")],
            j11: v("drive1", "J11_hub_kgm2"),
            m12: v(body, "M12_kg"),
            j12_tip: j_tip,
            j21: v("drive2", "J21_hub_kgm2"),
            m22: v("link2_tip_body", "M22_kg"),
            j22_own: v("link2_tip_body", "J_about_own_CoM_kgm2"),
        }
    }

    /// Strip i (0: stage 1, 1: stage 2) as an FE beam.
    fn beam(&self, i: usize) -> Beam {
        let [l, b, h] = self.strip[i];
        Beam {
            length: l,
            mass_per_length: self.density * b * h,
            bending_stiffness: self.youngs_modulus * b * h.powi(3) / 12.0,
        }
    }

    /// `[arm.link2]`-style beam keys of strip i.
    fn beam_keys(&self, i: usize) -> String {
        let [l, b, h] = self.strip[i];
        format!(
            "length = {l:?}\ndensity = {:?}\narea = {:?}\narea_moment = {:?}\nyoungs_modulus = {:?}\n",
            self.density,
            b * h,
            b * h.powi(3) / 12.0,
            self.youngs_modulus
        )
    }

    /// Stage 1 alone, stage 2 locked, as docs/validation.md section 3 models it
    /// (scripts/validation/quanser_2dsfl.py, stage1_scenario_toml): flexarm's link 2
    /// is stage 1's strip on joint 2's hub (J11), its tip body the stage-2 assembly;
    /// joint 1 locked (link 1 a stand-in), no hub friction.
    fn stage1_toml(&self, modes: usize) -> String {
        format!(
            "name = \"quanser-2dsfl-stage1\"\n[arm]\ngravity = 0.0\n[arm.link1]\nmass = 1.0\nlength = 0.1\ninertia = 0.0\n\
             [arm.link2]\n{}tip_mass = {:?}\ntip_inertia = {:?}\nhub_inertia = {:?}\nmodes = {modes}\n\
             boundary = \"clamped-mass\"\n[surface]\nshape = \"none\"\n[controller]\nkind = \"none\"\n[sim]\nduration = 1.0\n",
            self.beam_keys(0),
            self.m12,
            self.j12_tip,
            self.j11
        )
    }
}

/// flexarm's frequencies (Hz) of a scenario text at rest at elbow `elbow`.
fn scenario_hz(toml: &str, elbow: f64, locked: [bool; 2]) -> Vec<f64> {
    let sc = flexarm::Scenario::parse(toml, Some("fe_frequencies.toml".into())).unwrap();
    let m = sc.model().unwrap();
    let d = m.dof();
    let mut a = vec![0.0; d];
    a[1] = elbow;
    let lin = linearize_locked(&m, &a, &vec![0.0; d], [0.0; 2], locked).unwrap();
    assert_eq!(lin.oscillatory.len(), m.modes(), "{:?}", lin.eigenvalues);
    lin.oscillatory.iter().map(|o| o.frequency_hz).collect()
}

#[test]
#[ignore = "needs the Quanser 2DSFL data: set FLEXARM_VALIDATION_DIR (docs/validation.md, \"The data\"); scripts/test.sh then runs it"]
fn quanser_stage_1_with_the_locked_stage_2_body_agrees_with_the_fe_model() {
    // docs/validation.md section 3: 1.655 Hz with the hub held, 2.881 Hz with the hub
    // free without friction (flexarm, 6 modes). The FE: stage 1's strip clamped
    // (held) or pinned on J11 (free), the stage-2 body (M12, J_tip) at its tip.
    let rig = Rig::load();
    let beam = rig.beam(0);
    let tip = Body { mass: rig.m12, inertia: rig.j12_tip };
    println!(
        "| hub | FE {} el. (Hz) | flexarm 6 modes (Hz) | {} modes | {} modes | rel. diff ({} modes) | tolerance |",
        FE[1], AM[0], AM[1], AM[1]
    );
    for (name, joint, locked, docs) in
        [("held", Joint::Locked, [true, true], 1.655), ("free, no friction", Joint::Free, [true, false], 2.881)]
    {
        let hub = if joint == Joint::Free { rig.j11 } else { 0.0 };
        let fe_c = fe::frequencies_hz(&fe::single_link(beam, FE[0], joint, hub, tip));
        let fe_f = fe::frequencies_hz(&fe::single_link(beam, FE[1], joint, hub, tip));
        let am6 = scenario_hz(&rig.stage1_toml(6), 0.0, locked);
        let (am_c, am_f) =
            (scenario_hz(&rig.stage1_toml(AM[0]), 0.0, locked), scenario_hz(&rig.stage1_toml(AM[1]), 0.0, locked));
        for k in 0..2 {
            let tol = (am_c[k] - am_f[k]).abs() / am_f[k] + (fe_c[k] - fe_f[k]).abs() / fe_f[k] + FLOOR + 1e-8;
            let diff = rel(am_f[k], fe_f[k]);
            println!(
                "| {name}, mode {} | {:.6} | {:.6} | {:.6} | {:.6} | {diff:.1e} | {tol:.1e} |",
                k + 1,
                fe_f[k],
                am6[k],
                am_c[k],
                am_f[k]
            );
            assert!(diff.abs() <= tol, "hub {name}, mode {}: {diff:e} > {tol:e}", k + 1);
            assert!(tol < 1e-5, "{tol}");
        }
        // The documented first frequency, printed to 3 decimals (flexarm, 6 modes),
        // and the FE on it.
        assert!(
            (am6[0] - docs).abs() < 5e-4 && (fe_f[0] - docs).abs() < 5e-4,
            "{name}: {} / {} vs {docs}",
            am6[0],
            fe_f[0]
        );
    }
}

#[test]
fn a_stiff_flexible_link_1_tends_to_the_rigid_link_1_of_the_same_mass() {
    // The FE's flexible link 1 (the path of the two-flexible-link comparison)
    // against its rigid link 1 (the path checked against flexarm above): a beam
    // ten thousand times stiffer than link 2 at three elbow angles and the joints
    // free, with the rigid body of the same mass, centre of mass and inertia.
    let beam2 = paper_beam();
    let beam1 = Beam { length: 0.4, mass_per_length: 1.0, bending_stiffness: 0.0 };
    let m1 = beam1.mass_per_length * beam1.length;
    let rigid = Kind::Rigid {
        length: beam1.length,
        body: Body { mass: m1, inertia: m1 * beam1.length.powi(2) / 12.0 },
        com: 0.2,
    };
    for elbow in [0.0, 0.6, 2.4] {
        let arm = |link1: Kind| TwoLinkArm {
            link1,
            hub_body: Body { mass: 0.3, inertia: 1e-4 },
            link2: fe::flexible(beam2, 32),
            tip_body: Body { mass: 0.02, inertia: 1e-5 },
            hub_inertia: [0.01, 2e-3],
            elbow,
            joints: [Joint::Free, Joint::Free],
        };
        let want = arm(rigid).frequencies_hz();
        let mut last = f64::INFINITY;
        for stiffer in [1e2, 1e3, 1e4] {
            let b1 = Beam { bending_stiffness: stiffer * beam2.bending_stiffness, ..beam1 };
            let f = arm(fe::flexible(b1, 8)).frequencies_hz();
            let gap = rel(want[0], f[0]);
            println!("elbow {elbow}: link 1 {stiffer:.0e} x EI2: first {:.7} Hz, rigid {:.7} Hz, (rigid - f) / f = {gap:.1e}", f[0], want[0]);
            // Softer than the rigid link, by 1/EI1.
            assert!(gap > 0.0 && gap < last / 8.0, "{gap} after {last}");
            last = gap;
        }
        assert!(last < 1e-4, "{last}");
    }
}

/// The Quanser 2DSFL as a two-flexible-link arm in flexarm's scenario keys, with
/// `modes` modes on each link. Values from params_2dsfl.json (read at test time):
/// link 1 = stage 1's strip, link 2 = stage 2's; joint 1's hub J11 as link 1's
/// root body (`arm.link1.inertia`, `com = 0`: its 1 g mass sits on the axis and
/// does not move); the body at link 1's tip, motor 2's housing, derived from the
/// stage-2 lump (the sources give no housing alone, an assumption of this test):
/// `hub_mass = M12 - rho2 A2 l2 - M22` and, turning with link 2 as flexarm's
/// `hub_inertia` does, `J21 + J_housing` with `J_housing = J_tip - rho2 A2 l2^3 / 3
/// - (J22_own + M22 l2^2)` (J_tip = J12 - M12 L1^2, the stage-2 lump about its
/// centre of mass, taken at stage 1's tip); link 2's tip body M22 with its own
/// inertia. Returns the text and `(hub_mass, hub_inertia)`.
fn two_link_toml(rig: &Rig, modes: usize) -> (String, f64, f64) {
    let b2 = rig.beam(1);
    let l2 = b2.length;
    let hub_mass = rig.m12 - b2.mass_per_length * l2 - rig.m22;
    let housing = rig.j12_tip - b2.mass_per_length * l2.powi(3) / 3.0 - (rig.j22_own + rig.m22 * l2 * l2);
    assert!(hub_mass > 0.0 && housing > 0.0, "derived housing: {hub_mass} kg, {housing} kg m^2");
    let hub_inertia = rig.j21 + housing;
    let text = format!(
        "name = \"quanser-2dsfl-two-flexible-links\"\n[arm]\ngravity = 0.0\n\
         [arm.link1]\nmass = 1e-3\ncom = 0.0\ninertia = {:?}\n{}modes = {modes}\nboundary = \"clamped-mass\"\n\
         [arm.link2]\n{}tip_mass = {:?}\ntip_inertia = {:?}\nhub_mass = {hub_mass:?}\nhub_inertia = {hub_inertia:?}\n\
         modes = {modes}\nboundary = \"clamped-mass\"\n\
         [surface]\nshape = \"none\"\n[controller]\nkind = \"none\"\n[sim]\nduration = 1.0\n",
        rig.j11,
        rig.beam_keys(0),
        rig.beam_keys(1),
        rig.m22,
        rig.j22_own
    );
    (text, hub_mass, hub_inertia)
}

#[test]
#[ignore = "needs the Quanser 2DSFL data: set FLEXARM_VALIDATION_DIR (docs/validation.md, \"The data\"); scripts/test.sh then runs it"]
fn two_flexible_links_quanser_2dsfl_agree_with_the_fe_model() {
    // What it compares: flexarm's two-flexible-link arm (both strips as assumed-modes
    // beams, 10 and 20 modes each) against the FE model with both links meshed
    // (32 and 64 elements each, exactly inextensible), for the Quanser-like arm of
    // two_link_toml, at three elbow angles with the joints locked and free, the first
    // three flexible modes; the tolerance is both models' convergence increments as
    // in the rigid-link-1 comparison; the FE side must itself have converged (its
    // coarse and fine meshes agree to 1e-5, approached from above). The printed
    // table is docs/validation.md's ("An independent finite-element check").
    let rig = Rig::load();
    // 5 and 10 modes per link (not AM's 10 and 20): with 20 + 20 the highest modes
    // (1e5 rad/s) make the differences of the linearisation lose about 5e-7 of the
    // free-joint first mode, more than the 10-mode model's error (docs/validation.md
    // section 7 has both).
    const AM2: [usize; 2] = [5, 10];
    let (_, hub_mass, hub_inertia) = two_link_toml(&rig, AM2[0]);
    let fe_arm = |elbow: f64, locked: [bool; 2], elements: usize| TwoLinkArm {
        link1: fe::flexible(rig.beam(0), elements),
        hub_body: Body { mass: hub_mass, inertia: 0.0 },
        link2: fe::flexible(rig.beam(1), elements),
        tip_body: Body { mass: rig.m22, inertia: rig.j22_own },
        // Link 1's root body (J11) turns with link 1's root; joint 2's with link 2.
        hub_inertia: [rig.j11, hub_inertia],
        elbow,
        joints: joints(locked),
    };
    let (toml_c, toml_f) = (two_link_toml(&rig, AM2[0]).0, two_link_toml(&rig, AM2[1]).0);
    println!(
        "| joints | elbow (rad) | mode | FE {} el. (Hz) | flexarm {} modes (Hz) | flexarm {} modes (Hz) | rel. diff | tolerance |",
        FE[1], AM2[0], AM2[1]
    );
    for locked in [[true, true], [true, false], [false, true], [false, false]] {
        for elbow in [0.0, 0.6, PI / 2.0] {
            let fe_c = fe_arm(elbow, locked, FE[0]).frequencies_hz();
            let fe_f = fe_arm(elbow, locked, FE[1]).frequencies_hz();
            let (am_c, am_f) = (scenario_hz(&toml_c, elbow, locked), scenario_hz(&toml_f, elbow, locked));
            for k in 0..MODES {
                agree_within_increments(locked, elbow, k, [&fe_c, &fe_f], [&am_c, &am_f], 1e-4);
                assert!(
                    rel(fe_c[k], fe_f[k]).abs() < 1e-5 && fe_c[k] >= fe_f[k] * (1.0 - FLOOR),
                    "FE mesh, mode {}: {} / {}",
                    k + 1,
                    fe_c[k],
                    fe_f[k]
                );
            }
        }
    }
}
