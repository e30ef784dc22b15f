//! The config's validation messages and its TOML form.

use moseac_sched::{CheckEvery, ConfigError, MoseacConfig, MoseacScheduler};

fn message(config: MoseacConfig) -> String {
    config.validate().unwrap_err().to_string()
}

#[test]
fn defaults_are_the_papers_and_valid() {
    let c = MoseacConfig::default();
    assert_eq!(c.psi, 1e-4);
    assert_eq!(c.alpha_m_init, 1.0);
    assert_eq!(c.alpha_m_max, None);
    assert_eq!(c.t_min, 0.01);
    assert_eq!(c.check_every, CheckEvery::EnvSteps(50));
    c.validate().unwrap();
}

#[test]
fn validation_names_the_key_and_its_range() {
    let d = MoseacConfig::default();
    assert_eq!(
        message(MoseacConfig { psi: -1.0, ..d }),
        "psi must be a finite number >= 0, got -1"
    );
    assert_eq!(
        message(MoseacConfig { psi: f64::NAN, ..d }),
        "psi must be a finite number >= 0, got NaN"
    );
    assert_eq!(
        message(MoseacConfig {
            psi: f64::INFINITY,
            ..d
        }),
        "psi must be a finite number >= 0, got inf"
    );
    assert_eq!(
        message(MoseacConfig {
            alpha_m_init: f64::NAN,
            ..d
        }),
        "alpha_m_init must be a finite number >= 0, got NaN"
    );
    assert_eq!(
        message(MoseacConfig {
            alpha_m_init: -0.5,
            ..d
        }),
        "alpha_m_init must be a finite number >= 0, got -0.5"
    );
    assert_eq!(
        message(MoseacConfig {
            alpha_m_max: Some(0.5),
            ..d
        }),
        "alpha_m_max must be a finite number >= alpha_m_init (1) or absent, got 0.5"
    );
    assert_eq!(
        message(MoseacConfig {
            alpha_m_max: Some(f64::INFINITY),
            ..d
        }),
        "alpha_m_max must be a finite number >= alpha_m_init (1) or absent, got inf"
    );
    assert_eq!(
        message(MoseacConfig {
            alpha_m_max: Some(f64::NAN),
            ..d
        }),
        "alpha_m_max must be a finite number >= alpha_m_init (1) or absent, got NaN"
    );
    // The bound is the configured alpha_m_init, not the default's.
    assert_eq!(
        message(MoseacConfig {
            alpha_m_init: 2.5,
            alpha_m_max: Some(2.0),
            ..d
        }),
        "alpha_m_max must be a finite number >= alpha_m_init (2.5) or absent, got 2"
    );
    assert_eq!(
        message(MoseacConfig { t_min: 0.0, ..d }),
        "t_min must be a finite number of seconds > 0, got 0"
    );
    assert_eq!(
        message(MoseacConfig {
            t_min: f64::INFINITY,
            ..d
        }),
        "t_min must be a finite number of seconds > 0, got inf"
    );
    assert_eq!(
        message(MoseacConfig {
            check_every: CheckEvery::EnvSteps(0),
            ..d
        }),
        "check_every.env_steps must be an integer >= 1, got 0"
    );
    assert_eq!(
        message(MoseacConfig {
            check_every: CheckEvery::Episodes(0),
            ..d
        }),
        "check_every.episodes must be an integer >= 1, got 0"
    );
}

#[test]
fn edge_values_are_valid() {
    let d = MoseacConfig::default();
    MoseacConfig { psi: 0.0, ..d }.validate().unwrap();
    MoseacConfig {
        alpha_m_max: Some(1.0),
        ..d
    }
    .validate()
    .unwrap();
    MoseacConfig {
        alpha_m_init: 0.0,
        check_every: CheckEvery::Episodes(1),
        ..d
    }
    .validate()
    .unwrap();
}

#[test]
fn the_scheduler_refuses_an_invalid_config() {
    let err = MoseacScheduler::new(MoseacConfig {
        t_min: -0.01,
        ..MoseacConfig::default()
    })
    .unwrap_err();
    assert_eq!(err.key, "t_min");
    assert!(matches!(err, ConfigError { key: "t_min", .. }));
}

#[test]
fn toml_keys_are_all_optional() {
    let c: MoseacConfig = toml::from_str("").unwrap();
    assert_eq!(c, MoseacConfig::default());
    let c: MoseacConfig =
        toml::from_str("check_every = { episodes = 3 }\nalpha_m_max = 4.0").unwrap();
    assert_eq!(
        c,
        MoseacConfig {
            check_every: CheckEvery::Episodes(3),
            alpha_m_max: Some(4.0),
            ..MoseacConfig::default()
        }
    );
    let c: MoseacConfig = toml::from_str("[check_every]\nenv_steps = 100").unwrap();
    assert_eq!(c.check_every, CheckEvery::EnvSteps(100));
}

