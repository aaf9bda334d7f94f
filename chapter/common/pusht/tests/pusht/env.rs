use core::f32::consts::PI;

use pusht::env::{clip_action, sample_start, ResetError, MAX_ACTION};
use pusht::geom::{self, PUSHER_RADIUS, WALL_INNER};
use pusht::{Pose, PushTEnv, ANG_TOL, MAX_STEPS, OBS_DIM, POS_TOL, SPAWN_R_MAX, SPAWN_R_MIN};

const AT_GOAL: Pose = Pose { x: 0.0, y: 0.0, yaw: 0.0 };
/// A pusher spot well away from a block at the goal.
const FAR_CORNER: [f32; 2] = [-0.3, -0.3];

#[test]
fn observation_layout_is_pusher_block_yaw_goal() {
    let mut env = PushTEnv::new();
    let block = Pose { x: 0.1, y: -0.05, yaw: 0.7 };
    let obs = env.reset_to(block, [-0.2, 0.25]);
    assert_eq!(obs.len(), OBS_DIM);
    assert_eq!(&obs[0..2], &[-0.2, 0.25], "pusher x, y");
    assert_eq!(&obs[2..4], &[0.1, -0.05], "block x, y = the bar's centre");
    assert!((obs[4] - 0.7f32.sin()).abs() < 1e-6, "sin yaw");
    assert!((obs[5] - 0.7f32.cos()).abs() < 1e-6, "cos yaw");
    assert_eq!(&obs[6..10], &[0.0, 0.0, 0.0, 1.0], "goal x, y, sin, cos");
    assert_eq!(env.obs(), obs);
    assert_eq!(env.pusher_pos(), [-0.2, 0.25]);
    let pose = env.block_pose();
    assert_eq!((pose.x, pose.y), (0.1, -0.05));
    assert!((pose.yaw - 0.7).abs() < 1e-6);
    assert_eq!(env.steps(), 0);
}

#[test]
fn goal_entries_stay_constant_while_the_block_moves() {
    let mut env = PushTEnv::new();
    env.reset_to(AT_GOAL, [0.0, -0.13]);
    for _ in 0..10 {
        let step = env.step([0.0, 0.5]);
        assert_eq!(&step.obs[6..10], &[0.0, 0.0, 0.0, 1.0]);
    }
    assert!(env.block_pose().y > 0.05, "the push moved the block");
}

#[test]
fn block_yaw_is_wrapped_to_half_open_range() {
    let mut env = PushTEnv::new();
    for yaw in [PI, -PI, 3.0 * PI, 2.5, -2.5, 7.0] {
        env.reset_to(Pose { yaw, ..AT_GOAL }, FAR_CORNER);
        let got = env.block_pose().yaw;
        assert!((-PI..PI).contains(&got), "yaw {yaw} read back as {got}");
        assert!(geom::wrap_angle(got - yaw).abs() < 1e-5);
    }
}

#[test]
fn actions_are_clipped_per_axis_and_nan_reads_as_zero() {
    assert_eq!(clip_action([5.0, -5.0]), [MAX_ACTION, -MAX_ACTION]);
    assert_eq!(clip_action([0.3, -0.7]), [0.3, -0.7]);
    assert_eq!(clip_action([f32::NAN, 0.2]), [0.0, 0.2]);
    assert_eq!(clip_action([f32::INFINITY, f32::NEG_INFINITY]), [1.0, -1.0]);

    // In the env: an oversized action moves the pusher exactly like the clipped one.
    let run = |a: [f32; 2]| {
        let mut env = PushTEnv::new();
        env.reset_to(AT_GOAL, FAR_CORNER);
        env.step(a).obs
    };
    assert_eq!(run([7.0, 3.0]), run([1.0, 1.0]));
    assert_eq!(run([f32::NAN, f32::NAN]), run([0.0, 0.0]));
    assert_eq!(run([f32::NAN, 0.5]), run([0.0, 0.5]));
    // One control step at full speed covers about 0.1 m, never more.
    let moved = run([7.0, 0.0])[0] - FAR_CORNER[0];
    assert!(moved > 0.08 && moved <= 0.1, "moved {moved}");
}

#[test]
fn nan_actions_do_not_poison_the_physics() {
    let mut env = PushTEnv::new();
    env.reset(3);
    for i in 0..30 {
        let a = if i % 3 == 0 { [f32::NAN, 0.4] } else { [0.3, f32::NAN] };
        let step = env.step(a);
        assert!(step.obs.iter().all(|v| v.is_finite()), "step {i}: {:?}", step.obs);
        assert!(step.reward.is_finite());
    }
}

