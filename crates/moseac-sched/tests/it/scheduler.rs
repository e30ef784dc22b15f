//! The scheduler's behaviour at checks and its checkpoint round trip (its tracing events are
//! tested in `events.rs`, a binary of their own).

use moseac_sched::{
    CheckEvery, EpisodeAverage, MAX_PADDED_SLOTS, MoseacConfig, MoseacScheduler, RewardForm,
    ShortCheck, SlopeOver, TerminalReward, alpha_eps_for,
};
use vts_core::{EpisodeStats, RewardParts, RewardScheme, UpdateTick};

fn episode(average: f64) -> EpisodeStats {
    EpisodeStats {
        shaped_return: 2.0 * average,
        task_return: 0.0,
        steps: 2,
        elapsed: 0.2,
    }
}

fn tick(env_steps: u64) -> UpdateTick {
    UpdateTick {
        env_steps,
        episodes: 0,
        gradient_steps: env_steps,
    }
}

fn sched(psi: f64, check_every: CheckEvery) -> MoseacScheduler {
    MoseacScheduler::new(MoseacConfig {
        psi,
        check_every,
        ..MoseacConfig::default()
    })
    .unwrap()
}

#[test]
fn starts_at_the_papers_values() {
    let s = sched(1e-4, CheckEvery::EnvSteps(50));
    assert_eq!((s.alpha_m(), s.alpha_eps()), (1.0, 0.1));
    assert_eq!(s.gauges(), vec![("alpha_m", 1.0), ("alpha_eps", 0.1)]);
    assert!(s.pending_averages().is_empty());
    assert_eq!((s.checks(), s.raises()), (0, 0));
}

#[test]
fn collects_each_episodes_average_reward_per_action() {
    let mut s = sched(0.1, CheckEvery::EnvSteps(50));
    s.on_episode_end(&EpisodeStats {
        shaped_return: -3.0,
        task_return: 1.0,
        steps: 4,
        elapsed: 1.0,
    });
    s.on_episode_end(&EpisodeStats {
        shaped_return: 5.0,
        task_return: 1.0,
        steps: 0,
        elapsed: 0.0,
    });
    assert_eq!(s.pending_averages(), &[-0.75, 0.0]);
}

#[test]
fn env_step_cadence_checks_once_the_interval_has_passed() {
    let mut s = sched(0.1, CheckEvery::EnvSteps(50));
    for avg in [2.0, 1.0] {
        s.on_episode_end(&episode(avg));
    }
    assert!(
        !s.on_update_tick(&tick(49)),
        "49 env steps is not yet an interval"
    );
    assert_eq!((s.checks(), s.pending_averages().len()), (0, 2));
    assert!(s.on_update_tick(&tick(50)));
    assert_eq!((s.checks(), s.raises()), (1, 1));
    for avg in [2.0, 1.0] {
        s.on_episode_end(&episode(avg));
    }
    assert!(!s.on_update_tick(&tick(99)));
    assert!(
        s.on_update_tick(&tick(120)),
        "the interval counts from the last check's env steps"
    );
    assert!(!s.on_update_tick(&tick(169)));
    assert_eq!(s.checks(), 2);
}

#[test]
fn episode_cadence_counts_finished_episodes() {
    let mut s = sched(0.1, CheckEvery::Episodes(3));
    s.on_episode_end(&episode(3.0));
    s.on_episode_end(&episode(2.0));
    assert!(
        !s.on_update_tick(&tick(1_000)),
        "two episodes are fewer than three"
    );
    assert_eq!(s.checks(), 0);
    s.on_episode_end(&episode(1.0));
    assert!(s.on_update_tick(&tick(1_050)));
    assert!((s.alpha_m() - 1.1).abs() < 1e-15);
    assert_eq!(s.checks(), 1);
}

#[test]
fn fewer_than_two_averages_change_nothing_and_are_kept() {
    let mut s = sched(0.1, CheckEvery::EnvSteps(50));
    assert!(!s.on_update_tick(&tick(50)));
    s.on_episode_end(&episode(5.0));
    assert!(!s.on_update_tick(&tick(100)));
    assert_eq!((s.alpha_m(), s.alpha_eps()), (1.0, 0.1));
    assert_eq!(
        s.pending_averages(),
        &[5.0],
        "a lone average waits for the next check"
    );
    assert_eq!(s.checks(), 2);
    s.on_episode_end(&episode(4.0));
    assert!(s.on_update_tick(&tick(150)), "5 then 4 is a falling trend");
    assert!(s.pending_averages().is_empty());
}

