//! Path traversing (paper, section 3.1): [`traverse`] walks the image from the
//! bottom row upward and returns a [`Traversal`] of path rows; [`ViewGeometry`]
//! turns rows and columns into ground metres through the camera calibration.

use crate::color::{ColorLut, BASE, PATH};
use nalgebra::Vector2;
use vtm_geom::CameraModel;

/// Per-row ground geometry of the calibrated camera: row `v` sees the ground
/// line `x = row_x_m[v]` (robot frame, metres ahead), and column `u` on it lies
/// `(cx - u) * row_lat_m_per_px[v]` metres to the left.
#[derive(Debug, Clone)]
pub struct ViewGeometry {
    pub width: usize,
    pub height: usize,
    pub cx_px: f64,
    /// Ground distance ahead of each row (infinite above the horizon).
    pub row_x_m: Vec<f64>,
    /// Lateral metres per pixel of each row (0 above the horizon).
    pub row_lat_m_per_px: Vec<f64>,
    /// Ground distance of the bottom row and of [`ViewGeometry::top_row`].
    pub near_m: f64,
    pub far_m: f64,
    /// The highest row analysed: the first one no farther than the range
    /// limit (rows above it see the far ground and the sky).
    pub top_row: usize,
}

impl ViewGeometry {
    /// The geometry of `camera`, analysing the ground up to `max_range_m` ahead.
    pub fn new(camera: &CameraModel, max_range_m: f64) -> Self {
        let width = camera.width_px() as usize;
        let height = camera.height_px() as usize;
        let cx = camera.calibration().cx_px;
        let mut row_x_m = Vec::with_capacity(height);
        let mut row_lat = Vec::with_capacity(height);
        for v in 0..height {
            let a = camera.pixel_to_ground(cx, v as f64);
            let b = camera.pixel_to_ground(cx + 1.0, v as f64);
            match (a, b) {
                (Some(a), Some(b)) => {
                    row_x_m.push(a.x);
                    row_lat.push((a.y - b.y).abs());
                }
                _ => {
                    row_x_m.push(f64::INFINITY);
                    row_lat.push(0.0);
                }
            }
        }
        let near_m = row_x_m.last().copied().unwrap_or(f64::NAN);
        let top_row = row_x_m
            .iter()
            .position(|x| x.is_finite() && *x <= max_range_m)
            .unwrap_or(height.saturating_sub(1));
        let far_m = row_x_m.get(top_row).copied().unwrap_or(f64::NAN);
        ViewGeometry {
            top_row,
            width,
            height,
            cx_px: cx,
            row_x_m,
            row_lat_m_per_px: row_lat,
            near_m,
            far_m,
        }
    }

    /// Ground point (robot frame) of pixel `(u, v)`; `None` above the horizon.
    #[inline]
    pub fn ground(&self, u: f64, v: usize) -> Option<Vector2<f64>> {
        let x = *self.row_x_m.get(v)?;
        if !x.is_finite() {
            return None;
        }
        Some(Vector2::new(x, (self.cx_px - u) * self.row_lat_m_per_px[v]))
    }
}

/// One traversed row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathRow {
    /// Image row.
    pub v: u16,
    /// First and last path column of the run.
    pub left: u16,
    pub right: u16,
    /// The run reaches the left / right image border.
    pub clipped_left: bool,
    pub clipped_right: bool,
}

impl PathRow {
    pub fn middle(&self) -> f64 {
        (self.left as f64 + self.right as f64) / 2.0
    }
    pub fn width_px(&self) -> u32 {
        self.right as u32 - self.left as u32 + 1
    }
}

/// The result of traversing one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Traversal {
    /// Rows from the bottom up, every `row_step_px`.
    pub rows: Vec<PathRow>,
    /// The paper's `r`: the last processed row (the image height when no path was found).
    pub last_row: u32,
    /// Mean column of path pixels on the bottom row, if any.
    pub bottom_mean_px: Option<f64>,
    /// Path pixels on the bottom row.
    pub bottom_path_px: u32,
    /// Path-class pixels seen on the scanned rows / pixels scanned (plausibility).
    pub scanned_px: u32,
    pub scanned_path_px: u32,
}

impl Traversal {
    /// The paper's `h - r`: how many image rows the path was followed.
    pub fn rows_followed(&self, height: u32) -> u32 {
        height.saturating_sub(self.last_row)
    }
}

#[inline(always)]
fn is_path(c: u8) -> bool {
    c & (PATH | BASE) != 0
}

