//! The task's episodes on the paper's arm: configuration checks, the reward and
//! observation against their definitions, and the batch against single episodes.

#[path = "../../../../../tests/support/paper.rs"]
mod paper;

use super::*;

/// The paper's arm (examples/choi1998.toml's) on a circle of 0.5 m, the tip 2 mm
/// outside it at rest, F* = 1.5 N, a reference at 0.2 m/s, 1 s (the Python
/// package's `PAPER_CASE` with one episode's edits).
fn scenario(kind: &str, surface: &str) -> Scenario {
    let arm = paper::paper_arm();
    let length = |link: &str| arm[link]["length"].as_float().expect("a link length");
    let (l1, l2, r, gap) = (length("link1"), length("link2"), 0.5f64, 0.002f64);
    let r0 = r + gap;
    let theta2 = ((r0 * r0 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
    let elbow = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
    let phi0 = (l2 * theta2.sin()).atan2(l1 + l2 * theta2.cos());
    let beta = (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos());
    let text = format!(
        r#"{}
[surface]
{surface}
side = "outside"
[contact]
model = "rigid"
[controller]
kind = "{kind}"
rate_hz = 1000.0
force_desired = 1.5
theta1_desired = {{ offset = {}, rate = {} }}
[initial]
theta = [0.0, {theta2}]
[sim]
duration = 1.0
integrator = "rk45"
rtol = 1.0e-8
atol = 1.0e-10
log_rate_hz = 10.0
"#,
        paper::arm_tables(arm),
        phi0 - beta,
        0.2 / r
    );
    Scenario::parse(&text, None).expect("the test scenario parses")
}

const CIRCLE: &str = "shape = \"circle\"\nradius = 0.5";

fn config(mode: ActionMode) -> PressTrackConfig {
    PressTrackConfig {
        control_periods: 10,
        action_mode: mode,
        action_scale: [2.0, 0.5],
        weights: [1.0, 1.0, 0.1, 0.1],
        cost_scales: [1.0, 0.01, 0.05],
        observation_scales: [5.0, 5.0, 0.1, 1.0, 1.0, 0.1, 1.0, 1.0, 5.0, 5.0, 0.1, 1.0, 1.0, 20.0, 5.0, 1.0, 1.0, 1.0, 1.0],
        observation_offsets: [0.0; OBS],
        observation_clip: 1.0,
        alive_reward: 0.0,
        loss_time: 0.1,
        gap_limit: 0.02,
        touch_deadline: None,
        termination_penalty: None,
        episode_steps: 100,
    }
}

#[test]
fn a_bad_setting_is_a_typed_error_naming_it_and_its_range() {
    let mut c = config(ActionMode::Residual);
    c.loss_time = -1.0;
    let e = c.validate().unwrap_err();
    assert_eq!(e, TaskError::Setting { name: "loss_time".into(), value: "-1".into(), valid: "a finite number > 0" });
    assert_eq!(e.to_string(), "loss_time must be a finite number > 0, got -1");
    let mut c = config(ActionMode::Residual);
    c.observation_scales[2] = f64::NAN;
    assert!(c.validate().unwrap_err().to_string().starts_with("the observation scale of tracking_error must be"));
    let mut c = config(ActionMode::Residual);
    c.weights[3] = -0.1;
    assert!(matches!(c.validate(), Err(TaskError::Setting { ref name, .. }) if name == "weights[3]"));
    assert!(matches!(PressTrackBatch::new(0, config(ActionMode::Residual), 1), Err(TaskError::Setting { .. })));
}

#[test]
fn calls_out_of_order_and_wrong_surfaces_are_refused_before_anything_runs() {
    let mut b = PressTrackBatch::new(2, config(ActionMode::Residual), 1).unwrap();
    assert_eq!(b.step(&[[0.0; 2]; 2], &[true, false]).unwrap_err(), TaskError::NotReset(0));
    assert_eq!(b.reset(2, &scenario("hybrid", CIRCLE)).unwrap_err(), TaskError::SlotOutOfRange { slot: 2, num_envs: 2 });
    let off_centre = "shape = \"circle\"\nradius = 0.5\ncenter = [0.0, -0.01]";
    assert!(matches!(b.reset(0, &scenario("hybrid", off_centre)), Err(TaskError::Surface(_))));
    b.reset(0, &scenario("hybrid", CIRCLE)).unwrap();
    let bad = b.step(&[[f64::NAN, 0.0], [0.0; 2]], &[true, false]).unwrap_err();
    assert!(matches!(bad, TaskError::NonFiniteAction { slot: 0, .. }));
    assert!(matches!(b.step(&[[0.0; 2]], &[true]), Err(TaskError::Shape { what: "actions", .. })));
    let mut t = PressTrackBatch::new(1, config(ActionMode::Torque), 1).unwrap();
    assert_eq!(t.reset(0, &scenario("hybrid", CIRCLE)).unwrap_err(), TaskError::TorqueModeLaw("hybrid".into()));
}

/// A zero residual is the base law to the bit, so the reward's parts and
/// the observation can be recomputed from a plain run of the hybrid law,
/// read period by period: the force and tracking parts from the sensors
/// (the tracking error as `metrics::arc_errors` defines it on the circle),
/// and the episode truncates at its time limit.
#[test]
fn a_zero_action_scores_the_base_law_recomputed_from_a_plain_run() {
    let sc = scenario("hybrid", CIRCLE);
    let cfg = config(ActionMode::Residual);
    let mut b = PressTrackBatch::new(1, cfg.clone(), 1).unwrap();
    b.reset(0, &sc).unwrap();
    let mut plain = Simulator::new(&sc).unwrap();
    let task = Targets::of(&sc).unwrap();
    let (r, l1, l2) = (0.5f64, 0.5f64, 0.5f64);
    let elbow = ((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).acos();
    let beta = (l2 * elbow.sin()).atan2(l1 + l2 * elbow.cos());
    let mut touched = false;
    for step in 1..=100u64 {
        let out = b.step(&[[0.0; 2]], &[true]).unwrap().pop().unwrap().unwrap();
        let (mut force, mut track) = (0.0, 0.0);
        let mut last = None;
        for _ in 0..10 {
            plain.step().unwrap();
            let s = plain.sensors().unwrap();
            force += bounded_square((s.normal_force - 1.5) / 1.0);
            // R (phi - phi*(t)), wrapped: the tip is near phi* here, no wrap.
            let e = r * (s.tip[1].atan2(s.tip[0]) - (task.theta1_offset + task.theta1_rate * s.t + beta));
            track += bounded_square(e / 0.01);
            last = Some((s, e));
        }
        let (s, e) = last.unwrap();
        touched |= s.in_contact;
        assert!((out.info[0] + force / 10.0).abs() < 1e-12, "step {step}: force part {} vs {}", out.info[0], -force / 10.0);
        assert!((out.info[1] + track / 10.0).abs() < 1e-9, "step {step}: tracking part {} vs {}", out.info[1], -track / 10.0);
        assert_eq!(out.info[2], 0.0, "a zero action costs no effort");
        assert!((out.info[5] - s.normal_force).abs() < 1e-12);
        assert!((out.info[6] - e).abs() < 1e-12);
        assert_eq!(out.info[7], s.t);
        assert!((out.obs[0] - ((s.normal_force - 1.5) / 5.0).clamp(-1.0, 1.0) as f32).abs() < 1e-6);
        assert!(!out.terminated, "step {step}: the hybrid law keeps the tip on the circle");
        assert_eq!(out.truncated, step == 100, "step {step}: truncated only at the time limit");
    }
    assert!(touched, "the tip reached the circle");
    assert_eq!(b.step(&[[0.0; 2]], &[true]).unwrap_err(), TaskError::EpisodeEnded(0));
}

/// The survival form (`PressTrack-v1`): the reward is the alive reward
/// plus the parts, the observation is offset; a tip that never touches by
/// the deadline ends the episode as lost.
#[test]
fn the_alive_reward_offsets_and_the_touch_deadline() {
    let sc = scenario("hybrid", CIRCLE);
    let base = config(ActionMode::Residual);
    let mut cfg = base.clone();
    cfg.alive_reward = 1.0;
    cfg.observation_offsets[1] = 1.5;
    cfg.observation_clip = 5.0;
    let (mut a, mut b) = (PressTrackBatch::new(1, base, 1).unwrap(), PressTrackBatch::new(1, cfg.clone(), 1).unwrap());
    let (oa, ob) = (a.reset(0, &sc).unwrap(), b.reset(0, &sc).unwrap());
    assert_eq!(oa[1], 0.3, "v0: F* / 5 N");
    assert_eq!(ob[1], 0.0, "F* less its offset");
    for _ in 0..20 {
        let x = a.step(&[[0.3, -0.2]], &[true]).unwrap().pop().unwrap().unwrap();
        let y = b.step(&[[0.3, -0.2]], &[true]).unwrap().pop().unwrap().unwrap();
        assert_eq!(x.info, y.info, "the same physics and parts");
        assert_eq!(y.reward, x.reward + 1.0);
    }
    // Pulled back hard from the start, the tip never touches: lost at the deadline.
    cfg.touch_deadline = Some(0.05);
    cfg.action_scale = [10.0, 5.0];
    let mut c = PressTrackBatch::new(1, cfg, 1).unwrap();
    c.reset(0, &sc).unwrap();
    let mut steps = 0;
    let out = loop {
        let o = c.step(&[[-1.0, -1.0]], &[true]).unwrap().pop().unwrap().unwrap();
        steps += 1;
        if o.terminated || o.truncated {
            break o;
        }
    };
    assert!(out.terminated && out.info[9] == 1.0 && out.info[8] == 0.0);
    assert_eq!(steps, 6, "ends in the first step past 0.05 s");
    assert!((out.info[7] - 0.051).abs() < 1e-9, "at the first period past the deadline, t = {}", out.info[7]);
}

/// The termination penalty is the worst the rest could cost, the episode's
/// steps left times the weights' sum; the results do not depend on how many
/// threads step the slots.
#[test]
fn losing_the_surface_terminates_with_the_worst_rest_and_threads_do_not_change_bits() {
    let sc = scenario("hybrid", CIRCLE);
    let mut cfg = config(ActionMode::Residual);
    cfg.loss_time = 0.001;
    cfg.action_scale = [10.0, 5.0];
    let mut one = PressTrackBatch::new(4, cfg.clone(), 1).unwrap();
    let mut two = PressTrackBatch::new(4, cfg.clone(), 2).unwrap();
    for i in 0..4 {
        one.reset(i, &sc).unwrap();
        two.reset(i, &sc).unwrap();
    }
    // Joint 2 pulled back hard: the tip leaves the circle after the touch.
    let acts = [[0.0, -1.0], [0.0, 0.0], [1.0, -1.0], [-1.0, 1.0]];
    let mut ended = [false; 4];
    let mut terminated = 0;
    for _ in 0..100 {
        let mask: Vec<bool> = ended.iter().map(|e| !e).collect();
        let a = one.step(&acts, &mask).unwrap();
        let b = two.step(&acts, &mask).unwrap();
        assert_eq!(a, b);
        for (i, o) in a.iter().enumerate() {
            let Some(o) = o else { continue };
            if o.terminated {
                let steps_left = 100 - one.episode(i).unwrap().steps;
                assert_eq!(o.info[4], -(2.2 * steps_left as f64));
                assert!(o.info[9] == 1.0 || o.error.is_some());
                assert!(steps_left > 0, "a termination before the time limit");
                terminated += 1;
            } else {
                assert_eq!(o.info[4], 0.0);
            }
            ended[i] |= o.terminated || o.truncated;
        }
        if ended.iter().all(|e| *e) {
            break;
        }
    }
    assert!(ended.iter().all(|e| *e));
    assert!(terminated >= 2, "the pulled-back slots lose the surface ({terminated} terminated)");
}
