//! The `[appearance]` table against the format's documented rules: defaults,
//! ranges with file:line errors, shadow casters off the paths, random looks.

use super::*;
use crate::world::World;

/// A two-crossing world, the tests' base (the texture tests' too).
pub(super) const TINY: &str = r##"format = "vtm-world/1"
name = "tiny"
[[crossing]]
id = "A"
at = [0.0, 0.0]
[[crossing]]
id = "B"
at = [12.0, 0.0]
[[path]]
between = ["A", "B"]
width_m = 1.6
[base]
crossing = "A"
[start]
from = "A"
toward = "B"
"##;

fn load(extra: &str) -> Result<World, crate::error::WorldError> {
    World::from_toml_str(&format!("{TINY}{extra}"))
}

/// `TINY` with a top-level `line` after its name (line 3).
fn top(line: &str) -> Result<World, crate::error::WorldError> {
    World::from_toml_str(&TINY.replacen(
        "name = \"tiny\"\n",
        &format!("name = \"tiny\"\n{line}\n"),
        1,
    ))
}

/// Line (1-based) of the first line of `extra` containing `needle`.
fn line_in(extra: &str, needle: &str) -> usize {
    TINY.lines().count() + 1 + extra.lines().position(|l| l.contains(needle)).unwrap()
}

#[test]
fn absent_is_none_and_an_empty_table_is_the_default_look() {
    assert_eq!(load("").unwrap().appearance, None);
    let w = load("[appearance]\n").unwrap();
    assert_eq!(w.appearance, Some(Appearance::default()));
    let d = Appearance::default();
    assert_eq!(d.ground.grass_rgb, [0x46, 0x78, 0x2e]);
    assert_eq!(
        (d.sun.overcast, d.camera.gain_noise, d.camera.vignetting),
        (0.5, 0.03, 0.22)
    );
}

#[test]
fn every_key_is_read() {
    let extra = r##"[appearance.sun]
azimuth_deg = 135.0
elevation_deg = 30.0
overcast = 0.1
[appearance.ground]
grass = "#3c6a2a"
gravel = "#b0a080"
texture_scale = 1.5
edge_raggedness = 2.0
patch_density = 0.1
patch_size_m = 0.8
[appearance.camera]
exposure_gain = 1.2
gain_noise = 0.05
vignetting = 0.3
white_balance_drift = 0.04
auto_exposure_lag_s = 0.7
tilt_deg = 0.8
[[appearance.shadow_caster]]
kind = "tree"
at = [5.0, 4.0]
height_m = 6.0
radius_m = 2.5
[[appearance.shadow_caster]]
kind = "hedge"
at = [6.0, -3.0]
length_m = 8.0
width_m = 1.0
height_m = 1.8
azimuth_deg = 90.0
"##;
    let a = load(extra).unwrap().appearance.unwrap();
    assert_eq!(
        a.sun,
        Sun {
            azimuth_deg: 135.0,
            elevation_deg: 30.0,
            overcast: 0.1
        }
    );
    assert_eq!(a.ground.grass_rgb, [0x3c, 0x6a, 0x2a]);
    assert_eq!(a.ground.gravel_rgb, [0xb0, 0xa0, 0x80]);
    assert_eq!((a.ground.texture_scale, a.ground.patch_size_m), (1.5, 0.8));
    assert_eq!(
        (a.camera.exposure_gain, a.camera.white_balance_drift),
        (1.2, 0.04)
    );
    assert_eq!(
        (a.camera.auto_exposure_lag_s, a.camera.tilt_deg),
        (0.7, 0.8)
    );
    assert_eq!(a.shadow_casters.len(), 2);
    assert!(matches!(a.shadow_casters[1], ShadowCaster::Hedge { length_m, .. } if length_m == 8.0));
}

#[test]
fn out_of_range_values_name_the_line_and_the_range() {
    for (extra, key, range) in [
        (
            "[appearance.sun]\nelevation_deg = 2.0\n",
            "elevation_deg",
            "5..=90",
        ),
        ("[appearance.sun]\n\novercast = 1.5\n", "overcast", "0..=1"),
        (
            "[appearance.ground]\ntexture_scale = 3.0\n",
            "texture_scale",
            "0.5..=2",
        ),
        (
            "[appearance.camera]\nexposure_gain = 1.0\nvignetting = 0.9\n",
            "vignetting",
            "0..=0.6",
        ),
        (
            "[appearance.camera]\nauto_exposure_lag_s = -1.0\n",
            "auto_exposure_lag_s",
            "0..=5",
        ),
    ] {
        let e = load(extra).unwrap_err();
        assert_eq!(e.line, Some(line_in(extra, key)), "{extra}: {e}");
        assert!(e.message.contains(key) && e.message.contains(range), "{e}");
    }
    let e = load("[appearance.ground]\ngrass = \"green\"\n").unwrap_err();
    assert!(e.message.contains("#rrggbb"), "{e}");
    let e = load("[appearance.sun]\nazimuth_deg = 360.0\n").unwrap_err();
    assert!(e.message.contains("write 0"), "{e}");
}

