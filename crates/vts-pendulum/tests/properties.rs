//! Invariants of the pendulum over random states, torques and durations.

use proptest::prelude::*;
use vts_core::{Action, StepError, VtsEnv};
use vts_pendulum::{PendulumConfig, PendulumEnv, TaskReward};

fn env(reward: TaskReward) -> PendulumEnv {
    PendulumEnv::new(PendulumConfig {
        reward,
        ..PendulumConfig::default()
    })
    .unwrap()
}

fn any_reward() -> impl Strategy<Value = TaskReward> {
    prop_oneof![Just(TaskReward::Gymnasium), Just(TaskReward::Shifted)]
}

/// A start state anywhere Gymnasium's can be after a step: any angle, |thetadot| <= 8.
fn state() -> impl Strategy<Value = (f64, f64)> {
    (-20.0..20.0_f64, -8.0..=8.0_f64)
}

/// Actions with torques beyond the bounds and durations beyond the range, to be clamped.
fn actions(len: usize) -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((0.0..0.8_f64, -5.0..5.0_f64), 1..len)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn observations_stay_in_gymnasiums_bounds(
        (theta, thetadot) in state(), acts in actions(60), reward in any_reward()
    ) {
        let mut env = env(reward);
        env.reset_to(theta, thetadot).unwrap();
        for (d, u) in acts {
            if env.is_done() {
                break;
            }
            let obs = env.step(&Action::new(d, vec![u])).unwrap().obs;
            prop_assert_eq!(obs.len(), env.obs_dim());
            prop_assert!(obs[2].abs() <= 8.0, "{:?}", obs);
            let norm = obs[0] * obs[0] + obs[1] * obs[1];
            // Each entry is a float32 rounding of cos and sin.
            prop_assert!((norm - 1.0).abs() < 1e-6, "{:?}", obs);
            prop_assert!(env.state().thetadot.abs() <= 8.0);
        }
    }

    #[test]
    fn each_base_steps_reward_lies_between_minus_the_max_cost_and_0(
        (theta, thetadot) in state(), acts in actions(60), reward in any_reward()
    ) {
        let mut env = env(reward);
        let max_cost = env.config().max_cost();
        env.reset_to(theta, thetadot).unwrap();
        for (d, u) in acts {
            if env.is_done() {
                break;
            }
            let held = env.hold(&Action::new(d, vec![u])).unwrap();
            let k = f64::from(held.base_steps);
            prop_assert!(held.gymnasium_reward <= 0.0);
            prop_assert!(held.gymnasium_reward >= -max_cost * k, "{}", held.gymnasium_reward);
            let r = held.step.parts.task_reward;
            match reward {
                TaskReward::Gymnasium => prop_assert_eq!(r, held.gymnasium_reward),
                TaskReward::Shifted => {
                    prop_assert!(r >= 0.0 && r <= max_cost * k, "{}", r);
                }
            }
        }
    }

    #[test]
    fn a_held_step_equals_its_base_steps_one_by_one(
        (theta, thetadot) in state(), k in 1_u32..=10, u in -3.0..3.0_f64,
        lead in 0_u32..200, reward in any_reward()
    ) {
        // `lead` base steps first, so that some holds cross the time limit.
        let (mut held_env, mut single) = (env(reward), env(reward));
        for e in [&mut held_env, &mut single] {
            e.reset_to(theta, thetadot).unwrap();
            for _ in 0..lead {
                e.step(&Action::new(0.05, vec![0.3])).unwrap();
            }
        }
        let held = held_env.hold(&Action::new(f64::from(k) * 0.05, vec![u])).unwrap();
        let (mut gym, mut task, mut ran, mut last) = (0.0, 0.0, 0, None);
        while ran < k && !single.is_done() {
            let one = single.hold(&Action::new(0.05, vec![u])).unwrap();
            prop_assert_eq!(one.base_steps, 1);
            gym += one.gymnasium_reward;
            task += one.step.parts.task_reward;
            ran += 1;
            last = Some(one.step);
        }
        let last = last.unwrap();
        prop_assert_eq!(held.base_steps, ran);
        prop_assert_eq!(held.base_steps, k.min(200 - lead));
        prop_assert_eq!(held_env.state(), single.state());
        prop_assert_eq!(&held.step.obs, &last.obs);
        prop_assert_eq!(held.gymnasium_reward, gym);
        prop_assert_eq!(held.step.parts.task_reward, task);
        prop_assert_eq!(held.step.truncated, last.truncated);
        prop_assert_eq!(held.step.parts.elapsed, f64::from(ran) * 0.05);
        prop_assert_eq!(held_env.gymnasium_return(), single.gymnasium_return());
    }

    #[test]
    fn every_episode_truncates_at_exactly_200_base_steps(
        seed in any::<u64>(), acts in prop::collection::vec((0.0..0.8_f64, -3.0..3.0_f64), 1..50)
    ) {
        let mut env = env(TaskReward::Shifted);
        env.reset(seed);
        let (mut base, mut decisions) = (0, 0);
        let mut i = 0;
        loop {
            let (d, u) = acts[i % acts.len()];
            i += 1;
            let held = env.hold(&Action::new(d, vec![u])).unwrap();
            base += held.base_steps;
            decisions += 1;
            prop_assert!(!held.step.terminated);
            prop_assert_eq!(held.step.truncated, base == 200);
            if held.step.truncated {
                break;
            }
            prop_assert!(base < 200);
        }
        prop_assert_eq!(env.base_steps(), 200);
        prop_assert_eq!(env.steps(), decisions);
        prop_assert!((env.elapsed() - 10.0).abs() < 1e-12);
        prop_assert_eq!(env.step(&Action::new(0.05, vec![0.0])), Err(StepError::EpisodeOver));
    }

    #[test]
    fn a_non_finite_action_is_refused_with_the_state_unchanged(
        (theta, thetadot) in state(), lead in 0_u32..20, bad in 0_usize..4, d in 0.05..0.5_f64
    ) {
        let mut env = env(TaskReward::Shifted);
        env.reset_to(theta, thetadot).unwrap();
        for _ in 0..lead {
            env.step(&Action::new(0.1, vec![1.0])).unwrap();
        }
        let before = env.clone();
        let action = match bad {
            0 => Action::new(d, vec![f64::NAN]),
            1 => Action::new(f64::NAN, vec![1.0]),
            2 => Action::new(d, vec![f64::INFINITY]),
            _ => Action::new(f64::NEG_INFINITY, vec![0.0]),
        };
        let is_non_finite = matches!(env.step(&action), Err(StepError::NonFinite { .. }));
        prop_assert!(is_non_finite);
        prop_assert_eq!(&env, &before);
    }

    #[test]
    fn gymnasiums_return_sums_its_rewards_and_the_shift_adds_a_constant(
        seed in any::<u64>(), acts in actions(40)
    ) {
        let (mut gym, mut shifted) = (env(TaskReward::Gymnasium), env(TaskReward::Shifted));
        gym.reset(seed);
        shifted.reset(seed);
        let (mut gym_sum, mut shifted_sum) = (0.0, 0.0);
        let mut i = 0;
        while !gym.is_done() {
            let (d, u) = acts[i % acts.len()];
            i += 1;
            let a = Action::new(d, vec![u]);
            gym_sum += gym.step(&a).unwrap().parts.task_reward;
            shifted_sum += shifted.step(&a).unwrap().parts.task_reward;
        }
        prop_assert!((gym.gymnasium_return() - gym_sum).abs() < 1e-9);
        prop_assert_eq!(gym.gymnasium_return(), shifted.gymnasium_return());
        // An episode is always 200 base steps: the shift adds 200 max_cost to every return.
        let shift = 200.0 * gym.config().max_cost();
        prop_assert!((shifted_sum - (gym_sum + shift)).abs() < 1e-9);
    }
}
