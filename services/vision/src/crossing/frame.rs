//! [`analyze_frame`]: what one frame shows of a crossing: the centre on the
//! approach centreline, the path-colour regions on the image periphery
//! connected by path to the approach (their centres on the ground), the
//! radius of the crossing disc and the base blob.

use nalgebra::Vector2;

use super::grid::{GroundGrid, BASEC, CELL_M, PATHC, UNSEEN};
use crate::color::{ColorLut, BASE, PATH};
use crate::traverse::ViewGeometry;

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
    /// The run lies on the top border (the range-limit row) with grass
    /// before and after it there: a path crossing that row whole, its
    /// centre on the path's centreline.
    pub whole_on_top: bool,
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
    /// Base-coloured ground within 1 m of [`AnalysisParams::centre_guess`]
    /// when the frame found no centre, m^2.
    pub base_area_at_guess_m2: Option<f64>,
    /// Radius of the largest path disc at the centre (the crossing disc), m.
    pub disc_radius_m: f64,
    /// Where the connected path along the analysis line first gives way to
    /// ground seen not to be path (two cells in a row), m ahead; `None` when
    /// the line starts off the path or stays on it.
    pub edge_ahead_m: Option<f64>,
    /// How far the path runs clear along the analysis line, m ahead: to
    /// [`Self::edge_ahead_m`] when it is seen, to the last path cell seen
    /// when the line stays on the path, to the grid's near end when the line
    /// starts off it.
    pub clear_ahead_m: f64,
    /// The path ends along the analysis line within the view: its edge is
    /// seen, or the line starts off it (the edge is nearer than the grid).
    pub ends_ahead: bool,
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
    /// The crossing centre estimated so far (robot frame), where the base
    /// is looked for when the frame finds no disc.
    pub centre_guess: Option<Vector2<f64>>,
}

