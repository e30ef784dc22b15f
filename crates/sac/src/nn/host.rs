//! Plain Rust loops over the memory of CPU tensors, where one fused pass beats a chain of
//! libtorch operations (each a dispatch and a full pass over memory).

use tch::{Kind, Tensor};

#[cfg(test)]
thread_local! {
    /// Makes [`with_slices`] refuse on this thread, so tests can run the tensor-operation paths
    /// that other devices take.
    pub(crate) static TENSOR_OPS_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether host loops may run on this thread: always, except in tests that set
/// [`TENSOR_OPS_ONLY`].
pub(super) fn allowed() -> bool {
    #[cfg(test)]
    if TENSOR_OPS_ONLY.with(std::cell::Cell::get) {
        return false;
    }
    true
}

/// The byte range of a contiguous `f32` CPU tensor, or `None` for any other layout.
fn range(t: &Tensor) -> Option<(usize, usize)> {
    let ok = t.device() == tch::Device::Cpu && t.kind() == Kind::Float && t.is_contiguous();
    ok.then(|| {
        let start = t.data_ptr() as usize;
        (start, start + t.numel() * std::mem::size_of::<f32>())
    })
}

/// Whether two byte ranges share a byte.
pub(super) fn overlap(a: (usize, usize), b: (usize, usize)) -> bool {
    a.0 < a.1 && b.0 < b.1 && a.0 < b.1 && b.0 < a.1
}

/// Whether [`with_slices`] would run on `write` and `read`: every one a contiguous `f32` tensor
/// on the CPU, and no tensor written overlapping any other (the read ones may share memory).
pub(crate) fn fits(write: &[&Tensor], read: &[&Tensor]) -> bool {
    if !allowed() {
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

/// The environment variable that chooses the build of the host loops: unset or `native` uses
/// AVX2 where the CPU has it, `baseline` the target's baseline (SSE2 on x86-64) on any CPU, as a
/// CPU without AVX2 would (`cargo xtask test --cpu-levels` runs the suite so). It is read once,
/// when the first loop runs; the two builds of the loops compute the same bits. On AMD,
/// `baseline` also sends the products the `gemm` crate would take (the narrow ones, and on Zen 2
/// all but the one-wide) to MKL, as on a CPU without AVX2 ([`crate::products_rule`]), so there
/// the update's numbers differ from `native`'s in the last bits, and a run resumes bit for bit
/// only under the setting it ran with.
pub const SIMD_ENV: &str = "VTS_HOST_SIMD";

/// Whether the host loops run their AVX2 build: the CPU has it and [`SIMD_ENV`] allows it.
pub fn uses_avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| {
        let allowed = match std::env::var(SIMD_ENV).as_deref() {
            Err(_) | Ok("" | "native") => true,
            Ok("baseline") => false,
            Ok(other) => {
                eprintln!(
                    "warning: {SIMD_ENV}={other:?} is not a level (valid: native, baseline); \
                     using native"
                );
                true
            }
        };
        #[cfg(target_arch = "x86_64")]
        return allowed && std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        return {
            let _ = allowed;
            false
        };
    })
}

/// Runs `f`, compiled for AVX2 when the CPU has it (checked once, at run time, see
/// [`uses_avx2`]), else for the target's baseline (SSE2 on x86-64).
///
/// The loops of `f` are inlined into a function built with AVX2 enabled, so they vectorise eight
/// lanes wide instead of four. The numbers stay the same bit for bit: Rust never contracts a
/// multiply and an add into an FMA, and it keeps the order of every sum, so the wider
/// instructions compute exactly what the narrower ones do. (ReLU's backward took 20 us a layer as
/// SSE2 and 14 us as AVX2 in a microbenchmark.)
#[inline(always)]
pub(crate) fn simd<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if uses_avx2() {
        #[allow(unsafe_code)]
        // SAFETY: the CPU has AVX2 (`uses_avx2` checked it), the only requirement of `avx2`.
        return unsafe { avx2(f) };
    }
    f()
}

/// `f()`, with AVX2 enabled for the code inlined into it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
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
