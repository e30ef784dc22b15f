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
    /// The vector instructions of the FMA peak loop (`avx512`, `avx2+fma`), or null.
    fma_isa: Option<&'static str>,
    /// The FMA peak of one core and of two cores at once, in GFLOP/s (null without FMA).
    fma_peak_gflops_1t: Option<f64>,
    fma_peak_gflops_2t: Option<f64>,
    /// The update's FLOP rate as a fraction of the FMA peak of as many cores.
    peak_fraction_1t: Option<f64>,
    peak_fraction_2t: Option<f64>,
    update_gflop: f64,
    /// Which library computes the update's products on this machine (`sac::products_rule`).
    products: &'static str,
    act_us: f64,
    /// The deterministic action through `Sac::act` (the learner's host copy of the actor).
    act_deterministic_us: f64,
    /// The deterministic action through `vts-policy` from the exported file (no libtorch).
    policy_act_us: f64,
    /// `act_deterministic_us / policy_act_us`.
    policy_speedup: f64,
    env_step_us: f64,
    train_steps_per_s: f64,
    train_steps_per_s_2t: f64,
    train_speedup_2t: f64,
}

/// How many calls of `f` take about `seconds` (at least one), from a warm-up of that length.
fn calls_in(seconds: f64, f: &mut impl FnMut()) -> u64 {
    let warm = Instant::now();
    let mut calls = 0u64;
    while warm.elapsed().as_secs_f64() < seconds || calls < 3 {
        f();
        calls += 1;
    }
    ((calls as f64 / warm.elapsed().as_secs_f64()) * seconds).max(1.0) as u64
}

/// Seconds per call of `calls` calls of `f`.
fn slice(calls: u64, f: &mut impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..calls {
        f();
    }
    t.elapsed().as_secs_f64() / calls as f64
}

/// The median of `xs`.
fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    (xs[(n - 1) / 2] + xs[n / 2]) / 2.0
}

/// Runs `f` repeatedly for about `seconds` after a short warm-up; returns seconds per call (the
/// median of ten slices, which shrugs off a slice disturbed by another process).
fn time(seconds: f64, mut f: impl FnMut()) -> f64 {
    let calls = calls_in(seconds * 0.2, &mut f);
    let per_slice = (calls as f64 / 0.2 / 10.0).max(1.0) as u64;
    median((0..10).map(|_| slice(per_slice, &mut f)).collect())
}

/// Rounds of alternating slices in [`against`].
const ROUNDS: usize = 10;

/// Seconds per call of `work` and of each of the `limits` bounding it, timed in alternating
/// slices for about `seconds` in all (a slice of each limit, then one of the work, ten rounds),
/// so that the figures of one round see the same state of a machine shared with others. A limit
/// is given a number of calls to time and returns its seconds per call.
fn against(
    seconds: f64,
    mut work: impl FnMut(),
    limits: &mut [&mut dyn FnMut(u64) -> f64],
) -> Vec<(f64, Vec<f64>)> {
    let share = seconds / (ROUNDS * (limits.len() + 1)) as f64;
    let work_calls = (calls_in(share * 2.0, &mut work) / 2).max(1);
    let limit_calls: Vec<u64> = limits
        .iter_mut()
        .map(|f| ((share / f(3)).max(1.0)) as u64)
        .collect();
    (0..ROUNDS)
        .map(|_| {
            let lim = limits
                .iter_mut()
                .zip(&limit_calls)
                .map(|(f, &n)| f(n))
                .collect();
            (slice(work_calls, &mut work), lim)
        })
        .collect()
}

/// 256x256 operands for the sgemm limit.
struct Product {
    a: Tensor,
    b: Tensor,
    c: Tensor,
}

impl Product {
    fn new() -> Self {
        let t = || Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
        Self {
            a: t(),
            b: t(),
            c: t(),
        }
    }

    /// Seconds per product over `n` products.
    fn time(&self, n: u64) -> f64 {
        slice(n, &mut || {
            let _ = black_box(self.a.mm_out(&self.c, &self.b));
        })
    }
}

/// The floating-point operations of one 256x256x256 product.
const PRODUCT_FLOP: f64 = 2.0 * 256.0 * 256.0 * 256.0;

/// The update against its limits on `threads` threads, medians over the alternating rounds.
struct AgainstLimits {
    /// The update's milliseconds.
    update_ms: f64,
    /// The sgemm limit's GFLOP/s.
    sgemm_gflops: f64,
    /// The update's fraction of the sgemm limit.
    sgemm_fraction: f64,
    /// The FMA peak's instructions, GFLOP/s and the update's fraction of it, where the CPU has
    /// FMA.
    peak: Option<(crate::peak::Isa, f64, f64)>,
}

