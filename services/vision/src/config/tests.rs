use super::*;

#[test]
fn shipped_file_is_the_default() {
    let text = include_str!("../../../../launch/config/vision.toml");
    assert_eq!(
        VisionConfig::from_toml_str(text).unwrap(),
        VisionConfig::default()
    );
}

#[test]
fn empty_file_is_the_default_and_bad_values_name_the_field() {
    assert_eq!(
        VisionConfig::from_toml_str("").unwrap(),
        VisionConfig::default()
    );
    let e = VisionConfig::from_toml_str("row_step_px = 0\n").unwrap_err();
    assert!(e.message.contains("row_step_px"), "{e}");
    let e = VisionConfig::from_toml_str("max_forward_mps = -1.0\n").unwrap_err();
    assert!(e.message.contains("max_forward_mps"), "{e}");
    let e = VisionConfig::from_toml_str("no_such_field = 1\n").unwrap_err();
    assert!(
        e.message.contains("no_such_field") && e.message.contains(":1:"),
        "{e}"
    );
    let e = VisionConfig::from_toml_str("[[path_hsv]]\nhue_min_deg = 10.0\nhue_max_deg = 20.0\nsat_min = 0.5\nsat_max = 0.2\nval_min = 0.0\nval_max = 1.0\n").unwrap_err();
    assert!(e.message.contains("path_hsv[0]"), "{e}");
}
