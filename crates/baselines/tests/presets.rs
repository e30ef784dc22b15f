//! The two presets: `paper` is `configs/<algo>.toml` as it is, and `published` changes exactly the
//! switches docs/algorithms.md lists, each to the published code's value.

use baselines::{
    ActionConfig, Algo, OptionReward, Preset, RewardConfig, RunConfig, Truncation, Warmup,
    warmup_action,
};
use moseac_sched::{EpisodeAverage, MoseacConfig, RewardForm, SlopeOver};
use rand::SeedableRng;
use rand_pcg::Pcg64;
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
        assert_eq!(Preset::Paper.config(algo).unwrap(), algo.preset(), "{algo}");
    }
}

#[test]
fn published_changes_exactly_the_documented_switches() {
    for algo in Algo::ALL {
        let paper = algo.preset();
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
                ..algo.preset().sac
            },
            ..algo.preset()
        })
        .unwrap();
        assert_eq!(paper.reward().alphas(), None, "{algo}");
    }
}

#[test]
fn a_bad_preset_name_lists_the_valid_ones() {
    let err = "code".parse::<Preset>().unwrap_err();
    assert!(err.contains("paper") && err.contains("published"), "{err}");
}

/// Draws `n` warm-up actions of `algo` under `preset`.
fn draws(algo: Algo, preset: Preset, n: usize) -> Vec<Vec<f32>> {
    let cfg = preset.config(algo).unwrap();
    let mut rng = Pcg64::seed_from_u64(7);
    (0..n).map(|_| warmup_action(&cfg, &mut rng)).collect()
}

#[test]
fn published_warmup_draws_from_the_codes_box_of_six() {
    let range = vts_core::DurationRange::new(0.01, 1.0).unwrap();
    let actions = draws(Algo::Moseac, Preset::Published, 6000);
    let durations: Vec<f64> = actions
        .iter()
        .map(|a| range.from_unit(a[0] as f64))
        .collect();
    // Durations max(0.01, |U(-6, 6)| / 100): in [0.01, 0.06] s, a sixth of them at 0.01 exactly.
    assert!(
        durations
            .iter()
            .all(|&d| (0.01 - 1e-6..=0.06 + 1e-6).contains(&d)),
        "{:?}",
        durations.iter().copied().fold(f64::NAN, f64::max)
    );
    let at_min = durations.iter().filter(|&&d| d < 0.01 + 1e-6).count() as f64 / 6000.0;
    assert!(
        (at_min - 1.0 / 6.0).abs() < 0.03,
        "share at t_min: {at_min}"
    );
    // Forces U(-6, 6) N, i.e. within 0.06 of the normalised range, both signs.
    for axis in 1..3 {
        let f: Vec<f32> = actions.iter().map(|a| a[axis]).collect();
        assert!(f.iter().all(|x| x.abs() <= 0.06 + 1e-7));
        assert!(f.iter().any(|&x| x > 0.05) && f.iter().any(|&x| x < -0.05));
    }
    // Fixed-rate agents have no duration output: every output is a force.
    for a in draws(Algo::Sac20Hz, Preset::Published, 500) {
        assert_eq!(a.len(), 2);
        assert!(a.iter().all(|x| x.abs() <= 0.06 + 1e-7));
    }
}

#[test]
fn uniform_warmup_covers_the_whole_action_range() {
    let actions = draws(Algo::Moseac, Preset::Paper, 2000);
    for axis in 0..3 {
        let v: Vec<f32> = actions.iter().map(|a| a[axis]).collect();
        assert!(v.iter().all(|x| x.abs() <= 1.0));
        assert!(
            v.iter().any(|&x| x > 0.9) && v.iter().any(|&x| x < -0.9),
            "axis {axis}"
        );
    }
}
