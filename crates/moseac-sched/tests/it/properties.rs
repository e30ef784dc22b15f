//! Property tests of the schedule's invariants (the list).

use moseac_sched::{
    CheckEvery, EpisodeAverage, MoseacConfig, MoseacScheduler, RewardForm, ShortCheck, SlopeOver,
    TerminalReward, alpha_eps_for, slope,
};
use proptest::prelude::*;
use vts_core::{EpisodeStats, RewardParts, RewardScheme, UpdateTick};

/// An episode of one step whose average reward is `average`.
fn episode(average: f64) -> EpisodeStats {
    EpisodeStats {
        shaped_return: average,
        task_return: 0.0,
        steps: 1,
        elapsed: 0.1,
    }
}

/// What a training loop does to the scheduler.
#[derive(Debug, Clone)]
enum Op {
    /// An episode ends with this average reward.
    Episode(f64),
    /// An update tick this many env steps after the previous one.
    Tick(u64),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        (-600.0..600.0_f64).prop_map(Op::Episode),
        (0..120_u64).prop_map(Op::Tick),
    ]
}

/// Any valid configuration, the published code's switches included, so that every invariant
/// holds under both presets.
fn config() -> impl Strategy<Value = MoseacConfig> {
    (
        0.0..0.5_f64,
        0.0..5.0_f64,
        proptest::option::of(0.0..3.0_f64),
        prop_oneof![
            (1..100_u64).prop_map(CheckEvery::EnvSteps),
            (1..5_u64).prop_map(CheckEvery::Episodes)
        ],
        prop_oneof![
            Just(RewardForm::Definition1),
            Just(RewardForm::GainOnPenalty)
        ],
        prop_oneof![
            Just(EpisodeAverage::PerAction),
            (1..600_u64).prop_map(EpisodeAverage::PerSlots)
        ],
        prop_oneof![
            Just(SlopeOver::Collected),
            (2..60_u64).prop_map(SlopeOver::Padded)
        ],
        prop_oneof![Just(TerminalReward::Unscaled), Just(TerminalReward::Shaped)],
        prop_oneof![Just(ShortCheck::Keep), Just(ShortCheck::Discard)],
    )
        .prop_map(
            |(
                psi,
                alpha_m_init,
                headroom,
                check_every,
                form,
                episode_average,
                slope,
                terminal,
                short_check,
            )| {
                MoseacConfig {
                    psi,
                    alpha_m_init,
                    alpha_m_max: headroom.map(|h| alpha_m_init + h),
                    t_min: 0.01,
                    check_every,
                    form,
                    episode_average,
                    slope,
                    terminal,
                    short_check,
                }
            },
        )
}

/// Any valid configuration with a cap, from alpha_m_init itself to 3 above it, so that random
/// reward sequences often drive alpha_m to it.
fn capped_config() -> impl Strategy<Value = MoseacConfig> {
    (config(), prop_oneof![1 => Just(0.0), 9 => 0.0..3.0_f64]).prop_map(|(config, headroom)| {
        MoseacConfig {
            alpha_m_max: Some(config.alpha_m_init + headroom),
            ..config
        }
    })
}

/// Applies `op` to `s` as a training loop does, `env_steps` and `episodes` counting on; returns
/// whether alpha_m changed.
fn apply(s: &mut MoseacScheduler, op: &Op, env_steps: &mut u64, episodes: &mut u64) -> bool {
    match *op {
        Op::Episode(avg) => {
            s.on_episode_end(&episode(avg));
            *episodes += 1;
            false
        }
        Op::Tick(dt) => {
            *env_steps += dt;
            s.on_update_tick(&UpdateTick {
                env_steps: *env_steps,
                episodes: *episodes,
                gradient_steps: *env_steps,
            })
        }
    }
}

/// Everything a step of the schedule shows: whether alpha_m changed, alpha_m, alpha_eps (their
/// bits), the pending averages, the checks and the raises.
type Trace = (bool, u64, u64, Vec<u64>, u64, u64);

