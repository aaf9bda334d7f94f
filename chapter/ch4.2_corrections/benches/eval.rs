//! Evaluation episodes per second, with the chapter's policy network (10 -> 256 -> 256 -> 2).
//! An untrained network never succeeds, so every episode runs the full 300 control steps:
//! the cost of a failed evaluation episode, which is what most evaluations are.
//!
//! - `episode_300_steps`: one episode on one core, one forward pass per control step.
//! - `lockstep_200_episodes`: what `eval_suites` in `dagger.rs` does with one split: 200
//!   episodes in lock step, one batched forward pass per control step, the physics on
//!   rayon's threads.
//!
//! Run: cargo bench -p dagger --bench eval

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nn::Mlp;
use pusht::{PushTEnv, ACT_DIM, MAX_STEPS, OBS_DIM};
use rayon::prelude::*;

fn episode(net: &Mlp, start: u64) -> usize {
    let mut env = PushTEnv::new();
    let mut obs = env.reset(start);
    loop {
        let y = net.forward(&obs, 1);
        let step = env.step([y[0], y[1]]);
        if step.done {
            return env.steps();
        }
        obs = step.obs;
    }
}

/// Runs one episode per start in lock step; returns the control steps taken in all.
fn lockstep(net: &Mlp, starts: &[u64]) -> usize {
    let mut live: Vec<PushTEnv> = starts.iter().map(|_| PushTEnv::new()).collect();
    live.iter_mut()
        .zip(starts)
        .for_each(|(env, &start)| _ = env.reset(start));
    let mut steps_taken = 0;
    while !live.is_empty() {
        let x: Vec<f32> = live.iter().flat_map(|env| env.obs()).collect();
        let y = net.forward(&x, live.len());
        let actions: Vec<[f32; 2]> = y.chunks_exact(ACT_DIM).map(|a| [a[0], a[1]]).collect();
        let steps: Vec<_> = live
            .par_iter_mut()
            .zip(actions)
            .map(|(env, a)| env.step(a))
            .collect();
        steps_taken += steps.len();
        let mut going = steps.iter().map(|step| !step.done);
        live.retain(|_| going.next() == Some(true));
    }
    steps_taken
}

fn bench(c: &mut Criterion) {
    let net = Mlp::new(&[OBS_DIM, 256, 256, ACT_DIM], 0);
    assert_eq!(
        episode(&net, 7),
        MAX_STEPS,
        "an untrained policy should run to the cap"
    );
    let mut group = c.benchmark_group("eval");
    group.sample_size(20).throughput(Throughput::Elements(1));
    let mut start = 0;
    group.bench_function("episode_300_steps", |b| {
        b.iter(|| {
            start += 1;
            episode(&net, start)
        })
    });
    group.throughput(Throughput::Elements(200));
    group.bench_function("lockstep_200_episodes", |b| {
        b.iter(|| {
            start += 200;
            let starts: Vec<u64> = (start..start + 200).collect();
            assert_eq!(lockstep(&net, &starts), 200 * MAX_STEPS);
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
