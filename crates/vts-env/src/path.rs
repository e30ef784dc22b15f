//! The geometry of one step: a constant-acceleration path and the first time it touches a disc
//! or leaves the world. Plain `f64` maths on `glam::DVec2`, no allocation. The vectors stay inside
//! the crate: the public API speaks `[f64; 2]`.

use glam::DVec2;

/// `v` with each component clamped to `[lo, hi]` by [`f64::clamp`], which keeps a NaN as NaN.
/// `DVec2::clamp` would turn a NaN into `lo`, hiding a bug from the step's check that its state
/// stays finite; the step refuses non-finite input, so on every value that reaches here the two
/// agree.
pub(crate) fn clamp_each(v: DVec2, lo: f64, hi: f64) -> DVec2 {
    DVec2::new(v.x.clamp(lo, hi), v.y.clamp(lo, hi))
}

/// Root-finding stops when the bracket is this narrow, in seconds: far below the 1e-9 s to which
/// events are ordered.
const TIME_TOL: f64 = 1e-13;

/// The path of one step, `x(t) = x0 + v0 t + h t^2` with `h = a / 2`, for `t` in `[0, T]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Path {
    pub(crate) x0: DVec2,
    pub(crate) v0: DVec2,
    /// Half the (constant) acceleration, in m/s^2.
    pub(crate) h: DVec2,
}

impl Path {
    /// The position at time `t`.
    pub(crate) fn at(&self, t: f64) -> DVec2 {
        self.x0 + (self.v0 + self.h * t) * t
    }

    /// The velocity at time `t`.
    pub(crate) fn velocity(&self, t: f64) -> DVec2 {
        self.v0 + self.h * (2.0 * t)
    }

    /// The first time in `[0, t_end]` at which the path comes within `r` of `p`, to within
    /// [`TIME_TOL`] and from the side where it is already within `r` (so the position at the
    /// returned time is within `r`, up to rounding).
    ///
    /// The squared distance `g(t) = |x(t) - p|^2 - r^2` is a quartic. Its derivative is a cubic,
    /// whose roots split `[0, t_end]` into pieces on which `g` is monotone; the first piece whose
    /// end has `g <= 0` holds the crossing, found there by safeguarded Newton. Two cheap bounds
    /// reject most steps before that: the bounding box of the path's control points, and the
    /// distance to its chord minus the path's largest deviation from the chord.
    pub(crate) fn first_contact(&self, p: DVec2, r: f64, t_end: f64) -> Option<f64> {
        let d0 = self.x0 - p;
        let r2 = r * r;
        let (v, h) = (self.v0, self.h);
        let g = |t: f64| (d0 + (v + h * t) * t).length_squared() - r2;
        if g(0.0) <= 0.0 {
            return Some(0.0);
        }
        // The path lies in the hull of its Bezier control points d0, d0 + v T / 2 and d1; if
        // even their bounding box is farther than r, so is the path.
        let dm = d0 + v * (0.5 * t_end);
        let d1 = d0 + (v + h * t_end) * t_end;
        let gap = |a: f64, b: f64, c: f64| a.min(b).min(c).max(-a.max(b).max(c)).max(0.0);
        let (bx, by) = (gap(d0.x, dm.x, d1.x), gap(d0.y, dm.y, d1.y));
        if bx * bx + by * by > r2 {
            return None;
        }
        // A quadratic Bezier lies within |a| T^2 / 8 = |h| T^2 / 4 of its chord.
        let deviation = h.length() * t_end * t_end * 0.25;
        if distance_to_segment(d0, d1) - deviation > r {
            return None;
        }
        // g'(t) / 2 = d(t) . d'(t) = c3 t^3 + c2 t^2 + c1 t + c0.
        let c3 = 2.0 * h.dot(h);
        let c2 = 3.0 * v.dot(h);
        let c1 = v.dot(v) + 2.0 * d0.dot(h);
        let c0 = d0.dot(v);
        let mut splits = [0.0; 3];
        let n = cubic_roots_in([c3, c2, c1, c0], t_end, &mut splits);
        let g_dg = |t: f64| {
            let d = d0 + (v + h * t) * t;
            (d.length_squared() - r2, 2.0 * d.dot(v + h * (2.0 * t)))
        };
        let mut lo = 0.0;
        for &hi in splits[..n].iter().chain(std::iter::once(&t_end)) {
            if g(hi) <= 0.0 {
                return Some(falling_root(g_dg, lo, hi));
            }
            lo = hi;
        }
        None
    }