fn trace(s: &MoseacScheduler, changed: bool) -> Trace {
    (
        changed,
        s.alpha_m().to_bits(),
        s.alpha_eps().to_bits(),
        bits(s.pending_averages()),
        s.checks(),
        s.raises(),
    )
}

/// Now and then a diverged episode: a NaN or infinite average among finite ones.
fn op_or_diverged() -> impl Strategy<Value = Op> {
    prop_oneof![
        20 => op(),
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
            .prop_map(Op::Episode),
    ]
}

/// What the scheduler must hold, kept by hand: the averages pending since the last check that
/// regressed, and when checks are due.
struct Model {
    config: MoseacConfig,
    pending: Vec<f64>,
    episodes: u64,
    checks: u64,
    env_steps_at_check: u64,
    episodes_at_check: u64,
}

impl Model {
    fn new(config: MoseacConfig) -> Self {
        Self {
            config,
            pending: Vec::new(),
            episodes: 0,
            checks: 0,
            env_steps_at_check: 0,
            episodes_at_check: 0,
        }
    }

    fn episode(&mut self, average: f64) {
        let average = match self.config.episode_average {
            EpisodeAverage::PerAction => average,
            EpisodeAverage::PerSlots(n) => average / n as f64,
        };
        self.pending.push(average);
        if let SlopeOver::Padded(n) = self.config.slope {
            // The most recent n.
            let excess = self.pending.len().saturating_sub(n as usize);
            self.pending.drain(..excess);
        }
        self.episodes += 1;
    }

    /// Whether a check runs at this tick; updates the model as the check must.
    fn tick(&mut self, env_steps: u64) -> bool {
        let due = match self.config.check_every {
            CheckEvery::EnvSteps(n) => env_steps - self.env_steps_at_check >= n,
            CheckEvery::Episodes(n) => self.episodes - self.episodes_at_check >= n,
        };
        if due {
            self.checks += 1;
            self.env_steps_at_check = env_steps;
            self.episodes_at_check = self.episodes;
            let regressed =
                matches!(self.config.slope, SlopeOver::Padded(_)) || self.pending.len() >= 2;
            if regressed || self.config.short_check == ShortCheck::Discard {
                self.pending.clear();
            }
        }
        due
    }
}

/// The bits of a list of floats, so that NaNs compare equal to themselves.
fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Definition 4 exactly as the paper writes it, for comparison.
fn closed_form(y: &[f64]) -> f64 {
    let n = y.len() as f64;
    let sum_i: f64 = (1..=y.len()).map(|i| i as f64).sum();
    let sum_i2: f64 = (1..=y.len()).map(|i| (i * i) as f64).sum();
    let sum_y: f64 = y.iter().sum();
    let sum_iy: f64 = y.iter().enumerate().map(|(k, v)| (k + 1) as f64 * v).sum();
    (n * sum_iy - sum_i * sum_y) / (n * sum_i2 - sum_i * sum_i)
}

