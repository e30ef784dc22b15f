//! MOSEAC's reward (`moseac-sched`) on the kinematics environment (`vts-env`), joined only by
//! `vts-core`'s types: the paper's Definition 1 at every step, Definition 3 at every episode end.

use moseac_sched::{MoseacConfig, MoseacScheduler};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use vts_core::{Action, EpisodeStats, RewardScheme, VtsEnv};
use vts_env::{EnvConfig, KinematicsEnv, Task};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn each_step_is_definition_1_and_each_episode_feeds_definition_3(
        seed in any::<u64>(),
        actions in prop::collection::vec((0.0f64..1.2, -120.0f64..120.0, -120.0f64..120.0), 1..40),
    ) {
        let cfg = EnvConfig::default();
        let t_min = cfg.t_min;
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset_to(Task::random(&mut Pcg64::seed_from_u64(seed), &cfg));
        let mut sched = MoseacScheduler::new(MoseacConfig::default()).unwrap();
        let (alpha_m, alpha_eps) = (sched.alpha_m(), sched.alpha_eps());
        let mut episode = EpisodeStats {
            shaped_return: 0.0,
            task_return: 0.0,
            steps: 0,
            elapsed: 0.0,
        };
        for (t, fx, fy) in actions {
            let step = env.step(&Action::new(t, vec![fx, fy])).unwrap();
            let r = sched.reward(&step.parts);
            if !step.parts.terminal {
                // Definition 1 with Definition 2's R_tau = t_min / t (the duration the env
                // actually held, which it clamps into [t_min, t_max]).
                let d = step.parts.duration;
                prop_assert!((t_min..=cfg.t_max).contains(&d));
                let want = alpha_m * step.parts.task_reward * (t_min / d) - alpha_eps;
                prop_assert!((r - want).abs() <= 1e-12 * want.abs().max(1.0), "{r} against {want}");
            }
            episode.shaped_return += r;
            episode.task_return += step.parts.task_reward;
            episode.steps += 1;
            episode.elapsed += step.parts.elapsed;
            if step.done() {
                break;
            }
        }
        // Definition 3: the episode's average reward per action joins the scheduler's record.
        sched.on_episode_end(&episode);
        prop_assert_eq!(sched.pending_averages(), &[episode.shaped_return / episode.steps as f64]);
        prop_assert!((episode.elapsed - env.elapsed()).abs() < 1e-9);
    }
}