#[test]
fn short_check_discard_drops_a_lone_average_as_algorithm_1_does() {
    let mut s = MoseacScheduler::new(MoseacConfig {
        psi: 0.1,
        short_check: ShortCheck::Discard,
        ..MoseacConfig::default()
    })
    .unwrap();
    s.on_episode_end(&episode(5.0));
    assert!(!s.on_update_tick(&tick(50)));
    assert!(s.pending_averages().is_empty(), "β_r = 0 after the update");
    s.on_episode_end(&episode(4.0));
    assert!(
        !s.on_update_tick(&tick(100)),
        "4 alone, 5 having gone, is no trend"
    );
    assert_eq!((s.checks(), s.raises(), s.alpha_m()), (2, 0, 1.0));
}

#[test]
fn averages_are_cleared_after_every_regression() {
    let mut s = sched(0.1, CheckEvery::EnvSteps(50));
    for avg in [1.0, 2.0, 3.0] {
        s.on_episode_end(&episode(avg));
    }
    assert!(!s.on_update_tick(&tick(50)));
    assert!(
        s.pending_averages().is_empty(),
        "a rising trend also clears"
    );
    // Had the old rising averages been kept, 3 -> 2.5 would read as part of 1, 2, 3, 2.5 (rising).
    for avg in [3.0, 2.5] {
        s.on_episode_end(&episode(avg));
    }
    assert!(s.on_update_tick(&tick(100)));
}

#[test]
fn a_flat_or_nan_trend_does_not_raise() {
    let mut s = sched(0.1, CheckEvery::EnvSteps(50));
    for avg in [2.0, 2.0, 2.0] {
        s.on_episode_end(&episode(avg));
    }
    assert!(!s.on_update_tick(&tick(50)));
    for avg in [2.0, 1.0, f64::NAN] {
        s.on_episode_end(&episode(avg));
    }
    assert!(!s.on_update_tick(&tick(100)));
    assert_eq!(s.alpha_m(), 1.0);
    assert!(s.pending_averages().is_empty());
}

#[test]
fn a_diverged_episode_raises_nothing_wherever_it_sits() {
    // Falling but for the one average that is not a number: in the middle of an odd count (the
    // centred slope gives it no weight, so the slope alone would read -1), or an infinity
    // (which makes the slope -inf).
    for diverged in [
        vec![3.0, f64::NAN, 1.0],
        vec![f64::INFINITY, 0.0],
        vec![3.0, 2.0, f64::NEG_INFINITY],
    ] {
        assert!(moseac_sched::slope(&diverged).is_some());
        let mut s = sched(0.1, CheckEvery::EnvSteps(50));
        for avg in &diverged {
            s.on_episode_end(&episode(*avg));
        }
        assert!(!s.on_update_tick(&tick(50)), "{diverged:?}");
        assert_eq!((s.checks(), s.raises(), s.alpha_m()), (1, 0, 1.0));
        assert!(s.pending_averages().is_empty(), "the check regressed");
    }
    assert_eq!(moseac_sched::slope(&[3.0, f64::NAN, 1.0]), Some(-1.0));
}

