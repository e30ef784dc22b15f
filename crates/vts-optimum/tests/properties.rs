//! The invariant the report relies on: the lower bound is never above the time of a plan that
//! reaches the goal, for random tasks, surfaces, contact tests and plans; the same for the
//! bound on the number of actions; and the search's plans respect both.

use proptest::prelude::*;
use vts_env::{Collision, EnvConfig, KinematicsEnv, Surface, Task};
use vts_optimum::{
    Ending, Plan, PlanAction, SearchConfig, fewest_actions_bound, lower_bound, optimum, rollout,
};

fn point() -> impl Strategy<Value = [f64; 2]> {
    [-1.0..=1.0f64, -1.0..=1.0f64]
}

fn task() -> impl Strategy<Value = Task> {
    (point(), point(), point()).prop_map(|(agent, goal, obstacle)| Task {
        agent,
        goal,
        obstacle,
    })
}

/// A task whose goal is often near the start, so that more random plans reach it.
fn near_task() -> impl Strategy<Value = Task> {
    let offset = [-0.7..=0.7f64, -0.7..=0.7f64];
    prop_oneof![
        task(),
        (point(), offset, point()).prop_map(|(agent, d, obstacle)| Task {
            agent,
            goal: [
                (agent[0] + d[0]).clamp(-1.0, 1.0),
                (agent[1] + d[1]).clamp(-1.0, 1.0)
            ],
            obstacle,
        }),
    ]
}

fn config() -> impl Strategy<Value = EnvConfig> {
    let surface = prop_oneof![
        Just(Surface::Ice),
        Just(Surface::Sunny),
        Just(Surface::Mu(0.0)),
        (0.0..0.8f64).prop_map(Surface::Mu),
    ];
    let collision = prop_oneof![Just(Collision::Swept), Just(Collision::Endpoint)];
    (surface, collision).prop_map(|(surface, collision)| EnvConfig {
        surface,
        collision,
        ..EnvConfig::default()
    })
}

/// A plan of 1 to 4 actions aimed roughly at the goal (so that many reach it): each action's
/// force is the direction to the goal from the start, turned by up to `spread` radians, at a
/// random strength, sometimes full on both axes.
fn plan(task: &Task) -> impl Strategy<Value = Plan> + use<> {
    let (dx, dy) = (task.goal[0] - task.agent[0], task.goal[1] - task.agent[1]);
    let heading = dy.atan2(dx);
    let action = (0.01..=1.0f64, -0.6..=0.6f64, 0.3..=1.5f64, any::<bool>()).prop_map(
        move |(duration, turn, strength, full)| {
            let (s, c) = (heading + turn).sin_cos();
            let f = if full {
                [100.0 * c.signum(), 100.0 * s.signum()]
            } else {
                [100.0 * strength * c, 100.0 * strength * s]
            };
            PlanAction { duration, force: f }
        },
    );
    prop::collection::vec(action, 1..=4).prop_map(|actions| Plan { actions })
}

