//! Crossing recognition (paper, section 3.2).
//!
//! [`GroundGrid`] samples the frame on a bird's-eye grid of the ground in
//! front of the robot through the camera calibration. [`analyze_frame`] finds,
//! in one frame, the crossing centre on the approach centreline, the path-colour
//! regions on the image periphery (left, right and top borders) that are
//! connected by path to the approach, their centres on the ground, and the
//! base blob. [`CrossingTracker`] keeps these per-frame measurements in the
//! odometry frame while the robot approaches and turns them into exit
//! azimuths with the compass ([`CrossingTracker::finish`]).

use nalgebra::Vector2;
use std::collections::VecDeque;
use vtm_world::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_world::CameraModel;

use crate::color::{ColorLut, BASE, PATH};
use crate::traverse::ViewGeometry;

/// Ground grid cell size, m.
pub const CELL_M: f64 = 0.1;
/// Lateral half-extent of the grid, m.
pub const GRID_HALF_WIDTH_M: f64 = 4.5;

/// Cell classes.
pub const UNSEEN: u8 = 0;
pub const GRASS: u8 = 1;
pub const PATHC: u8 = 2;
pub const BASEC: u8 = 3;

const SAMPLES: usize = 5;

/// A bird's-eye grid over the visible ground (robot frame), with the pixel
/// samples of every cell precomputed once.
#[derive(Debug, Clone)]
pub struct GroundGrid {
    pub nx: usize,
    pub ny: usize,
    pub x0_m: f64,
    pub y0_m: f64,
    /// Byte offsets of each cell's samples (`u32::MAX`: cell not in the image).
    samples: Vec<[u32; SAMPLES]>,
    /// Cell classes of the last [`GroundGrid::classify`].
    pub cells: Vec<u8>,
}

impl GroundGrid {
    pub fn new(camera: &CameraModel, geo: &ViewGeometry) -> Self {
        let x0 = (geo.near_m / CELL_M).floor() * CELL_M;
        let x1 = if geo.far_m.is_finite() {
            geo.far_m.min(12.0)
        } else {
            6.0
        };
        let x1 = x1.max(x0 + CELL_M);
        let nx = (((x1 - x0) / CELL_M).ceil() as usize).clamp(1, 200);
        let ny = ((2.0 * GRID_HALF_WIDTH_M / CELL_M).round() as usize).max(1);
        let y0 = -GRID_HALF_WIDTH_M;
        let w = camera.width_px() as usize;
        let mut samples = Vec::with_capacity(nx * ny);
        for ix in 0..nx {
            for iy in 0..ny {
                let cx = x0 + (ix as f64 + 0.5) * CELL_M;
                let cy = y0 + (iy as f64 + 0.5) * CELL_M;
                let q = CELL_M / 4.0;
                let pts = [(0.0, 0.0), (-q, -q), (-q, q), (q, -q), (q, q)];
                let mut s = [u32::MAX; SAMPLES];
                let mut ok = true;
                for (k, (dx, dy)) in pts.iter().enumerate() {
                    match camera.ground_to_pixel(Vector2::new(cx + dx, cy + dy)) {
                        Some((u, v)) if camera.in_image(u, v) => {
                            let (u, v) = (u.round().max(0.0) as usize, v.round().max(0.0) as usize);
                            let u = u.min(w - 1);
                            let v = v.min(camera.height_px() as usize - 1);
                            s[k] = ((v * w + u) * 3) as u32;
                        }
                        _ => ok = false,
                    }
                }
                if !ok {
                    s = [u32::MAX; SAMPLES];
                }
                samples.push(s);
            }
        }
        GroundGrid {
            nx,
            ny,
            x0_m: x0,
            y0_m: y0,
            samples,
            cells: vec![UNSEEN; nx * ny],
        }
    }

