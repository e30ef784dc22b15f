//! The learner's configuration, [`SacConfig`] (the paper's Appendix C as defaults), with the
//! temperature's setting ([`Entropy`]) and the device ([`Device`]).

use serde::{Deserialize, Serialize};
use vts_core::ConfigError;

use crate::SacError;

/// Where the networks live and the update runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Device {
    /// The CPU (the default; one libtorch thread gives bit-identical runs).
    #[default]
    Cpu,
    /// The first CUDA device, when libtorch sees one.
    Cuda,
}

impl Device {
    /// The tch device, or an error naming what is missing when CUDA is asked for but absent.
    pub fn to_tch(self) -> Result<tch::Device, SacError> {
        match self {
            Device::Cpu => Ok(tch::Device::Cpu),
            Device::Cuda if tch::Cuda::is_available() => Ok(tch::Device::Cuda(0)),
            Device::Cuda => Err(SacError::Config(
                "device = \"cuda\" but libtorch sees no CUDA device; use device = \"cpu\"".into(),
            )),
        }
    }
}

impl std::str::FromStr for Device {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "cpu" => Ok(Device::Cpu),
            "cuda" => Ok(Device::Cuda),
            other => Err(format!("unknown device {other:?}; valid: cpu, cuda")),
        }
    }
}

/// How the actor squashes its first output, the action duration of a variable-time-step agent.
///
/// ```
/// assert_eq!(sac::FirstSquash::default(), sac::FirstSquash::Tanh);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FirstSquash {
    /// `tanh`, into `[-1, 1]`, as every other output, with the exact change of variables in the
    /// log-probability (SAC as Haarnoja et al. write it; the paper's reading).
    #[default]
    Tanh,
    /// `relu6`, into `[0, 6]`, as the published MOSEAC and SEAC code does (`MOSEAC.py`,
    /// `Actor.forward`: `F.relu6(u[:, 0])`), its log-probability still corrected as if it were
    /// `tanh`, as there: every sample at or below 0 is exactly 0 (the shortest duration), and
    /// the gradient through the duration is 1 on (0, 6) and 0 outside.
    Relu6,
}

/// How the entropy temperature alpha is set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Entropy {
    /// Learned, as in SAC v2: alpha starts at `init` and follows the gradient of
    /// `-log_alpha * (log_pi + target)`.
    Auto {
        /// Initial temperature, > 0 since the learner works on its logarithm (paper's
        /// Appendix C: 0.12).
        init: f64,
        /// Target entropy eta, in nats, finite; `None` means `-action_dim` (paper: -3 for
        /// MOSEAC).
        target: Option<f64>,
        /// Learning rate of log alpha (Adam), > 0.
        lr: f64,
    },
    /// A fixed temperature.
    Fixed {
        /// The temperature, >= 0 (0 drops the entropy bonus).
        alpha: f64,
    },
}

