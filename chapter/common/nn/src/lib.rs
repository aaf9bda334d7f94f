//! The network arithmetic the chapters train: a small f32 MLP with
//! hand-written backprop, MSE loss, Adam, PyTorch-style initialisation,
//! min/max input scaling and safetensors save/load.
//!
//! Every matrix product is `gemm::matmul`, whose every element is the sum of
//! its products in index order, so its bits do not depend on the CPU's vector
//! instructions. A training step splits its batch into two fixed halves (run on
//! two threads when rayon has them, their gradients added in a fixed order), so
//! the same seed gives bit-identical weights and bit-identical training on any
//! machine, whatever the thread count.
//!
//! ```
//! use nn::{Mlp, Trainer};
//!
//! // Learn y = 2x on four points.
//! let x = [0.0, 0.5, 1.0, 1.5];
//! let y = [0.0, 1.0, 2.0, 3.0];
//! let mut trainer = Trainer::new(Mlp::new(&[1, 16, 1], 0), 4);
//! let first = trainer.step(&x, &y, 1e-2);
//! let mut last = first;
//! for _ in 0..200 {
//!     last = trainer.step(&x, &y, 1e-2);
//! }
//! assert!(last < first / 10.0);
//! let prediction = trainer.mlp().forward(&[1.0], 1); // (1, 1) -> (1, 1)
//! assert!((prediction[0] - 2.0).abs() < 0.5);
//! ```

mod backprop;
mod error;
mod gemm;
mod mlp;
mod safetensors;
mod scale;
mod train;

pub use backprop::mse_grad;
pub use error::NnError;
pub use mlp::Mlp;
pub use safetensors::Loaded;
pub use scale::MinMax;
pub use train::{Trainer, ADAM_BETA1, ADAM_BETA2, ADAM_EPS};