#[test]
fn a_diverged_episodes_average_survives_a_json_checkpoint() {
    // serde_json writes a NaN or infinite f64 as null, which it cannot read back as a number.
    let mut s = sched(0.1, CheckEvery::EnvSteps(50));
    for avg in [f64::NAN, f64::INFINITY, 1.5, f64::NEG_INFINITY] {
        s.on_episode_end(&episode(avg));
    }
    let json = serde_json::to_string(&s).unwrap();
    assert!(
        json.contains(r#""averages":["NaN","inf",1.5,"-inf"]"#),
        "{json}"
    );
    let restored: MoseacScheduler = serde_json::from_str(&json).unwrap();
    let pending = restored.pending_averages();
    assert!(pending[0].is_nan());
    assert_eq!(&pending[1..], &[f64::INFINITY, 1.5, f64::NEG_INFINITY]);
    let bad = json.replace(r#""inf",1.5"#, r#""infinity",1.5"#);
    let err = serde_json::from_str::<MoseacScheduler>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains(r#"got "infinity""#), "{err}");
}

#[test]
fn alpha_m_max_caps_alpha_m() {
    let config = MoseacConfig {
        psi: 0.3,
        alpha_m_max: Some(1.5),
        ..MoseacConfig::default()
    };
    let mut s = MoseacScheduler::new(config).unwrap();
    let mut changes = Vec::new();
    for k in 1..=4 {
        s.on_episode_end(&episode(1.0));
        s.on_episode_end(&episode(0.0));
        changes.push(s.on_update_tick(&tick(50 * k)));
    }
    assert_eq!(changes, [true, true, false, false]);
    assert_eq!(s.alpha_m(), 1.5);
    assert_eq!(s.alpha_eps(), alpha_eps_for(1.5));
    assert_eq!((s.checks(), s.raises()), (4, 2));
}

#[test]
fn psi_zero_never_changes_anything() {
    let mut s = sched(0.0, CheckEvery::EnvSteps(50));
    s.on_episode_end(&episode(1.0));
    s.on_episode_end(&episode(0.0));
    assert!(!s.on_update_tick(&tick(50)));
    assert_eq!((s.alpha_m(), s.raises()), (1.0, 0));
}

#[test]
fn shaped_reward_follows_alpha_m() {
    let mut s = sched(0.5, CheckEvery::EnvSteps(50));
    let step = RewardParts {
        task_reward: 0.04,
        duration: 0.02,
        elapsed: 0.02,
        terminal: false,
    };
    assert!((s.reward(&step) - (0.04 * 0.5 - 0.1)).abs() < 1e-15);
    s.on_episode_end(&episode(1.0));
    s.on_episode_end(&episode(0.0));
    assert!(s.on_update_tick(&tick(50)));
    let expected = 1.5 * 0.04 * 0.5 - alpha_eps_for(1.5);
    assert!((s.reward(&step) - expected).abs() < 1e-15);
    let crash = RewardParts {
        task_reward: -500.0,
        duration: 0.5,
        elapsed: 0.3,
        terminal: true,
    };
    assert_eq!(s.reward(&crash), -500.0);
    let nan_duration = RewardParts {
        duration: f64::NAN,
        ..step
    };
    assert!((s.reward(&nan_duration) - (1.5 * 0.04 - alpha_eps_for(1.5))).abs() < 1e-15);
}

/// A deterministic stream of training events: (episode average or None, env steps advanced).
fn drive(s: &mut MoseacScheduler, from: u64, count: u64) -> Vec<(bool, f64, f64, usize)> {
    let mut out = Vec::new();
    for k in from..from + count {
        // A noisy downward drift, so that some checks raise and some do not.
        let avg = ((k * 7919) % 13) as f64 - 0.05 * k as f64;
        if k % 3 != 0 {
            s.on_episode_end(&episode(avg));
        }
        let changed = s.on_update_tick(&UpdateTick {
            env_steps: 25 * k,
            episodes: k,
            gradient_steps: 25 * k,
        });
        out.push((
            changed,
            s.alpha_m(),
            s.alpha_eps(),
            s.pending_averages().len(),
        ));
    }
    out
}

#[test]
fn a_checkpoint_resumes_the_schedule_exactly() {
    for check_every in [CheckEvery::EnvSteps(50), CheckEvery::Episodes(4)] {
        let config = MoseacConfig {
            psi: 0.037,
            alpha_m_max: Some(1.9),
            check_every,
            ..MoseacConfig::default()
        };
        let mut original = MoseacScheduler::new(config).unwrap();
        drive(&mut original, 1, 41);
        original.on_episode_end(&episode(0.3));
        assert!(
            original.raises() > 0 && !original.pending_averages().is_empty(),
            "a mid-run state"
        );
        let text = toml::to_string(&original).unwrap();
        let mut restored: MoseacScheduler = toml::from_str(&text).unwrap();
        assert_eq!(restored, original);
        assert_eq!(drive(&mut restored, 42, 200), drive(&mut original, 42, 200));
        assert_eq!(restored, original);
    }
}

#[test]
fn a_checkpoint_with_a_bad_state_is_refused() {
    let s = MoseacScheduler::new(MoseacConfig::default()).unwrap();
    let text = toml::to_string(&s).unwrap();
    // The state with `from` replaced by `to` (which must be in it), refused with a message
    // that says `says`.
    let refused = |from: &str, to: &str, says: &str| {
        let bad = text.replace(from, to);
        assert_ne!(bad, text, "{from:?} is in the state");
        let err = toml::from_str::<MoseacScheduler>(&bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains(says), "{err}");
    };
    refused(
        "psi = 0.0001",
        "psi = -1.0",
        "psi must be a finite number >= 0, got -1",
    );
    refused(
        "alpha_m = 1.0",
        "alpha_m = 0.5",
        "alpha_m must be between alpha_m_init (1)",
    );
    refused(
        "alpha_eps = 0.1",
        "alpha_eps = 0.05",
        "alpha_eps must be Definition 3 of alpha_m = 1",
    );
    refused(
        "raises = 0",
        "raises = 1",
        "raises must be at most checks = 0",
    );
    refused(
        "episodes_at_check = 0",
        "episodes_at_check = 3",
        "episodes_at_check must be at most episodes = 0",
    );
    let unknown = format!("gain = 2.0\n{text}");
    assert!(toml::from_str::<MoseacScheduler>(&unknown).is_err());
}

// The published code's switches: each changes what it claims, and the paper's defaults stay.

fn published(psi: f64) -> MoseacScheduler {
    MoseacScheduler::new(MoseacConfig {
        psi,
        form: RewardForm::GainOnPenalty,
        episode_average: EpisodeAverage::PerSlots(500),
        slope: SlopeOver::Padded(50),
        ..MoseacConfig::default()
    })
    .unwrap()
}

#[test]
fn the_padded_slope_falls_after_one_positive_average_where_definition_4_skips() {
    // One positive average and 49 zeros: the padded regression falls, so alpha_m rises, and
    // the buffer is emptied. Definition 4 has one point: no slope, nothing changes, kept.
    let mut p = published(0.1);
    let mut d = sched(0.1, CheckEvery::EnvSteps(50));
    for s in [&mut p, &mut d] {
        s.on_episode_end(&episode(0.3));
    }
    assert!(p.on_update_tick(&tick(50)));
    assert!((p.alpha_m() - 1.1).abs() < 1e-12);
    assert!(p.pending_averages().is_empty());
    assert!(!d.on_update_tick(&tick(50)));
    assert_eq!(d.alpha_m(), 1.0);
    assert_eq!(d.pending_averages().len(), 1);
}

#[test]
fn the_padded_slope_of_rising_averages_can_fall() {
    // 1, 2, 3 rise, so Definition 4 does not raise; padded with 47 zeros they fall.
    let mut p = published(0.1);
    let mut d = sched(0.1, CheckEvery::EnvSteps(50));
    for s in [&mut p, &mut d] {
        for total in [500.0, 1000.0, 1500.0] {
            s.on_episode_end(&EpisodeStats {
                shaped_return: total,
                task_return: 0.0,
                steps: 500,
                elapsed: 1.0,
            });
        }
    }
    assert!(!d.on_update_tick(&tick(50)));
    assert!(p.on_update_tick(&tick(50)));
    // Negative averages padded with zeros rise: nothing changes, and the buffer is emptied anyway.
    p.on_episode_end(&episode(-2.0));
    assert!(!p.on_update_tick(&tick(100)));
    assert!(p.pending_averages().is_empty());
    assert_eq!(p.raises(), 1);
}

#[test]
fn the_padded_buffer_keeps_the_most_recent_averages() {
    let mut p = MoseacScheduler::new(MoseacConfig {
        slope: SlopeOver::Padded(3),
        ..MoseacConfig::default()
    })
    .unwrap();
    for a in [1.0, 2.0, 3.0, 4.0] {
        p.on_episode_end(&episode(a));
    }
    assert_eq!(p.pending_averages(), &[2.0, 3.0, 4.0]);
}

#[test]
fn per_slots_divides_the_return_by_the_slots_not_the_actions() {
    let mut p = published(0.1);
    let mut d = sched(0.1, CheckEvery::EnvSteps(50));
    let ep = EpisodeStats {
        shaped_return: 40.0,
        task_return: 0.0,
        steps: 8,
        elapsed: 1.0,
    };
    p.on_episode_end(&ep);
    d.on_episode_end(&ep);
    assert_eq!(p.pending_averages(), &[40.0 / 500.0]);
    assert_eq!(d.pending_averages(), &[5.0]);
}

#[test]
fn gain_on_penalty_multiplies_the_penalty_by_alpha_m() {
    let cfg = MoseacConfig {
        alpha_m_init: 3.0,
        ..MoseacConfig::default()
    };
    let def1 = MoseacScheduler::new(cfg).unwrap();
    let code = MoseacScheduler::new(MoseacConfig {
        form: RewardForm::GainOnPenalty,
        ..cfg
    })
    .unwrap();
    let eps = alpha_eps_for(3.0);
    let step = RewardParts {
        task_reward: 0.8,
        duration: 0.2,
        elapsed: 0.2,
        terminal: false,
    };
    let r_tau = 0.01 / 0.2;
    assert!((def1.reward(&step) - (3.0 * 0.8 * r_tau - eps)).abs() < 1e-12);
    assert!((code.reward(&step) - 3.0 * (0.8 * r_tau - eps)).abs() < 1e-12);
    // Terminal rewards pass through unscaled under both.
    let goal = RewardParts {
        terminal: true,
        task_reward: 500.0,
        ..step
    };
    assert_eq!((def1.reward(&goal), code.reward(&goal)), (500.0, 500.0));
    // Shaped, the goal's step is formed like any other, under each form.
    let shaped = |form| {
        MoseacScheduler::new(MoseacConfig {
            form,
            terminal: TerminalReward::Shaped,
            ..cfg
        })
        .unwrap()
    };
    let (def1, code) = (
        shaped(RewardForm::Definition1),
        shaped(RewardForm::GainOnPenalty),
    );
    assert!((def1.reward(&goal) - (3.0 * 500.0 * r_tau - eps)).abs() < 1e-9);
    assert!((code.reward(&goal) - 3.0 * (500.0 * r_tau - eps)).abs() < 1e-9);
    let crash = RewardParts {
        task_reward: -500.0,
        ..goal
    };
    assert!((def1.reward(&crash) - (3.0 * -500.0 * r_tau - eps)).abs() < 1e-9);
    // And a non-terminal step is the same whichever the terminal reward is.
    assert_eq!(def1.reward(&step), 3.0 * 0.8 * r_tau - eps);
}

#[test]
fn the_switches_reject_what_cannot_work_and_round_trip_through_toml() {
    let bad = MoseacConfig {
        slope: SlopeOver::Padded(1),
        ..MoseacConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("slope.padded")
    );
    // Every check allocates the slots: a size past the bound is refused, not an abort.
    let huge = MoseacConfig {
        slope: SlopeOver::Padded(MAX_PADDED_SLOTS + 1),
        ..MoseacConfig::default()
    };
    assert_eq!(
        huge.validate().unwrap_err().to_string(),
        "slope.padded must be an integer from 2 (a slope needs two points) to 1000000, got 1000001"
    );
    let largest = MoseacConfig {
        slope: SlopeOver::Padded(MAX_PADDED_SLOTS),
        ..MoseacConfig::default()
    };
    largest.validate().unwrap();
    let bad = MoseacConfig {
        episode_average: EpisodeAverage::PerSlots(0),
        ..MoseacConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("episode_average.per_slots")
    );
    let cfg: MoseacConfig = toml::from_str(
        "form = \"gain_on_penalty\"\nepisode_average = { per_slots = 500 }\nslope = { padded = 50 }",
    )
    .unwrap();
    assert_eq!(cfg, *published(1e-4).config());
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(toml::from_str::<MoseacConfig>(&text).unwrap(), cfg);
    let default: MoseacConfig = toml::from_str("").unwrap();
    assert_eq!(
        (default.form, default.episode_average, default.slope),
        (
            RewardForm::Definition1,
            EpisodeAverage::PerAction,
            SlopeOver::Collected
        )
    );
    assert_eq!(
        (default.terminal, default.short_check),
        (TerminalReward::Unscaled, ShortCheck::Keep)
    );
    let cfg: MoseacConfig =
        toml::from_str("terminal = \"shaped\"\nshort_check = \"discard\"").unwrap();
    assert_eq!(
        (cfg.terminal, cfg.short_check),
        (TerminalReward::Shaped, ShortCheck::Discard)
    );
    let err = toml::from_str::<MoseacConfig>("terminal = \"scaled\"")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown variant `scaled`, expected `unscaled` or `shaped`"),
        "{err}"
    );
}
