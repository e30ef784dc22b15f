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
    assert_eq!(c.alpha_max, None);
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
            alpha_max: Some(0.5),
            ..d
        }),
        "alpha_max must be a finite number >= alpha_m_init (1) or absent, got 0.5"
    );
    assert_eq!(
        message(MoseacConfig {
            alpha_max: Some(f64::INFINITY),
            ..d
        }),
        "alpha_max must be a finite number >= alpha_m_init (1) or absent, got inf"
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
        alpha_max: Some(1.0),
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
        toml::from_str("check_every = { episodes = 3 }\nalpha_max = 4.0").unwrap();
    assert_eq!(
        c,
        MoseacConfig {
            check_every: CheckEvery::Episodes(3),
            alpha_max: Some(4.0),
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
            alpha_max: Some(3.0),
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
