//! Plain Rust loops over the memory of CPU tensors, where one fused pass beats a chain of
//! libtorch operations (each a dispatch and a full pass over memory).

use tch::{Kind, Tensor};

#[cfg(test)]
thread_local! {
    /// Makes [`with_slices`] refuse on this thread, so tests can run the tensor-operation paths
    /// that other devices take.
    pub(crate) static TENSOR_OPS_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// The byte range of a contiguous `f32` CPU tensor, or `None` for any other layout.
fn range(t: &Tensor) -> Option<(usize, usize)> {
    let ok = t.device() == tch::Device::Cpu && t.kind() == Kind::Float && t.is_contiguous();
    ok.then(|| {
        let start = t.data_ptr() as usize;
        (start, start + t.numel() * std::mem::size_of::<f32>())
    })
}

fn overlap(a: (usize, usize), b: (usize, usize)) -> bool {
    a.0 < a.1 && b.0 < b.1 && a.0 < b.1 && b.0 < a.1
}

/// Whether [`with_slices`] would run on `write` and `read`: every one a contiguous `f32` tensor
/// on the CPU, and no tensor written overlapping any other (the read ones may share memory).
pub(crate) fn fits(write: &[&Tensor], read: &[&Tensor]) -> bool {
    #[cfg(test)]
    if TENSOR_OPS_ONLY.with(std::cell::Cell::get) {
        return false;
    }
    let (Some(w), Some(r)) = (
        write.iter().map(|t| range(t)).collect::<Option<Vec<_>>>(),
        read.iter().map(|t| range(t)).collect::<Option<Vec<_>>>(),
    ) else {
        return false;
    };
    w.iter()
        .enumerate()
        .all(|(i, &a)| w[i + 1..].iter().chain(&r).all(|&b| !overlap(a, b)))
}

/// Runs `f` on the elements of `write` as mutable slices and of `read` as shared ones, when they
/// [`fits`]; returns `None` (running nothing) otherwise, so the caller falls back on tensor
/// operations.
///
/// # Safety
///
/// No other thread may write `read`'s memory, nor read or write `write`'s, while the call runs
/// (another tensor handle sharing the storage, on another thread, would alias the slices). The
/// checks of [`fits`] cover everything else: layout, device, kind, and overlap between the
/// tensors given here.
#[allow(unsafe_code)]
pub(crate) unsafe fn with_slices<const N: usize, const M: usize, R>(
    write: [&Tensor; N],
    read: [&Tensor; M],
    f: impl FnOnce([&mut [f32]; N], [&[f32]; M]) -> R,
) -> Option<R> {
    if !fits(&write, &read) {
        return None;
    }
    // SAFETY: each tensor is a contiguous f32 CPU tensor, so its `numel` elements lie at
    // `data_ptr` and are initialised; no written range overlaps another range, so no `&mut`
    // slice aliases any other slice (shared slices may alias each other, which is allowed); the
    // tensors are borrowed for the whole call, so no handle of ours can free or resize the
    // storage meanwhile; and by the caller's contract no other thread writes these ranges, or
    // reads the written ones, while the slices live.
    let (w, r) = unsafe {
        (
            write.map(|t| std::slice::from_raw_parts_mut(t.data_ptr().cast::<f32>(), t.numel())),
            read.map(|t| std::slice::from_raw_parts(t.data_ptr().cast::<f32>(), t.numel())),
        )
    };
    Some(f(w, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`with_slices`] on tensors that only this test's thread sees.
    fn slices<const N: usize, const M: usize, R>(
        write: [&Tensor; N],
        read: [&Tensor; M],
        f: impl FnOnce([&mut [f32]; N], [&[f32]; M]) -> R,
    ) -> Option<R> {
        #[allow(unsafe_code)]
        // SAFETY: the tensors are the test's own, and no other thread holds a handle to them.
        unsafe {
            with_slices(write, read, f)
        }
    }

    #[test]
    fn slices_see_and_change_the_tensor() {
        let a = Tensor::from_slice(&[1.0f32, 2.0, 3.0]);
        let b = Tensor::from_slice(&[10.0f32, 20.0, 30.0]);
        slices([&a], [&b, &b], |[x], [y, z]| {
            for ((x, y), z) in x.iter_mut().zip(y.iter()).zip(z.iter()) {
                *x += *y + *z;
            }
        })
        .unwrap();
        assert_eq!(Vec::<f32>::try_from(&a).unwrap(), [21.0, 42.0, 63.0]);
    }

    #[test]
    fn refuses_overlap_and_other_layouts() {
        let a = Tensor::from_slice(&[1.0f32, 2.0, 3.0, 4.0]);
        let none: [&Tensor; 0] = [];
        // A written tensor may overlap nothing, written or read.
        assert!(slices([&a, &a.narrow(0, 1, 2)], none, |_, _| ()).is_none());
        assert!(slices([&a], [&a.narrow(0, 1, 2)], |_, _| ()).is_none());
        assert!(slices([&a.view([2, 2]).tr()], none, |_, _| ()).is_none());
        assert!(slices([&a.to_kind(Kind::Double)], none, |_, _| ()).is_none());
        // Disjoint views of one tensor are fine, and read tensors may share memory.
        let (lo, hi) = (a.narrow(0, 0, 2), a.narrow(0, 2, 2));
        assert!(slices([&lo, &hi], none, |_, _| ()).is_some());
        assert!(slices([&lo], [&hi, &hi], |_, _| ()).is_some());
    }
}
