//! Forward pass, MSE loss and its backward pass, on preallocated buffers.

use crate::gemm::{matmul, View};
use crate::Mlp;

/// Runs the network on `n` rows of `x`; `acts[i]` (at least `n * sizes[i+1]`
/// long) receives layer `i`'s output, after ReLU for all but the last layer.
pub(crate) fn forward(mlp: &Mlp, x: &[f32], n: usize, acts: &mut [Vec<f32>]) {
    let sizes = mlp.sizes();
    let layers = mlp.num_layers();
    for i in 0..layers {
        let (fan_in, fan_out) = (sizes[i], sizes[i + 1]);
        let (done, rest) = acts.split_at_mut(i);
        let input = if i == 0 { x } else { &done[i - 1][..] };
        let out = &mut rest[0][..n * fan_out];
        // (n, fan_in) · (fan_in, fan_out) -> (n, fan_out); Wᵀ is a stride swap.
        matmul(
            &input[..n * fan_in],
            View::rows(n, fan_in),
            mlp.weight(i),
            View::transposed(fan_out, fan_in),
            out,
        );
        let bias = mlp.bias(i);
        if i + 1 < layers {
            for row in out.chunks_exact_mut(fan_out) {
                for (v, &b) in row.iter_mut().zip(bias) {
                    let z = *v + b;
                    // Written so that NaN propagates, as torch.relu does.
                    *v = if z < 0.0 { 0.0 } else { z };
                }
            }
        } else {
            for row in out.chunks_exact_mut(fan_out) {
                for (v, &b) in row.iter_mut().zip(bias) {
                    *v += b;
                }
            }
        }
    }
}

/// The buffers one forward + backward pass needs, sized for `max_batch` rows,
/// so that a training step allocates nothing.
#[derive(Clone, Debug)]
struct Pass {
    /// Output of each layer, `(max_batch, sizes[i+1])`.
    acts: Vec<Vec<f32>>,
    /// ∂loss/∂(pre-activation output) of each layer, `(max_batch, sizes[i+1])`.
    deltas: Vec<Vec<f32>>,
    /// ∂loss/∂parameter, same order and shapes as `Mlp::params`.
    grads: Vec<Vec<f32>>,
}

impl Pass {
    fn new(sizes: &[usize], max_batch: usize) -> Pass {
        let per_layer =
            || -> Vec<Vec<f32>> { sizes[1..].iter().map(|&w| vec![0.0; max_batch * w]).collect() };
        let grads =
            sizes.windows(2).flat_map(|p| [vec![0.0; p[1] * p[0]], vec![0.0; p[1]]]).collect();
        Pass { acts: per_layer(), deltas: per_layer(), grads }
    }

    /// Forward, squared error and backward into `self.grads` for `n` rows that are
    /// part of a batch of `count` values: the loss is the MSE over the whole batch
    /// (`Σ (ŷ − y)² / count`, like PyTorch's `MSELoss()`), so these rows contribute
    /// `2 (ŷ − y) / count` to ∂loss/∂ŷ. Returns this part's `Σ (ŷ − y)²`.
    /// The caller has checked the slice lengths and `n <= max_batch`.
    fn run(&mut self, mlp: &Mlp, x: &[f32], y: &[f32], n: usize, count: usize) -> f64 {
        let sizes = mlp.sizes();
        let layers = mlp.num_layers();
        forward(mlp, x, n, &mut self.acts);

        let scale = 2.0 / count as f32;
        let mut sum = 0.0f64;
        let out_delta = &mut self.deltas[layers - 1][..n * mlp.output_dim()];
        for ((d, &p), &t) in out_delta.iter_mut().zip(&self.acts[layers - 1]).zip(y) {
            let e = p - t;
            sum += f64::from(e) * f64::from(e);
            *d = scale * e;
        }

        for i in (0..layers).rev() {
            let (fan_in, fan_out) = (sizes[i], sizes[i + 1]);
            let input = if i == 0 { x } else { &self.acts[i - 1][..] };
            let input = &input[..n * fan_in];
            let (below, here) = self.deltas.split_at_mut(i);
            let delta = &here[0][..n * fan_out];

            // ∂W = δᵀ · input: (fan_out, n) · (n, fan_in) -> (fan_out, fan_in)
            matmul(
                delta,
                View::transposed(n, fan_out),
                input,
                View::rows(n, fan_in),
                &mut self.grads[2 * i],
            );
            // ∂b = column sums of δ
            let gb = &mut self.grads[2 * i + 1];
            gb.fill(0.0);
            for row in delta.chunks_exact(fan_out) {
                for (g, &d) in gb.iter_mut().zip(row) {
                    *g += d;
                }
            }
            if i > 0 {
                // δ of the layer below = (δ · W) masked by where its ReLU was active:
                // (n, fan_out) · (fan_out, fan_in) -> (n, fan_in)
                let below = &mut below[i - 1][..n * fan_in];
                matmul(
                    delta,
                    View::rows(n, fan_out),
                    mlp.weight(i),
                    View::rows(fan_out, fan_in),
                    below,
                );
                for (d, &a) in below.iter_mut().zip(input) {
                    // A select, not a conditional store, so that it vectorises.
                    *d = if a > 0.0 { *d } else { 0.0 };
                }
            }
        }
        sum
    }
}

