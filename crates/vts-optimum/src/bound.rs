//! The lower bound: a time to the goal that no sequence of actions can beat, in closed form from
//! the contract's dynamics (docs/optimum.md, "The lower bound", argues each step).

use vts_env::{EnvConfig, Task};

/// The time from rest to cover a distance `d` (metres) when the speed can grow at most at
/// `accel` (m/s^2) and never exceed `speed` (m/s): accelerate, then cruise at the cap.
///
/// It is the inverse of the bang-bang reach `D(t) = integral of min(speed, accel s) ds`:
/// `sqrt(2 d / accel)` while the cap is not reached (`d <= speed^2 / (2 accel)`), else
/// `(d - speed^2 / (2 accel)) / speed + speed / accel`. No braking: contact counts when the path
/// passes within the contact radius, so the agent may arrive at full speed. A distance of zero
/// or less takes no time; a positive one with `accel <= 0` can never be covered (infinity).
///
/// ```
/// // 5 m/s^2 to 2 m/s: 0.4 s and 0.4 m to the cap, then 0.6 m at 2 m/s.
/// assert!((vts_optimum::reach_time(1.0, 5.0, 2.0) - 0.7).abs() < 1e-12);
/// assert_eq!(vts_optimum::reach_time(-0.1, 5.0, 2.0), 0.0);
/// ```
pub fn reach_time(d: f64, accel: f64, speed: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    if accel <= 0.0 || speed <= 0.0 {
        return f64::INFINITY;
    }
    let ramp = speed * speed / (2.0 * accel);
    if d <= ramp {
        (2.0 * d / accel).sqrt()
    } else {
        (d - ramp) / speed + speed / accel
    }
}

/// The Chebyshev (L-infinity) distance from a point to a disc of radius `r` whose centre is
/// `(dx, dy)` away: the half-side of the smallest square around the point that touches the disc.
///
/// With `a >= b` the two offsets' sizes: `a - r` when the square touches the disc on one side
/// (`a - r >= b`), else the corner touches it, where `(a - d)^2 + (b - d)^2 = r^2`, so
/// `d = ((a + b) - sqrt(2 r^2 - (a - b)^2)) / 2`; zero when the point is in the disc.
pub fn chebyshev_gap(dx: f64, dy: f64, r: f64) -> f64 {
    let (a, b) = (dx.abs().max(dy.abs()), dx.abs().min(dy.abs()));
    if a * a + b * b <= r * r {
        0.0
    } else if a - r >= b {
        a - r
    } else {
        // (a - b) < r here, so the root is real; the max guards rounding at the boundaries.
        ((a + b - (2.0 * r * r - (a - b) * (a - b)).max(0.0).sqrt()) / 2.0).max(0.0)
    }
}

/// A lower bound, in seconds, on the time any sequence of actions takes from the task's start
/// (at rest) to the goal under `config`; infinite when the agent can never move.
///
/// It is the larger of two bounds, each a [`reach_time`] (docs/optimum.md proves both):
/// - per axis, without friction (friction only scales the free velocity down): speed grows at
///   most at `max_force / mass` and is capped at `max_speed`, and the goal's disc is at least
///   its [`chebyshev_gap`] away along the longer axis;
/// - in the plane, with friction: the speed `|v|` grows at most at
///   `sqrt(2) max_force / mass - mu g` (the free velocity grows by at most `|F| T / m` with
///   `|F| <= sqrt(2) max_force`, and the impulse `mu g T` then takes that much off its length),
///   is capped at `sqrt(2) max_speed`, and the disc is `|goal - start| - r` away.
///
/// The first is the sharper for goals along an axis, the second for goals on a diagonal,
/// where it is exact without obstacles.
///
/// ```
/// use vts_env::{EnvConfig, Task};
/// let cfg = EnvConfig::default();
/// let task = Task { agent: [-0.5, 0.0], goal: [0.5, 0.0], obstacle: [0.0, 0.9] };
/// // 0.95 m along x at 5 m/s^2 and 2 m/s at most: 0.4 s + 0.55 m / (2 m/s).
/// assert!((vts_optimum::lower_bound(&task, &cfg) - 0.675).abs() < 1e-12);
/// ```
pub fn lower_bound(task: &Task, config: &EnvConfig) -> f64 {
    let (dx, dy) = (task.goal[0] - task.agent[0], task.goal[1] - task.agent[1]);
    let r = config.contact_radius;
    let axis_accel = config.max_force / config.mass;
    let per_axis = reach_time(chebyshev_gap(dx, dy, r), axis_accel, config.max_speed);
    let plane_accel = std::f64::consts::SQRT_2 * axis_accel - config.mu() * config.gravity;
    let in_plane = reach_time(
        dx.hypot(dy) - r,
        plane_accel,
        std::f64::consts::SQRT_2 * config.max_speed,
    );
    per_axis.max(in_plane)
}

