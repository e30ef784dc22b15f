//! moseac-sched's integration tests, one binary (each file a module); the tracing events are in
//! `tests/events.rs`, a binary of their own (a callsite's interest cache is per process).

mod config;
mod properties;
mod published_schedule;
mod scheduler;
