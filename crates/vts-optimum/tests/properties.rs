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
