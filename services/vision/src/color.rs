//! Colour classes from an HSV specification, compiled once into an RGB
//! lookup table ([`ColorLut`]) so that no pixel is ever converted to HSV at
//! run time (paper, section 3). [`classify_naive`] is the per-pixel HSV
//! reference used by the tests and the benchmark ratio.

use crate::config::HsvRange;

/// Bit of a class byte: path colour.
pub const PATH: u8 = 1;
/// Bit of a class byte: base marker colour.
pub const BASE: u8 = 2;

/// Bits kept per channel in the table index (6: 64 levels, a 256 KiB table).
pub const LUT_BITS: u32 = 6;
const SHIFT: u32 = 8 - LUT_BITS;
const LEVELS: usize = 1 << LUT_BITS;

/// RGB (0..=255) to HSV: hue degrees `[0, 360)`, saturation and value `[0, 1]`.
#[inline]
pub fn rgb_to_hsv(r: f64, g: f64, b: f64) -> (f64, f64, f64) {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let v = max / 255.0;
    let s = if max > 0.0 { d / max } else { 0.0 };
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, s, v)
}

/// The class byte of one pixel by direct HSV conversion (no table).
#[inline]
pub fn classify_naive(px: [u8; 3], path: &[HsvRange], base: &[HsvRange]) -> u8 {
    let (h, s, v) = rgb_to_hsv(px[0] as f64, px[1] as f64, px[2] as f64);
    let mut c = 0;
    if path.iter().any(|r| r.contains(h, s, v)) {
        c |= PATH;
    }
    if base.iter().any(|r| r.contains(h, s, v)) {
        c |= BASE;
    }
    c
}

/// An RGB lookup table of colour classes (bits [`PATH`], [`BASE`]), indexed
/// by the top [`LUT_BITS`] bits of each channel.
#[derive(Clone)]
pub struct ColorLut {
    table: Vec<u8>,
}

impl std::fmt::Debug for ColorLut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let path = self.table.iter().filter(|&&c| c & PATH != 0).count();
        let base = self.table.iter().filter(|&&c| c & BASE != 0).count();
        write!(f, "ColorLut {{ path cells: {path}, base cells: {base} }}")
    }
}

impl ColorLut {
    /// Compiles HSV boxes into the table: each RGB cell is classified at its centre.
    pub fn compile(path: &[HsvRange], base: &[HsvRange]) -> ColorLut {
        let mut table = vec![0u8; LEVELS * LEVELS * LEVELS];
        let step = (1u32 << SHIFT) as f64;
        let centre = |i: usize| i as f64 * step + (step - 1.0) / 2.0;
        for r in 0..LEVELS {
            for g in 0..LEVELS {
                for b in 0..LEVELS {
                    let (h, s, v) = rgb_to_hsv(centre(r), centre(g), centre(b));
                    let mut c = 0;
                    if path.iter().any(|x| x.contains(h, s, v)) {
                        c |= PATH;
                    }
                    if base.iter().any(|x| x.contains(h, s, v)) {
                        c |= BASE;
                    }
                    table[(r << (2 * LUT_BITS)) | (g << LUT_BITS) | b] = c;
                }
            }
        }
        ColorLut { table }
    }

    /// The class byte of an RGB triple.
    #[inline(always)]
    pub fn class(&self, r: u8, g: u8, b: u8) -> u8 {
        let i = ((r as usize >> SHIFT) << (2 * LUT_BITS))
            | ((g as usize >> SHIFT) << LUT_BITS)
            | (b as usize >> SHIFT);
        // The index is < LEVELS^3 by construction, so this never panics.
        self.table[i]
    }

    /// The class byte of pixel `(u, v)` of a 640-wide RGB8 frame; 0 outside the slice.
    #[inline(always)]
    pub fn class_at(&self, frame: &[u8], width: usize, u: usize, v: usize) -> u8 {
        let i = (v * width + u) * 3;
        match frame.get(i..i + 3) {
            Some(p) => self.class(p[0], p[1], p[2]),
            None => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::VisionConfig;

    #[test]
    fn hsv_of_known_colours() {
        let (h, s, v) = rgb_to_hsv(255.0, 0.0, 0.0);
        assert!((h - 0.0).abs() < 1e-9 && (s - 1.0).abs() < 1e-9 && (v - 1.0).abs() < 1e-9);
        let (h, _, _) = rgb_to_hsv(0.0, 255.0, 0.0);
        assert!((h - 120.0).abs() < 1e-9);
        let (h, _, _) = rgb_to_hsv(0.0, 0.0, 255.0);
        assert!((h - 240.0).abs() < 1e-9);
        let (h, s, v) = rgb_to_hsv(128.0, 128.0, 128.0);
        assert!(h == 0.0 && s == 0.0 && (v - 128.0 / 255.0).abs() < 1e-9);
    }

    #[test]
    fn table_agrees_with_direct_hsv_away_from_box_edges() {
        // The independent oracle is the per-pixel HSV conversion. Cells that
        // straddle a box edge may differ; away from edges they must agree.
        let cfg = VisionConfig::default();
        let lut = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
        let mut checked = 0;
        let mut seed = 12345u64;
        for _ in 0..200_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let px = [(seed >> 16) as u8, (seed >> 32) as u8, (seed >> 48) as u8];
            let direct = classify_naive(px, &cfg.colour.path_hsv, &cfg.colour.base_hsv);
            // Is the whole table cell on one side of every edge?
            let lo = px.map(|c| c & !((1 << SHIFT) - 1));
            let mut uniform = true;
            for dr in [0u8, 3] {
                for dg in [0u8, 3] {
                    for db in [0u8, 3] {
                        let q = [lo[0] + dr, lo[1] + dg, lo[2] + db];
                        if classify_naive(q, &cfg.colour.path_hsv, &cfg.colour.base_hsv) != direct {
                            uniform = false;
                        }
                    }
                }
            }
            if uniform {
                checked += 1;
                assert_eq!(lut.class(px[0], px[1], px[2]), direct, "{px:?}");
            }
        }
        assert!(checked > 150_000);
    }

    #[test]
    fn default_colours() {
        let cfg = VisionConfig::default();
        let lut = ColorLut::compile(&cfg.colour.path_hsv, &cfg.colour.base_hsv);
        assert_eq!(lut.class(0xd2, 0x28, 0x28), BASE); // the base marker
        assert_eq!(lut.class(170, 150, 120) & PATH, PATH); // sand gravel
        assert_eq!(lut.class(70, 120, 50), 0); // grass
        assert_eq!(lut.class(0, 0, 0), 0);
        assert_eq!(lut.class(255, 255, 255), 0);
        assert_eq!(lut.class_at(&[1, 2], 640, 10, 10), 0);
    }
}
