//! The core's fused multiply-add peak, measured: the physical limit of the update's products,
//! which MKL's own rate is not (MKL runs a generic path on AMD processors).
//!
//! A loop of independent FMA chains on the widest vectors the CPU has (AVX-512 or AVX2 with
//! FMA), enough chains in flight to cover the FMA latency on every core of this project's
//! machines (Zen 2: two FMA pipes of latency 5, so ten; Intel: two of latency 4, so eight), and
//! few enough that they and the two constants stay in registers (16 ymm registers with AVX2, 32
//! zmm with AVX-512), so that the loop runs at the issue rate: two vector FMAs a cycle, 32
//! single-precision FLOP a cycle with AVX2, 64 with AVX-512 on two FMA ports.

use std::hint::black_box;
use std::time::Instant;

/// Independent accumulators of the AVX2 loop: 12 chains and 2 constants of 16 registers.
const CHAINS_AVX2: usize = 12;

/// Independent accumulators of the AVX-512 loop (32 registers).
const CHAINS_AVX512: usize = 16;

/// The vector instructions the peak loop ran on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// 512-bit FMAs (AVX-512F).
    Avx512,
    /// 256-bit FMAs (AVX2 and FMA).
    Avx2Fma,
}

impl Isa {
    /// The widest FMA this CPU has, or `None` (no FMA: no peak figure).
    pub fn detect() -> Option<Isa> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Some(Isa::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Some(Isa::Avx2Fma);
            }
        }
        None
    }

    /// The name, for the table and the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2Fma => "avx2+fma",
        }
    }

    /// Single-precision FLOP of one iteration of the loop: chains times lanes times two.
    fn flop_per_iter(self) -> usize {
        match self {
            Isa::Avx512 => 2 * CHAINS_AVX512 * 16,
            Isa::Avx2Fma => 2 * CHAINS_AVX2 * 8,
        }
    }
}

/// Runs `iters` iterations of the loop on `isa`'s vectors and returns the seconds taken.
fn run(isa: Isa, iters: u64) -> f64 {
    let t = Instant::now();
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: `isa` came from `Isa::detect`, which checked that the CPU has its instructions.
    unsafe {
        match isa {
            Isa::Avx512 => black_box(fma_avx512(black_box(iters), black_box(SEED))),
            Isa::Avx2Fma => black_box(fma_avx2(black_box(iters), black_box(SEED))),
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (isa, iters);
    t.elapsed().as_secs_f64()
}

/// The loop's constants `[start, m, c]`, passed through `black_box` so that the compiler cannot
/// fold the chains (started at their fixed point, they would be loop-invariant).
const SEED: [f32; 3] = [0.5, 0.999_999, 1e-6];

/// [`CHAINS_AVX2`] chains of `acc = acc * m + c` on 256-bit vectors, `iters` times, from `[start, m, c]`;
/// returns a lane sum so that nothing is optimised away.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fma_avx2(iters: u64, [start, m, c]: [f32; 3]) -> f32 {
    use std::arch::x86_64::*;
    // A multiplier below one and the addend keep every chain bounded: acc tends to c / (1 - m).
    let m = _mm256_set1_ps(m);
    let c = _mm256_set1_ps(c);
    let mut acc = [_mm256_set1_ps(start); CHAINS_AVX2];
    for _ in 0..iters {
        for a in &mut acc {
            *a = _mm256_fmadd_ps(*a, m, c);
        }
    }
    let mut sum = _mm256_setzero_ps();
    for a in acc {
        sum = _mm256_add_ps(sum, a);
    }
    let mut out = [0f32; 8];
    #[allow(unsafe_code)]
    // SAFETY: `out` has room for the eight lanes of one 256-bit vector.
    unsafe {
        _mm256_storeu_ps(out.as_mut_ptr(), sum)
    };
    out.iter().sum()
}

/// As [`fma_avx2`], on 512-bit vectors.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fma_avx512(iters: u64, [start, m, c]: [f32; 3]) -> f32 {
    use std::arch::x86_64::*;
    let m = _mm512_set1_ps(m);
    let c = _mm512_set1_ps(c);
    let mut acc = [_mm512_set1_ps(start); CHAINS_AVX512];
    for _ in 0..iters {
        for a in &mut acc {
            *a = _mm512_fmadd_ps(*a, m, c);
        }
    }
    let mut sum = _mm512_setzero_ps();
    for a in acc {
        sum = _mm512_add_ps(sum, a);
    }
    _mm512_reduce_add_ps(sum)
}

/// The FLOP of `iters` iterations.
fn flop(isa: Isa, iters: u64) -> f64 {
    isa.flop_per_iter() as f64 * iters as f64
}

/// Iterations of the loop in one call of [`seconds_per_call`]: about a millisecond.
pub const ITERS_PER_CALL: u64 = 1 << 17;

/// The FLOP of one call of [`seconds_per_call`] on `threads` cores.
pub fn flop_per_call(isa: Isa, threads: usize) -> f64 {
    flop(isa, ITERS_PER_CALL) * threads as f64
}

/// Seconds per call over `calls` calls of [`ITERS_PER_CALL`] iterations, on `threads` cores at
/// once (the slowest core's time: all of them are busy until it ends).
pub fn seconds_per_call(isa: Isa, threads: usize, calls: u64) -> f64 {
    let iters = ITERS_PER_CALL * calls;
    let times: Vec<f64> = std::thread::scope(|s| {
        let workers: Vec<_> = (1..threads)
            .map(|_| s.spawn(move || run(isa, iters)))
            .collect();
        let mut t = vec![run(isa, iters)];
        t.extend(
            workers
                .into_iter()
                .map(|w| w.join().expect("the peak thread")),
        );
        t
    });
    times.into_iter().fold(0.0, f64::max) / calls as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_counts_its_flop_and_runs_where_the_cpu_has_fma() {
        // 12 chains of 8 lanes, a multiply and an add each: 192 FLOP an iteration with AVX2.
        assert_eq!(flop(Isa::Avx2Fma, 10), 1920.0);
        assert_eq!(flop(Isa::Avx512, 1), 512.0);
        if let Some(isa) = Isa::detect() {
            // The chains move from 0.5 towards c / (1 - m) = 1 and stay finite however long.
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            // SAFETY: `detect` found the instructions.
            let sum = unsafe {
                match isa {
                    Isa::Avx512 => fma_avx512(1000, SEED),
                    Isa::Avx2Fma => fma_avx2(1000, SEED),
                }
            };
            #[cfg(target_arch = "x86_64")]
            assert!(sum.is_finite() && sum > 0.0, "{sum}");
        }
    }
}
