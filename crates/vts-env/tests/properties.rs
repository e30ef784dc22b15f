//! Invariants of the physics that users rely on, checked on random actions and tasks.
//!
//! The oracle [`oracle_v1`] restates steps 2-4 of docs/env.md independently of the
//! crate, so that the path of a step can be rebuilt here and sampled.

use proptest::prelude::*;
use vts_core::{Action, Event, StepError, VtsEnv};
use vts_env::{Collision, EnvConfig, KinematicsEnv, Surface, Task, evaluation_tasks, limits};

/// Any finite `f64`, from subnormal to `f64::MAX`, both signs.
fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

/// Mostly in-range values, sometimes out of range, sometimes anything finite.
fn value(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![6 => lo..=hi, 2 => (3.0 * lo)..=(3.0 * hi), 1 => finite(), 1 => Just(0.0)]
}

fn action() -> impl Strategy<Value = Action> {
    (value(0.01, 1.0), value(-100.0, 100.0), value(-100.0, 100.0))
        .prop_map(|(t, fx, fy)| Action::new(t, vec![fx, fy]))
}

fn surface() -> impl Strategy<Value = Surface> {
    prop_oneof![
        Just(Surface::Sunny),
        Just(Surface::Rain),
        Just(Surface::Snow),
        Just(Surface::Ice),
        (0.0..1.0f64).prop_map(Surface::Mu),
    ]
}

fn collision() -> impl Strategy<Value = Collision> {
    prop_oneof![Just(Collision::Swept), Just(Collision::Endpoint)]
}

fn config() -> impl Strategy<Value = EnvConfig> {
    (surface(), collision()).prop_map(|(surface, collision)| EnvConfig {
        surface,
        collision,
        ..EnvConfig::default()
    })
}

/// A value log-uniform in `[lo, hi]` (both > 0), with each end itself drawn now and then.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => (lo.ln()..=hi.ln()).prop_map(move |l| l.exp().clamp(lo, hi)),
        1 => Just(lo),
        1 => Just(hi),
    ]
}

/// Any configuration [`EnvConfig::validate`] accepts, each value anywhere in its allowed range
/// (log-uniform from its smallest to its largest), the limits included.
fn any_valid_config() -> impl Strategy<Value = EnvConfig> {
    use limits::*;
    (
        (
            log_uniform(1e-3, MAX_WORLD_HALF_EXTENT),
            log_uniform(1e-9, 0.5),
            log_uniform(MIN_T_MIN, MAX_T_MAX),
            log_uniform(MIN_T_MIN, MAX_T_MAX),
        ),
        (
            log_uniform(MIN_MASS, MAX_MASS),
            prop_oneof![Just(0.0), log_uniform(1e-9, MAX_GRAVITY)],
            prop_oneof![Just(0.0), log_uniform(1e-9, MAX_MU)],
            log_uniform(1e-9, MAX_FORCE),
            log_uniform(1e-9, MAX_SPEED),
        ),
        collision(),
    )
        .prop_map(
            |((e, r, t1, t2), (mass, gravity, mu, max_force, max_speed), collision)| EnvConfig {
                world_half_extent: e,
                contact_radius: r * e,
                t_min: t1.min(t2),
                t_max: t1.max(t2),
                mass,
                gravity,
                surface: Surface::Mu(mu),
                max_force,
                max_speed,
                collision,
                ..EnvConfig::default()
            },
        )
}

/// Steps 2-4 of the contract: free velocity, Coulomb friction impulse, per-axis speed clamp.
/// `t` and `f` must already be clamped.
fn oracle_v1(cfg: &EnvConfig, v0: [f64; 2], t: f64, f: [f64; 2]) -> [f64; 2] {
    let vf = [v0[0] + f[0] / cfg.mass * t, v0[1] + f[1] / cfg.mass * t];
    let j = cfg.mu() * cfg.gravity * t;
    let s = vf[0].hypot(vf[1]);
    let k = if s > 0.0 { (1.0 - j / s).max(0.0) } else { 0.0 };
    [
        (vf[0] * k).clamp(-cfg.max_speed, cfg.max_speed),
        (vf[1] * k).clamp(-cfg.max_speed, cfg.max_speed),
    ]
}

