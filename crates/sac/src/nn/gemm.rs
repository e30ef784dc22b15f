//! Matrix products straight through BLAS's `sgemm_` on the tensors' memory.
//!
//! libtorch's `mm_out` ends in the same `sgemm_` call (its CPU wheels link MKL into
//! `libtorch_cpu.so` and export it), but reaches it through the dispatcher, shape checks and a
//! tensor iterator: some microseconds a product, and an update has about forty. Calling it here
//! keeps the product and drops the rest. The symbol is looked up at run time (`dlsym`), so a
//! libtorch without it, another device, or an operand BLAS cannot take (neither dimension of
//! unit stride, overlapping the output) falls back on `mm_out`/`addmm_`, with the same result.

use std::ffi::{c_char, c_int, c_void};
use std::sync::OnceLock;

use tch::{Kind, Tensor};

use super::host;

/// BLAS's `sgemm`, as MKL declares it for C (LP64: 32-bit integers, no hidden string lengths):
/// `C = alpha op(A) op(B) + beta C`, column-major.
type Sgemm = unsafe extern "C" fn(
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f32,
    a: *const f32,
    lda: *const c_int,
    b: *const f32,
    ldb: *const c_int,
    beta: *const f32,
    c: *mut f32,
    ldc: *const c_int,
);

/// `sgemm_` from the libraries loaded into the process (libtorch's), once.
fn sgemm() -> Option<Sgemm> {
    static SGEMM: OnceLock<Option<Sgemm>> = OnceLock::new();
    *SGEMM.get_or_init(|| {
        #[cfg(unix)]
        #[allow(unsafe_code)]
        // SAFETY: `dlsym` on the global namespace with a NUL-terminated name only reads; a
        // non-null result is the address of the exported function `sgemm_`, whose C signature
        // (MKL's and every LP64 BLAS's) is `Sgemm`.
        unsafe {
            let f: *mut c_void = libc::dlsym(libc::RTLD_DEFAULT, c"sgemm_".as_ptr());
            (!f.is_null()).then(|| std::mem::transmute::<*mut c_void, Sgemm>(f))
        }
        #[cfg(not(unix))]
        None
    })
}

/// How BLAS sees a 2-D `f32` CPU tensor `[rows, cols]` (any strides, one of them 1): the
/// transpose flag and leading dimension that make the column-major reading of its memory the
/// tensor's transpose, plus the byte range it spans.
#[derive(Debug, Clone, Copy)]
struct Operand {
    ptr: *mut f32,
    trans: u8,
    ld: c_int,
    span: (usize, usize),
}

/// The BLAS view of `t` as a row-major matrix, or `None` when BLAS cannot read it.
fn operand(t: &Tensor) -> Option<Operand> {
    if t.device() != tch::Device::Cpu || t.kind() != Kind::Float || t.dim() != 2 {
        return None;
    }
    let (size, stride) = (t.size(), t.stride());
    let (rows, cols) = (size[0], size[1]);
    let (s0, s1) = (stride[0], stride[1]);
    if rows < 1 || cols < 1 || s0 < 0 || s1 < 0 {
        return None;
    }
    // Row-major rows: BLAS reads the memory as the transpose (cols x rows, leading dimension
    // s0) and takes it as it is ('N'). Column-major (a transposed view): BLAS reads the tensor
    // itself (rows x cols, leading dimension s1) and transposes it ('T').
    let (trans, ld, min_ld) = if s1 == 1 || cols == 1 {
        (b'N', if rows == 1 { cols } else { s0 }, cols)
    } else if s0 == 1 || rows == 1 {
        (b'T', if cols == 1 { rows } else { s1 }, rows)
    } else {
        return None;
    };
    if ld < min_ld.max(1) || ld > c_int::MAX as i64 {
        return None;
    }
    let start = t.data_ptr() as usize;
    let last = (rows - 1) * s0 + (cols - 1) * s1;
    Some(Operand {
        ptr: t.data_ptr().cast(),
        trans,
        ld: ld as c_int,
        span: (start, start + (last as usize + 1) * size_of::<f32>()),
    })
}

