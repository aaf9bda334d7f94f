//! Behaviour-cloning training: MSE loss, backprop, Adam.

use crate::backprop::{check_batch, Pass};
use crate::Mlp;

/// Adam's first-moment decay (PyTorch's default).
pub const ADAM_BETA1: f32 = 0.9;
/// Adam's second-moment decay (PyTorch's default).
pub const ADAM_BETA2: f32 = 0.999;
/// Adam's denominator guard (PyTorch's default).
pub const ADAM_EPS: f32 = 1e-8;

/// Trains an [`Mlp`] with Adam on the MSE loss, one batch per [`Trainer::step`].
///
/// It owns the network, Adam's moment estimates and every buffer a step
/// needs, sized once for `max_batch` rows: a step allocates nothing itself
/// (the `sgemm` calls allocate their own packing buffers). Arithmetic is
/// single-threaded and in a fixed order, so the same network, batches and
/// learning rates give bit-identical results on the same machine.
#[derive(Clone, Debug)]
pub struct Trainer {
    mlp: Mlp,
    pass: Pass,
    /// Adam's first and second moments, shaped like `mlp.params()`.
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    /// Adam steps taken so far.
    t: u64,
}

impl Trainer {
    /// A trainer for `mlp` accepting batches of up to `max_batch` rows.
    ///
    /// # Panics
    /// If `max_batch == 0`.
    pub fn new(mlp: Mlp, max_batch: usize) -> Trainer {
        assert!(max_batch > 0, "Trainer::new: max_batch must be at least 1");
        let zeros: Vec<Vec<f32>> = mlp.params().iter().map(|p| vec![0.0; p.len()]).collect();
        Trainer { pass: Pass::new(mlp.sizes(), max_batch), m: zeros.clone(), v: zeros, mlp, t: 0 }
    }

    /// One Adam step on the MSE of this batch (`x`: `(n, input_dim)`,
    /// `y`: `(n, output_dim)`, row-major) with learning rate `lr`. Returns the
    /// batch loss before the update.
    ///
    /// The update is `torch.optim.Adam`'s (β1 0.9, β2 0.999, ε 1e-8,
    /// bias-corrected, no weight decay), per parameter `p` with gradient `g`
    /// at step `t`:
    /// `m ← m + (1−β1)(g − m)`, `v ← β2·v + (1−β2)·g²`,
    /// `p ← p − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)`.
    ///
    /// # Panics
    /// If `n == 0`, `n > max_batch`, or `x`, `y` do not hold `n` rows.
    pub fn step(&mut self, x: &[f32], y: &[f32], n: usize, lr: f32) -> f32 {
        check_batch("Trainer::step", &self.mlp, x, y, n);
        assert!(
            n <= self.pass.max_batch,
            "Trainer::step: batch of {n} rows exceeds max_batch = {}; build the Trainer with a larger max_batch",
            self.pass.max_batch
        );
        let loss = self.pass.run(&self.mlp, x, y, n);

        self.t += 1;
        // Scalars in f64 as PyTorch computes them (Python floats), then f32.
        let t = self.t as f64;
        let bias1 = 1.0 - f64::from(ADAM_BETA1).powf(t);
        let bias2 = 1.0 - f64::from(ADAM_BETA2).powf(t);
        let step_size = (f64::from(lr) / bias1) as f32;
        let bias2_sqrt = bias2.sqrt() as f32;
        let (b1, b2) = ((1.0 - f64::from(ADAM_BETA1)) as f32, ADAM_BETA2);
        let one_minus_b2 = (1.0 - f64::from(ADAM_BETA2)) as f32;

        let params = self.mlp.params_mut();
        for (((p, g), m), v) in
            params.iter_mut().zip(&self.pass.grads).zip(&mut self.m).zip(&mut self.v)
        {
            for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m += b1 * (g - *m);
                *v = b2 * *v + one_minus_b2 * g * g;
                let denom = v.sqrt() / bias2_sqrt + ADAM_EPS;
                *p -= step_size * (*m / denom);
            }
        }
        loss
    }

    /// The network as trained so far.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The largest batch `step` accepts.
    pub fn max_batch(&self) -> usize {
        self.pass.max_batch
    }

    /// Adam steps taken so far.
    pub fn steps_taken(&self) -> u64 {
        self.t
    }

    /// Ends training and hands back the network.
    pub fn into_mlp(self) -> Mlp {
        self.mlp
    }
}