    #[inline]
    pub fn index(&self, p: Vector2<f64>) -> Option<usize> {
        let ix = ((p.x - self.x0_m) / CELL_M).floor();
        let iy = ((p.y - self.y0_m) / CELL_M).floor();
        if ix < 0.0 || iy < 0.0 || ix >= self.nx as f64 || iy >= self.ny as f64 {
            return None;
        }
        Some(ix as usize * self.ny + iy as usize)
    }

    /// Centre of cell `i`, robot frame.
    #[inline]
    pub fn centre(&self, i: usize) -> Vector2<f64> {
        let ix = i / self.ny;
        let iy = i % self.ny;
        Vector2::new(
            self.x0_m + (ix as f64 + 0.5) * CELL_M,
            self.y0_m + (iy as f64 + 0.5) * CELL_M,
        )
    }

    /// Classifies every cell of `frame` by majority of its samples.
    pub fn classify(&mut self, frame: &[u8], lut: &ColorLut) {
        for (c, s) in self.cells.iter_mut().zip(&self.samples) {
            if s[0] == u32::MAX {
                *c = UNSEEN;
                continue;
            }
            let mut path = 0;
            let mut base = 0;
            for &o in s {
                let o = o as usize;
                if let Some(p) = frame.get(o..o + 3) {
                    let k = lut.class(p[0], p[1], p[2]);
                    path += (k & (PATH | BASE) != 0) as u32;
                    base += (k & BASE != 0) as u32;
                }
            }
            *c = if base >= 3 {
                BASEC
            } else if path >= 3 {
                PATHC
            } else {
                GRASS
            };
        }
    }
}

/// A path-colour region on the image periphery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Image position of its middle sample.
    pub u: f64,
    pub v: f64,
    /// Its centre on the ground, robot frame: the midpoint of its two ends.
    pub ground: Vector2<f64>,
    /// Its length on the ground, m.
    pub size_m: f64,
    /// Connected by path to the approach / crossing centre.
    pub connected: bool,
}

/// What one frame shows of a crossing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CrossingFrame {
    /// Crossing centre, robot frame, when the disc is well in view.
    pub centre: Option<Vector2<f64>>,
    /// Periphery regions (connected and not).
    pub regions: Vec<Region>,
    /// Base-coloured ground near the centre, m^2.
    pub base_area_m2: f64,
    /// Radius of the largest path disc at the centre (the crossing disc), m.
    pub disc_radius_m: f64,
}

/// Constants of the per-frame analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisParams {
    /// Approach centreline `y = a + b x`, robot frame.
    pub line_a_m: f64,
    pub line_b: f64,
    /// Current path width estimate, m.
    pub path_width_m: f64,
    /// Centre template radius / path width.
    pub template_ratio: f64,
}

/// Flood fill of path cells connected to the approach path near the robot.
fn connected_mask(grid: &GroundGrid, p: &AnalysisParams, mask: &mut Vec<bool>) {
    mask.clear();
    mask.resize(grid.cells.len(), false);
    let mut stack: Vec<usize> = Vec::new();
    let mut x = grid.x0_m + CELL_M * 0.5;
    while x < grid.x0_m + 0.9 {
        for dy in [-0.2, -0.1, 0.0, 0.1, 0.2] {
            if let Some(i) = grid.index(Vector2::new(x, p.line_a_m + p.line_b * x + dy)) {
                if grid.cells[i] >= PATHC && !mask[i] {
                    mask[i] = true;
                    stack.push(i);
                }
            }
        }
        x += CELL_M;
    }
    let (nx, ny) = (grid.nx, grid.ny);
    while let Some(i) = stack.pop() {
        let (ix, iy) = (i / ny, i % ny);
        let mut push = |j: usize| {
            if grid.cells[j] >= PATHC && !mask[j] {
                mask[j] = true;
                stack.push(j);
            }
        };
        if ix > 0 {
            push(i - ny);
        }
        if ix + 1 < nx {
            push(i + ny);
        }
        if iy > 0 {
            push(i - 1);
        }
        if iy + 1 < ny {
            push(i + 1);
        }
    }
}