/// `c = a b` (with `accumulate`, `c += a b`) for `a` `[m, k]`, `b` `[k, n]` and `c` `[m, n]`.
///
/// # Safety
///
/// No other thread may write `a`'s or `b`'s memory, nor read or write `c`'s, while it runs (as
/// for [`host::with_slices`]); the checks here cover shapes, layouts and overlap between the
/// three.
#[allow(unsafe_code)]
pub(crate) unsafe fn mm(c: &Tensor, a: &Tensor, b: &Tensor, accumulate: bool) {
    // SAFETY: passed on from the caller.
    if unsafe { blas(c, a, b, if accumulate { 1.0 } else { 0.0 }) } {
        return;
    }
    if accumulate {
        let _ = c.shallow_clone().addmm_(a, b);
    } else {
        let _ = a.mm_out(c, b);
    }
}

/// `c = a b + bias` with `bias` `[n]` added to every row, as `addmm_out`.
///
/// # Safety
///
/// As for [`mm`], with `bias` among the tensors read.
#[allow(unsafe_code)]
pub(crate) unsafe fn addmm(c: &Tensor, bias: &Tensor, a: &Tensor, b: &Tensor) {
    // SAFETY: the caller's contract covers `c` and `bias`; `with_slices` checks the rest.
    let filled = unsafe {
        host::with_slices([c], [bias], |[c], [bias]| {
            if !bias.is_empty() {
                c.chunks_exact_mut(bias.len())
                    .for_each(|row| row.copy_from_slice(bias));
            }
        })
    };
    // SAFETY: passed on from the caller.
    if filled.is_some() && unsafe { blas(c, a, b, 1.0) } {
        return;
    }
    let _ = bias.addmm_out(c, a, b);
}

