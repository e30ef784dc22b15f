//! `## Against the optimum`: each policy's time and actions beside the lower bound and the best
//! plan found for the same tasks ([`crate::optimum`]), the paper's means beside the optimum's,
//! the figure, and the tasks furthest from their optimum.

use std::fmt::Write as _;
use std::path::Path;

use super::context::{Figure, Report};
use crate::markdown::{cell, f3};
use crate::optimum::{AgainstOptimum, AlgoGap, scatter};
use crate::paper::PAPER;

/// Draws the figure of policy time against plan time into `fig_dir`, or says why it is not.
pub fn figure(against: &AgainstOptimum, fig_dir: &Path) -> Figure {
    let stem = "optimum";
    let result = crate::figures::optimum_scatter(&scatter(against), &fig_dir.join(stem));
    Figure {
        title: "Policy time against the best plan's, one dot per solved task".to_owned(),
        file: format!("figures/{stem}.svg"),
        missing: result.err().map(|e| format!("{e:#}")),
    }
}

/// The tasks listed per algorithm as furthest from their optimum.
const FURTHEST: usize = 5;

/// The tables, the figure and the furthest tasks, or why there are none.
pub fn write(r: &Report<'_>, w: &mut String) {
    let o = &r.optimum;
    let _ = writeln!(w, "## Against the optimum\n");
    let _ = writeln!(
        w,
        "For each task, the **lower bound** is a time no controller can beat, from the \
         environment's dynamics in closed form; the **best plan** is the quickest sequence of at \
         most a few actions that a direct search found through the environment itself (so an \
         upper bound on the optimum, exact where it meets the bound); **fewest actions** is the \
         fewest of any plan the search saw reach the goal (docs/optimum.md). {}\n",
        o.source
    );
    if o.solved.is_empty() {
        let _ = writeln!(w, "No evaluated algorithm to hold against it.\n");
        return;
    }
    solved_table(r, w);
    pairs_table(r, w);
    if let Some(f) = &o.figure {
        match &f.missing {
            None => {
                let _ = writeln!(w, "![{}]({})\n", cell(&f.title), f.file);
            }
            Some(why) => {
                let _ = writeln!(w, "Figure not drawn: {}\n", cell(why));
            }
        }
    }
    furthest(r, w);
}

/// Each algorithm over the tasks it solved.
fn solved_table(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(
        w,
        "Each algorithm over the tasks every one of its seeds solved (the policy's numbers are \
         means over seeds per task, then over tasks):\n"
    );
    let _ = writeln!(
        w,
        "| Algorithm | Tasks | Policy time, s | Best plan, s | Lower bound, s | Policy time / plan time | Policy actions | Fewest actions | Actions - fewest |\n\
         | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for (algo, gap) in &r.optimum.solved {
        match gap {
            Ok(g) if !g.tasks.is_empty() => {
                let _ = writeln!(
                    w,
                    "| {algo} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    g.tasks.len(),
                    f3(g.policy_time()),
                    f3(g.plan_time()),
                    f3(g.lower_bound()),
                    f3(g.time_ratio()),
                    f3(g.policy_actions()),
                    f3(g.fewest_actions()),
                    f3(g.extra_actions())
                );
            }
            Ok(_) => {
                let _ = writeln!(w, "| {algo} | 0 | no task solved | | | | | | |");
            }
            Err(why) => {
                let _ = writeln!(w, "| {algo} | n/a | {} | | | | | | |", cell(why));
            }
        }
    }
    let _ = writeln!(w);
    for (algo, n) in &r.optimum.unplanned {
        let _ = writeln!(
            w,
            "- {algo} solved {n} task{} on which the search found no plan; {} left out.",
            if *n == 1 { "" } else { "s" },
            if *n == 1 { "it is" } else { "they are" }
        );
    }
    if !r.optimum.unplanned.is_empty() {
        let _ = writeln!(w);
    }
    fixed_rate_notes(r, w);
}

/// What the action columns mean for an algorithm that acts at a fixed rate: its actions are its
/// time over its step by construction, so the fewest actions of a plan that chooses its
/// durations is no mark for it; the fewest it could take at its rate is.
fn fixed_rate_notes(r: &Report<'_>, w: &mut String) {
    let mut any = false;
    for (algo, gap) in &r.optimum.solved {
        let Ok(g) = gap else { continue };
        let Some(duration) = fixed_duration(r, algo) else {
            continue;
        };
        if g.tasks.is_empty() {
            continue;
        }
        any = true;
        let _ = writeln!(
            w,
            "- {algo} acts at {rate} Hz, so its actions are its time times {rate}, rounded up, by \
             construction, and the fewest actions above (of a plan that chooses its durations) \
             are no mark for it: at its rate no controller takes fewer than {} actions on average \
             on its {} tasks (each task's lower bound times {rate}, rounded up), against its {}. \
             Its distance from the optimum is the time ratio.",
            f3(g.fewest_fixed_rate_actions(duration)),
            g.tasks.len(),
            f3(g.policy_actions()),
            rate = hz(duration)
        );
    }
    if any {
        let _ = writeln!(w);
    }
}

