//! The training loop on Gymnasium's Pendulum-v1 (`[env] kind = "pendulum"`): the shipped
//! configurations, the errors of a wrong kind or key, training, evaluation and a resume.

use baselines::{Algo, PendulumSection, RunConfig, Trainer};

type PendulumRun = RunConfig<PendulumSection>;

fn shipped(algo: &str) -> String {
    let path = format!(
        "{}/../../configs/pendulum/{algo}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The shipped MOSEAC configuration, cut to `steps` decisions with evaluations of 2 episodes.
fn tiny(steps: u64) -> PendulumRun {
    let mut cfg = PendulumRun::parse(&shipped("moseac")).unwrap();
    cfg.total_steps = steps;
    cfg.train.eval_episodes = 2;
    cfg
}

#[test]
fn the_shipped_pendulum_configs_read_back_and_are_no_kinematics_run() {
    for (name, algo) in [
        ("moseac", Algo::Moseac),
        ("seac", Algo::Seac),
        ("sac-20hz", Algo::Sac20Hz),
    ] {
        let text = shipped(name);
        let cfg = PendulumRun::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(cfg.algo, algo);
        assert_eq!(cfg.env.0, vts_pendulum::PendulumConfig::default(), "{name}");
        assert_eq!(PendulumRun::parse(&cfg.to_toml()).unwrap(), cfg, "{name}");
        assert!(cfg.to_toml().contains("kind = \"pendulum\""), "{name}");
        let err = RunConfig::from_toml(&text).unwrap_err().to_string();
        assert!(err.contains("kind"), "{name}: {err}");
    }
    // One torque: MOSEAC and SEAC act with [duration, torque], SAC with the torque alone.
    assert_eq!(tiny(1).action_dim(), 2);
    let sac = PendulumRun::parse(&shipped("sac-20hz")).unwrap();
    assert_eq!(sac.action_dim(), 1);
}

#[test]
fn a_wrong_kind_or_a_key_the_pendulum_lacks_is_named() {
    let text = shipped("moseac");
    let other = text.replace("kind = \"pendulum\"", "kind = \"cartpole\"");
    let err = PendulumRun::parse(&other).unwrap_err().to_string();
    assert!(err.starts_with("env") && err.contains("cartpole"), "{err}");
    let extra = text.replace("g = 10.0", "surface = \"ice\"\ng = 10.0");
    let err = PendulumRun::parse(&extra).unwrap_err().to_string();
    assert!(err.starts_with("env") && err.contains("surface"), "{err}");
    let bad = text.replace("max_torque = 2.0", "max_torque = -1.0");
    let err = PendulumRun::parse(&bad).unwrap_err().to_string();
    assert!(err.starts_with("env.max_torque"), "{err}");
    // MOSEAC's R_tau = t_min / t needs the environment's shortest duration: the reward takes
    // it from the environment, and refuses another given beside it.
    assert_eq!(
        PendulumRun::parse(&text).unwrap().reward,
        PendulumRun::parse(&text.replace("kind = \"moseac\"", "kind = \"moseac\"\nt_min = 0.05"))
            .unwrap()
            .reward
    );
    let err =
        PendulumRun::parse(&text.replace("kind = \"moseac\"", "kind = \"moseac\"\nt_min = 0.1"))
            .unwrap_err()
            .to_string();
    assert!(err.starts_with("reward.t_min"), "{err}");
}

#[test]
fn moseac_trains_evaluates_and_resumes_bit_for_bit_on_the_pendulum() {
    let run = |trainer: &mut Trainer<PendulumSection>, to: u64| {
        while trainer.env_steps() < to {
            trainer.step().unwrap();
        }
    };
    let mut whole = Trainer::new(tiny(260)).unwrap();
    run(&mut whole, 130);
    let dir = std::env::temp_dir().join(format!("pendulum-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.ckpt");
    whole.save(&path).unwrap();
    run(&mut whole, 260);
    let mut resumed = Trainer::<PendulumSection>::resume(&path).unwrap();
    assert_eq!(resumed.env_steps(), 130);
    run(&mut resumed, 260);
    std::fs::remove_dir_all(&dir).unwrap();
    // An update at every step from step 100 on.
    assert_eq!(whole.agent().updates(), 161);
    assert_eq!(resumed.agent().updates(), 161);
    assert_eq!(resumed.last_update(), whole.last_update());
    assert_eq!(resumed.reward().alphas(), whole.reward().alphas());

    let tasks = whole.eval_tasks();
    assert_eq!(tasks, resumed.eval_tasks());
    let results = whole.evaluate(&tasks).unwrap();
    assert_eq!(resumed.evaluate(&tasks).unwrap(), results);
    for r in &results {
        // No goal and no hazard: return, decisions and time only.
        assert!(!r.success && !r.crash);
        assert!((1..=200).contains(&r.energy), "{r:?}");
        assert!(r.time_s > 0.0 && r.time_s <= 10.0 + 1e-9, "{r:?}");
        assert!(r.task_return.is_finite() && r.task_return <= 0.0, "{r:?}");
        // The path is the tip of the rod, 1 m from the pivot.
        assert!(
            r.path
                .iter()
                .all(|&(x, y, _)| (x.hypot(y) - 1.0).abs() < 1e-9)
        );
    }
}

#[test]
fn a_kinematics_config_may_say_its_kind() {
    let text = baselines::paper_toml(Algo::Moseac);
    let said = text.replacen("[env]\n", "[env]\nkind = \"kinematics\"\n", 1);
    assert_ne!(said, text);
    assert_eq!(
        RunConfig::from_toml(&said).unwrap(),
        RunConfig::from_toml(text).unwrap()
    );
    let err = RunConfig::from_toml(&text.replacen("[env]\n", "[env]\nkind = \"cart\"\n", 1))
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("env.kind: \"cart\" is no environment"),
        "{err}"
    );
}