#[test]
fn toml_round_trips() {
    for c in [
        MoseacConfig::default(),
        MoseacConfig {
            psi: 0.1,
            alpha_m_init: 0.75,
            alpha_m_max: Some(3.0),
            t_min: 0.02,
            check_every: CheckEvery::Episodes(7),
            form: moseac_sched::RewardForm::GainOnPenalty,
            episode_average: moseac_sched::EpisodeAverage::PerSlots(500),
            slope: moseac_sched::SlopeOver::Padded(50),
            terminal: moseac_sched::TerminalReward::Shaped,
            short_check: moseac_sched::ShortCheck::Discard,
        },
    ] {
        let text = toml::to_string(&c).unwrap();
        assert_eq!(toml::from_str::<MoseacConfig>(&text).unwrap(), c, "{text}");
    }
}

#[test]
fn alpha_m_max_is_absent_unless_given_and_round_trips() {
    // Without the key, no cap; a config serialised without a cap does not write the key, so it
    // reads as it was written.
    let without: MoseacConfig = toml::from_str("psi = 1e-3").unwrap();
    assert_eq!(without.alpha_m_max, None);
    let text = toml::to_string(&without).unwrap();
    assert!(!text.contains("max"), "{text}");
    assert_eq!(toml::from_str::<MoseacConfig>(&text).unwrap(), without);
    // With it, the cap, written back under its name.
    let with: MoseacConfig = toml::from_str("psi = 1e-3\nalpha_m_max = 3").unwrap();
    assert_eq!(with.alpha_m_max, Some(3.0));
    with.validate().unwrap();
    let text = toml::to_string(&with).unwrap();
    assert!(text.contains("alpha_m_max = 3.0"), "{text}");
    assert_eq!(toml::from_str::<MoseacConfig>(&text).unwrap(), with);
    // The later paper's name reads as the same key; both at once is a duplicate.
    let other: MoseacConfig = toml::from_str("psi = 1e-3\nalpha_max = 3.0").unwrap();
    assert_eq!(other, with);
    let err = toml::from_str::<MoseacConfig>("alpha_max = 3.0\nalpha_m_max = 3.0")
        .unwrap_err()
        .to_string();
    assert!(err.contains("duplicate field"), "{err}");
}

/// A scheduler's state as the shipped MOSEAC policy (docs/results/paper-budget/policies/
/// moseac.safetensors) and every checkpoint written without a cap spell it: `"alpha_max":null`.
const SHIPPED_STATE: &str = concat!(
    r#"{"config":{"psi":0.0001,"alpha_m_init":1.0,"alpha_max":null,"t_min":0.01,"#,
    r#""check_every":{"env_steps":50},"form":"definition1","episode_average":"per_action","#,
    r#""slope":"collected"},"alpha_m":2.575400000001104,"alpha_eps":0.03428958821793369,"#,
    r#""averages":[],"episodes":502589,"checks":59951,"raises":15754,"#,
    r#""env_steps_at_check":3000000,"episodes_at_check":502589}"#,
);

#[test]
fn a_state_written_without_the_key_loads_with_no_cap_and_a_capped_one_keeps_its_cap() {
    let shipped: MoseacScheduler = serde_json::from_str(SHIPPED_STATE).unwrap();
    assert_eq!(shipped.config(), &MoseacConfig::default());
    assert_eq!(shipped.alpha_m(), 2.575400000001104);
    let capped = MoseacScheduler::new(MoseacConfig {
        alpha_m_max: Some(3.0),
        ..MoseacConfig::default()
    })
    .unwrap();
    let json = serde_json::to_string(&capped).unwrap();
    assert!(json.contains(r#""alpha_m_max":3.0"#), "{json}");
    let restored: MoseacScheduler = serde_json::from_str(&json).unwrap();
    assert_eq!(restored.config().alpha_m_max, Some(3.0));
    // A state above its cap is refused.
    let above = SHIPPED_STATE.replace(r#""alpha_max":null"#, r#""alpha_max":2.5"#);
    let err = serde_json::from_str::<MoseacScheduler>(&above)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("alpha_m must be between alpha_m_init (1) and alpha_m_max (2.5)"),
        "{err}"
    );
}

#[test]
fn toml_rejects_unknown_keys_and_cadences() {
    for text in [
        "increase_amount = 0.1",
        "gain = 1.0",
        "check_every = { env_steps = 50, episodes = 2 }",
        "check_every = { gradient_steps = 50 }",
        "check_every = 50",
        "psi = \"1e-4\"",
        "form = \"published\"",
        "slope = \"padded\"",
        "episode_average = { per_slots = -1 }",
        "terminal = \"scaled\"",
        "short_check = true",
    ] {
        assert!(
            toml::from_str::<MoseacConfig>(text).is_err(),
            "accepted {text:?}"
        );
    }
    let err = toml::from_str::<MoseacConfig>("increase_amount = 0.1")
        .unwrap_err()
        .to_string();
    assert!(err.contains("increase_amount"), "{err}");
}