/// The position on the constant-acceleration path from `x0` with velocities `v0` -> `v1` over `t`.
fn path_at(x0: [f64; 2], v0: [f64; 2], v1: [f64; 2], t: f64, s: f64) -> [f64; 2] {
    let a = [(v1[0] - v0[0]) / t, (v1[1] - v0[1]) / t];
    [
        x0[0] + v0[0] * s + a[0] * s * s / 2.0,
        x0[1] + v0[1] * s + a[1] * s * s / 2.0,
    ]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn kinetic(m: f64, v: [f64; 2]) -> f64 {
    0.5 * m * (v[0] * v[0] + v[1] * v[1])
}

/// A task with goal and obstacle in far corners, for tests about motion, not contacts.
fn open_task(agent: [f64; 2]) -> Task {
    Task {
        agent,
        goal: [0.95, 0.95],
        obstacle: [-0.95, 0.95],
    }
}

// 256 cases each by default; set PROPTEST_CASES for a longer run.
proptest! {
    /// For any finite actions, in range or not: the agent stays in the world, each velocity
    /// component within [-2, 2] m/s, every number finite, durations clamped, elapsed <= T.
    #[test]
    fn state_stays_in_bounds_for_any_finite_actions(
        cfg in config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..150),
    ) {
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset(seed);
        let e = cfg.world_half_extent;
        for (k, a) in actions.iter().enumerate() {
            if env.is_done() {
                env.reset(seed.wrapping_add(k as u64));
            }
            let s = env.step(a).unwrap();
            let [x, y] = env.position();
            let [vx, vy] = env.velocity();
            prop_assert!(x.abs() <= e && y.abs() <= e, "left the world: {x}, {y}");
            prop_assert!(vx.abs() <= cfg.max_speed && vy.abs() <= cfg.max_speed, "too fast: {vx}, {vy}");
            prop_assert!(s.obs.iter().all(|v| v.is_finite()), "{:?}", s.obs);
            prop_assert!(s.parts.task_reward.is_finite() && env.elapsed().is_finite());
            prop_assert!((cfg.t_min..=cfg.t_max).contains(&s.parts.duration));
            prop_assert!(s.obs[9].abs() <= cfg.max_force && s.obs[10].abs() <= cfg.max_force);
            prop_assert!(0.0 <= s.parts.elapsed && s.parts.elapsed <= s.parts.duration);
            prop_assert_eq!(s.terminated, matches!(s.event, Event::Goal | Event::Obstacle));
            prop_assert!(!(s.terminated && s.truncated));
        }
    }

    /// Over the whole range `EnvConfig::validate` allows, every key at once anywhere from its
    /// smallest to its largest value, any finite actions keep every observation, reward and
    /// elapsed time finite and the agent in the world: the limits are what make that so (a
    /// world of 9e307 m overflowed the task's draw, a mass of 1e-300 kg gave NaN).
    #[test]
    fn every_number_stays_finite_over_the_whole_allowed_range(
        cfg in any_valid_config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(
            (finite(), finite(), finite()).prop_map(|(t, fx, fy)| Action::new(t, vec![fx, fy])),
            1..40,
        ),
    ) {
        prop_assert!(cfg.validate().is_ok(), "{:?}", cfg.validate());
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        let (obs, task) = env.reset(seed);
        prop_assert!(obs.iter().all(|v| v.is_finite()), "{obs:?}");
        prop_assert!(task.validate(&cfg).is_ok());
        let e = cfg.world_half_extent;
        for (k, a) in actions.iter().enumerate() {
            if env.is_done() {
                env.reset(seed.wrapping_add(k as u64));
            }
            let s = env.step(a).unwrap();
            let [x, y] = env.position();
            prop_assert!(x.abs() <= e && y.abs() <= e, "left the world: {x}, {y}");
            prop_assert!(s.obs.iter().all(|v| v.is_finite()), "{:?}", s.obs);
            prop_assert!(s.parts.task_reward.is_finite(), "{}", s.parts.task_reward);
            prop_assert!(s.parts.elapsed.is_finite() && env.elapsed().is_finite());
        }
    }

    /// A NaN or infinite value anywhere in the action is an error, and the environment is exactly
    /// as it was (compared field by field through `PartialEq`).
    #[test]
    fn non_finite_actions_are_refused_and_change_nothing(
        seed in any::<u64>(),
        warmup in prop::collection::vec(action(), 0..20),
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        slot in 0usize..3,
        good in action(),
    ) {
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        env.reset(seed);
        for a in &warmup {
            if env.step(a).unwrap().done() {
                break;
            }
        }
        let before = env.clone();
        let mut a = good;
        match slot {
            0 => a.duration = bad,
            s => a.control[s - 1] = bad,
        }
        let result = env.step(&a);
        if before.is_done() {
            prop_assert_eq!(result, Err(StepError::EpisodeOver));
        } else {
            let is_non_finite = matches!(result, Err(StepError::NonFinite { .. }));
            prop_assert!(is_non_finite, "{:?}", result);
        }
        prop_assert_eq!(env, before);
    }

    /// Static friction: from rest, a force with |F| <= mu m g leaves the agent where it is.
    /// (The force is kept a hair, 1e-9 relative, inside the friction cone so that rounding of
    /// |F| T / m against mu g T cannot decide the case.)
    #[test]
    fn weak_push_from_rest_does_not_move(
        surface in surface(),
        angle in 0.0..std::f64::consts::TAU,
        fraction in 0.0..=(1.0 - 1e-9),
        t in 0.01..=1.0f64,
        agent in (-0.9..0.9f64, -0.9..0.9f64),
    ) {
        let cfg = EnvConfig { surface, ..EnvConfig::default() };
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset_to(open_task([agent.0, agent.1]));
        let f = fraction * cfg.mu() * cfg.mass * cfg.gravity;
        let s = env.step(&Action::new(t, vec![f * angle.cos(), f * angle.sin()])).unwrap();
        prop_assert_eq!(env.velocity(), [0.0, 0.0]);
        prop_assert_eq!(env.position(), [agent.0, agent.1]);
        prop_assert_eq!(s.event, Event::None);
    }

    /// Friction only takes energy away. With v_free = v0 + F T / m, the contract gives
    /// v1 = k v_free with 0 <= k <= 1 and then clamps each component towards 0, so
    /// |v1| <= |v_free|, i.e. KE1 <= KE0 + W_F, where W_F = F . (v0 + v_free) T / 2 is the work F
    /// would do over the step without friction (KE0 + W_F = m |v_free|^2 / 2 exactly). Friction
    /// also never reverses motion: each component of v1 has the sign of v_free's, or is 0.
    /// Checked on steps that are not terminal (a wall stop sets v1 = 0, which satisfies both);
    /// the tolerance, 1e-9 J, covers rounding only.
    #[test]
    fn friction_never_adds_energy(
        cfg in config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..40),
    ) {
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset(seed);
        for a in &actions {
            let v0 = env.velocity();
            let s = env.step(a).unwrap();
            let (t, f) = (s.parts.duration, [s.obs[9], s.obs[10]]);
            if !s.terminated {
                let v1 = env.velocity();
                let vf = [v0[0] + f[0] / cfg.mass * t, v0[1] + f[1] / cfg.mass * t];
                let work = (f[0] * (v0[0] + vf[0]) + f[1] * (v0[1] + vf[1])) * t / 2.0;
                let (ke0, ke1) = (kinetic(cfg.mass, v0), kinetic(cfg.mass, v1));
                prop_assert!(ke1 <= ke0 + work + 1e-9, "KE {ke0} -> {ke1}, work of F {work}");
                prop_assert!(v1[0] * vf[0] >= 0.0 && v1[1] * vf[1] >= 0.0, "reversed: {vf:?} -> {v1:?}");
            }
            if s.done() {
                break;
            }
        }
    }

    /// Without an event the step follows the contract exactly: v1 from the friction rule and
    /// x(T) - x0 = (v0 + v1) T / 2 (the paper's D_aim); and, under `swept`, no point of the path
    /// (sampled at 257 times) came within r of the goal or the obstacle.
    #[test]
    fn eventless_steps_follow_the_contract(
        cfg in config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..40),
    ) {
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset(seed);
        let task = *env.task();
        for a in &actions {
            let (x0, v0) = (env.position(), env.velocity());
            let s = env.step(a).unwrap();
            if s.event == Event::None {
                let (t, f) = (s.parts.duration, [s.obs[9], s.obs[10]]);
                let (x1, v1) = (env.position(), env.velocity());
                let expect_v1 = oracle_v1(&cfg, v0, t, f);
                prop_assert!(dist(v1, expect_v1) <= 1e-12, "{v1:?} vs {expect_v1:?}");
                for i in 0..2 {
                    let d = (v0[i] + v1[i]) * t / 2.0;
                    prop_assert!((x1[i] - x0[i] - d).abs() <= 1e-12, "axis {i}: {} vs {d}", x1[i] - x0[i]);
                }
                prop_assert_eq!(s.parts.elapsed, t);
                if cfg.collision == Collision::Swept {
                    for k in 0..=256 {
                        let p = path_at(x0, v0, v1, t, t * k as f64 / 256.0);
                        prop_assert!(dist(p, task.goal) > cfg.contact_radius - 1e-9);
                        prop_assert!(dist(p, task.obstacle) > cfg.contact_radius - 1e-9);
                    }
                }
            }
            if s.done() {
                break;
            }
        }
    }

    /// R_t is measured from the episode's start (spec, step 7): at every non-terminal step it is
    /// the start-to-goal distance at reset minus the distance after the step, so it is the
    /// progress since the episode began, not over the last step; terminal steps give +-500.
    #[test]
    fn task_reward_is_progress_since_the_episode_began(
        cfg in config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..150),
    ) {
        let mut env = KinematicsEnv::new(cfg).unwrap();
        env.reset(seed);
        let mut origin = dist(env.task().agent, env.task().goal);
        for (k, a) in actions.iter().enumerate() {
            if env.is_done() {
                env.reset(seed.wrapping_add(k as u64));
                origin = dist(env.task().agent, env.task().goal);
            }
            let s = env.step(a).unwrap();
            match s.event {
                Event::Goal => prop_assert_eq!(s.parts.task_reward, 500.0),
                Event::Obstacle => prop_assert_eq!(s.parts.task_reward, -500.0),
                Event::None | Event::Wall => {
                    let expect = origin - dist(env.position(), env.task().goal);
                    prop_assert!(
                        (s.parts.task_reward - expect).abs() <= 1e-12,
                        "step {}: R_t {} vs D_origin - D_goal {}", env.steps(), s.parts.task_reward, expect
                    );
                }
            }
        }
    }

    /// A copy of the environment taken mid-episode through serde (as a checkpoint takes it) keeps
    /// D_origin: it gives the same R_t as the original for every later step.
    #[test]
    fn restored_mid_episode_keeps_the_origin_distance(
        seed in any::<u64>(),
        before in prop::collection::vec(action(), 1..30),
        after in prop::collection::vec(action(), 1..30),
    ) {
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        env.reset(seed);
        for a in &before {
            if env.is_done() {
                break;
            }
            env.step(a).unwrap();
        }
        let mut back: KinematicsEnv = toml::from_str(&toml::to_string(&env).unwrap()).unwrap();
        let origin = dist(env.task().agent, env.task().goal);
        for a in &after {
            if env.is_done() {
                break;
            }
            let (s, t) = (env.step(a).unwrap(), back.step(a).unwrap());
            prop_assert_eq!(s.parts.task_reward.to_bits(), t.parts.task_reward.to_bits());
            if !s.terminated {
                prop_assert!((t.parts.task_reward - (origin - dist(back.position(), back.task().goal))).abs() <= 1e-12);
            }
        }
    }

    /// Under `swept`, a terminal step ends at the first contact: the agent is r from what it hit,
    /// and no earlier sampled point of the path was within r of the goal or the obstacle.
    #[test]
    fn terminal_steps_end_at_the_first_contact(
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..100),
    ) {
        let cfg = EnvConfig::default();
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset(seed);
        let task = *env.task();
        let r = cfg.contact_radius;
        for a in &actions {
            let (x0, v0) = (env.position(), env.velocity());
            let s = env.step(a).unwrap();
            if s.terminated {
                let target = if s.event == Event::Goal { task.goal } else { task.obstacle };
                let d = dist(env.position(), target);
                prop_assert!((d - r).abs() <= 1e-9, "ended {d} from the {:?}", s.event);
                let (t, f) = (s.parts.duration, [s.obs[9], s.obs[10]]);
                let v1 = oracle_v1(&cfg, v0, t, f);
                let te = s.parts.elapsed;
                for k in 0..256 {
                    let p = path_at(x0, v0, v1, t, (te - 1e-9).max(0.0) * k as f64 / 256.0);
                    prop_assert!(dist(p, task.goal) > r - 1e-9 && dist(p, task.obstacle) > r - 1e-9);
                }
                // The position and velocity are the path's at the event time (spec, step 6).
                let p = path_at(x0, v0, v1, t, te);
                prop_assert!(dist(p, env.position()) <= 1e-9, "{p:?} against {:?}", env.position());
                let v = env.velocity();
                for i in 0..2 {
                    let expected = v0[i] + (v1[i] - v0[i]) * te / t;
                    prop_assert!((v[i] - expected).abs() <= 1e-9, "velocity {v:?}, the path's {expected} on axis {i}");
                }
                break;
            }
            if s.done() {
                break;
            }
        }
    }

    /// Under `swept`, a wall stop (spec, step 6) leaves the agent on the wall at the point where
    /// its path first leaves the world, at rest, after the whole step; no sampled point of the
    /// path before the crossing is outside the world or in contact.
    #[test]
    fn a_wall_stop_is_at_the_crossing_point_of_the_path(
        cfg in config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..60),
    ) {
        let cfg = EnvConfig { collision: Collision::Swept, ..cfg };
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        env.reset(seed);
        let task = *env.task();
        let (e, r) = (cfg.world_half_extent, cfg.contact_radius);
        for a in &actions {
            let (x0, v0) = (env.position(), env.velocity());
            let s = env.step(a).unwrap();
            if s.event == Event::Wall {
                let p = env.position();
                prop_assert!(p[0].abs() == e || p[1].abs() == e, "not on the wall: {p:?}");
                prop_assert_eq!(env.velocity(), [0.0, 0.0]);
                prop_assert_eq!(s.parts.elapsed, s.parts.duration);
                // Where the path is on the wall, up to its first sampled time strictly outside
                // the world (the end if none): the stop must be at one of those points. (Near
                // a graze the crossing time is ill-conditioned, so the test asks for a point of
                // the path on the wall, not for one time.)
                let (t, f) = (s.parts.duration, [s.obs[9], s.obs[10]]);
                let v1 = oracle_v1(&cfg, v0, t, f);
                let h = t / 4096.0;
                let at = |k: usize| path_at(x0, v0, v1, t, k as f64 * h);
                let out = |q: [f64; 2]| q[0].abs() > e + 1e-12 || q[1].abs() > e + 1e-12;
                let on_wall = |q: [f64; 2]| q[0].abs() >= e - 1e-6 || q[1].abs() >= e - 1e-6;
                let last = (0..=4096).find(|&k| out(at(k))).unwrap_or(4096);
                // Two grid steps at the fastest the path can go (2 m/s on each axis).
                let near = 1e-6 + 2.0 * 2.0 * std::f64::consts::SQRT_2 * h;
                let stop = (0..=last).find(|&k| on_wall(at(k)) && dist(at(k), p) <= near);
                prop_assert!(stop.is_some(), "stopped at {p:?}, not where the path meets the wall before {:?}", at(last));
                // Before the stop the path is inside the world and in contact with nothing.
                for k in 0..stop.unwrap().saturating_sub(1) {
                    let q = at(k);
                    prop_assert!(q[0].abs() <= e + 1e-6 && q[1].abs() <= e + 1e-6, "{q:?}");
                    prop_assert!(dist(q, task.goal) > r - 1e-6 && dist(q, task.obstacle) > r - 1e-6);
                }
            }
            if s.done() {
                break;
            }
        }
    }

    /// A step whose path crosses the obstacle while both its ends are clear of it terminates with
    /// -500 under `swept`, and is missed under `endpoint` (the published code's check).
    #[test]
    fn swept_catches_what_endpoint_misses(
        offset in (-0.2..0.2f64, -0.2..0.2f64),
        angle in 0.0..std::f64::consts::TAU,
        t in 0.4..=1.0f64,
        along in 0.3..0.7f64,
        across in -0.9..0.9f64,
    ) {
        let cfg = EnvConfig::default();
        let r = cfg.contact_radius;
        let (c, s) = (angle.cos(), angle.sin());
        // From rest the path is a straight segment of displacement v1 T / 2 (at most 1.42 m);
        // centring it near the origin keeps it inside the world.
        let v1 = oracle_v1(&cfg, [0.0, 0.0], t, [100.0 * c, 100.0 * s]);
        let disp = [v1[0] * t / 2.0, v1[1] * t / 2.0];
        let x0 = [offset.0 - disp[0] / 2.0, offset.1 - disp[1] / 2.0];
        let end = [x0[0] + disp[0], x0[1] + disp[1]];
        let len = dist(x0, end);
        prop_assume!(len * along.min(1.0 - along) > 1.05 * r);
        let (ux, uy) = ((end[0] - x0[0]) / len, (end[1] - x0[1]) / len);
        let obstacle = [
            x0[0] + ux * len * along - uy * across * r,
            x0[1] + uy * len * along + ux * across * r,
        ];
        let goal = [x0[0] - 0.1 * ux, x0[1] - 0.1 * uy];
        let task = Task { agent: x0, goal, obstacle };
        prop_assert!(dist(x0, obstacle) > r && dist(end, obstacle) > r);
        let push = Action::new(t, vec![100.0 * c, 100.0 * s]);

        let mut swept = KinematicsEnv::new(cfg.clone()).unwrap();
        swept.reset_to(task);
        let step = swept.step(&push).unwrap();
        prop_assert_eq!(step.event, Event::Obstacle);
        prop_assert!(step.terminated && step.parts.terminal);
        prop_assert_eq!(step.parts.task_reward, -500.0);
        prop_assert!(step.parts.elapsed < t);

        let mut endpoint = KinematicsEnv::new(EnvConfig { collision: Collision::Endpoint, ..cfg }).unwrap();
        endpoint.reset_to(task);
        let step = endpoint.step(&push).unwrap();
        prop_assert_eq!(step.event, Event::None);
        prop_assert!(!step.terminated);
    }

    /// The same seed and actions give the same tasks and the same trajectories, bit for bit.
    #[test]
    fn same_seed_same_trajectory(
        cfg in config(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action(), 1..60),
    ) {
        let mut a = KinematicsEnv::new(cfg.clone()).unwrap();
        let mut b = KinematicsEnv::new(cfg).unwrap();
        prop_assert_eq!(a.reset(seed), b.reset(seed));
        for act in &actions {
            let sa = a.step(act);
            prop_assert_eq!(&sa, &b.step(act));
            if sa.is_ok_and(|s| s.done()) {
                break;
            }
        }
    }

    /// Different seeds draw different tasks.
    #[test]
    fn different_seeds_different_tasks(s1 in any::<u64>(), s2 in any::<u64>()) {
        prop_assume!(s1 != s2);
        let mut env = KinematicsEnv::new(EnvConfig::default()).unwrap();
        let (_, t1) = env.reset(s1);
        let (_, t2) = env.reset(s2);
        prop_assert_ne!(t1, t2);
    }

    /// The evaluation set is the same on every call with the same seed, and its tasks are valid
    /// and clear of each other.
    #[test]
    fn evaluation_set_is_reproducible(seed in any::<u64>(), n in 0usize..64) {
        let cfg = EnvConfig::default();
        let tasks = evaluation_tasks(seed, n, &cfg);
        prop_assert_eq!(tasks.len(), n);
        prop_assert_eq!(&tasks, &evaluation_tasks(seed, n, &cfg));
        prop_assert_eq!(&tasks[..], &evaluation_tasks(seed, n + 5, &cfg)[..n]);
        for t in &tasks {
            prop_assert!(t.validate(&cfg).is_ok());
            prop_assert!(dist(t.agent, t.goal) > cfg.contact_radius);
            prop_assert!(dist(t.agent, t.obstacle) > cfg.contact_radius);
            prop_assert!(dist(t.goal, t.obstacle) > cfg.contact_radius);
        }
    }
}

/// Resets draw from the seed alone, not from the history of the environment.
#[test]
fn reset_depends_only_on_the_seed() {
    let mut a = KinematicsEnv::new(EnvConfig::default()).unwrap();
    let mut b = KinematicsEnv::new(EnvConfig::default()).unwrap();
    a.reset(1);
    a.step(&Action::new(0.5, vec![50.0, 50.0])).unwrap();
    assert_eq!(a.reset(9), b.reset(9));
}
