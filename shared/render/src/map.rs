//! A top-down picture of a world: grass, paths, crossing discs and ids, the
//! base marker, the start pose, a 5 m scale bar, and optionally robot poses.

use image::{Rgb, RgbImage};
use nalgebra::Vector2;
use vtm_world::geometry::closest_on_segment;
use vtm_world::{Pose2, World};

use crate::noise::hash2;

const GRASS: [u8; 3] = [92, 140, 64];
const GRAVEL: [u8; 3] = [196, 180, 148];
const EDGE: [u8; 3] = [120, 104, 80];
const INK: [u8; 3] = [20, 20, 20];
const PAPER: [u8; 3] = [250, 250, 240];
const START: [u8; 3] = [30, 60, 200];

/// Largest picture [`world_map_rgb`] draws (pixels along each side); the
/// scale is reduced to fit.
pub const MAX_MAP_SIDE_PX: u32 = 4096;

/// Top-down picture of `world` at `px_per_m` (north up, east right): paths
/// in gravel colour, crossing ids, the base disc in its colour, the start
/// pose as a blue arrow and a 5 m scale bar at the bottom left.
pub fn world_map_rgb(world: &World, px_per_m: f64) -> RgbImage {
    let mut m = MapCanvas::new(world, px_per_m);
    m.draw_world(world);
    m.img
}

/// A map picture with helpers to add robot poses (used by `vtm-picture`).
pub struct MapCanvas {
    pub img: RgbImage,
    lo: Vector2<f64>,
    hi: Vector2<f64>,
    ppm: f64,
}

impl MapCanvas {
    /// An empty grass canvas covering `world.bounds()`.
    pub fn new(world: &World, px_per_m: f64) -> MapCanvas {
        let (lo, hi) = world.bounds();
        let span = hi - lo;
        let mut ppm = if px_per_m.is_finite() && px_per_m > 0.0 {
            px_per_m
        } else {
            10.0
        };
        let longest = span.x.max(span.y);
        if longest * ppm > MAX_MAP_SIDE_PX as f64 {
            ppm = MAX_MAP_SIDE_PX as f64 / longest;
        }
        let w = ((span.x * ppm).ceil() as u32).max(1);
        let h = ((span.y * ppm).ceil() as u32).max(1);
        let img = RgbImage::from_fn(w, h, |x, y| {
            let n = (hash2(x as i32 / 2, y as i32 / 2, 11) & 15) as i32 - 8;
            Rgb(GRASS.map(|c| (c as i32 + n).clamp(0, 255) as u8))
        });
        MapCanvas { img, lo, hi, ppm }
    }

    /// Pixel of a world point (may be outside the picture).
    pub fn to_px(&self, p: Vector2<f64>) -> (f64, f64) {
        ((p.x - self.lo.x) * self.ppm, (self.hi.y - p.y) * self.ppm)
    }

