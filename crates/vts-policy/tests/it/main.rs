//! vts-policy's integration tests, one binary (each file a module); the counting allocator's test
//! is `tests/no_alloc.rs`, a binary of its own (a global allocator is per binary).

mod act;
mod fuzz;
