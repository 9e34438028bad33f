//! The ROS 2 message definitions a `ros2` recording declares, and their
//! MCAP schemas (encoding `ros2msg`): the type's `.msg` text, then each type
//! it depends on (depth first, each once) after a line of 80 `=` and a line
//! `MSG: pkg/Type`, the layout rosbag2 writes.
//!
//! The `.msg` texts are verbatim copies from ROS 2 (see `msg/README.md`
//! beside this file for their sources, commits and licences).

/// A message type: full name `pkg/msg/Type` and its `.msg` text.
struct Def {
    name: &'static str,
    text: &'static str,
}

macro_rules! defs {
    ($($pkg:literal / $ty:literal),* $(,)?) => {
        &[$(Def {
            name: concat!($pkg, "/msg/", $ty),
            text: include_str!(concat!("msg/", $pkg, "/", $ty, ".msg")),
        }),*]
    };
}

/// Every definition the profile uses.
const DEFS: &[Def] = defs![
    "builtin_interfaces" / "Time",
    "std_msgs" / "Header",
    "std_msgs" / "String",
    "geometry_msgs" / "Point",
    "geometry_msgs" / "Quaternion",
    "geometry_msgs" / "Vector3",
    "geometry_msgs" / "Pose",
    "geometry_msgs" / "PoseWithCovariance",
    "geometry_msgs" / "Twist",
    "geometry_msgs" / "TwistWithCovariance",
    "geometry_msgs" / "Transform",
    "geometry_msgs" / "TransformStamped",
    "nav_msgs" / "Odometry",
    "sensor_msgs" / "Image",
    "sensor_msgs" / "CompressedImage",
    "sensor_msgs" / "RegionOfInterest",
    "sensor_msgs" / "CameraInfo",
    "tf2_msgs" / "TFMessage",
];

/// The `.msg` text of type `name` (`pkg/msg/Type`), if the profile has it.
pub fn msg_text(name: &str) -> Option<&'static str> {
    DEFS.iter().find(|d| d.name == name).map(|d| d.text)
}

/// The types a `.msg` text of package `pkg` names in its fields, in order,
/// each once, as `pkg/msg/Type` (a type without a package is of `pkg`).
pub fn field_types(pkg: &str, text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        // `Type[]`, `Type[3]`, `Type[<=3]`: the element type.
        let ty = ty.split('[').next().unwrap_or(ty);
        let base = ty.rsplit('/').next().unwrap_or(ty);
        if !base.starts_with(|c: char| c.is_ascii_uppercase()) || line.contains('=') {
            continue; // a primitive, or a constant
        }
        let full = match ty.split_once('/') {
            Some((p, t)) => format!("{p}/msg/{}", t.rsplit('/').next().unwrap_or(t)),
            None => format!("{pkg}/msg/{ty}"),
        };
        if !out.contains(&full) {
            out.push(full);
        }
    }
    out
}

/// Every type `name` depends on, depth first, each once (`name` excluded).
fn dependencies(name: &str, out: &mut Vec<String>) {
    let pkg = name.split('/').next().unwrap_or("");
    for dep in field_types(pkg, msg_text(name).unwrap_or("")) {
        if dep != name && !out.contains(&dep) {
            out.push(dep.clone());
            dependencies(&dep, out);
        }
    }
}

/// The `ros2msg` schema data of type `name` (`pkg/msg/Type`); `None` for a
/// type the profile does not have.
pub fn schema_data(name: &str) -> Option<Vec<u8>> {
    let mut text = msg_text(name)?.to_string();
    let mut deps = Vec::new();
    dependencies(name, &mut deps);
    for dep in deps {
        let body = msg_text(&dep)?;
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text.push_str(&"=".repeat(80));
        text.push_str("\nMSG: ");
        text.push_str(&dep.replacen("/msg/", "/", 1));
        text.push('\n');
        text.push_str(body);
    }
    Some(text.into_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_named_by_a_definition_is_there() {
        for d in DEFS {
            let mut deps = Vec::new();
            dependencies(d.name, &mut deps);
            for dep in deps {
                assert!(msg_text(&dep).is_some(), "{} needs {dep}", d.name);
            }
            assert!(schema_data(d.name).is_some(), "{}", d.name);
        }
    }

    #[test]
    fn odometry_lists_its_dependencies_depth_first() {
        let text = String::from_utf8(schema_data("nav_msgs/msg/Odometry").unwrap()).unwrap();
        let msgs: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(
            msgs,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
            ]
        );
        let sep = format!("\n{}\nMSG: std_msgs/Header\n", "=".repeat(80));
        assert!(text.contains(&sep), "{text}");
        assert!(text.starts_with(msg_text("nav_msgs/msg/Odometry").unwrap()));
    }

    #[test]
    fn same_package_types_and_arrays_are_resolved() {
        let info = field_types(
            "sensor_msgs",
            msg_text("sensor_msgs/msg/CameraInfo").unwrap(),
        );
        assert_eq!(
            info,
            ["std_msgs/msg/Header", "sensor_msgs/msg/RegionOfInterest"]
        );
        let tf = field_types("tf2_msgs", msg_text("tf2_msgs/msg/TFMessage").unwrap());
        assert_eq!(tf, ["geometry_msgs/msg/TransformStamped"]);
        assert!(field_types("std_msgs", "string data # a comment\nint32 X=3\n").is_empty());
    }
}
