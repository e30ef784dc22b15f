//! The two presets: `paper` is `configs/<algo>.toml` as it is, and `published` changes exactly the
//! switches docs/algorithms.md lists, each to the published code's value.

use baselines::{
    ActionConfig, Algo, OptionReward, Preset, PresetConfig, RewardConfig, RunConfig, Truncation,
    Warmup,
};
use moseac_sched::{EpisodeAverage, MoseacConfig, RewardForm, SlopeOver};
use vts_env::Collision;

/// The published code's MOSEAC reward switches (main.py, envs/dynamic_world.py).
fn published_moseac(paper: MoseacConfig) -> MoseacConfig {
    MoseacConfig {
        psi: 0.1,
        form: RewardForm::GainOnPenalty,
        episode_average: EpisodeAverage::PerSlots(500),
        slope: SlopeOver::Padded(50),
        ..paper
    }
}

#[test]
fn the_paper_preset_is_the_shipped_config() {
    for algo in Algo::ALL {
        assert_eq!(
            Preset::Paper.config(algo).unwrap(),
            baselines::paper_config(algo),
            "{algo}"
        );
    }
}

#[test]
fn the_paper_preset_holds_the_papers_hyperparameter_table() {
    // Appendix C, "Hyperparameter sheet of MOSEAC", value by value. The table is MOSEAC's; the
    // other algorithms share its learner's values (docs/algorithms.md), a fixed rate its
    // target entropy aside.
    for algo in Algo::ALL {
        let cfg = baselines::paper_config(algo);
        assert_eq!(cfg.total_steps, 3_000_000, "{algo}: total steps 3e6");
        assert_eq!(cfg.sac.gamma, 0.99, "{algo}: gamma");
        assert_eq!(cfg.sac.hidden, vec![256, 256], "{algo}: net shape");
        assert_eq!(cfg.sac.batch_size, 256, "{algo}: batch_size");
        assert_eq!(
            (cfg.sac.actor_lr, cfg.sac.critic_lr),
            (3e-5, 3e-5),
            "{algo}: a_lr, c_lr"
        );
        assert_eq!(cfg.env.max_steps, 500, "{algo}: max_steps");
        assert_eq!(
            (cfg.env.t_min, cfg.env.t_max),
            (0.01, 1.0),
            "{algo}: min_time, max_time"
        );
        assert_eq!(
            cfg.sac.buffer_capacity, 1_000_000,
            "{algo}: replay buffer size"
        );
        assert_eq!(
            cfg.train.learning_starts,
            5 * 500,
            "{algo}: 5 max_steps before training"
        );
        let sac::Entropy::Auto { init, target, .. } = cfg.sac.entropy else {
            panic!("{algo}: the temperature is learnt");
        };
        assert_eq!(init, 0.12, "{algo}: alpha");
        if algo == Algo::Moseac {
            assert_eq!(target, Some(-3.0), "eta");
            let RewardConfig::Moseac(m) = cfg.reward else {
                panic!("MOSEAC's reward");
            };
            assert_eq!((m.alpha_m_init, m.psi), (1.0, 1e-4), "alpha_m, psi");
            assert_eq!(m.t_min, cfg.env.t_min);
        }
    }
}

#[test]
fn published_changes_exactly_the_documented_switches() {
    for algo in Algo::ALL {
        let paper = baselines::paper_config(algo);
        let published = Preset::Published.config(algo).unwrap();
        // Build the expected published config from the paper's by hand, switch by switch.
        let mut want: RunConfig = paper.clone();
        want.env.collision = Collision::Endpoint;
        want.sac.actor_lr = 2e-4;
        want.sac.critic_lr = 2e-4;
        match &mut want.sac.entropy {
            sac::Entropy::Auto { lr, .. } => *lr = 2e-4,
            other => panic!("{algo}: the presets learn the temperature, got {other:?}"),
        }
        want.train.learning_starts = 1000;
        want.train.normalize_obs = false;
        want.train.truncation = Truncation::Terminal;
        want.train.warmup = Warmup::Published;
        if matches!(algo, Algo::Moseac | Algo::Seac) {
            // MOSEAC.py and SEAC.py, Actor.forward: F.relu6(u[:, 0]).
            want.sac.first_squash = sac::FirstSquash::Relu6;
        }
        match (algo, &mut want.reward, &mut want.action) {
            (Algo::Moseac, RewardConfig::Moseac(m), _) => *m = published_moseac(*m),
            (Algo::Seac, RewardConfig::Seac(s), _) => s.w_energy = 1.0,
            (Algo::Ctco, RewardConfig::Task {}, ActionConfig::Ctco { option_reward, .. }) => {
                *option_reward = OptionReward::Integral
            }
            (Algo::Sac20Hz | Algo::Sac60Hz, r @ RewardConfig::Task {}, _) => {
                // main.py --fixed_freq: MOSEAC's reward, adaptive gain on.
                *r = RewardConfig::Moseac(published_moseac(MoseacConfig::default()));
            }
            (a, r, act) => panic!("{a}: unexpected paper reward {r:?} / action {act:?}"),
        }
        assert_eq!(published, want, "{algo}");
        assert_ne!(published, paper, "{algo}");
    }
}