/// Hyperparameters of Soft Actor-Critic, defaults from the paper's Appendix C where it gives one,
/// else from the published code (`tau`, the log-std clamps; each field says which) or
/// PyTorch's Adam (`adam_beta1`, `adam_beta2`, `adam_eps`, which the published code leaves at
/// their defaults).
///
/// ```
/// let cfg = sac::SacConfig::default();
/// assert_eq!(cfg.batch_size, 256);
/// assert_eq!(cfg.hidden, vec![256, 256]);
/// cfg.validate().unwrap();
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    /// Discount factor gamma per decision (dimensionless), in [0, 1): the soft Bellman backup is
    /// a contraction only for gamma < 1, and a time-limit cut bootstraps, so gamma = 1 lets the
    /// critics grow without bound. Stored per transition by the training loop, so CTCO can use
    /// gamma^k instead.
    pub gamma: f64,
    /// Hidden layer widths of actor and critics (units), ReLU between them: at least one layer,
    /// each at least 1 wide.
    pub hidden: Vec<usize>,
    /// Transitions per gradient step, at least 1 and at most `buffer_capacity` (sampled with
    /// replacement).
    pub batch_size: usize,
    /// Actor learning rate (Adam), > 0. Paper: 3e-5; the published code used 2e-4.
    pub actor_lr: f64,
    /// Critic learning rate (Adam), > 0. Paper: 3e-5; the published code used 2e-4.
    pub critic_lr: f64,
    /// Entropy temperature.
    pub entropy: Entropy,
    /// Polyak factor of the target critics per gradient step (dimensionless), in (0, 1]: 0 would
    /// freeze the targets at their initial weights, 1 copies the critics. 0.005: the paper gives
    /// none; the published code's (`MOSEAC.py`, `self.tau = 0.005`, commit 9f0eab3).
    pub tau: f64,
    /// Replay capacity, in transitions, at least `batch_size`.
    pub buffer_capacity: usize,
    /// Lower clamp of the policy's log standard deviation, finite and below `log_std_max`. -20:
    /// the paper gives none; the published code's (`MOSEAC.py`, `LOG_STD_MIN = -20`).
    pub log_std_min: f64,
    /// Upper clamp of the policy's log standard deviation, finite. 2: the published code's
    /// (`MOSEAC.py`, `LOG_STD_MAX = 2`).
    pub log_std_max: f64,
    /// How the first output is squashed: `tanh` (the default) or `relu6` (the published code's
    /// duration head). Every other output is `tanh`.
    pub first_squash: FirstSquash,
    /// Adam's beta1, in [0, 1) (Kingma and Ba, 2015, Algorithm 1).
    pub adam_beta1: f64,
    /// Adam's beta2, in [0, 1): at 1 the bias correction divides by zero.
    pub adam_beta2: f64,
    /// Adam's epsilon, > 0, which keeps the step finite where the second moment is zero.
    pub adam_eps: f64,
    /// Where the networks live.
    pub device: Device,
    /// Threads for [`Sac::update`](crate::Sac::update), from 1 to [`SacConfig::MAX_THREADS`].
    /// One runs everything in turn on the caller's thread and repeats a run bit for bit. Two or
    /// more split each batch between two threads, each with half of them for libtorch's own
    /// operations: faster, with numbers that differ from one thread's in the last bits, and not
    /// guaranteed to repeat bit for bit. Building the learner sets libtorch's thread count on
    /// the calling thread to its share.
    ///
    /// It is how this process runs, not what the run is, so no file keeps it: a configuration
    /// file cannot set it (`threads` is an unknown key there), a written configuration and a
    /// checkpoint leave it out, and a loaded one comes back with 1. Whoever starts or resumes a
    /// run sets it (`vts train --threads`, or [`Sac::set_threads`](crate::Sac::set_threads)),
    /// for the machine it runs on.
    #[serde(skip)]
    pub threads: usize,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            hidden: vec![256, 256],
            batch_size: 256,
            actor_lr: 3e-5,
            critic_lr: 3e-5,
            entropy: Entropy::Auto {
                init: 0.12,
                target: None,
                lr: 3e-5,
            },
            tau: 0.005,
            buffer_capacity: 1_000_000,
            log_std_min: -20.0,
            log_std_max: 2.0,
            first_squash: FirstSquash::Tanh,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            device: Device::Cpu,
            threads: 1,
        }
    }
}

impl SacConfig {
    /// The most threads [`SacConfig::threads`] may ask for.
    pub const MAX_THREADS: usize = 64;
    /// The most hidden layers [`SacConfig::hidden`] may list.
    pub const MAX_HIDDEN_LAYERS: usize = 8;
    /// The widest hidden layer, in units (16 times the paper's 256).
    pub const MAX_HIDDEN_WIDTH: usize = 4096;
    /// The most weights between hidden layers of one network ([`SacConfig::hidden_weights`]):
    /// one 4096 x 4096 layer, 64 MiB of `f32`. The learner holds five networks (actor, two
    /// critics, two targets) and Adam's two moments of three, so about 0.7 GiB at this bound;
    /// the paper's `[256, 256]` has 65,536.
    pub const MAX_HIDDEN_WEIGHTS: usize = 1 << 24;
    /// The largest [`SacConfig::batch_size`], in transitions (64 times the paper's 256): a batch
    /// of it through a layer of [`SacConfig::MAX_HIDDEN_WIDTH`] is 256 MiB of activations.
    pub const MAX_BATCH_SIZE: usize = 16_384;
    /// The largest [`SacConfig::buffer_capacity`], in transitions (10 times the paper's 1e6):
    /// about 1.1 GB of replay for this environment's 11 observations and 3 outputs
    /// ([`ReplayBuffer::bytes`](crate::ReplayBuffer::bytes)).
    pub const MAX_BUFFER_CAPACITY: usize = 10_000_000;

    /// The number of weights between consecutive hidden layers of one network (the sum of
    /// `hidden[i] * hidden[i + 1]`), saturating at `usize::MAX`; the layers to and from the
    /// inputs and outputs add `hidden[0] * (inputs + 1)` and `hidden[last] * (outputs + 1)`.
    ///
    /// ```
    /// let cfg = sac::SacConfig::default();
    /// assert_eq!(cfg.hidden_weights(), 256 * 256);
    /// ```
    pub fn hidden_weights(&self) -> usize {
        self.hidden
            .windows(2)
            .map(|w| w[0].saturating_mul(w[1]))
            .fold(0usize, usize::saturating_add)
    }