    /// The first time in `[0, t_end]` at which the path leaves the square `[-e, e]^2`, or `None`.
    /// A path that starts on the boundary and moves inwards does not leave.
    pub(crate) fn first_exit(&self, e: f64, t_end: f64) -> Option<Exit> {
        // The path lies in the hull of its Bezier control points x0, x0 + v0 T / 2 and x(T): a
        // side that all three are inside of cannot be crossed, and needs no root.
        let mid = self.x0 + self.v0 * (0.5 * t_end);
        let end = self.at(t_end);
        let mut best: Option<Exit> = None;
        for (x_axis, x0, m, x1, v0, h) in [
            (true, self.x0.x, mid.x, end.x, self.v0.x, self.h.x),
            (false, self.x0.y, mid.y, end.y, self.v0.y, self.h.y),
        ] {
            // Both x(t) - e and -e - x(t) must stay <= 0.
            for sign in [1.0, -1.0] {
                if (sign * x0).max(sign * m).max(sign * x1) <= e {
                    continue;
                }
                if let Some(t) = upward_crossing(sign * x0 - e, sign * v0, 2.0 * sign * h)
                    && t <= t_end
                    && best.is_none_or(|b| t < b.t)
                {
                    best = Some(Exit {
                        t,
                        x_axis,
                        bound: sign * e,
                    });
                }
            }
        }
        best
    }
}

/// Where a path leaves the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Exit {
    /// The time of the crossing, in seconds from the start of the step.
    pub(crate) t: f64,
    /// Whether the boundary crossed is `x = bound` (else `y = bound`).
    x_axis: bool,
    /// The coordinate of the boundary crossed, in metres.
    bound: f64,
}

impl Exit {
    /// Puts `p` exactly on the boundary crossed (the crossing point is computed up to rounding).
    pub(crate) fn snap(&self, p: DVec2) -> DVec2 {
        if self.x_axis {
            DVec2::new(self.bound, p.y)
        } else {
            DVec2::new(p.x, self.bound)
        }
    }
}

/// For `f(t) = c + b t + a t^2 / 2` with `f(0) <= 0`, the first `t >= 0` after which `f > 0`.
///
/// The upward root is `(-b + sqrt(D)) / a` with `D = b^2 - 2 a c` (there `f' = +sqrt(D)`); it is
/// computed in whichever of its two algebraically equal forms does not cancel.
fn upward_crossing(c: f64, b: f64, a: f64) -> Option<f64> {
    if c > 0.0 {
        return Some(0.0);
    }
    if c == 0.0 && b == 0.0 {
        return (a > 0.0).then_some(0.0);
    }
    let disc = b * b - 2.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let t = if b >= 0.0 {
        -2.0 * c / (b + s)
    } else {
        (s - b) / a
    };
    (t.is_finite() && t >= 0.0).then_some(t)
}