#[test]
fn success_latches_after_five_steps_in_tolerance_not_four() {
    let mut env = PushTEnv::new();
    env.reset_to(AT_GOAL, FAR_CORNER);
    for i in 1..=4 {
        let step = env.step([0.0, 0.0]);
        assert!(!step.success && !step.done, "latched after {i} steps");
        assert!(step.reward <= 0.0, "no bonus before latching");
    }
    let fifth = env.step([0.0, 0.0]);
    assert!(fifth.success && fifth.done, "five steps in tolerance latch success");
    let base = -0.5 * (fifth.pos_err / 0.5 + fifth.ang_err / PI);
    assert!((fifth.reward - (base + 1.0)).abs() < 1e-6, "bonus of 1.0 once");
    assert!(env.is_success());

    // Stepping after the end: still done and successful, the bonus is not paid again.
    let sixth = env.step([0.0, 0.0]);
    assert!(sixth.success && sixth.done);
    assert!(sixth.reward <= 0.0);
}

#[test]
fn a_streak_broken_by_leaving_tolerance_starts_over() {
    let mut env = PushTEnv::new();
    // Block inside the tolerance, pusher resting right below its stem.
    env.reset_to(AT_GOAL, [0.0, -0.121]);
    for _ in 0..3 {
        assert!(!env.step([0.0, 0.0]).success);
    }
    // Push it out of tolerance (> 3 cm), then it sits still outside.
    let mut step = env.step([0.0, 1.0]);
    for _ in 0..3 {
        step = env.step([0.0, 0.0]);
    }
    assert!(step.pos_err > POS_TOL, "pushed out: {}", step.pos_err);
    assert!(!step.success);
}

#[test]
fn just_outside_the_tolerances_never_succeeds_and_the_episode_ends_at_the_cap() {
    for block in [Pose { x: POS_TOL + 0.002, ..AT_GOAL }, Pose { yaw: ANG_TOL + 0.01, ..AT_GOAL }] {
        let mut env = PushTEnv::new();
        env.reset_to(block, FAR_CORNER);
        for i in 1..MAX_STEPS {
            let step = env.step([0.0, 0.0]);
            assert!(!step.done, "{block:?}: ended early at step {i}");
        }
        let last = env.step([0.0, 0.0]);
        assert!(last.done && !last.success, "{block:?}: ends at {MAX_STEPS}");
        assert_eq!(env.steps(), MAX_STEPS);
    }
}

#[test]
fn reward_is_the_negative_scaled_error() {
    let mut env = PushTEnv::new();
    env.reset_to(Pose { x: 0.1, y: 0.05, yaw: 1.0 }, FAR_CORNER);
    let step = env.step([0.0, 0.0]);
    let pos_err = (0.1f32 * 0.1 + 0.05 * 0.05).sqrt();
    assert!((step.pos_err - pos_err).abs() < 1e-4, "{}", step.pos_err);
    assert!((step.ang_err - 1.0).abs() < 1e-4, "{}", step.ang_err);
    let want = -0.5 * (pos_err / 0.5 + 1.0 / PI);
    assert!((step.reward - want).abs() < 1e-4, "{} vs {want}", step.reward);
}

#[test]
fn walls_contain_the_pusher() {
    let lim = WALL_INNER - PUSHER_RADIUS + 0.002;
    // The block sits in one corner; the pusher is driven into every wall and the other
    // three corners, on paths that miss the block.
    let block = Pose { x: 0.25, y: 0.25, yaw: 0.0 };
    for dir in
        [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]]
    {
        let mut env = PushTEnv::new();
        env.try_reset_to(block, [-0.1, -0.1]).expect("valid start");
        for _ in 0..40 {
            env.step(dir);
            let p = env.pusher_pos();
            assert!(p[0].abs() <= lim && p[1].abs() <= lim, "{dir:?}: pusher at {p:?}");
        }
        // It got there: pressed against the wall (or corner) it was driven into.
        let p = env.pusher_pos();
        assert!(p[0].abs().max(p[1].abs()) > lim - 0.01, "{dir:?}: stuck at {p:?}");
    }
}

