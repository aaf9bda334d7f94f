//! The network: a stack of fully connected layers with ReLU between them.

use rand::distributions::{Distribution, Uniform};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::backprop;
use crate::NnError;

/// A multilayer perceptron `sizes[0] → sizes[1] → … → sizes[L]`: `L` linear
/// layers, ReLU after every layer but the last, a linear output.
///
/// Layer `i` computes `y = x · Wᵢᵀ + bᵢ` with `Wᵢ` of shape
/// `(sizes[i+1], sizes[i])` stored row-major (PyTorch's `nn.Linear` layout)
/// and `bᵢ` of length `sizes[i+1]`. All arithmetic is f32.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    /// `w0, b0, w1, b1, …`, the order `mse_grad` returns gradients in.
    params: Vec<Vec<f32>>,
}

impl Mlp {
    /// A freshly initialised network, like PyTorch's `nn.Linear` default:
    /// every weight and bias of layer `i` drawn from
    /// `U(−1/√sizes[i], 1/√sizes[i])`, layer by layer, weights (row-major)
    /// before biases, from `Pcg64::seed_from_u64(seed)`.
    ///
    /// # Panics
    /// If `sizes` has fewer than two entries or any entry is zero.
    pub fn new(sizes: &[usize], seed: u64) -> Mlp {
        check_sizes(sizes);
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut params = Vec::with_capacity(2 * (sizes.len() - 1));
        for pair in sizes.windows(2) {
            let (fan_in, fan_out) = (pair[0], pair[1]);
            let bound = 1.0 / (fan_in as f32).sqrt();
            let dist = Uniform::new(-bound, bound);
            let w: Vec<f32> = (0..fan_out * fan_in).map(|_| dist.sample(&mut rng)).collect();
            let b: Vec<f32> = (0..fan_out).map(|_| dist.sample(&mut rng)).collect();
            params.push(w);
            params.push(b);
        }
        Mlp { sizes: sizes.to_vec(), params }
    }

    /// A network with the given parameters, in the order `w0, b0, w1, b1, …`
    /// (shapes as documented on [`Mlp`]).
    pub fn from_params(sizes: &[usize], params: Vec<Vec<f32>>) -> Result<Mlp, NnError> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(NnError::Params {
                reason: format!(
                    "sizes {sizes:?} must list at least an input and an output size, all non-zero"
                ),
            });
        }
        let layers = sizes.len() - 1;
        if params.len() != 2 * layers {
            return Err(NnError::Params {
                reason: format!(
                    "sizes {sizes:?} describe {layers} layers, so {} tensors (w0, b0, …) are needed, got {}",
                    2 * layers,
                    params.len()
                ),
            });
        }
        for (i, pair) in sizes.windows(2).enumerate() {
            let (fan_in, fan_out) = (pair[0], pair[1]);
            let (w, b) = (&params[2 * i], &params[2 * i + 1]);
            if w.len() != fan_out * fan_in {
                return Err(NnError::Params {
                    reason: format!(
                        "w{i} has {} values, expected {fan_out}×{fan_in} = {}",
                        w.len(),
                        fan_out * fan_in
                    ),
                });
            }
            if b.len() != fan_out {
                return Err(NnError::Params {
                    reason: format!("b{i} has {} values, expected {fan_out}", b.len()),
                });
            }
        }
        Ok(Mlp { sizes: sizes.to_vec(), params })
    }

    /// Layer widths, input first: e.g. `[10, 256, 256, 2]`.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Width of the input, `sizes()[0]`.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Width of the output, the last entry of `sizes()`.
    pub fn output_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Number of linear layers, `sizes().len() - 1`.
    pub fn num_layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Total number of trainable scalars (weights and biases).
    pub fn num_params(&self) -> usize {
        self.params.iter().map(Vec::len).sum()
    }

    /// The parameters in the order `w0, b0, w1, b1, …`.
    pub fn params(&self) -> &[Vec<f32>] {
        &self.params
    }

    /// Weight of layer `i`, shape `(sizes[i+1], sizes[i])`, row-major.
    pub fn weight(&self, i: usize) -> &[f32] {
        &self.params[2 * i]
    }

    /// Bias of layer `i`, length `sizes[i+1]`.
    pub fn bias(&self, i: usize) -> &[f32] {
        &self.params[2 * i + 1]
    }

    pub(crate) fn params_mut(&mut self) -> &mut [Vec<f32>] {
        &mut self.params
    }

    /// The network applied to `n` rows: `x` is `(n, sizes[0])` row-major, the
    /// result `(n, output_dim)` row-major. Each row's result does not depend on
    /// the other rows in the batch.
    ///
    /// # Panics
    /// If `x.len() != n * input_dim()`.
    pub fn forward(&self, x: &[f32], n: usize) -> Vec<f32> {
        assert_eq!(
            x.len(),
            n * self.input_dim(),
            "Mlp::forward: x has {} values, but n = {n} rows of {} inputs need {}",
            x.len(),
            self.input_dim(),
            n * self.input_dim()
        );
        let mut acts: Vec<Vec<f32>> = self.sizes[1..].iter().map(|&w| vec![0.0; n * w]).collect();
        backprop::forward(self, x, n, &mut acts);
        acts.pop().expect("an Mlp has at least one layer")
    }
}

