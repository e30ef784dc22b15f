//! The networks' arithmetic, which knows nothing of SAC or of threads: multilayer perceptrons
//! whose parameters live in one flat tensor each ([`FlatMlp`]), their hand-written forward and
//! backward passes on preallocated buffers ([`forward`], [`backward`]), plain Rust loops over
//! the memory of CPU tensors (`host`), matrix products straight through BLAS (`gemm`), and Adam
//! over one flat tensor ([`Adam`]).
//!
//! `crate::agent::update` puts these together into one gradient step; `crate::executor` decides
//! which thread runs what.

mod adam;
mod flat;
pub(crate) mod gemm;
pub(crate) mod host;
mod passes;

pub(crate) use adam::{Adam, AdamStep, ScalarAdam};
pub(crate) use flat::{FlatMlp, flat, to_host};
#[cfg(test)]
pub(crate) use host::TENSOR_OPS_ONLY;
pub(crate) use passes::{Net, Pass, backward, forward};
