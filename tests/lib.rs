//! Tests across the workspace's crates, through their public APIs only, as a user pulling
//! several of them into a project would use them. Each crate tests itself in its own `tests/`;
//! these test that the crates agree with each other:
//!
//! - `reward_on_the_environment.rs`: `moseac-sched`'s reward on `vts-env`'s steps is the paper's
//!   Definition 1 and feeds Definition 3 back, with no learner and no libtorch involved.
//! - `configs.rs`: every shipped configuration names an algorithm `vts-run` knows, loads in
//!   `baselines`, and builds the environment it describes.
