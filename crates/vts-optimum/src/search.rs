//! The direct search for the best plan: for each number of actions k = 1..=K, Nelder-Mead
//! (argmin) over the 3k numbers of a plan from several deterministic starts, every candidate
//! played through [`rollout`] (docs/optimum.md, "The best plan").

use std::cell::{Cell, RefCell};

use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};
use vts_env::{EnvConfig, KinematicsEnv, Task};

use crate::bound::{fewest_actions_bound, lower_bound};
use crate::plan::{Ending, Plan, PlanAction, rollout};

/// The objective of a plan that misses the goal: this plus its closest approach, in metres.
/// Above any plan's time (at most `max_actions * t_max` seconds), so any plan that reaches the
/// goal is better than any that does not, and a closer miss is better than a wider one.
const MISS: f64 = 1_000.0;
/// The objective of a plan that hits the obstacle: this plus its closest approach to the goal,
/// so a crash is worse than any miss.
const CRASH: f64 = 2_000.0;
/// The side of the starting simplex, in the normalised units of a plan's numbers (a duration's
/// range and a force's range are one unit each).
const STEP: f64 = 0.15;
/// The smaller simplex of the last restart, from the best plan found.
const POLISH_STEP: f64 = 0.03;
/// Nelder-Mead stops when the spread (sample SD) of its simplex's objectives falls below this,
/// in seconds.
const TOLERANCE: f64 = 1e-10;
/// Plans of more actions replace the best of fewer only when quicker by more than this, in
/// seconds, so that the plan reported takes the fewest actions among equally quick ones.
const TIE: f64 = 1e-9;

/// How hard the search tries. The defaults search plans of up to 4 actions, all 300 evaluation
/// tasks within a minute on one core (docs/optimum.md, "On the 300 evaluation tasks").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    /// The most actions a plan may have (K, at least 1): plans of 1..=K actions are searched.
    pub max_actions: usize,
    /// Nelder-Mead iterations per start, per action of the plan (iterations, not evaluations).
    pub iterations_per_action: u64,
    /// Pseudo-random starts per number of actions, besides the structured ones.
    pub random_starts: usize,
    /// The seed of the pseudo-random starts (with the task's coordinates, so that a task's
    /// result does not depend on where it sits in a list).
    pub seed: u64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            max_actions: 4,
            iterations_per_action: 300,
            random_starts: 4,
            seed: 0,
        }
    }
}

/// A plan that reaches the goal, with what it costs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Found {
    /// The plan, cut to the actions it takes (the goal may end it before its last action).
    pub plan: Plan,
    /// The time to the goal, in seconds, as `vts eval` counts it.
    pub time_s: f64,
    /// The number of actions taken.
    pub actions: usize,
}

/// The optimum of one task, as far as the bound and the search tell it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Optimum {
    /// The closed-form [`lower_bound`] on the time to the goal, in seconds.
    pub lower_bound_s: f64,
    /// The closed-form [`fewest_actions_bound`]; `None` when the agent cannot move.
    pub actions_bound: Option<usize>,
    /// The shortest plan found among plans of at most `max_actions` actions; `None` when no
    /// plan found reached the goal.
    pub best: Option<Found>,
    /// For each k = 1..=K (index k - 1), the shortest plan found among plans of at most k
    /// actions; never longer as k grows.
    pub by_actions: Vec<Option<Found>>,
    /// The fewest actions of any plan the search saw reach the goal; `None` when none did.
    pub fewest_actions: Option<usize>,
    /// The plans played in all.
    pub evaluations: u64,
}

impl Optimum {
    /// Whether the search found a plan that reaches the goal.
    pub fn found(&self) -> bool {
        self.best.is_some()
    }

    /// Whether the best plan is provably optimal in time: its time equals the lower bound (to
    /// `tol` seconds).
    pub fn time_exact(&self, tol: f64) -> bool {
        self.best
            .as_ref()
            .is_some_and(|b| b.time_s - self.lower_bound_s <= tol)
    }
}

