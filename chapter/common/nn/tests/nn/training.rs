//! Training actually learns, and batch handling does not leak between steps.

use nn::{mse_grad, Mlp, Trainer};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::uniform;

/// y = (sin(πx₀) + x₁², x₀·x₁) on x ∈ U(−1, 1)², `n` samples.
fn regression(n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let x = uniform(2 * n, -1.0, 1.0, seed);
    let y = x
        .chunks_exact(2)
        .flat_map(|p| [(std::f32::consts::PI * p[0]).sin() + p[1] * p[1], p[0] * p[1]])
        .collect();
    (x, y)
}

fn loss(mlp: &Mlp, x: &[f32], y: &[f32]) -> f32 {
    mse_grad(mlp, x, y, x.len() / 2).0
}

#[test]
fn training_fits_a_small_regression_problem() {
    let (x, y) = regression(512, 1);
    let (x_test, y_test) = regression(256, 2);
    let batch = 64;
    let mut trainer = Trainer::new(Mlp::new(&[2, 64, 64, 2], 0), batch);
    let (train_before, test_before) =
        (loss(trainer.mlp(), &x, &y), loss(trainer.mlp(), &x_test, &y_test));

    let mut rng = Pcg64::seed_from_u64(3);
    let mut order: Vec<usize> = (0..512).collect();
    let (mut xb, mut yb) = (vec![0.0; 2 * batch], vec![0.0; 2 * batch]);
    for _epoch in 0..200 {
        order.shuffle(&mut rng);
        for rows in order.chunks_exact(batch) {
            for (slot, &r) in rows.iter().enumerate() {
                xb[2 * slot..2 * slot + 2].copy_from_slice(&x[2 * r..2 * r + 2]);
                yb[2 * slot..2 * slot + 2].copy_from_slice(&y[2 * r..2 * r + 2]);
            }
            trainer.step(&xb, &yb, 3e-3);
        }
    }
    let (train_after, test_after) =
        (loss(trainer.mlp(), &x, &y), loss(trainer.mlp(), &x_test, &y_test));
    assert!(
        train_after < 0.02 * train_before,
        "training loss went from {train_before} to only {train_after}"
    );
    assert!(
        test_after < 0.05 * test_before,
        "held-out loss went from {test_before} to only {test_after}"
    );
}

#[test]
fn a_partial_batch_after_a_full_one_sees_no_stale_rows() {
    let mlp = Mlp::new(&[2, 16, 2], 4);
    let (x, y) = regression(32, 5);
    let mut trainer = Trainer::new(mlp, 32);
    trainer.step(&x, &y, 1e-3);
    // The step's loss is the loss of the first 7 rows alone, as computed on
    // freshly allocated buffers.
    let expected = mse_grad(trainer.mlp(), &x[..14], &y[..14], 7).0;
    let got = trainer.step(&x[..14], &y[..14], 1e-3);
    assert_eq!(got.to_bits(), expected.to_bits());
}

#[test]
fn step_returns_the_loss_before_the_update() {
    let (x, y) = regression(16, 6);
    let mlp = Mlp::new(&[2, 8, 2], 7);
    let before = mse_grad(&mlp, &x, &y, 16).0;
    let mut trainer = Trainer::new(mlp, 16);
    assert_eq!(trainer.step(&x, &y, 1e-2).to_bits(), before.to_bits());
    assert!(loss(trainer.mlp(), &x, &y) < before);
}
