//! The costs the chapter's run time is made of: one training step at the
//! chapter's batch size, and one forward pass of a single observation (what a
//! rollout pays every control step).
//!
//! Run: `cargo bench -p nn --bench train_step`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nn::{Mlp, Trainer};
use rand::distributions::{Distribution, Uniform};
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// The chapter's policy: obs[10] → 256 → 256 → action[2].
const SIZES: [usize; 4] = [10, 256, 256, 2];
const BATCH: usize = 256;

fn uniform(len: usize, seed: u64) -> Vec<f32> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let dist = Uniform::new(-1.0f32, 1.0);
    (0..len).map(|_| dist.sample(&mut rng)).collect()
}

fn train_step(c: &mut Criterion) {
    let x = uniform(BATCH * SIZES[0], 1);
    let y = uniform(BATCH * SIZES[3], 2);
    let mut trainer = Trainer::new(Mlp::new(&SIZES, 0), BATCH);
    c.bench_function("train_step/batch256/10-256-256-2", |b| {
        b.iter(|| black_box(trainer.step(black_box(&x), black_box(&y), 1e-3)))
    });
}

fn forward(c: &mut Criterion) {
    let mlp = Mlp::new(&SIZES, 0);
    let obs = uniform(SIZES[0], 3);
    c.bench_function("forward/batch1/10-256-256-2", |b| {
        b.iter(|| black_box(mlp.forward(black_box(&obs), 1)))
    });
    let x = uniform(BATCH * SIZES[0], 4);
    c.bench_function("forward/batch256/10-256-256-2", |b| {
        b.iter(|| black_box(mlp.forward(black_box(&x), BATCH)))
    });
}

criterion_group!(benches, train_step, forward);
criterion_main!(benches);
