//! Plans and what they do: a [`Plan`] is a few actions fixed in advance, and [`rollout`] plays
//! one through the real `KinematicsEnv::step`, so that whatever the search finds is a plan the
//! environment itself accepts.

use serde::{Deserialize, Serialize};
use vts_core::{Action, Event, VtsEnv};
use vts_env::{KinematicsEnv, Task};

/// One action of a plan: a force held for a duration, as `vts_core::Action` takes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanAction {
    /// How long the force is held, in seconds (the environment clamps it to `[t_min, t_max]`).
    pub duration: f64,
    /// The force (x, y), in newtons (the environment clamps each component to `max_force`).
    pub force: [f64; 2],
}

/// A sequence of actions fixed before the episode starts: the open-loop controls the search
/// optimises.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Plan {
    /// The actions, in order.
    pub actions: Vec<PlanAction>,
}

/// How a plan's episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The path came within the contact radius of the goal.
    Goal,
    /// The path came within the contact radius of the obstacle.
    Crash,
    /// The plan's actions ran out (or the step limit came) before either.
    Short,
}

/// What playing a plan did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rollout {
    /// How the episode ended.
    pub ending: Ending,
    /// The episode's time in seconds, as `vts eval` counts it: the sum of the steps' elapsed
    /// times, the last one up to its event.
    pub time_s: f64,
    /// The number of actions taken (the paper's energy): fewer than the plan's when the goal or
    /// the obstacle ended the episode early.
    pub actions: usize,
    /// The closest the path came to the goal's centre, in metres (at most the contact radius
    /// when the goal was reached). Along the path of each plain step (its parabola, sampled);
    /// along the straight line to where a wall stopped the agent or the obstacle ended it.
    pub closest_m: f64,
}

/// The samples per step at which the closest approach to the goal is measured.
const SAMPLES: usize = 16;

/// Plays `plan` on `task` with `env` (reset to the task first) through `KinematicsEnv::step`.
///
/// Actions are passed as they are; the environment clamps them as its contract says. An empty
/// plan ends [`Ending::Short`] at time 0.
///
/// # Panics
///
/// If the task is not inside the environment's world, or an action holds a NaN or infinite
/// value (the step refuses them, docs/env.md): a search's plans never do.
pub fn rollout(env: &mut KinematicsEnv, task: &Task, plan: &Plan) -> Rollout {
    env.reset_to(*task);
    let goal = task.goal;
    let dist = |p: [f64; 2]| (p[0] - goal[0]).hypot(p[1] - goal[1]);
    let mut closest = dist(task.agent);
    let mut ending = Ending::Short;
    let mut control = vec![0.0; 2];
    for a in &plan.actions {
        let (x0, v0) = (env.position(), env.velocity());
        control.copy_from_slice(&a.force);
        let action = Action {
            duration: a.duration,
            control,
        };
        let step = env
            .step(&action)
            .expect("a plan's actions are finite and the episode is running");
        control = action.control;
        let x1 = env.position();
        match step.event {
            Event::None => {
                // The plain step's path is x0 + v0 t + (v1 - v0) t^2 / (2 T) (contract, step 5).
                let (t, v1) = (step.parts.duration, env.velocity());
                for k in 1..=SAMPLES {
                    let s = t * k as f64 / SAMPLES as f64;
                    let h = s * s / (2.0 * t);
                    let p = [
                        x0[0] + v0[0] * s + (v1[0] - v0[0]) * h,
                        x0[1] + v0[1] * s + (v1[1] - v0[1]) * h,
                    ];
                    closest = closest.min(dist(p));
                }
            }
            Event::Wall | Event::Obstacle => {
                closest = closest.min(segment_distance(x0, x1, goal));
            }
            Event::Goal => closest = closest.min(dist(x1)),
        }
        match step.event {
            Event::Goal => ending = Ending::Goal,
            Event::Obstacle => ending = Ending::Crash,
            Event::None | Event::Wall => {}
        }
        if env.is_done() {
            break;
        }
    }
    Rollout {
        ending,
        time_s: env.elapsed(),
        actions: env.steps() as usize,
        closest_m: closest,
    }
}

/// The distance from `p` to the segment from `a` to `b`.
fn segment_distance(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ux * ux + uy * uy;
    let s = if len2 > 0.0 {
        (((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a[0] + s * ux - p[0]).hypot(a[1] + s * uy - p[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use vts_env::EnvConfig;

    fn env() -> KinematicsEnv {
        KinematicsEnv::new(EnvConfig::default()).unwrap()
    }

    fn plan(actions: &[(f64, f64, f64)]) -> Plan {
        Plan {
            actions: actions
                .iter()
                .map(|&(duration, fx, fy)| PlanAction {
                    duration,
                    force: [fx, fy],
                })
                .collect(),
        }
    }

    #[test]
    fn a_push_straight_at_the_goal_reaches_it_mid_step() {
        let task = Task {
            agent: [-0.5, 0.0],
            goal: [0.0, 0.0],
            obstacle: [0.0, 0.9],
        };
        let r = rollout(
            &mut env(),
            &task,
            &plan(&[(1.0, 100.0, 0.0), (1.0, 0.0, 0.0)]),
        );
        assert_eq!((r.ending, r.actions), (Ending::Goal, 1));
        assert!(r.time_s < 1.0 && r.closest_m <= 0.05 + 1e-9, "{r:?}");
    }

    #[test]
    fn a_crash_and_a_short_plan_are_told_apart() {
        let task = Task {
            agent: [-0.6, 0.0],
            goal: [0.6, 0.0],
            obstacle: [0.0, 0.0],
        };
        let crash = rollout(&mut env(), &task, &plan(&[(0.8, 100.0, 0.0)]));
        assert_eq!(crash.ending, Ending::Crash);
        let short = rollout(&mut env(), &task, &plan(&[(0.3, 0.0, 100.0)]));
        assert_eq!((short.ending, short.actions), (Ending::Short, 1));
        assert!((short.time_s - 0.3).abs() < 1e-15);
        // It moved sideways, away from the goal: the start was the closest point.
        assert!((short.closest_m - 1.2).abs() < 1e-12, "{short:?}");
        let empty = rollout(&mut env(), &task, &Plan::default());
        assert_eq!(
            (empty.ending, empty.actions, empty.time_s),
            (Ending::Short, 0, 0.0)
        );
    }

    #[test]
    fn the_closest_approach_is_measured_along_the_path_not_at_its_ends() {
        // One long step passes the goal's side and ends beyond it.
        let task = Task {
            agent: [-0.8, 0.1],
            goal: [0.0, 0.0],
            obstacle: [0.9, 0.9],
        };
        let r = rollout(&mut env(), &task, &plan(&[(1.0, 100.0, 0.0)]));
        assert_eq!(r.ending, Ending::Short);
        let end = env_after(&task, &plan(&[(1.0, 100.0, 0.0)]));
        assert!(end[0] > 0.0, "the step ends past the goal: {end:?}");
        assert!((r.closest_m - 0.1).abs() < 0.01, "{r:?}");
    }

    fn env_after(task: &Task, p: &Plan) -> [f64; 2] {
        let mut e = env();
        rollout(&mut e, task, p);
        e.position()
    }

    #[test]
    fn segment_distance_clamps_to_the_ends() {
        assert_eq!(segment_distance([0.0, 0.0], [1.0, 0.0], [0.5, 2.0]), 2.0);
        assert_eq!(segment_distance([0.0, 0.0], [1.0, 0.0], [4.0, 4.0]), 5.0);
        assert_eq!(segment_distance([1.0, 1.0], [1.0, 1.0], [4.0, 5.0]), 5.0);
    }
}
