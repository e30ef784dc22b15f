//! Hand-written forward and backward passes for the MLPs, on preallocated buffers.
//!
//! The networks have a fixed structure (`addmm`, ReLU, ..., `addmm`), so their gradients are a
//! handful of matrix products each; writing them out instead of recording an autograd graph
//! removes the graph's bookkeeping, the zero-fill and add that autograd's backward of every
//! layer view into a flat tensor costs, and the allocation of every intermediate. Every product
//! writes straight into its destination: activations into the [`Pass`] buffers, weight gradients
//! into views of one flat gradient tensor per network, so Adam still sees one tensor.
//!
//! The autograd version these passes replace is kept as the reference in the tests
//! (`agent::tests`), which check the gradients against it.

use tch::{Kind, Tensor};

/// One network's weights `[in, out]`, their transposes and biases `[out]`: views into a flat
/// tensor, made once. The flat tensor must only ever be changed in place (Adam, Polyak, loading a
/// checkpoint all do), or the views would go stale.
#[derive(Debug)]
pub(crate) struct Net {
    pub(crate) w: Vec<Tensor>,
    pub(crate) w_t: Vec<Tensor>,
    pub(crate) b: Vec<Tensor>,
}

impl Net {
    pub(crate) fn new(layers: Vec<(Tensor, Tensor)>) -> Self {
        let w_t = layers.iter().map(|(w, _)| w.tr()).collect();
        let (w, b) = layers.into_iter().unzip();
        Self { w, w_t, b }
    }

    fn depth(&self) -> usize {
        self.w.len()
    }
}

/// The activations of one forward pass and scratch for its backward pass, for one batch size.
#[derive(Debug)]
pub(crate) struct Pass {
    /// Hidden activations after ReLU, `[B, hidden_l]`.
    h: Vec<Tensor>,
    /// The gradient with respect to each hidden layer's pre-activation, `[B, hidden_l]`.
    dh: Vec<Tensor>,
    /// The network's output, `[B, out]`.
    pub(crate) out: Tensor,
}

impl Pass {
    /// Buffers for a network of layer widths `sizes` on batches of `batch`.
    pub(crate) fn new(sizes: &[usize], batch: i64, device: tch::Device) -> Self {
        let buffer = |w: usize| Tensor::zeros([batch, w as i64], (Kind::Float, device));
        let hidden = &sizes[1..sizes.len() - 1];
        Self {
            h: hidden.iter().map(|&w| buffer(w)).collect(),
            dh: hidden.iter().map(|&w| buffer(w)).collect(),
            out: buffer(sizes[sizes.len() - 1]),
        }
    }

    /// The batch size the buffers hold.
    pub(crate) fn batch(&self) -> i64 {
        self.out.size()[0]
    }
}

/// `out = relu(... relu(x W_0 + b_0) ...) W_L + b_L`, every layer written into `pass`.
pub(crate) fn forward(net: &Net, x: &Tensor, pass: &mut Pass) {
    let last = net.depth() - 1;
    for l in 0..=last {
        let input = if l == 0 { x } else { &pass.h[l - 1] };
        let out = if l == last { &pass.out } else { &pass.h[l] };
        let _ = net.b[l].addmm_out(out, input, &net.w[l]);
        if l < last {
            let _ = pass.h[l].relu_();
        }
    }
}

/// Backpropagates `d_out` (`[B, out]`, the loss's gradient with respect to the output of the
/// last [`forward`] through `pass`) and returns the gradient with respect to the first layer's
/// pre-activation, `[B, hidden_0]` (the input gradient is that times `W_0^T`, for the caller to
/// take on the rows it needs).
///
/// With `grads`, each weight and bias gradient is written into its view (overwriting it, so no
/// zeroing is needed); without, only the input-side chain is computed (the actor step needs the
/// critics' gradient with respect to the action, not their weights').
pub(crate) fn backward(
    net: &Net,
    x: &Tensor,
    pass: &mut Pass,
    d_out: &Tensor,
    grads: Option<&Net>,
) -> Tensor {
    let mut dz = d_out.shallow_clone();
    for l in (0..net.depth()).rev() {
        let input = if l == 0 { x } else { &pass.h[l - 1] };
        if let Some(g) = grads {
            let _ = input.tr().mm_out(&g.w[l], &dz);
            let _ = dz.sum_intlist_out(&g.b[l], [0i64].as_slice(), false, Kind::Float);
        }
        if l > 0 {
            let dh = &pass.dh[l - 1];
            let _ = dz.mm_out(dh, &net.w_t[l]);
            // ReLU's backward from its output, in place: dh *= (h > 0).
            let _ = pass.h[l - 1].threshold_backward_grad_input(dh, dh, 0.0);
            dz = dh.shallow_clone();
        }
    }
    dz
}
