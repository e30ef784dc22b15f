//! How long one `KinematicsEnv::step` takes, with random actions (pre-generated, so the bench
//! measures the environment and not the generator), resetting whenever an episode ends.
//!
//! Run with `cargo bench -p vts-env --bench step`; the figure to read is the time per step.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use vts_core::{Action, VtsEnv};
use vts_env::{Collision, EnvConfig, KinematicsEnv};

/// How many pre-generated actions the bench cycles through.
const ACTIONS: usize = 4096;

fn actions(seed: u64) -> Vec<Action> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..ACTIONS)
        .map(|_| {
            // The policy's range: durations over [t_min, t_max], forces over [-100, 100] N.
            let t = rng.random_range(0.01..=1.0);
            Action::new(
                t,
                vec![
                    rng.random_range(-100.0..=100.0),
                    rng.random_range(-100.0..=100.0),
                ],
            )
        })
        .collect()
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.throughput(Throughput::Elements(1));
    for collision in [Collision::Swept, Collision::Endpoint] {
        let cfg = EnvConfig {
            collision,
            ..EnvConfig::default()
        };
        let mut env = KinematicsEnv::new(cfg).unwrap();
        let actions = actions(1);
        let mut i = 0usize;
        let mut episode = 0u64;
        group.bench_function(collision.as_str(), |b| {
            b.iter(|| {
                let step = env.step(black_box(&actions[i % ACTIONS])).unwrap();
                i += 1;
                if step.done() {
                    episode += 1;
                    env.reset(episode);
                }
                black_box(step)
            })
        });
    }
    // A reset (draw a task from a seed), for scale: one happens per episode.
    let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
    let mut k = 0u64;
    group.bench_function("reset", |b| {
        b.iter(|| {
            k += 1;
            black_box(env.reset(k))
        })
    });
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
