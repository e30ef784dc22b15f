//! The exact sign test on paired differences: how surely one of two algorithms solves fewer of
//! the same tasks than the other.
//!
//! With one seed a task is solved or not, so the differences of two algorithms' per-task success
//! are -1, 0 or +1, and the sign test on them is McNemar's exact test: the tasks solved by both
//! or by neither carry no information and are left out, and under the null hypothesis (neither
//! algorithm is the likelier to solve a task the other does not) each of the `n` discordant
//! tasks falls either way with probability 1/2. The one-sided p that the positive sign is the
//! likelier is `P(X >= positive)` for `X ~ Binomial(n, 1/2)`, what
//! `scipy.stats.binomtest(positive, n, 0.5, alternative="greater").pvalue` gives. With several
//! seeds the differences are of per-task success rates and the test is the sign test proper
//! (a task counts by the sign of its difference).

use serde::Serialize;
use statrs::distribution::{Binomial, DiscreteCDF};

/// The counts and the one-sided p of a sign test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SignTest {
    /// Pairs whose difference is positive.
    pub positive: u64,
    /// Pairs whose difference is negative.
    pub negative: u64,
    /// Pairs whose difference is zero, left out of the test.
    pub zeros: u64,
    /// The one-sided p that positive differences are the likelier: `P(X >= positive)` for
    /// `X ~ Binomial(positive + negative, 1/2)`; 1 when no difference is non-zero.
    pub p_greater: f64,
}

impl SignTest {
    /// The test on counts already made.
    pub fn from_counts(positive: u64, negative: u64, zeros: u64) -> SignTest {
        let n = positive + negative;
        let p_greater = if positive == 0 {
            1.0
        } else {
            // sf(x) is P(X > x), so P(X >= positive) is sf(positive - 1).
            Binomial::new(0.5, n)
                .expect("1/2 is a probability")
                .sf(positive - 1)
        };
        SignTest {
            positive,
            negative,
            zeros,
            p_greater,
        }
    }
}

/// The sign test of `differences`: a NaN difference has no sign and counts among the zeros.
pub fn sign_test(differences: impl IntoIterator<Item = f64>) -> SignTest {
    let (mut positive, mut negative, mut zeros) = (0, 0, 0);
    for d in differences {
        if d > 0.0 {
            positive += 1;
        } else if d < 0.0 {
            negative += 1;
        } else {
            zeros += 1;
        }
    }
    SignTest::from_counts(positive, negative, zeros)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `P(X >= k)` for `X ~ Binomial(n, 1/2)` as one exact integer sum divided once: the
    /// binomial coefficients up to n = 120 fit a u128 (2^120 does too), so the only rounding is
    /// that of the two conversions and the division.
    fn exact_upper_tail(k: u64, n: u64) -> f64 {
        let mut c: u128 = 1; // C(n, 0)
        let mut tail: u128 = 0;
        for i in 0..=n {
            if i >= k {
                tail += c;
            }
            // C(n, i + 1) = C(n, i) (n - i) / (i + 1), exact at every step.
            c = c * u128::from(n - i) / u128::from(i + 1);
        }
        tail as f64 / (1u128 << n) as f64
    }

    #[track_caller]
    fn close(got: f64, want: f64) {
        // statrs's incomplete beta is good to a few units in the 15th digit.
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "{got:e} against {want:e}"
        );
    }

    #[test]
    fn known_tails() {
        // Four discordant tasks all one way: 1/16; five of six: (6 + 1) / 64.
        close(SignTest::from_counts(4, 0, 296).p_greater, 0.0625);
        close(SignTest::from_counts(5, 1, 0).p_greater, 7.0 / 64.0);
        assert_eq!(SignTest::from_counts(0, 3, 0).p_greater, 1.0);
        assert_eq!(SignTest::from_counts(0, 0, 300).p_greater, 1.0);
    }

    #[test]
    fn counts_signs_and_leaves_zeros_and_nan_out() {
        let t = sign_test([1.0, -1.0, 0.0, 0.5, f64::NAN, -0.0, 1.0]);
        assert_eq!((t.positive, t.negative, t.zeros), (3, 1, 3));
        assert_eq!(t.p_greater, SignTest::from_counts(3, 1, 0).p_greater);
    }

    proptest! {
        /// statrs's regularised incomplete beta against the exact sum, over every n the test can
        /// meet on a few hundred tasks' discordant pairs (relative error, which matters for the
        /// small tails a decisive result has).
        #[test]
        fn the_tail_is_the_exact_binomial_sum(n in 1u64..=120, k_frac in 0.0f64..=1.0) {
            let k = ((n as f64) * k_frac).round() as u64;
            let got = SignTest::from_counts(k, n - k, 0).p_greater;
            let want = if k == 0 { 1.0 } else { exact_upper_tail(k, n) };
            prop_assert!((got - want).abs() <= 1e-9 * want, "n {n} k {k}: {got:e} against {want:e}");
        }

        /// More positive signs among the same pairs never raise the p.
        #[test]
        fn the_tail_falls_as_positives_rise(n in 1u64..=300, k in 0u64..300) {
            let k = k % n;
            let lower = SignTest::from_counts(k, n - k, 0).p_greater;
            let higher = SignTest::from_counts(k + 1, n - k - 1, 0).p_greater;
            prop_assert!(higher <= lower);
        }
    }
}
