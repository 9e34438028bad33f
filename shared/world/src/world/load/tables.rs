//! The loader's tables one at a time: crossings, paths, the degree of each
//! crossing, the base and the start, each checked against the format's
//! rules with the line of the table in every error.

use std::collections::HashMap;

use super::*;

/// The crossings, checked, and the index of their ids.
pub(super) fn crossings_of(
    raw: &[RawCrossing],
    lines: &Lines<'_>,
) -> Result<(Vec<Crossing>, HashMap<String, usize>), WorldError> {
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut crossings = Vec::with_capacity(raw.len());
    for (i, c) in raw.iter().enumerate() {
        let item = format!("crossing {:?}", c.id);
        if !valid_id(&c.id) {
            return Err(invalid(
                "id must be non-empty and use only letters, digits, '_' and '-'",
                lines.crossing(i),
                item,
            ));
        }
        if !(c.at[0].is_finite() && c.at[1].is_finite()) {
            return Err(invalid("`at` must be finite", lines.crossing(i), item));
        }
        if let Some(&j) = index.get(&c.id) {
            return Err(invalid(
                format!(
                    "duplicate id: already used by crossing #{} (line {})",
                    j + 1,
                    lines.crossing(j).map_or("?".into(), |l| l.to_string())
                ),
                lines.crossing(i),
                item,
            ));
        }
        index.insert(c.id.clone(), i);
        crossings.push(Crossing {
            id: c.id.clone(),
            at: Vector2::new(c.at[0], c.at[1]),
        });
    }
    if crossings.len() < 2 {
        return Err(invalid(
            "a world needs at least two crossings joined by a path",
            None,
            "world",
        ));
    }
    for (i, a) in crossings.iter().enumerate() {
        for (j, b) in crossings.iter().enumerate().skip(i + 1) {
            if (a.at - b.at).norm() < 1.0 {
                return Err(invalid(
                    format!("lies within 1 m of crossing {:?}", a.id),
                    lines.crossing(j),
                    format!("crossing {:?}", b.id),
                ));
            }
        }
    }
    Ok((crossings, index))
}

/// Path `i` of the file, checked.
pub(super) fn path_of(
    i: usize,
    p: &RawPath,
    crossings: &[Crossing],
    index: &HashMap<String, usize>,
    lines: &Lines<'_>,
) -> Result<PathSeg, WorldError> {
    let line = lines.path(i);
    let item = format!("path #{} ({})", i + 1, p.between.join("-"));
    if p.between.len() != 2 {
        return Err(invalid(
            format!(
                "`between` must name exactly two crossings, it names {}",
                p.between.len()
            ),
            line,
            item,
        ));
    }
    let lookup = |id: &String| {
        index.get(id).copied().ok_or_else(|| {
            invalid(
                format!("unknown crossing id {id:?}; declare it in a [[crossing]] table"),
                line,
                item.clone(),
            )
        })
    };
    let a = lookup(&p.between[0])?;
    let b = lookup(&p.between[1])?;
    if a == b {
        return Err(invalid(
            "a path must join two different crossings: a loop back to the crossing it \
             left is not a path of the format (a map edge joins two vertices); draw the \
             loop as two paths through a crossing on it, e.g. where a side path leaves it",
            line,
            item,
        ));
    }
    let width_m = p.width_m.unwrap_or(DEFAULT_WIDTH_M);
    if !(WIDTH_RANGE_M.0..=WIDTH_RANGE_M.1).contains(&width_m) {
        return Err(invalid(
            format!(
                "width_m {width_m} is outside {}..{} m",
                WIDTH_RANGE_M.0, WIDTH_RANGE_M.1
            ),
            line,
            item,
        ));
    }
    let mut points = Vec::with_capacity(p.via.len() + 2);
    points.push(crossings[a].at);
    for v in &p.via {
        if !(v[0].is_finite() && v[1].is_finite()) {
            return Err(invalid("via points must be finite", line, item));
        }
        points.push(Vector2::new(v[0], v[1]));
    }
    points.push(crossings[b].at);
    if let Some(k) = points.windows(2).position(|w| (w[1] - w[0]).norm() < 0.1) {
        return Err(invalid(
            format!(
                "points {} and {} of the polyline coincide; remove the repeated via point",
                k + 1,
                k + 2
            ),
            line,
            item,
        ));
    }
    let length_m = polyline_length(&points);
    if length_m < MIN_PATH_LENGTH_M {
        return Err(invalid(
            format!(
                "path is {length_m:.2} m long, shorter than {MIN_PATH_LENGTH_M} m; \
                 move its crossings apart or merge them"
            ),
            line,
            item,
        ));
    }
    Ok(PathSeg {
        a,
        b,
        width_m,
        points,
        length_m,
    })
}

