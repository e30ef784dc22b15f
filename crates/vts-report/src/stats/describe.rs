//! Descriptive statistics: the one place where a mean and a sample standard deviation are
//! computed, for the statistics tables, the evaluation summary and the figures alike.

use anyhow::{Result, ensure};
use serde::Serialize;

/// The arithmetic mean of `xs`, summed in order; NaN for no values.
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// The arithmetic mean and the sample variance (ddof = 1) of `xs`, summed in order.
///
/// The mean of no values and the variance of fewer than two are NaN; callers that must skip
/// non-finite values filter them first.
pub fn mean_var(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = mean(xs);
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        f64::NAN
    };
    (mean, var)
}

/// The arithmetic mean and the sample standard deviation (ddof = 1) of `xs`: NaN where
/// [`mean_var`] gives NaN.
pub fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let (mean, var) = mean_var(xs);
    (mean, var.sqrt())
}

/// The descriptives of one column, as in the paper's descriptive-statistics table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Descriptives {
    /// The number of values.
    pub n: usize,
    /// The arithmetic mean, in the column's unit.
    pub mean: f64,
    /// The sample standard deviation (ddof = 1), in the column's unit.
    pub sd: f64,
    /// The standard error of the mean, `sd / sqrt(n)`, in the column's unit.
    pub se: f64,
    /// The coefficient of variation `sd / mean`, as a ratio (not a percentage).
    pub cv: f64,
}

/// Computes the descriptives of `x`; fails for fewer than two values (no sample SD).
pub fn descriptives(x: &[f64]) -> Result<Descriptives> {
    let n = x.len();
    ensure!(n >= 2, "descriptives need at least 2 values, got {n}");
    let (mean, sd) = mean_sd(x);
    Ok(Descriptives {
        n,
        mean,
        sd,
        se: sd / (n as f64).sqrt(),
        cv: sd / mean,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_sd_of_a_known_sample() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, squared deviations sum to 32, so the sample
        // variance is 32 / 7.
        let xs = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        let (mean, var) = mean_var(&xs);
        assert_eq!(mean, 5.0);
        assert!((var - 32.0 / 7.0).abs() < 1e-12, "{var}");
        let (_, sd) = mean_sd(&xs);
        assert!((sd - (32.0f64 / 7.0).sqrt()).abs() < 1e-12, "{sd}");
    }

    #[test]
    fn too_few_values_give_nan_not_a_number_that_looks_real() {
        let (mean, var) = mean_var(&[]);
        assert!(mean.is_nan() && var.is_nan());
        let (mean, sd) = mean_sd(&[3.5]);
        assert_eq!(mean, 3.5);
        assert!(sd.is_nan());
        let err = descriptives(&[3.5]).unwrap_err();
        assert!(err.to_string().contains("at least 2 values"), "{err}");
    }

    #[test]
    fn descriptives_derive_se_and_cv_from_the_sd() {
        let d = descriptives(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(d.n, 4);
        assert_eq!(d.mean, 2.5);
        let sd = (5.0f64 / 3.0).sqrt();
        assert!((d.sd - sd).abs() < 1e-12);
        assert!((d.se - sd / 2.0).abs() < 1e-12);
        assert!((d.cv - sd / 2.5).abs() < 1e-12);
    }
}