/// The crossing centre on the approach centreline: the middle of the longest
/// run of positions where a disc of `template_ratio * width` is well in view
/// and entirely path-coloured (wider than the path itself, so only the
/// crossing disc holds it).
fn find_centre(grid: &GroundGrid, mask: &[bool], p: &AnalysisParams) -> Option<Vector2<f64>> {
    let rt = (p.template_ratio * p.path_width_m).clamp(0.4, 2.0);
    let r_cells = (rt / CELL_M).ceil() as i64;
    let mut best_run: (usize, usize) = (0, 0);
    let mut run_start: Option<usize> = None;
    let mut xs = Vec::new();
    let mut x = grid.x0_m + rt;
    while x < grid.x0_m + grid.nx as f64 * CELL_M {
        xs.push(x);
        x += CELL_M / 2.0;
    }
    let mut ok_at = vec![false; xs.len()];
    for (k, &x) in xs.iter().enumerate() {
        let c = Vector2::new(x, p.line_a_m + p.line_b * x);
        let (mut total, mut vis, mut path) = (0u32, 0u32, 0u32);
        for dx in -r_cells..=r_cells {
            for dy in -r_cells..=r_cells {
                let q = c + Vector2::new(dx as f64 * CELL_M, dy as f64 * CELL_M);
                if (q - c).norm() > rt {
                    continue;
                }
                total += 1;
                if let Some(i) = grid.index(q) {
                    if grid.cells[i] != UNSEEN {
                        vis += 1;
                        if mask[i] {
                            path += 1;
                        }
                    }
                }
            }
        }
        if std::env::var_os("VTM_VISION_PROBE").is_some() {
            eprintln!("centre x={x:.2} total={total} vis={vis} path={path}");
        }
        ok_at[k] =
            total > 0 && vis as f64 >= 0.8 * total as f64 && path + (2u32).max(vis / 100) >= vis;
    }
    for k in 0..=ok_at.len() {
        let ok = k < ok_at.len() && ok_at[k];
        match (ok, run_start) {
            (true, None) => run_start = Some(k),
            (false, Some(s)) => {
                if k - s > best_run.1 - best_run.0 {
                    best_run = (s, k);
                }
                run_start = None;
            }
            _ => {}
        }
    }
    if best_run.1 > best_run.0 {
        let x = (xs[best_run.0] + xs[best_run.1 - 1]) / 2.0;
        Some(Vector2::new(x, p.line_a_m + p.line_b * x))
    } else {
        None
    }
}

/// Whether a connected path cell lies within two cells of ground point `g`
/// (border samples fall on cells only partly in the image, which stay unseen).
fn mask_near(grid: &GroundGrid, mask: &[bool], g: Vector2<f64>) -> bool {
    for dx in -2i32..=2 {
        for dy in -2i32..=2 {
            let q = g + Vector2::new(dx as f64 * CELL_M, dy as f64 * CELL_M);
            if grid.index(q).is_some_and(|j| mask[j]) {
                return true;
            }
        }
    }
    false
}

/// The image periphery walked from the bottom of the left border, along the
/// top (the range-limit row `top`), down the right border: `(u, v, inward du, inward dv)`.
fn periphery(
    width: usize,
    height: usize,
    top: usize,
    step: usize,
) -> Vec<(usize, usize, i32, i32)> {
    let mut out = Vec::new();
    let mut v = height - 1;
    loop {
        out.push((0, v, 1, 0));
        if v < top + step {
            break;
        }
        v -= step;
    }
    let mut u = step;
    while u + step < width {
        out.push((u, top, 0, 1));
        u += step;
    }
    let mut v = top;
    while v < height {
        out.push((width - 1, v, -1, 0));
        v += step;
    }
    out
}

/// Work buffers of the per-frame analysis, reused between frames.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    mask: Vec<bool>,
    border: Vec<(usize, usize, i32, i32)>,
}

