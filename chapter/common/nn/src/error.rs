//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong when building a network from outside data or
/// when saving and loading one. Programmer errors (slice lengths that do not
/// match `n × dims`, a batch larger than the trainer was built for) panic
/// with a message instead.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A file could not be read, written or renamed.
    #[error("cannot {action} {path}: {source}")]
    Io {
        /// What was being done: "read", "write", "rename into place" ...
        action: &'static str,
        /// The file concerned.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a well-formed safetensors file, or its tensors are not
    /// named like an MLP's (`layers.{i}.weight`, `layers.{i}.bias`).
    #[error("{path} is not a valid MLP safetensors file: {reason}")]
    Format {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong, and where in the file.
        reason: String,
    },
    /// The file is a well-formed safetensors file, but a layer tensor has a
    /// shape that does not fit the network (wrong rank, or layer sizes that do
    /// not chain).
    #[error("{path}: tensor `{tensor}` has shape {found:?}, but {expected}")]
    Shape {
        /// The file concerned.
        path: PathBuf,
        /// The tensor's name in the file.
        tensor: String,
        /// The shape stored in the file.
        found: Vec<usize>,
        /// What shape it should have had, and why.
        expected: String,
    },
    /// A tensor or metadata name passed to `save_safetensors` cannot be stored.
    #[error("cannot save {path}: {reason}")]
    Name {
        /// The file that was to be written.
        path: PathBuf,
        /// Which name is wrong and what to use instead.
        reason: String,
    },
    /// Parameters passed to `Mlp::from_params` do not fit the layer sizes.
    #[error("invalid MLP parameters: {reason}")]
    Params {
        /// Which parameter is wrong and what was expected.
        reason: String,
    },
}
