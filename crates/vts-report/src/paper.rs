//! The paper's numbers (Section 5, Tables 3-5: its budget, its 300 tasks, its means, z and p)
//! and the report's verdicts on its two claims, that MOSEAC uses less energy and less time than
//! SEAC.
//!
//! A claim is supported when MOSEAC's mean is lower and the one-sided Wilcoxon p is below
//! [`ALPHA`]; the verdict rests on the comparison over all tasks, and why is argued at
//! [`verdict`].

use crate::comparison::Comparison;
use crate::markdown::{f3, pval};

/// Environment steps per run in the paper: its Section 5 trains 3e6.
pub const PAPER_STEPS: u64 = 3_000_000;

/// The number of evaluation tasks every trained policy is evaluated on (the paper's 300), as
/// the run directory's format defines the protocol.
pub use vts_run::protocol::EVAL_TASKS;

/// The paper's headline numbers (Section 5, Tables 3-5): mean (SD) per task and the Wilcoxon
/// z and one-sided p for "MOSEAC lower".
pub struct PaperRow {
    /// What is compared, with its unit.
    pub quantity: &'static str,
    /// MOSEAC's mean and SD.
    pub moseac: (f64, f64),
    /// SEAC's mean and SD.
    pub seac: (f64, f64),
    /// The Wilcoxon z, which the paper computes with the variance that ignores ties
    /// ([`crate::stats::Wilcoxon::z_untied`]).
    pub z: f64,
    /// The one-sided p, as published.
    pub p: f64,
}

/// The paper's energy and time rows, in that order.
pub const PAPER: [PaperRow; 2] = [
    PaperRow {
        quantity: "energy (actions per task)",
        moseac: (3.120, 0.424),
        seac: (3.193, 0.451),
        z: -1.823,
        p: 0.020,
    },
    PaperRow {
        quantity: "time (s per task)",
        moseac: (0.905, 0.125),
        seac: (0.935, 0.127),
        z: -2.669,
        p: 0.004,
    },
];

/// The significance level of the one-sided test for "MOSEAC lower".
pub const ALPHA: f64 = 0.05;

/// The success rate on the evaluation tasks (pooled over seeds) from which both MOSEAC and SEAC
/// count as trained to the task, so that a budget below the paper's is reported as a plain note
/// rather than a warning that the run is no evidence.
pub const SOLVED_RATE: f64 = 0.95;

/// A budget as a percentage of the paper's.
pub fn budget_fraction(steps: i64) -> f64 {
    100.0 * steps as f64 / PAPER_STEPS as f64
}

/// What one comparison says about a claim that MOSEAC is lower.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outcome {
    /// MOSEAC's mean is below SEAC's.
    pub lower: bool,
    /// The one-sided p is below [`ALPHA`].
    pub significant: bool,
}

impl Outcome {
    /// Whether the comparison supports the claim: lower, and significantly.
    pub fn supports(self) -> bool {
        self.lower && self.significant
    }
}

/// The outcome of a comparison, or `None` if it has no statistics.
pub fn outcome(c: &Comparison) -> Option<Outcome> {
    match c {
        Comparison::Done { stats, .. } => Some(Outcome {
            lower: stats.descriptives.a.mean < stats.descriptives.b.mean,
            significant: stats.wilcoxon.p_less < ALPHA,
        }),
        Comparison::Missing { .. } => None,
    }
}

/// The report's verdict on the paper's two claims, from the all-task comparisons.
///
/// The verdict always rests on [`Basis::AllTasks`], never on [`Basis::SolvedByBoth`], and the
/// rule does not switch with the run's success rates. Keeping only the tasks both solved selects
/// tasks by the policies' own outcome: a policy that times out on the hard tasks has exactly
/// those dropped, and a 500-action timeout is the largest energy cost there is. Over all tasks
/// each failure counts at the cost it had, no task is chosen after the fact, and when both
/// policies solve every task the two comparisons are the same. The solved-pairs comparison is
/// what to hold beside the paper's means, which are over solved tasks, so the report gives it in
/// the headline and beside the paper's numbers, not as the verdict.
///
/// [`Basis::AllTasks`]: crate::comparison::Basis::AllTasks
/// [`Basis::SolvedByBoth`]: crate::comparison::Basis::SolvedByBoth
pub fn verdict(energy: &Comparison, time: &Comparison) -> &'static str {
    let supports = |c| outcome(c).map(Outcome::supports);
    match (supports(energy), supports(time)) {
        (Some(true), Some(true)) => {
            "This run supports both of the paper's claims: MOSEAC uses significantly less energy and time than SEAC."
        }
        (Some(true), _) => "This run supports the paper's claim on energy but not on time.",
        (_, Some(true)) => "This run supports the paper's claim on time but not on energy.",
        (None, None) => {
            "This run cannot test the paper's claims: MOSEAC and SEAC were not both trained and evaluated."
        }
        _ => "This run does not support the paper's claims on energy or time.",
    }
}

