//! The sweep's results as a Markdown page.

use crate::worlds::{Case, Sweep};
use crate::{Tally, WIDTHS_M};
use std::fmt::Write as _;
use vtm_vision::VisionConfig;

/// The cases of `sweep` at `turn` (and `width`, when given), summed.
fn cell(tallies: &[(Case, Tally)], sweep: Sweep, turn: f64, width: Option<f64>) -> Tally {
    let mut t = Tally::default();
    for (c, o) in tallies {
        if c.sweep == sweep && c.turn_deg == turn && width.is_none_or(|w| w == c.width_m) {
            t.add(o);
        }
    }
    t
}

/// The whole page: the command, one table per sweep, what each gives.
pub fn page(sweeps: &[Sweep], turns: &[f64], tallies: &[(Case, Tally)], command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Vision's reports where the path turns\n");
    let runs = tallies.len();
    let wall_s: f64 = tallies.iter().map(|t| t.1.wall_s).sum();
    let _ = writeln!(
        s,
        "Written by `cargo run --release -p vtm-lab --example bends -- {command}` at commit {} \
         (GeNav defaults, `passage.through_tol_deg` = {}): {runs} runs, {:.0} min of run time (summed over \
         threads). Each world is a dead end A, a point X where the path \
         turns, and a dead end B, legs of 12 m; the robot passes X from A's side and again from B's. \
         Each cell: passes of X that GeNav reported / all passes of X (a pass: the harness's visit of \
         X, within 6 m of it until beyond 6.5 m, coming within 3 m of its centre; reported: a crossing \
         report during the visit), straight and curved approach, every seed (the seed also picks the side of the turn). *False*: reports outside \
         every visit of X other than the dead ends' own. *Twice*: passes with two reports or more.\n",
        env!("VTM_BUILD_COMMIT"),
        VisionConfig::default().passage.through_tol_deg,
        wall_s / 60.0,
    );
    for &sweep in sweeps {
        if sweep != Sweep::Arc {
            s.push_str(&table(sweep, turns, tallies));
            continue;
        }
        let mut radii: Vec<f64> = tallies.iter().filter_map(|(c, _)| c.arc_radius_m).collect();
        radii.sort_by(f64::total_cmp);
        radii.dedup();
        for r in radii {
            let one: Vec<(Case, Tally)> = (tallies.iter())
                .filter(|(c, _)| c.arc_radius_m == Some(r))
                .cloned()
                .collect();
            s.push_str(&table(sweep, turns, &one));
        }
    }
    s
}

/// One sweep's table and the thresholds it gives.
fn table(sweep: Sweep, turns: &[f64], tallies: &[(Case, Tally)]) -> String {
    let mut s = String::new();
    let radius = tallies.iter().find_map(|(c, _)| c.arc_radius_m);
    let title = match sweep {
        Sweep::Crossing => "## X a crossing of two paths (the path turns there)\n".to_string(),
        Sweep::Kink => {
            "## X a via point of one path (the path kinks there, no crossing)\n".to_string()
        }
        Sweep::Arc => format!(
            "## X the middle of an arc of {} m radius (the path turns by the turn in all, no crossing)\n",
            radius.unwrap_or_default()
        ),
    };
    let _ = writeln!(s, "{title}");
    let _ = write!(s, "| turn (deg) |");
    for w in WIDTHS_M {
        let _ = write!(s, " {w} m |");
    }
    let last = if sweep == Sweep::Arc {
        "contract turn"
    } else {
        "exits right"
    };
    let _ = writeln!(
        s,
        " all | twice | false | mean dist (m) | {last} | lost runs |"
    );
    let _ = writeln!(s, "|---:|{}", "---:|".repeat(WIDTHS_M.len() + 6));
    for &turn in turns {
        let _ = write!(s, "| {turn:.0} |");
        for w in WIDTHS_M {
            let c = cell(tallies, sweep, turn, Some(w));
            let _ = write!(s, " {}/{} |", c.reported, c.passes);
        }
        let all = cell(tallies, sweep, turn, None);
        let mean = if all.dist_m.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.2}",
                all.dist_m.iter().sum::<f64>() / all.dist_m.len() as f64
            )
        };
        let exits = match sweep {
            Sweep::Crossing => format!("{}/{}", all.exits_ok, all.dist_m.len()),
            Sweep::Kink => "-".to_string(),
            Sweep::Arc => arc_contract_turn(tallies, turn),
        };
        let _ = writeln!(
            s,
            " {:.0}% | {} | {} | {mean} | {exits} | {} |",
            100.0 * all.share(),
            all.twice,
            all.false_reports,
            all.lost
        );
    }
    s.push_str(&thresholds(sweep, turns, tallies));
    s
}

