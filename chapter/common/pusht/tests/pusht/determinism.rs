use pusht::{Expert, PushTEnv};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// A fixed pseudo-random action sequence, energetic enough to hit the block and the walls.
fn actions(seed: u64, n: usize) -> Vec<[f32; 2]> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..n).map(|_| [rng.gen_range(-1.2..1.2), rng.gen_range(-1.2..1.2)]).collect()
}

fn rollout(env: &mut PushTEnv, seed: u64, acts: &[[f32; 2]]) -> Vec<[u32; 10]> {
    let mut out = vec![env.reset(seed).map(f32::to_bits)];
    for a in acts {
        out.push(env.step(*a).obs.map(f32::to_bits));
    }
    out
}

#[test]
fn fresh_envs_reset_with_the_same_seed_are_bit_identical() {
    for seed in [0, 1, 42, u64::MAX] {
        let a = PushTEnv::new().reset(seed).map(f32::to_bits);
        let b = PushTEnv::new().reset(seed).map(f32::to_bits);
        assert_eq!(a, b, "seed {seed}");
    }
    assert_ne!(PushTEnv::new().reset(1), PushTEnv::new().reset(2));
}

#[test]
fn same_seed_and_actions_give_bit_identical_rollouts() {
    let acts = actions(7, 120);
    let a = rollout(&mut PushTEnv::new(), 5, &acts);
    let b = rollout(&mut PushTEnv::new(), 5, &acts);
    assert_eq!(a, b);
    // The rollout did something: the pusher moved.
    assert_ne!(a[0][0..2], a[a.len() - 1][0..2]);
}

#[test]
fn contact_rich_rollouts_are_bit_identical() {
    // Record the expert's actions on one env (it pushes the block around), replay them on
    // a fresh one.
    let mut env = PushTEnv::new();
    let mut expert = Expert::new();
    let mut obs = env.reset(2);
    let mut acts = Vec::new();
    for _ in 0..150 {
        let a = expert.act(&obs);
        acts.push(a);
        obs = env.step(a).obs;
    }
    let a = rollout(&mut PushTEnv::new(), 2, &acts);
    assert_eq!(a[a.len() - 1], obs.map(f32::to_bits));
    assert_eq!(a, rollout(&mut PushTEnv::new(), 2, &acts));
    assert_ne!(a[0][2..6], a[a.len() - 1][2..6], "the block moved");
}

#[test]
fn a_used_env_replays_like_a_fresh_one_after_reset() {
    let acts = actions(9, 80);
    let fresh = rollout(&mut PushTEnv::new(), 11, &acts);
    let mut used = PushTEnv::new();
    rollout(&mut used, 3, &actions(1, 50));
    assert_eq!(rollout(&mut used, 11, &acts), fresh);
}

#[test]
fn side_streams_are_seeded_apart_from_the_reset_stream() {
    let draw = |mut rng: Pcg64| -> Vec<u64> { (0..4).map(|_| rng.gen()).collect() };
    let side = |seed| draw(pusht::env::side_stream(seed));
    assert_eq!(side(7), side(7), "the same seed gives the same stream");
    assert_ne!(side(7), side(8), "another seed gives another stream");
    let reset_stream = draw(Pcg64::seed_from_u64(7));
    assert_ne!(side(7), reset_stream, "not the stream reset(7) draws its start from");
}
