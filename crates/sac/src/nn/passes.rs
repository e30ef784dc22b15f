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
//! (`agent::tests::reference`), which check the gradients against it.

use tch::{Kind, Tensor};

use super::{gemm, host};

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

    /// Handles to the same views, to hand to another thread.
    pub(crate) fn shallow_clone(&self) -> Self {
        let all = |v: &[Tensor]| v.iter().map(Tensor::shallow_clone).collect();
        Self {
            w: all(&self.w),
            w_t: all(&self.w_t),
            b: all(&self.b),
        }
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

    /// Handles to the same buffers, to hand to another thread.
    pub(crate) fn shallow_clone(&self) -> Self {
        let all = |v: &[Tensor]| v.iter().map(Tensor::shallow_clone).collect();
        Self {
            h: all(&self.h),
            dh: all(&self.dh),
            out: self.out.shallow_clone(),
        }
    }

    /// The batch size the buffers hold.
    pub(crate) fn batch(&self) -> i64 {
        self.out.size()[0]
    }
}

/// `out = relu(... relu(x W_0 + b_0) ...) W_L + b_L`, every layer written into `pass`.
///
/// Hidden layers are a product (`gemm::mm`) followed by one fused pass adding the bias and
/// applying ReLU ([`bias_relu`]); on this libtorch build `addmm` (which copies the bias into the
/// output and then accumulates the product onto it) cost about 12% more than `mm` for a
/// 256x256x256 product, more than the fused pass.
pub(crate) fn forward(net: &Net, x: &Tensor, pass: &mut Pass) {
    let last = net.depth() - 1;
    #[allow(unsafe_code)]
    // SAFETY: `pass` is this pass's own buffers, which no other thread touches (each of the
    // update's threads has its own `Pass`); the input and the parameters are only read, and
    // nobody writes them while passes run (Adam and Polyak run after both threads' passes).
    unsafe {
        for l in 0..last {
            let input = if l == 0 { x } else { &pass.h[l - 1] };
            gemm::mm(&pass.h[l], input, &net.w[l], false);
            bias_relu(&mut pass.h[l], &net.b[l]);
        }
        let input = if last == 0 { x } else { &pass.h[last - 1] };
        gemm::addmm(&pass.out, &net.b[last], input, &net.w[last]);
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
    let last = net.depth() - 1;
    if let Some(g) = grads {
        let _ = d_out.sum_intlist_out(&g.b[last], [0i64].as_slice(), false, Kind::Float);
    }
    let mut dz = d_out.shallow_clone();
    for l in (0..=last).rev() {
        let input = if l == 0 { x } else { &pass.h[l - 1] };
        #[allow(unsafe_code)]
        // SAFETY: the gradients `grads` and the buffers of `pass` are this thread's own (each of
        // the update's threads has its own, summed only after both have ended); the input,
        // `d_out` and the parameters are only read, and nobody writes them meanwhile.
        unsafe {
            if let Some(g) = grads {
                gemm::mm(&g.w[l], &input.tr(), &dz, false);
            }
            if l > 0 {
                gemm::mm(&pass.dh[l - 1], &dz, &net.w_t[l], false);
            }
        }
        if l > 0 {
            relu_backward(
                &mut pass.dh[l - 1],
                &pass.h[l - 1],
                grads.map(|g| &g.b[l - 1]),
            );
            dz = pass.dh[l - 1].shallow_clone();
        }
    }
    dz
}

/// `h = relu(h + b)` over the rows of `h` (`[B, width]`), in one pass on the CPU.
fn bias_relu(h: &mut Tensor, b: &Tensor) {
    let width = b.numel();
    #[allow(unsafe_code)]
    // SAFETY: `h` is this pass's own activation buffer, which no other thread touches (each of
    // the update's threads has its own `Pass`), and the bias `b` is a parameter, which nobody
    // writes while passes run (Adam and Polyak run after both threads' passes have ended).
    let fused = unsafe {
        host::with_slices([&*h], [b], |[h], [b]| {
            host::simd(|| {
                for row in h.chunks_exact_mut(width) {
                    for (x, &bias) in row.iter_mut().zip(b.iter()) {
                        let v = *x + bias;
                        // `v < 0` is false for NaN, which passes through as in libtorch's ReLU.
                        *x = if v < 0.0 { 0.0 } else { v };
                    }
                }
            })
        })
    };
    if fused.is_none() {
        let _ = h.g_add_(b);
        let _ = h.relu_();
    }
}

/// ReLU's backward from its output `h`, in place: `dh *= (h > 0)`; with `db`, also the bias
/// gradient, the column sums of the result. One pass on the CPU.
fn relu_backward(dh: &mut Tensor, h: &Tensor, db: Option<&Tensor>) {
    let width = h.size()[1] as usize;
    #[allow(unsafe_code)]
    // SAFETY: `dh` and `h` are this pass's own buffers and `db` a view of this thread's own
    // gradient tensor; no other thread touches any of them (each of the update's threads has
    // its own `Pass` and gradients, summed only after both have ended).
    let fused = unsafe {
        match db {
            Some(db) => host::with_slices([&*dh, db], [h], |[dh, db], [h]| {
                host::simd(|| mask_rows(dh, h, Some(db), width));
            }),
            None => host::with_slices([&*dh], [h], |[dh], [h]| {
                host::simd(|| mask_rows(dh, h, None, width));
            }),
        }
    };
    if fused.is_none() {
        let _ = h.threshold_backward_grad_input(dh, dh, 0.0);
        if let Some(db) = db {
            let _ = dh.sum_intlist_out(db, [0i64].as_slice(), false, Kind::Float);
        }
    }
}

/// The loop of [`relu_backward`]; `db` accumulates row by row (vectorised across columns).
#[inline(always)]
fn mask_rows(dh: &mut [f32], h: &[f32], mut db: Option<&mut [f32]>, width: usize) {
    if let Some(db) = db.as_deref_mut() {
        db.fill(0.0);
    }
    for (dh_row, h_row) in dh.chunks_exact_mut(width).zip(h.chunks_exact(width)) {
        for (d, &x) in dh_row.iter_mut().zip(h_row) {
            // As libtorch's threshold_backward: zero where `h <= 0`, NaN passing through.
            *d = if x <= 0.0 { 0.0 } else { *d };
        }
        if let Some(db) = db.as_deref_mut() {
            for (b, &d) in db.iter_mut().zip(dh_row.iter()) {
                *b += d;
            }
        }
    }
}
