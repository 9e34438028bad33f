//! `vtm-tests`: the cross-process integration tests (target `it`, in
//! `tests/it/`) and the tools that combine several services' libraries,
//! which no service crate may do itself:
//! - [`stepped`]: the whole pipeline stepped in one process (simulated robot,
//!   renderer, GeNav, explorer) for experiments and fast end-to-end checks;
//! - `vtm-experiment` (`src/bin/vtm-experiment.rs`): the paper's Table 1 with
//!   real vision, both strategies.
//!
//! This crate reads and writes no topic itself; its test helpers start the
//! service binaries, which do.

pub mod stepped;
