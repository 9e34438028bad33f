//! Robot parameters picked from the SYNC2 subclass (AriaCoda `params/p3at*.p`).

/// Conversion factors and limits of one robot model.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotParams {
    pub subclass: String,
    /// mm per XPOS/YPOS unit.
    pub dist_conv_factor: f64,
    /// rad per THPOS unit (4096 per revolution).
    pub angle_conv_factor: f64,
    /// mm/s per LVEL/RVEL unit.
    pub vel_conv_factor: f64,
    pub range_conv_factor: f64,
    /// rad/s of rotation per mm/s of (right - left) / 2 wheel speed difference.
    pub diff_conv_factor: f64,
    /// mm/s per VEL2 unit.
    pub vel2_divisor: f64,
    /// mm/s.
    pub max_velocity_mmps: f64,
    /// deg/s.
    pub max_rot_velocity_degps: f64,
    pub sonar_count: u8,
}

impl RobotParams {
    /// Parameters for a subclass: `p3at` (old AROS/H8 firmware, DistConvFactor 0.465) and
    /// `p3at-sh` (ARCOS, 1.0). Other subclasses get the ARCOS values; [`RobotParams::known`]
    /// says whether the subclass was recognised.
    pub fn for_subclass(subclass: &str) -> RobotParams {
        let s = subclass.trim().to_ascii_lowercase();
        RobotParams {
            subclass: s.clone(),
            dist_conv_factor: if s == "p3at" { 0.465 } else { 1.0 },
            angle_conv_factor: 0.001534,
            vel_conv_factor: 1.0,
            range_conv_factor: 1.0,
            diff_conv_factor: 0.0034,
            vel2_divisor: 20.0,
            max_velocity_mmps: 1200.0,
            max_rot_velocity_degps: 300.0,
            sonar_count: 16,
        }
    }

    /// Whether the subclass is one the reference documents.
    pub fn known(subclass: &str) -> bool {
        matches!(
            subclass.trim().to_ascii_lowercase().as_str(),
            "p3at" | "p3at-sh"
        )
    }
}