/// Analyses one frame for a crossing: centre, periphery regions, base blob.
pub fn analyze_frame(
    frame: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    grid: &mut GroundGrid,
    p: &AnalysisParams,
    scratch: &mut Scratch,
) -> CrossingFrame {
    let mut out = CrossingFrame::default();
    let (w, h) = (geo.width, geo.height);
    if frame.len() < w * h * 3 || w < 8 || h < 8 {
        return out;
    }
    grid.classify(frame, lut);
    connected_mask(grid, p, &mut scratch.mask);
    out.centre = find_centre(grid, &scratch.mask, p);

    // Periphery regions.
    if scratch.border.is_empty() {
        scratch.border = periphery(w, h, geo.top_row.min(h - 1), 4);
    }
    let class = |u: usize, v: usize| -> bool {
        let i = (v * w + u) * 3;
        lut.class(frame[i], frame[i + 1], frame[i + 2]) & (PATH | BASE) != 0
    };
    let flags: Vec<bool> = scratch
        .border
        .iter()
        .map(|&(u, v, du, dv)| {
            let mut n = 0;
            for k in 0..3 {
                let uu = (u as i32 + du * 2 * k).clamp(0, w as i32 - 1) as usize;
                let vv = (v as i32 + dv * 2 * k).clamp(0, h as i32 - 1) as usize;
                n += class(uu, vv) as u32;
            }
            n >= 2
        })
        .collect();
    let mut k = 0;
    let nb = flags.len();
    while k < nb {
        if !flags[k] {
            k += 1;
            continue;
        }
        // A run of path samples, bridging gaps of up to 2 samples.
        let start = k;
        let mut end = k;
        let mut j = k + 1;
        while j < nb {
            if flags[j] {
                end = j;
                j += 1;
            } else if j + 2 < nb && (flags[j + 1] || flags[j + 2]) {
                j += 1;
            } else {
                break;
            }
        }
        k = end + 1;
        let mut pts = Vec::with_capacity(end - start + 1);
        let mut conn = 0;
        for &(u, v, _, _) in &scratch.border[start..=end] {
            if let Some(g) = geo.ground(u as f64, v) {
                pts.push(g);
                if mask_near(grid, &scratch.mask, g) {
                    conn += 1;
                }
            }
        }
        if pts.len() < 2 {
            continue;
        }
        // The midpoint of the run's two ends: both lie on the edges of the
        // exit strip, so their midpoint lies on its centreline however
        // obliquely (or across a corner) the periphery cuts it.
        let mean = (pts[0] + pts[pts.len() - 1]) / 2.0;
        let size: f64 = pts.windows(2).map(|q| (q[1] - q[0]).norm()).sum();
        let (um, vm, _, _) = scratch.border[(start + end) / 2];
        out.regions.push(Region {
            u: um as f64,
            v: vm as f64,
            ground: mean,
            size_m: size,
            connected: conn * 2 >= pts.len(),
        });
    }

    // Disc radius: grow the circle at the centre until it holds grass.
    if let Some(c) = out.centre {
        let mut r = (p.template_ratio * p.path_width_m).clamp(0.4, 2.0);
        loop {
            let rn = r + 0.05;
            let rc = (rn / CELL_M).ceil() as i64;
            let mut bad = 0;
            for dx in -rc..=rc {
                for dy in -rc..=rc {
                    let q = c + Vector2::new(dx as f64 * CELL_M, dy as f64 * CELL_M);
                    if (q - c).norm() <= rn {
                        if let Some(i) = grid.index(q) {
                            bad += (grid.cells[i] != UNSEEN && !scratch.mask[i]) as u32;
                        }
                    }
                }
            }
            if bad > 2 || rn > 3.0 {
                break;
            }
            r = rn;
        }
        out.disc_radius_m = r;
    }

    // Base blob near the centre.
    if let Some(c) = out.centre {
        let r = 1.0f64;
        let mut n = 0;
        let rc = (r / CELL_M).ceil() as i64;
        for dx in -rc..=rc {
            for dy in -rc..=rc {
                let q = c + Vector2::new(dx as f64 * CELL_M, dy as f64 * CELL_M);
                if (q - c).norm() <= r {
                    if let Some(i) = grid.index(q) {
                        n += (grid.cells[i] == BASEC) as u32;
                    }
                }
            }
        }
        out.base_area_m2 = n as f64 * CELL_M * CELL_M;
    }
    out
}

