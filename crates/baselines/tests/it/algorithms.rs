//! Every algorithm trains and evaluates end to end through the one loop, and each keeps its
//! defining property (fixed durations, SEAC's reward, CTCO's options).

use baselines::{ActionConfig, Algo, Reward, RewardConfig, RunConfig, Trainer};
use moseac_sched::MoseacConfig;

/// The preset, shrunk to a test's budget: small networks, a few thousand steps.
fn tiny(algo: Algo, steps: u64) -> RunConfig {
    let mut cfg = baselines::paper_config(algo);
    cfg.total_steps = steps;
    cfg.sac.hidden = vec![32, 32];
    cfg.sac.batch_size = 32;
    cfg.sac.buffer_capacity = 10_000;
    cfg.train.random_steps = 500;
    cfg.train.learning_starts = 500;
    cfg
}

#[test]
fn every_algorithm_trains_and_evaluates() {
    for algo in Algo::ALL {
        let mut trainer = Trainer::new(tiny(algo, 2000)).unwrap();
        let mut updates = 0;
        while !trainer.finished() {
            updates += u64::from(trainer.step().unwrap().updated);
        }
        assert_eq!(
            updates,
            (2000 - 500) / 50 + 1,
            "{algo}: one update block per 50 steps"
        );
        assert!(trainer.agent().updates() > 0);
        let tasks = trainer.eval_tasks();
        let results = trainer.evaluate(&tasks).unwrap();
        assert_eq!(results.len(), tasks.len());
        let s = baselines::averages(&results);
        assert!(
            s.avg_energy >= 1.0 && s.avg_energy <= 500.0,
            "{algo}: {s:?}"
        );
        assert!(
            s.avg_time_s > 0.0 && s.avg_return.is_finite(),
            "{algo}: {s:?}"
        );
        if let Some((m, e)) = trainer.reward().alphas() {
            assert!(m >= 1.0 && e <= 0.1, "{algo}: alpha_m {m}, alpha_eps {e}");
        }
    }
}

#[test]
fn fixed_rate_agents_hold_every_action_for_exactly_their_period() {
    for (algo, period) in [(Algo::Sac20Hz, 1.0 / 20.0), (Algo::Sac60Hz, 1.0 / 60.0)] {
        let cfg = tiny(algo, 300);
        assert_eq!(cfg.action, ActionConfig::Fixed { duration: period });
        let mut trainer = Trainer::new(cfg).unwrap();
        for r in trainer.evaluate(&trainer.eval_tasks()).unwrap() {
            assert!(r.path.iter().all(|&(_, _, d)| d == period), "{algo}");
        }
    }
}

#[test]
fn presets_parse_and_reject_unknown_keys() {
    for algo in Algo::ALL {
        let cfg = baselines::paper_config(algo);
        assert_eq!(cfg.algo, algo);
        assert_eq!(
            RunConfig::from_toml(&cfg.to_toml()).unwrap(),
            cfg,
            "{algo}: TOML round trip"
        );
    }
    let bad = format!(
        "{}\nlearning_rate = 3.0\n",
        baselines::paper_toml(Algo::Seac)
    );
    let err = RunConfig::from_toml(&bad).unwrap_err().to_string();
    assert!(err.contains("learning_rate"), "{err}");
    let bad = baselines::paper_toml(Algo::Moseac).replace("psi = 1e-4", "psi = -1.0");
    let err = RunConfig::from_toml(&bad).unwrap_err().to_string();
    assert!(err.contains("psi"), "{err}");
    // Unknown keys inside the tagged sections are refused too.
    for (algo, section) in [
        (Algo::Moseac, "[reward]"),
        (Algo::Ctco, "[reward]"),
        (Algo::Seac, "[action]"),
    ] {
        let bad = baselines::paper_toml(algo).replace(section, &format!("{section}\nbogus = 1"));
        let err = RunConfig::from_toml(&bad).unwrap_err().to_string();
        assert!(err.contains("bogus"), "{algo} {section}: {err}");
    }
}

#[test]
fn a_schedule_that_a_checkpoint_could_not_load_is_refused_and_changes_nothing() {
    let mut trainer = Trainer::new(tiny(Algo::Moseac, 300)).unwrap();
    for (steps, eval, ckpt, key) in [
        (0, 100, 100, "total_steps"),
        (500, 0, 100, "train.eval_every"),
        (500, 100, 0, "train.checkpoint_every"),
    ] {
        let err = trainer.set_schedule(steps, eval, ckpt).unwrap_err();
        assert!(err.to_string().starts_with(key), "{key}: {err}");
        let cfg = trainer.config();
        assert_eq!(cfg.total_steps, 300, "{key}");
        assert_eq!(cfg.train, tiny(Algo::Moseac, 300).train, "{key}");
    }
    trainer.set_schedule(600, 200, 300).unwrap();
    let cfg = trainer.config();
    assert_eq!(
        (
            cfg.total_steps,
            cfg.train.eval_every,
            cfg.train.checkpoint_every
        ),
        (600, 200, 300)
    );
}