/// A batch's forward and backward pass, split into two fixed halves that run on
/// two threads when rayon has them. The batch's gradient is the halves' sum in a
/// fixed order (first + second), so it does not depend on the thread count.
#[derive(Clone, Debug)]
pub(crate) struct HalvedPass {
    pub max_batch: usize,
    halves: [Pass; 2],
    /// The last run used both halves.
    both: bool,
}

impl HalvedPass {
    pub fn new(sizes: &[usize], max_batch: usize) -> HalvedPass {
        let half = max_batch.div_ceil(2);
        let halves = [Pass::new(sizes, half), Pass::new(sizes, half)];
        HalvedPass { max_batch, halves, both: false }
    }

    /// Forward, MSE loss and backward over `n` rows; returns the loss and leaves
    /// the halves' ∂loss/∂parameter in [`HalvedPass::grads`]. The caller has checked the
    /// slice lengths and `n <= max_batch`.
    pub fn run(&mut self, mlp: &Mlp, x: &[f32], y: &[f32], n: usize) -> f32 {
        let count = n * mlp.output_dim();
        let first = n.div_ceil(2); // rows [0, first) and [first, n)
        let (xa, xb) = x.split_at(first * mlp.input_dim());
        let (ya, yb) = y.split_at(first * mlp.output_dim());
        let [a, b] = &mut self.halves;
        let sum = if first == n {
            a.run(mlp, xa, ya, first, count)
        } else {
            let (sa, sb) = rayon::join(
                || a.run(mlp, xa, ya, first, count),
                || b.run(mlp, xb, yb, n - first, count),
            );
            sa + sb
        };
        self.both = first < n;
        (sum / count as f64) as f32
    }

    /// The two halves' ∂loss/∂parameter of the last [`HalvedPass::run`], in the order
    /// of `Mlp::params`; their sum (first + second) is the batch's. The second is
    /// `None` when the batch had one row.
    pub fn grads(&self) -> (&[Vec<f32>], Option<&[Vec<f32>]>) {
        (&self.halves[0].grads, self.both.then_some(&self.halves[1].grads[..]))
    }
}

/// Panics with a message naming `caller` unless `x`, `y` hold `n` rows.
pub(crate) fn check_batch(caller: &str, mlp: &Mlp, x: &[f32], y: &[f32], n: usize) {
    assert!(n > 0, "{caller}: the batch is empty (n = 0)");
    assert_eq!(
        x.len(),
        n * mlp.input_dim(),
        "{caller}: x has {} values, but n = {n} rows of {} inputs need {}",
        x.len(),
        mlp.input_dim(),
        n * mlp.input_dim()
    );
    assert_eq!(
        y.len(),
        n * mlp.output_dim(),
        "{caller}: y has {} values, but n = {n} rows of {} targets need {}",
        y.len(),
        mlp.output_dim(),
        n * mlp.output_dim()
    );
}

/// Loss and parameter gradients, exposed for finite-difference tests.
///
/// Returns the MSE of `mlp` on the batch (mean over `n × output_dim`, like
/// PyTorch's `MSELoss()`) and its gradient with respect to every parameter,
/// in the order and shapes of [`Mlp::params`] (`w0, b0, w1, b1, …`). This is
/// the very computation `Trainer::step` runs, on freshly allocated buffers.
///
/// # Panics
/// If `n == 0` or `x`, `y` do not hold `n` rows of the network's input and
/// output widths.
pub fn mse_grad(mlp: &Mlp, x: &[f32], y: &[f32], n: usize) -> (f32, Vec<Vec<f32>>) {
    check_batch("mse_grad", mlp, x, y, n);
    let mut pass = HalvedPass::new(mlp.sizes(), n);
    let loss = pass.run(mlp, x, y, n);
    let (first, second) = pass.grads();
    let mut grads = first.to_vec();
    for (g, g2) in grads.iter_mut().zip(second.unwrap_or_default()) {
        for (g, &g2) in g.iter_mut().zip(g2) {
            *g += g2;
        }
    }
    (loss, grads)
}