#[test]
fn walls_contain_the_block() {
    let lim = WALL_INNER + 0.003;
    // Block near each wall, pusher behind it driving it into the wall at full speed.
    for (block, pusher, dir) in [
        (Pose { x: 0.25, y: 0.0, yaw: 0.3 }, [0.13, 0.0], [1.0, 0.0]),
        (Pose { x: -0.25, y: 0.05, yaw: 2.0 }, [-0.12, 0.05], [-1.0, 0.0]),
        (Pose { x: 0.0, y: 0.25, yaw: PI }, [0.0, 0.16], [0.0, 1.0]),
        (Pose { x: 0.1, y: -0.2, yaw: -1.0 }, [0.1, -0.08], [0.0, -1.0]),
    ] {
        let mut env = PushTEnv::new();
        env.try_reset_to(block, pusher).expect("valid start");
        for _ in 0..40 {
            env.step(dir);
            for p in geom::t_outline_world(env.block_pose()) {
                assert!(p[0].abs() <= lim && p[1].abs() <= lim, "{block:?}: corner at {p:?}");
            }
        }
        let reached = geom::t_outline_world(env.block_pose())
            .iter()
            .any(|p| p[0].abs().max(p[1].abs()) > WALL_INNER - 0.01);
        assert!(reached, "{block:?}: the block never reached the wall");
    }
}

#[test]
fn dry_friction_holds_the_block_against_a_weak_push() {
    // Pusher touching the stem's end. A command of 0.04 m/s gives at most 20 · 0.04 = 0.8 N,
    // below the 1.2 N friction: a purely viscous block would slide at ~0.18 m/s.
    let mut env = PushTEnv::new();
    env.try_reset_to(AT_GOAL, [0.0, -0.1205]).expect("valid start");
    for _ in 0..20 {
        env.step([0.0, 0.04]);
    }
    let b = env.block_pose();
    assert!(b.x.abs() + b.y.abs() < 1e-3, "block crept to {b:?}");
    assert!(b.yaw.abs() < 1e-3);
}

#[test]
fn dry_friction_stops_a_pushed_block_instead_of_coasting() {
    let mut env = PushTEnv::new();
    let start = Pose { y: -0.1, ..AT_GOAL };
    env.try_reset_to(start, [0.0, -0.2215]).expect("valid start");
    for _ in 0..3 {
        env.step([0.0, 1.0]);
    }
    let pushed = env.block_pose();
    let (v, _) = env.block_velocity();
    assert!(v[1] > 0.3, "the block was moving: {v:?}");
    assert!(pushed.y - start.y > 0.03, "the push moved it");

    // Stop the pusher: the block stops within a few millimetres and then stays put.
    env.step([0.0, 0.0]);
    let stopped = env.block_pose();
    assert!(stopped.y - pushed.y < 0.01, "coasted {}", stopped.y - pushed.y);
    for _ in 0..20 {
        env.step([0.0, 0.0]);
    }
    let later = env.block_pose();
    assert!((later.y - stopped.y).abs() < 1e-4, "kept moving: {}", later.y - stopped.y);
    let (v, w) = env.block_velocity();
    assert!(v[0].abs() + v[1].abs() + w.abs() < 1e-4, "still moving: {v:?} {w}");
}

#[test]
fn reset_samples_the_documented_ranges() {
    let mut env = PushTEnv::new();
    let (mut r_min, mut r_max) = (f32::INFINITY, 0.0f32);
    let (mut yaw_min, mut yaw_max) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut p_max = 0.0f32;
    let mut clearance_min = f32::INFINITY;
    for seed in 0..400 {
        let obs = env.reset(seed);
        let (x, y) = (obs[2], obs[3]);
        let r = (x * x + y * y).sqrt();
        let yaw = env.block_pose().yaw;
        let p = [obs[0], obs[1]];
        let clearance = ((p[0] - x).powi(2) + (p[1] - y).powi(2)).sqrt();
        assert!((SPAWN_R_MIN - 1e-5..=SPAWN_R_MAX + 1e-5).contains(&r), "seed {seed}: r {r}");
        assert!((-PI..PI).contains(&yaw), "seed {seed}: yaw {yaw}");
        assert!(p[0].abs() <= 0.32 && p[1].abs() <= 0.32, "seed {seed}: pusher {p:?}");
        assert!(clearance >= 0.13, "seed {seed}: pusher {clearance} m from the block");
        r_min = r_min.min(r);
        r_max = r_max.max(r);
        yaw_min = yaw_min.min(yaw);
        yaw_max = yaw_max.max(yaw);
        p_max = p_max.max(p[0].abs()).max(p[1].abs());
        clearance_min = clearance_min.min(clearance);
        assert_eq!((obs[0], obs[1]), (sample_start(seed).1[0], sample_start(seed).1[1]));
    }
    // The draws fill the ranges (a sampler stuck in a corner of them fails here).
    assert!(r_min < 0.11 && r_max > 0.23, "r in [{r_min}, {r_max}]");
    assert!(yaw_min < -2.9 && yaw_max > 2.9, "yaw in [{yaw_min}, {yaw_max}]");
    assert!(p_max > 0.3, "pusher reach {p_max}");
    assert!(clearance_min < 0.15, "closest pusher {clearance_min}");
}