/// The product through `sgemm_`; `false` (having done nothing) when it cannot take it.
#[allow(unsafe_code)]
unsafe fn blas(c: &Tensor, a: &Tensor, b: &Tensor, beta: f32) -> bool {
    let Some(sgemm) = sgemm().filter(|_| host::allowed()) else {
        return false;
    };
    let (Some(oa), Some(ob), Some(oc)) = (operand(a), operand(b), operand(c)) else {
        return false;
    };
    let (m, k) = (a.size()[0], a.size()[1]);
    let n = b.size()[1];
    let fits_int = |x: i64| x <= c_int::MAX as i64;
    if b.size()[0] != k
        || c.size() != [m, n]
        || oc.trans != b'N'
        || ![m, n, k].into_iter().all(fits_int)
        || host::overlap(oc.span, oa.span)
        || host::overlap(oc.span, ob.span)
    {
        return false;
    }
    let (m, n, k) = (m as c_int, n as c_int, k as c_int);
    let (ta, tb) = (oa.trans as c_char, ob.trans as c_char);
    let alpha = 1.0f32;
    // Row-major C = A B is column-major C^T = B^T A^T: BLAS's "A" is our b and its "B" our a,
    // each read as its transpose (see `operand`), giving C^T in C's memory.
    // SAFETY: the three operands are f32 CPU memory of the shapes and leading dimensions BLAS is
    // told (checked above and in `operand`); C overlaps neither input; by the caller's contract
    // no other thread touches them meanwhile.
    unsafe {
        sgemm(
            &tb, &ta, &n, &m, &k, &alpha, ob.ptr, &ob.ld, oa.ptr, &oa.ld, &beta, oc.ptr, &oc.ld,
        );
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(t: &Tensor) -> Vec<f32> {
        Vec::<f32>::try_from(&t.contiguous().view(-1)).unwrap()
    }

    /// Equal to f32 rounding: libtorch may order a product's sums differently for some layouts.
    fn assert_close(got: &Tensor, want: &Tensor, what: &str) {
        let (got, want) = (values(got), values(want));
        assert_eq!(got.len(), want.len(), "{what}");
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-5 * (1.0 + w.abs()),
                "{what}: {g} vs {w}"
            );
        }
    }

    fn matrix(rows: i64, cols: i64, seed: i64) -> Tensor {
        let n = rows * cols;
        let v: Vec<f32> = (0..n)
            .map(|i| ((i * 7 + seed * 13) as f32 * 0.37).sin())
            .collect();
        Tensor::from_slice(&v).view([rows, cols])
    }

    #[test]
    fn the_symbol_is_found_in_libtorch() {
        assert!(sgemm().is_some(), "libtorch exports no sgemm_");
    }

    #[test]
    fn products_match_libtorch_for_every_layout() {
        // Shapes of the update: skinny first and last layers, square hidden ones, one column.
        for (m, k, n) in [
            (256, 14, 256),
            (256, 256, 256),
            (128, 256, 1),
            (7, 3, 6),
            (1, 5, 1),
        ] {
            let a = matrix(m, k, 1);
            let b = matrix(k, n, 2);
            let at = matrix(k, m, 3);
            let bt = matrix(n, k, 4);
            for (x, y) in [
                (&a, &b),
                (&at.tr(), &b),
                (&a, &bt.tr()),
                (&at.tr(), &bt.tr()),
            ] {
                let want = x.mm(y);
                let c = Tensor::zeros([m, n], (Kind::Float, tch::Device::Cpu));
                #[allow(unsafe_code)]
                // SAFETY: the tensors are this test's own.
                unsafe {
                    assert!(blas(&c, x, y, 0.0), "{m}x{k}x{n}: BLAS refused");
                    assert_close(&c, &want, &format!("{m}x{k}x{n}"));
                    mm(&c, x, y, true);
                }
                assert_close(&c, &(&want + &want), &format!("{m}x{k}x{n} accumulated"));
            }
        }
    }

    #[test]
    fn addmm_adds_the_bias_to_every_row() {
        let (a, b) = (matrix(5, 4, 1), matrix(4, 3, 2));
        let bias = Tensor::from_slice(&[1.0f32, -2.0, 0.5]);
        let c = Tensor::zeros([5, 3], (Kind::Float, tch::Device::Cpu));
        #[allow(unsafe_code)]
        // SAFETY: the tensors are this test's own.
        unsafe {
            addmm(&c, &bias, &a, &b);
        }
        assert_close(&c, &bias.addmm(&a, &b), "addmm");
    }

    #[test]
    fn refuses_what_blas_cannot_take_and_falls_back() {
        let a = matrix(4, 4, 1);
        let c = Tensor::zeros([4, 4], (Kind::Float, tch::Device::Cpu));
        // No unit stride: every other column.
        let strided = matrix(4, 8, 2).slice(1, 0, 8, 2);
        // An output overlapping an input; the spans of column blocks interleave, so only row
        // blocks count as disjoint.
        let big = matrix(8, 4, 3);
        let (top, bottom) = (big.narrow(0, 0, 4), big.narrow(0, 4, 4));
        let columns = matrix(4, 8, 4);
        #[allow(unsafe_code)]
        // SAFETY: the tensors are this test's own.
        unsafe {
            assert!(!blas(&c, &a, &strided, 0.0));
            assert!(!blas(&c.tr(), &a, &a, 0.0), "a transposed output");
            assert!(!blas(&top, &a, &big.narrow(0, 2, 4), 0.0), "overlap");
            let (left, right) = (columns.narrow(1, 0, 4), columns.narrow(1, 4, 4));
            assert!(!blas(&left, &right, &a, 0.0), "interleaved column blocks");
            assert!(!blas(&c, &a.to_kind(Kind::Double), &a, 0.0));
            // The fallback computes the same product.
            mm(&c, &a, &strided, false);
            assert_close(&c, &a.mm(&strided), "fallback");
            let want = bottom.mm(&a);
            assert!(
                blas(&top, &bottom, &a, 0.0),
                "disjoint row blocks of one tensor"
            );
            assert_close(&top, &want, "disjoint row blocks");
        }
    }
}