/// The objective of one number of actions, as argmin calls it: plays a plan and scores it.
struct Objective<'a> {
    env: RefCell<KinematicsEnv>,
    task: &'a Task,
    config: &'a EnvConfig,
    evaluations: Cell<u64>,
    /// The fewest actions of any plan seen reaching the goal.
    fewest: Cell<Option<usize>>,
}

impl Objective<'_> {
    /// The plan a vector of normalised numbers stands for: per action `(u_t, u_x, u_y)`, the
    /// duration `t_min + u_t (t_max - t_min)` and the force `u * max_force`, each clamped to its
    /// range, so the search may wander outside and the environment sees what it would clamp to.
    fn plan(&self, z: &[f64]) -> Plan {
        let c = self.config;
        Plan {
            actions: z
                .chunks_exact(3)
                .map(|a| PlanAction {
                    duration: c.t_min + a[0].clamp(0.0, 1.0) * (c.t_max - c.t_min),
                    force: [
                        a[1].clamp(-1.0, 1.0) * c.max_force,
                        a[2].clamp(-1.0, 1.0) * c.max_force,
                    ],
                })
                .collect(),
        }
    }

    /// Plays the plan of `z` and returns its objective and the plan cut to the actions taken.
    fn score(&self, z: &[f64]) -> (f64, Plan, Ending, usize) {
        let mut plan = self.plan(z);
        let r = rollout(&mut self.env.borrow_mut(), self.task, &plan);
        self.evaluations.set(self.evaluations.get() + 1);
        plan.actions.truncate(r.actions);
        let cost = match r.ending {
            Ending::Goal => {
                if self.fewest.get().is_none_or(|f| r.actions < f) {
                    self.fewest.set(Some(r.actions));
                }
                r.time_s
            }
            Ending::Short => MISS + r.closest_m,
            Ending::Crash => CRASH + r.closest_m,
        };
        (cost, plan, r.ending, r.actions)
    }
}

impl CostFunction for &Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, z: &Self::Param) -> Result<f64, Error> {
        Ok(self.score(z).0)
    }
}

/// Finds the optimum of `task` under `config` (the bound, then the search).
///
/// Deterministic: the same task, configuration and search configuration give the same result
/// on every call (Nelder-Mead draws no random numbers, and the pseudo-random starts come from a
/// fixed SplitMix64 stream). Across platforms only as far as their `f64::hypot`, which the
/// search's distances use, rounds alike: it comes from the platform's libm (the environment's
/// own arithmetic is correctly rounded), and a search can carry a last-bit difference into a
/// different plan of nearly the same time.
///
/// # Panics
///
/// If `config` is not valid ([`EnvConfig::validate`]), the task is not inside its world, or
/// `search.max_actions` is 0 (no plan to search).
pub fn optimum(task: &Task, config: &EnvConfig, search: &SearchConfig) -> Optimum {
    assert!(
        search.max_actions >= 1,
        "SearchConfig::max_actions must be at least 1 (plans of 1..=K actions are searched)"
    );
    let env = KinematicsEnv::new(config.clone()).expect("a valid environment configuration");
    let objective = Objective {
        env: RefCell::new(env),
        task,
        config,
        evaluations: Cell::new(0),
        fewest: Cell::new(None),
    };
    let mut by_actions: Vec<Option<Found>> = Vec::new();
    // The best normalised plan so far (of fewer actions), extended into each larger k.
    let mut incumbent: Option<(f64, Vec<f64>)> = None;
    for k in 1..=search.max_actions {
        let mut starts = structured_starts(task, config, k);
        if let Some((_, z)) = &incumbent {
            starts.extend(extensions(z, k));
        }
        let mut rng = SplitMix::new(search.seed ^ task_key(task) ^ (k as u64) << 56);
        for _ in 0..search.random_starts {
            starts.push(
                (0..3 * k)
                    .map(|i| {
                        let u = rng.unit();
                        if i % 3 == 0 { u } else { 2.0 * u - 1.0 }
                    })
                    .collect(),
            );
        }
        let iterations = search.iterations_per_action * k as u64;
        let mut best_k: Option<(f64, Vec<f64>)> = None;
        for z in starts {
            let found = nelder_mead(&objective, z, STEP, iterations);
            if best_k.as_ref().is_none_or(|(c, _)| found.0 < *c) {
                best_k = Some(found);
            }
        }
        let (cost, z) = best_k.expect("at least one start");
        let (cost, z) = {
            let polished = nelder_mead(&objective, z.clone(), POLISH_STEP, iterations);
            if polished.0 < cost {
                polished
            } else {
                (cost, z)
            }
        };
        // A tie keeps the plan of fewer actions.
        if incumbent.as_ref().is_none_or(|(c, _)| cost < *c - TIE) {
            incumbent = Some((cost, z));
        }
        let (_, z) = incumbent.as_ref().expect("set above");
        let (cost, plan, ending, actions) = objective.score(z);
        by_actions.push((ending == Ending::Goal).then_some(Found {
            plan,
            time_s: cost,
            actions,
        }));
    }
    Optimum {
        lower_bound_s: lower_bound(task, config),
        actions_bound: fewest_actions_bound(task, config),
        best: by_actions.last().cloned().flatten(),
        by_actions,
        fewest_actions: objective.fewest.get(),
        evaluations: objective.evaluations.get(),
    }
}

