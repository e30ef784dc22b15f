//! Tests across the workspace's crates, through their public APIs only, as a user pulling
//! several of them into a project would use them. Each crate tests itself in its own `tests/`
//! (the `vts` binary's end-to-end tests are `crates/cli/tests/cli.rs`, xtask's are
//! `xtask/tests/it/`); these test that the crates agree with each other:
//!
//! - `reward_on_the_environment.rs`: `moseac-sched`'s reward on `vts-env`'s steps is the paper's
//!   Definition 1 and feeds Definition 3 back, with no learner and no libtorch involved.
//! - `configs.rs`: every shipped configuration names an algorithm `vts-run` knows, loads in
//!   `baselines`, and builds the environment it describes.
//! - `shipped_policies.rs`: every trained policy the repository ships loads in `vts-policy` and
//!   acts as libtorch computes its network from the same weights.
//! - `policy.rs`: a policy exported from a trained run acts through `vts-policy` as the learner
//!   does.
//!
//! Each file is a module of this one test binary, which links libtorch once.

mod configs;
mod policy;
mod reward_on_the_environment;
mod shipped_policies;
