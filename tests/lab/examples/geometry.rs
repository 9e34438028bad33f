//! Shipped-world geometry the default strategy relies on: the smallest
//! distance between two crossings and the largest difference between an
//! exit's azimuth and the chord bearing to the crossing it leads to.
//!
//! `cargo run -p vtm-lab --example geometry`

use std::path::PathBuf;
use vtm_world::geometry::{azimuth_diff_deg, bearing_deg};
use vtm_world::score::GroundTruth;
use vtm_world::World;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../worlds"));
    for name in ["minimal", "small", "middle", "large", "rosarium", "default"] {
        let w = World::load(&dir.join(format!("{name}.toml")))?;
        let t = GroundTruth::from_world(&w);
        let p = |i: usize| nalgebra::Vector2::new(t.positions[i][0], t.positions[i][1]);
        let mut min_sep = f64::INFINITY;
        for i in 0..t.positions.len() {
            for j in 0..i {
                min_sep = min_sep.min((p(i) - p(j)).norm());
            }
        }
        let mut max_dev: f64 = 0.0;
        let mut max_ratio: f64 = 0.0;
        let mut min_len = f64::INFINITY;
        for (i, ex) in t.exits.iter().enumerate() {
            for x in ex {
                let dev = azimuth_diff_deg(x.azimuth_deg, bearing_deg(p(i), p(x.to))).abs();
                max_dev = max_dev.max(dev);
                max_ratio = max_ratio.max(x.length_m / (p(i) - p(x.to)).norm());
                min_len = min_len.min(x.length_m);
            }
        }
        let degs: Vec<usize> = t.exits.iter().map(Vec::len).collect();
        println!(
            "{name:<9} min separation {min_sep:5.1} m, shortest path {min_len:5.1} m, exit vs chord up to {max_dev:5.1} deg, length/chord up to {max_ratio:.2}, degrees {degs:?}"
        );
    }
    Ok(())
}