/// A fixed step's rate in Hz: a whole number where it is one (0.05 s is 20 Hz), else three
/// decimals.
fn hz(duration: f64) -> String {
    let rate = 1.0 / duration;
    if (rate - rate.round()).abs() < 1e-9 {
        format!("{}", rate.round())
    } else {
        f3(rate)
    }
}

/// The step of `algo`'s runs if they act at a fixed rate (`action.kind = "fixed"` in each run's
/// `config.toml`, all with the same `action.duration`).
fn fixed_duration(r: &Report<'_>, algo: &str) -> Option<f64> {
    let (_, runs) = r.groups.iter().find(|(a, _)| a == algo)?;
    let mut durations = runs.iter().map(|run| {
        let action = run.config.as_ref()?.get("action")?.as_table()?;
        (action.get("kind")?.as_str()? == "fixed")
            .then(|| action.get("duration")?.as_float())
            .flatten()
    });
    let first = durations.next()??;
    durations.all(|d| d == Some(first)).then_some(first)
}

/// The paper's MOSEAC and SEAC means beside this run's and the optimum's over the tasks both
/// solved.
fn pairs_table(r: &Report<'_>, w: &mut String) {
    let [energy, time] = [&PAPER[0], &PAPER[1]];
    match &r.optimum.pairs {
        Ok([m, s]) if !m.tasks.is_empty() => {
            let _ = writeln!(
                w,
                "Over the {} tasks MOSEAC and SEAC both solved (the paper's basis), the paper's \
                 means beside this run's and the optimum's on the same tasks:\n",
                m.tasks.len()
            );
            let _ = writeln!(
                w,
                "| | Time, s | Actions | Time / plan time | Actions - fewest |\n| --- | ---: | ---: | ---: | ---: |"
            );
            let _ = writeln!(
                w,
                "| MOSEAC, the paper | {} | {} | | |\n| SEAC, the paper | {} | {} | | |",
                f3(time.moseac.0),
                f3(energy.moseac.0),
                f3(time.seac.0),
                f3(energy.seac.0)
            );
            for (label, g) in [("MOSEAC, this run", m), ("SEAC, this run", s)] {
                let _ = writeln!(
                    w,
                    "| {label} | {} | {} | {} | {} |",
                    f3(g.policy_time()),
                    f3(g.policy_actions()),
                    f3(g.time_ratio()),
                    f3(g.extra_actions())
                );
            }
            let _ = writeln!(
                w,
                "| best plan found (fewest actions) | {} | {} | 1 | 0 |\n| lower bound | {} | | | |\n",
                f3(m.plan_time()),
                f3(m.fewest_actions()),
                f3(m.lower_bound())
            );
            let _ = writeln!(
                w,
                "The paper's {} s and {} actions are {} and {} times the optimum's means here \
                 (the paper's tasks are not these, but they are drawn from the same distribution).\n",
                f3(time.moseac.0),
                f3(energy.moseac.0),
                f3(time.moseac.0 / m.plan_time()),
                f3(energy.moseac.0 / m.fewest_actions())
            );
        }
        Ok(_) => {
            let _ = writeln!(w, "MOSEAC and SEAC solved no task in common.\n");
        }
        Err(why) => {
            let _ = writeln!(
                w,
                "No comparison over the tasks MOSEAC and SEAC both solved: {why}.\n"
            );
        }
    }
}

