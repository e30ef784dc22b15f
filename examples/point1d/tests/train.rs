//! MOSEAC trains on an environment defined outside the library's crates.

use vts_core::{Action, TaskEnv, VtsEnv};

#[test]
fn moseac_trains_on_the_point_through_the_public_api() {
    let s = point1d::train(300, 3).unwrap();
    // 100 random decisions, then a block of 50 gradient steps every 50 decisions from step 100
    // on: at 100, 150, 200, 250 and 300, five blocks.
    assert_eq!((s.env_steps, s.updates), (300, 250), "{s:?}");
    assert!(s.episodes >= 1, "{s:?}");
    for x in [
        s.alpha_m,
        s.avg_energy,
        s.avg_time_s,
        s.avg_return,
        s.success_rate,
    ] {
        assert!(x.is_finite(), "{s:?}");
    }
    assert!(s.avg_energy >= 1.0 && s.avg_energy <= 100.0, "{s:?}");
    // The same seed trains the same numbers.
    assert_eq!(point1d::train(300, 3).unwrap(), s);
}

#[test]
fn the_point_reaches_its_goal_and_evaluation_sets_repeat() {
    let mut env = point1d::Point1d::new(point1d::Point1dConfig::default());
    let tasks = env.evaluation_tasks(9, 4);
    assert_eq!(tasks, env.evaluation_tasks(9, 4));
    assert_eq!(tasks[..2], env.evaluation_tasks(9, 2)[..]);
    env.reset_to_task(&point1d::Start { x: -0.5, goal: 0.5 });
    let step = env.step(&Action::new(0.5, vec![1.0])).unwrap();
    assert!(!step.done() && (env.position() - 0.0).abs() < 1e-12);
    let step = env.step(&Action::new(0.6, vec![3.0])).unwrap();
    assert!(step.terminated && step.event.is_success());
    assert_eq!(env.position(), 0.5);
}

#[test]
fn a_task_outside_the_line_is_refused_by_its_key() {
    let mut cfg = baselines::paper_config(baselines::Algo::Moseac)
        .with_env(point1d::Point1dConfig::default())
        .unwrap();
    cfg.train.tasks = vec![
        point1d::Start { x: 0.0, goal: 0.5 },
        point1d::Start { x: 2.0, goal: 0.0 },
    ];
    let err = cfg.validate().unwrap_err().to_string();
    assert!(
        err.starts_with("train.tasks[1]: both points must be in [-1, 1] m"),
        "{err}"
    );
    let env = point1d::Point1dConfig {
        t_min: 0.02,
        ..Default::default()
    };
    // MOSEAC's R_tau = t_min / t needs the environment's shortest duration, which it takes.
    let moved = baselines::paper_config(baselines::Algo::Moseac)
        .with_env(env)
        .unwrap();
    assert!(
        matches!(moved.reward, baselines::RewardConfig::Moseac(m) if m.t_min == 0.02),
        "{:?}",
        moved.reward
    );
}
