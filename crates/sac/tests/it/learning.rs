//! SAC learns a small continuous control task: a 1-D point mass steered to the origin.
//!
//! State x in [-1, 1]; action u in [-1, 1] moves it by 0.2 u; reward -|x'|; 20 steps an episode
//! from a random start. The optimal policy reaches the origin in at most 5 steps, for a return of
//! about -1.2 from x0 = 0.8; doing nothing earns -16. The budget is 3000 environment steps with one
//! gradient step each on a 64x64 network: a few seconds on one core.
//!
//! One seed's run repeats bit for bit on one machine, but another CPU's matrix kernels round
//! differently, which after a few thousand updates is as good as another seed. So the test trains
//! three seeds and asks two of them to learn: what it checks is that SAC learns, not how one
//! seed's trajectory rounds.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use sac::{Entropy, ReplayBuffer, Sac, SacConfig};
use vts_core::Transition;

fn step(x: f32, u: f32) -> f32 {
    (x + 0.2 * u).clamp(-1.0, 1.0)
}

fn greedy_return(agent: &mut Sac, x0: f32) -> f32 {
    let mut x = x0;
    let mut ret = 0.0;
    for _ in 0..20 {
        x = step(x, agent.act(&[x], true)[0]);
        ret -= x.abs();
    }
    ret
}

/// The greedy return from both starts before and after training the learner of `seed`.
fn train(seed: u64) -> (f32, f32) {
    let cfg = SacConfig {
        hidden: vec![64, 64],
        batch_size: 64,
        actor_lr: 1e-3,
        critic_lr: 1e-3,
        gamma: 0.9,
        entropy: Entropy::Auto {
            init: 0.1,
            target: None,
            lr: 1e-3,
        },
        buffer_capacity: 10_000,
        ..SacConfig::default()
    };
    let mut agent = Sac::new(1, 1, &cfg, seed).unwrap();
    let mut buffer = ReplayBuffer::new(1, 1, cfg.buffer_capacity);
    let mut rng = Pcg64::seed_from_u64(seed + 1000);
    let before = greedy_return(&mut agent, 0.8) + greedy_return(&mut agent, -0.8);
    let mut x = 0.0f32;
    for t in 0..3000 {
        if t % 20 == 0 {
            x = rng.random_range(-1.0..1.0);
        }
        let u = if t < 300 {
            [rng.random_range(-1.0..1.0)]
        } else {
            [agent.act(&[x], false)[0]]
        };
        let next = step(x, u[0]);
        buffer.push(&Transition {
            obs: &[x],
            action: &u,
            reward: -next.abs(),
            next_obs: &[next],
            terminated: false,
            truncated: t % 20 == 19,
            discount: cfg.gamma as f32,
        });
        x = next;
        if t >= 300 {
            let batch = buffer.sample(cfg.batch_size, &mut rng, tch::Device::Cpu);
            agent.update(&batch).unwrap();
        }
    }
    let after = greedy_return(&mut agent, 0.8) + greedy_return(&mut agent, -0.8);
    (before, after)
}

#[test]
fn sac_steers_a_point_mass_to_the_origin() {
    let runs: Vec<(u64, (f32, f32))> = [11, 12, 13].map(|seed| (seed, train(seed))).into();
    // Both starts together: optimal about -2.4, standing still -32. Near-optimal: above -4.
    let learned = runs.iter().filter(|(_, (_, after))| *after > -4.0).count();
    assert!(
        learned >= 2,
        "near-optimal (return above -4) in {learned} of 3 seeds; (seed, (before, after)): {runs:?}"
    );
}