/// An odometry pose (the base driver's frame: x, y metres, heading CCW radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdomPose {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub session: u32,
}

impl OdomPose {
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x_m, self.y_m)
    }
    /// A robot-frame point in the odometry frame.
    pub fn to_odom(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading_rad.sin_cos();
        Vector2::new(self.x_m + c * p.x - s * p.y, self.y_m + s * p.x + c * p.y)
    }
    /// An odometry-frame point in the robot frame.
    pub fn to_robot(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading_rad.sin_cos();
        let d = p - self.position();
        Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }
}

/// The exits of a crossing as measured.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossingMeasurement {
    /// Exit azimuths, degrees clockwise from north, excluding the way back.
    pub exits_azimuth_deg: Vec<f64>,
    /// Azimuth, seen from the crossing, of the path the robot came by.
    pub entry_azimuth_deg: f64,
    pub base_seen: bool,
    /// Crossing centre in the odometry frame.
    pub centre_odom: Vector2<f64>,
    /// Frames that contributed.
    pub frames: u32,
    /// Frames with a centre estimate.
    pub centre_frames: u32,
}

/// Parameters of [`CrossingTracker::finish`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExitParams {
    pub back_exclusion_deg: f64,
    pub merge_deg: f64,
    pub min_frames: u32,
    pub base_min_area_m2: f64,
    pub base_min_frame_ratio: f64,
    /// Region centres count only this far beyond the crossing disc, m.
    pub beyond_disc_m: f64,
    /// An exit's direction comes from the line through its region centres
    /// when they spread at least this much along it (standard deviation), m...
    pub line_min_spread_m: f64,
    /// ...scatter at most this much across it (sd), m...
    pub line_max_scatter_m: f64,
    /// ...and the line agrees with the bearing from the centre within this, degrees.
    pub line_max_disagreement_deg: f64,
}

/// Principal axis of a point set: (unit axis, sd along, sd across, mean).
fn principal_axis(pts: &[Vector2<f64>]) -> Option<(Vector2<f64>, f64, f64, Vector2<f64>)> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mean = pts.iter().fold(Vector2::zeros(), |a, b| a + b) / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = p - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let (sxx, sxy, syy) = (sxx / n, sxy / n, syy / n);
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((
        Vector2::new(angle.cos(), angle.sin()),
        l1.sqrt(),
        l2.sqrt(),
        mean,
    ))
}

/// What [`CrossingTracker`] measures from one centre.
struct Measured {
    exits: Vec<f64>,
    back_az: f64,
    lines: Vec<(Vector2<f64>, Vector2<f64>)>,
}

/// Per-frame crossing measurements accumulated in the odometry frame.
#[derive(Debug, Clone, Default)]
pub struct CrossingTracker {
    centre_sum: Vector2<f64>,
    centre_w: f64,
    fallback_centre: Option<Vector2<f64>>,
    /// Region centres (odometry frame), size, frame index.
    points: Vec<(Vector2<f64>, f64, u32)>,
    frames: u32,
    base_frames: u32,
    centre_frames: u32,
    disc_sum: f64,
    /// Path width of the approach, m.
    path_width_m: f64,
    /// Sum of unit vectors of (compass azimuth + odometry heading) in degrees.
    offset_sum: Vector2<f64>,
    /// Recent robot positions (odometry frame).
    trail: VecDeque<Vector2<f64>>,
}

