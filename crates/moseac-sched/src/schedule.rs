//! The closed forms of the schedule: alpha_eps from alpha_m (Definition 3) and the slope of the
//! episode-average rewards that the trend check reads (Definition 5).

/// The per-step penalty alpha_eps that Definition 3 ties to the gain alpha_m:
/// `0.2 * (1 - 1 / (1 + exp(-alpha_m + 1)))`.
///
/// It is computed as the algebraically equal `0.2 / (1 + exp(alpha_m - 1))`, which does not
/// cancel to zero: the value stays strictly inside (0, 0.2) for every alpha_m in [-35, 709],
/// whereas the literal form reaches exactly 0 once alpha_m passes about 38. It falls as alpha_m
/// grows and equals 0.1 at alpha_m = 1.
///
/// ```
/// use moseac_sched::alpha_eps_for;
/// assert_eq!(alpha_eps_for(1.0), 0.1);
/// assert!(alpha_eps_for(1.5) < 0.1);
/// let literal = |m: f64| 0.2 * (1.0 - 1.0 / (1.0 + (-m + 1.0).exp()));
/// assert!((alpha_eps_for(3.0) - literal(3.0)).abs() < 1e-15);
/// ```
pub fn alpha_eps_for(alpha_m: f64) -> f64 {
    // Definition 3, with 1 - sigmoid(x) = 1 / (1 + exp(-x)) evaluated at x = 1 - alpha_m.
    0.2 / (1.0 + (alpha_m - 1.0).exp())
}

/// The least-squares slope k_R of `averages` over their index 1..n (Definition 4), or `None`
/// for fewer than two values.
///
/// Definition 4's closed form `(n Σ i·y_i - Σ i Σ y_i) / (n Σ i² - (Σ i)²)` is evaluated in
/// centred form, pairing the first value with the last, the second with the second-to-last, and
/// so on: `Σ_i (n + 1 - 2i) (y_{n+1-i} - y_i) / (n (n² - 1) / 6)`. This is the same number in exact
/// arithmetic, but it never subtracts two large sums, so a common offset of the averages
/// (episode averages sit near -500 or +500 when terminal rewards dominate) costs no precision.
/// It also makes the slope of a reversed list exactly the negation, and the slope of a strictly
/// increasing (decreasing) list strictly positive (negative) barring underflow. The middle value
/// of an odd count has weight zero and is not read; any other NaN average makes the slope NaN
/// (which raises nothing), and an infinite one makes it infinite or NaN.
///
/// ```
/// use moseac_sched::slope;
/// assert_eq!(slope(&[1.0, 2.0, 3.0]), Some(1.0));
/// assert_eq!(slope(&[5.0, 3.0]), Some(-2.0));
/// assert_eq!(slope(&[4.0, 1.0, 4.0]), Some(0.0));
/// assert_eq!(slope(&[7.0]), None);
/// ```
pub fn slope(averages: &[f64]) -> Option<f64> {
    let n = averages.len();
    if n < 2 {
        return None;
    }
    // Definition 4, centred: Σ (i - x̄) y_i with x̄ = (n + 1) / 2, summed over mirrored pairs and
    // doubled so that the weights n + 1 - 2i are integers >= 1.
    let twice_numerator: f64 = (0..n / 2)
        .map(|i| {
            let weight = (n - 1 - 2 * i) as f64;
            weight * (averages[n - 1 - i] - averages[i])
        })
        .sum();
    // Twice Σ (i - x̄)², which equals n Σ i² - (Σ i)² divided by n / 2.
    let nf = n as f64;
    let twice_denominator = nf * (nf * nf - 1.0) / 6.0;
    Some(twice_numerator / twice_denominator)
}