fn task_and_plan() -> impl Strategy<Value = (Task, Plan)> {
    near_task().prop_flat_map(|t| (Just(t), plan(&t)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    #[test]
    fn no_plan_reaches_the_goal_sooner_than_the_bound((t, p) in task_and_plan(), cfg in config()) {
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        let r = rollout(&mut env, &t, &p);
        if r.ending == Ending::Goal {
            let lb = lower_bound(&t, &cfg);
            prop_assert!(r.time_s >= lb - 1e-9, "{r:?} beats the bound {lb}");
            let k = fewest_actions_bound(&t, &cfg).expect("the agent moved, so it can");
            prop_assert!(r.actions >= k, "{r:?} takes fewer actions than the bound {k}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn the_searched_plan_is_never_quicker_than_the_bound(t in task()) {
        let cfg = EnvConfig::default();
        let search = SearchConfig { max_actions: 2, iterations_per_action: 60, random_starts: 0, seed: 1 };
        let o = optimum(&t, &cfg, &search);
        if let Some(best) = &o.best {
            prop_assert!(best.time_s >= o.lower_bound_s - 1e-9, "{o:?}");
            prop_assert!(o.fewest_actions >= o.actions_bound, "{o:?}");
        }
    }
}

/// The plan that attains the bound where it is exact: full force on the axes the goal lies
/// along, first for the time the speed takes to reach its cap (split into equal actions no
/// longer than `t_max`: within one step the acceleration is `(v1 - v0) / T`, so a step longer
/// than the ramp would accelerate less), then cruising at the cap.
fn bang_bang(cfg: &EnvConfig, signs: [f64; 2]) -> Plan {
    let diagonal = signs[0] != 0.0 && signs[1] != 0.0;
    // Per axis, friction takes mu g / sqrt(2) of each axis' push on the diagonal (docs/env.md's
    // impulse against the free velocity).
    let friction = if diagonal {
        cfg.mu() * cfg.gravity / std::f64::consts::SQRT_2
    } else {
        cfg.mu() * cfg.gravity
    };
    let ramp = cfg.max_speed / (cfg.max_force / cfg.mass - friction);
    let pieces = (ramp / cfg.t_max).ceil().max(1.0);
    let force = [cfg.max_force * signs[0], cfg.max_force * signs[1]];
    let push = PlanAction {
        duration: ramp / pieces,
        force,
    };
    let cruise = PlanAction {
        duration: cfg.t_max,
        force,
    };
    Plan {
        actions: std::iter::repeat_n(push, pieces as usize)
            .chain(std::iter::repeat_n(cruise, 4))
            .collect(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2_000))]

    /// The bound is not only never beaten but met where the argument says it is exact: along an
    /// axis without friction, and on a diagonal with any friction that lets the agent move. A
    /// bound that was too low (zero, say) fails this.
    #[test]
    fn full_force_meets_the_bound_where_it_is_exact(
        agent in point(),
        axis in 0usize..8,
        frac in 0.0..=1.0f64,
        mu in 0.0..=0.6f64,
    ) {
        // Four axis directions (frictionless) and four diagonals (with friction mu).
        let signs = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0],
                     [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]][axis];
        let diagonal = axis >= 4;
        let cfg = EnvConfig {
            surface: Surface::Mu(if diagonal { mu } else { 0.0 }),
            ..EnvConfig::default()
        };
        // The goal `frac` of the way from just beyond the contact radius to the wall ahead.
        let room = (0..2)
            .filter(|&i| signs[i] != 0.0)
            .map(|i| cfg.world_half_extent - signs[i] * agent[i])
            .fold(f64::INFINITY, f64::min);
        let (near, far) = (1.2 * cfg.contact_radius, if diagonal { room * std::f64::consts::SQRT_2 } else { room });
        prop_assume!(far > near);
        let step = (near + frac * (far - near)) / if diagonal { std::f64::consts::SQRT_2 } else { 1.0 };
        let goal = [agent[0] + signs[0] * step, agent[1] + signs[1] * step];
        // The obstacle in the corner farthest from the segment, never near the path.
        let obstacle = [[-0.95, -0.95], [-0.95, 0.95], [0.95, -0.95], [0.95, 0.95]]
            .into_iter()
            .max_by(|a, b| segment_distance(*a, agent, goal).total_cmp(&segment_distance(*b, agent, goal)))
            .unwrap();
        prop_assume!(segment_distance(obstacle, agent, goal) > 2.0 * cfg.contact_radius);
        let t = Task { agent, goal, obstacle };
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        let r = rollout(&mut env, &t, &bang_bang(&cfg, signs));
        let lb = lower_bound(&t, &cfg);
        prop_assert_eq!(r.ending, Ending::Goal, "{:?}", r);
        prop_assert!((r.time_s - lb).abs() < 1e-6, "{r:?} against the bound {lb}");
    }
}

/// The distance from `p` to the segment from `a` to `b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let s = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1])).clamp(0.0, 1.0);
    (ap[0] - s * ab[0]).hypot(ap[1] - s * ab[1])
}
