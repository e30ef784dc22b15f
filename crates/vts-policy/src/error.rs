//! [`PolicyError`]: everything that can be wrong with a policy file or an observation.

use std::path::PathBuf;

/// Why a policy file cannot be read or written, or why an observation cannot be acted on. Every
/// variant names what is wrong; none of them is ever a panic.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The bytes are not a safetensors file at all.
    #[error("not a safetensors file: {why}")]
    NotSafetensors {
        /// What gave it away.
        why: String,
    },
    /// A safetensors file that ends before its header or its data says it should.
    #[error("the policy file is truncated: {why}")]
    Truncated {
        /// What is missing.
        why: String,
    },
    /// A safetensors file whose header cannot be read, or whose contents fail the checksum.
    #[error("the policy file is corrupted: {why}")]
    Corrupted {
        /// What is wrong.
        why: String,
    },
    /// A safetensors file without the metadata of a policy file (another model's file, say).
    #[error(
        "not a vts policy file: its metadata has no `{key}` (write one with `vts export --run RUN`)"
    )]
    MissingMetadata {
        /// The metadata key that is missing.
        key: &'static str,
    },
    /// A metadata entry that cannot be read.
    #[error("the policy file's metadata `{key}` is invalid: {why}")]
    BadMetadata {
        /// The metadata key.
        key: &'static str,
        /// What is wrong with its value.
        why: String,
    },
    /// A policy file of a format version this build does not read.
    #[error(
        "the policy file has format version {found}; this build reads version {supported} \
         (export the policy again with this build's `vts export`)"
    )]
    UnknownVersion {
        /// The version the file names.
        found: String,
        /// The one version this build reads.
        supported: u32,
    },
    /// A tensor the policy needs is not in the file.
    #[error("the policy file has no tensor `{name}`")]
    MissingTensor {
        /// The tensor's name.
        name: String,
    },
    /// A tensor the format does not have (a layer after a gap in the numbering, say).
    #[error("the policy file has a tensor `{name}` that a policy file does not hold")]
    UnexpectedTensor {
        /// The tensor's name.
        name: String,
    },
    /// A tensor of the wrong element type.
    #[error("the tensor `{name}` holds {got} values; a policy file holds {want}")]
    Dtype {
        /// The tensor's name.
        name: String,
        /// Its element type.
        got: String,
        /// The element type it must have.
        want: &'static str,
    },
    /// A tensor of the wrong shape for the network it belongs to.
    #[error("the tensor `{name}` has shape {got:?}, expected {want}")]
    Shape {
        /// The tensor's name.
        name: String,
        /// Its shape.
        got: Vec<usize>,
        /// The shape it must have, in words.
        want: String,
    },
    /// A weight, bias or observation scale that is NaN or infinite (or a zero scale).
    #[error(
        "the tensor `{name}` has the invalid value {value} at index {index} (every value must be a finite number, and an observation divisor not 0)"
    )]
    BadValue {
        /// The tensor's name.
        name: String,
        /// The flat index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// An observation of the wrong length.
    #[error("the observation has {got} values; the policy takes {want}")]
    ObsLength {
        /// Its length.
        got: usize,
        /// The length the policy takes.
        want: usize,
    },
    /// An observation with a NaN or infinite entry, or one beyond `f32`'s range once scaled.
    #[error(
        "observation entry {index} is {value}; observations must be finite, and within f32's \
         range once scaled"
    )]
    NonFiniteObs {
        /// The entry's index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The network's output overflowed to NaN on this observation (which no trained policy
    /// does on the environment's observations): no action rather than a wrong one.
    #[error("the policy's output is NaN for this observation (its values overflowed)")]
    NonFiniteAction,
}
