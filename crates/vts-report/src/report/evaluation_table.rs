//! `## Evaluation on the 300 tasks`: each algorithm's evaluation pooled over its seeds.

use std::fmt::Write as _;

use super::context::Report;
use crate::markdown::f3;
use crate::paper::EVAL_TASKS;

/// One row per finished algorithm: success, crashes, energy, time and returns.
pub fn write(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "## Evaluation on the {EVAL_TASKS} tasks\n");
    let _ = writeln!(
        w,
        "Pooled over seeds. Energy is the number of actions per task, time the episode's duration; \
         every task counts, crashed and timed-out ones included. Success is the share of \
         (seed, task) episodes that reached the goal; a task counts as solved only if every seed \
         solved it.\n"
    );
    let _ = writeln!(
        w,
        "| Algorithm | Seeds | Tasks | Success | Solved by every seed | Crash | Energy mean (SD) | Time mean (SD), s | Return | Task return |"
    );
    let _ = writeln!(
        w,
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for (algo, _) in &r.groups {
        if let Some(e) = r.evaluation.get(algo) {
            let _ = writeln!(
                w,
                "| {algo} | {} | {} | {} | {} | {} | {} ({}) | {} ({}) | {} | {} |",
                e.seeds,
                e.tasks,
                f3(e.success_rate),
                e.tasks_solved,
                f3(e.crash_rate),
                f3(e.energy_mean),
                f3(e.energy_sd),
                f3(e.time_mean),
                f3(e.time_sd),
                f3(e.return_mean),
                f3(e.task_return_mean)
            );
        } else {
            let _ = writeln!(w, "| {algo} | not evaluated | | | | | | | | |");
        }
    }
    let _ = writeln!(w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{manifest, report, runs};

    #[test]
    fn the_table_pools_the_hand_made_rows() {
        let mut runs = runs(12_000);
        let mut unevaluated = runs[0].clone();
        unevaluated.algo = "ctco".into();
        unevaluated.eval = None;
        runs.push(unevaluated);
        let m = manifest();
        let mut md = String::new();
        write(&report(&runs, &m), &mut md);
        // MOSEAC's energies 3, 4, 5, 3, 4, 5, 3, 4: mean 3.875; times 0.90 to 0.97.
        assert!(
            md.contains("| moseac | 1 | 8 | 1.000 | 8 | 0.000 | 3.875 (0.835) | 0.935 (0.024) |"),
            "{md}"
        );
        // SEAC timed out on one task at 500 actions and 25 s.
        assert!(
            md.contains("| seac | 1 | 8 | 0.875 | 7 | 0.000 | 67.125 ("),
            "{md}"
        );
        assert!(
            md.contains("| ctco | not evaluated | | | | | | | | |"),
            "{md}"
        );
    }
}
