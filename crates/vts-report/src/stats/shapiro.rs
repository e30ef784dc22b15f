//! The Shapiro-Wilk test of normality: Royston's algorithm AS R94, as SciPy's `swilk` runs it.
//!
//! The coefficients come from Royston's polynomial approximations (AS R94) to Blom's scores,
//! which themselves use AS 111's `PPND` rather than an exact normal quantile, and the p-value
//! uses AS 66's `ALNORM` rather than an exact normal tail: both are part of the published
//! approximation, and SciPy's numbers (which the tests compare against) are made with them.
//! Censoring (`N1 < N`), which SciPy never uses, is left out.

use anyhow::{Result, bail};
use serde::Serialize;

/// The smallest sample AS R94 accepts.
const MIN_N: usize = 3;
/// The p-value AS R94 returns when W lies beyond its small-sample approximation.
const SMALL: f64 = 1e-19;

// Royston's polynomial coefficients, constant term first.
/// The largest coefficient a_n as a polynomial in 1/sqrt(n).
const C1: [f64; 6] = [0.0, 0.221157, -0.147981, -2.07119, 4.434685, -2.706056];
/// The second largest coefficient a_{n-1} as a polynomial in 1/sqrt(n).
const C2: [f64; 6] = [0.0, 0.042981, -0.293762, -1.752461, 5.682633, -3.582633];
/// The mean of -ln(gamma - ln(1 - W)) for 4 <= n <= 11, as a polynomial in n.
const C3: [f64; 4] = [0.5440, -0.39978, 0.025054, -0.6714e-3];
/// The log-sd of -ln(gamma - ln(1 - W)) for 4 <= n <= 11, as a polynomial in n.
const C4: [f64; 4] = [1.3822, -0.77857, 0.062767, -0.20322e-2];
/// The mean of ln(1 - W) for n >= 12, as a polynomial in ln(n).
const C5: [f64; 4] = [-1.5861, -0.31082, -0.083751, 0.38915e-2];
/// The log-sd of ln(1 - W) for n >= 12, as a polynomial in ln(n).
const C6: [f64; 3] = [-0.4803, -0.082676, 0.30302e-2];
/// The bound gamma on ln(1 - W) for n <= 11, as a polynomial in n.
const G: [f64; 2] = [-2.273, 0.459];

/// The Shapiro-Wilk statistic W and its p-value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShapiroWilk {
    /// The statistic W, in (0, 1]; values near 1 are consistent with normality.
    pub w: f64,
    /// The p-value of W under normality (exact for n = 3).
    pub p: f64,
}

/// Runs the Shapiro-Wilk test on `x`, as `scipy.stats.shapiro` does.
///
/// Valid for 3 <= n <= 5000; above 5000 the p-value is computed all the same but, as SciPy
/// warns, may be inaccurate. Fails for n < 3, for a value that is not finite, and for data
/// of zero range (SciPy then warns and returns W = 1, p = 1, which would read as a pass).
pub fn shapiro_wilk(x: &[f64]) -> Result<ShapiroWilk> {
    let n = x.len();
    if n < MIN_N {
        bail!("the Shapiro-Wilk test needs at least {MIN_N} values, got {n}");
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        bail!("value {} is {}, not a finite number", i + 1, x[i]);
    }
    // SciPy sorts, then subtracts the value at position n/2 of the *unsorted* input (a
    // median-ish shift for numerical stability, gh-15777); W is shift invariant, but keeping
    // the same shift keeps the rounding the same.
    let shift = x[n / 2];
    let mut y: Vec<f64> = x.to_vec();
    y.sort_by(f64::total_cmp);
    for v in &mut y {
        *v -= shift;
    }

    let a = coefficients(n);
    let range = y[n - 1] - y[0];
    if range < SMALL {
        bail!("the Shapiro-Wilk test is undefined for data with zero range (all values equal)");
    }

    // The coefficient of the i-th order statistic: -a[i] in the lower half, +a[mirror] in
    // the upper half, zero for the middle one when n is odd.
    let coef = |i: usize| {
        let j = n - 1 - i;
        match i.cmp(&j) {
            std::cmp::Ordering::Less => -a[i],
            std::cmp::Ordering::Greater => a[j],
            std::cmp::Ordering::Equal => 0.0,
        }
    };
    let nf = n as f64;
    let mut sa = -a[0];
    let mut sx = y[0] / range;
    for (i, v) in y.iter().enumerate().skip(1) {
        sx += v / range;
        sa += coef(i);
    }
    sa /= nf;
    sx /= nf;
    let (mut ssa, mut ssx, mut sax) = (0.0, 0.0, 0.0);
    for (i, v) in y.iter().enumerate() {
        let asa = coef(i) - sa;
        let xsx = v / range - sx;
        ssa += asa * asa;
        ssx += xsx * xsx;
        sax += asa * xsx;
    }
    // W = 1 - w1, with w1 written as a difference of squares to keep its precision near W = 1.
    let ssassx = (ssa * ssx).sqrt();
    let w1 = (ssassx - sax) * (ssassx + sax) / (ssa * ssx);
    let w = 1.0 - w1;

    if n == 3 {
        // Exact for n = 3: p = 1 - (6/pi) acos(sqrt(W)), W >= 3/4 in theory. SciPy clamps a
        // rounded W below 3/4 to (0.75, 0) rather than return a negative p (gh-18322).
        if w < 0.75 {
            return Ok(ShapiroWilk { w: 0.75, p: 0.0 });
        }
        let p = 1.0 - 6.0 / std::f64::consts::PI * w.sqrt().acos();
        return Ok(ShapiroWilk { w, p });
    }

    // Royston's normalising transformation of ln(1 - W).
    let mut t = w1.ln();
    let ln_n = nf.ln();
    let (mean, sd) = if n <= 11 {
        let gamma = poly(&G, nf);
        if t >= gamma {
            return Ok(ShapiroWilk { w, p: SMALL });
        }
        t = -(gamma - t).ln();
        (poly(&C3, nf), poly(&C4, nf).exp())
    } else {
        (poly(&C5, ln_n), poly(&C6, ln_n).exp())
    };
    Ok(ShapiroWilk {
        w,
        p: alnorm_upper((t - mean) / sd),
    })
}

