//! Junction worlds: one crossing X at the origin with the way in from a
//! dead end S 12 m south (the base, where the robot starts facing X) and
//! exits 12 m long to dead ends at given azimuths, every path one width.
//! Loaded through the world loader, so each is a world the format accepts.
//! Used by the closed-loop tests of wide crossings and by example `wide`.

use vtm_world::{World, WorldError};

/// Leg length (S-X and each exit), m.
pub const LEG_M: f64 = 12.0;

/// The junction world with exits at `exits_deg` (azimuths, degrees), every
/// path `width_m` wide, the base at S; the loader's error for one it refuses
/// (exits too close, say).
pub fn junction(width_m: f64, exits_deg: &[f64]) -> Result<World, WorldError> {
    let exits: Vec<(f64, f64)> = exits_deg.iter().map(|az| (*az, width_m)).collect();
    junction_of(width_m, &exits, false)
}

/// The junction world with the way in `way_in_m` wide and exits
/// `(azimuth, width)` (degrees, m); the base at X when `base_at_x`, else at S.
pub fn junction_of(
    way_in_m: f64,
    exits: &[(f64, f64)],
    base_at_x: bool,
) -> Result<World, WorldError> {
    let mut toml = format!(
        "format = \"vtm-world/1\"\nname = \"junction\"\n\n\
         [[crossing]]\nid = \"X\"\nat = [0.0, 0.0]\n\n\
         [[crossing]]\nid = \"S\"\nat = [0.0, {:.3}]\n\n",
        -LEG_M
    );
    for (k, (az, _)) in exits.iter().enumerate() {
        let r = az.to_radians();
        let (e, n) = (LEG_M * r.sin(), LEG_M * r.cos());
        toml += &format!("[[crossing]]\nid = \"E{k}\"\nat = [{e:.3}, {n:.3}]\n\n");
    }
    toml += &format!("[[path]]\nbetween = [\"S\", \"X\"]\nwidth_m = {way_in_m}\n\n");
    for (k, (_, w)) in exits.iter().enumerate() {
        toml += &format!("[[path]]\nbetween = [\"X\", \"E{k}\"]\nwidth_m = {w}\n\n");
    }
    let base = if base_at_x { "X" } else { "S" };
    toml += &format!(
        "[base]\ncrossing = \"{base}\"\n\n[start]\nfrom = \"S\"\ntoward = \"X\"\nfraction = 0.3\n"
    );
    World::from_toml_str(&toml)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_junction_has_its_exits_where_asked() {
        let w = junction(2.0, &[90.0, 270.0]).expect("loads");
        let x = w.crossing_index("X").expect("X");
        let mut az: Vec<f64> = w.exits(x).iter().map(|e| e.azimuth_deg).collect();
        az.sort_by(f64::total_cmp);
        assert_eq!(az.len(), 3);
        for (got, want) in az.iter().zip([90.0, 180.0, 270.0]) {
            assert!((got - want).abs() < 0.01, "{az:?}");
        }
        assert_eq!(Some(w.base.crossing), w.crossing_index("S"));
    }

    #[test]
    fn exits_closer_than_the_format_allows_are_refused() {
        assert!(junction(1.0, &[0.0, 20.0]).is_err());
    }
}
