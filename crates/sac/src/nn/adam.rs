//! Adam over one flat parameter tensor, owned here so that its moments are ours to checkpoint.

use serde::{Deserialize, Serialize};
use tch::Tensor;

use super::host;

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

    /// Counts one more step and returns it, to run on `param` from its gradient `grad`:
    /// [`AdamStep::run`] on the whole, or on parts ([`AdamStep::part`]) that may run on
    /// different threads, since every element's step is its own.
    ///
    /// On the CPU the step is one fused loop over the four arrays, in `f32` as libtorch computes
    /// ([`adam_loop`]); elsewhere, tensor operations. The loop replaced six libtorch operations,
    /// six passes over memory, that took about 11% of an update.
    ///
    /// With `more`, the gradient is `grad + more` (the second thread's share of the batch): the
    /// fused loop adds them as it goes, which saves a pass over memory and, on two threads, a
    /// join; the sum is the same `f32` addition either way.
    pub(crate) fn step(
        &mut self,
        param: &Tensor,
        grad: &Tensor,
        more: Option<&Tensor>,
    ) -> AdamStep {
        self.step += 1;
        let t = self.step as i32;
        let fused = host::fits(&[param, &self.m, &self.v], &[grad])
            && more.is_none_or(|g| host::fits(&[param, &self.m, &self.v], &[g]));
        AdamStep {
            tensors: [param, grad, &self.m, &self.v].map(Tensor::shallow_clone),
            more: more.map(Tensor::shallow_clone),
            fused,
            lr: self.lr,
            beta1: self.beta1,
            beta2: self.beta2,
            eps: self.eps,
            bc1: 1.0 - self.beta1.powi(t),
            bc2: 1.0 - self.beta2.powi(t),
        }
    }
}

/// One step of [`Adam`] on `[param, grad, m, v]` (or on the same range of each), with its
/// constants: `bc1` and `bc2` are the bias corrections `1 - beta^t` of step `t`.
#[derive(Debug)]
pub(crate) struct AdamStep {
    tensors: [Tensor; 4],
    /// A second gradient to add to the first.
    more: Option<Tensor>,
    /// Whether the step runs as the fused loop on the host (the tensors are CPU `f32` arrays
    /// that `host::fits`).
    fused: bool,
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    bc1: f64,
    bc2: f64,
}

impl AdamStep {
    /// The number of parameters it steps.
    pub(crate) fn len(&self) -> i64 {
        self.tensors[0].numel() as i64
    }

    /// Whether it may be split into parts ([`AdamStep::part`]): the fused loop may, without
    /// changing a bit; the tensor operations of other devices run whole.
    pub(crate) fn splits(&self) -> bool {
        self.fused
    }

    /// The same step on parameters `[start, start + len)` alone.
    pub(crate) fn part(&self, start: i64, len: i64) -> Self {
        Self {
            tensors: self.tensors.each_ref().map(|t| t.narrow(0, start, len)),
            more: self.more.as_ref().map(|t| t.narrow(0, start, len)),
            ..*self
        }
    }

    /// Changes the parameters and moments in place.
    pub(crate) fn run(self) {
        let [p, g, m, v] = &self.tensors;
        if !self.fused {
            if let Some(more) = &self.more {
                let _ = g.shallow_clone().g_add_(more);
            }
            // p -= lr / bc1 * m / (sqrt(v) / sqrt(bc2) + eps), as torch.optim.Adam, with
            // m = beta1 m + (1 - beta1) g and v = beta2 v + (1 - beta2) g^2.
            let _ = m.shallow_clone().lerp_(g, 1.0 - self.beta1);
            let _ = v.shallow_clone().lerp_(&g.square(), 1.0 - self.beta2);
            let denom = (v.sqrt() / self.bc2.sqrt()) + self.eps;
            let _ = p
                .shallow_clone()
                .addcdiv_(&(m * (-self.lr / self.bc1)), &denom);
            return;
        }
        let c = [
            self.beta1 as f32,
            self.beta2 as f32,
            (self.lr / self.bc1) as f32,
            self.bc2.sqrt() as f32,
            self.eps as f32,
        ];
        #[allow(unsafe_code)]
        // SAFETY: a step's parts cover disjoint ranges, so two threads running two parts never
        // touch the same element, and nothing else reads or writes the parameters, moments or
        // gradient while the optimiser steps (the passes that read them have ended).
        let ran = unsafe {
            match &self.more {
                None => host::with_slices([p, m, v], [g], |[p, m, v], [g]| {
                    host::simd(|| adam_loop(p, g.iter().copied(), m, v, c));
                }),
                Some(more) => host::with_slices([p, m, v], [g, more], |[p, m, v], [g, more]| {
                    let sum = g.iter().zip(more).map(|(a, b)| a + b);
                    host::simd(|| adam_loop(p, sum, m, v, c));
                }),
            }
        };
        debug_assert!(ran.is_some(), "`step` checked that the tensors fit");
    }
}

