//! Each algorithm's decision does what its paper says, checked against hand computations.

use baselines::{ActionConfig, SeacConfig, base_steps, execute, rbf_profile};
use sac::FirstSquash;
use vts_core::{Action, RewardScheme, VtsEnv};
use vts_env::{EnvConfig, KinematicsEnv, Task};

const TASK: Task = Task {
    agent: [-0.5, 0.0],
    goal: [0.8, 0.8],
    obstacle: [-0.8, -0.8],
};

/// The task reward alone.
struct TaskReward;
impl RewardScheme for TaskReward {
    fn reward(&self, p: &vts_core::RewardParts) -> f64 {
        p.task_reward
    }
}

fn env() -> KinematicsEnv {
    let cfg = EnvConfig {
        max_steps: 10_000,
        ..EnvConfig::default()
    };
    let mut env = KinematicsEnv::new(cfg).unwrap();
    env.reset_to(TASK);
    env
}

/// The normalised action whose duration maps to `d` seconds on [0.01, 1].
fn unit_duration(d: f64) -> f32 {
    (2.0 * (d - 0.01) / 0.99 - 1.0) as f32
}

#[test]
fn a_ctco_option_runs_k_base_steps_with_the_basis_forces_and_discounts() {
    let (gamma, dt) = (0.99, 0.01);
    // D = 0.03 s: k = 3 base steps at phases 0, 1/3, 2/3.
    let u = [unit_duration(0.03), 1.0, 0.0, -0.5, 0.0, 0.0, 1.0];
    let mut by_option = env();
    let out = execute(
        &mut by_option,
        &ActionConfig::Ctco {
            n_basis: 3,
            dt,
            option_reward: baselines::OptionReward::Sum,
            option_penalty: 0.0,
        },
        FirstSquash::Tanh,
        &u,
        &TaskReward,
        gamma,
    )
    .unwrap();
    assert_eq!(out.base_steps, 3);
    assert_eq!(base_steps(0.03, 0.01), 3);
    assert_eq!(base_steps(0.005, 0.01), 1);
    assert!((out.discount - gamma.powi(3)).abs() < 1e-15);

    // The same forces by hand: centres -1/6, 1/2, 7/6, variance 0.5 (4/9)^2, normalised.
    let var = 0.5 * (4.0f64 / 9.0).powi(2);
    let centres = [-1.0 / 6.0, 0.5, 7.0 / 6.0];
    let force = |w: [f64; 3], tau: f64| {
        let phi: Vec<f64> = centres
            .iter()
            .map(|c| (-(tau - c).powi(2) / (2.0 * var)).exp())
            .collect();
        100.0 * w.iter().zip(&phi).map(|(w, p)| w * p).sum::<f64>() / phi.iter().sum::<f64>()
    };
    let mut by_hand = env();
    let mut reward = 0.0;
    for i in 0..3 {
        // Phase i * dt / D, D as decoded from the f32 action (a hair off 0.03 s).
        let tau = i as f64 * dt / out.duration;
        let (fx, fy) = (force([1.0, 0.0, -0.5], tau), force([0.0, 0.0, 1.0], tau));
        assert!((100.0 * rbf_profile(&[1.0, 0.0, -0.5], tau) - fx).abs() < 1e-9);
        let s = by_hand.step(&Action::new(dt, vec![fx, fy])).unwrap();
        reward += gamma.powi(i) * s.parts.task_reward;
    }
    assert!(
        (out.reward - reward).abs() < 1e-12,
        "{} vs {reward}",
        out.reward
    );
    // The same physics up to the last bits of the force's summation order.
    for (a, b) in [
        (by_option.position(), by_hand.position()),
        (by_option.velocity(), by_hand.velocity()),
    ] {
        assert!(
            (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12,
            "{a:?} vs {b:?}"
        );
    }
    assert!((out.duration - 0.03).abs() < 1e-7);
    assert!((out.elapsed - 0.03).abs() < 1e-12);
}

#[test]
fn seac_reward_is_linear_in_task_reward_energy_and_time() {
    let seac = SeacConfig {
        w_task: 2.0,
        w_energy: 0.3,
        w_time: 0.7,
    };
    for d in [0.01, 0.2, 0.77, 1.0] {
        let mut e = env();
        let u = [unit_duration(d), 0.8, 0.6];
        let out = execute(
            &mut e,
            &ActionConfig::Variable {},
            FirstSquash::Tanh,
            &u,
            &seac,
            0.99,
        )
        .unwrap();
        assert!((out.duration - d).abs() < 1e-6);
        let want = 2.0 * out.task_reward - 0.3 - 0.7 * out.duration;
        assert!(
            (out.reward - want).abs() < 1e-12,
            "{} vs {want}",
            out.reward
        );
        assert_eq!(out.discount, 0.99);
    }
}

/// One CTCO option of three basis functions per axis, base steps of 0.01 s and gamma 0.99, from
/// the start of a fresh environment, under the task reward.
fn ctco_option(
    u: &[f32],
    option_reward: baselines::OptionReward,
    option_penalty: f64,
) -> baselines::Outcome {
    execute(
        &mut env(),
        &ActionConfig::Ctco {
            n_basis: 3,
            dt: 0.01,
            option_reward,
            option_penalty,
        },
        FirstSquash::Tanh,
        u,
        &TaskReward,
        0.99,
    )
    .unwrap()
}

#[test]
fn a_ctco_integral_weights_each_base_step_by_dt() {
    let u = [unit_duration(0.05), 0.9, -0.2, 0.4, 0.3, 0.7, -1.0];
    let (sum, integral) = (
        ctco_option(&u, baselines::OptionReward::Sum, 0.0),
        ctco_option(&u, baselines::OptionReward::Integral, 0.0),
    );
    assert_eq!(sum.base_steps, 5);
    assert!(sum.reward.abs() > 1e-3, "a reward to scale: {}", sum.reward);
    assert!((integral.reward - 0.01 * sum.reward).abs() < 1e-15);
    assert_eq!(integral.task_reward, sum.task_reward);
}

#[test]
fn a_ctco_option_penalty_is_paid_once_per_option_and_nothing_else_changes() {
    // Five base steps; the penalty comes off the option's reward once, not per step, and leaves
    // the task reward, the discount and the time as they were.
    let u = [unit_duration(0.05), 0.9, -0.2, 0.4, 0.3, 0.7, -1.0];
    let sum = baselines::OptionReward::Sum;
    let (free, priced) = (ctco_option(&u, sum, 0.0), ctco_option(&u, sum, 0.02));
    assert_eq!(free.base_steps, 5);
    assert_eq!(priced.reward, free.reward - 0.02);
    assert_eq!(
        (
            priced.task_reward,
            priced.discount,
            priced.elapsed,
            priced.base_steps
        ),
        (
            free.task_reward,
            free.discount,
            free.elapsed,
            free.base_steps
        )
    );
}

proptest::proptest! {
    /// The task reward R_t an algorithm's decision reports does not depend on the reward scheme
    /// that shapes it: the same actions from the same task give the same R_t, bit for bit, under
    /// MOSEAC (either preset's form), SEAC and the task reward alone.
    #[test]
    fn the_task_reward_is_the_same_under_every_reward_scheme(
        agent in (-0.9..0.9f64, -0.9..0.9f64),
        actions in proptest::collection::vec(
            (-1.0..=1.0f32, -1.0..=1.0f32, -1.0..=1.0f32), 1..60),
    ) {
        use moseac_sched::{MoseacConfig, MoseacScheduler, RewardForm};
        let task = Task { agent: [agent.0, agent.1], ..TASK };
        let paper = MoseacScheduler::new(MoseacConfig::default()).unwrap();
        let code = MoseacScheduler::new(MoseacConfig {
            psi: 0.1,
            form: RewardForm::GainOnPenalty,
            ..MoseacConfig::default()
        })
        .unwrap();
        let schemes: [&dyn RewardScheme; 4] = [&TaskReward, &paper, &code, &SeacConfig::default()];
        let mut envs: Vec<KinematicsEnv> = schemes.iter().map(|_| {
            let mut e = env();
            e.reset_to(task);
            e
        }).collect();
        let origin = ((task.agent[0] - task.goal[0]).powi(2) + (task.agent[1] - task.goal[1]).powi(2)).sqrt();
        for (d, fx, fy) in actions {
            let outs: Vec<_> = envs.iter_mut().zip(schemes).map(|(e, r)| {
                execute(e, &ActionConfig::Variable {}, FirstSquash::Tanh, &[d, fx, fy], r, 0.99).unwrap()
            }).collect();
            for o in &outs[1..] {
                proptest::prop_assert_eq!(o.task_reward.to_bits(), outs[0].task_reward.to_bits());
            }
            if !outs[0].terminated {
                let [x, y] = envs[0].position();
                let goal = (x - task.goal[0]).hypot(y - task.goal[1]);
                proptest::prop_assert!((outs[0].task_reward - (origin - goal)).abs() < 1e-12);
            }
            if outs[0].terminated || outs[0].truncated {
                break;
            }
        }
    }
}

#[test]
fn a_relu6_head_maps_its_duration_as_the_published_adapter() {
    // Adapter.py, Action_t_relu6_adapter: (a / 6) (t_max - t_min) + t_min, with t_min 0.01 and
    // t_max 1.0; at or below 0, exactly t_min (R_tau = 1).
    for (a, want) in [
        (-3.0f32, 0.01),
        (0.0, 0.01),
        (3.0, 0.505),
        (6.0, 1.0),
        (9.0, 1.0),
    ] {
        let out = execute(
            &mut env(),
            &ActionConfig::Variable {},
            FirstSquash::Relu6,
            &[a, 0.5, -0.5],
            &TaskReward,
            0.99,
        )
        .unwrap();
        assert!((out.duration - want).abs() < 1e-12, "{a}: {}", out.duration);
        assert_eq!(out.force, Some([50.0, -50.0]));
    }
}

#[test]
fn relu6_needs_a_variable_action() {
    for algo in [baselines::Algo::Sac20Hz, baselines::Algo::Ctco] {
        let mut cfg = baselines::paper_config(algo);
        cfg.sac.first_squash = FirstSquash::Relu6;
        let err = cfg.validate().unwrap_err().to_string();
        assert!(
            err.contains("sac.first_squash") && err.contains("variable"),
            "{err}"
        );
    }
    let mut cfg = baselines::paper_config(baselines::Algo::Seac);
    cfg.sac.first_squash = FirstSquash::Relu6;
    cfg.validate().unwrap();
}
