//! baselines' integration tests, one binary (each file a module): the algorithms, their decisions, learning, Pendulum, the presets and every key's range.

mod algorithms;
mod decisions;
mod learning;
mod pendulum;
mod presets;
mod ranges;
