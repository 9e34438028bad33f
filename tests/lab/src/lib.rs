//! `vtm-lab`: the tools that combine several services' libraries with the
//! ground truth, which no service crate may do itself (the tests in
//! `tests/` and the experiments use them; no product binary does):
//! - [`stepped`]: the whole pipeline stepped in one process (simulated robot,
//!   renderer, GeNav, explorer) for experiments and fast end-to-end checks;
//! - [`harness`]: GeNav alone in closed loop against a world, every report
//!   compared with the ground truth (accuracy figures; test `closed_loop`,
//!   example `accuracy`);
//! - [`graphsim`]: the explorer alone on an abstract graph with a seeded
//!   vision error model (test `explore`, examples `compare`, `diagnose`);
//! - [`junction`]: one-crossing worlds of given width and exits (the
//!   wide-crossing tests, example `wide`);
//! - [`vision_errors`]: that error model, a probability per shape of error,
//!   shared with [`inject`], which injects it into the stepped pipeline;
//! - [`sensors`]: the process pipeline's compass and odometry for the
//!   stepped pipeline;
//! - [`oracle`]: the fewest traversals any explorer could need on a world
//!   (the covering walk of its paths), the yardstick of traversal counts;
//! - [`greedy`]: what a greedy explorer that recognises every crossing
//!   drives (the greedy bound); [`bounds`] puts runs beside it and the
//!   oracle;
//! - [`calibration`]: a map's confidence and flags against the verdicts;
//! - [`protocol`]: the evaluation protocol, the registry of run sets
//!   (`docs/evaluation.md`);
//! - [`launch_state`]: a running launch's status and vision phase, read
//!   from its run directory (recovery test, fault measurements);
//! - `vtm-experiment` (`src/bin/vtm-experiment/`): the paper's Table 1 with
//!   real vision, both strategies.
//!
//! The library reads and writes no topic itself (`vtm-probe` subscribes to
//! every topic of a running pipeline).

pub mod bounds;
pub mod calibration;
pub mod experiment;
pub mod graphsim;
pub mod greedy;
pub mod harness;
pub mod inject;
pub mod junction;
pub mod launch_state;
pub mod oracle;
pub mod protocol;
pub mod sensors;
pub mod stepped;
pub mod sweep;
pub mod vision_errors;