/// The coefficients a_1 >= ... of the lower half of the order statistics (AS R94), n/2 of them.
fn coefficients(n: usize) -> Vec<f64> {
    let half = n / 2;
    if n == 3 {
        return vec![std::f64::consts::SQRT_2 / 2.0];
    }
    let nf = n as f64;
    // Blom's approximation to the expected normal order statistics (negative: lower half).
    let m: Vec<f64> = (0..half)
        .map(|i| ppnd((i as f64 + 1.0 - 0.375) / (nf + 0.25)))
        .collect();
    let summ2 = 2.0 * m.iter().map(|v| v * v).sum::<f64>();
    let ssumm2 = summ2.sqrt();
    let rsn = 1.0 / nf.sqrt();
    let a1 = poly(&C1, rsn) - m[0] / ssumm2;
    let mut a = m.clone();
    // The one or two extreme coefficients come from Royston's polynomials; the rest are
    // Blom's scores rescaled so that the squares of all n coefficients sum to one.
    let (first_scaled, fac) = if n > 5 {
        let a2 = -m[1] / ssumm2 + poly(&C2, rsn);
        let fac = ((summ2 - 2.0 * m[0] * m[0] - 2.0 * m[1] * m[1])
            / (1.0 - 2.0 * a1 * a1 - 2.0 * a2 * a2))
            .sqrt();
        a[1] = a2;
        (2, fac)
    } else {
        let fac = ((summ2 - 2.0 * m[0] * m[0]) / (1.0 - 2.0 * a1 * a1)).sqrt();
        (1, fac)
    };
    a[0] = a1;
    for v in &mut a[first_scaled..] {
        *v *= -1.0 / fac;
    }
    a
}

/// Evaluates `c[0] + c[1] x + ... ` by Horner's rule, in the order AS R94's `POLY` uses.
fn poly(c: &[f64], x: f64) -> f64 {
    let last = c.len() - 1;
    if last == 0 {
        return c[0];
    }
    let mut p = x * c[last];
    for &ci in c[1..last].iter().rev() {
        p = (p + ci) * x;
    }
    c[0] + p
}

/// The normal quantile by AS 111 (`PPND`, Beasley and Springer 1977), about 7 digits.
fn ppnd(p: f64) -> f64 {
    const SPLIT: f64 = 0.42;
    const A: [f64; 4] = [
        2.50662823884,
        -18.61500062529,
        41.39119773534,
        -25.44106049637,
    ];
    const B: [f64; 4] = [
        -8.47351093090,
        23.08336743743,
        -21.06224101826,
        3.13082909833,
    ];
    const C: [f64; 4] = [-2.78718931138, -2.29796479134, 4.85014127135, 2.32121276858];
    const D: [f64; 2] = [3.54388924762, 1.63706781897];
    let q = p - 0.5;
    if q.abs() <= SPLIT {
        let r = q * q;
        let num = q * (((A[3] * r + A[2]) * r + A[1]) * r + A[0]);
        return num / ((((B[3] * r + B[2]) * r + B[1]) * r + B[0]) * r + 1.0);
    }
    let tail = if q > 0.0 { 1.0 - p } else { p };
    if tail <= 0.0 {
        return 0.0;
    }
    let r = (-tail.ln()).sqrt();
    let v = (((C[3] * r + C[2]) * r + C[1]) * r + C[0]) / ((D[1] * r + D[0]) * r + 1.0);
    if q < 0.0 { -v } else { v }
}

/// The upper normal tail P(Z > x) by AS 66 (`ALNORM`, Hill 1973, with its 2001 range change).
fn alnorm_upper(x: f64) -> f64 {
    const LTONE: f64 = 7.0;
    const UTZERO: f64 = 38.0;
    const CON: f64 = 1.28;
    let (upper, z) = if x > 0.0 { (true, x) } else { (false, -x) };
    if !(z <= LTONE || (upper && z <= UTZERO)) {
        return if upper { 0.0 } else { 1.0 };
    }
    let y = 0.5 * z * z;
    let tail = if z <= CON {
        0.5 - z
            * (0.398942280444
                - 0.399903438504 * y
                    / (y + 5.75885480458
                        - 29.8213557808
                            / (y + 2.62433121679 + 48.6959930692 / (y + 5.92885724438))))
    } else {
        0.398942280385 * (-y).exp()
            / (z - 3.8052e-8
                + 1.00000615302
                    / (z + 3.98064794e-4
                        + 1.98615381364
                            / (z - 0.151679116635
                                + 5.29330324926
                                    / (z + 4.8385912808
                                        - 15.1508972451
                                            / (z + 0.742380924027
                                                + 30.789933034 / (z + 3.99019417011))))))
    };
    if upper { tail } else { 1.0 - tail }
}