/// The optimum of each task, in order, on `threads` threads (at least one); the result does not
/// depend on the number of threads.
///
/// # Panics
///
/// As [`optimum`] does.
pub fn optima(
    tasks: &[Task],
    config: &EnvConfig,
    search: &SearchConfig,
    threads: usize,
) -> Vec<Optimum> {
    let threads = threads.clamp(1, tasks.len().max(1));
    if threads == 1 {
        return tasks.iter().map(|t| optimum(t, config, search)).collect();
    }
    let mut out: Vec<Option<Optimum>> = vec![None; tasks.len()];
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|w| {
                s.spawn(move || {
                    (w..tasks.len())
                        .step_by(threads)
                        .map(|i| (i, optimum(&tasks[i], config, search)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for (i, o) in h.join().expect("a search thread panicked") {
                out[i] = Some(o);
            }
        }
    });
    out.into_iter()
        .map(|o| o.expect("every task searched"))
        .collect()
}

/// Runs Nelder-Mead from `z` with a simplex of side `step` for at most `iterations` and returns
/// the best objective and point it saw.
fn nelder_mead(
    objective: &Objective<'_>,
    z: Vec<f64>,
    step: f64,
    iterations: u64,
) -> (f64, Vec<f64>) {
    let start_cost = objective.score(&z).0;
    let mut simplex = vec![z.clone()];
    for i in 0..z.len() {
        let mut v = z.clone();
        // Step inwards from a bound, so that, from a start inside the box, no vertex starts in
        // the clamped flat beyond it (a start outside it, as an extension may be, stays there).
        let (lo, hi) = if i % 3 == 0 { (0.0, 1.0) } else { (-1.0, 1.0) };
        v[i] = if v[i] + step <= hi {
            v[i] + step
        } else {
            (v[i] - step).max(lo)
        };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(TOLERANCE)
        .expect("a non-negative tolerance");
    let result = Executor::new(objective, solver)
        .configure(|state| state.max_iters(iterations))
        .timer(false)
        .run();
    match result {
        Ok(res) => {
            let state = res.state();
            match (&state.best_param, state.best_cost) {
                (Some(p), c) if c < start_cost => (c, p.clone()),
                _ => (start_cost, z),
            }
        }
        Err(_) => (start_cost, z),
    }
}

/// The structured starts for plans of `k` actions, in normalised units: straight at the goal
/// with the bang-bang schedule (accelerate to the speed cap, then cruise), at two paces; for
/// one action, also aimed at both edges of the goal's disc; for more, a detour past either side
/// of the obstacle.
fn structured_starts(task: &Task, config: &EnvConfig, k: usize) -> Vec<Vec<f64>> {
    let (s, g, o) = (task.agent, task.goal, task.obstacle);
    let r = config.contact_radius;
    let mut starts = Vec::new();
    for pace in [1.0, 1.3] {
        starts.push(straight(s, g, config, k, pace));
    }
    let (dx, dy) = (g[0] - s[0], g[1] - s[1]);
    let len = dx.hypot(dy).max(1e-12);
    let normal = [-dy / len, dx / len];
    if k == 1 {
        for side in [-0.9, 0.9] {
            let aim = [g[0] + side * r * normal[0], g[1] + side * r * normal[1]];
            starts.push(straight(s, aim, config, 1, 1.0));
        }
    } else {
        // Past the obstacle on either side, three radii clear of its centre across the line.
        for side in [-1.0, 1.0] {
            let via = [
                o[0] + side * 3.0 * r * normal[0],
                o[1] + side * 3.0 * r * normal[1],
            ];
            let e = config.world_half_extent;
            let via = [via[0].clamp(-e, e), via[1].clamp(-e, e)];
            let first = straight(s, via, config, 1, 0.8);
            let rest = straight(via, g, config, k - 1, 1.0);
            starts.push(first.into_iter().chain(rest).collect());
        }
    }
    starts
}

/// `k` actions straight from `from` to `to` from rest: full force on the longer axis (the other
/// in proportion), the first action until the speed cap (estimated with friction), the others
/// cruising the rest of the way, the last one longer than needed (its end costs nothing once
/// the goal is reached); durations scaled by `pace`.
fn straight(from: [f64; 2], to: [f64; 2], c: &EnvConfig, k: usize, pace: f64) -> Vec<f64> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let m = dx.abs().max(dy.abs()).max(1e-12);
    let (ux, uy) = (dx / m, dy / m);
    let len = dx.hypot(dy);
    let norm = ux.hypot(uy);
    let accel = (norm * c.max_force / c.mass - c.mu() * c.gravity).max(0.1);
    let cruise = norm * c.max_speed;
    let ramp_t = cruise / accel;
    let ramp_d = cruise * ramp_t / 2.0;
    let durations: Vec<f64> = if k == 1 {
        // One constant acceleration: the quickest that still reaches `len` within the step.
        let t = if len <= ramp_d {
            (2.0 * len / accel).sqrt()
        } else {
            2.0 * len / cruise
        };
        vec![t * 1.05]
    } else {
        let rest = ((len - ramp_d).max(0.0) / cruise).max(c.t_min);
        let mut d = vec![ramp_t];
        d.extend((1..k).map(|_| rest / (k - 1) as f64));
        *d.last_mut().expect("k >= 2") *= 1.5;
        d
    };
    durations
        .iter()
        .flat_map(|&t| {
            let u_t = ((t * pace - c.t_min) / (c.t_max - c.t_min)).clamp(0.0, 1.0);
            [u_t, ux, uy]
        })
        .collect()
}

/// The best plan of fewer actions, grown to `k` actions: its longest action split in two halves
/// of its normalised duration (each `t_min + u R / 2`, so together `t_min` longer than the
/// action they replace, and otherwise the same motion when no speed cap bends it: a start, not
/// a plan of equal time), and its last action repeated.
fn extensions(z: &[f64], k: usize) -> Vec<Vec<f64>> {
    let have = z.len() / 3;
    if have == 0 || have >= k {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut split = z.to_vec();
    while split.len() / 3 < k {
        let longest = (0..split.len() / 3)
            .max_by(|&a, &b| split[3 * a].total_cmp(&split[3 * b]))
            .expect("at least one action");
        let half = split[3 * longest] / 2.0;
        split[3 * longest] = half;
        let copy: Vec<f64> = split[3 * longest..3 * longest + 3].to_vec();
        split.splice(3 * longest + 3..3 * longest + 3, copy);
    }
    out.push(split);
    let mut repeat = z.to_vec();
    while repeat.len() / 3 < k {
        let last: Vec<f64> = repeat[repeat.len() - 3..].to_vec();
        repeat.extend(last);
    }
    out.push(repeat);
    out
}

/// A key from the task's coordinates, so a task's pseudo-random starts are its own.
fn task_key(task: &Task) -> u64 {
    task.agent
        .iter()
        .chain(&task.goal)
        .chain(&task.obstacle)
        .fold(0x243F_6A88_85A3_08D3, |h: u64, x| {
            (h ^ x.to_bits())
                .wrapping_mul(0x0100_0000_01B3)
                .rotate_left(17)
        })
}

/// SplitMix64: a small, fixed pseudo-random stream for the random starts.
struct SplitMix(u64);

impl SplitMix {
    fn new(seed: u64) -> Self {
        SplitMix(seed)
    }

    /// The next number, uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bound::reach_time;
    use vts_env::{Surface, evaluation_tasks};

    fn task(agent: [f64; 2], goal: [f64; 2], obstacle: [f64; 2]) -> Task {
        Task {
            agent,
            goal,
            obstacle,
        }
    }

    fn frictionless() -> EnvConfig {
        EnvConfig {
            surface: Surface::Mu(0.0),
            ..EnvConfig::default()
        }
    }

    /// The best plan replays through the environment to the goal, at the time reported.
    fn check_replay(t: &Task, cfg: &EnvConfig, o: &Optimum) -> f64 {
        let best = o.best.as_ref().expect("a plan reaches the goal");
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        let r = rollout(&mut env, t, &best.plan);
        assert_eq!(r.ending, Ending::Goal);
        assert_eq!((r.time_s, r.actions), (best.time_s, best.actions));
        assert_eq!(best.plan.actions.len(), best.actions);
        assert!(best.time_s >= o.lower_bound_s - 1e-9, "{o:?}");
        best.time_s
    }

    #[test]
    fn straight_along_x_is_at_least_as_fast_as_accelerating_then_cruising() {
        let cfg = EnvConfig::default();
        let t = task([-0.8, 0.0], [0.6, 0.0], [0.0, 0.9]);
        let o = optimum(&t, &cfg, &SearchConfig::default());
        let time = check_replay(&t, &cfg, &o);
        // Pushing along x only: 5 - mu g to the cap of 2 m/s, then cruising, over 1.4 - r.
        let along_x = reach_time(1.35, 5.0 - 0.18 * 9.80665, 2.0);
        assert!(time <= along_x + 1e-3, "{time} against {along_x}");
        assert!(
            o.lower_bound_s <= time && time < 1.2 * o.lower_bound_s,
            "{o:?}"
        );
        assert_eq!(o.actions_bound, Some(2));
        assert_eq!(o.fewest_actions, Some(2));
    }

    #[test]
    fn without_friction_the_search_meets_the_bound() {
        let cfg = frictionless();
        for (agent, goal) in [([-0.8, 0.0], [0.6, 0.0]), ([0.5, 0.7], [0.5, -0.6])] {
            let t = task(agent, goal, [-0.9, -0.9]);
            let o = optimum(&t, &cfg, &SearchConfig::default());
            let time = check_replay(&t, &cfg, &o);
            assert!(
                o.time_exact(1e-3),
                "{time} against the bound {}",
                o.lower_bound_s
            );
        }
    }

    #[test]
    fn on_the_diagonal_the_search_meets_the_planar_bound_with_friction() {
        let cfg = EnvConfig::default();
        let t = task([-0.6, -0.6], [0.5, 0.5], [0.6, -0.6]);
        let o = optimum(&t, &cfg, &SearchConfig::default());
        let time = check_replay(&t, &cfg, &o);
        assert!(
            o.time_exact(1e-3),
            "{time} against the bound {}",
            o.lower_bound_s
        );
    }

    #[test]
    fn a_short_hop_takes_one_action() {
        let cfg = EnvConfig::default();
        let t = task([0.2, -0.3], [0.5, 0.1], [-0.5, 0.5]);
        let o = optimum(&t, &cfg, &SearchConfig::default());
        check_replay(&t, &cfg, &o);
        assert_eq!(o.fewest_actions, Some(1));
        assert_eq!(o.actions_bound, Some(1));
        assert!(o.by_actions[0].is_some());
    }

    #[test]
    fn an_obstacle_on_the_line_forces_a_detour() {
        let cfg = EnvConfig::default();
        let t = task([-0.6, 0.0], [0.6, 0.0], [0.0, 0.0]);
        let o = optimum(&t, &cfg, &SearchConfig::default());
        let time = check_replay(&t, &cfg, &o);
        // One action is a straight line from rest, and every line to the goal's disc passes
        // within r / 2 of the obstacle halfway.
        assert!(o.by_actions[0].is_none(), "{o:?}");
        assert_eq!(o.fewest_actions, Some(2));
        // The plan goes round it, never through: its replay reached the goal, and it is
        // slower than the bound, which knows nothing of obstacles.
        assert!(time > o.lower_bound_s + 0.01, "{o:?}");
    }

    #[test]
    fn more_actions_never_take_longer_and_the_result_is_deterministic() {
        let cfg = EnvConfig::default();
        let tasks = evaluation_tasks(2024, 4, &cfg);
        let search = SearchConfig {
            max_actions: 3,
            ..SearchConfig::default()
        };
        let one = optima(&tasks, &cfg, &search, 1);
        assert_eq!(one, optima(&tasks, &cfg, &search, 2));
        for o in &one {
            let times: Vec<f64> = o
                .by_actions
                .iter()
                .map(|f| f.as_ref().map_or(f64::INFINITY, |f| f.time_s))
                .collect();
            assert!(times.windows(2).all(|w| w[1] <= w[0]), "{times:?}");
            assert_eq!(o.best, o.by_actions[2]);
        }
    }

    #[test]
    fn the_search_matches_or_beats_a_grid_over_one_action_plans() {
        let cfg = EnvConfig::default();
        let mut env = KinematicsEnv::new(cfg.clone()).unwrap();
        let search = SearchConfig {
            max_actions: 1,
            ..SearchConfig::default()
        };
        let mut solved_by_grid = 0;
        for t in evaluation_tasks(7, 8, &cfg) {
            // 40 durations x 21 x 21 forces.
            let mut grid_best = f64::INFINITY;
            for i in 0..40 {
                for fx in -10..=10 {
                    for fy in -10..=10 {
                        let plan = Plan {
                            actions: vec![PlanAction {
                                duration: 0.01 + 0.99 * i as f64 / 39.0,
                                force: [10.0 * fx as f64, 10.0 * fy as f64],
                            }],
                        };
                        let r = rollout(&mut env, &t, &plan);
                        if r.ending == Ending::Goal {
                            grid_best = grid_best.min(r.time_s);
                        }
                    }
                }
            }
            let o = optimum(&t, &cfg, &search);
            if grid_best.is_finite() {
                solved_by_grid += 1;
                let found = o
                    .best
                    .as_ref()
                    .expect("the grid found a plan, so must the search");
                assert!(
                    found.time_s <= grid_best + 1e-9,
                    "{t:?}: {} > {grid_best}",
                    found.time_s
                );
            }
        }
        assert!(
            solved_by_grid >= 2,
            "the grid solved {solved_by_grid} tasks"
        );
    }
}
