use pusht::env::sample_start;
use pusht::{Expert, Pose, PushTEnv, MAX_STEPS};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Runs one expert episode from `reset(seed)`; returns (success, control steps).
fn episode(seed: u64, noise: f32) -> (bool, usize) {
    let mut env = PushTEnv::new();
    let mut expert = if noise > 0.0 { Expert::with_noise(noise, seed) } else { Expert::new() };
    let mut obs = env.reset(seed);
    expert.reset();
    loop {
        let step = env.step(expert.act(&obs));
        obs = step.obs;
        if step.done {
            return (step.success, env.steps());
        }
    }
}

fn successes(seeds: std::ops::Range<u64>, noise: f32) -> usize {
    seeds.filter(|&s| episode(s, noise).0).count()
}

#[test]
fn expert_solves_seeds_0_to_9() {
    let n = successes(0..10, 0.0);
    assert!(n >= 9, "expert solved {n}/10");
}

#[test]
fn expert_solves_48_of_seeds_0_to_49_without_noise() {
    let n = successes(0..50, 0.0);
    assert!(n >= 48, "expert solved {n}/50");
}

#[test]
fn expert_solves_45_of_seeds_0_to_49_with_noise_0_08() {
    let n = successes(0..50, 0.08);
    assert!(n >= 45, "noisy expert solved {n}/50");
}

#[test]
#[ignore = "slow sweep: cargo test -p pusht --release -- --ignored"]
fn expert_solves_seeds_0_to_499_with_and_without_noise() {
    let clean = successes(0..500, 0.0);
    let noisy = successes(0..500, 0.08);
    assert!(clean >= 490, "expert solved {clean}/500");
    assert!(noisy >= 475, "noisy expert solved {noisy}/500");
}

#[test]
fn expert_recovers_from_states_a_random_policy_leads_to() {
    // DAgger asks the expert about states the learner visits: here a random policy drives
    // for a while (shoving the block around), then the expert takes over.
    let mut solved = 0;
    for seed in 0..10u64 {
        let mut env = PushTEnv::new();
        let mut rng = Pcg64::seed_from_u64(1000 + seed);
        let mut obs = env.reset(seed);
        let mut expert = Expert::new();
        let random_steps = 40;
        for _ in 0..random_steps {
            // The expert sees these states too (its labels are not used), as in DAgger.
            expert.act(&obs);
            obs = env.step([rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)]).obs;
        }
        let mut success = false;
        while env.steps() < MAX_STEPS {
            let step = env.step(expert.act(&obs));
            obs = step.obs;
            if step.success {
                success = true;
                break;
            }
        }
        solved += usize::from(success);
    }
    assert!(solved >= 8, "recovered {solved}/10");
}

/// Runs the expert from an explicit start; true if success latches within the episode.
fn solves_from(block: Pose, pusher: [f32; 2]) -> bool {
    let mut env = PushTEnv::new();
    let mut expert = Expert::new();
    let mut obs = env.reset_to(block, pusher);
    loop {
        let step = env.step(expert.act(&obs));
        obs = step.obs;
        if step.done {
            return step.success;
        }
    }
}

#[test]
fn expert_frees_a_block_lying_flat_against_each_wall() {
    // The bar flush against a wall: no push through the bar's centre can be staged
    // behind it, so the expert must lever it off the wall first.
    let cases = [
        (Pose { x: 0.0, y: 0.375, yaw: 0.0 }, [0.1, 0.1]),
        (Pose { x: 0.2, y: 0.375, yaw: 0.0 }, [-0.1, 0.0]),
        (Pose { x: -0.375, y: 0.0, yaw: -core::f32::consts::FRAC_PI_2 }, [0.0, 0.1]),
        (Pose { x: 0.0, y: -0.375, yaw: core::f32::consts::PI }, [0.1, 0.0]),
    ];
    for (block, pusher) in cases {
        assert!(solves_from(block, pusher), "stuck from {block:?}");
    }
}

#[test]
fn expert_leaves_the_notch_between_block_and_wall() {
    // The pusher starts wedged between the T's bar and stem, next to a wall; backing off
    // along one face's normal would bounce it between the two faces forever.
    let block = Pose { x: 0.322_328_1, y: -0.303_026_5, yaw: 2.747_043 };
    assert!(solves_from(block, [0.343_86, -0.281_557_7]));
}

#[test]
fn expert_gives_bounded_finite_labels_from_arbitrary_states() {
    let mut rng = Pcg64::seed_from_u64(5);
    let mut env = PushTEnv::new();
    let mut expert = Expert::new();
    for _ in 0..300 {
        let block = Pose {
            x: rng.gen_range(-0.4..0.4),
            y: rng.gen_range(-0.4..0.4),
            yaw: rng.gen_range(-4.0..4.0),
        };
        let obs = env.reset_to(block, [rng.gen_range(-0.4..0.4), rng.gen_range(-0.4..0.4)]);
        let a = expert.act(&obs);
        assert!(a.iter().all(|v| v.is_finite() && v.abs() <= 1.0), "{a:?} for {obs:?}");
    }
    // A garbled observation gets a still pusher, not a panic.
    let mut obs = env.obs();
    obs[3] = f32::NAN;
    assert_eq!(expert.act(&obs), [0.0, 0.0]);
    obs = env.obs();
    obs[4] = 0.0;
    obs[5] = 0.0;
    assert_eq!(expert.act(&obs), [0.0, 0.0]);
}

