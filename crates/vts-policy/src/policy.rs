//! [`Policy`]: a loaded policy file, acting on observations with plain `f32` loops on buffers
//! allocated once.

use std::path::Path;

use crate::{ActionMapping, Dense, PolicyError, PolicyFile, PolicyInfo};

/// A deterministic policy ready to act: `tanh(mean(obs / divisor))`, then, if asked, the action
/// mapping into seconds and newtons.
///
/// Acting allocates nothing: the layer buffers are allocated when the policy is built, and each
/// action is returned as a slice of them, valid until the next call.
///
/// The arithmetic is the learner's host forward pass (`sac`'s `FlatMlp::forward_host`) step for
/// step: each output starts from its bias and adds `x[k] * W[k, j]` for `k` in order, in `f32`,
/// then ReLU as `max(0)`, and `tanh` of the mean; Rust neither reorders float sums nor fuses a
/// multiply and an add, so the two compute the same bits on any CPU (the tests compare them to a
/// tolerance all the same).
#[derive(Debug, Clone)]
pub struct Policy {
    file: PolicyFile,
    /// The network's input, then each layer's output in turn, in two buffers of the widest
    /// layer's width.
    buffers: [Vec<f32>; 2],
    normalised: Vec<f32>,
    physical: Vec<f64>,
}

impl Policy {
    /// A policy from a file's values, after [`PolicyFile::validate`].
    pub fn new(file: PolicyFile) -> Result<Self, PolicyError> {
        file.validate()?;
        // Decided here, once, so that acting never reads the environment (which allocates).
        uses_avx2();
        let widest = file
            .hidden
            .iter()
            .map(|l| l.outputs)
            .chain([file.obs_dim(), file.mean.outputs])
            .max()
            .unwrap_or(0);
        Ok(Self {
            buffers: [vec![0.0; widest], vec![0.0; widest]],
            normalised: vec![0.0; file.mapping.action_dim()],
            physical: vec![0.0; file.mapping.physical_dim()],
            file,
        })
    }

    /// Loads the policy file at `path`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PolicyError> {
        Self::new(PolicyFile::read(path.as_ref())?)
    }

    /// A policy from a policy file's bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, PolicyError> {
        Self::new(PolicyFile::from_bytes(bytes)?)
    }

    /// The observation length it takes (11 for the kinematics environment).
    pub fn obs_dim(&self) -> usize {
        self.file.obs_dim()
    }

    /// The length of [`Policy::act_normalised`]'s action.
    pub fn action_dim(&self) -> usize {
        self.file.mapping.action_dim()
    }

    /// The length of [`Policy::act_physical`]'s action.
    pub fn physical_dim(&self) -> usize {
        self.file.mapping.physical_dim()
    }

    /// How its normalised actions become seconds and newtons.
    pub fn mapping(&self) -> &ActionMapping {
        &self.file.mapping
    }

    /// Where it comes from: algorithm, step, run configuration, commit.
    pub fn info(&self) -> &PolicyInfo {
        &self.file.info
    }

    /// The file's values.
    pub fn file(&self) -> &PolicyFile {
        &self.file
    }

    /// The normalised action for the environment's observation `obs`, each entry in `[-1, 1]`:
    /// what the training loop's policy outputs and hands to its action mapping (`[duration, fx,
    /// fy]` for MOSEAC and SEAC).
    ///
    /// `obs` is the environment's observation as it comes (`f64` as `vts-env` gives it, or
    /// `f32`); the policy scales it as the training loop did. An error for an observation of the
    /// wrong length or with a NaN or infinite entry.
    pub fn act_normalised<T: Copy + Into<f64>>(
        &mut self,
        obs: &[T],
    ) -> Result<&[f32], PolicyError> {
        self.forward(obs)?;
        Ok(&self.normalised)
    }

    /// The action for the environment's observation `obs` in physical units: `[duration in
    /// seconds, fx in newtons, fy in newtons]` (a CTCO option: the duration, then its basis
    /// weights in newtons), mapped from [`Policy::act_normalised`]'s action by
    /// [`ActionMapping::to_physical`]. The same errors.
    pub fn act_physical<T: Copy + Into<f64>>(&mut self, obs: &[T]) -> Result<&[f64], PolicyError> {
        self.forward(obs)?;
        self.file
            .mapping
            .to_physical(&self.normalised, &mut self.physical);
        Ok(&self.physical)
    }

    /// Runs the network on `obs` into `self.normalised`.
    fn forward<T: Copy + Into<f64>>(&mut self, obs: &[T]) -> Result<(), PolicyError> {
        let want = self.obs_dim();
        if obs.len() != want {
            return Err(PolicyError::ObsLength {
                got: obs.len(),
                want,
            });
        }
        let [a, b] = &mut self.buffers;
        for (index, ((x, &o), &d)) in a
            .iter_mut()
            .zip(obs)
            .zip(&self.file.obs_divisor)
            .enumerate()
        {
            let value: f64 = o.into();
            // In f64, then rounded once: the training loop's `(x / f_max) as f32`.
            *x = (value / d) as f32;
            if !x.is_finite() {
                return Err(PolicyError::NonFiniteObs { index, value });
            }
        }
        let (mut input, mut output) = (a, b);
        let mut width = want;
        for layer in &self.file.hidden {
            dense(layer, &input[..width], &mut output[..layer.outputs]);
            for y in &mut output[..layer.outputs] {
                *y = y.max(0.0);
            }
            width = layer.outputs;
            std::mem::swap(&mut input, &mut output);
        }
        let mean = &self.file.mean;
        dense(mean, &input[..width], &mut output[..mean.outputs]);
        for (u, &m) in self.normalised.iter_mut().zip(&output[..mean.outputs]) {
            *u = m.tanh();
        }
        if self.file.mapping.relu6_first() {
            // The published duration head: relu6 of the mean, as `sac`'s host `act`.
            self.normalised[0] = output[0].clamp(0.0, 6.0);
        }
        if self.normalised.iter().any(|u| u.is_nan()) {
            return Err(PolicyError::NonFiniteAction);
        }
        Ok(())
    }
}

