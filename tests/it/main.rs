//! The one integration-test target of the workspace: cross-process tests that
//! start real service binaries, and end-to-end checks against ground truth.
//!
//! Each module uses its own iceoryx2 namespace (`VTM_NS`) so tests can run in
//! parallel without seeing each other's topics.

mod base_against_sim;
mod base_compass;
mod base_wake;
mod chaos;
mod common;
mod experiment;
mod explorer_restart;
mod launcher;
mod peers;
mod pipeline;
mod record;
mod record_ros2;
mod recovery;
mod robot_link;
mod vision;