/// Flood fill of path cells connected to the approach path near the robot.
fn connected_mask(grid: &GroundGrid, cells: &[u8], p: &AnalysisParams, mask: &mut Vec<bool>) {
    mask.clear();
    mask.resize(cells.len(), false);
    let mut stack: Vec<usize> = Vec::new();
    let mut x = grid.x0_m + CELL_M * 0.5;
    while x < grid.x0_m + 0.9 {
        for dy in [-0.2, -0.1, 0.0, 0.1, 0.2] {
            if let Some(i) = grid.index(Vector2::new(x, p.line_a_m + p.line_b * x + dy)) {
                if cells[i] >= PATHC && !mask[i] {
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
            if cells[j] >= PATHC && !mask[j] {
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
fn find_centre(
    grid: &GroundGrid,
    cells: &[u8],
    mask: &[bool],
    p: &AnalysisParams,
) -> Option<Vector2<f64>> {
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
                    if cells[i] != UNSEEN {
                        vis += 1;
                        if mask[i] {
                            path += 1;
                        }
                    }
                }
            }
        }
        tracing::trace!(x, total, vis, path, "centre search");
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

/// [`CrossingFrame::edge_ahead_m`] and [`CrossingFrame::clear_ahead_m`]:
/// walking the analysis line out from the grid's near end.
fn edge_along_line(
    grid: &GroundGrid,
    cells: &[u8],
    mask: &[bool],
    p: &AnalysisParams,
) -> (Option<f64>, f64, bool) {
    let mut on_path = false;
    let mut off: Option<f64> = None;
    let mut clear = 0.0;
    for ix in 0..grid.nx {
        let x = grid.x0_m + (ix as f64 + 0.5) * CELL_M;
        let Some(i) = grid.index(Vector2::new(x, p.line_a_m + p.line_b * x)) else {
            continue;
        };
        if mask[i] {
            on_path = true;
            off = None;
            clear = x + 0.5 * CELL_M;
        } else if cells[i] != UNSEEN {
            if !on_path {
                return (None, grid.x0_m, true);
            }
            match off {
                Some(x0) => return (Some(x0 - 0.5 * CELL_M), x0 - 0.5 * CELL_M, true),
                None => off = Some(x),
            }
        }
    }
    (None, clear, false)
}

/// [`CrossingFrame::clear_ahead_m`] along the line `y = line_a_m + line_b x`
/// (robot frame) in the frame last analysed with `scratch`, its connected
/// path seeded from the line the analysis used, m.
pub fn clear_along(grid: &GroundGrid, scratch: &Scratch, line_a_m: f64, line_b: f64) -> f64 {
    let p = AnalysisParams {
        line_a_m,
        line_b,
        path_width_m: 0.0,
        template_ratio: 0.0,
        centre_guess: None,
    };
    if scratch.cells.len() != grid.nx * grid.ny || scratch.mask.len() != scratch.cells.len() {
        return grid.x0_m;
    }
    edge_along_line(grid, &scratch.cells, &scratch.mask, &p).1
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

/// The three pixels read for periphery sample `(u, v, du, dv)`: it and two
/// more, 2 and 4 pixels inward.
#[inline]
fn border_taps(
    &(u, v, du, dv): &(usize, usize, i32, i32),
    w: usize,
    h: usize,
) -> [(usize, usize); 3] {
    std::array::from_fn(|k| {
        let k = k as i32;
        (
            (u as i32 + du * 2 * k).clamp(0, w as i32 - 1) as usize,
            (v as i32 + dv * 2 * k).clamp(0, h as i32 - 1) as usize,
        )
    })
}

/// Every pixel `(u, v)` [`analyze_frame`] reads on the periphery of a
/// `w` x `h` frame analysed up to row `top` (its ground-grid samples are
/// [`GroundGrid::sample_pixels`]).
pub fn periphery_pixels(w: usize, h: usize, top: usize) -> Vec<(usize, usize)> {
    if w < 8 || h < 8 {
        return Vec::new();
    }
    periphery(w, h, top.min(h - 1), 4)
        .iter()
        .flat_map(|b| border_taps(b, w, h))
        .collect()
}

/// Work buffers of the per-frame analysis, reused between frames.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    /// The ground grid's cell classes of the frame.
    cells: Vec<u8>,
    mask: Vec<bool>,
    border: Vec<(usize, usize, i32, i32)>,
}

/// Analyses one frame for a crossing: centre, periphery regions, base blob.
pub fn analyze_frame(
    frame: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    grid: &GroundGrid,
    p: &AnalysisParams,
    scratch: &mut Scratch,
) -> CrossingFrame {
    let mut out = CrossingFrame::default();
    let (w, h) = (geo.width, geo.height);
    if frame.len() < w * h * 3 || w < 8 || h < 8 {
        return out;
    }
    grid.classify(frame, lut, &mut scratch.cells);
    connected_mask(grid, &scratch.cells, p, &mut scratch.mask);
    out.centre = find_centre(grid, &scratch.cells, &scratch.mask, p);
    (out.edge_ahead_m, out.clear_ahead_m, out.ends_ahead) =
        edge_along_line(grid, &scratch.cells, &scratch.mask, p);
    if scratch.border.is_empty() {
        scratch.border = periphery(w, h, geo.top_row.min(h - 1), 4);
    }
    out.regions = periphery_regions(frame, lut, geo, grid, scratch);
    if let Some(c) = out.centre {
        out.disc_radius_m = disc_radius(grid, &scratch.cells, &scratch.mask, c, p);
        out.base_area_m2 = base_area(grid, &scratch.cells, c);
    } else if let Some(g) = p.centre_guess {
        out.base_area_at_guess_m2 = Some(base_area(grid, &scratch.cells, g));
    }
    out
}

/// The path-colour regions along the image periphery (`scratch.border`),
/// each with its centre on the ground and whether it is connected by path
/// (`scratch.mask`) to the approach.
fn periphery_regions(
    frame: &[u8],
    lut: &ColorLut,
    geo: &ViewGeometry,
    grid: &GroundGrid,
    scratch: &Scratch,
) -> Vec<Region> {
    let (w, h) = (geo.width, geo.height);
    let mut regions = Vec::new();
    let class = |u: usize, v: usize| -> bool {
        let i = (v * w + u) * 3;
        lut.class(frame[i], frame[i + 1], frame[i + 2]) & (PATH | BASE) != 0
    };
    let flags: Vec<bool> = scratch
        .border
        .iter()
        .map(|b| {
            let n: u32 = border_taps(b, w, h)
                .iter()
                .map(|&(u, v)| class(u, v) as u32)
                .sum();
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
        let top = |k: usize| scratch.border[k].3 == 1;
        let whole_on_top = start > 0 && end + 1 < nb && top(start - 1) && top(end + 1);
        regions.push(Region {
            u: um as f64,
            v: vm as f64,
            ground: mean,
            size_m: size,
            connected: conn * 2 >= pts.len(),
            whole_on_top,
        });
    }
    regions
}

/// The radius of the crossing disc at centre `c`: the circle grown until it
/// holds grass (cells seen but not connected path), m.
fn disc_radius(
    grid: &GroundGrid,
    cells: &[u8],
    mask: &[bool],
    c: Vector2<f64>,
    p: &AnalysisParams,
) -> f64 {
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
                        bad += (cells[i] != UNSEEN && !mask[i]) as u32;
                    }
                }
            }
        }
        if bad > 2 || rn > 3.0 {
            break;
        }
        r = rn;
    }
    r
}

/// Base-coloured ground within 1 m of centre `c`, m^2.
fn base_area(grid: &GroundGrid, cells: &[u8], c: Vector2<f64>) -> f64 {
    let r = 1.0f64;
    let mut n = 0;
    let rc = (r / CELL_M).ceil() as i64;
    for dx in -rc..=rc {
        for dy in -rc..=rc {
            let q = c + Vector2::new(dx as f64 * CELL_M, dy as f64 * CELL_M);
            if (q - c).norm() <= r {
                if let Some(i) = grid.index(q) {
                    n += (cells[i] == BASEC) as u32;
                }
            }
        }
    }
    n as f64 * CELL_M * CELL_M
}