#[test]
fn unknown_keys_and_kinds_are_refused() {
    let e = load("[appearance.sun]\nbrightness = 1.0\n").unwrap_err();
    assert!(e.message.contains("brightness"), "{e}");
    let extra = "[[appearance.shadow_caster]]\nkind = \"pole\"\nat = [5.0, 4.0]\nheight_m = 3.0\n";
    let e = load(extra).unwrap_err();
    assert_eq!(e.line, Some(line_in(extra, "kind")), "{e}");
    assert!(e.message.contains("\"tree\" or \"hedge\""), "{e}");
    let extra = "[[appearance.shadow_caster]]\nkind = \"tree\"\nat = [5.0, 4.0]\nheight_m = 3.0\n";
    let e = load(extra).unwrap_err();
    assert!(e.message.contains("needs radius_m"), "{e}");
    let extra = format!("{extra}radius_m = 1.0\nwidth_m = 2.0\n");
    let e = load(&extra).unwrap_err();
    assert_eq!(e.line, Some(line_in(&extra, "width_m")), "{e}");
    assert!(e.message.contains("has no width_m"), "{e}");
}

#[test]
fn a_caster_on_or_near_a_path_is_refused() {
    // The path runs along y = 0, 1.6 m wide: its edge is at y = 0.8.
    let tree = |y: f64| {
        format!("[[appearance.shadow_caster]]\nkind = \"tree\"\nat = [6.0, {y}]\nheight_m = 4.0\nradius_m = 1.0\n")
    };
    assert!(load(&tree(1.2)).is_ok());
    for y in [0.0, 1.0] {
        let extra = tree(y);
        let e = load(&extra).unwrap_err();
        assert_eq!(e.line, Some(line_in(&extra, "at =")), "{e}");
        assert!(e.message.contains("move it onto the grass"), "{e}");
    }
    // A hedge whose corner reaches the path.
    let hedge = "[[appearance.shadow_caster]]\nkind = \"hedge\"\nat = [6.0, 2.0]\nlength_m = 4.0\n\
                 width_m = 1.0\nheight_m = 1.5\nazimuth_deg = 0.0\n";
    assert!(load(hedge).is_err());
}

#[test]
fn random_looks_are_seeded_plausible_and_clear_of_paths() {
    let a = top("appearance = \"random:7\"")
        .unwrap()
        .appearance
        .unwrap();
    let b = top("appearance = \"random:7\"")
        .unwrap()
        .appearance
        .unwrap();
    assert_eq!(a, b);
    assert_eq!(a.random_seed, Some(7));
    let w = load("").unwrap();
    let mut with_casters = 0;
    let mut seen = Vec::new();
    for seed in 0..40 {
        let a = Appearance::random(seed, &w);
        assert!((15.0..=70.0).contains(&a.sun.elevation_deg));
        assert!((0.0..360.0).contains(&a.sun.azimuth_deg));
        assert!((0.7..=1.5).contains(&a.ground.texture_scale));
        assert!((0.0..=0.12).contains(&a.ground.patch_density));
        assert!((0.8..=1.25).contains(&a.camera.exposure_gain));
        for c in &a.shadow_casters {
            assert!(
                c.clearance_m(&w).unwrap() >= CASTER_CLEARANCE_M,
                "{seed}: {c:?}"
            );
        }
        with_casters += usize::from(!a.shadow_casters.is_empty());
        seen.push(a.sun.overcast);
    }
    assert!(
        with_casters > 10,
        "{with_casters} of 40 looks have shadow casters"
    );
    seen.sort_by(f64::total_cmp);
    assert!(
        seen[0] < 0.1 && seen[39] > 0.9,
        "overcast spans its range: {seen:?}"
    );
    for bad in ["random", "random:x", "sunny"] {
        let e = top(&format!("appearance = \"{bad}\"")).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.message.contains("random:SEED"), "{e}");
    }
}