/// Moments below this (2^-100) are flushed to zero.
const TINY_MOMENT: f32 = 7.888_609e-31;
/// Gradients below this (2^-58) add nothing to the second moment: their squares, scaled by
/// `1 - beta2`, would be subnormal.
const TINY_GRAD: f32 = 3.469_447e-18;

/// Adam's update over plain arrays; `c` is `[beta1, beta2, lr / bc1, sqrt(bc2), eps]`.
///
/// It never computes with subnormal floats, which cost the CPU a microcode assist each (the
/// loop ran 17 times slower on them, and profiles of real updates hit them: the moments of
/// dead ReLU units decay into that range). Moments under 2^-100 become zero and gradients
/// under 2^-58 leave the second moment alone; against `eps = 1e-8` the effect on a step is
/// below 1e-20 of the learning rate. PyTorch's Adam keeps them (libtorch offers flushing only
/// through the thread's floating-point mode, which Rust code must not change).
#[inline(always)]
fn adam_loop(
    p: &mut [f32],
    g: impl Iterator<Item = f32>,
    m: &mut [f32],
    v: &mut [f32],
    c: [f32; 5],
) {
    let [b1, b2, step_size, sqrt_bc2, eps] = c;
    let flush = |x: f32, tiny: f32| if x.abs() < tiny { 0.0 } else { x };
    for (((p, g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        let g_v = flush(g, TINY_GRAD);
        *m = flush(b1 * *m + (1.0 - b1) * g, TINY_MOMENT);
        *v = flush(b2 * *v + (1.0 - b2) * g_v * g_v, TINY_MOMENT);
        *p -= step_size * *m / (v.sqrt() / sqrt_bc2 + eps);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_build_of_the_loop_computes_the_baselines_bits() {
        // What `VTS_HOST_SIMD=baseline` promises: the two builds of the same loop agree bit for
        // bit (no FMA contraction, no reordering), so the level changes speed, not numbers.
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: only the baseline build exists here");
            return;
        }
        let n = 1037; // not a multiple of any vector width: the tails run too
        let wave = |k: f32| -> Vec<f32> { (0..n).map(|i| (i as f32 * k).sin()).collect() };
        let (g, m0, v0) = (
            wave(0.37),
            wave(0.11),
            wave(0.05).iter().map(|x| x * x).collect::<Vec<f32>>(),
        );
        let c = [0.9, 0.999, 3e-4, 0.3, 1e-8];
        let run = |avx2: bool| {
            let (mut p, mut m, mut v): (Vec<f32>, Vec<f32>, Vec<f32>) =
                (wave(0.23), m0.clone(), v0.clone());
            let mut step = || adam_loop(&mut p, g.iter().copied(), &mut m, &mut v, c);
            if avx2 {
                #[allow(unsafe_code)]
                // SAFETY: the CPU has AVX2, checked above.
                unsafe {
                    host::avx2(step)
                }
            } else {
                step()
            }
            let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            (bits(&p), bits(&m), bits(&v))
        };
        let (wide, plain) = (run(true), run(false));
        assert_eq!(wide, plain);
        assert_ne!(
            plain.0,
            wave(0.23).iter().map(|f| f.to_bits()).collect::<Vec<_>>()
        );
    }

    fn host(t: &Tensor) -> Vec<f32> {
        Vec::<f32>::try_from(t).unwrap()
    }

    #[test]
    fn fused_loop_matches_the_tensor_operations() {
        let grads: Vec<Vec<f32>> = (0..5)
            .map(|k| {
                (0..257)
                    .map(|i| ((i * 7 + k * 3) as f32 * 0.37).sin())
                    .collect()
            })
            .collect();
        let init: Vec<f32> = (0..257).map(|i| (i as f32 * 0.11).cos()).collect();
        let (p1, p2) = (Tensor::from_slice(&init), Tensor::from_slice(&init));
        let mut a1 = Adam::new(&p1, 1e-2, 0.9, 0.999, 1e-8);
        let mut a2 = Adam::new(&p2, 1e-2, 0.9, 0.999, 1e-8);
        for g in &grads {
            let g = Tensor::from_slice(g);
            let fused = a1.step(&p1, &g, None);
            assert!(fused.splits(), "CPU f32 tensors take the fused loop");
            fused.run();
            let tensor_ops = AdamStep {
                fused: false,
                ..a2.step(&p2, &g, None)
            };
            tensor_ops.run();
        }
        let (x, y) = (host(&p1), host(&p2));
        assert_ne!(x, init, "the steps moved nothing");
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn a_step_split_between_two_threads_changes_no_bit() {
        let init: Vec<f32> = (0..1001).map(|i| (i as f32 * 0.3).sin()).collect();
        let grad = Tensor::from_slice(&init.iter().map(|x| x * x - 0.3).collect::<Vec<_>>());
        let (p1, p2) = (Tensor::from_slice(&init), Tensor::from_slice(&init));
        let mut a1 = Adam::new(&p1, 1e-2, 0.9, 0.999, 1e-8);
        let mut a2 = Adam::new(&p2, 1e-2, 0.9, 0.999, 1e-8);
        for _ in 0..3 {
            a1.step(&p1, &grad, None).run();
            let step = a2.step(&p2, &grad, None);
            let n = step.len();
            let (here, there) = (step.part(0, n / 2), step.part(n / 2, n - n / 2));
            std::thread::scope(|s| {
                s.spawn(move || there.run());
                here.run();
            });
        }
        assert_ne!(host(&p1), init);
        assert_eq!(host(&p1), host(&p2));
        assert_eq!(host(&a1.v), host(&a2.v));
    }

    #[test]
    fn a_second_gradient_is_added_as_the_step_goes() {
        let init: Vec<f32> = (0..301).map(|i| (i as f32 * 0.7).cos()).collect();
        let g1: Vec<f32> = (0..301).map(|i| (i as f32 * 0.3).sin()).collect();
        let g2: Vec<f32> = (0..301).map(|i| (i as f32 * 0.9).sin() * 0.5).collect();
        let sum: Vec<f32> = g1.iter().zip(&g2).map(|(a, b)| a + b).collect();
        let (a, b, whole) = (
            Tensor::from_slice(&g1),
            Tensor::from_slice(&g2),
            Tensor::from_slice(&sum),
        );
        for fused in [true, false] {
            let (p1, p2) = (Tensor::from_slice(&init), Tensor::from_slice(&init));
            let mut a1 = Adam::new(&p1, 1e-2, 0.9, 0.999, 1e-8);
            let mut a2 = Adam::new(&p2, 1e-2, 0.9, 0.999, 1e-8);
            for _ in 0..3 {
                // The same kind of step on both sides: the fused loop and the tensor
                // operations round differently.
                let two = a1.step(&p1, &a.copy(), Some(&b));
                assert!(two.splits(), "CPU f32 tensors take the fused loop");
                AdamStep { fused, ..two }.run();
                AdamStep {
                    fused,
                    ..a2.step(&p2, &whole, None)
                }
                .run();
            }
            assert_ne!(host(&p1), init);
            assert_eq!(host(&p1), host(&p2), "fused: {fused}");
        }
    }

    #[test]
    fn no_subnormal_ever_enters_the_moments() {
        // Gradients whose squares (and moments, as they decay) would be subnormal.
        let p = Tensor::from_slice(&[1.0f32, -1.0, 0.5, 2.0]);
        let mut adam = Adam::new(&p, 1e-3, 0.9, 0.999, 1e-8);
        adam.step(
            &p,
            &Tensor::from_slice(&[1e-19f32, -3e-20, 1e-30, 1e-38]),
            None,
        )
        .run();
        let zero = Tensor::zeros([4], (tch::Kind::Float, tch::Device::Cpu));
        for _ in 0..800 {
            adam.step(&p, &zero, None).run();
        }
        for x in host(&adam.m).into_iter().chain(host(&adam.v)) {
            assert!(!x.is_subnormal(), "{x:e}");
        }
        // Exact Adam would move these parameters by at most lr * 1e-19 / 1e-8 = 1e-14, below
        // f32's resolution at 1: the flush changes nothing a float can hold.
        assert_eq!(host(&p), [1.0, -1.0, 0.5, 2.0]);
    }
}