impl CrossingTracker {
    /// Starts tracking a crossing; `trail` holds the robot's recent positions
    /// (oldest first), used for the direction of the way back.
    pub fn new(trail: impl IntoIterator<Item = Vector2<f64>>) -> Self {
        CrossingTracker {
            trail: trail.into_iter().collect(),
            ..Default::default()
        }
    }

    /// Sets the centre guess used until the disc is measured, and the approach path width.
    pub fn set_fallback_centre(&mut self, c: Vector2<f64>, path_width_m: f64) {
        self.fallback_centre = Some(c);
        self.path_width_m = path_width_m;
    }

    /// Mean measured radius of the crossing disc (or 0.75 x the path width), m.
    pub fn disc_radius_m(&self) -> f64 {
        if self.centre_frames > 0 {
            self.disc_sum / self.centre_frames as f64
        } else {
            0.75 * self.path_width_m
        }
    }

    /// Adds one frame's measurement taken at `odom` with `compass_deg`.
    pub fn add(
        &mut self,
        f: &CrossingFrame,
        odom: &OdomPose,
        compass_deg: f64,
        base_min_area_m2: f64,
    ) {
        self.frames += 1;
        let k = (compass_deg + odom.heading_rad.to_degrees()).to_radians();
        self.offset_sum += Vector2::new(k.cos(), k.sin());
        if let Some(c) = f.centre {
            // Nearer and more central views of the disc are better.
            let w = 1.0;
            self.centre_sum += odom.to_odom(c) * w;
            self.centre_w += w;
            self.centre_frames += 1;
            self.disc_sum += f.disc_radius_m;
            if f.base_area_m2 >= base_min_area_m2 {
                self.base_frames += 1;
            }
        }
        for r in f.regions.iter().filter(|r| r.connected) {
            self.points
                .push((odom.to_odom(r.ground), r.size_m, self.frames));
        }
        self.note_position(odom.position());
    }

    /// Records a robot position (while approaching without analysis).
    pub fn note_position(&mut self, p: Vector2<f64>) {
        if self.trail.back().is_none_or(|q| (q - p).norm() > 0.05) {
            self.trail.push_back(p);
            if self.trail.len() > 400 {
                self.trail.pop_front();
            }
        }
    }

    /// The current centre estimate (odometry frame).
    pub fn centre(&self) -> Option<Vector2<f64>> {
        if self.centre_w > 0.0 {
            Some(self.centre_sum / self.centre_w)
        } else {
            self.fallback_centre
        }
    }

    pub fn frames(&self) -> u32 {
        self.frames
    }
    pub fn centre_frames(&self) -> u32 {
        self.centre_frames
    }

    /// Odometry heading (CCW degrees) to compass azimuth offset.
    fn offset_deg(&self) -> f64 {
        wrap_deg(self.offset_sum.y.atan2(self.offset_sum.x).to_degrees())
    }

    /// Azimuth of an odometry-frame direction angle (CCW radians).
    fn azimuth_of(&self, angle_rad: f64) -> f64 {
        wrap_deg(self.offset_deg() - angle_rad.to_degrees())
    }

