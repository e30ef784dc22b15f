//! Plain Rust loops over the memory of CPU tensors, where one fused pass beats a chain of
//! libtorch operations (each a dispatch and a full pass over memory).

use tch::{Kind, Tensor};

#[cfg(test)]
thread_local! {
    /// Makes [`with_slices`] refuse on this thread, so tests can run the tensor-operation paths
    /// that other devices take.
    pub(crate) static TENSOR_OPS_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether [`with_slices`] would run on `tensors`: every one a contiguous `f32` tensor on the
/// CPU, no two overlapping in memory.
pub(crate) fn fits(tensors: &[&Tensor]) -> bool {
    #[cfg(test)]
    if TENSOR_OPS_ONLY.with(std::cell::Cell::get) {
        return false;
    }
    let ranges: Option<Vec<(usize, usize)>> = tensors
        .iter()
        .map(|t| {
            let ok = t.device() == tch::Device::Cpu && t.kind() == Kind::Float && t.is_contiguous();
            ok.then(|| {
                let start = t.data_ptr() as usize;
                (start, start + t.numel() * std::mem::size_of::<f32>())
            })
        })
        .collect();
    let Some(ranges) = ranges else {
        return false;
    };
    ranges.iter().enumerate().all(|(i, a)| {
        ranges[i + 1..]
            .iter()
            .all(|b| a.0 >= a.1 || b.0 >= b.1 || a.1 <= b.0 || b.1 <= a.0)
    })
}

/// Runs `f` on the elements of `tensors` as mutable slices, when they [`fits`]; returns `None`
/// (running nothing) otherwise, so the caller falls back on tensor operations.
pub(crate) fn with_slices<const N: usize, R>(
    tensors: [&Tensor; N],
    f: impl FnOnce([&mut [f32]; N]) -> R,
) -> Option<R> {
    if !fits(&tensors) {
        return None;
    }
    #[allow(unsafe_code)]
    // SAFETY: each tensor is a contiguous f32 CPU tensor, so its `numel` elements lie at
    // `data_ptr` and are initialised; the ranges are pairwise disjoint, so the slices alias
    // nothing among themselves; and the tensors are borrowed for the whole call, so no handle of
    // ours can free or resize the storage meanwhile. Another thread may hold handles to other
    // parts of the same storage (the update's second shard), never to these ranges.
    let slices = tensors
        .map(|t| unsafe { std::slice::from_raw_parts_mut(t.data_ptr().cast::<f32>(), t.numel()) });
    Some(f(slices))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_see_and_change_the_tensor() {
        let a = Tensor::from_slice(&[1.0f32, 2.0, 3.0]);
        let b = Tensor::from_slice(&[10.0f32, 20.0, 30.0]);
        with_slices([&a, &b], |[x, y]| {
            for (x, y) in x.iter_mut().zip(y.iter()) {
                *x += *y;
            }
        })
        .unwrap();
        assert_eq!(Vec::<f32>::try_from(&a).unwrap(), [11.0, 22.0, 33.0]);
    }

    #[test]
    fn refuses_overlap_and_other_layouts() {
        let a = Tensor::from_slice(&[1.0f32, 2.0, 3.0, 4.0]);
        assert!(with_slices([&a, &a.narrow(0, 1, 2)], |_| ()).is_none());
        assert!(with_slices([&a.view([2, 2]).tr()], |_| ()).is_none());
        assert!(with_slices([&a.to_kind(Kind::Double)], |_| ()).is_none());
        // Disjoint views of one tensor are fine.
        assert!(with_slices([&a.narrow(0, 0, 2), &a.narrow(0, 2, 2)], |_| ()).is_some());
    }
}
