//! `cargo xtask report DIR`: the command line of [`vts_report::build`].

use std::path::{Path, PathBuf};

use anyhow::Result;

/// The arguments of `cargo xtask report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The results folder, as `cargo xtask experiments --out` wrote it (holding `runs/`).
    pub dir: PathBuf,
    /// The vts binary that draws the example trajectories [default: target/release/vts when it
    /// exists; without one, or when this path does not run, the trajectories are left out and the
    /// report says so].
    #[arg(long)]
    pub vts: Option<PathBuf>,
}

/// Runs `cargo xtask report DIR`.
pub fn run(root: &Path, args: Args) -> Result<()> {
    vts_report::check_results_dir(&args.dir)?;
    let vts = args.vts.or_else(|| {
        let v = crate::experiments::default_vts(root);
        v.exists().then_some(v)
    });
    let path = vts_report::build(root, &args.dir, vts.as_deref())?;
    eprintln!("report: {}", path.display());
    Ok(())
}
