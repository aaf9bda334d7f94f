//! Control steps per second of one PushT env on one core.
//!
//! `cargo bench -p pusht --bench step`. The throughput line ("thrpt") is in control steps
//! per second (one element = one control step = 10 physics steps).
//!
//! - `env_step/expert_episode`: replays a recorded 300-step expert episode (contact-rich:
//!   the block is pushed most of the time), resetting the env before each replay.
//! - `env_step/free_pusher`: the pusher moving in open space, no contact with the block.
//! - `expert_act`: the expert's decision alone, over the observations of that episode.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use pusht::{Expert, Obs, PushTEnv, MAX_STEPS};

const SEED: u64 = 0;

/// 300 steps of expert actions and the observations they were chosen from: the episode on
/// `SEED`, and when it ends the episodes on the next seeds, so the stream is pushing
/// throughout.
fn recorded_episode() -> (Vec<[f32; 2]>, Vec<Obs>) {
    let mut env = PushTEnv::new();
    let mut expert = Expert::new();
    let mut obs = env.reset(SEED);
    let mut acts = Vec::with_capacity(MAX_STEPS);
    let mut seen = Vec::with_capacity(MAX_STEPS);
    let mut seed = SEED;
    while acts.len() < MAX_STEPS {
        let a = expert.act(&obs);
        acts.push(a);
        seen.push(obs);
        let step = env.step(a);
        obs = step.obs;
        if step.done {
            seed += 1;
            obs = env.reset(seed);
            expert.reset();
        }
    }
    (acts, seen)
}

fn bench_step(c: &mut Criterion) {
    let (acts, seen) = recorded_episode();
    let mut group = c.benchmark_group("env_step");
    group.throughput(Throughput::Elements(acts.len() as u64));
    group.sample_size(30);
    let mut env = PushTEnv::new();
    group.bench_function("expert_episode", |b| {
        b.iter(|| {
            // Replays the recorded stream; resets happen where the recording reset.
            let mut seed = SEED;
            env.reset(seed);
            for a in &acts {
                if env.step(*a).done {
                    seed += 1;
                    env.reset(seed);
                }
            }
            black_box(env.obs())
        })
    });
    group.bench_function("free_pusher", |b| {
        b.iter(|| {
            env.reset(SEED);
            for i in 0..acts.len() {
                let a = if (i / 10) % 2 == 0 { [0.3, 0.0] } else { [-0.3, 0.0] };
                env.step(black_box(a));
            }
            black_box(env.obs())
        })
    });
    group.finish();

    let mut group = c.benchmark_group("expert_act");
    group.throughput(Throughput::Elements(seen.len() as u64));
    let mut expert = Expert::new();
    group.bench_function("recorded_observations", |b| {
        b.iter(|| {
            expert.reset();
            let mut acc = 0.0f32;
            for o in &seen {
                acc += expert.act(black_box(o))[0];
            }
            black_box(acc)
        })
    });
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
