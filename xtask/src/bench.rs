//! `cargo xtask bench`: the speed figures, measured by the release `vts bench` in one process so
//! that the SAC update and the sgemm bounding it see the same machine, and optionally the quick
//! profile's wall time on one and two jobs.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};

/// Arguments of `cargo xtask bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object (keys update_ms_1t, update_ms_2t, sgemm_gflops_1t, sgemm_gflops_2t,
    /// limit_fraction_1t, limit_fraction_2t, fma_isa, fma_peak_gflops_1t, fma_peak_gflops_2t,
    /// peak_fraction_1t, peak_fraction_2t, act_us, env_step_us, train_steps_per_s,
    /// train_steps_per_s_2t, train_speedup_2t, products, ...).
    #[arg(long)]
    json: bool,
    /// Seconds per figure.
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Also time the quick profile of `cargo xtask experiments` with --jobs 2 and --jobs 1
    /// (about 15 minutes on 2 cores), into a scratch folder under target/.
    #[arg(long)]
    experiments: bool,
}

/// Runs the benchmark.
pub fn run(root: &Path, args: Args) -> Result<()> {
    let vts = crate::experiments::build_vts(root)?;
    let mut cmd = Command::new(&vts);
    cmd.args(["bench", "--seconds", &args.seconds.to_string()]);
    if args.json {
        cmd.arg("--json");
    }
    let out = cmd
        .output()
        .with_context(|| format!("running {}", vts.display()))?;
    if !out.status.success() {
        bail!("vts bench failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    let text = String::from_utf8(out.stdout).context("vts bench printed non-UTF-8")?;
    if !args.experiments {
        print!("{text}");
        return Ok(());
    }
    let mut wall = Vec::new();
    for jobs in [2, 1] {
        let out_dir = root.join("target").join(format!("bench-quick-jobs{jobs}"));
        let _ = std::fs::remove_dir_all(&out_dir);
        let t = Instant::now();
        let status = Command::new(std::env::current_exe().context("locating xtask")?)
            // The quick matrix's own wall time: no shipped policies evaluated first.
            .args([
                "experiments",
                "--no-shipped",
                "--jobs",
                &jobs.to_string(),
                "--vts",
            ])
            .arg(&vts)
            .arg("--out")
            .arg(&out_dir)
            .status()
            .context("running cargo xtask experiments")?;
        if !status.success() {
            bail!("the quick profile with --jobs {jobs} failed");
        }
        wall.push(t.elapsed().as_secs_f64());
    }
    let speedup = wall[1] / wall[0];
    if args.json {
        let mut figures: serde_json::Value =
            serde_json::from_str(&text).context("vts bench JSON")?;
        figures["quick_wall_s_jobs2"] = wall[0].into();
        figures["quick_wall_s_jobs1"] = wall[1].into();
        figures["quick_speedup_jobs2"] = speedup.into();
        println!("{figures}");
    } else {
        print!("{text}");
        println!(
            "quick profile of cargo xtask experiments: {:.0} s with --jobs 2, {:.0} s with --jobs 1: {speedup:.2}x",
            wall[0], wall[1]
        );
    }
    Ok(())
}
