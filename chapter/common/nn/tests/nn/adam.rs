//! Adam against updates worked out by hand.

use nn::{Mlp, Trainer};

use crate::bits;

#[test]
fn two_adam_steps_match_the_hand_computed_update() {
    // One linear unit, w = 2, b = 1, inputs 1 and 2, targets 0, lr 0.1.
    let mlp = Mlp::from_params(&[1, 1], vec![vec![2.0], vec![1.0]]).unwrap();
    let mut trainer = Trainer::new(mlp, 2);
    let (x, y, lr) = ([1.0, 2.0], [0.0, 0.0], 0.1);

    // Step 1: predictions 3, 5; loss 17; g_w = 13, g_b = 8.
    // m = 0.1·g, v = 0.001·g²; bias corrections 0.1 and 0.001 give back
    // m̂ = g, v̂ = g², so each parameter moves by lr·g/(|g| + ε) ≈ lr.
    // (Without bias correction w would move by 0.1·1.3/√0.169 ≈ 0.316.)
    let loss = trainer.step(&x, &y, lr);
    assert_eq!(loss, 17.0);
    let (w1, b1) = (2.0 - 0.1 * 13.0 / (13.0 + 1e-8), 1.0 - 0.1 * 8.0 / (8.0 + 1e-8));
    assert_close(trainer.mlp().weight(0)[0], w1, "w after step 1");
    assert_close(trainer.mlp().bias(0)[0], b1, "b after step 1");

    // Step 2: w = 1.9, b = 0.9: predictions 2.8, 4.7;
    // loss (2.8² + 4.7²)/2 = 14.965; g_w = 2.8 + 2·4.7 = 12.2, g_b = 7.5.
    let loss = trainer.step(&x, &y, lr);
    assert_close(loss, 14.965, "loss at step 2");
    // m_w = 0.9·1.3 + 0.1·12.2 = 2.39,  v_w = 0.999·0.169 + 0.001·12.2² = 0.317671
    // m_b = 0.9·0.8 + 0.1·7.5  = 1.47,  v_b = 0.999·0.064 + 0.001·7.5²  = 0.120186
    // bias corrections: 1 − 0.9² = 0.19, 1 − 0.999² = 0.001999
    let w2 = w1 - 0.1 * (2.39 / 0.19) / ((0.317671f64 / 0.001999).sqrt() + 1e-8);
    let b2 = b1 - 0.1 * (1.47 / 0.19) / ((0.120186f64 / 0.001999).sqrt() + 1e-8);
    assert_close(trainer.mlp().weight(0)[0], w2, "w after step 2");
    assert_close(trainer.mlp().bias(0)[0], b2, "b after step 2");
    assert_eq!(trainer.steps_taken(), 2);
}

fn assert_close(got: f32, want: f64, what: &str) {
    // f32 arithmetic on values of order 1: a few ulps.
    assert!((f64::from(got) - want).abs() <= 1e-6, "{what}: got {got}, hand-computed {want}");
}

#[test]
fn zero_learning_rate_leaves_parameters_unchanged() {
    let mlp = Mlp::new(&[3, 8, 2], 5);
    let before = bits(&mlp);
    let mut trainer = Trainer::new(mlp, 4);
    trainer.step(&[0.5; 12], &[1.0; 8], 0.0);
    assert_eq!(bits(trainer.mlp()), before);
}

#[test]
#[should_panic(expected = "batch of 5 rows exceeds max_batch = 4")]
fn step_panics_on_a_batch_larger_than_max_batch() {
    let mut trainer = Trainer::new(Mlp::new(&[1, 1], 0), 4);
    trainer.step(&[0.0; 5], &[0.0; 5], 1e-3);
}

#[test]
#[should_panic(expected = "x has 5 values, not whole rows of 2 inputs")]
fn step_panics_on_inputs_that_are_not_whole_rows() {
    let mut trainer = Trainer::new(Mlp::new(&[2, 1], 0), 4);
    trainer.step(&[0.0; 5], &[0.0; 2], 1e-3);
}