#[test]
fn reset_spreads_blocks_uniformly_by_area() {
    // Uniform by area: the inner half of the annulus' area lies inside
    // sqrt((r_min² + r_max²) / 2) ≈ 0.184 m.
    let split = ((SPAWN_R_MIN.powi(2) + SPAWN_R_MAX.powi(2)) / 2.0).sqrt();
    let n = 2000;
    let inner = (0..n)
        .filter(|&s| {
            let (b, _) = sample_start(s);
            (b.x * b.x + b.y * b.y).sqrt() < split
        })
        .count();
    let frac = inner as f32 / n as f32;
    assert!((0.46..0.54).contains(&frac), "inner-half fraction {frac}");
}

#[test]
fn reset_to_clamps_starts_outside_the_walls() {
    let mut env = PushTEnv::new();
    env.reset_to(Pose { x: 0.5, y: -0.9, yaw: 0.4 }, [2.0, f32::NAN]);
    for p in geom::t_outline_world(env.block_pose()) {
        assert!(p[0].abs() <= WALL_INNER + 1e-5 && p[1].abs() <= WALL_INNER + 1e-5, "{p:?}");
    }
    let p = env.pusher_pos();
    assert!(p[0] <= WALL_INNER - PUSHER_RADIUS + 1e-6);
    assert!(p[0].is_finite() && p[1].is_finite());
    assert!(geom::distance_to_block(env.block_pose(), p) >= PUSHER_RADIUS);

    // A NaN block pose is read as the goal pose.
    env.reset_to(Pose { x: f32::NAN, y: f32::INFINITY, yaw: f32::NAN }, FAR_CORNER);
    assert_eq!(env.block_pose(), AT_GOAL);
}

#[test]
fn reset_to_moves_an_overlapping_pusher_to_the_nearest_free_spot() {
    let mut env = PushTEnv::new();
    // Inside the bar, and against a block pressed to the wall.
    for (block, pusher) in
        [(AT_GOAL, [0.02, 0.0]), (Pose { x: 0.33, y: 0.0, yaw: 0.0 }, [0.385, 0.0])]
    {
        env.reset_to(block, pusher);
        let b = env.block_pose();
        let p = env.pusher_pos();
        let d = geom::distance_to_block(b, p);
        assert!(d >= PUSHER_RADIUS, "{pusher:?} -> {p:?} still overlaps ({d})");
        let moved = ((p[0] - pusher[0]).powi(2) + (p[1] - pusher[1]).powi(2)).sqrt();
        assert!(moved < 0.1, "{pusher:?} -> {p:?} moved {moved}");
        // The physics then starts calm: nothing is shot away.
        env.step([0.0, 0.0]);
        let b2 = env.block_pose();
        assert!((b2.x - b.x).abs() + (b2.y - b.y).abs() < 0.005, "{b:?} -> {b2:?}");
    }
}

#[test]
fn try_reset_to_names_what_is_wrong() {
    let mut env = PushTEnv::new();
    env.reset(0);
    let before = env.obs();
    let cases = [
        (Pose { x: f32::NAN, ..AT_GOAL }, FAR_CORNER, "non-finite"),
        (Pose { x: 0.35, ..AT_GOAL }, FAR_CORNER, "walls"),
        (AT_GOAL, [0.39, 0.0], "outside the walls"),
        (AT_GOAL, [0.0, 0.02], "overlaps"),
    ];
    for (block, pusher, needle) in cases {
        let err = env.try_reset_to(block, pusher).expect_err("invalid start");
        let msg = err.to_string();
        assert!(msg.contains(needle), "{msg}");
        assert_eq!(env.obs(), before, "a refused start leaves the env as it was");
    }
    assert!(matches!(env.try_reset_to(AT_GOAL, [0.0, 0.02]), Err(ResetError::Overlap { .. })));
    assert!(env.try_reset_to(AT_GOAL, FAR_CORNER).is_ok());
}

#[test]
fn env_is_send() {
    fn is_send<T: Send>() {}
    is_send::<PushTEnv>();
}