fn check_sizes(sizes: &[usize]) {
    assert!(
        sizes.len() >= 2 && !sizes.contains(&0),
        "Mlp::new: sizes {sizes:?} must list at least an input and an output size, all non-zero"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_follows_torch_linear_bounds_and_shapes() {
        let mlp = Mlp::new(&[10, 256, 256, 2], 0);
        assert_eq!(mlp.num_params(), 10 * 256 + 256 + 256 * 256 + 256 + 256 * 2 + 2);
        for i in 0..mlp.num_layers() {
            let bound = 1.0 / (mlp.sizes()[i] as f32).sqrt();
            assert_eq!(mlp.weight(i).len(), mlp.sizes()[i + 1] * mlp.sizes()[i]);
            assert_eq!(mlp.bias(i).len(), mlp.sizes()[i + 1]);
            let all = mlp.weight(i).iter().chain(mlp.bias(i));
            let max = all.clone().fold(0.0f32, |m, v| m.max(v.abs()));
            assert!(max <= bound, "layer {i}: |value| {max} exceeds bound {bound}");
            // A uniform draw of thousands of values comes close to the bound.
            if mlp.weight(i).len() > 1000 {
                assert!(max > 0.99 * bound, "layer {i}: max {max} far below bound {bound}");
            }
            let mean = all.clone().sum::<f32>() / all.count() as f32;
            assert!(mean.abs() < 0.1 * bound, "layer {i}: mean {mean} not near 0");
        }
    }

    #[test]
    fn from_params_rejects_wrong_lengths() {
        let err = Mlp::from_params(&[2, 3], vec![vec![0.0; 6], vec![0.0; 2]]).unwrap_err();
        assert!(err.to_string().contains("b0 has 2 values, expected 3"), "{err}");
        let err = Mlp::from_params(&[2, 3], vec![vec![0.0; 5], vec![0.0; 3]]).unwrap_err();
        assert!(err.to_string().contains("w0 has 5 values, expected 3×2"), "{err}");
        let err = Mlp::from_params(&[2, 3, 1], vec![vec![0.0; 6], vec![0.0; 3]]).unwrap_err();
        assert!(err.to_string().contains("4 tensors"), "{err}");
        assert!(Mlp::from_params(&[2], vec![]).is_err());
    }

    #[test]
    #[should_panic(expected = "x has 3 values, but n = 2 rows of 2 inputs need 4")]
    fn forward_panics_on_mismatched_input() {
        Mlp::new(&[2, 1], 0).forward(&[0.0; 3], 2);
    }
}