    /// Exits (azimuths), the way back (azimuth) and the exit centrelines
    /// (mean point, unit axis, odometry frame) seen from centre `c`.
    fn measure(&self, c: Vector2<f64>, p: &ExitParams) -> Option<Measured> {
        if self.frames == 0 {
            return None;
        }
        let mut lines = Vec::new();
        // The way back: toward where the robot was ~3 m before the centre, on
        // this approach (walking the trail back from the newest point: older
        // points may be on another exit of the same crossing, passed before).
        let back = self.recent_trail(c, 3.0).last()?;
        let back_dir = back - c;
        if back_dir.norm() < 0.5 {
            return None;
        }
        let back_angle = back_dir.y.atan2(back_dir.x);
        let back_az = self.azimuth_of(back_angle);
        // Bearings of connected region centres from the crossing centre.
        // Regions near the disc are cuts of the disc itself or neighbouring
        // exits merged where they leave it: only those clearly beyond count.
        let min_dist = self.disc_radius_m() + p.beyond_disc_m;
        let mut b: Vec<(f64, f64, u32, Vector2<f64>)> = Vec::new();
        for &(q, size, frame) in &self.points {
            let d = q - c;
            let dist = d.norm();
            if dist < min_dist {
                continue;
            }
            let az = self.azimuth_of(d.y.atan2(d.x));
            if azimuth_diff_deg(az, back_az).abs() < p.back_exclusion_deg {
                continue;
            }
            b.push((az, dist * size.clamp(0.2, 3.0), frame, q));
        }
        b.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut exits = Vec::new();
        if !b.is_empty() {
            // Circular single-linkage clustering: split at gaps > merge_deg.
            let n = b.len();
            let mut split = None;
            let mut biggest = -1.0;
            for i in 0..n {
                let gap = wrap_deg(b[(i + 1) % n].0 - b[i].0);
                let gap = if n == 1 { 360.0 } else { gap };
                if gap > biggest {
                    biggest = gap;
                    split = Some((i + 1) % n);
                }
            }
            let s = split.unwrap_or(0);
            let order: Vec<(f64, f64, u32, Vector2<f64>)> =
                (0..n).map(|k| b[(s + k) % n]).collect();
            let mut cluster: Vec<(f64, f64, u32, Vector2<f64>)> = vec![order[0]];
            let mut clusters = Vec::new();
            for w in order.windows(2) {
                if wrap_deg(w[1].0 - w[0].0) > p.merge_deg {
                    clusters.push(std::mem::take(&mut cluster));
                }
                cluster.push(w[1]);
            }
            clusters.push(cluster);
            for cl in clusters {
                let mut frames: Vec<u32> = cl.iter().map(|x| x.2).collect();
                frames.sort_unstable();
                frames.dedup();
                if (frames.len() as u32) < p.min_frames {
                    continue;
                }
                let mut s = Vector2::zeros();
                for &(az, w, _, _) in &cl {
                    let r = az.to_radians();
                    s += Vector2::new(r.cos(), r.sin()) * w;
                }
                let from_centre = wrap_deg(s.y.atan2(s.x).to_degrees());
                // The region centres of one exit, seen from successive
                // positions, lie along its centreline: their principal axis
                // gives the exit direction without relying on the centre.
                let pts: Vec<Vector2<f64>> = cl.iter().map(|x| x.3).collect();
                let dir = match principal_axis(&pts) {
                    Some((axis, along_sd, across_sd, mean))
                        if along_sd >= p.line_min_spread_m
                            && across_sd <= p.line_max_scatter_m.min(0.5 * along_sd) =>
                    {
                        let axis = if axis.dot(&(mean - c)) < 0.0 {
                            -axis
                        } else {
                            axis
                        };
                        let az = self.azimuth_of(axis.y.atan2(axis.x));
                        if azimuth_diff_deg(az, from_centre).abs() <= p.line_max_disagreement_deg {
                            lines.push((mean, axis));
                            az
                        } else {
                            from_centre
                        }
                    }
                    _ => from_centre,
                };
                exits.push(dir);
            }
        }
        exits.sort_by(f64::total_cmp);
        Some(Measured {
            exits,
            back_az,
            lines,
        })
    }