#[test]
fn published_fixed_rate_agents_train_on_the_adaptive_reward() {
    for algo in [Algo::Sac20Hz, Algo::Sac60Hz] {
        let mut cfg = Preset::Published.config(algo).unwrap();
        cfg.sac.hidden = vec![8];
        cfg.sac.buffer_capacity = 256;
        let trainer = baselines::Trainer::new(cfg).unwrap();
        assert_eq!(trainer.reward().alphas(), Some((1.0, 0.1)), "{algo}");
        let paper = baselines::Trainer::new(RunConfig {
            sac: sac::SacConfig {
                hidden: vec![8],
                buffer_capacity: 256,
                ..baselines::paper_config(algo).sac
            },
            ..baselines::paper_config(algo)
        })
        .unwrap();
        assert_eq!(paper.reward().alphas(), None, "{algo}");
    }
}

#[test]
fn a_bad_preset_name_lists_the_valid_ones() {
    let err = "code".parse::<Preset>().unwrap_err().to_string();
    assert!(err.contains("paper") && err.contains("published"), "{err}");
}

/// `MoseacConfig::default()` and `MoseacConfig::published()` are what a user of moseac-sched alone
/// (the Python `MoseacReward(preset=...)`, say) gets for the two presets: they must be the run
/// presets' `[reward]`, which come from the TOML files.
#[test]
fn moseac_sched_constructors_are_the_run_presets() {
    for (preset, want) in [
        (Preset::Paper, MoseacConfig::default()),
        (Preset::Published, MoseacConfig::published()),
    ] {
        let cfg = preset.config(Algo::Moseac).unwrap();
        assert_eq!(cfg.reward, RewardConfig::Moseac(want), "{preset}");
    }
}

/// MOSEAC's `t_min` of a configuration, which must be there.
fn moseac_t_min(reward: RewardConfig) -> f64 {
    match reward {
        RewardConfig::Moseac(m) => m.t_min,
        other => panic!("not MOSEAC's reward: {other:?}"),
    }
}

#[test]
fn moseacs_t_min_follows_the_environments() {
    let mut table = Preset::Paper.table(Algo::Moseac).unwrap();
    assert!(
        !table["reward"].as_table().unwrap().contains_key("t_min"),
        "configs/moseac.toml gives reward.t_min, which env.t_min owns"
    );
    let over: toml::Table = toml::from_str("[env]\nt_min = 0.02\n").unwrap();
    baselines::merge(&mut table, over, "").unwrap();
    let text = toml::to_string(&table).unwrap();
    assert_eq!(
        moseac_t_min(RunConfig::from_toml(&text).unwrap().reward),
        0.02
    );

    let pendulum = baselines::pendulum_toml(Algo::Moseac).unwrap();
    let cfg = RunConfig::<baselines::PendulumSection>::parse(pendulum).unwrap();
    assert_eq!(moseac_t_min(cfg.reward), 0.05);

    // A configuration that gives it (a run's own config.toml does) must agree.
    let mut written: toml::Table =
        toml::from_str(&toml::to_string(&RunConfig::from_toml(&text).unwrap()).unwrap()).unwrap();
    let reward = written.get_mut("reward").unwrap().as_table_mut().unwrap();
    assert_eq!(reward["t_min"].as_float(), Some(0.02));
    reward.insert("t_min".to_owned(), 0.03.into());
    let err = RunConfig::from_toml(&toml::to_string(&written).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("reward.t_min must be equal to env.t_min (0.02) seconds (leave it out"),
        "{err}"
    );

    // `--set reward.t_min=...` is refused, pointing at env.t_min.
    let over: toml::Table = toml::from_str("[reward]\nt_min = 0.02\n").unwrap();
    let err = baselines::merge(&mut table, over, "")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("reward.t_min: is not a key of its own"),
        "{err}"
    );
    assert!(err.contains("env.t_min"), "{err}");
}

#[test]
fn a_moved_run_takes_the_new_environments_t_min() {
    let cfg = baselines::paper_config(Algo::Moseac);
    let env = vts_env::EnvConfig {
        t_min: 0.02,
        ..vts_env::EnvConfig::default()
    };
    assert_eq!(
        moseac_t_min(cfg.clone().with_env(env).unwrap().reward),
        0.02
    );
    // An environment without durations is an error, not a panic.
    let bad = vts_env::EnvConfig {
        t_min: 0.0,
        ..vts_env::EnvConfig::default()
    };
    let err = cfg.with_env(bad).unwrap_err().to_string();
    assert!(err.starts_with("env.t_min"), "{err}");
}
