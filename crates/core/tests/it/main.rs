//! Integration tests of the core: synthetic flights through the whole pipeline.
// Tests and benchmarks may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod correction;
mod end_to_end;
mod flight;
mod properties;
