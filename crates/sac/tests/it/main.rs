//! sac's integration tests, one binary (each file a module): checkpoints, learning, libtorch.

mod checkpoint;
mod learning;
mod libtorch_smoke;
