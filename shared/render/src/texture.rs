//! Ground texture images (`vtm_world::world::appearance::Textures`) as the
//! renderer samples them: one image pixel per ground point, tiled, in the
//! same 32.32 fixed-point cell coordinates the row walk steps in (no float
//! per pixel, no filtering).

use std::sync::Arc;

use vtm_world::world::appearance::{Texture, Textures};

/// One texture image and its scale on the ground.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tex {
    w: i64,
    h: i64,
    /// `w - 1` and `h - 1` when both are powers of two (tiling by a mask,
    /// not a division).
    masks: Option<(i64, i64)>,
    rgb: Arc<[[u8; 3]]>,
    /// Image pixels per metre, east and north.
    px_per_m: [f64; 2],
}

/// The ground's textures; `None`: that surface is procedural.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct GroundTex {
    pub(crate) grass: Option<Tex>,
    pub(crate) gravel: Option<Tex>,
}

impl GroundTex {
    pub(crate) fn of(t: &Textures) -> GroundTex {
        let tex = |x: &Texture| Tex {
            w: x.width_px as i64,
            h: x.height_px as i64,
            masks: (x.width_px.is_power_of_two() && x.height_px.is_power_of_two())
                .then(|| (x.width_px as i64 - 1, x.height_px as i64 - 1)),
            rgb: x.rgb.clone(),
            px_per_m: [x.width_px as f64 / t.tile_m, x.height_px as f64 / t.tile_m],
        };
        GroundTex {
            grass: t.grass.as_ref().map(tex),
            gravel: t.gravel.as_ref().map(tex),
        }
    }

    /// Whether either surface has an image.
    pub(crate) fn any(&self) -> bool {
        self.grass.is_some() || self.gravel.is_some()
    }

    /// [`Tex::steps`] of the grass and the gravel image (0 for none).
    pub(crate) fn steps(&self, cell_m: f64) -> [[i64; 2]; 2] {
        let of = |t: &Option<Tex>| t.as_ref().map_or([0, 0], |t| t.steps(cell_m));
        [of(&self.grass), of(&self.gravel)]
    }
}

impl Tex {
    /// Image pixels per cell of side `cell_m`, east and north, in 16.16.
    fn steps(&self, cell_m: f64) -> [i64; 2] {
        self.px_per_m.map(|p| (p * cell_m * 65536.0).round() as i64)
    }

    /// The image's colour at the 32.32 cell position `(fx, fy)`, `k` the
    /// level's [`Tex::steps`].
    #[inline(always)]
    pub(crate) fn at(&self, k: [i64; 2], fx: i64, fy: i64) -> (i32, i32, i32) {
        let u = (fx >> 16).wrapping_mul(k[0]) >> 32;
        let n = (fy >> 16).wrapping_mul(k[1]) >> 32;
        let (u, n) = match self.masks {
            Some((mw, mh)) => (u & mw, n & mh),
            None => (u.rem_euclid(self.w), n.rem_euclid(self.h)),
        };
        let p = self.rgb[((self.h - 1 - n) * self.w + u) as usize];
        (p[0] as i32, p[1] as i32, p[2] as i32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tex(w: usize, h: usize, tile_m: f64) -> Tex {
        let rgb: Vec<[u8; 3]> = (0..w * h)
            .map(|i| [(i % w) as u8, (i / w) as u8, 7])
            .collect();
        let t = Textures {
            grass: Some(Texture {
                file: "g.png".into(),
                width_px: w,
                height_px: h,
                rgb: rgb.into(),
            }),
            gravel: None,
            tile_m,
        };
        GroundTex::of(&t).grass.unwrap()
    }

    /// 32.32 cells of `cell_m` at `m` metres.
    fn fixed(m: f64, cell_m: f64) -> i64 {
        (m / cell_m * 4_294_967_296.0) as i64
    }

    #[test]
    fn tiling_by_a_mask_and_by_a_division_agree() {
        let (p2, odd) = (tex(16, 8, 2.0), tex(12, 6, 1.5));
        assert!(p2.masks.is_some() && odd.masks.is_none());
        let cell_m = 0.04;
        for t in [p2, odd] {
            let k = t.steps(cell_m);
            for i in -40..40 {
                let m = i as f64 * 0.137;
                let (fx, fy) = (fixed(m, cell_m), fixed(-0.7 * m, cell_m));
                let u = ((fx >> 16).wrapping_mul(k[0]) >> 32).rem_euclid(t.w);
                let n = ((fy >> 16).wrapping_mul(k[1]) >> 32).rem_euclid(t.h);
                assert_eq!(t.at(k, fx, fy), (u as i32, (t.h - 1 - n) as i32, 7));
            }
        }
    }

    #[test]
    fn a_ground_point_reads_the_pixel_of_its_place_in_the_tile() {
        // 16 x 8 pixels over 2 m: 8 px per metre east, 4 north.
        let t = tex(16, 8, 2.0);
        let cell_m = 0.04;
        let k = t.steps(cell_m);
        let at = |e: f64, n: f64| t.at(k, fixed(e, cell_m), fixed(n, cell_m));
        // 0.3 m east is column 2; 0.3 m north is row 1 from the south edge,
        // image row 6 (row 0 is north).
        assert_eq!(at(0.3, 0.3), (2, 6, 7));
        // One tile further on, the same pixel.
        assert_eq!(at(2.3, 4.3), (2, 6, 7));
        // West and south of the origin the tiling carries on.
        assert_eq!(at(-0.1, -0.1), (15, 0, 7));
    }
}