/// Every crossing has a path.
pub(super) fn check_degrees(
    crossings: &[Crossing],
    paths: &[PathSeg],
    lines: &Lines<'_>,
) -> Result<(), WorldError> {
    let mut degree = vec![0usize; crossings.len()];
    for p in paths {
        degree[p.a] += 1;
        degree[p.b] += 1;
    }
    if let Some(c) = degree.iter().position(|&d| d == 0) {
        return Err(invalid(
            "no path leads to this crossing; add a [[path]] or remove it",
            lines.crossing(c),
            format!("crossing {:?}", crossings[c].id),
        ));
    }
    Ok(())
}

/// The `[base]` table, checked.
pub(super) fn base_of(
    raw: Option<RawBase>,
    index: &HashMap<String, usize>,
    lines: &Lines<'_>,
) -> Result<Base, WorldError> {
    let Some(rb) = raw else {
        return Err(invalid(
            "missing [base] table naming the marked crossing",
            None,
            "base",
        ));
    };
    let base_crossing = index.get(&rb.crossing).copied().ok_or_else(|| {
        invalid(
            format!("base crossing {:?} does not exist", rb.crossing),
            lines.table("base"),
            "base",
        )
    })?;
    let color_rgb = match &rb.color {
        None => DEFAULT_BASE_COLOR,
        Some(s) => parse_color(s).ok_or_else(|| {
            invalid(
                format!("color {s:?} is not of the form \"#rrggbb\""),
                lines.table("base"),
                "base",
            )
        })?,
    };
    let radius_m = rb.radius_m.unwrap_or(DEFAULT_BASE_RADIUS_M);
    if !(BASE_RADIUS_RANGE_M.0..=BASE_RADIUS_RANGE_M.1).contains(&radius_m) {
        return Err(invalid(
            format!(
                "radius_m {radius_m} is outside {}..{} m",
                BASE_RADIUS_RANGE_M.0, BASE_RADIUS_RANGE_M.1
            ),
            lines.table("base"),
            "base",
        ));
    }
    Ok(Base {
        crossing: base_crossing,
        color_rgb,
        radius_m,
    })
}

/// The `[start]` table, checked against the paths.
pub(super) fn start_of(
    raw: Option<RawStart>,
    index: &HashMap<String, usize>,
    paths: &[PathSeg],
    lines: &Lines<'_>,
) -> Result<Start, WorldError> {
    let Some(rs) = raw else {
        return Err(invalid(
            "missing [start] table (from, toward, fraction)",
            None,
            "start",
        ));
    };
    let sline = lines.table("start");
    let find = |id: &String, key: &str| {
        index.get(id).copied().ok_or_else(|| {
            invalid(
                format!("start {key} crossing {id:?} does not exist"),
                sline,
                "start",
            )
        })
    };
    let from = find(&rs.from, "from")?;
    let toward = find(&rs.toward, "toward")?;
    let start_path = paths
        .iter()
        .position(|p| (p.a == from && p.b == toward) || (p.a == toward && p.b == from))
        .ok_or_else(|| {
            invalid(
                format!("no path joins {:?} and {:?}", rs.from, rs.toward),
                sline,
                "start",
            )
        })?;
    let fraction = rs.fraction.unwrap_or(0.5);
    if !(fraction > 0.0 && fraction < 1.0) {
        return Err(invalid(
            format!("fraction {fraction} must lie strictly between 0 and 1"),
            sline,
            "start",
        ));
    }
    Ok(Start {
        path: start_path,
        from,
        toward,
        fraction,
    })
}
