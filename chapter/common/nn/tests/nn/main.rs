//! The crate's tests, one module per feature.

mod adam;
mod determinism;
mod gradients;
mod safetensors_io;
mod training;

use rand::distributions::{Distribution, Uniform};
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// `len` values drawn from U(lo, hi) with a fixed seed.
pub fn uniform(len: usize, lo: f32, hi: f32, seed: u64) -> Vec<f32> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let dist = Uniform::new(lo, hi);
    (0..len).map(|_| dist.sample(&mut rng)).collect()
}

/// The raw bits of every parameter, for bit-exact comparisons (`==` on f32
/// would treat 0.0 and -0.0 as equal and NaN as unequal).
pub fn bits(mlp: &nn::Mlp) -> Vec<Vec<u32>> {
    mlp.params().iter().map(|p| p.iter().map(|v| v.to_bits()).collect()).collect()
}
