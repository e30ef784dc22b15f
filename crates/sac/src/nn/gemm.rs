//! Matrix products straight through BLAS's `sgemm_` on the tensors' memory.
//!
//! libtorch's `mm_out` ends in the same `sgemm_` call (its CPU wheels link MKL into
//! `libtorch_cpu.so` and export it), but reaches it through the dispatcher, shape checks and a
//! tensor iterator: some microseconds a product, and an update has about forty. Calling it here
//! keeps the product and drops the rest. The symbol is looked up at run time (`dlsym`), so a
//! libtorch without it, another device, or an operand BLAS cannot take (neither dimension of
//! unit stride, overlapping the output) falls back on `mm_out`/`addmm_`, with the same result.
//!
//! One class of product goes to the `gemm` crate instead ([`library`]): on AMD processors with
//! AVX2 and FMA, a product of 32 rows or more with 2 to 8 output columns (the actor's 6-wide
//! head, forward and its weight gradient, and the critics' 3-wide gradient to the action). MKL
//! takes these by a path that does not vectorise them, at 2 to 7 GFLOP/s on the first Zen
//! generation and on Zen 3, and the `gemm` crate at 10 to 31, 3 to 6 times faster (`cargo bench
//! -p sac --bench products`), which makes a whole update on Zen 3 2 to 4% faster, winning 329 of
//! 480 rounds against MKL alone (`cargo bench -p sac --bench rule`, docs/performance.md). Those
//! two generations are the AMD processors measured; the rule takes every AMD processor with AVX2
//! and FMA on the assumption that MKL's narrow path is the same on all of them (it was on both).
//!
//! On Zen 2 (AMD family 23, models 48 and up) the rule goes further: every product of 32 rows
//! or more with 2 output columns or more goes to the `gemm` crate, the 256-cube hidden products
//! among them. There MKL multiplies the hidden products forward and backward (13 of an update's
//! 16 of that size) at 59-67 GFLOP/s, two thirds of the core's FMA peak, and the `gemm` crate at
//! 78-85, 1.28-1.31x faster; an update's products run 1.26-1.36x faster through it than through
//! MKL, and a whole update on one thread 1.20x faster than with every product through MKL, in
//! all 80 rounds of each of two runs (the narrow rule alone: 1.02x; on two threads 1.08x;
//! docs/performance.md, "On Zen 2"). One-wide outputs (the critics' heads, which MKL takes as
//! `gemv`) stay MKL's, where the two are within 5% or MKL wins. On the first Zen generation and
//! on Zen 3 MKL's kernel runs the hidden products at 75-90% of the peak and the `gemm` crate is
//! no faster, so there only the narrow products move (Zen 4 and later were not measured, and
//! take the narrow rule).
//!
//! The rule is fixed by the CPU and the shape, never by a measurement, so a run repeats bit for
//! bit on its machine; on Intel, where nothing was measured, every product stays MKL's.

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

/// Which library computes a product that BLAS can take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Library {
    /// MKL's `sgemm_`, the one libtorch carries.
    Mkl,
    /// The `gemm` crate (pure Rust, runtime dispatch), on the calling thread.
    GemmCrate,
}

/// The facts about the CPU that [`library`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Cpu {
    amd: bool,
    avx2_fma: bool,
    /// AMD family 23 (17h), models 48 (30h) and up: Zen 2. Models below are the first Zen
    /// generation and Zen+; Zen 3 and later are families 25 and 26.
    zen2: bool,
}

/// Output columns of the products the `gemm` crate takes on AMD: the measured narrow shapes
/// (6 and 3 columns) and their neighbours, all below MKL's vectorised width.
const NARROW_COLUMNS: std::ops::RangeInclusive<i64> = 2..=8;

/// Rows from which a narrow product goes to the `gemm` crate (the update's narrow products have
/// 256, the batch or the hidden width; 128 on two threads); acting on one observation (one row)
/// stays MKL's, so acting and evaluation never change.
const NARROW_MIN_ROWS: i64 = 32;

/// The library for `c[m, n] = a[m, k] b[k, n]` on `cpu` (see the module's documentation).
fn route(cpu: Cpu, m: i64, n: i64) -> Library {
    let gemm_crate = cpu.amd
        && cpu.avx2_fma
        && m >= NARROW_MIN_ROWS
        && (NARROW_COLUMNS.contains(&n) || (cpu.zen2 && n >= 2));
    if gemm_crate {
        Library::GemmCrate
    } else {
        Library::Mkl
    }
}

