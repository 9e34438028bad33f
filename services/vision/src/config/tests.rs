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
    let e = VisionConfig::from_toml_str("[traverse]\nrow_step_px = 0\n").unwrap_err();
    assert!(e.message.contains("traverse.row_step_px"), "{e}");
    let e = VisionConfig::from_toml_str("[traverse]\nmax_forward_mps = -1.0\n").unwrap_err();
    assert!(e.message.contains("traverse.max_forward_mps"), "{e}");
    let e = VisionConfig::from_toml_str("[passage]\nno_such_field = 1\n").unwrap_err();
    assert!(
        e.message.contains("no_such_field") && e.message.contains(":2:"),
        "{e}"
    );
    let e = VisionConfig::from_toml_str("[[colour.path_hsv]]\nhue_min_deg = 10.0\nhue_max_deg = 20.0\nsat_min = 0.5\nsat_max = 0.2\nval_min = 0.0\nval_max = 1.0\n").unwrap_err();
    assert!(e.message.contains("colour.path_hsv[0]"), "{e}");
}

/// A config file of the flat format (before the tables) is refused with the
/// line and the key's new place.
#[test]
fn a_flat_file_is_refused_naming_the_new_key() {
    let e = VisionConfig::from_toml_str("# old\nthrough_tol_deg = 30.0\n").unwrap_err();
    assert!(
        e.message.contains(":2:") && e.message.contains("through_tol_deg under [passage]"),
        "{e}"
    );
    let e = VisionConfig::from_toml_str("[[path_hsv]]\nhue_min_deg = 1.0\n").unwrap_err();
    assert!(e.message.contains("[[colour.path_hsv]]"), "{e}");
    // A key of the same name inside a table is not a flat key.
    assert!(VisionConfig::from_toml_str("[passage]\nthrough_tol_deg = 25.0\n").is_ok());
}