fn max_abs(y: &[f64]) -> f64 {
    y.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

proptest! {
    #[test]
    fn checks_run_exactly_when_due_and_no_average_is_lost_or_kept_too_long(
        config in config(),
        ops in prop::collection::vec(op_or_diverged(), 0..300),
    ) {
        let mut s = MoseacScheduler::new(config).unwrap();
        let mut model = Model::new(config);
        let (mut env_steps, mut raises) = (0, 0);
        for op in ops {
            let raised = match op {
                Op::Episode(avg) => {
                    // One step, so that per-action and per-slot averages are avg and avg / n.
                    s.on_episode_end(&episode(avg));
                    model.episode(avg);
                    false
                }
                Op::Tick(dt) => {
                    env_steps += dt;
                    let before = model.pending.clone();
                    let checks = s.checks();
                    let raised = s.on_update_tick(&UpdateTick { env_steps, episodes: model.episodes, gradient_steps: env_steps });
                    let due = model.tick(env_steps);
                    prop_assert_eq!(s.checks(), checks + u64::from(due), "a check runs exactly when due");
                    // A diverged episode among those regressed never raises alpha_m.
                    if before.iter().any(|a| !a.is_finite()) {
                        prop_assert!(!raised, "raised over {:?}", before);
                    }
                    raised
                }
            };
            raises += u64::from(raised);
            prop_assert_eq!(s.raises(), raises, "raises() counts the checks that said they raised");
            prop_assert!(s.raises() <= s.checks());
            prop_assert_eq!(bits(s.pending_averages()), bits(&model.pending));
            prop_assert_eq!(s.checks(), model.checks);
        }
    }

    #[test]
    fn a_checkpoint_restores_the_schedule_exactly_through_json_and_toml(
        config in config(),
        before in prop::collection::vec(op_or_diverged(), 0..150),
        after in prop::collection::vec(op_or_diverged(), 0..150),
    ) {
        let mut original = MoseacScheduler::new(config).unwrap();
        let mut env_steps = 0;
        let run = |s: &mut MoseacScheduler, ops: &[Op], env_steps: &mut u64| -> Vec<(bool, u64, u64, Vec<u64>)> {
            ops.iter().map(|op| {
                let raised = match *op {
                    Op::Episode(avg) => {
                        s.on_episode_end(&episode(avg));
                        false
                    }
                    Op::Tick(dt) => {
                        *env_steps += dt;
                        s.on_update_tick(&UpdateTick { env_steps: *env_steps, episodes: 0, gradient_steps: 0 })
                    }
                };
                (raised, s.alpha_m().to_bits(), s.alpha_eps().to_bits(), bits(s.pending_averages()))
            }).collect()
        };
        run(&mut original, &before, &mut env_steps);
        let json = serde_json::to_string(&original).unwrap();
        let toml_text = toml::to_string(&original).unwrap();
        let mut from_json: MoseacScheduler = serde_json::from_str(&json).unwrap();
        let mut from_toml: MoseacScheduler = toml::from_str(&toml_text).unwrap();
        prop_assert_eq!(serde_json::to_string(&from_json).unwrap(), json.clone());
        prop_assert_eq!(serde_json::to_string(&from_toml).unwrap(), json);
        let (mut a, mut b) = (env_steps, env_steps);
        let expected = run(&mut original, &after, &mut env_steps);
        prop_assert_eq!(run(&mut from_json, &after, &mut a), expected.clone());
        prop_assert_eq!(run(&mut from_toml, &after, &mut b), expected);
        prop_assert_eq!((from_json.checks(), from_json.raises()), (original.checks(), original.raises()));
    }

    #[test]
    fn alpha_m_never_falls_and_alpha_eps_never_rises(config in config(), ops in prop::collection::vec(op(), 0..300)) {
        let mut s = MoseacScheduler::new(config).unwrap();
        let mut env_steps = 0;
        let mut episodes = 0;
        for op in ops {
            let (m, eps) = (s.alpha_m(), s.alpha_eps());
            let changed = match op {
                Op::Episode(avg) => {
                    s.on_episode_end(&episode(avg));
                    episodes += 1;
                    false
                }
                Op::Tick(dt) => {
                    env_steps += dt;
                    s.on_update_tick(&UpdateTick { env_steps, episodes, gradient_steps: env_steps })
                }
            };
            prop_assert!(s.alpha_m() >= m, "alpha_m fell from {} to {}", m, s.alpha_m());
            prop_assert!(s.alpha_eps() <= eps, "alpha_eps rose from {} to {}", eps, s.alpha_eps());
            prop_assert_eq!(changed, s.alpha_m() != m);
            if changed {
                prop_assert!(s.alpha_eps() < eps);
            }
            prop_assert!(s.alpha_m() <= config.alpha_m_max.unwrap_or(f64::INFINITY));
        }
    }

    #[test]
    fn alpha_m_never_exceeds_its_cap_and_a_raise_that_would_cross_it_lands_on_it(
        config in capped_config(),
        ops in prop::collection::vec(op(), 0..300),
    ) {
        let cap = config.alpha_m_max.unwrap();
        let mut s = MoseacScheduler::new(config).unwrap();
        let (mut env_steps, mut episodes) = (0, 0);
        for op in &ops {
            let (before, raises) = (s.alpha_m(), s.raises());
            let changed = apply(&mut s, op, &mut env_steps, &mut episodes);
            prop_assert!(s.alpha_m() <= cap, "alpha_m {} above its cap {}", s.alpha_m(), cap);
            if s.raises() > raises {
                // Definition 5 below the cap, the cap exactly where it would cross.
                let expected = if before + config.psi > cap { cap } else { before + config.psi };
                prop_assert_eq!(
                    s.alpha_m(), expected, "raised from {} by psi {} under cap {}", before, config.psi, cap
                );
            }
            // Definition 3 of the gain as clamped.
            prop_assert_eq!(s.alpha_eps(), alpha_eps_for(s.alpha_m()));
            prop_assert_eq!(changed, s.alpha_m() != before);
        }
    }

    #[test]
    fn the_capped_schedule_is_the_uncapped_one_until_that_first_exceeds_the_cap(
        config in capped_config(),
        ops in prop::collection::vec(op_or_diverged(), 0..300),
    ) {
        let cap = config.alpha_m_max.unwrap();
        let mut capped = MoseacScheduler::new(config).unwrap();
        let mut free = MoseacScheduler::new(MoseacConfig { alpha_m_max: None, ..config }).unwrap();
        let (mut c_steps, mut c_episodes, mut f_steps, mut f_episodes) = (0, 0, 0, 0);
        let mut crossed = false;
        for op in &ops {
            let capped_before = capped.alpha_m();
            let c = apply(&mut capped, op, &mut c_steps, &mut c_episodes);
            let f = apply(&mut free, op, &mut f_steps, &mut f_episodes);
            // The cap changes alpha_m alone: checks and averages run alike throughout.
            prop_assert_eq!(bits(capped.pending_averages()), bits(free.pending_averages()));
            prop_assert_eq!(capped.checks(), free.checks());
            if !crossed && free.alpha_m() <= cap {
                prop_assert_eq!(
                    trace(&capped, c), trace(&free, f), "before the uncapped alpha_m crossed {}", cap
                );
                continue;
            }
            if !crossed {
                // The first raise past the cap: the capped gain lands on it, if not there yet.
                crossed = true;
                prop_assert!(f, "only a raise crosses");
                prop_assert_eq!(c, capped_before < cap);
            } else {
                prop_assert!(!c, "at the cap, nothing raises");
            }
            prop_assert_eq!(capped.alpha_m(), cap);
            prop_assert_eq!(capped.alpha_eps(), alpha_eps_for(cap));
        }
    }

    #[test]
    fn a_cap_above_anything_reached_changes_nothing(
        config in config(),
        extra in prop_oneof![Just(0.0), 0.0..1.0_f64],
        ops in prop::collection::vec(op_or_diverged(), 0..300),
    ) {
        let free_config = MoseacConfig { alpha_m_max: None, ..config };
        let mut free = MoseacScheduler::new(free_config).unwrap();
        let (mut env_steps, mut episodes) = (0, 0);
        let expected: Vec<Trace> = ops
            .iter()
            .map(|op| {
                let changed = apply(&mut free, op, &mut env_steps, &mut episodes);
                trace(&free, changed)
            })
            .collect();
        // alpha_m never falls, so its last value is the most it reached; a cap there or above.
        let cap = free.alpha_m() + extra;
        let capped_config = MoseacConfig { alpha_m_max: Some(cap), ..free_config };
        let mut capped = MoseacScheduler::new(capped_config).unwrap();
        let (mut env_steps, mut episodes) = (0, 0);
        let got: Vec<Trace> = ops
            .iter()
            .map(|op| {
                let changed = apply(&mut capped, op, &mut env_steps, &mut episodes);
                trace(&capped, changed)
            })
            .collect();
        prop_assert_eq!(got, expected, "under cap {}", cap);
    }

    #[test]
    fn alpha_eps_is_definition_3_of_alpha_m_and_inside_0_02(config in config(), ops in prop::collection::vec(op(), 0..300)) {
        let mut s = MoseacScheduler::new(config).unwrap();
        let mut env_steps = 0;
        for op in ops {
            match op {
                Op::Episode(avg) => s.on_episode_end(&episode(avg)),
                Op::Tick(dt) => {
                    env_steps += dt;
                    s.on_update_tick(&UpdateTick { env_steps, episodes: 0, gradient_steps: 0 });
                }
            }
            let literal = 0.2 * (1.0 - 1.0 / (1.0 + (-s.alpha_m() + 1.0).exp()));
            prop_assert_eq!(s.alpha_eps(), alpha_eps_for(s.alpha_m()));
            prop_assert!((s.alpha_eps() - literal).abs() <= 1e-15, "{} vs Definition 3's {}", s.alpha_eps(), literal);
            prop_assert!(s.alpha_eps() > 0.0 && s.alpha_eps() < 0.2, "alpha_eps {}", s.alpha_eps());
            prop_assert_eq!(s.gauges(), vec![("alpha_m", s.alpha_m()), ("alpha_eps", s.alpha_eps())]);
        }
    }

    #[test]
    fn alpha_eps_for_falls_strictly_and_stays_inside_0_02(a in -35.0..700.0_f64, b in -35.0..700.0_f64) {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        prop_assert!(alpha_eps_for(hi) <= alpha_eps_for(lo));
        if hi - lo > 1e-6 {
            prop_assert!(alpha_eps_for(hi) < alpha_eps_for(lo));
        }
        for m in [lo, hi] {
            prop_assert!(alpha_eps_for(m) > 0.0 && alpha_eps_for(m) < 0.2, "alpha_eps_for({}) = {}", m, alpha_eps_for(m));
        }
    }

    #[test]
    fn slope_is_the_closed_form_of_definition_4(y in prop::collection::vec(-1e3..1e3_f64, 2..200)) {
        let k = slope(&y).unwrap();
        let reference = closed_form(&y);
        prop_assert!((k - reference).abs() <= 1e-9 * (1.0 + max_abs(&y)), "{} vs {}", k, reference);
    }

    #[test]
    fn slope_ignores_a_common_offset(y in prop::collection::vec(-1e3..1e3_f64, 2..200), c in -1e3..1e3_f64) {
        let shifted: Vec<f64> = y.iter().map(|v| v + c).collect();
        let (k, k_shifted) = (slope(&y).unwrap(), slope(&shifted).unwrap());
        prop_assert!((k - k_shifted).abs() <= 1e-12 * (1.0 + max_abs(&y) + c.abs()), "{} vs {}", k, k_shifted);
    }

    #[test]
    fn slope_flips_sign_on_reversal(y in prop::collection::vec(-1e3..1e3_f64, 2..200)) {
        let reversed: Vec<f64> = y.iter().rev().copied().collect();
        prop_assert_eq!(slope(&reversed).unwrap(), -slope(&y).unwrap());
    }

    #[test]
    fn slope_needs_two_values(y in prop::collection::vec(-1e3..1e3_f64, 0..2)) {
        prop_assert_eq!(slope(&y), None);
    }

    #[test]
    fn rising_averages_never_raise_alpha_m(
        config in config(),
        start in -600.0..600.0_f64,
        steps in prop::collection::vec(1e-3..50.0_f64, 1..60),
    ) {
        let n = steps.len() as u64 + 1;
        // Make the tick below a due check, in either cadence.
        let check_every = match config.check_every {
            CheckEvery::EnvSteps(_) => CheckEvery::EnvSteps(50),
            CheckEvery::Episodes(_) => CheckEvery::Episodes(n),
        };
        // Definition 4's slope (the padded one of the published code can fall on rising
        // averages: tests/scheduler.rs, `the_padded_slope_of_rising_averages_can_fall`).
        let slope = SlopeOver::Collected;
        let mut s = MoseacScheduler::new(MoseacConfig { check_every, slope, ..config }).unwrap();
        let mut average = start;
        s.on_episode_end(&episode(average));
        for step in &steps {
            average += step;
            s.on_episode_end(&episode(average));
        }
        let before = s.alpha_m();
        let changed = s.on_update_tick(&UpdateTick { env_steps: 50, episodes: n, gradient_steps: 0 });
        prop_assert!(!changed);
        prop_assert_eq!(s.alpha_m(), before);
        prop_assert_eq!(s.checks(), 1);
        prop_assert!(s.pending_averages().is_empty(), "a check over n >= 2 clears the averages");
    }

    #[test]
    fn falling_averages_always_raise_alpha_m(
        psi in 1e-6..0.5_f64,
        start in -600.0..600.0_f64,
        steps in prop::collection::vec(1e-3..50.0_f64, 1..60),
        by_episodes in any::<bool>(),
    ) {
        let n = steps.len() as u64 + 1;
        let check_every = if by_episodes { CheckEvery::Episodes(n) } else { CheckEvery::EnvSteps(50) };
        let mut s = MoseacScheduler::new(MoseacConfig { psi, check_every, ..MoseacConfig::default() }).unwrap();
        let mut average = start;
        s.on_episode_end(&episode(average));
        for step in &steps {
            average -= step;
            s.on_episode_end(&episode(average));
        }
        let changed = s.on_update_tick(&UpdateTick { env_steps: 50, episodes: n, gradient_steps: 50 });
        prop_assert!(changed);
        prop_assert_eq!(s.alpha_m(), 1.0 + psi);
        prop_assert_eq!(s.alpha_eps(), alpha_eps_for(1.0 + psi));
        prop_assert!(s.alpha_eps() < 0.1);
        prop_assert_eq!(s.raises(), 1);
        prop_assert!(s.pending_averages().is_empty());
    }

    #[test]
    fn shaped_reward_is_monotone_in_the_task_reward(
        alpha_m_init in 0.0..10.0_f64,
        t in 0.01..1.0_f64,
        a in -600.0..600.0_f64,
        b in -600.0..600.0_f64,
        published_form in any::<bool>(),
    ) {
        let form = if published_form { RewardForm::GainOnPenalty } else { RewardForm::Definition1 };
        let s = MoseacScheduler::new(MoseacConfig { alpha_m_init, form, ..MoseacConfig::default() }).unwrap();
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let r = |task_reward| s.reward(&RewardParts { task_reward, duration: t, elapsed: t, terminal: false });
        prop_assert!(r(lo) <= r(hi), "R({}) = {} > R({}) = {}", lo, r(lo), hi, r(hi));
        if alpha_m_init > 1e-3 && hi - lo > 1e-3 {
            prop_assert!(r(lo) < r(hi));
        }
        // Definition 2: R_tau = t_min / t in (0, 1]; the penalty inside or outside the gain.
        let penalty = if published_form { s.alpha_m() * s.alpha_eps() } else { s.alpha_eps() };
        let expected = s.alpha_m() * hi * (0.01 / t) - penalty;
        prop_assert!((r(hi) - expected).abs() <= 1e-12 * (1.0 + expected.abs()));
    }

    #[test]
    fn shaped_reward_at_t_min_is_alpha_m_r_t_minus_alpha_eps(
        alpha_m_init in 0.0..10.0_f64,
        t_min in 1e-3..0.5_f64,
        below in 0.0..1.0_f64,
        task_reward in -600.0..600.0_f64,
    ) {
        let s = MoseacScheduler::new(MoseacConfig { alpha_m_init, t_min, ..MoseacConfig::default() }).unwrap();
        let expected = s.alpha_m() * task_reward - s.alpha_eps();
        let at = |duration| s.reward(&RewardParts { task_reward, duration, elapsed: duration, terminal: false });
        prop_assert_eq!(at(t_min), expected);
        // A duration below t_min counts as t_min (R_tau is capped at 1).
        prop_assert_eq!(at(t_min * below), expected);
        // Terminal rewards pass through unscaled.
        let terminal = RewardParts { task_reward, duration: t_min, elapsed: t_min, terminal: true };
        prop_assert_eq!(s.reward(&terminal), task_reward);
    }
}