/// Whether an AMD processor's CPUID leaf 1 `eax` (its signature) is Zen 2's: family 23 (17h),
/// models 48 (30h) and up. The family is the base family (bits 8-11, 15 on AMD since family 15)
/// plus the extended family (bits 20-27); the model the extended model (bits 16-19) above the
/// base model (bits 4-7).
fn is_zen2(eax: u32) -> bool {
    let family = ((eax >> 8) & 0xf) + ((eax >> 20) & 0xff);
    let model = ((eax >> 16) & 0xf) << 4 | ((eax >> 4) & 0xf);
    family == 0x17 && model >= 0x30
}

/// This machine's CPU, read once. The host loops' [`host::SIMD_ENV`]`=baseline` counts as a CPU
/// without AVX2 here too, so `cargo xtask test --cpu-levels` runs MKL for every product.
fn this_cpu() -> Cpu {
    static CPU: OnceLock<Cpu> = OnceLock::new();
    *CPU.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            // CPUID leaf 0: the vendor's twelve bytes in EBX, EDX, ECX.
            let v = std::arch::x86_64::__cpuid(0);
            let vendor = [v.ebx, v.edx, v.ecx].map(u32::to_le_bytes).concat();
            let amd = vendor == b"AuthenticAMD";
            Cpu {
                amd,
                avx2_fma: host::uses_avx2() && std::arch::is_x86_feature_detected!("fma"),
                zen2: amd && is_zen2(std::arch::x86_64::__cpuid(1).eax),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Cpu {
            amd: false,
            avx2_fma: false,
            zen2: false,
        }
    })
}

/// The library that computes `c[m, n] = a[m, k] b[k, n]` on this machine, when BLAS can take
/// the operands' layout.
pub(crate) fn library(m: i64, n: i64) -> Library {
    if let Some(forced) = FORCED.with(std::cell::Cell::get) {
        return forced;
    }
    route(this_cpu(), m, n)
}

/// What [`library`] does on this machine, in words (`vts bench` prints it).
pub fn products_rule() -> &'static str {
    let cpu = this_cpu();
    if route(cpu, NARROW_MIN_ROWS, 256) == Library::GemmCrate {
        "the gemm crate for products of 32 rows or more with 2 output columns or more, MKL's \
         sgemm for the rest (AMD Zen 2, AVX2 and FMA)"
    } else if route(cpu, NARROW_MIN_ROWS, *NARROW_COLUMNS.start()) == Library::GemmCrate {
        "MKL's sgemm, except products of 32 rows or more with 2 to 8 output columns: the gemm \
         crate (AMD, AVX2 and FMA)"
    } else {
        "MKL's sgemm for every product"
    }
}

thread_local! {
    /// The library [`library`] answers for every product on this thread, when set
    /// ([`with_mkl_only`], and the tests' `with_library`); the executor carries it to its worker
    /// for the jobs it is given ([`forced`], [`forced_as`]).
    static FORCED: std::cell::Cell<Option<Library>> = const { std::cell::Cell::new(None) };
}

/// What [`library`] is forced to answer on this thread, if anything.
pub(crate) fn forced() -> Option<Library> {
    FORCED.with(std::cell::Cell::get)
}

