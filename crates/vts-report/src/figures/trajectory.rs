//! The example trajectory of a trained policy on [`ROLLOUT_TASK`], drawn by the `vts` binary
//! itself (`vts rollout --svg`, with `vts-plot`'s trajectory figure): from the run's policy file
//! when it has one (`vts export` wrote `RUN/policy.safetensors`, which is all a shipped results
//! folder keeps of a policy), else from its checkpoint.

use std::path::Path;
use std::process::{Command, Stdio};

use anyhow::{Context, Result};

use crate::manifest::ROLLOUT_TASK;

/// Draws a trained policy's trajectory on [`ROLLOUT_TASK`] with `vts rollout --svg`: `--policy
/// RUN/policy.safetensors` when the file is there, `--run RUN` otherwise.
pub fn rollout(vts: &Path, run: &Path, svg: &Path) -> Result<()> {
    let policy = run.join(vts_run::files::POLICY);
    let (flag, source) = if policy.is_file() {
        ("--policy", policy)
    } else {
        ("--run", run.to_owned())
    };
    let out = Command::new(vts)
        .arg("rollout")
        .arg(flag)
        .arg(source)
        .arg("--task")
        .arg(ROLLOUT_TASK)
        .arg("--svg")
        .arg(svg)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .with_context(|| format!("cannot start {}", vts.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        anyhow::bail!(
            "vts rollout failed ({}): {}",
            out.status,
            err.lines().last().unwrap_or("").trim()
        );
    }
    if !svg.exists() {
        anyhow::bail!("vts rollout exited 0 but wrote no {}", svg.display());
    }
    Ok(())
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    /// Writes an executable shell script standing in for `vts`.
    fn script(dir: &Path, body: &str) -> std::path::PathBuf {
        use std::os::unix::fs::PermissionsExt as _;
        let path = dir.join("vts");
        std::fs::write(&path, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        path
    }

    #[test]
    fn a_failed_or_silent_rollout_says_why() {
        let dir = std::env::temp_dir().join(format!("vts-report-rollout-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let svg = dir.join("t.svg");
        let failing = script(&dir, "echo 'error: no checkpoint' >&2; exit 3");
        let err = rollout(&failing, &dir, &svg).unwrap_err().to_string();
        assert!(
            err.starts_with("vts rollout failed") && err.ends_with("error: no checkpoint"),
            "{err}"
        );
        let silent = script(&dir, "exit 0");
        let err = rollout(&silent, &dir, &svg).unwrap_err().to_string();
        assert!(err.contains("wrote no") && err.contains("t.svg"), "{err}");
        // The arguments name the run, the task and the SVG.
        let drawing = script(
            &dir,
            "echo \"$@\" > \"$(dirname \"$0\")/args\"; echo '<svg/>' > \"$7\"",
        );
        rollout(&drawing, Path::new("runs/moseac__seed0"), &svg).unwrap();
        let args = std::fs::read_to_string(dir.join("args")).unwrap();
        assert_eq!(
            args.trim(),
            format!(
                "rollout --run runs/moseac__seed0 --task {ROLLOUT_TASK} --svg {}",
                svg.display()
            )
        );
        // A run with a policy file is drawn from it.
        let run = dir.join("run");
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join(vts_run::files::POLICY), b"").unwrap();
        rollout(&drawing, &run, &svg).unwrap();
        let args = std::fs::read_to_string(dir.join("args")).unwrap();
        assert!(
            args.starts_with(&format!(
                "rollout --policy {}",
                run.join(vts_run::files::POLICY).display()
            )),
            "{args}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
