use serde::{Deserialize, Serialize};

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
    pub fn to_tch(self) -> Result<tch::Device, crate::SacError> {
        match self {
            Device::Cpu => Ok(tch::Device::Cpu),
            Device::Cuda if tch::Cuda::is_available() => Ok(tch::Device::Cuda(0)),
            Device::Cuda => Err(crate::SacError::Config(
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

/// How the entropy temperature alpha is set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Entropy {
    /// Learned, as in SAC v2: alpha starts at `init` and follows the gradient of
    /// `-log_alpha * (log_pi + target)`.
    Auto {
        /// Initial temperature (paper's Appendix C: 0.12).
        init: f64,
        /// Target entropy eta, in nats; `None` means `-action_dim` (paper: -3 for MOSEAC).
        target: Option<f64>,
        /// Learning rate of log alpha (Adam).
        lr: f64,
    },
    /// A fixed temperature.
    Fixed {
        /// The temperature.
        alpha: f64,
    },
}

/// Hyperparameters of Soft Actor-Critic, defaults from the paper's Appendix C.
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
    /// Discount factor gamma per decision (dimensionless). Stored per transition by the training
    /// loop, so CTCO can use gamma^k instead.
    pub gamma: f64,
    /// Hidden layer widths of actor and critics (units), ReLU between them.
    pub hidden: Vec<usize>,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Actor learning rate (Adam). Paper: 3e-5; the published code used 2e-4.
    pub actor_lr: f64,
    /// Critic learning rate (Adam). Paper: 3e-5; the published code used 2e-4.
    pub critic_lr: f64,
    /// Entropy temperature.
    pub entropy: Entropy,
    /// Polyak factor of the target critics per gradient step (dimensionless).
    pub tau: f64,
    /// Replay capacity, in transitions.
    pub buffer_capacity: usize,
    /// Lower clamp of the policy's log standard deviation.
    pub log_std_min: f64,
    /// Upper clamp of the policy's log standard deviation.
    pub log_std_max: f64,
    /// Adam's beta1.
    pub adam_beta1: f64,
    /// Adam's beta2.
    pub adam_beta2: f64,
    /// Adam's epsilon.
    pub adam_eps: f64,
    /// Where the networks live.
    pub device: Device,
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
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            device: Device::Cpu,
        }
    }
}

impl SacConfig {
    /// Checks every value, naming the key and its valid range in the error.
    pub fn validate(&self) -> Result<(), crate::SacError> {
        let bad = |key: &str, want: &str, got: String| {
            Err(crate::SacError::Config(format!(
                "{key} must be {want}, got {got}"
            )))
        };
        let unit = |key: &str, x: f64, lo_open: bool| -> Result<(), crate::SacError> {
            let ok = x.is_finite() && x <= 1.0 && if lo_open { x > 0.0 } else { x >= 0.0 };
            if ok {
                Ok(())
            } else {
                bad(
                    key,
                    if lo_open { "in (0, 1]" } else { "in [0, 1]" },
                    x.to_string(),
                )
            }
        };
        unit("gamma", self.gamma, false)?;
        unit("tau", self.tau, true)?;
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad(
                "hidden",
                "a non-empty list of widths >= 1",
                format!("{:?}", self.hidden),
            );
        }
        if self.batch_size == 0 {
            return bad("batch_size", "at least 1", "0".into());
        }
        if self.buffer_capacity < self.batch_size {
            return bad(
                "buffer_capacity",
                &format!("at least batch_size ({})", self.batch_size),
                self.buffer_capacity.to_string(),
            );
        }
        for (key, lr) in [("actor_lr", self.actor_lr), ("critic_lr", self.critic_lr)] {
            if !(lr.is_finite() && lr > 0.0) {
                return bad(key, "a finite number > 0", lr.to_string());
            }
        }
        match self.entropy {
            Entropy::Auto { init, target, lr } => {
                if !(init.is_finite() && init > 0.0) {
                    return bad("entropy.auto.init", "a finite number > 0", init.to_string());
                }
                if let Some(t) = target.filter(|t| !t.is_finite()) {
                    return bad(
                        "entropy.auto.target",
                        "a finite number of nats",
                        t.to_string(),
                    );
                }
                if !(lr.is_finite() && lr > 0.0) {
                    return bad("entropy.auto.lr", "a finite number > 0", lr.to_string());
                }
            }
            Entropy::Fixed { alpha } => {
                if !(alpha.is_finite() && alpha >= 0.0) {
                    return bad(
                        "entropy.fixed.alpha",
                        "a finite number >= 0",
                        alpha.to_string(),
                    );
                }
            }
        }
        if !(self.log_std_min.is_finite()
            && self.log_std_max.is_finite()
            && self.log_std_min < self.log_std_max)
        {
            return bad(
                "log_std_min",
                "finite and below log_std_max",
                format!("{} (log_std_max {})", self.log_std_min, self.log_std_max),
            );
        }
        for (key, b) in [
            ("adam_beta1", self.adam_beta1),
            ("adam_beta2", self.adam_beta2),
        ] {
            if !(b.is_finite() && (0.0..1.0).contains(&b)) {
                return bad(key, "in [0, 1)", b.to_string());
            }
        }
        if !(self.adam_eps.is_finite() && self.adam_eps > 0.0) {
            return bad("adam_eps", "a finite number > 0", self.adam_eps.to_string());
        }
        Ok(())
    }
}
