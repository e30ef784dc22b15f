//! `cargo xtask bounds [--seed 2024 --tasks 300 --out FILE]`: the command line of
//! [`vts_optimum::evaluation_bounds`], the optimum of each evaluation task as a CSV.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::builder::RangedU64ValueParser;
use vts_env::EnvConfig;
use vts_optimum::{SearchConfig, Summary, evaluation_bounds, run_env};

/// The arguments of `cargo xtask bounds`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Seed of the evaluation set, as `vts eval --seed` takes it: the same tasks.
    #[arg(long, default_value_t = vts_report::EVAL_SEED)]
    pub seed: u64,
    /// The number of tasks, as `vts eval --tasks` takes it (at least 1).
    #[arg(long, default_value_t = vts_report::EVAL_TASKS as usize, value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    pub tasks: usize,
    /// The CSV to write (one row a task); standard output without.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The environment: a run directory, a run's config.toml or a configs/<algo>.toml (its
    /// [env] table) [default: the default environment, ice, as training uses].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The most actions a plan may have (plans of 1 to K actions are searched).
    #[arg(long, default_value_t = SearchConfig::default().max_actions, value_parser = RangedU64ValueParser::<usize>::new().range(1..=12))]
    pub max_actions: usize,
    /// Threads to search on (the result does not depend on them).
    #[arg(long, default_value_t = 1, value_parser = RangedU64ValueParser::<usize>::new().range(1..=64))]
    pub threads: usize,
}

/// Runs `cargo xtask bounds`: searches, writes the CSV, and prints the summary and the time it
/// took on standard error.
pub fn run(args: Args) -> Result<()> {
    let env = match &args.config {
        Some(path) => env_of(path)?,
        None => EnvConfig::default(),
    };
    let search = SearchConfig {
        max_actions: args.max_actions,
        ..SearchConfig::default()
    };
    let start = Instant::now();
    let rows = evaluation_bounds(args.seed, args.tasks, &env, &search, args.threads);
    let secs = start.elapsed().as_secs_f64();
    match &args.out {
        Some(path) => vts_optimum::write_bounds_file(path, &rows)?,
        None => vts_optimum::write_bounds(std::io::stdout().lock(), &rows)
            .context("cannot write the CSV to standard output")?,
    }
    eprintln!("{}", Summary::of(&rows));
    eprintln!(
        "{} tasks (seed {}, plans of up to {} actions) searched in {secs:.1} s on {} thread{}{}",
        rows.len(),
        args.seed,
        args.max_actions,
        args.threads,
        if args.threads == 1 { "" } else { "s" },
        args.out
            .as_ref()
            .map_or_else(String::new, |p| format!(" -> {}", p.display()))
    );
    Ok(())
}

/// The environment of a run directory, a run's `config.toml` or a `configs/<algo>.toml`.
fn env_of(path: &Path) -> Result<EnvConfig> {
    let file = if path.is_dir() {
        path.join(vts_run::files::CONFIG)
    } else {
        path.to_owned()
    };
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("cannot read {}", file.display()))?;
    let table: toml::Table = text
        .parse()
        .with_context(|| format!("{} is not TOML", file.display()))?;
    run_env(&table).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_environment_comes_from_a_run_folder_or_a_config_file() {
        let dir = std::env::temp_dir().join(format!("xtask-bounds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("config.toml"),
            "algo = \"seac\"\n[env]\nsurface = 0.3\n",
        )
        .unwrap();
        assert_eq!(env_of(&dir).unwrap().mu(), 0.3);
        assert_eq!(env_of(&dir.join("config.toml")).unwrap().mu(), 0.3);
        std::fs::write(dir.join("bad.toml"), "[env]\nmass = -1.0\n").unwrap();
        let err = format!("{:#}", env_of(&dir.join("bad.toml")).unwrap_err());
        assert!(err.contains("bad.toml") && err.contains("mass"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_csv_has_one_row_a_task_in_order() {
        let dir = std::env::temp_dir().join(format!("xtask-bounds-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("bounds.csv");
        run(Args {
            seed: 2024,
            tasks: 3,
            out: Some(out.clone()),
            config: None,
            max_actions: 1,
            threads: 2,
        })
        .unwrap();
        let rows = vts_optimum::read_bounds(&out).unwrap();
        let ids: Vec<u64> = rows.iter().map(|r| r.task_id).collect();
        assert_eq!(ids, [0, 1, 2]);
        assert!(rows.iter().all(|r| r.lower_bound_s > 0.0));
        std::fs::remove_dir_all(&dir).ok();
    }
}