/// The farthest the bang-bang trajectory of [`reach_time`] gets in `t` seconds from rest:
/// `integral over [0, t] of min(speed, accel s) ds`.
fn reach_distance(t: f64, accel: f64, speed: f64) -> f64 {
    if accel <= 0.0 || t <= 0.0 {
        return 0.0;
    }
    let ramp_t = speed / accel;
    if t <= ramp_t {
        accel * t * t / 2.0
    } else {
        speed * ramp_t / 2.0 + speed * (t - ramp_t)
    }
}

/// A lower bound on the number of actions any plan that reaches the goal takes; `None` when the
/// agent can never move.
///
/// One action from rest is one constant acceleration along a straight line, whose speed at the
/// step's end is at most `min(cap, accel T)`, so within `T <= t_max` it covers at most
/// `min(cap, accel t_max) t_max / 2` (per axis, and in the plane with friction, as in
/// [`lower_bound`]). `k` actions last at most `k t_max` and cover at most the bang-bang
/// distance in that time. The bound is the smallest `k` for which both reaches cover the gaps.
///
/// ```
/// use vts_env::{EnvConfig, Task};
/// let cfg = EnvConfig::default();
/// let near = Task { agent: [0.0, 0.0], goal: [0.5, 0.0], obstacle: [0.0, 0.9] };
/// let far = Task { agent: [-0.9, 0.0], goal: [0.9, 0.0], obstacle: [0.0, 0.9] };
/// assert_eq!(vts_optimum::fewest_actions_bound(&near, &cfg), Some(1));
/// assert_eq!(vts_optimum::fewest_actions_bound(&far, &cfg), Some(2));
/// ```
pub fn fewest_actions_bound(task: &Task, config: &EnvConfig) -> Option<usize> {
    let (dx, dy) = (task.goal[0] - task.agent[0], task.goal[1] - task.agent[1]);
    let r = config.contact_radius;
    let axis = (
        chebyshev_gap(dx, dy, r),
        config.max_force / config.mass,
        config.max_speed,
    );
    let plane = (
        dx.hypot(dy) - r,
        std::f64::consts::SQRT_2 * config.max_force / config.mass - config.mu() * config.gravity,
        std::f64::consts::SQRT_2 * config.max_speed,
    );
    let t_max = config.t_max;
    let covers = |k: usize| {
        [axis, plane].iter().all(|&(gap, accel, speed)| {
            let reach = if k == 1 {
                speed.min(accel * t_max).max(0.0) * t_max / 2.0
            } else {
                reach_distance(k as f64 * t_max, accel, speed)
            };
            gap <= reach
        })
    };
    if axis.0 > 0.0 && plane.1 <= 0.0 {
        return None;
    }
    // Past the ramp, each action adds at least `speed * t_max` of reach, so this ends.
    (1..).find(|&k| covers(k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reach_time_inverts_the_bang_bang_distance() {
        let (a, v) = (5.0, 2.0);
        // Below the cap: d = a t^2 / 2.
        assert!((reach_time(0.1, a, v) - 0.2).abs() < 1e-12);
        // At the cap exactly: 0.4 m in 0.4 s, from both formulas.
        assert!((reach_time(0.4, a, v) - 0.4).abs() < 1e-12);
        assert!((reach_time(0.4 + 1e-12, a, v) - 0.4).abs() < 1e-9);
        assert_eq!(reach_time(0.0, a, v), 0.0);
        assert_eq!(reach_time(0.3, 0.0, v), f64::INFINITY);
        assert_eq!(reach_time(0.3, -1.0, v), f64::INFINITY);
    }

    #[test]
    fn chebyshev_gap_on_a_side_at_a_corner_and_inside() {
        let r = 0.05;
        // Straight along x: the disc's nearest point is r closer.
        assert!((chebyshev_gap(1.0, 0.0, r) - 0.95).abs() < 1e-15);
        assert!((chebyshev_gap(0.0, -1.0, r) - 0.95).abs() < 1e-15);
        // On the diagonal the corner of the square touches: d = a - r / sqrt(2).
        let d = chebyshev_gap(1.0, 1.0, r);
        assert!(
            (d - (1.0 - r / std::f64::consts::SQRT_2)).abs() < 1e-12,
            "{d}"
        );
        // The two formulas agree where they meet (a - b = r).
        let (a, b) = (0.5, 0.45);
        assert!((chebyshev_gap(a, b, r) - (a - r)).abs() < 1e-12);
        assert_eq!(chebyshev_gap(0.03, 0.03, r), 0.0);
        // A brute force over the disc's boundary: the gap is the smallest L-infinity distance.
        for (dx, dy) in [(0.7, 0.2), (0.3, 0.28), (-0.4, 0.39), (1.2, -1.19)] {
            let brute = (0..100_000)
                .map(|k| {
                    let th = k as f64 / 100_000.0 * std::f64::consts::TAU;
                    let (px, py) = (dx + r * th.cos(), dy + r * th.sin());
                    px.abs().max(py.abs())
                })
                .fold(f64::INFINITY, f64::min);
            let gap = chebyshev_gap(dx, dy, r);
            assert!(
                gap <= brute + 1e-12 && brute - gap < 1e-6,
                "{dx},{dy}: {gap} {brute}"
            );
        }
    }

    #[test]
    fn the_bound_takes_the_sharper_of_the_two() {
        let cfg = EnvConfig::default();
        let task = |goal: [f64; 2]| Task {
            agent: [0.0, 0.0],
            goal,
            obstacle: [-0.9, -0.9],
        };
        // Along x the per-axis bound wins; on the diagonal the planar one (with friction).
        let along = task([0.9, 0.0]);
        assert!((lower_bound(&along, &cfg) - reach_time(0.85, 5.0, 2.0)).abs() < 1e-12);
        let diagonal = task([0.7, 0.7]);
        let mu_g = 0.18 * 9.80665;
        let planar = reach_time(
            0.7 * std::f64::consts::SQRT_2 - 0.05,
            5.0 * std::f64::consts::SQRT_2 - mu_g,
            2.0 * std::f64::consts::SQRT_2,
        );
        assert!((lower_bound(&diagonal, &cfg) - planar).abs() < 1e-12);
        assert!(planar > reach_time(chebyshev_gap(0.7, 0.7, 0.05), 5.0, 2.0));
        // Static friction that outpushes both axes together: the agent never moves.
        let stuck = EnvConfig {
            surface: vts_env::Surface::Mu(0.8),
            ..EnvConfig::default()
        };
        assert_eq!(lower_bound(&along, &stuck), f64::INFINITY);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]

        /// The closed form against a brute force over the disc, for any offset and radius:
        /// never above the smallest L-infinity distance to the disc (the bound relies on that),
        /// and within the brute force's own resolution of it (20,000 points on the boundary:
        /// r * 2 pi / 20,000 apart). Inside the disc the gap is zero.
        #[test]
        fn the_gap_is_the_smallest_chebyshev_distance_to_the_disc(
            dx in -2.0..=2.0f64, dy in -2.0..=2.0f64, r in 0.01..=0.5f64,
        ) {
            let gap = chebyshev_gap(dx, dy, r);
            let brute = if dx.hypot(dy) <= r {
                0.0
            } else {
                (0..20_000)
                    .map(|k| {
                        let th = k as f64 / 20_000.0 * std::f64::consts::TAU;
                        let (px, py) = (dx + r * th.cos(), dy + r * th.sin());
                        px.abs().max(py.abs())
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            proptest::prop_assert!(gap >= 0.0);
            proptest::prop_assert!(
                gap <= brute + 1e-12 && brute - gap <= r * std::f64::consts::TAU / 20_000.0,
                "{dx},{dy},{r}: {gap} against {brute}"
            );
        }

        /// `reach_time` inverts the bang-bang distance for any time, acceleration and cap, on
        /// both sides of the ramp.
        #[test]
        fn reach_time_inverts_reach_distance(
            t in 1e-3..=5.0f64, accel in 0.1..=20.0f64, speed in 0.1..=5.0f64,
        ) {
            let back = reach_time(reach_distance(t, accel, speed), accel, speed);
            proptest::prop_assert!((back - t).abs() <= 1e-9 * t.max(1.0), "{t} -> {back}");
        }
    }
}
