//! A trained policy of `vts` as one safetensors file, and its deterministic action computed with
//! plain `f32` loops: no libtorch, no tch, nothing but `safetensors`, `serde` and `crc32fast`.
//!
//! - [`PolicyFile`]: everything the file holds as plain values (the actor's layers as
//!   [`Dense`], the observation's scaling, the [`ActionMapping`] and the [`PolicyInfo`]: the
//!   algorithm, the step, the run's configuration, the commit), written by `vts export --run RUN`
//!   and read back with every check (format version, checksum, names, types, shapes, values).
//! - [`Policy`]: a loaded file ready to act, on buffers allocated once.
//!   [`Policy::act_normalised`] gives the action as the training loop sees it (each entry
//!   `tanh` of the mean, in `[-1, 1]`; the first `relu6` of it, in `[0, 6]`, under the published
//!   code's duration head, [`ActionMapping::VariableRelu6`]), [`Policy::act_physical`] the same
//!   in seconds and newtons.
//! - [`PolicyError`]: a bad file or a bad observation, each its own variant; never a panic.
//!
//! The design decision a newcomer asks about: why write the forward pass by hand instead of
//! loading the network into a tensor library? A deployed controller needs one small forward
//! pass per decision (11 inputs, two hidden layers of 256, a few outputs), where a tensor
//! library's overhead per operation is most of the cost, and where pulling in libtorch (4 GB of
//! C++) is out of the question. The loops do the learner's own host forward pass
//! (`sac`'s `FlatMlp::forward_host`) step for step, so a policy file acts exactly as the
//! checkpoint it came from: `vts eval --policy` writes the `eval.csv` that `vts eval --run` does.
//!
//! ```
//! use vts_policy::{ActionMapping, Dense, Policy, PolicyFile, PolicyInfo};
//!
//! // A policy of 2 inputs, one hidden layer of 2, and the variable action's 3 outputs.
//! let file = PolicyFile {
//!     hidden: vec![Dense { inputs: 2, outputs: 2, weight: vec![1.0, 0.0, 0.0, 1.0], bias: vec![0.0; 2] }],
//!     mean: Dense { inputs: 2, outputs: 3, weight: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0], bias: vec![0.0; 3] },
//!     obs_divisor: vec![1.0, 2.0],
//!     mapping: ActionMapping::Variable { t_min: 0.01, t_max: 1.0, max_force: 6.0 },
//!     info: PolicyInfo {
//!         algorithm: "moseac".into(),
//!         env_step: 0,
//!         config_toml: String::new(),
//!         commit: None,
//!         reward_state: None,
//!     },
//! };
//! let bytes = file.to_bytes().unwrap();
//! let mut policy = Policy::from_bytes(&bytes).unwrap();
//!
//! let u = policy.act_normalised(&[0.5f64, 4.0]).unwrap();
//! assert_eq!(u, [0.5f32.tanh(), 2.0f32.tanh(), 0.0]);
//! let [duration, fx, fy] = policy.act_physical(&[0.5f64, 4.0]).unwrap() else { unreachable!() };
//! assert!((duration - (0.01 + (0.5f32.tanh() as f64 + 1.0) * 0.5 * 0.99)).abs() < 1e-12);
//! assert_eq!((*fx, *fy), (2.0f32.tanh() as f64 * 6.0, 0.0));
//!
//! // Bad input is an error, never a panic or a wrong action.
//! assert!(policy.act_normalised(&[0.5f64]).is_err());
//! assert!(policy.act_normalised(&[f64::NAN, 0.0]).is_err());
//! assert!(Policy::from_bytes(&bytes[..bytes.len() - 1]).is_err());
//! ```

mod error;
mod format;
mod mapping;
mod policy;

pub use error::PolicyError;
pub use format::{
    Dense, FORMAT_VERSION, MAX_FILE_BYTES, MAX_HEADER_BYTES, PolicyFile, PolicyInfo, keys,
};
pub use mapping::{ActionMapping, MAX_BASIS, MAX_CONTROLS};
pub use policy::Policy;

/// The README's example, compiled (not run: it reads a file) so it cannot drift from the API.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeExample;
