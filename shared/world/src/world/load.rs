//! The `vtm-world/1` loader: the on-disk form (raw TOML tables), the line
//! lookup for error messages, and every validation rule of the format, from
//! one table at a time to the whole network (exits, intersections,
//! connectivity). [`World::from_toml_str`] is its entry point.

use nalgebra::Vector2;
use serde::Deserialize;

use super::*;

mod tables;
use tables::{base_of, check_degrees, crossings_of, path_of, start_of};

// ---------------------------------------------------------------------------
// On-disk form

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    format: String,
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    crossing: Vec<RawCrossing>,
    #[serde(default)]
    path: Vec<RawPath>,
    base: Option<RawBase>,
    start: Option<RawStart>,
    /// Checked by [`super::appearance`].
    appearance: Option<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCrossing {
    id: String,
    at: [f64; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPath {
    between: Vec<String>,
    width_m: Option<f64>,
    #[serde(default)]
    via: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBase {
    crossing: String,
    color: Option<String>,
    radius_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStart {
    from: String,
    toward: String,
    fraction: Option<f64>,
}

/// Line numbers (1-based) of the table headers in the text, for semantic errors.
struct Lines<'a> {
    text: &'a str,
}

impl Lines<'_> {
    /// Line of the `n`-th (0-based) header `header` (e.g. `[[path]]`).
    fn nth_header(&self, header: &str, n: usize) -> Option<usize> {
        self.text
            .lines()
            .enumerate()
            .filter(|(_, l)| {
                let t = l.trim_start();
                t.starts_with(header)
                    && t[header.len()..]
                        .trim_start()
                        .chars()
                        .next()
                        .is_none_or(|c| c == '#')
            })
            .nth(n)
            .map(|(i, _)| i + 1)
    }

    fn crossing(&self, n: usize) -> Option<usize> {
        self.nth_header("[[crossing]]", n)
    }

    fn path(&self, n: usize) -> Option<usize> {
        self.nth_header("[[path]]", n)
    }

    fn table(&self, name: &str) -> Option<usize> {
        self.nth_header(&format!("[{name}]"), 0)
    }

    /// Line of the first top-level `key = ...`.
    fn key(&self, key: &str) -> Option<usize> {
        self.text
            .lines()
            .enumerate()
            .find(|(_, l)| {
                let t = l.trim_start();
                t.starts_with(key) && t[key.len()..].trim_start().starts_with('=')
            })
            .map(|(i, _)| i + 1)
    }
}

fn invalid(msg: impl Into<String>, line: Option<usize>, item: impl Into<String>) -> WorldError {
    let mut e = WorldError::new(WorldErrorKind::Invalid, msg).for_item(item);
    e.line = line;
    e
}

fn valid_id(id: &str) -> bool {
    !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

pub(crate) fn parse_color(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let b = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([b(0)?, b(2)?, b(4)?])
}

fn polyline_length(points: &[Vector2<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

fn cross2(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Whether closed segments `p1-p2` and `q1-q2` share at least one point.
fn segments_touch(p1: Vector2<f64>, p2: Vector2<f64>, q1: Vector2<f64>, q2: Vector2<f64>) -> bool {
    let eps = 1e-9;
    let d1 = cross2(q2 - q1, p1 - q1);
    let d2 = cross2(q2 - q1, p2 - q1);
    let d3 = cross2(p2 - p1, q1 - p1);
    let d4 = cross2(p2 - p1, q2 - p1);
    if ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
    {
        return true;
    }
    let on = |a: Vector2<f64>, b: Vector2<f64>, p: Vector2<f64>| {
        (closest_on_segment(p, a, b).0 - p).norm() < 1e-6
    };
    on(q1, q2, p1) || on(q1, q2, p2) || on(p1, p2, q1) || on(p1, p2, q2)
}

/// Parses and checks a `vtm-world/1` TOML document; `dir` is the directory
/// files it names are relative to (`None`: the current directory).
pub(super) fn parse(text: &str, dir: Option<&Path>) -> Result<World, WorldError> {
    let raw: RawWorld = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| 1 + text[..s.start.min(text.len())].matches('\n').count());
        let mut err = WorldError::new(
            WorldErrorKind::Syntax,
            format!(
                "{} (see the vtm-world/1 format in issue 3)",
                e.message().trim()
            ),
        );
        err.line = line;
        err
    })?;
    World::from_raw(raw, &Lines { text }, dir)
}

impl World {
    fn from_raw(raw: RawWorld, lines: &Lines<'_>, dir: Option<&Path>) -> Result<World, WorldError> {
        if raw.format != FORMAT {
            return Err(invalid(
                format!("format is {:?}, expected {FORMAT:?}", raw.format),
                lines.key("format"),
                "format",
            ));
        }

        let (crossings, index) = crossings_of(&raw.crossing, lines)?;
        let paths = (raw.path.iter().enumerate())
            .map(|(i, p)| path_of(i, p, &crossings, &index, lines))
            .collect::<Result<Vec<_>, _>>()?;
        check_degrees(&crossings, &paths, lines)?;
        let base = base_of(raw.base, &index, lines)?;
        let start = start_of(raw.start, &index, &paths, lines)?;

        let mut world = World {
            appearance: None,
            name: raw.name,
            description: raw.description,
            crossings,
            paths,
            base,
            start,
        };
        world.check_exits(lines)?;
        world.check_contract(lines)?;
        world.check_vias(lines)?;
        world.check_intersections(lines)?;
        world.check_connected(lines)?;
        world.appearance = super::appearance::parse(raw.appearance, lines.text, &world, dir)?;
        Ok(world)
    }

    pub(super) fn path_item(&self, i: usize) -> String {
        let p = &self.paths[i];
        format!(
            "path #{} ({}-{})",
            i + 1,
            self.crossings[p.a].id,
            self.crossings[p.b].id
        )
    }

    fn check_exits(&self, lines: &Lines<'_>) -> Result<(), WorldError> {
        for c in 0..self.crossings.len() {
            let ex = self.exits(c);
            if ex.len() < 2 {
                continue;
            }
            for (k, e) in ex.iter().enumerate() {
                let next = &ex[(k + 1) % ex.len()];
                let gap = wrap_deg(next.azimuth_deg - e.azimuth_deg);
                if gap < MIN_EXIT_SEPARATION_DEG {
                    return Err(invalid(
                        format!(
                            "exits along {} (azimuth {:.1}) and {} (azimuth {:.1}) are only \
                             {gap:.1} degrees apart, at least {MIN_EXIT_SEPARATION_DEG} needed; \
                             move a via point",
                            self.path_item(e.path),
                            e.azimuth_deg,
                            self.path_item(next.path),
                            next.azimuth_deg
                        ),
                        lines.crossing(c),
                        format!("crossing {:?}", self.crossings[c].id),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The base and the two crossings of the start are map vertices: none of
    /// them may be a bend inside one edge ([`CrossingKind::Bend`]).
    fn check_contract(&self, lines: &Lines<'_>) -> Result<(), WorldError> {
        let s = &self.start;
        for (c, what, line) in [
            (self.base.crossing, "the base", lines.table("base")),
            (s.from, "the start's `from`", lines.table("start")),
            (s.toward, "the start's `toward`", lines.table("start")),
        ] {
            // The base is a vertex by rule; judge its crossing as if unmarked.
            let turn = self.two_path_turn_deg(c);
            if let Some(turn_deg) = turn.filter(|t| *t < crate::contract::BEND_MAX_TURN_DEG) {
                return Err(invalid(
                    format!(
                        "{what} is crossing {:?}, a crossing of two paths turning only {turn_deg:.0} deg: \
                         a bend inside one edge, not a map vertex (vertices turn >= {:.0} deg, \
                         bends < {:.0} deg); put it at a dead end, a crossing of three or more \
                         paths or a sharper corner",
                        self.crossings[c].id,
                        crate::contract::VERTEX_MIN_TURN_DEG,
                        crate::contract::BEND_MAX_TURN_DEG,
                    ),
                    line,
                    format!("crossing {:?}", self.crossings[c].id),
                ));
            }
        }
        Ok(())
    }

    /// No path kinks at a via point by more than
    /// [`crate::contract::VIA_REFUSE_TURN_DEG`].
    fn check_vias(&self, lines: &Lines<'_>) -> Result<(), WorldError> {
        match self.refused_via() {
            Some(s) => Err(invalid(
                self.sharp_via_message(&s),
                lines.path(s.path),
                self.path_item(s.path),
            )),
            None => Ok(()),
        }
    }

    fn check_intersections(&self, lines: &Lines<'_>) -> Result<(), WorldError> {
        // Segment list: (path, segment index, p, q, crossing at p, crossing at q).
        struct Seg {
            path: usize,
            k: usize,
            p: Vector2<f64>,
            q: Vector2<f64>,
            cp: Option<usize>,
            cq: Option<usize>,
        }
        let mut segs = Vec::new();
        for (i, path) in self.paths.iter().enumerate() {
            let n = path.points.len() - 1;
            for k in 0..n {
                segs.push(Seg {
                    path: i,
                    k,
                    p: path.points[k],
                    q: path.points[k + 1],
                    cp: (k == 0).then_some(path.a),
                    cq: (k + 1 == n).then_some(path.b),
                });
            }
        }
        for (x, s) in segs.iter().enumerate() {
            for t in &segs[x + 1..] {
                if s.path == t.path && t.k == s.k + 1 {
                    // Consecutive segments share their via point; they overlap
                    // only if the path folds back on itself.
                    let d1 = s.q - s.p;
                    let d2 = t.q - t.p;
                    if cross2(d1, d2).abs() < 1e-9 * d1.norm() * d2.norm() && d1.dot(&d2) < 0.0 {
                        return Err(invalid(
                            "path folds back on itself at a via point",
                            lines.path(s.path),
                            self.path_item(s.path),
                        ));
                    }
                    continue;
                }
                // A shared crossing endpoint is where paths may meet.
                let shared = [(s.cp, s.p), (s.cq, s.q)].into_iter().find_map(|(c, pt)| {
                    c.filter(|c| t.cp == Some(*c) || t.cq == Some(*c))
                        .map(|_| pt)
                });
                let touching = match shared {
                    Some(at) => {
                        // Both end at the same crossing: they overlap only when
                        // collinear and leaving in the same direction (the exit
                        // separation rule normally reports that first).
                        let ds = if (s.p - at).norm() < 1e-9 {
                            s.q - at
                        } else {
                            s.p - at
                        };
                        let dt = if (t.p - at).norm() < 1e-9 {
                            t.q - at
                        } else {
                            t.p - at
                        };
                        let other_end_s = if (s.p - at).norm() < 1e-9 { s.q } else { s.p };
                        let other_end_t = if (t.p - at).norm() < 1e-9 { t.q } else { t.p };
                        let collinear = cross2(ds, dt).abs() < 1e-9 * ds.norm() * dt.norm()
                            && ds.dot(&dt) > 0.0;
                        // Or when both of their far ends touch too (two straight
                        // paths between the same pair).
                        collinear
                            || segments_touch(other_end_s, other_end_s, t.p, t.q)
                            || segments_touch(other_end_t, other_end_t, s.p, s.q)
                    }
                    None => segments_touch(s.p, s.q, t.p, t.q),
                };
                if touching {
                    return Err(invalid(
                        format!(
                            "crosses or touches {} away from a crossing; paths may only meet \
                             at crossings (add a crossing there or move a via point)",
                            self.path_item(t.path)
                        ),
                        lines.path(s.path),
                        self.path_item(s.path),
                    ));
                }
            }
        }
        self.check_clearances(lines)
    }

    /// A path must not run through a crossing it does not join.
    fn check_clearances(&self, lines: &Lines<'_>) -> Result<(), WorldError> {
        for (i, path) in self.paths.iter().enumerate() {
            for (c, cr) in self.crossings.iter().enumerate() {
                if c == path.a || c == path.b {
                    continue;
                }
                let clearance = self.crossing_radius_m(c).max(0.0) + 0.5 * path.width_m;
                let d = polyline_distance(&path.points, cr.at).0;
                if d < clearance {
                    return Err(invalid(
                        format!(
                            "passes {d:.2} m from crossing {:?} which it does not join \
                             (needs {clearance:.2} m clearance); join it there or move a via point",
                            cr.id
                        ),
                        lines.path(i),
                        self.path_item(i),
                    ));
                }
            }
        }
        Ok(())
    }

    fn check_connected(&self, lines: &Lines<'_>) -> Result<(), WorldError> {
        let n = self.crossings.len();
        let mut adj = vec![Vec::new(); n];
        for p in &self.paths {
            adj[p.a].push(p.b);
            adj[p.b].push(p.a);
        }
        let mut seen = vec![false; n];
        let mut stack = vec![self.base.crossing];
        seen[self.base.crossing] = true;
        while let Some(c) = stack.pop() {
            for &d in &adj[c] {
                if !seen[d] {
                    seen[d] = true;
                    stack.push(d);
                }
            }
        }
        if let Some(c) = seen.iter().position(|s| !s) {
            return Err(invalid(
                format!(
                    "cannot be reached from the base crossing {:?}: the network is not connected",
                    self.crossings[self.base.crossing].id
                ),
                lines.crossing(c),
                format!("crossing {:?}", self.crossings[c].id),
            ));
        }
        Ok(())
    }
}