#[test]
fn a_checkpoint_records_the_arithmetic_it_was_written_under() {
    let dir = std::env::temp_dir().join(format!("baselines-arith-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.ckpt");
    let mut trainer = Trainer::new(tiny(Algo::Moseac, 300)).unwrap();
    assert_eq!(trainer.saved_arithmetic(), None, "a new run has none");
    for _ in 0..20 {
        trainer.step().unwrap();
    }
    trainer.save(&path).unwrap();
    let here = baselines::Arithmetic::here();
    assert_eq!(
        Trainer::load(&path).unwrap().saved_arithmetic(),
        Some(&here)
    );
    // Written elsewhere: the record says so.
    let ckpt = sac::load_checkpoint(&path).unwrap();
    let mut extra = ckpt.extra.clone();
    extra["arithmetic"]["products"] = "MKL's sgemm on a machine far away".into();
    sac::save_checkpoint(&path, &ckpt.agent, &ckpt.buffer, &extra).unwrap();
    let loaded = Trainer::load(&path).unwrap();
    let saved = loaded.saved_arithmetic().unwrap();
    assert_eq!(saved.products, "MKL's sgemm on a machine far away");
    assert_ne!(saved, &here);
    // Written before the record existed: none, and it loads.
    extra.as_object_mut().unwrap().remove("arithmetic");
    sac::save_checkpoint(&path, &ckpt.agent, &ckpt.buffer, &extra).unwrap();
    assert_eq!(Trainer::load(&path).unwrap().saved_arithmetic(), None);
    std::fs::remove_dir_all(&dir).ok();
}

/// The cap of MOSEAC's reward (`reward.alpha_m_max`) in `trainer`, as its configuration and as
/// its scheduler's state say it.
fn caps(trainer: &Trainer) -> (Option<f64>, Option<f64>) {
    let RewardConfig::Moseac(config) = trainer.config().reward else {
        panic!("a MOSEAC run");
    };
    let Reward::Moseac(sched) = trainer.reward() else {
        panic!("a MOSEAC run");
    };
    (config.alpha_m_max, sched.config().alpha_m_max)
}

#[test]
fn a_capped_run_resumes_with_its_cap_and_a_checkpoint_without_the_key_loads_uncapped() {
    let dir = std::env::temp_dir().join(format!("baselines-cap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.ckpt");
    let mut cfg = tiny(Algo::Moseac, 300);
    cfg.reward = RewardConfig::Moseac(MoseacConfig {
        alpha_m_max: Some(3.0),
        ..MoseacConfig::default()
    });
    let mut trainer = Trainer::new(cfg).unwrap();
    for _ in 0..20 {
        trainer.step().unwrap();
    }
    trainer.save(&path).unwrap();
    assert_eq!(caps(&Trainer::load(&path).unwrap()), (Some(3.0), Some(3.0)));
    let ckpt = sac::load_checkpoint(&path).unwrap();
    let rewrite = |extra: &serde_json::Value| {
        sac::save_checkpoint(&path, &ckpt.agent, &ckpt.buffer, extra).unwrap();
        caps(&Trainer::load(&path).unwrap())
    };
    // Spelt `alpha_max`, as the shipped runs' checkpoints spell it: the same cap.
    let text = serde_json::to_string(&ckpt.extra).unwrap();
    assert_eq!(text.matches(r#""alpha_m_max":3.0"#).count(), 2, "{text}");
    let old: serde_json::Value =
        serde_json::from_str(&text.replace(r#""alpha_m_max":3.0"#, r#""alpha_max":3.0"#)).unwrap();
    assert_eq!(rewrite(&old), (Some(3.0), Some(3.0)));
    // Null, as an uncapped run writes it, and absent: no cap.
    let null: serde_json::Value =
        serde_json::from_str(&text.replace(r#""alpha_m_max":3.0"#, r#""alpha_max":null"#)).unwrap();
    assert_eq!(rewrite(&null), (None, None));
    let mut absent = ckpt.extra.clone();
    absent["config"]["reward"]
        .as_object_mut()
        .unwrap()
        .remove("alpha_m_max");
    absent["reward"]["moseac"]["config"]
        .as_object_mut()
        .unwrap()
        .remove("alpha_m_max");
    assert_eq!(rewrite(&absent), (None, None));
    std::fs::remove_dir_all(&dir).ok();
}
