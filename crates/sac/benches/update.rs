//! One full SAC update (batch 256, 11 observations, 3 actions, 256x256 networks, both critics,
//! actor, temperature, targets) on 1 and 2 threads, beside a 256x256x256 sgemm that measures
//! what the machine can do. Run with `cargo bench -p sac`; `cargo xtask bench` prints the same
//! figures with their ratio to the sgemm limit.

mod common;

use common::filled_buffer;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use sac::{Sac, SacConfig};
use tch::{Kind, Tensor};

fn update(c: &mut Criterion) {
    sac::tune_allocator();
    let cfg = SacConfig::default();
    let mut buf = filled_buffer();
    let mut rng = Pcg64::seed_from_u64(0);
    for threads in [1, 2] {
        let cfg = SacConfig {
            threads,
            ..cfg.clone()
        };
        let mut agent = Sac::new(11, 3, &cfg, 0).unwrap();
        c.bench_function(&format!("sac update, {threads} thread(s)"), |b| {
            b.iter(|| {
                let batch = buf.sample(cfg.batch_size, &mut rng, tch::Device::Cpu);
                agent.update(&batch).unwrap()
            })
        });
        // MKL's own split over the threads (the update on two threads runs two single-threaded
        // halves instead; `vts bench` measures that limit too).
        tch::set_num_threads(threads as i32);
        let a = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
        c.bench_function(&format!("sgemm 256^3, {threads} thread(s) in MKL"), |b| {
            b.iter(|| a.matmul(&a))
        });
    }
    println!(
        "one update is {:.3} GFLOP: divide by the sgemm rate (2 * 256^3 = 33.6 MFLOP per sgemm) for the machine's limit",
        sac::update_flops(11, 3, &cfg.hidden, cfg.batch_size) / 1e9
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = update
}
criterion_main!(benches);