/// The plain sentence on one claim, of "this run".
pub fn claim_sentence(quantity: &str, c: &Comparison) -> String {
    claim_sentence_of("this run", quantity, c)
}

/// The plain sentence on one claim, of `who` ("this run", "their evaluation"): a subject that
/// takes a verb in the singular.
pub fn claim_sentence_of(who: &str, quantity: &str, c: &Comparison) -> String {
    match c {
        Comparison::Missing { missing } => {
            format!("On {quantity} {who} cannot say: {missing}.")
        }
        Comparison::Done { stats, tasks } => {
            let (a, b) = (stats.descriptives.a.mean, stats.descriptives.b.mean);
            let p = stats.wilcoxon.p_less;
            let (lower, sig) = (a < b, p < ALPHA);
            let nums = format!(
                "MOSEAC {} against SEAC {} over {tasks} tasks, one-sided Wilcoxon p = {}",
                f3(a),
                f3(b),
                pval(p)
            );
            match (lower, sig) {
                (true, true) => format!(
                    "On {quantity} {who} **supports** the paper: MOSEAC is significantly lower ({nums})."
                ),
                (true, false) => format!(
                    "On {quantity} {who} points the paper's way but **does not support** it: \
                     MOSEAC is lower, not significantly ({nums})."
                ),
                // The mean and the signed ranks can disagree: a few long episodes (timeouts)
                // raise a mean that most tasks' differences, ranked, do not.
                (false, true) => format!(
                    "On {quantity} {who} **does not support** the paper: MOSEAC's mean is not \
                     lower ({} against SEAC {} over {tasks} tasks), although the signed ranks of \
                     the tasks' non-zero differences favour MOSEAC (one-sided Wilcoxon \
                     signed-rank p = {}: the test ranks each task's difference, so a few very \
                     long episodes weigh less in it than in the mean).",
                    f3(a),
                    f3(b),
                    pval(p)
                ),
                (false, false) => format!(
                    "On {quantity} {who} **does not support** the paper: MOSEAC is not lower ({nums})."
                ),
            }
        }
    }
}

/// One sentence on the comparisons over the tasks both solved, for the headline.
pub fn solved_sentence(energy: &Comparison, time: &Comparison) -> String {
    let part = |c: &Comparison, unit: &str| match c {
        Comparison::Done { stats, .. } => format!(
            "MOSEAC {}{unit} against SEAC {}{unit} (one-sided p = {})",
            f3(stats.descriptives.a.mean),
            f3(stats.descriptives.b.mean),
            pval(stats.wilcoxon.p_less)
        ),
        Comparison::Missing { missing } => format!("no statistics ({missing})"),
    };
    let tasks = match (energy, time) {
        (Comparison::Done { tasks, .. }, _) | (_, Comparison::Done { tasks, .. }) => {
            format!("the {tasks} tasks both solved")
        }
        _ => "the tasks both solved".to_owned(),
    };
    format!(
        "Over {tasks} (the paper's basis), energy is {} and time {}.",
        part(energy, " actions"),
        part(time, " s")
    )
}

