//! Adam over one flat parameter tensor, owned here so that its moments are ours to checkpoint.

use serde::{Deserialize, Serialize};
use tch::Tensor;

/// Adam's moments and step count for one flat parameter tensor (Kingma and Ba, 2014, with
/// PyTorch's formulation of the bias correction).
#[derive(Debug)]
pub(crate) struct Adam {
    pub(crate) m: Tensor,
    pub(crate) v: Tensor,
    pub(crate) step: u64,
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
}

impl Adam {
    pub(crate) fn new(like: &Tensor, lr: f64, beta1: f64, beta2: f64, eps: f64) -> Self {
        Self {
            m: like.zeros_like(),
            v: like.zeros_like(),
            step: 0,
            lr,
            beta1,
            beta2,
            eps,
        }
    }

    /// One step on `param` from its accumulated gradient, which is then zeroed.
    pub(crate) fn step(&mut self, param: &mut Tensor) {
        tch::no_grad(|| {
            let mut grad = param.grad();
            self.step += 1;
            let t = self.step as i32;
            let bc1 = 1.0 - self.beta1.powi(t);
            let bc2 = 1.0 - self.beta2.powi(t);
            // m = beta1 m + (1 - beta1) g;  v = beta2 v + (1 - beta2) g^2
            let _ = self.m.lerp_(&grad, 1.0 - self.beta1);
            let _ = self.v.lerp_(&grad.square(), 1.0 - self.beta2);
            // p -= lr / bc1 * m / (sqrt(v) / sqrt(bc2) + eps), as torch.optim.Adam
            let denom = (self.v.sqrt() / bc2.sqrt()) + self.eps;
            let _ = param.addcdiv_(&(&self.m * (-self.lr / bc1)), &denom);
            let _ = grad.zero_();
        });
    }
}

/// Adam on a single scalar (log alpha), in f64 on the host.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct ScalarAdam {
    pub(crate) m: f64,
    pub(crate) v: f64,
    pub(crate) step: u64,
}

impl ScalarAdam {
    pub(crate) fn new() -> Self {
        Self {
            m: 0.0,
            v: 0.0,
            step: 0,
        }
    }

    /// The change to apply to the parameter for gradient `g`.
    pub(crate) fn delta(&mut self, g: f64, lr: f64, beta1: f64, beta2: f64, eps: f64) -> f64 {
        self.step += 1;
        let t = self.step as i32;
        self.m = beta1 * self.m + (1.0 - beta1) * g;
        self.v = beta2 * self.v + (1.0 - beta2) * g * g;
        let bc1 = 1.0 - beta1.powi(t);
        let bc2 = 1.0 - beta2.powi(t);
        -lr / bc1 * self.m / ((self.v).sqrt() / bc2.sqrt() + eps)
    }
}
