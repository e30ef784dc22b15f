//! The SAC update under this machine's products rule (`sac::products_rule`: on AMD with
//! AVX2 and FMA the narrow products go to the `gemm` crate, on Zen 2 every product of a batch
//! with two columns or more) against the same update with every product through MKL
//! (`sac::with_mkl_only`), in one process, round by round.
//!
//! ```sh
//! cargo bench -p sac --bench rule                  # 80 rounds of 10 updates each way
//! ROUNDS=200 PER=10 cargo bench -p sac --bench rule
//! THREADS=2 cargo bench -p sac --bench rule        # the update on two threads
//! ```
//!
//! Two processes compared in turn could not tell a few percent from the machine's noise (the
//! other tenants of a shared VM move an update's time by a fifth within minutes). Here each round
//! times `PER` updates each way, one right after the other, in an order that alternates from
//! round to round, on the same learner and buffer: a round's ratio compares two stretches of
//! the same second. It prints the median and quartiles of the rounds' ratios (MKL's time over
//! the rule's: above 1 the rule is faster) and in how many rounds the rule was faster; on a CPU
//! where the rule sends every product to MKL the ratio is 1 within the noise.
//!
//! It prints figures and asserts nothing.

mod common;

use common::filled_buffer;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use sac::{Sac, SacConfig};
use std::time::Instant;

fn env_or(key: &str, default: usize) -> usize {
    std::env::var(key)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The value at fraction `f` of the sorted `v`.
fn quantile(v: &[f64], f: f64) -> f64 {
    v[((v.len() - 1) as f64 * f).round() as usize]
}

fn main() {
    sac::tune_allocator();
    let (rounds, per) = (env_or("ROUNDS", 80).max(1), env_or("PER", 10).max(1));
    // One thread by default: the setting of runs that must repeat bit for bit. On two, both
    // halves of each update are forced alike (the executor carries `with_mkl_only` over).
    let threads = env_or("THREADS", 1).clamp(1, 2);
    let cfg = SacConfig {
        threads,
        ..SacConfig::default()
    };
    let mut agent = Sac::new(11, 3, &cfg, 0).expect("the default config is valid");
    let mut buf = filled_buffer();
    let mut rng = Pcg64::seed_from_u64(0);
    // Milliseconds per update over `per` updates, under the rule or with MKL for everything.
    let mut time = |mkl_only: bool| {
        let mut run = || {
            let start = Instant::now();
            for _ in 0..per {
                let batch = buf.sample(cfg.batch_size, &mut rng, tch::Device::Cpu);
                agent
                    .update(&batch)
                    .expect("updates on this buffer stay finite");
            }
            start.elapsed().as_secs_f64() * 1e3 / per as f64
        };
        if mkl_only {
            sac::with_mkl_only(run)
        } else {
            run()
        }
    };
    // Warm both paths (the gemm crate's first call sets up its buffers).
    time(true);
    time(false);
    let (mut mkl, mut rule, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..rounds {
        let (m, g) = if r % 2 == 0 {
            let m = time(true);
            (m, time(false))
        } else {
            let g = time(false);
            (time(true), g)
        };
        mkl.push(m);
        rule.push(g);
        ratio.push(m / g);
    }
    let faster = ratio.iter().filter(|&&x| x > 1.0).count();
    for v in [&mut mkl, &mut rule, &mut ratio] {
        v.sort_by(f64::total_cmp);
    }
    println!("products rule: {}", sac::products_rule());
    println!(
        "one update on {threads} thread(s): MKL for every product {:.3} ms, the rule {:.3} ms \
         (medians of {rounds} rounds of {per} updates)",
        quantile(&mkl, 0.5),
        quantile(&rule, 0.5)
    );
    println!(
        "MKL's time over the rule's, per round: median {:.3}, quartiles [{:.3}, {:.3}], range \
         [{:.3}, {:.3}]; the rule faster in {faster} of {rounds} rounds",
        quantile(&ratio, 0.5),
        quantile(&ratio, 0.25),
        quantile(&ratio, 0.75),
        ratio[0],
        ratio[rounds - 1]
    );
}
