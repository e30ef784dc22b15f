//! SAC at 20 Hz learns to reach a goal on an explicit task set, within a test's budget.
//!
//! Two tasks from the origin, goals 0.2 m away along +x and +y, the obstacle out of the way.
//! Budget: 8000 environment steps (7000 gradient steps) on 64x64 networks, learning rates 3e-4,
//! a fixed temperature of 0.002, the task reward scaled by 0.01 (so the +500 of the goal is a 5
//! the critic can fit), seed 1: about 20 s on one core. Before training the policy stays put (on
//! ice a small force does not overcome static friction) and reaches no goal.
//!
//! When R_t was still the progress over the last step, this budget reached one of the two goals
//! (success rate 0.5) in under ten 20 Hz actions, and over seeds 1 to 4 three reached one goal
//! and none both. With R_t the progress since the episode's start the test passes with the same
//! thresholds. One seed's run repeats bit for bit on one machine, but another CPU's matrix
//! kernels round differently, which over 7000 updates is as good as another seed: so the test
//! trains seeds 1 to 3 and asks that one of them reach a goal straight (in at most 15 actions).
//! It fails if learning breaks, not if one seed's trajectory rounds otherwise.

use baselines::{Algo, RewardConfig, SeacConfig, Trainer};
use vts_env::Task;
use vts_run::EvalAverages;

/// The explicit tasks, and the evaluation on them before and after training the seed's run.
fn train(seed: u64) -> (EvalAverages, Vec<baselines::EpisodeResult>) {
    let tasks = vec![
        Task {
            agent: [0.0, 0.0],
            goal: [0.2, 0.0],
            obstacle: [-0.8, -0.8],
        },
        Task {
            agent: [0.0, 0.0],
            goal: [0.0, 0.2],
            obstacle: [-0.8, -0.8],
        },
    ];
    let mut cfg = baselines::paper_config(Algo::Sac20Hz);
    cfg.total_steps = 8000;
    cfg.seed = seed;
    cfg.sac.hidden = vec![64, 64];
    cfg.sac.batch_size = 128;
    cfg.sac.actor_lr = 3e-4;
    cfg.sac.critic_lr = 3e-4;
    cfg.sac.buffer_capacity = 20_000;
    // Progress rewards here are centimetres per step: the paper's initial temperature of 0.12
    // would drown them in the entropy bonus on a budget this small, and a learned one climbs
    // as the bang-bang policy turns deterministic: keep it fixed and small.
    cfg.sac.entropy = sac::Entropy::Fixed { alpha: 0.002 };
    // The task reward times 0.01 (SEAC's linear reward without its penalties).
    cfg.reward = RewardConfig::Seac(SeacConfig {
        w_task: 0.01,
        w_energy: 0.0,
        w_time: 0.0,
    });
    cfg.train.random_steps = 1000;
    cfg.train.learning_starts = 1000;
    cfg.train.tasks = tasks.clone();
    let mut trainer = Trainer::new(cfg).unwrap();
    let before = trainer.evaluate(&tasks).unwrap();
    while !trainer.finished() {
        trainer.step().unwrap();
    }
    let after = trainer.evaluate(&tasks).unwrap();
    (baselines::averages(&before), after)
}

#[test]
fn sac_20hz_learns_to_reach_a_goal() {
    let mut seen = Vec::new();
    let mut straight = 0;
    for seed in 1..=3 {
        let (before, after) = train(seed);
        assert_eq!(
            before.success_rate, 0.0,
            "seed {seed} reached a goal untrained"
        );
        // Straight at the goal takes about eight actions of 0.05 s; wandering takes hundreds.
        let reached: Vec<u64> = after
            .iter()
            .filter(|r| r.success)
            .map(|r| r.energy)
            .collect();
        straight += usize::from(reached.iter().any(|&e| e <= 15));
        seen.push((seed, reached));
    }
    assert!(
        straight >= 1,
        "no seed reached a goal in at most 15 actions; (seed, actions of each goal reached): \
         {seen:?}"
    );
}
