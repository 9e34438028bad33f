//! The simulated Pioneer 3-AT the ARCOS server drives: the one robot model of the workspace,
//! [`vtm_world::robot`] (kinematics, motion controller, odometry and compass error models),
//! re-exported here for the simulator's modules.

pub use vtm_world::robot::{gaussian, OdometryErrorModel, RobotLimits, SimRobot};