#[test]
fn expert_holds_still_inside_the_tolerances() {
    let mut env = PushTEnv::new();
    let obs = env.reset_to(Pose { x: 0.01, y: -0.01, yaw: 0.1 }, [0.2, 0.2]);
    let mut expert = Expert::new();
    assert_eq!(expert.act(&obs), [0.0, 0.0]);
    assert_eq!(expert.phase(), "hold");
}

#[test]
fn expert_is_deterministic_and_its_noise_is_seeded() {
    let (start, pusher) = sample_start(4);
    let labels = |expert: &mut Expert| {
        let mut env = PushTEnv::new();
        let mut obs = env.reset_to(start, pusher);
        (0..40)
            .map(|_| {
                let a = expert.act(&obs);
                obs = env.step(a).obs;
                a.map(f32::to_bits)
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(labels(&mut Expert::new()), labels(&mut Expert::new()));
    let a = labels(&mut Expert::with_noise(0.08, 1));
    assert_eq!(a, labels(&mut Expert::with_noise(0.08, 1)));
    assert_ne!(a, labels(&mut Expert::with_noise(0.08, 2)));
    assert_ne!(a, labels(&mut Expert::new()));
}

#[test]
fn expert_action_depends_on_the_observation_alone() {
    // DAgger's relabelling assumes a policy: along the expert's own episodes (and after a
    // random prefix, in states it would not reach), a freshly built expert asked about the
    // same observation gives the running one's action, bit for bit.
    let mut frames = 0;
    for seed in 0..10u64 {
        let mut env = PushTEnv::new();
        let mut rng = Pcg64::seed_from_u64(2000 + seed);
        let mut expert = Expert::new();
        let mut obs = env.reset(seed);
        for step in 0..MAX_STEPS {
            let a = expert.act(&obs);
            assert_eq!(a.map(f32::to_bits), Expert::new().act(&obs).map(f32::to_bits));
            frames += 1;
            let executed =
                if step < 20 { [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)] } else { a };
            let out = env.step(executed);
            if out.done {
                break;
            }
            obs = out.obs;
        }
    }
    assert!(frames > 500, "only {frames} frames compared");
}

#[test]
fn expert_noise_has_the_asked_for_spread() {
    // At the goal the clean action is 0, so the actions are the noise itself.
    let mut env = PushTEnv::new();
    let obs = env.reset_to(Pose { x: 0.0, y: 0.0, yaw: 0.0 }, [0.2, 0.2]);
    let mut expert = Expert::with_noise(0.08, 3);
    let n = 4000;
    let xs: Vec<f32> = (0..n).flat_map(|_| expert.act(&obs)).collect();
    let mean = xs.iter().sum::<f32>() / xs.len() as f32;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / xs.len() as f32;
    assert!(mean.abs() < 0.005, "mean {mean}");
    assert!((var.sqrt() - 0.08).abs() < 0.004, "std {}", var.sqrt());
}

#[test]
fn expert_is_send_and_clone() {
    fn is_send_clone<T: Send + Clone>() {}
    is_send_clone::<Expert>();
}

#[test]
fn expert_leaves_a_touched_block_by_sliding_along_it() {
    // Leaving the block, the expert slides along its surface rather than backing off it:
    // backing off is the opposite of the push a millimetre away, and a clone averages the
    // two into resting against the block. Along its own episodes, wherever it approaches
    // with the pusher within 3 mm of a block well clear of the walls, the action moves
    // mostly along the surface (the expert before this one backed off at 0.2 m/s outward
    // and 0.1 m/s sideways: 0.89 of its speed outward).
    let mut checked = 0;
    for seed in 0..50u64 {
        let mut env = PushTEnv::new();
        let mut expert = Expert::new();
        let mut obs = env.reset(seed);
        loop {
            let a = expert.act(&obs);
            let (block, p) = (env.block_pose(), env.pusher_pos());
            let clearance = |q: [f32; 2]| pusht::geom::distance_to_block(block, q);
            let touching = clearance(p) < pusht::geom::PUSHER_RADIUS + 0.003;
            if expert.phase() == "approach" && touching && block.x.hypot(block.y) < 0.2 {
                let dt = 1e-3;
                let outward = (clearance([p[0] + a[0] * dt, p[1] + a[1] * dt]) - clearance(p)) / dt;
                let speed = a[0].hypot(a[1]);
                assert!(outward < 0.8 * speed, "seed {seed}: backs off at {outward} m/s ({a:?})");
                checked += 1;
            }
            let step = env.step(a);
            if step.done {
                break;
            }
            obs = step.obs;
        }
    }
    assert!(checked > 100, "only {checked} touching approach frames checked");
}