/// What the table gives: the smallest turn from which every width is
/// reported at least 99% of the time (at every larger turn too), and the
/// largest turn up to which every width (every width up to the contract's
/// `BEND_MAX_WIDTH_M`) is reported at most 1%.
fn thresholds(sweep: Sweep, turns: &[f64], tallies: &[(Case, Tally)]) -> String {
    let narrow = vtm_geom::contract::BEND_MAX_WIDTH_M;
    let share = |t: f64, w: f64| cell(tallies, sweep, t, Some(w)).share();
    let lo = |t: f64| WIDTHS_M.iter().map(|&w| share(t, w)).fold(1.0, f64::min);
    let hi = |t: f64, up_to: f64| {
        (WIDTHS_M.iter().filter(|&&w| w <= up_to))
            .map(|&w| share(t, w))
            .fold(0.0, f64::max)
    };
    let x = turns
        .iter()
        .copied()
        .find(|&t| turns.iter().filter(|&&u| u >= t).all(|&u| lo(u) >= 0.99));
    let g = |up_to: f64| {
        turns
            .iter()
            .copied()
            .take_while(|&t| hi(t, up_to) <= 0.01)
            .last()
    };
    let show = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.0} deg"));
    let c = vtm_geom::contract::VERTEX_MIN_TURN_DEG;
    let b = vtm_geom::contract::BEND_MAX_TURN_DEG;
    let k = vtm_geom::contract::VIA_MAX_TURN_DEG;
    let r = vtm_geom::contract::VIA_REFUSE_TURN_DEG;
    match sweep {
        Sweep::Crossing => format!(
            "\nEvery width reported at least 99% of the time from a turn of {} on; every width at \
             most 1% up to a turn of {}, every width up to {narrow} m up to {}. The contract \
             (`vtm_geom::contract`) has `VERTEX_MIN_TURN_DEG` = {c}, `BEND_MAX_TURN_DEG` = {b} \
             and `BEND_MAX_WIDTH_M` = {narrow}.\n\n",
            show(x),
            show(g(f64::INFINITY)),
            show(g(narrow)),
        ),
        Sweep::Arc => format!(
            "\nEvery width's arc reported at most 1% of the time up to an arc of {} in all. \
             *Contract turn*: the turn the contract measures at the arc's sharpest via point \
             (`via_turn_deg`, between the points `VIA_PROBE_M` = {p} m back and ahead), which \
             it holds to `VIA_MAX_TURN_DEG` = {k} and refuses beyond `VIA_REFUSE_TURN_DEG` = \
             {r}; in brackets the same between the points {OTHER_PROBE_M} m back and ahead (a \
             kink's turn at any probe).\n\n",
            show(g(f64::INFINITY)),
            p = vtm_geom::contract::VIA_PROBE_M,
        ),
        Sweep::Kink => format!(
            "\nEvery width's kink reported at most 1% of the time up to a kink of {}. The contract \
             has `VIA_MAX_TURN_DEG` = {k} and `VIA_REFUSE_TURN_DEG` = {r}.\n\n",
            show(g(f64::INFINITY)),
        ),
    }
}

/// The turn the contract measures at the sharpest via point of the arcs of
/// `turn` in `tallies` (their radii), degrees.
/// With [`OTHER_PROBE_M`] in place of the contract's probe too: "A (B) deg".
fn arc_contract_turn(tallies: &[(Case, Tally)], turn: f64) -> String {
    let Some((c, _)) = (tallies.iter()).find(|(c, _)| c.sweep == Sweep::Arc && c.turn_deg == turn)
    else {
        return "-".to_string();
    };
    let pts = &crate::worlds::world_of(c).paths[0].points;
    let sharpest = |f: &dyn Fn(usize) -> f64| (1..pts.len() - 1).map(f).fold(0.0, f64::max);
    let contract = sharpest(&|v| vtm_world::world::via_turn_deg(pts, v));
    let other = sharpest(&|v| vtm_world::world::turn_at_probe_deg(pts, v, OTHER_PROBE_M));
    format!("{contract:.0} ({other:.0}) deg")
}

/// The probe of the arc tables' second turn (the contract's until
/// `VIA_PROBE_M`), m.
const OTHER_PROBE_M: f64 = 3.0;
