//! `vts bench`: the speed figures of issue "Performance", measured in one process so that the
//! update and the sgemm that bounds it see the same machine state.

use std::hint::black_box;
use std::time::Instant;

use baselines::{Algo, Trainer};
use clap::Args;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use sac::{ReplayBuffer, Sac, SacConfig};
use serde::Serialize;
use tch::{Kind, Tensor};
use vts_core::{Action, Transition, VtsEnv};
use vts_env::{EnvConfig, KinematicsEnv};

use crate::Failure;

/// Arguments of `vts bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Seconds to spend on each figure, from 0.1 to 600.
    #[arg(long, default_value_t = 3.0, value_parser = parse_seconds)]
    seconds: f64,
}

/// Parses `--seconds`: a number of seconds in [0.1, 600].
fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if (0.1..=600.0).contains(&x) => Ok(x),
        _ => Err(format!("{s} is not a number of seconds in [0.1, 600]")),
    }
}

/// The figures, under the names `cargo xtask bench --json` promises.
#[derive(Serialize)]
struct Figures {
    update_ms_1t: f64,
    update_ms_2t: f64,
    sgemm_gflops_1t: f64,
    sgemm_gflops_2t: f64,
    limit_fraction_1t: f64,
    limit_fraction_2t: f64,
    update_gflop: f64,
    act_us: f64,
    env_step_us: f64,
    train_steps_per_s: f64,
}

/// Runs `f` repeatedly for about `seconds` after a short warm-up; returns seconds per call (the
/// median of ten slices, which shrugs off a slice disturbed by another process).
fn time(seconds: f64, mut f: impl FnMut()) -> f64 {
    let warm = Instant::now();
    let mut calls = 0u64;
    while warm.elapsed().as_secs_f64() < seconds * 0.2 || calls < 3 {
        f();
        calls += 1;
    }
    let per_slice = ((calls as f64 / (seconds * 0.2)) * seconds / 10.0).max(1.0) as u64;
    let mut slices: Vec<f64> = (0..10)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..per_slice {
                f();
            }
            t.elapsed().as_secs_f64() / per_slice as f64
        })
        .collect();
    slices.sort_by(f64::total_cmp);
    (slices[4] + slices[5]) / 2.0
}

/// The rate of 256x256x256 sgemm on `threads` threads, in GFLOP/s. For two it is the better of
/// MKL splitting each product over two threads and two threads multiplying at once, one libtorch
/// thread each (the way `Sac::update` uses two threads): the most the two cores give.
fn sgemm_gflops(threads: usize, seconds: f64) -> f64 {
    let flop = 2.0 * 256f64.powi(3);
    let rate = move |seconds: f64| {
        let a = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
        let b = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
        let c = Tensor::zeros([256, 256], (Kind::Float, tch::Device::Cpu));
        flop / time(seconds, || {
            let _ = black_box(a.mm_out(&c, &b));
        }) / 1e9
    };
    tch::set_num_threads(threads as i32);
    let split = rate(seconds);
    if threads < 2 {
        return split;
    }
    tch::set_num_threads(1);
    let other = std::thread::spawn(move || {
        tch::set_num_threads(1);
        rate(seconds)
    });
    let here = rate(seconds);
    let together = here + other.join().expect("the sgemm thread finishes");
    split.max(together)
}

fn filled_buffer(obs_dim: usize, act_dim: usize) -> ReplayBuffer {
    let mut buf = ReplayBuffer::new(obs_dim, act_dim, 20_000);
    let mut rng = Pcg64::seed_from_u64(1);
    let mut row = vec![0f32; 2 * obs_dim + act_dim];
    for i in 0..20_000 {
        row.iter_mut()
            .for_each(|x| *x = rng.random_range(-1.0..1.0));
        let (obs, rest) = row.split_at(obs_dim);
        let (action, next) = rest.split_at(act_dim);
        buf.push(&Transition {
            obs,
            action,
            reward: rng.random_range(-1.0..1.0),
            next_obs: next,
            terminated: i % 100 == 0,
            truncated: false,
            discount: 0.99,
        });
    }
    buf
}