    /// Checks every value; the error names the first bad key (relative to this section, such as
    /// `entropy.auto.lr`), its valid range and the value given.
    ///
    /// ```
    /// let bad = sac::SacConfig { tau: 1.5, ..sac::SacConfig::default() };
    /// assert_eq!(bad.validate().unwrap_err().to_string(), "tau must be in (0, 1], got 1.5");
    /// ```
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(
            ok: bool,
            key: &'static str,
            want: &str,
            got: impl ToString,
        ) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError::new(key, want, got))
            }
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        check(
            self.gamma.is_finite() && (0.0..1.0).contains(&self.gamma),
            "gamma",
            "in [0, 1)",
            self.gamma,
        )?;
        // The sizes are checked before anything is built from them: a width of 1e8 would
        // otherwise ask libtorch for tens of gigabytes.
        check(
            !self.hidden.is_empty() && !self.hidden.contains(&0),
            "hidden",
            "a non-empty list of widths >= 1",
            format!("{:?}", self.hidden),
        )?;
        check(
            self.hidden.len() <= Self::MAX_HIDDEN_LAYERS
                && self.hidden.iter().all(|&w| w <= Self::MAX_HIDDEN_WIDTH),
            "hidden",
            &format!(
                "at most {} layers, each at most {} wide",
                Self::MAX_HIDDEN_LAYERS,
                Self::MAX_HIDDEN_WIDTH
            ),
            format!("{:?}", self.hidden),
        )?;
        check(
            self.hidden_weights() <= Self::MAX_HIDDEN_WEIGHTS,
            "hidden",
            &format!(
                "layers with at most {} weights between them in all (the sum of the products \
                 of neighbouring widths; this list has {})",
                Self::MAX_HIDDEN_WEIGHTS,
                self.hidden_weights()
            ),
            format!("{:?}", self.hidden),
        )?;
        check(
            (1..=Self::MAX_BATCH_SIZE).contains(&self.batch_size),
            "batch_size",
            &format!(
                "an integer >= 1 and <= {} (transitions)",
                Self::MAX_BATCH_SIZE
            ),
            self.batch_size,
        )?;
        check(
            positive(self.actor_lr),
            "actor_lr",
            "a finite number > 0",
            self.actor_lr,
        )?;
        check(
            positive(self.critic_lr),
            "critic_lr",
            "a finite number > 0",
            self.critic_lr,
        )?;
        match self.entropy {
            Entropy::Auto { init, target, lr } => {
                check(
                    positive(init),
                    "entropy.auto.init",
                    "a finite number > 0",
                    init,
                )?;
                if let Some(t) = target {
                    check(
                        t.is_finite(),
                        "entropy.auto.target",
                        "a finite number of nats, or absent",
                        t,
                    )?;
                }
                check(positive(lr), "entropy.auto.lr", "a finite number > 0", lr)?;
            }
            Entropy::Fixed { alpha } => check(
                alpha.is_finite() && alpha >= 0.0,
                "entropy.fixed.alpha",
                "a finite number >= 0",
                alpha,
            )?,
        }
        check(
            self.tau.is_finite() && self.tau > 0.0 && self.tau <= 1.0,
            "tau",
            "in (0, 1]",
            self.tau,
        )?;
        check(
            (self.batch_size..=Self::MAX_BUFFER_CAPACITY).contains(&self.buffer_capacity),
            "buffer_capacity",
            &format!(
                "an integer >= batch_size ({}) and <= {} transitions",
                self.batch_size,
                Self::MAX_BUFFER_CAPACITY
            ),
            self.buffer_capacity,
        )?;
        check(
            self.log_std_max.is_finite(),
            "log_std_max",
            "a finite number",
            self.log_std_max,
        )?;
        check(
            self.log_std_min.is_finite() && self.log_std_min < self.log_std_max,
            "log_std_min",
            &format!("a finite number < log_std_max ({})", self.log_std_max),
            self.log_std_min,
        )?;
        for (key, b) in [
            ("adam_beta1", self.adam_beta1),
            ("adam_beta2", self.adam_beta2),
        ] {
            check(
                b.is_finite() && (0.0..1.0).contains(&b),
                key,
                "in [0, 1)",
                b,
            )?;
        }
        check(
            positive(self.adam_eps),
            "adam_eps",
            "a finite number > 0",
            self.adam_eps,
        )?;
        check(
            (1..=Self::MAX_THREADS).contains(&self.threads),
            "threads",
            &format!("an integer from 1 to {} (threads)", Self::MAX_THREADS),
            self.threads,
        )
    }
}

/// A configuration error stops the learner from being built, as [`SacError::Config`] with the
/// message.
impl From<ConfigError> for SacError {
    fn from(e: ConfigError) -> Self {
        SacError::Config(e.to_string())
    }
}
