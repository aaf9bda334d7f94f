//! Evaluation episodes per second: one PushT episode driven by the chapter's policy network
//! (10 -> 256 -> 256 -> 2), on one core. An untrained network never succeeds, so every
//! episode runs the full 300 control steps: the cost of a failed evaluation episode, which
//! is what most of BC's evaluations are.
//!
//! Run: cargo bench -p dagger --bench eval

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nn::Mlp;
use pusht::{PushTEnv, ACT_DIM, MAX_STEPS, OBS_DIM};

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

fn bench(c: &mut Criterion) {
    let net = Mlp::new(&[OBS_DIM, 256, 256, ACT_DIM], 0);
    assert_eq!(episode(&net, 7), MAX_STEPS, "an untrained policy should run to the cap");
    let mut group = c.benchmark_group("eval");
    group.sample_size(20).throughput(Throughput::Elements(1));
    let mut start = 0;
    group.bench_function("episode_300_steps", |b| {
        b.iter(|| {
            start += 1;
            episode(&net, start)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