/// Runs `f` with [`library`] forced to `forced` on this thread (`None`: the rule), and restores
/// what it was before, also when `f` panics.
pub(crate) fn forced_as<R>(forced: Option<Library>, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Library>);
    impl Drop for Restore {
        fn drop(&mut self) {
            FORCED.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(FORCED.with(|c| c.replace(forced)));
    f()
}

/// Runs `f` with every product of this thread's updates through MKL's `sgemm_`, whatever
/// [`products_rule`] says: the baseline that `cargo bench -p sac --bench rule` measures the rule
/// against, round by round in one process. An update on two threads started within `f` computes
/// its second half with MKL too (the executor carries the setting to its worker), so within `f`
/// the numbers are those of a build without the rule.
pub fn with_mkl_only<R>(f: impl FnOnce() -> R) -> R {
    forced_as(Some(Library::Mkl), f)
}

#[cfg(test)]
thread_local! {
    /// Products this thread computed through the `gemm` crate.
    static GEMM_CRATE_CALLS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Runs `f` with [`library`] answering `forced` on this thread; returns what `f` returned
/// and how many products went through the `gemm` crate meanwhile.
#[cfg(test)]
pub(crate) fn with_library<R>(forced: Library, f: impl FnOnce() -> R) -> (R, u64) {
    let before = GEMM_CRATE_CALLS.with(std::cell::Cell::get);
    let r = forced_as(Some(forced), f);
    (r, GEMM_CRATE_CALLS.with(std::cell::Cell::get) - before)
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
    if library(m, n) == Library::GemmCrate {
        // SAFETY: as below; the `gemm` crate reads and writes through the tensors' own strides.
        unsafe { gemm_crate(c, a, b, [m, n, k], beta) };
        return true;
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

/// `c = a b + beta c` through the `gemm` crate on this thread, for operands [`blas`] checked,
/// of the sizes `[m, n, k]` it read.
///
/// # Safety
///
/// As for [`blas`], once it has checked shapes, layouts and overlap.
#[allow(unsafe_code)]
unsafe fn gemm_crate(c: &Tensor, a: &Tensor, b: &Tensor, [m, n, k]: [i64; 3], beta: f32) {
    #[cfg(test)]
    GEMM_CRATE_CALLS.with(|calls| calls.set(calls.get() + 1));
    let strides = |t: &Tensor| {
        let s = t.stride();
        (s[1] as isize, s[0] as isize)
    };
    let ((c_cs, c_rs), (a_cs, a_rs), (b_cs, b_rs)) = (strides(c), strides(a), strides(b));
    // SAFETY: the caller's contract: f32 CPU memory of these shapes and strides, `c` disjoint
    // from both inputs, no other thread touching them. The crate computes
    // dst = alpha dst + beta (lhs rhs), reading dst only when told to: so our `beta` (the
    // weight of C) is its `alpha`, and its `beta` is 1.
    unsafe {
        ::gemm::gemm(
            m as usize,
            n as usize,
            k as usize,
            c.data_ptr().cast::<f32>(),
            c_cs,
            c_rs,
            beta != 0.0,
            a.data_ptr().cast::<f32>().cast_const(),
            a_cs,
            a_rs,
            b.data_ptr().cast::<f32>().cast_const(),
            b_cs,
            b_rs,
            beta,
            1.0,
            false,
            false,
            false,
            ::gemm::Parallelism::None,
        );
    }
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

    /// The operands of an `[m, k] x [k, n]` product in every layout BLAS takes: each side
    /// contiguous or a transposed view.
    fn layouts(m: i64, k: i64, n: i64) -> [(Tensor, Tensor); 4] {
        let (a, b) = (matrix(m, k, 1), matrix(k, n, 2));
        let (at, bt) = (matrix(k, m, 3).tr(), matrix(n, k, 4).tr());
        [
            (a.shallow_clone(), b.shallow_clone()),
            (at.shallow_clone(), b),
            (a, bt.shallow_clone()),
            (at, bt),
        ]
    }

    #[test]
    fn the_symbol_is_found_in_libtorch() {
        assert!(sgemm().is_some(), "libtorch exports no sgemm_");
    }

    /// One narrow product `c = a b` (256 x 256 times 256 x 6), the class the rule routes.
    fn narrow_product() {
        let (a, b, c) = (matrix(256, 256, 1), matrix(256, 6, 2), matrix(256, 6, 3));
        #[allow(unsafe_code)]
        // SAFETY: the tensors are this function's own.
        unsafe {
            mm(&c, &a, &b, false);
        }
    }

    #[test]
    fn mkl_only_covers_its_closure_and_restores_the_rule_after() {
        let ((), calls) = with_library(Library::GemmCrate, || {
            with_mkl_only(narrow_product);
            narrow_product();
        });
        assert_eq!(
            calls, 1,
            "MKL inside with_mkl_only, the gemm crate again after it"
        );
        let ((), calls) = with_library(Library::GemmCrate, || {
            let inner = std::panic::catch_unwind(|| with_mkl_only(|| panic!("inside")));
            assert!(inner.is_err());
            narrow_product();
        });
        assert_eq!(forced(), None, "the rule again once nothing is forced");
        assert_eq!(
            calls, 1,
            "a panic inside with_mkl_only restores what was forced before"
        );
    }

    #[test]
    fn the_rule_sends_only_amd_batches_with_narrow_outputs_to_the_gemm_crate() {
        let amd = Cpu {
            amd: true,
            avx2_fma: true,
            zen2: false,
        };
        // The update's narrow products: the actor's head (6) forward and its weight gradient,
        // the critics' gradient to the action (3).
        for (m, n) in [(256, 6), (256, 3), (32, 2), (4096, 8)] {
            assert_eq!(route(amd, m, n), Library::GemmCrate, "{m}x{n}");
        }
        // One observation, one-wide critic heads, hidden and input layers, the actor's head
        // weight gradient read the other way round (6 rows).
        for (m, n) in [
            (1, 6),
            (31, 6),
            (256, 1),
            (256, 9),
            (256, 256),
            (256, 14),
            (6, 256),
        ] {
            assert_eq!(route(amd, m, n), Library::Mkl, "{m}x{n}");
        }
        // Elsewhere every product stays MKL's.
        for cpu in [
            Cpu {
                amd: false,
                avx2_fma: true,
                zen2: false,
            },
            Cpu {
                amd: true,
                avx2_fma: false,
                zen2: false,
            },
            Cpu {
                amd: true,
                avx2_fma: false,
                zen2: true,
            },
        ] {
            assert_eq!(route(cpu, 256, 6), Library::Mkl, "{cpu:?}");
            assert_eq!(route(cpu, 256, 256), Library::Mkl, "{cpu:?}");
        }
    }

    #[test]
    fn zen2_is_told_from_its_neighbours_by_the_signature() {
        // Published CPUID signatures: Zen 2 (EPYC 7002 "Rome", family 17h model 31h; Ryzen
        // 3000 "Matisse", 71h; Ryzen 4000 "Renoir", 60h), the first Zen generation (EPYC 7001
        // "Naples", 17h model 01h; Ryzen 2000 "Pinnacle Ridge", Zen+, 08h), Zen 3 (EPYC 7003
        // "Milan", 19h model 01h) and Zen 4 (EPYC 9004 "Genoa", 19h model 11h).
        for eax in [0x0083_0F10, 0x0087_0F10, 0x0086_0F01] {
            assert!(is_zen2(eax), "{eax:#010x}");
        }
        for eax in [0x0080_0F12, 0x0080_0F82, 0x00A0_0F11, 0x00A1_0F11] {
            assert!(!is_zen2(eax), "{eax:#010x}");
        }
    }

    #[test]
    fn on_zen2_the_rule_sends_every_batch_product_with_two_columns_or_more_to_the_gemm_crate() {
        let zen2 = Cpu {
            amd: true,
            avx2_fma: true,
            zen2: true,
        };
        // Hidden and input layers forward, their input gradients, the heads with several
        // outputs, the weight gradients with a batch of rows (the hidden ones: 256 rows).
        for (m, n) in [
            (256, 256),
            (256, 14),
            (128, 256),
            (256, 6),
            (256, 3),
            (32, 2),
        ] {
            assert_eq!(route(zen2, m, n), Library::GemmCrate, "{m}x{n}");
        }
        // One observation, the one-wide critic heads, the input layers' weight gradients (11
        // and 14 rows), fewer than 32 rows.
        for (m, n) in [(1, 256), (1, 6), (256, 1), (14, 256), (11, 256), (31, 256)] {
            assert_eq!(route(zen2, m, n), Library::Mkl, "{m}x{n}");
        }
    }

    #[test]
    fn the_gemm_crate_computes_what_libtorch_does_for_every_layout() {
        for (m, k, n) in [
            (256, 256, 6),
            (256, 256, 3),
            (64, 14, 2),
            (40, 1, 8),
            (130, 200, 70),
        ] {
            for (x, y) in &layouts(m, k, n) {
                let want = x.mm(y);
                let c = matrix(m, n, 5);
                let (_, calls) = with_library(Library::GemmCrate, || {
                    #[allow(unsafe_code)]
                    // SAFETY: the tensors are this test's own.
                    unsafe {
                        assert!(blas(&c, x, y, 0.0), "{m}x{k}x{n}: refused");
                        assert_close(&c, &want, &format!("{m}x{k}x{n}"));
                        mm(&c, x, y, true);
                    }
                });
                assert_eq!(
                    calls, 2,
                    "{m}x{k}x{n}: both products through the gemm crate"
                );
                assert_close(&c, &(&want + &want), &format!("{m}x{k}x{n} accumulated"));
                let bias = matrix(1, n, 6).view(-1);
                let (_, calls) = with_library(Library::GemmCrate, || {
                    #[allow(unsafe_code)]
                    // SAFETY: the tensors are this test's own.
                    unsafe {
                        addmm(&c, &bias, x, y);
                    }
                });
                assert_eq!(calls, 1, "{m}x{k}x{n}: addmm through the gemm crate");
                assert_close(&c, &bias.addmm(x, y), &format!("{m}x{k}x{n} addmm"));
            }
        }
    }

    #[test]
    fn products_match_libtorch_for_every_layout() {
        let ((), calls) = with_library(Library::Mkl, mkl_products_match_libtorch);
        assert_eq!(calls, 0, "MKL computed every product");
    }

    fn mkl_products_match_libtorch() {
        // Shapes of the update: skinny first and last layers, square hidden ones, one column.
        for (m, k, n) in [
            (256, 14, 256),
            (256, 256, 256),
            (128, 256, 1),
            (7, 3, 6),
            (256, 256, 6),
            (1, 5, 1),
        ] {
            for (x, y) in &layouts(m, k, n) {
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
