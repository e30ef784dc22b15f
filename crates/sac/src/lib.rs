//! Soft Actor-Critic (Haarnoja et al., 2018) on libtorch through `tch`, for variable time step
//! agents: the action's duration is one more dimension of the action.
//!
//! - [`Sac`]: a tanh-squashed Gaussian actor, twin critics with Polyak-averaged targets and a
//!   learned temperature; [`Sac::update`] is one gradient step in the published MOSEAC code's
//!   order (`MOSEAC.py`, `train`).
//! - [`ReplayBuffer`]: one preallocated contiguous `f32` array; [`Batch`] is a sample as tensors.
//! - [`save_checkpoint`] / [`load_checkpoint`]: everything needed to resume a run bit for bit,
//!   written atomically.
//! - [`SacConfig`]: the paper's Appendix C as defaults, and the update's thread count.
//!
//! Where things are: `agent/update.rs` is the update, read top to bottom (TD target, critic
//! step, actor step, temperature step, Polyak), down to each gradient; `agent.rs` the learner's
//! state, acting and its state for the checkpoint; `nn/` the networks' arithmetic (flat
//! parameters, forward and backward passes, products through BLAS's `sgemm_`, host loops,
//! Adam); `executor.rs` the update's two threads; `checkpoint.rs` the file format.
//!
//! The design decisions a newcomer asks about:
//! - Each network keeps all its parameters in one flat tensor, and this crate owns its Adam. One
//!   flat tensor makes Adam, the Polyak update and the checkpoint one operation per network, and
//!   owning Adam puts its moments in our checkpoint (tch's optimiser cannot save them).
//! - The update does not use autograd. The three small MLPs have a fixed structure, so their
//!   backward passes are written out (`nn/passes.rs`, and the policy's and losses' in
//!   `agent/update.rs`) on buffers allocated once, the weight gradients landing in views of one
//!   flat gradient tensor; the tests check every gradient against autograd. On the CPU the
//!   products call MKL's `sgemm_` (which libtorch exports) on the tensors' memory (on AMD the
//!   narrow ones, 2 to 8 output columns by 32 rows or more, the `gemm` crate, and on Zen 2 every
//!   product of 32 rows or more with 2 columns or more: [`products_rule`]), and the
//!   per-row arithmetic between them (the policy head, the target, the losses, the twin
//!   minimum) runs as plain Rust loops, so an update makes a few dozen libtorch calls instead
//!   of some 170; other devices take the same steps as tensor operations.
//! - All randomness (initial weights, policy noise, replay sampling) comes from seeded Rust
//!   generators, never from libtorch's global generator, so one seed fixes a run, and one thread
//!   repeats it bit for bit (two are faster, see [`SacConfig::threads`]). The thread count is
//!   the learner's own, not a global: each [`Sac`] owns its update's threads.
//!
//! ```
//! use sac::{ReplayBuffer, Sac, SacConfig};
//! use rand::SeedableRng;
//! use vts_core::Transition;
//!
//! let cfg = SacConfig { hidden: vec![32, 32], batch_size: 8, ..SacConfig::default() };
//! let mut agent = Sac::new(2, 1, &cfg, 0).unwrap();
//! let mut buffer = ReplayBuffer::new(2, 1, 100);
//! for i in 0..20 {
//!     let x = i as f32 / 20.0;
//!     let a = agent.act(&[x, 0.0], false);
//!     buffer.push(&Transition { obs: &[x, 0.0], action: &a, reward: -x, next_obs: &[x, 0.0],
//!                               terminated: false, truncated: false, discount: 0.99 });
//! }
//! let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
//! let batch = buffer.sample(cfg.batch_size, &mut rng, tch::Device::Cpu);
//! let stats = agent.update(&batch).unwrap();
//! assert!(stats.critic_loss.is_finite());
//! ```

mod agent;
mod buffer;
mod checkpoint;
mod config;
mod executor;
mod nn;