/// `y = x W + b`: each output starts from its bias and adds `x[k] * W[k, j]` for `k` in order,
/// the learner's own order (`sac`'s host forward pass), so the result is the same to the bit.
///
/// Built for AVX2 where the CPU has it (checked at run time), eight outputs a vector instead of
/// four. That changes no bit: each output's sum keeps its order, and Rust never contracts a
/// multiply and an add into an FMA.
fn dense(layer: &Dense, x: &[f32], y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if uses_avx2() {
        #[allow(unsafe_code)]
        // SAFETY: the CPU has AVX2 (`uses_avx2` checked it), the only requirement of
        // `dense_avx2`.
        unsafe {
            dense_avx2(layer, x, y)
        };
        return;
    }
    dense_blocks(layer, x, y);
}

/// Whether the layers run their AVX2 build: the CPU has it and `VTS_HOST_SIMD` (the switch
/// `sac`'s host loops read, for `cargo xtask test --cpu-levels`) is not `baseline`. Read once,
/// when the first policy is built.
fn uses_avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| {
        let allowed = std::env::var("VTS_HOST_SIMD").as_deref() != Ok("baseline");
        #[cfg(target_arch = "x86_64")]
        return allowed && std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        return {
            let _ = allowed;
            false
        };
    })
}

/// [`dense_blocks`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dense_avx2(layer: &Dense, x: &[f32], y: &mut [f32]) {
    dense_blocks(layer, x, y);
}

/// The loop of [`dense`]: `y` starts from the bias and takes `x[k] * W[k, :]` for each `k` in
/// turn. Four inputs at a time pass over `y` once (`y_j + x_0 W_0j + x_1 W_1j + ...`, added in
/// that order, so each output's sum is the one-at-a-time sum), which quarters the loads and
/// stores of `y`; the loop over `y` vectorises across outputs.
#[inline(always)]
fn dense_blocks(layer: &Dense, x: &[f32], y: &mut [f32]) {
    let n = layer.outputs;
    y.copy_from_slice(&layer.bias);
    let mut rows = layer.weight.chunks_exact(n);
    let mut xs = x.chunks_exact(4);
    for x4 in xs.by_ref() {
        let (w0, w1, w2, w3) = (
            rows.next().expect("a row per input"),
            rows.next().expect("a row per input"),
            rows.next().expect("a row per input"),
            rows.next().expect("a row per input"),
        );
        let [x0, x1, x2, x3] = [x4[0], x4[1], x4[2], x4[3]];
        for ((((yj, &a), &b), &c), &d) in y.iter_mut().zip(w0).zip(w1).zip(w2).zip(w3) {
            *yj = *yj + x0 * a + x1 * b + x2 * c + x3 * d;
        }
    }
    for (&xk, row) in xs.remainder().iter().zip(rows) {
        for (yj, &w) in y.iter_mut().zip(row) {
            *yj += xk * w;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain order, one input at a time: `y = b; y += x[k] * W[k, :]`.
    fn reference(layer: &Dense, x: &[f32]) -> Vec<f32> {
        let mut y = layer.bias.clone();
        for (&xk, row) in x.iter().zip(layer.weight.chunks_exact(layer.outputs)) {
            for (yi, &w) in y.iter_mut().zip(row) {
                *yi += xk * w;
            }
        }
        y
    }

    #[test]
    fn blocks_and_avx2_sum_in_the_plain_order_to_the_bit() {
        // Widths around the block (a whole block, a tail, less than one) and the paper's 256.
        for (inputs, outputs) in [(11, 256), (256, 256), (256, 3), (7, 45), (3, 32), (5, 1)] {
            let wave =
                |n: usize, k: f32| -> Vec<f32> { (0..n).map(|i| (i as f32 * k).sin()).collect() };
            let layer = Dense {
                inputs,
                outputs,
                weight: wave(inputs * outputs, 0.37),
                bias: wave(outputs, 0.11),
            };
            let x = wave(inputs, 0.23);
            let want: Vec<u32> = reference(&layer, &x).iter().map(|v| v.to_bits()).collect();
            let mut y = vec![0f32; outputs];
            dense(&layer, &x, &mut y);
            assert_eq!(y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want);
            let mut plain = vec![0f32; outputs];
            dense_blocks(&layer, &x, &mut plain);
            assert_eq!(plain.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want);
        }
    }
}
