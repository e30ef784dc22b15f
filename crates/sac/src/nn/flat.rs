//! Networks whose parameters live in one flat tensor each.
//!
//! Keeping all of a network's weights in a single contiguous tensor makes the optimiser, the
//! Polyak update and the checkpoint one operation per network instead of one per layer: Adam is
//! a few tensor ops whatever the depth, and saving is one copy. The layers are views into the
//! flat tensor, made once ([`FlatMlp::net`]); the passes in `super::passes` run on them.

use rand::RngExt;
use rand_pcg::Pcg64;
use tch::{Kind, Tensor};

/// The shape of one layer's weight and bias inside a flat parameter tensor.
#[derive(Debug, Clone)]
struct Layer {
    weight_offset: i64,
    weight_shape: Vec<i64>,
    bias_offset: i64,
    bias_shape: Vec<i64>,
}

/// A multilayer perceptron with ReLU between layers, its parameters in one flat tensor.
///
/// With `ensemble = Some(k)` it is `k` independent networks (the twin critics) in one flat tensor:
/// each layer's weights are stacked to `[k, in, out]`, and [`FlatMlp::net`] takes one member's.
#[derive(Debug)]
pub(crate) struct FlatMlp {
    sizes: Vec<usize>,
    layers: Vec<Layer>,
    ensemble: Option<i64>,
    numel: i64,
}

impl FlatMlp {
    /// Lays out a network with the given layer widths (`sizes[0]` inputs, `sizes.last()` outputs).
    pub(crate) fn new(sizes: &[usize], ensemble: Option<i64>) -> Self {
        let k = ensemble.unwrap_or(1);
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        let mut offset = 0;
        for pair in sizes.windows(2) {
            let (i, o) = (pair[0] as i64, pair[1] as i64);
            let (weight_shape, bias_shape) = match ensemble {
                Some(k) => (vec![k, i, o], vec![k, 1, o]),
                None => (vec![i, o], vec![o]),
            };
            let weight_offset = offset;
            offset += k * i * o;
            let bias_offset = offset;
            offset += k * o;
            layers.push(Layer {
                weight_offset,
                weight_shape,
                bias_offset,
                bias_shape,
            });
        }
        Self {
            sizes: sizes.to_vec(),
            layers,
            ensemble,
            numel: offset,
        }
    }

    /// The layer widths, input first.
    pub(crate) fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The number of parameters.
    pub(crate) fn numel(&self) -> i64 {
        self.numel
    }

    /// Initial parameters as PyTorch's `nn.Linear` draws them, U(-1/sqrt(in), 1/sqrt(in)) for
    /// weights and biases, but from our own generator so that the seed alone fixes them.
    pub(crate) fn init(&self, rng: &mut Pcg64) -> Vec<f32> {
        let mut out = vec![0f32; self.numel as usize];
        for layer in &self.layers {
            let fan_in = layer.weight_shape[layer.weight_shape.len() - 2] as f32;
            let bound = 1.0 / fan_in.sqrt();
            let w_len: i64 = layer.weight_shape.iter().product();
            let b_len: i64 = layer.bias_shape.iter().product();
            for (start, len) in [(layer.weight_offset, w_len), (layer.bias_offset, b_len)] {
                for x in &mut out[start as usize..(start + len) as usize] {
                    *x = rng.random_range(-bound..bound);
                }
            }
        }
        out
    }

    /// Each layer's weight and bias in `flat`, as views shaped `[in, out]` and `[out]` (or
    /// `[k, in, out]` and `[k, 1, out]` for an ensemble).
    fn layer_views(&self, flat: &Tensor) -> Vec<(Tensor, Tensor)> {
        self.layers
            .iter()
            .map(|l| {
                let w_len: i64 = l.weight_shape.iter().product();
                let b_len: i64 = l.bias_shape.iter().product();
                (
                    flat.narrow(0, l.weight_offset, w_len)
                        .view(l.weight_shape.as_slice()),
                    flat.narrow(0, l.bias_offset, b_len)
                        .view(l.bias_shape.as_slice()),
                )
            })
            .collect()
    }

    /// The layers of one network in `flat` (a parameter tensor or a gradient of this layout) as
    /// views made once: of member `m` for an ensemble, of the network otherwise.
    pub(crate) fn net(&self, flat: &Tensor, member: Option<i64>) -> super::passes::Net {
        debug_assert_eq!(member.is_some(), self.ensemble.is_some());
        let layers = self
            .layer_views(flat)
            .into_iter()
            .map(|(w, b)| match member {
                Some(m) => (w.get(m), b.get(m).view([-1])),
                None => (w, b),
            })
            .collect();
        super::passes::Net::new(layers)
    }

    /// Each layer of a single network in `params` (a host copy of the flat tensor) as its
    /// input and output widths, its weight (row-major `[in, out]`) and its bias.
    pub(crate) fn host_layers<'a>(
        &self,
        params: &'a [f32],
    ) -> Vec<(usize, usize, &'a [f32], &'a [f32])> {
        debug_assert!(self.ensemble.is_none());
        self.layers
            .iter()
            .map(|l| {
                let (n_in, n_out) = (l.weight_shape[0] as usize, l.weight_shape[1] as usize);
                (
                    n_in,
                    n_out,
                    &params[l.weight_offset as usize..][..n_in * n_out],
                    &params[l.bias_offset as usize..][..n_out],
                )
            })
            .collect()
    }

    /// The forward pass for one input on the host, from `params` (a copy of the flat tensor),
    /// for a single network: acting needs one small forward pass per environment step, and
    /// libtorch's per-operation overhead would be most of its cost.
    pub(crate) fn forward_host(&self, params: &[f32], x: &[f32]) -> Vec<f32> {
        debug_assert!(self.ensemble.is_none());
        let last = self.layers.len() - 1;
        let mut h = x.to_vec();
        for (i, l) in self.layers.iter().enumerate() {
            let (n_in, n_out) = (l.weight_shape[0] as usize, l.weight_shape[1] as usize);
            let w = &params[l.weight_offset as usize..][..n_in * n_out];
            let mut out = params[l.bias_offset as usize..][..n_out].to_vec();
            // out += h[k] * W[k, :], row by row: contiguous and vectorisable.
            for (&hk, row) in h.iter().zip(w.chunks_exact(n_out)) {
                axpy(&mut out, hk, row);
            }
            if i < last {
                out.iter_mut().for_each(|o| *o = o.max(0.0));
            }
            h = out;
        }
        h
    }
}

/// `out += a * x`. A function of its own so that `out` is a `&mut` argument: the compiler then
/// knows it aliases nothing and vectorises the loop (inline, it did not, at five times the cost).
#[inline(never)]
fn axpy(out: &mut [f32], a: f32, x: &[f32]) {
    for (o, xi) in out.iter_mut().zip(x) {
        *o += a * xi;
    }
}

/// A flat parameter tensor on `device`, built from host values.
pub(crate) fn flat(values: &[f32], device: tch::Device) -> Tensor {
    Tensor::from_slice(values).to_device(device)
}

/// Copies a tensor of f32 to a host vector.
pub(crate) fn to_host(t: &Tensor) -> Vec<f32> {
    let flat = t
        .detach()
        .to_device(tch::Device::Cpu)
        .to_kind(Kind::Float)
        .contiguous()
        .view(-1);
    Vec::<f32>::try_from(&flat).expect("an f32 tensor converts to Vec<f32>")
}