pub use agent::{ActorLayer, Sac, UpdateStats};
pub use buffer::{Batch, ReplayBuffer};
pub use checkpoint::{Checkpoint, load_checkpoint, previous_checkpoint, save_checkpoint};
pub use config::{Device, Entropy, FirstSquash, SacConfig};
/// Which library computes the update's products: [`products_rule`] says, [`with_mkl_only`]
/// runs the baseline.
pub use nn::gemm::{products_rule, with_mkl_only};
/// The build of the update's host loops: [`uses_avx2`] says which runs, [`SIMD_ENV`] chooses.
pub use nn::host::{SIMD_ENV, uses_avx2};

/// What can go wrong in the learner.
#[derive(Debug, thiserror::Error)]
pub enum SacError {
    /// A configuration value is out of range; the message names the key.
    #[error("invalid SAC configuration: {0}")]
    Config(String),
    /// A loss became NaN or infinite: training must stop.
    #[error(
        "the {loss} became {value} at update {update}; training stopped (the last checkpoint is kept)"
    )]
    NonFinite {
        /// Which loss.
        loss: &'static str,
        /// The 1-based gradient step it happened at.
        update: u64,
        /// The value it took.
        value: f64,
    },
    /// A checkpoint could not be written or read.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A checkpoint file is damaged: truncated, its checksum wrong, or not a checkpoint at all.
    #[error("checkpoint: {} is not a valid checkpoint: {why}", path.display())]
    Damaged {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        why: String,
    },
}

/// Serde helpers that store a [`rand_pcg::Pcg64`] as a string: its 128-bit state does not fit a
/// JSON number, so a checkpoint's JSON keeps it as text. Use with
/// `#[serde(with = "sac::pcg_as_string")]`.
pub mod pcg_as_string {
    use rand_pcg::Pcg64;
    use serde::{Deserialize, Deserializer, Serializer, de::Error as _, ser::Error as _};

    /// Writes the generator's state as a string.
    pub fn serialize<S: Serializer>(rng: &Pcg64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&serde_json::to_string(rng).map_err(S::Error::custom)?)
    }

    /// Reads a generator written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Pcg64, D::Error> {
        let text = String::deserialize(d)?;
        serde_json::from_str(&text).map_err(D::Error::custom)
    }
}

/// The floating-point operations of one [`Sac::update`], counting multiply-adds as two and
/// only the matrix products (the rest is a few percent).
///
/// Per linear layer of `i` inputs and `o` outputs on a batch of `b`, a forward pass costs
/// `2 b i o`, a backward pass `2 b i o` for the weight gradient plus `2 b i o` for the input
/// gradient. One update runs the actor forward twice (target and actor step) and backward once,
/// the twin critics forward three times (target, critic step, actor step) and backward twice
/// (critic step with weight gradients, actor step with input gradients only), which gives
/// `4 F_actor + 12 F_critic` with `F` the forward cost of one network.
///
/// ```
/// // The paper's networks: about 0.57 GFLOP.
/// let flops = sac::update_flops(11, 3, &[256, 256], 256);
/// assert!((flops / 1e9 - 0.569).abs() < 0.001);
/// ```
pub fn update_flops(obs_dim: usize, action_dim: usize, hidden: &[usize], batch: usize) -> f64 {
    let forward = |input: usize, output: usize| {
        let mut widths = vec![input];
        widths.extend(hidden);
        widths.push(output);
        widths
            .windows(2)
            .map(|w| 2.0 * batch as f64 * w[0] as f64 * w[1] as f64)
            .sum::<f64>()
    };
    let actor = forward(obs_dim, 2 * action_dim);
    let critic = forward(obs_dim + action_dim, 1);
    4.0 * actor + 12.0 * critic
}

/// Keeps freed memory inside the process instead of handing it back to the OS after every update.
///
/// Each update allocates and frees a few megabytes of tensors. glibc's default thresholds return
/// the large ones to the kernel (`munmap`, heap trimming) and fault them in again on the next
/// update; profiling showed page faults and the allocator at about 10% of an update, and these
/// settings make an update 10-15% faster (`vts bench`). Call it once at start-up; it does
/// nothing off glibc.
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[allow(unsafe_code)]
    // SAFETY: mallopt only sets allocator parameters; it is called with valid option codes and
    // values, and glibc makes it safe to call at any time.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
