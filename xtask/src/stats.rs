//! `cargo xtask stats FILE --a COL --b COL`: the command line of [`vts_report::columns_report`].

use std::path::PathBuf;

use anyhow::Result;

/// The arguments of `cargo xtask stats`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The CSV file (header row).
    pub file: PathBuf,
    /// The first column; differences are a - b.
    #[arg(long)]
    pub a: String,
    /// The second column.
    #[arg(long)]
    pub b: String,
    /// Print one JSON object instead of markdown tables.
    #[arg(long)]
    pub json: bool,
}

/// Runs `cargo xtask stats` and prints its tables (or its JSON).
pub fn run(args: Args) -> Result<()> {
    print!(
        "{}",
        vts_report::columns_report(&args.file, &args.a, &args.b, args.json)?
    );
    Ok(())
}