/// The paper's energy and time rows as a markdown table, each followed by a row of ours over
/// the tasks both solved (`solved_label`) and one over all tasks (`all_label`): `rows` holds
/// those two comparisons for energy, then for time.
pub fn table_beside_paper(
    w: &mut String,
    rows: [(&Comparison, &Comparison); 2],
    solved_label: &str,
    all_label: &str,
) {
    use std::fmt::Write as _;
    let _ = writeln!(
        w,
        "| Quantity | | MOSEAC mean (SD) | SEAC mean (SD) | Wilcoxon z | z, ties ignored | one-sided p |\n| --- | --- | ---: | ---: | ---: | ---: | ---: |"
    );
    for (row, (solved, all)) in PAPER.iter().zip(rows) {
        let _ = writeln!(
            w,
            "| {} | paper | {} ({}) | {} ({}) | | {} | {} |",
            row.quantity,
            f3(row.moseac.0),
            f3(row.moseac.1),
            f3(row.seac.0),
            f3(row.seac.1),
            f3(row.z),
            f3(row.p)
        );
        for (label, c) in [(solved_label, solved), (all_label, all)] {
            match c {
                Comparison::Done { stats: s, .. } => {
                    let (a, b) = (&s.descriptives.a, &s.descriptives.b);
                    let _ = writeln!(
                        w,
                        "| | {label} | {} ({}) | {} ({}) | {} | {} | {} |",
                        f3(a.mean),
                        f3(a.sd),
                        f3(b.mean),
                        f3(b.sd),
                        f3(s.wilcoxon.z),
                        f3(s.wilcoxon.z_untied),
                        pval(s.wilcoxon.p_less)
                    );
                }
                Comparison::Missing { .. } => {
                    let _ = writeln!(w, "| | {label} | n/a | n/a | n/a | n/a | n/a |");
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::stats::paired;

    /// A comparison of these MOSEAC and SEAC columns.
    pub(crate) fn done(a: &[f64], b: &[f64]) -> Comparison {
        Comparison::Done {
            tasks: a.len(),
            stats: paired(a, b).unwrap(),
        }
    }

    /// MOSEAC lower on each of 12 tasks: exact one-sided p = 1 / 4096.
    pub(crate) fn lower() -> Comparison {
        let a: Vec<f64> = (0..12).map(|i| 3.0 + 0.1 * i as f64).collect();
        let b: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.5 + 0.01 * i as f64)
            .collect();
        done(&a, &b)
    }

    /// MOSEAC lower on 3 of 5 tasks and higher on 2: lower on average, not significantly.
    fn lower_not_significant() -> Comparison {
        done(&[1.0, 2.0, 3.0, 4.0, 5.5], &[1.5, 2.7, 3.6, 3.9, 5.3])
    }

    /// MOSEAC higher on each of 12 tasks.
    fn higher() -> Comparison {
        let a: Vec<f64> = (0..12).map(|i| 3.0 + 0.1 * i as f64).collect();
        let b: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(i, x)| x - 0.5 - 0.01 * i as f64)
            .collect();
        done(&a, &b)
    }

    fn missing() -> Comparison {
        Comparison::Missing {
            missing: "no finished and evaluated run of SEAC".into(),
        }
    }

    #[test]
    fn outcomes_follow_the_mean_and_the_one_sided_p() {
        let o = |c: &Comparison| outcome(c).unwrap();
        assert!(o(&lower()).supports());
        let weak = o(&lower_not_significant());
        assert!(weak.lower && !weak.significant && !weak.supports());
        let up = o(&higher());
        assert!(!up.lower && !up.significant);
        assert_eq!(outcome(&missing()), None);
    }

    #[test]
    fn verdicts_of_constructed_comparisons() {
        assert!(verdict(&lower(), &lower()).starts_with("This run supports both"));
        assert_eq!(
            verdict(&lower(), &higher()),
            "This run supports the paper's claim on energy but not on time."
        );
        assert_eq!(
            verdict(&lower_not_significant(), &lower()),
            "This run supports the paper's claim on time but not on energy."
        );
        assert!(verdict(&missing(), &missing()).starts_with("This run cannot test"));
        assert_eq!(
            verdict(&higher(), &missing()),
            "This run does not support the paper's claims on energy or time."
        );
    }

    #[test]
    fn claim_sentences_quote_the_numbers() {
        let s = claim_sentence("energy", &lower());
        assert!(
            s.starts_with("On energy this run **supports** the paper")
                && s.contains("over 12 tasks")
                && s.contains("p = 2.44e-4"),
            "{s}"
        );
        let s = claim_sentence("time", &lower_not_significant());
        assert!(
            s.contains("points the paper's way but **does not support**"),
            "{s}"
        );
        let s = claim_sentence("time", &higher());
        assert!(s.contains("MOSEAC is not lower"), "{s}");
        // Lower on 11 of 12 tasks, but one timeout far higher: the mean and the signed ranks
        // disagree, and the sentence says both without contradicting itself.
        let b: Vec<f64> = (0..12).map(|i| 3.0 + 0.1 * i as f64).collect();
        let mut a: Vec<f64> = b.iter().map(|x| x - 0.5).collect();
        a[11] = b[11] + 100.0;
        let s = claim_sentence("time", &done(&a, &b));
        assert!(
            s.contains("**does not support**")
                && s.contains("MOSEAC's mean is not lower (")
                && s.contains("the signed ranks of the tasks' non-zero differences favour MOSEAC")
                && !s.contains("MOSEAC is not lower ("),
            "{s}"
        );
        assert_eq!(
            claim_sentence("energy", &missing()),
            "On energy this run cannot say: no finished and evaluated run of SEAC."
        );
    }

    #[test]
    fn the_solved_sentence_names_its_tasks() {
        let s = solved_sentence(&lower(), &missing());
        assert!(
            s.starts_with("Over the 12 tasks both solved (the paper's basis), energy is MOSEAC 3.550 actions against SEAC 4.105 actions")
                && s.ends_with("time no statistics (no finished and evaluated run of SEAC)."),
            "{s}"
        );
        assert!(solved_sentence(&missing(), &missing()).starts_with("Over the tasks both solved"));
    }

    #[test]
    fn the_papers_rows_are_energy_then_time_and_a_budget_is_a_share_of_its_steps() {
        assert!(PAPER[0].quantity.starts_with("energy") && PAPER[1].quantity.starts_with("time"));
        assert!(PAPER.iter().all(|r| r.moseac.0 < r.seac.0 && r.p < ALPHA));
        assert_eq!(budget_fraction(300_000), 10.0);
    }
}