/// `vts bench`.
pub fn bench(args: BenchArgs) -> Result<(), Failure> {
    let s = args.seconds;
    let cfg = SacConfig::default();
    let mut buf = filled_buffer(11, 3);
    let mut rng = Pcg64::seed_from_u64(2);
    let flop = sac::update_flops(11, 3, &cfg.hidden, cfg.batch_size);
    let mut update = [0.0; 2];
    let mut sgemm = [0.0; 2];
    for (i, threads) in [1usize, 2].into_iter().enumerate() {
        sgemm[i] = sgemm_gflops(threads, s);
        let cfg = SacConfig {
            threads,
            ..cfg.clone()
        };
        let mut agent = Sac::new(11, 3, &cfg, 0).map_err(Failure::run)?;
        update[i] = 1e3
            * time(s, || {
                let batch = buf.sample(cfg.batch_size, &mut rng, tch::Device::Cpu);
                black_box(agent.update(&batch).expect("finite losses"));
            });
    }
    let mut agent = Sac::new(11, 3, &cfg, 0).map_err(Failure::run)?;
    let obs: Vec<f32> = (0..11).map(|i| i as f32 * 0.1 - 0.5).collect();
    let act_us = 1e6
        * time(s, || {
            black_box(agent.act(&obs, false));
        });

    let mut env = KinematicsEnv::new(EnvConfig::default()).map_err(Failure::run)?;
    let actions: Vec<Action> = (0..4096)
        .map(|_| {
            Action::new(
                rng.random_range(0.01..1.0),
                vec![
                    rng.random_range(-100.0..100.0),
                    rng.random_range(-100.0..100.0),
                ],
            )
        })
        .collect();
    let mut k = 0usize;
    let mut seed = 0u64;
    let env_step_us = 1e6
        * time(s, || {
            let step = env
                .step(&actions[k % actions.len()])
                .expect("finite actions");
            if step.done() {
                seed += 1;
                env.reset(seed);
            }
            k += 1;
        });

    // Training throughput of one MOSEAC run on one thread, past learning_starts: every
    // environment step, its share of the updates, evaluations included.
    let mut run = baselines::paper_config(Algo::Moseac);
    run.train.random_steps = 300;
    run.train.learning_starts = 300;
    run.sac.buffer_capacity = 100_000;
    let mut trainer = Trainer::new(run).map_err(Failure::run)?;
    while trainer.env_steps() < 300 {
        trainer.step()?;
    }
    let tasks = trainer.eval_tasks();
    let n = ((s * 150.0) as u64).max(100) / 50 * 50;
    let t = Instant::now();
    for _ in 0..n {
        let r = trainer.step()?;
        if r.env_steps % trainer.config().train.eval_every == 0 {
            trainer.evaluate(&tasks)?;
        }
    }
    let train_steps_per_s = n as f64 / t.elapsed().as_secs_f64();

    let f = Figures {
        update_ms_1t: update[0],
        update_ms_2t: update[1],
        sgemm_gflops_1t: sgemm[0],
        sgemm_gflops_2t: sgemm[1],
        limit_fraction_1t: (flop / (sgemm[0] * 1e9)) / (update[0] / 1e3),
        limit_fraction_2t: (flop / (sgemm[1] * 1e9)) / (update[1] / 1e3),
        update_gflop: flop / 1e9,
        act_us,
        env_step_us,
        train_steps_per_s,
    };
    if args.json {
        println!("{}", serde_json::to_string(&f).expect("figures serialise"));
    } else {
        println!(
            "one SAC update ({:.3} GFLOP, batch 256, 256x256, obs 11, action 3)",
            f.update_gflop
        );
        for (t, u, g, l) in [
            (1, f.update_ms_1t, f.sgemm_gflops_1t, f.limit_fraction_1t),
            (2, f.update_ms_2t, f.sgemm_gflops_2t, f.limit_fraction_2t),
        ] {
            println!(
                "  {t} thread(s): {u:.2} ms; sgemm {g:.0} GFLOP/s, so the limit is {:.2} ms: {:.0}% of it",
                f.update_gflop / g * 1e3,
                100.0 * l
            );
        }
        println!("action selection (one observation): {:.1} us", f.act_us);
        println!("environment step: {:.3} us", f.env_step_us);
        println!(
            "training throughput, one run, one thread: {:.0} env steps/s",
            f.train_steps_per_s
        );
    }
    Ok(())
}