    /// The trail of this approach, newest first, up to and including the
    /// first point at least `reach_m` from `c`.
    fn recent_trail(
        &self,
        c: Vector2<f64>,
        reach_m: f64,
    ) -> impl Iterator<Item = Vector2<f64>> + '_ {
        let mut done = false;
        self.trail.iter().rev().copied().take_while(move |q| {
            if done {
                return false;
            }
            done = (q - c).norm() >= reach_m;
            true
        })
    }

    /// The approach centreline from the robot's trail near the crossing.
    fn approach_line(&self, c: Vector2<f64>) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let pts: Vec<Vector2<f64>> = self
            .recent_trail(c, 4.5)
            .filter(|q| (q - c).norm() >= 1.0)
            .collect();
        match principal_axis(&pts) {
            Some((axis, along, across, mean)) if along >= 0.4 && across <= 0.25 * along => {
                Some((mean, axis))
            }
            _ => None,
        }
    }

    /// The crossing centre: where the exit centrelines and the approach
    /// centreline meet (least squares), when at least two well-crossing lines
    /// are known; otherwise the mean of the per-frame disc centres.
    pub fn refined_centre(&self, p: &ExitParams) -> Option<Vector2<f64>> {
        let c0 = self.centre()?;
        let Some(m) = self.measure(c0, p) else {
            return Some(c0);
        };
        let mut lines = m.lines;
        lines.extend(self.approach_line(c0));
        if lines.len() < 2 {
            return Some(c0);
        }
        let mut a = nalgebra::Matrix2::<f64>::zeros();
        let mut bv = Vector2::zeros();
        for (q, u) in &lines {
            let proj = nalgebra::Matrix2::identity() - u * u.transpose();
            a += proj;
            bv += proj * q;
        }
        let eig = a.symmetric_eigen();
        let min_eig = eig.eigenvalues.min();
        if min_eig < 0.3 * (lines.len() as f64 - 1.0).max(1.0) * 0.5 {
            return Some(c0);
        }
        let c1 = a.try_inverse()? * bv;
        if (c1 - c0).norm() > 1.5 || !c1.x.is_finite() {
            return Some(c0);
        }
        Some(c1)
    }

    /// Turns the accumulated measurements into exits. `None` when nothing was measured.
    pub fn finish(&self, p: &ExitParams) -> Option<CrossingMeasurement> {
        let c = self.refined_centre(p)?;
        let m = self.measure(c, p)?;
        let base_seen = self.centre_frames > 0
            && self.base_frames as f64 >= p.base_min_frame_ratio * self.centre_frames as f64;
        Some(CrossingMeasurement {
            exits_azimuth_deg: m.exits,
            entry_azimuth_deg: m.back_az,
            base_seen,
            centre_odom: c,
            frames: self.frames,
            centre_frames: self.centre_frames,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trail of an earlier pass through the same crossing (in from the
    /// east, out to the south to a dead end) and the return from the south:
    /// the way back and the approach line must come from the return only.
    #[test]
    fn the_way_back_is_taken_from_this_approach_not_an_earlier_pass() {
        let mut trail = Vec::new();
        // Earlier: from (6, 0) west to the centre (0, 0)...
        for k in 0..=120 {
            trail.push(Vector2::new(6.0 - k as f64 * 0.05, 0.0));
        }
        // ...south to (0, -7)...
        for k in 1..=140 {
            trail.push(Vector2::new(0.0, -(k as f64) * 0.05));
        }
        // ...and back north, up to 0.1 m before the centre.
        for k in 1..=138 {
            trail.push(Vector2::new(0.0, -7.0 + k as f64 * 0.05));
        }
        let t = CrossingTracker::new(trail);
        let c = Vector2::new(0.0, 0.0);
        let back = t.recent_trail(c, 3.0).last().expect("a point 3 m back");
        assert!(
            back.x.abs() < 1e-9 && (back.y + 3.0).abs() < 0.06,
            "way back toward the south branch, got {back:?}"
        );
        assert!(t
            .recent_trail(c, 4.5)
            .all(|q| q.x.abs() < 1e-9 && q.y < 0.0));
        let (_, axis) = t.approach_line(c).expect("a straight approach");
        assert!(
            axis.x.abs() < 1e-6,
            "north-south approach line, got {axis:?}"
        );
    }
}
