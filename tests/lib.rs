//! Tests across the workspace's crates, through their public APIs only, as a user pulling
//! several of them into a project would use them, and the workspace's end-to-end tests, through
//! its two binaries as a user runs them. Each crate tests itself in its own `tests/`; these test
//! that the crates agree with each other:
//!
//! - `reward_on_the_environment.rs`: `moseac-sched`'s reward on `vts-env`'s steps is the paper's
//!   Definition 1 and feeds Definition 3 back, with no learner and no libtorch involved.
//! - `configs.rs`: every shipped configuration names an algorithm `vts-run` knows, loads in
//!   `baselines`, and builds the environment it describes.
//! - `shipped_policies.rs`: every trained policy the repository ships loads in `vts-policy` and
//!   acts as libtorch computes its network from the same weights.
//!
//! and that the binaries do what their users rely on:
//!
//! - `cli.rs`: the `vts` command line: training, resuming bit for bit after SIGKILL and Ctrl-C,
//!   the run directory, TensorBoard, errors naming the key or flag, rollouts.
//! - `experiments_run.rs`, `experiments_report.rs`, `stats_cli.rs`: `cargo xtask experiments`
//!   against a fake `vts`, the report it writes from shipped run folders, and `cargo xtask stats`.
//!
//! Cargo hands a test the path of a binary (`CARGO_BIN_EXE_<name>`) only inside the binary's own
//! package, so [`binary`] has Cargo build it (with the profile of the test itself)
//! and returns the path Cargo reports: the binary is always the workspace's current one.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;

/// The path of the workspace binary `name` of package `package`, built by Cargo now (once per
/// test process) with this test's profile (`test`, or `release` under `cargo test --release`)
/// into the workspace's target folder, beside the test's own build (no `--target`, which would
/// build everything again in a folder of its own).
///
/// # Panics
///
/// When Cargo fails to build it, with Cargo's message.
pub fn binary(package: &str, name: &str) -> PathBuf {
    static BUILT: Mutex<BTreeMap<String, PathBuf>> = Mutex::new(BTreeMap::new());
    let mut built = BUILT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    built
        .entry(name.to_owned())
        .or_insert_with(|| {
            let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml");
            let run = escargot::CargoBuild::new()
                .manifest_path(manifest)
                .package(package)
                .bin(name)
                // The profile this test was built with, so the binary's code is optimised as
                // the test's is and Cargo reuses the dependencies it has just built.
                .profile(if cfg!(debug_assertions) {
                    "test"
                } else {
                    "release"
                })
                .run()
                .unwrap_or_else(|e| panic!("cargo could not build {package}'s {name}: {e}"));
            run.path().to_path_buf()
        })
        .clone()
}