/// The rows [`traverse`] may visit (any column of them): from the bottom
/// up every `row_step_px`, down to [`ViewGeometry::top_row`].
pub fn traversed_rows(geo: &ViewGeometry, row_step_px: u32) -> impl Iterator<Item = usize> {
    let step = row_step_px.max(1) as usize;
    let vb = geo.height.saturating_sub(1);
    let top = geo.top_row.min(vb);
    (top..=vb).rev().step_by(step)
}

/// Traverses one RGB8 frame of `geo.width x geo.height` (the caller checks the size).
///
/// As the paper describes: the bottom row's path pixels give a mean column;
/// from it the boundaries are searched outward (a boundary is
/// `boundary_gap_px` consecutive non-path pixels); middle and width follow;
/// the next row up (every `row_step_px`) starts at the current middle; the
/// walk stops at the first row narrower than `min_width_px`, or at the range
/// limit [`ViewGeometry::top_row`].
#[allow(clippy::too_many_arguments)]
pub fn traverse(
    frame: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    row_step_px: u32,
    min_width_px: u32,
    boundary_gap_px: u32,
    min_bottom_path_px: u32,
    out: &mut Traversal,
) {
    traverse_with(
        frame,
        |r, g, b| lut.class(r, g, b),
        geo,
        row_step_px,
        min_width_px,
        boundary_gap_px,
        min_bottom_path_px,
        out,
    )
}

/// [`traverse`] with any pixel classifier (class bits [`PATH`], [`BASE`]);
/// the benchmark runs it with the per-pixel HSV conversion for comparison.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn traverse_with(
    frame: &[u8],
    classify: impl Fn(u8, u8, u8) -> u8,
    geo: &ViewGeometry,
    row_step_px: u32,
    min_width_px: u32,
    boundary_gap_px: u32,
    min_bottom_path_px: u32,
    out: &mut Traversal,
) {
    let w = geo.width;
    let h = geo.height;
    out.rows.clear();
    out.last_row = h as u32;
    out.bottom_mean_px = None;
    out.bottom_path_px = 0;
    out.scanned_px = 0;
    out.scanned_path_px = 0;
    if w < 2 || h < 2 || frame.len() < w * h * 3 {
        return;
    }
    let class = |u: usize, v: usize| -> u8 {
        let i = (v * w + u) * 3;
        classify(frame[i], frame[i + 1], frame[i + 2])
    };
    // Bottom row: mean of path pixels.
    let vb = h - 1;
    let mut sum = 0usize;
    let mut n = 0u32;
    let row = &frame[vb * w * 3..(vb + 1) * w * 3];
    for (u, p) in row.chunks_exact(3).enumerate() {
        if is_path(classify(p[0], p[1], p[2])) {
            sum += u;
            n += 1;
        }
    }
    out.bottom_path_px = n;
    out.scanned_px += w as u32;
    out.scanned_path_px += n;
    if n < min_bottom_path_px.max(1) {
        return;
    }
    let mean = sum as f64 / n as f64;
    out.bottom_mean_px = Some(mean);
    let gap = boundary_gap_px.max(1) as usize;
    let step = row_step_px.max(1) as usize;
    let mut start = (mean.round() as usize).min(w - 1);
    let mut v = vb;
    loop {
        // Find a path pixel at or near the start column (the middle may fall
        // on a grain of another colour).
        let mut s = None;
        for d in 0..=gap {
            if start >= d && is_path(class(start - d, v)) {
                s = Some(start - d);
                break;
            }
            if start + d < w && is_path(class(start + d, v)) {
                s = Some(start + d);
                break;
            }
        }
        let Some(s) = s else {
            out.last_row = v as u32;
            break;
        };
        // Outward boundary search.
        let left = boundary(&class, v, s, w, gap, true, out);
        let right = boundary(&class, v, s, w, gap, false, out);
        let r = PathRow {
            v: v as u16,
            left: left as u16,
            right: right as u16,
            clipped_left: left == 0,
            clipped_right: right == w - 1,
        };
        if r.width_px() < min_width_px {
            out.last_row = v as u32;
            break;
        }
        out.rows.push(r);
        start = ((left + right) / 2).min(w - 1);
        if v < geo.top_row + step {
            out.last_row = geo.top_row as u32;
            break;
        }
        v -= step;
    }
}

