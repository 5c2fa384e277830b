//! Integration tests of the `scfuse` binary: real processes, real files.
// Tests and benchmarks may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../../crates/core/tests/it/flight.rs"]
mod flight;

mod alignment;
mod bad_input;
mod bag;
mod bridge;
mod cli;
mod demo;
mod docs;
mod inspect;
mod numpy;
mod readme_bench;
mod readme_demo;
mod readme_runs;
mod readme_text;
mod readme_tune;
mod real_data;
mod soak;
mod stream;
mod util;