    fn to_world(&self, x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(self.lo.x + x / self.ppm, self.hi.y - y / self.ppm)
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    /// Fills the capsule of half width `half` around segment `a`-`b`.
    fn capsule(&mut self, a: Vector2<f64>, b: Vector2<f64>, half: f64, c: [u8; 3]) {
        let (ax, ay) = self.to_px(a);
        let (bx, by) = self.to_px(b);
        let r = half * self.ppm + 1.0;
        let (x0, x1) = ((ax.min(bx) - r).floor(), (ax.max(bx) + r).ceil());
        let (y0, y1) = ((ay.min(by) - r).floor(), (ay.max(by) + r).ceil());
        for y in y0 as i64..=y1 as i64 {
            for x in x0 as i64..=x1 as i64 {
                let p = self.to_world(x as f64 + 0.5, y as f64 + 0.5);
                if (closest_on_segment(p, a, b).0 - p).norm() <= half {
                    self.put(x, y, c);
                }
            }
        }
    }

    fn disc(&mut self, at: Vector2<f64>, radius: f64, c: [u8; 3]) {
        self.capsule(at, at, radius, c);
    }

    /// Draws text with a 5x7 pixel font scaled by `scale`, top-left at `(x, y)`.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: [u8; 3]) {
        for (k, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits >> (4 - col) & 1 == 1 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.put(
                                    x + (k as i64 * 6 + col) * scale + dx,
                                    y + row as i64 * scale + dy,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    fn label(&mut self, at: Vector2<f64>, s: &str) {
        let scale = ((self.ppm / 5.0).round() as i64).clamp(1, 4);
        let (px, py) = self.to_px(at);
        let w = (s.chars().count() as i64 * 6 - 1) * scale;
        let h = 7 * scale;
        let x = px.round() as i64 + (self.ppm * 1.2) as i64;
        let y = py.round() as i64 - (self.ppm * 1.2) as i64 - h;
        for yy in y - scale..y + h + scale {
            for xx in x - scale..x + w + scale {
                self.put(xx, yy, PAPER);
            }
        }
        self.text(x, y, s, scale, INK);
    }

    /// Draws a robot pose as a filled arrow 1.6 m long.
    pub fn pose(&mut self, pose: &Pose2, c: [u8; 3]) {
        let f = pose.forward();
        let l = Vector2::new(-f.y, f.x);
        let p = pose.position();
        let tip = p + f * 1.0;
        let left = p - f * 0.6 + l * 0.55;
        let right = p - f * 0.6 - l * 0.55;
        // Fill the triangle by sampling its bounding box.
        let pts = [tip, left, right].map(|q| self.to_px(q));
        let (x0, x1) = (
            pts.iter()
                .map(|q| q.0)
                .fold(f64::INFINITY, f64::min)
                .floor() as i64,
            pts.iter()
                .map(|q| q.0)
                .fold(f64::NEG_INFINITY, f64::max)
                .ceil() as i64,
        );
        let (y0, y1) = (
            pts.iter()
                .map(|q| q.1)
                .fold(f64::INFINITY, f64::min)
                .floor() as i64,
            pts.iter()
                .map(|q| q.1)
                .fold(f64::NEG_INFINITY, f64::max)
                .ceil() as i64,
        );
        let side = |a: (f64, f64), b: (f64, f64), q: (f64, f64)| {
            (b.0 - a.0) * (q.1 - a.1) - (b.1 - a.1) * (q.0 - a.0)
        };
        for y in y0..=y1 {
            for x in x0..=x1 {
                let q = (x as f64 + 0.5, y as f64 + 0.5);
                let s0 = side(pts[0], pts[1], q);
                let s1 = side(pts[1], pts[2], q);
                let s2 = side(pts[2], pts[0], q);
                if (s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0) || (s0 <= 0.0 && s1 <= 0.0 && s2 <= 0.0) {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// Outlines the ground a camera at `pose` sees, up to `max_m` ahead of
    /// the robot (dotted, in colour `c`).
    pub fn view(&mut self, pose: &Pose2, camera: &vtm_world::CameraModel, max_m: f64, c: [u8; 3]) {
        let (w, h) = (camera.width_px() as f64, camera.height_px() as f64);
        let mut border = Vec::new();
        let steps = 64;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            border.push((t * (w - 1.0), h - 1.0)); // bottom row
            border.push((0.0, t * (h - 1.0))); // left column
            border.push((w - 1.0, t * (h - 1.0))); // right column
        }
        // The far edge: the row seeing `max_m` ahead, if it is in the image.
        if let Some((_, v)) = camera.ground_to_pixel(Vector2::new(max_m, 0.0)) {
            if (0.0..h).contains(&v) {
                for k in 0..=steps {
                    border.push((k as f64 / steps as f64 * (w - 1.0), v));
                }
            }
        }
        for (u, v) in border {
            let Some(g) = camera.pixel_to_ground(u, v) else {
                continue;
            };
            if g.x > max_m {
                continue;
            }
            let (x, y) = self.to_px(pose.to_world(g));
            let (x, y) = (x.round() as i64, y.round() as i64);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                self.put(x + dx, y + dy, c);
            }
        }
    }

    /// Draws the whole world: paths, crossings, base, labels, start, scale.
    pub fn draw_world(&mut self, world: &World) {
        let edge = 1.5 / self.ppm; // a thin darker rim
        for p in &world.paths {
            for w in p.points.windows(2) {
                self.capsule(w[0], w[1], 0.5 * p.width_m + edge, EDGE);
            }
        }
        for (c, cr) in world.crossings.iter().enumerate() {
            self.disc(cr.at, world.crossing_radius_m(c) + edge, EDGE);
        }
        for p in &world.paths {
            for w in p.points.windows(2) {
                self.capsule(w[0], w[1], 0.5 * p.width_m, GRAVEL);
            }
        }
        for (c, cr) in world.crossings.iter().enumerate() {
            self.disc(cr.at, world.crossing_radius_m(c), GRAVEL);
        }
        let b = world.base;
        self.disc(world.crossings[b.crossing].at, b.radius_m, b.color_rgb);
        for cr in &world.crossings {
            self.label(cr.at, &cr.id);
        }
        self.pose(&world.start_pose(), START);
        // Scale bar: 5 m.
        let h = self.img.height() as i64;
        let len = (5.0 * self.ppm).round() as i64;
        let thick = ((self.ppm / 8.0).round() as i64).max(2);
        for y in h - 12 - thick..h - 12 {
            for x in 10..10 + len {
                self.put(x, y, INK);
            }
        }
        let scale = ((self.ppm / 8.0).round() as i64).clamp(1, 3);
        self.text(10, h - 14 - thick - 8 * scale, "5 M", scale, INK);
        let name = world.name.to_uppercase();
        self.text(10, 10, &name, scale.max(2), INK);
    }
}

/// 5x7 glyph rows (bit 4 = leftmost column). Unknown characters draw a box.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        ' ' => [0x00; 7],
        _ => [0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_pixels_follow_the_world() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../worlds/small.toml"
        ))
        .unwrap();
        let w = World::from_toml_str(&text).unwrap();
        let ppm = 8.0;
        let img = world_map_rgb(&w, ppm);
        let (lo, hi) = w.bounds();
        assert_eq!(img.width(), ((hi.x - lo.x) * ppm).ceil() as u32);
        // Midpoints of paths are gravel-coloured, points 3 m aside are grass.
        for (i, p) in w.paths.iter().enumerate() {
            let (mid, yaw) = w.point_along(i, p.a, 0.5 * p.length_m);
            let side = Vector2::new(-yaw.sin(), yaw.cos()) * 3.5;
            let at = |q: Vector2<f64>| {
                let x = ((q.x - lo.x) * ppm) as u32;
                let y = ((hi.y - q.y) * ppm) as u32;
                img.get_pixel(x, y).0
            };
            let on = at(mid);
            let off = at(mid + side);
            assert!(on[0] > on[1] - 5, "path {i} mid {on:?}");
            assert!(off[1] > off[0] + 20, "path {i} aside {off:?}");
        }
        // The base disc has the base colour.
        let b = w.crossings[w.base.crossing].at;
        let px = img.get_pixel(((b.x - lo.x) * ppm) as u32, ((hi.y - b.y) * ppm) as u32);
        assert_eq!(px.0, w.base.color_rgb);
    }
}