/// The distance from the origin to the segment `[a, b]`.
fn distance_to_segment(a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let s = if len2 > 0.0 {
        (-a.dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * s).length()
}

/// The root of `f` in `[lo, hi]`, given `f(lo) > 0 >= f(hi)` and `f` monotone there, to within
/// [`TIME_TOL`] (or a few ulps of `hi`, for long steps); returns a point where `f <= 0`.
/// `f_df` returns `f` and its derivative. Newton steps that would leave the bracket are replaced
/// by bisection, so this converges as fast as Newton near the root and never fails.
fn falling_root(f_df: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64) -> f64 {
    let tol = TIME_TOL.max(hi.abs() * 4.0 * f64::EPSILON);
    let mut t = 0.5 * (lo + hi);
    for _ in 0..200 {
        if hi - lo <= tol {
            break;
        }
        let (ft, dft) = f_df(t);
        if ft > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - ft / dft;
        if newton > lo && newton < hi {
            if (newton - t).abs() < 0.5 * tol {
                // Converged, perhaps from one side: close the bracket around the root.
                let (a, b) = (newton - 0.5 * tol, newton + 0.5 * tol);
                if a > lo && f_df(a).0 > 0.0 {
                    lo = a;
                }
                if b < hi && f_df(b).0 <= 0.0 {
                    hi = b;
                }
                t = 0.5 * (lo + hi);
            } else {
                t = newton;
            }
        } else {
            t = 0.5 * (lo + hi);
        }
        if t <= lo || t >= hi {
            break;
        }
    }
    hi
}

/// The roots in `(0, t_end)` of the cubic `c[0] t^3 + c[1] t^2 + c[2] t + c[3]`, ascending,
/// written into `out`; returns how many. The roots of the cubic's derivative split the interval
/// into pieces on which the cubic is monotone, and each piece with a sign change holds one root.
fn cubic_roots_in(c: [f64; 4], t_end: f64, out: &mut [f64; 3]) -> usize {
    let f_df = |t: f64| {
        (
            ((c[0] * t + c[1]) * t + c[2]) * t + c[3],
            (3.0 * c[0] * t + 2.0 * c[1]) * t + c[2],
        )
    };
    let neg = |t: f64| {
        let (f, df) = f_df(t);
        (-f, -df)
    };
    let mut bounds = [0.0; 4];
    let mut nb = 1;
    let (q1, q2) = quadratic_roots(3.0 * c[0], 2.0 * c[1], c[2]);
    for q in [q1, q2].into_iter().flatten() {
        if q > 0.0 && q < t_end {
            bounds[nb] = q;
            nb += 1;
        }
    }
    bounds[nb] = t_end;
    nb += 1;
    let mut n = 0;
    for w in bounds[..nb].windows(2) {
        let (lo, hi) = (w[0], w[1]);
        let (flo, fhi) = (f_df(lo).0, f_df(hi).0);
        let root = if flo == 0.0 {
            Some(lo)
        } else if flo > 0.0 && fhi <= 0.0 {
            Some(falling_root(f_df, lo, hi))
        } else if flo < 0.0 && fhi >= 0.0 {
            Some(falling_root(neg, lo, hi))
        } else {
            None
        };
        if let Some(root) = root
            && root > 0.0
            && root < t_end
            && (n == 0 || root > out[n - 1])
        {
            out[n] = root;
            n += 1;
        }
    }
    n
}

/// The real roots of `a t^2 + b t + c` in ascending order (a linear equation when `a == 0`).
fn quadratic_roots(a: f64, b: f64, c: f64) -> (Option<f64>, Option<f64>) {
    if a == 0.0 {
        return if b == 0.0 {
            (None, None)
        } else {
            (Some(-c / b), None)
        };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return (None, None);
    }
    // The stable form: q = -(b + sign(b) sqrt(disc)) / 2, roots q / a and c / q.
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let r1 = q / a;
    let r2 = if q != 0.0 { c / q } else { r1 };
    (Some(r1.min(r2)), Some(r1.max(r2)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(x0: [f64; 2], v0: [f64; 2]) -> Path {
        Path {
            x0: DVec2::from_array(x0),
            v0: DVec2::from_array(v0),
            h: DVec2::ZERO,
        }
    }

    #[test]
    fn straight_line_hits_disc_at_the_analytic_time() {
        // From x = -1 at 1 m/s towards a disc of radius 0.1 at the origin: contact at t = 0.9.
        let p = line([-1.0, 0.0], [1.0, 0.0]);
        let t = p.first_contact(DVec2::ZERO, 0.1, 2.0).unwrap();
        assert!((t - 0.9).abs() < 1e-12, "{t}");
        assert!(p.first_contact(DVec2::ZERO, 0.1, 0.8).is_none());
    }

    #[test]
    fn curved_path_that_passes_and_returns_is_caught_once() {
        // Starts right of the disc moving right, decelerates, comes back through it.
        let p = Path {
            x0: DVec2::new(0.2, 0.0),
            v0: DVec2::new(1.0, 0.0),
            h: DVec2::new(-1.0, 0.0),
        };
        // x(t) = 0.2 + t - t^2 reaches x = 0.05 (the disc's edge) when t^2 - t - 0.15 = 0.
        let expected = (1.0 + (1.0f64 + 0.6).sqrt()) / 2.0;
        let t = p.first_contact(DVec2::ZERO, 0.05, 2.0).unwrap();
        assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
    }

    #[test]
    fn grazing_miss_and_hit() {
        let p = line([-1.0, 0.1], [1.0, 0.0]);
        assert!(p.first_contact(DVec2::ZERO, 0.0999, 2.0).is_none());
        assert!(p.first_contact(DVec2::ZERO, 0.1001, 2.0).is_some());
    }

    #[test]
    fn exit_through_each_side() {
        let p = line([0.0, 0.0], [2.0, 0.0]);
        let exit = p.first_exit(1.0, 1.0).unwrap();
        assert!((exit.t - 0.5).abs() < 1e-15);
        assert_eq!(exit.snap(DVec2::new(0.3, 0.2)), DVec2::new(1.0, 0.2));
        let p = line([0.0, 0.5], [0.0, -1.0]);
        let exit = p.first_exit(1.0, 2.0).unwrap();
        assert!((exit.t - 1.5).abs() < 1e-15);
        assert_eq!(exit.snap(DVec2::new(0.0, -0.9)), DVec2::new(0.0, -1.0));
        assert!(p.first_exit(1.0, 1.4).is_none());
    }

    #[test]
    fn start_on_wall_moving_inwards_does_not_exit() {
        let p = line([1.0, 0.0], [-1.0, 0.0]);
        assert!(p.first_exit(1.0, 1.0).is_none());
        // At rest on the wall, pushed outwards: exits at once.
        let p = Path {
            x0: DVec2::new(1.0, 0.0),
            v0: DVec2::ZERO,
            h: DVec2::new(0.5, 0.0),
        };
        assert_eq!(p.first_exit(1.0, 1.0).unwrap().t, 0.0);
        // At rest on the wall, pushed inwards: stays.
        let p = Path {
            x0: DVec2::new(1.0, 0.0),
            v0: DVec2::ZERO,
            h: DVec2::new(-0.5, 0.0),
        };
        assert!(p.first_exit(1.0, 1.0).is_none());
    }

    #[test]
    fn parabola_that_peeks_out_and_returns_exits() {
        // x(t) = 0.9 + t - t^2 peaks at 1.15 at t = 0.5 and is back at 0.9 at t = 1.
        let p = Path {
            x0: DVec2::new(0.9, 0.0),
            v0: DVec2::new(1.0, 0.0),
            h: DVec2::new(-1.0, 0.0),
        };
        let t = p.first_exit(1.0, 1.0).unwrap().t;
        // 0.9 + t - t^2 = 1  =>  t = (1 - sqrt(0.6)) / 2.
        assert!((t - (1.0 - 0.6f64.sqrt()) / 2.0).abs() < 1e-14, "{t}");
    }

    #[test]
    fn first_contact_agrees_with_dense_sampling() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut u = |lo: f64, hi: f64| rng.random_range(lo..hi);
        let mut hits = 0;
        for _ in 0..2000 {
            // Paths that curve strongly (h up to 200 m/s^2 over short steps, or turning back).
            let t_end = u(0.01, 1.0);
            let v0 = DVec2::new(u(-2.0, 2.0), u(-2.0, 2.0));
            let v1 = DVec2::new(u(-2.0, 2.0), u(-2.0, 2.0));
            let path = Path {
                x0: DVec2::new(u(-0.5, 0.5), u(-0.5, 0.5)),
                v0,
                h: (v1 - v0) * (0.5 / t_end),
            };
            let p = DVec2::new(u(-0.8, 0.8), u(-0.8, 0.8));
            let r = u(0.01, 0.2);
            let found = path.first_contact(p, r, t_end);
            const N: usize = 20_000;
            let first_sample = (0..=N)
                .map(|k| t_end * k as f64 / N as f64)
                .find(|&t| (path.at(t) - p).length() <= r);
            match (found, first_sample) {
                (None, None) => {}
                (Some(t), Some(ts)) => {
                    hits += 1;
                    assert!(t <= ts + 1e-12, "solver {t} after sample {ts}");
                    assert!(
                        ts - t <= t_end / N as f64 + 1e-12,
                        "solver {t} long before sample {ts}"
                    );
                    assert!((path.at(t) - p).length() <= r * (1.0 + 1e-12));
                }
                (Some(t), None) => {
                    // A graze between samples: must be a real contact.
                    assert!((path.at(t) - p).length() <= r * (1.0 + 1e-12));
                }
                (None, Some(ts)) => panic!("solver missed a contact at {ts}"),
            }
        }
        assert!(hits > 100, "the test should exercise contacts, got {hits}");
    }
}