/// Walks row `v` outward from path column `s` (to the left, or to the right)
/// until `gap` pixels in a row are not path: the outermost path column.
/// Counts the pixels it scans in `out`.
#[inline(always)]
fn boundary(
    class: &impl Fn(usize, usize) -> u8,
    v: usize,
    s: usize,
    w: usize,
    gap: usize,
    leftward: bool,
    out: &mut Traversal,
) -> usize {
    let mut edge = s;
    let mut miss = 0;
    let mut u = s;
    loop {
        if leftward {
            if u == 0 {
                break;
            }
            u -= 1;
        } else {
            if u + 1 >= w {
                break;
            }
            u += 1;
        }
        out.scanned_px += 1;
        if is_path(class(u, v)) {
            out.scanned_path_px += 1;
            edge = u;
            miss = 0;
        } else {
            miss += 1;
            if miss >= gap {
                break;
            }
        }
    }
    edge
}

/// Frame-level features of a traversal used by steering and crossing detection.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathFeatures {
    /// Mean of `w/2 - m_i` over the rows (px, positive: path to the left).
    pub mean_offset_px: f64,
    /// Path width across its direction, the widest row (5-row median; rows
    /// clipped by the image border count with their visible part), m. NaN
    /// without rows.
    pub width_m: f64,
    /// Typical path width across its direction (median over unclipped rows), m.
    pub median_width_m: f64,
    /// Ground distance of the last path row, m.
    pub reach_m: f64,
    /// The path ends inside the image (grass above, not leaving by a side).
    pub ends_inside: bool,
    /// Approach centreline `y = a + b x` fitted on the near rows (robot frame).
    pub line_a_m: f64,
    pub line_b: f64,
    pub line_ok: bool,
}

/// Computes [`PathFeatures`] from a traversal.
pub fn features(t: &Traversal, geo: &ViewGeometry) -> PathFeatures {
    let mut f = PathFeatures {
        width_m: f64::NAN,
        median_width_m: f64::NAN,
        reach_m: f64::NAN,
        ..Default::default()
    };
    if t.rows.is_empty() {
        return f;
    }
    let half = geo.width as f64 / 2.0;
    f.mean_offset_px = t.rows.iter().map(|r| half - r.middle()).sum::<f64>() / t.rows.len() as f64;
    // Ground middles and widths.
    let mut widths: Vec<(usize, f64)> = Vec::with_capacity(t.rows.len());
    let mids: Vec<Vector2<f64>> = t
        .rows
        .iter()
        .map(|r| geo.ground(r.middle(), r.v as usize).unwrap_or_default())
        .collect();
    // Clipped rows only bound the width from below: they count for the
    // widest row (a departure test) but not for the typical width.
    let mut typical: Vec<f64> = Vec::with_capacity(t.rows.len());
    for (i, r) in t.rows.iter().enumerate() {
        let v = r.v as usize;
        let wm = r.width_px() as f64 * geo.row_lat_m_per_px[v];
        // Slope of the middle line around this row, for the cross-section.
        let (a, b) = (i.saturating_sub(2), (i + 2).min(mids.len() - 1));
        let cos = if b > a {
            let d = mids[b] - mids[a];
            let n = d.norm();
            if n > 1e-6 {
                (d.x / n).abs().max(0.3)
            } else {
                1.0
            }
        } else {
            1.0
        };
        widths.push((i, wm * cos));
        if !(r.clipped_left || r.clipped_right) {
            typical.push(wm * cos);
        }
    }
    if !typical.is_empty() {
        typical.sort_by(f64::total_cmp);
        f.median_width_m = typical[typical.len() / 2];
    }
    if !widths.is_empty() {
        let mut best = f64::NEG_INFINITY;
        for k in 0..widths.len() {
            let lo = k.saturating_sub(2);
            let hi = (k + 3).min(widths.len());
            let mut win: Vec<f64> = widths[lo..hi].iter().map(|w| w.1).collect();
            win.sort_by(f64::total_cmp);
            best = best.max(win[win.len() / 2]);
        }
        f.width_m = best;
    }
    let last = t.rows[t.rows.len() - 1];
    f.reach_m = geo.row_x_m[last.v as usize];
    f.ends_inside = t.last_row as usize > geo.top_row
        && !last.clipped_left
        && !last.clipped_right
        && f.reach_m < geo.far_m - 0.3;
    // Centreline fit on rows up to 1.6 m beyond the nearest row.
    let x0 = mids[0].x;
    let pts: Vec<&Vector2<f64>> = mids.iter().filter(|p| p.x <= x0 + 1.6).collect();
    if pts.len() >= 3 {
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.x).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.y).sum::<f64>() / n;
        let sxx: f64 = pts.iter().map(|p| (p.x - mx).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.x - mx) * (p.y - my)).sum();
        if sxx > 1e-6 {
            f.line_b = (sxy / sxx).clamp(-1.5, 1.5);
            f.line_a_m = my - f.line_b * mx;
            f.line_ok = true;
        }
    }
    f
}

#[cfg(test)]
mod tests;