/// The update on `threads` threads against the sgemm limit and the FMA peak of as many cores:
/// the update's milliseconds and each limit's GFLOP/s (medians over the rounds), and the
/// medians over the rounds of the update's fraction of each limit, each round's update against
/// its own round's limit.
///
/// For two threads the sgemm limit is the better of MKL splitting each product over both cores
/// and two threads multiplying at once with one libtorch thread each (the way `Sac::update` uses
/// two threads): the most the two cores give.
fn update_against_sgemm(
    threads: usize,
    seconds: f64,
    buf: &mut ReplayBuffer,
    rng: &mut Pcg64,
) -> Result<AgainstLimits, Failure> {
    let cfg = SacConfig {
        threads,
        ..SacConfig::default()
    };
    let flop = sac::update_flops(11, 3, &cfg.hidden, cfg.batch_size);
    // Built here, it sets this thread's libtorch threads to its share (one per update thread).
    let mut agent = Sac::new(11, 3, &cfg, 0).map_err(Failure::run)?;
    let work = || {
        let batch = buf.sample(cfg.batch_size, rng, tch::Device::Cpu);
        black_box(agent.update(&batch).expect("finite losses"));
    };
    let here = Product::new();
    let mut one = |n| here.time(n);
    let mut split = |n| {
        tch::set_num_threads(2);
        let t = here.time(n);
        tch::set_num_threads(1);
        t
    };
    let mut other = Some(Product::new());
    // Seconds per product with both threads multiplying: a call is two products.
    let mut together = |n| {
        let p = other.take().expect("the other thread's operands are back");
        let there = std::thread::spawn(move || {
            tch::set_num_threads(1);
            let t = p.time(n);
            (p, t)
        });
        let t = here.time(n);
        let (p, t_there) = there.join().expect("the sgemm thread finishes");
        other = Some(p);
        t.max(t_there) / 2.0
    };
    // The core's FMA peak (issue "Performance"): the loop of `crate::peak` on as many cores as
    // update threads, timed in the same rounds, last among the limits.
    let isa = crate::peak::Isa::detect();
    let mut fma = |n| {
        isa.map_or(f64::NAN, |isa| {
            crate::peak::seconds_per_call(isa, threads, n)
        })
    };
    let rounds = if threads < 2 {
        against(seconds, work, &mut [&mut one, &mut fma])
    } else {
        against(seconds, work, &mut [&mut split, &mut together, &mut fma])
    };
    // Seconds per product at the limit: the faster way, in each round (the sgemm limits are all
    // but the last).
    let sgemm = |lim: &[f64]| {
        lim[..lim.len() - 1]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    };
    let fraction = median(
        rounds
            .iter()
            .map(|(w, lim)| flop / PRODUCT_FLOP * sgemm(lim) / w)
            .collect(),
    );
    let update_ms = 1e3 * median(rounds.iter().map(|r| r.0).collect());
    let gflops = PRODUCT_FLOP / median(rounds.iter().map(|r| sgemm(&r.1)).collect()) / 1e9;
    let peak = isa.map(|isa| {
        let per_call = crate::peak::flop_per_call(isa, threads);
        let last = |lim: &[f64]| lim[lim.len() - 1];
        let peak_gflops = per_call / median(rounds.iter().map(|r| last(&r.1)).collect()) / 1e9;
        // Each round's update against its own round's peak.
        let peak_fraction = median(
            rounds
                .iter()
                .map(|(w, lim)| flop / w / (per_call / last(lim)))
                .collect(),
        );
        (isa, peak_gflops, peak_fraction)
    });
    Ok(AgainstLimits {
        update_ms,
        sgemm_gflops: gflops,
        sgemm_fraction: fraction,
        peak,
    })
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
    let mut fraction = [0.0; 2];
    let mut peak = [None; 2];
    for (i, threads) in [1usize, 2].into_iter().enumerate() {
        // Three times the time of a figure, shared by the update and its limits (two on one
        // thread, three on two: their slices are shorter there).
        let a = update_against_sgemm(threads, 3.0 * s, &mut buf, &mut rng)?;
        (update[i], sgemm[i], fraction[i], peak[i]) =
            (a.update_ms, a.sgemm_gflops, a.sgemm_fraction, a.peak);
    }
    tch::set_num_threads(1);
    let mut agent = Sac::new(11, 3, &cfg, 0).map_err(Failure::run)?;
    let obs: Vec<f32> = (0..11).map(|i| i as f32 * 0.1 - 0.5).collect();
    let act_us = 1e6
        * time(s, || {
            black_box(agent.act(&obs, false));
        });
    // The deterministic action, through the learner and through its exported policy file.
    let trainer = Trainer::new(baselines::paper_config(Algo::Moseac)).map_err(Failure::run)?;
    let file = trainer.export_policy(None).map_err(Failure::run)?;
    let mut policy = vts_policy::Policy::new(file).map_err(Failure::run)?;
    let mut learner = trainer;
    let obs64: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
    let act_deterministic_us = 1e6
        * time(s, || {
            black_box(learner.act_deterministic(&obs64));
        });
    let policy_act_us = 1e6
        * time(s, || {
            black_box(policy.act_normalised(&obs64).expect("a valid observation"));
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

    let train_steps_per_s = train_throughput(1, s)?;
    let train_steps_per_s_2t = train_throughput(2, s)?;

    let f = Figures {
        update_ms_1t: update[0],
        update_ms_2t: update[1],
        sgemm_gflops_1t: sgemm[0],
        sgemm_gflops_2t: sgemm[1],
        limit_fraction_1t: fraction[0],
        limit_fraction_2t: fraction[1],
        fma_isa: peak[0].map(|(isa, _, _)| isa.name()),
        fma_peak_gflops_1t: peak[0].map(|(_, g, _)| g),
        fma_peak_gflops_2t: peak[1].map(|(_, g, _)| g),
        peak_fraction_1t: peak[0].map(|(_, _, f)| f),
        peak_fraction_2t: peak[1].map(|(_, _, f)| f),
        update_gflop: flop / 1e9,
        products: sac::products_rule(),
        act_us,
        act_deterministic_us,
        policy_act_us,
        policy_speedup: act_deterministic_us / policy_act_us,
        env_step_us,
        train_steps_per_s,
        train_steps_per_s_2t,
        train_speedup_2t: train_steps_per_s_2t / train_steps_per_s,
    };
    if args.json {
        println!("{}", serde_json::to_string(&f).expect("figures serialise"));
    } else {
        println!(
            "one SAC update ({:.3} GFLOP, batch 256, 256x256, obs 11, action 3)",
            f.update_gflop
        );
        println!("  products: {}", f.products);
        for (t, u, g, l, p, pf) in [
            (
                1,
                f.update_ms_1t,
                f.sgemm_gflops_1t,
                f.limit_fraction_1t,
                f.fma_peak_gflops_1t,
                f.peak_fraction_1t,
            ),
            (
                2,
                f.update_ms_2t,
                f.sgemm_gflops_2t,
                f.limit_fraction_2t,
                f.fma_peak_gflops_2t,
                f.peak_fraction_2t,
            ),
        ] {
            println!(
                "  {t} thread(s): {u:.2} ms ({:.1} GFLOP/s); sgemm {g:.0} GFLOP/s, a limit of {:.2} ms; {:.0}% of the limit (median of the rounds)",
                f.update_gflop / u * 1e3,
                f.update_gflop / g * 1e3,
                100.0 * l
            );
            match (p, pf, f.fma_isa) {
                (Some(p), Some(pf), Some(isa)) => println!(
                    "    FMA peak ({isa}, {t} core(s)): {p:.0} GFLOP/s; the update at {:.0}% of it (median of the rounds), sgemm at {:.0}%",
                    100.0 * pf,
                    100.0 * g / p
                ),
                _ => println!("    FMA peak: not measured (this CPU has no FMA)"),
            }
        }
        println!("action selection (one observation): {:.1} us", f.act_us);
        println!(
            "deterministic action: {:.1} us through the learner (Sac::act), {:.1} us through vts-policy: {:.2}x",
            f.act_deterministic_us, f.policy_act_us, f.policy_speedup
        );
        println!("environment step: {:.3} us", f.env_step_us);
        println!(
            "training throughput, one MOSEAC run: {:.0} env steps/s on one thread, {:.0} on two: {:.2}x",
            f.train_steps_per_s, f.train_steps_per_s_2t, f.train_speedup_2t
        );
    }
    Ok(())
}

/// Training throughput of one MOSEAC run (`vts train`'s loop, the paper's config) on `threads`
/// update threads, past learning_starts: env steps per second, every environment step with its
/// share of the updates, evaluations included.
fn train_throughput(threads: usize, seconds: f64) -> Result<f64, Failure> {
    let mut run = baselines::paper_config(Algo::Moseac);
    run.train.random_steps = 300;
    run.train.learning_starts = 300;
    run.sac.buffer_capacity = 100_000;
    let mut trainer = Trainer::new(run).map_err(Failure::run)?;
    // As `vts train --threads`.
    trainer.set_threads(threads).map_err(Failure::run)?;
    while trainer.env_steps() < 300 {
        trainer.step()?;
    }
    let tasks = trainer.eval_tasks();
    let n = ((seconds * 150.0) as u64).max(100) / 50 * 50;
    let t = Instant::now();
    for _ in 0..n {
        let r = trainer.step()?;
        if r.env_steps % trainer.config().train.eval_every == 0 {
            trainer.evaluate(&tasks)?;
        }
    }
    Ok(n as f64 / t.elapsed().as_secs_f64())
}
