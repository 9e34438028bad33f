//! `appearance = "random:SEED"`: every factor drawn from a seeded
//! distribution of plausible outdoor looks (ChaCha8 seeded by `SEED`; the
//! same seed and world give the same look). Uniform `U[a, b]` unless noted:
//!
//! - sun: azimuth `U[0, 360)`, elevation `U[15, 70]` degrees, overcast
//!   `U[0, 1]`;
//! - ground: grass colour the built-in one plus red `U[-15, 20]`, green
//!   `U[-25, 15]`, blue `U[-10, 10]`; gravel the built-in one plus a
//!   brightness `U[-40, 30]` and per channel `U[-10, 10]`; texture scale
//!   log-uniform in `[0.7, 1.5]`; edge raggedness `U[0.5, 2]`; patches in
//!   half the looks, density `U[0, 0.12]`, size `U[0.3, 1.2]` m;
//! - camera: exposure gain log-uniform in `[0.8, 1.25]`, gain noise
//!   `U[0.01, 0.08]`, vignetting `U[0.1, 0.4]`, white balance drift
//!   `U[0, 0.08]`, auto-exposure lag `U[0.2, 1.5]` s, tilt `U[0, 1]` degrees;
//! - shadow casters: `U[0, 10]` per 100 m of path (at most 300), two in
//!   three trees (height `U[3, 12]` m, canopy radius `U[1, 4]` m), the
//!   rest hedges along the path (length `U[2, 12]` m, width `U[0.6, 1.5]`
//!   m, height `U[1, 2.5]` m, within 10 degrees of the path's direction),
//!   beside a random point of a random path, `U[0, 3]` m beyond the
//!   clearance; a draw that lands too near a path is dropped.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Appearance, CameraLook, Ground, ShadowCaster, Sun, CASTER_CLEARANCE_M};
use crate::geometry::wrap_deg;
use crate::world::World;

/// The look `appearance = "random:SEED"` gives `world`.
pub(crate) fn draw_random(seed: u64, world: &World) -> Appearance {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = Appearance::default();
    let sun = Sun {
        azimuth_deg: rng.gen_range(0.0..360.0),
        elevation_deg: rng.gen_range(15.0..=70.0),
        overcast: rng.gen_range(0.0..=1.0),
    };
    let shift = |c: u8, by: f64| (c as f64 + by).round().clamp(0.0, 255.0) as u8;
    let g = d.ground.grass_rgb;
    let grass_rgb = [
        shift(g[0], rng.gen_range(-15.0..=20.0)),
        shift(g[1], rng.gen_range(-25.0..=15.0)),
        shift(g[2], rng.gen_range(-10.0..=10.0)),
    ];
    let bright = rng.gen_range(-40.0..=30.0);
    let gravel_rgb = d
        .ground
        .gravel_rgb
        .map(|c| shift(c, bright + rng.gen_range(-10.0..=10.0)));
    let log_uniform =
        |rng: &mut ChaCha8Rng, lo: f64, hi: f64| rng.gen_range(lo.ln()..=hi.ln()).exp();
    let patches = rng.gen_bool(0.5);
    let ground = Ground {
        grass_rgb,
        gravel_rgb,
        texture_scale: log_uniform(&mut rng, 0.7, 1.5),
        edge_raggedness: rng.gen_range(0.5..=2.0),
        patch_density: if patches {
            rng.gen_range(0.0..=0.12)
        } else {
            0.0
        },
        patch_size_m: rng.gen_range(0.3..=1.2),
    };
    let camera = CameraLook {
        exposure_gain: log_uniform(&mut rng, 0.8, 1.25),
        gain_noise: rng.gen_range(0.01..=0.08),
        vignetting: rng.gen_range(0.1..=0.4),
        white_balance_drift: rng.gen_range(0.0..=0.08),
        auto_exposure_lag_s: rng.gen_range(0.2..=1.5),
        tilt_deg: rng.gen_range(0.0..=1.0),
    };
    let shadow_casters = casters(&mut rng, world);
    Appearance {
        random_seed: Some(seed),
        sun,
        ground,
        camera,
        shadow_casters,
        textures: super::Textures::default(),
    }
}

/// Seeded trees and hedges beside the paths, each clear of every path.
fn casters(rng: &mut ChaCha8Rng, world: &World) -> Vec<ShadowCaster> {
    if world.paths.is_empty() {
        return Vec::new();
    }
    let total_m: f64 = world.paths.iter().map(|p| p.length_m).sum();
    let n = ((total_m / 100.0 * rng.gen_range(0.0..=10.0)).round() as usize).min(300);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let pi = rng.gen_range(0..world.paths.len());
        let path = &world.paths[pi];
        let (c, yaw) = world.point_along(pi, path.a, rng.gen_range(0.0..=path.length_m));
        let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let normal = Vector2::new(-yaw.sin(), yaw.cos()) * side;
        let beyond = 0.5 * path.width_m + CASTER_CLEARANCE_M + 0.05 + rng.gen_range(0.0..=3.0);
        let caster = if rng.gen_bool(2.0 / 3.0) {
            ShadowCaster::Tree {
                at: c + normal * beyond,
                height_m: rng.gen_range(3.0..=12.0),
                radius_m: rng.gen_range(1.0..=4.0),
            }
        } else {
            let width_m = rng.gen_range(0.6..=1.5);
            let along = 90.0 - yaw.to_degrees() + rng.gen_range(-10.0..=10.0);
            ShadowCaster::Hedge {
                at: c + normal * (beyond + 0.5 * width_m),
                length_m: rng.gen_range(2.0..=12.0),
                width_m,
                height_m: rng.gen_range(1.0..=2.5),
                azimuth_deg: wrap_deg(along),
            }
        };
        if caster
            .clearance_m(world)
            .is_some_and(|d| d >= CASTER_CLEARANCE_M)
        {
            out.push(caster);
        }
    }
    out
}
