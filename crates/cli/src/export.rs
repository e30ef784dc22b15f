//! `vts export`: a run's deterministic policy as one safetensors file, which `vts-policy` loads
//! and acts on without libtorch (and `vts eval --policy` evaluates).

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Args;
use vts_run::files::{CHECKPOINT, POLICY};

use crate::{Failure, eval, rundir};

/// Arguments of `vts export`.
#[derive(Args)]
pub struct ExportArgs {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
    /// A checkpoint file instead of the run's checkpoint.ckpt.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// The policy file to write (default <run>/policy.safetensors).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `vts export`.
///
/// Like `vts eval`, it takes no lock: a `vts train` may be writing the run meanwhile, and the
/// checkpoint read (whole, once) is its newest complete one.
pub fn export(args: ExportArgs) -> Result<(), Failure> {
    let ckpt = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| args.run.join(CHECKPOINT));
    let out = args.out.clone().unwrap_or_else(|| args.run.join(POLICY));
    vts_run::output::check_output("--out", &out, &[&ckpt]).map_err(Failure::input)?;
    let live = rundir::writer(&args.run);
    let kind = crate::envs::kind_of_run(&args.run)
        .map_err(|e| Failure::input(anyhow::anyhow!("--run {}: {e}", args.run.display())))?;
    let (live_now, given) = (live.is_some(), args.checkpoint.is_some());
    let file = match kind {
        baselines::EnvKind::Kinematics => {
            eval::load_beside::<vts_env::EnvConfig>(&ckpt, live_now, given)?.export_policy(commit())
        }
        baselines::EnvKind::Pendulum => {
            eval::load_beside::<baselines::PendulumSection>(&ckpt, live_now, given)?
                .export_policy(commit())
        }
    }
    .map_err(Failure::run)?;
    let bytes = file.to_bytes().map_err(Failure::run)?;
    vts_run::output::write_bytes(&out, &bytes, "safetensors.tmp")
        .map_err(|e| Failure::write(&format!("--out {}", out.display()), e))?;
    let widths: Vec<String> = std::iter::once(file.obs_dim())
        .chain(file.hidden.iter().map(|l| l.outputs))
        .chain([file.mean.outputs])
        .map(|w| w.to_string())
        .collect();
    let during = live.map_or_else(String::new, |w| {
        let pid = w.pid.map_or_else(String::new, |p| format!(" (pid {p})"));
        format!(", while `vts train`{pid} writes the run")
    });
    eprintln!(
        "{} policy of step {} ({}){during} -> {}",
        file.info.algorithm,
        file.info.env_step,
        widths.join(" -> "),
        out.display()
    );
    Ok(())
}

/// The git commit of the source checkout this `vts` was built in, as that checkout is at the
/// time of the export (not necessarily the commit the binary or the run was built from: a copied
/// binary whose checkout has moved on records the newer commit), marked when it has uncommitted
/// changes (as `cargo xtask experiments` records it); `None` where the checkout is gone or git is
/// missing. It is read when exporting, not built into the binary, which would rebuild `vts` on
/// every commit.
fn commit() -> Option<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(&root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    let head = git(&["rev-parse", "HEAD"])?;
    let dirty =
        git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    Some(if dirty {
        format!("{head} (with uncommitted changes)")
    } else {
        head
    })
}