/// Each algorithm's tasks furthest from the optimum in time.
fn furthest(r: &Report<'_>, w: &mut String) {
    let gaps: Vec<&AlgoGap> = r
        .optimum
        .solved
        .iter()
        .filter_map(|(_, g)| g.as_ref().ok())
        .filter(|g| !g.tasks.is_empty())
        .collect();
    if gaps.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "The {FURTHEST} solved tasks of each algorithm furthest from their optimum (the largest \
         policy time over plan time):\n"
    );
    let _ = writeln!(
        w,
        "| Algorithm | Task | Policy time, s | Best plan, s | Ratio | Policy actions | Fewest actions |\n\
         | --- | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for g in gaps {
        for t in g.furthest(FURTHEST) {
            let _ = writeln!(
                w,
                "| {} | {} | {} | {} | {} | {} | {} |",
                g.algo,
                t.task_id,
                f3(t.policy_time_s),
                f3(t.plan_time_s),
                f3(t.time_ratio()),
                f3(t.policy_actions),
                f3(t.fewest_actions)
            );
        }
    }
    let _ = writeln!(w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimum::{against, tests::optima};
    use crate::report::context::tests::{self, manifest, report, runs};
    use crate::runs::tests::run;
    use std::sync::Arc;

    fn section(r: &Report<'_>) -> String {
        tests::section(write, r)
    }

    #[test]
    fn the_tables_hold_each_algorithm_the_paper_and_the_optimum() {
        let (runs, m) = (runs(12_000), manifest());
        let mut r = report(&runs, &m);
        r.optimum = against(&r.groups, &optima());
        r.optimum.figure = Some(Figure {
            title: "Policy time against the best plan's".into(),
            file: "figures/optimum.svg".into(),
            missing: None,
        });
        let md = section(&r);
        // MOSEAC on tasks 0-4, 6, 7: times 0.90-0.97, plans 0.60-0.74, bound 0.5.
        let moseac_time = (0.90 + 0.91 + 0.92 + 0.93 + 0.94 + 0.96 + 0.97) / 7.0;
        let plan = (0.60 + 0.62 + 0.64 + 0.66 + 0.68 + 0.72 + 0.74) / 7.0;
        for line in [
            "## Against the optimum\n".to_owned(),
            format!(
                "| moseac | 7 | {} | {} | 0.500 | ",
                f3(moseac_time),
                f3(plan)
            ),
            "| seac | 6 | ".to_owned(),
            "- moseac solved 1 task on which the search found no plan; it is left out.".to_owned(),
            "Over the 6 tasks MOSEAC and SEAC both solved (the paper's basis)".to_owned(),
            "| MOSEAC, the paper | 0.905 | 3.120 | | |\n| SEAC, the paper | 0.935 | 3.193 | | |"
                .to_owned(),
            "| best plan found (fewest actions) | 0.653 | 1.333 | 1 | 0 |\n| lower bound | 0.500 |"
                .to_owned(),
            "![Policy time against the best plan's](figures/optimum.svg)".to_owned(),
            "| Algorithm | Task | Policy time, s | Best plan, s | Ratio |".to_owned(),
        ] {
            assert!(md.contains(&line), "{line:?} missing:\n{md}");
        }
        // Five rows per algorithm in the furthest table, the largest ratio first: MOSEAC's is
        // task 0 (0.90 / 0.60).
        assert!(
            md.contains("| moseac | 0 | 0.900 | 0.600 | 1.500 | 3.000 | 1.000 |"),
            "{md}"
        );
        assert_eq!(md.matches("\n| seac | ").count(), 1 + 5, "{md}");
    }

    #[test]
    fn a_fixed_rate_algorithm_is_held_to_the_fewest_actions_at_its_rate() {
        let mut runs = runs(12_000);
        // SAC at 20 Hz solves tasks 0-3 in 0.93 s (19 actions), times out on the others.
        let eval: Vec<_> = (0..8)
            .map(|t| match t {
                0..4 => (t, true, 19.0, 0.93),
                _ => (t, false, 500.0, 25.0),
            })
            .collect();
        let mut sac = run("sac-20hz", 0, 12_000, &eval);
        let action: toml::Table = "kind = \"fixed\"\nduration = 0.05".parse().unwrap();
        sac.config
            .as_mut()
            .unwrap()
            .insert("action".into(), toml::Value::Table(action));
        runs.push(sac);
        let m = manifest();
        let mut r = report(&runs, &m);
        let mut o = optima();
        // MOSEAC's tasks, with a lower bound of 0.51 s on each.
        let mut rows = (**o.by_algo["moseac"].as_ref().unwrap()).clone();
        for row in rows.values_mut() {
            row.lower_bound_s = 0.51;
        }
        o.by_algo.insert("sac-20hz".into(), Ok(Arc::new(rows)));
        r.optimum = against(&r.groups, &o);
        let md = section(&r);
        assert!(md.contains("| sac-20hz | 4 | 0.930 | "), "{md}");
        // 0.51 s at 20 Hz is 10.2 steps: no fewer than 11 actions.
        assert!(
            md.contains(
                "- sac-20hz acts at 20 Hz, so its actions are its time times 20, rounded up, by \
                 construction, and the fewest actions above (of a plan that chooses its \
                 durations) are no mark for it: at its rate no controller takes fewer than \
                 11.000 actions on average on its 4 tasks (each task's lower bound times 20, \
                 rounded up), against its 19.000."
            ),
            "{md}"
        );
        assert!(
            !md.contains("- moseac acts at") && !md.contains("- seac acts at"),
            "{md}"
        );
    }

    #[test]
    fn a_rate_is_a_whole_number_where_it_is_one() {
        assert_eq!(hz(0.05), "20");
        assert_eq!(hz(1.0 / 60.0), "60");
        assert_eq!(hz(0.016666666666666666), "60");
        assert_eq!(hz(0.03), "33.333");
    }

    #[test]
    fn without_an_optimum_the_section_says_why() {
        let (runs, m) = (runs(12_000), manifest());
        let r = report(&runs, &m);
        let md = section(&r);
        assert!(md.starts_with("## Against the optimum\n"), "{md}");
        assert!(
            md.contains("No evaluated algorithm to hold against it."),
            "{md}"
        );
        let mut r = report(&runs, &m);
        let mut o = optima();
        o.by_algo.remove("seac");
        r.optimum = against(&r.groups, &o);
        let md = section(&r);
        assert!(md.contains("| seac | n/a | no optimum |"), "{md}");
        assert!(
            md.contains(
                "No comparison over the tasks MOSEAC and SEAC both solved: no optimum for seac."
            ),
            "{md}"
        );
    }
}
