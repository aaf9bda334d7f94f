//! Behaviour-cloning training: MSE loss, backprop, Adam.

use crate::backprop::{check_batch, HalvedPass};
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
/// needs, sized once for `max_batch` rows: a step allocates only the two short
/// lists of slices that split Adam's update between the threads (the `sgemm`
/// calls allocate their own packing buffers). Each batch is split into two
/// fixed halves whose passes run on two threads when rayon has them; their
/// gradients are added in a fixed order. So the same network, batches and
/// learning rates give bit-identical results on the same machine, with any
/// number of threads.
#[derive(Clone, Debug)]
pub struct Trainer {
    mlp: Mlp,
    pass: HalvedPass,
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
        Trainer {
            pass: HalvedPass::new(mlp.sizes(), max_batch),
            m: zeros.clone(),
            v: zeros,
            mlp,
            t: 0,
        }
    }

    /// One Adam step on the MSE of this batch (`x`: `(n, input_dim)`,
    /// `y`: `(n, output_dim)`, row-major; `n` is read off `x`) with learning
    /// rate `lr`. Returns the batch loss before the update.
    ///
    /// Called from outside rayon's pool, the step first moves onto one of its
    /// workers, so that both halves of the batch and of the Adam update are
    /// handed over within the pool rather than each woken from outside.
    ///
    /// The update is `torch.optim.Adam`'s (β1 0.9, β2 0.999, ε 1e-8,
    /// bias-corrected, no weight decay), per parameter `p` with gradient `g`
    /// at step `t`:
    /// `m ← m + (1−β1)(g − m)`, `v ← β2·v + (1−β2)·g²`,
    /// `p ← p − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)`,
    /// except that a moment below f32's normal range is set to 0 (see `flush`).
    ///
    /// # Panics
    /// If `x` is empty or not whole rows, `n > max_batch`, or `y` does not
    /// hold `n` rows.
    pub fn step(&mut self, x: &[f32], y: &[f32], lr: f32) -> f32 {
        if rayon::current_thread_index().is_none() {
            return rayon::scope(|_| self.step(x, y, lr));
        }
        let inputs = self.mlp.input_dim();
        assert!(
            x.len() % inputs == 0,
            "Trainer::step: x has {} values, not whole rows of {inputs} inputs",
            x.len()
        );
        let n = x.len() / inputs;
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
        let adam = Adam {
            step_size: (f64::from(lr) / bias1) as f32,
            bias2_sqrt: bias2.sqrt() as f32,
            one_minus_b1: (1.0 - f64::from(ADAM_BETA1)) as f32,
            one_minus_b2: (1.0 - f64::from(ADAM_BETA2)) as f32,
        };

        // Every parameter's update is independent of the others, so the two threads
        // take the first and the second half of each tensor: same bits either way.
        let (grads_a, grads_b) = self.pass.grads();
        let (mut first, mut second) = (Vec::new(), Vec::new());
        let tensors = self.mlp.params_mut().iter_mut().zip(&mut self.m).zip(&mut self.v);
        for (i, ((p, m), v)) in tensors.enumerate() {
            let mid = p.len() / 2;
            let (p, m, v) = (p.split_at_mut(mid), m.split_at_mut(mid), v.split_at_mut(mid));
            let (ga, gb) = (grads_a[i].split_at(mid), grads_b.map(|g| g[i].split_at(mid)));
            first.push((p.0, ga.0, gb.map(|g| g.0), m.0, v.0));
            second.push((p.1, ga.1, gb.map(|g| g.1), m.1, v.1));
        }
        let run = |part: Vec<Part>| {
            part.into_iter().for_each(|(p, ga, gb, m, v)| adam.update(p, ga, gb, m, v))
        };
        rayon::join(|| run(first), || run(second));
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

/// Zero for a value below f32's normal range. A dead ReLU unit's gradient is exactly 0, so
/// its first moment decays by β1 every step and turns subnormal after a few hundred steps;
/// x86 computes on subnormals through a slow microcode path, which made such moments a
/// third of a training step. Flushing them changes the update by less than f32 resolves.
fn flush(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE {
        0.0
    } else {
        x
    }
}

/// One slice of a tensor's Adam update: parameters, the two halves' gradients (the second
/// absent for a one-row batch), first and second moments.
type Part<'a> = (&'a mut [f32], &'a [f32], Option<&'a [f32]>, &'a mut [f32], &'a mut [f32]);

/// The scalars of one Adam step.
#[derive(Clone, Copy)]
struct Adam {
    step_size: f32,
    bias2_sqrt: f32,
    one_minus_b1: f32,
    one_minus_b2: f32,
}

impl Adam {
    /// Updates `p` with the gradient `ga + gb`.
    fn update(&self, p: &mut [f32], ga: &[f32], gb: Option<&[f32]>, m: &mut [f32], v: &mut [f32]) {
        // Equal lengths, stated up front, let the compiler drop the bounds checks and
        // vectorise the square root and the divisions.
        let len = p.len();
        let (ga, m, v) = (&ga[..len], &mut m[..len], &mut v[..len]);
        match gb {
            Some(gb) => {
                let gb = &gb[..len];
                for i in 0..len {
                    self.one(&mut p[i], ga[i] + gb[i], &mut m[i], &mut v[i]);
                }
            }
            None => {
                for i in 0..len {
                    self.one(&mut p[i], ga[i], &mut m[i], &mut v[i]);
                }
            }
        }
    }

    #[inline(always)]
    fn one(&self, p: &mut f32, g: f32, m: &mut f32, v: &mut f32) {
        *m = flush(*m + self.one_minus_b1 * (g - *m));
        *v = flush(ADAM_BETA2 * *v + self.one_minus_b2 * g * g);
        let denom = v.sqrt() / self.bias2_sqrt + ADAM_EPS;
        *p -= self.step_size * (*m / denom);
    }
}
