//! The Markdown of `vtm-experiment`'s results: the table laid out like the
//! paper's Table 1 and `results.md` around it.

use std::fmt::Write as _;

use super::{is_own_look, look_key, summarise, PaperRow, Results, Row, RunResult, PAPER_TABLE_1};
use crate::bounds::bounds_markdown;
use crate::calibration::calibration_markdown;
use crate::graphsim::VisionErrors;

fn paper_row(group: &str) -> Option<&'static PaperRow> {
    PAPER_TABLE_1.iter().find(|p| p.world == group)
}

/// The table in Markdown, laid out like the paper's Table 1 (map size,
/// crossings traversed, failures, exploration time), one row per world
/// group and strategy (and camera look, in a column of its own when the
/// rows have more than one), with the paper's published row beside the
/// shipped worlds it names.
pub fn table_markdown(rows: &[Row]) -> String {
    let looks = rows.iter().any(|r| r.appearance != rows[0].appearance);
    let (look_head, look_rule) = if looks { (" look |", "---|") } else { ("", "") };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| map (crossings) | paths m | strategy |{look_head} runs | crossings traversed | per path | failures (wrong maps) | wrong and asserted | exploration time (s) | paper: traversed, failures, time (s) |\n\
         |---|---|---|{look_rule}---|---|---|---|---|---|---|",
    );
    for r in rows {
        let look = if looks {
            format!(" {} |", r.appearance)
        } else {
            String::new()
        };
        let paper = paper_row(&r.group).map_or("".to_string(), |p| {
            format!("{}, {}, {}", p.traversed, p.failures, p.time_s)
        });
        let worlds = if r.worlds > 1 {
            format!(" ({} worlds)", r.worlds)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "| {} ({}){worlds} | {:.1} | {} |{look} {} | {:.1} | {:.2} | {} ({}) | {} | {:.0} | {paper} |",
            r.group,
            r.crossings,
            r.paths,
            r.strategy,
            r.runs,
            r.traversed,
            r.traversed_per_path,
            r.failures,
            r.wrong,
            r.asserted,
            r.time_s
        );
    }
    s
}

/// `results.md`: provenance, the table, the failed runs and the plots.
pub fn results_markdown(res: &Results) -> String {
    let p = &res.provenance;
    let rows = summarise(&res.runs);
    let mut s = String::new();
    let _ = writeln!(s, "# Exploration with real vision: results\n");
    if let Some(set) = &res.set {
        let _ = writeln!(
            s,
            "Run set `{}` ({} set, fixed at `{}`, registered in `docs/evaluation/sets.toml`), code at commit `{}`.\n",
            set.name,
            set.kind.name(),
            set.fixed_at,
            set.code_commit
        );
    } else {
        let _ = writeln!(
            s,
            "No registered run set: tuning figures (`docs/evaluation.md`).\n"
        );
    }
    let _ = writeln!(
        s,
        "Commit `{}`, started {}, {} runs on {} threads in {:.0} s wall time.\n\n```sh\n{}\n```\n",
        p.commit,
        p.started,
        res.runs.len(),
        p.jobs,
        p.wall_time_s,
        p.command
    );
    s.push_str(&table_markdown(&rows));
    let e: Vec<&VisionErrors> = {
        let mut v: Vec<&VisionErrors> = res.runs.iter().map(|r| &r.errors).collect();
        v.dedup();
        v
    };
    if let [e] = e[..] {
        if *e != VisionErrors::NONE {
            let _ = writeln!(
                s,
                "\nInjected on top of real vision: azimuth noise {} deg, {}% missed crossings, {}% spurious crossings per path, {}% wrong exit counts.",
                e.azimuth_sigma_deg,
                e.miss_p * 100.0,
                e.spurious_p * 100.0,
                e.wrong_count_p * 100.0
            );
        }
    }
    s.push_str(&looks_line(&res.runs));
    s.push_str(
        "\nCrossings traversed: crossing reports answered, mean over the runs; per path: as a multiple of m. \
         A failure is a run that ended without a complete map, or with a map the scorer finds wrong for the world \
         (in brackets); wrong and asserted: complete, wrong, and no vertex marked with a doubt (the explorer \
         did not say so). Exploration time is simulated seconds. The paper's row: Košnar et al., Table 1 \
         (10 runs per map, MobileSim, its published method).\n",
    );
    let calibration = res
        .calibration
        .clone()
        .unwrap_or_else(|| crate::calibration::calibrate(&res.runs));
    s.push_str(&calibration_markdown(&calibration));
    s.push_str(&bounds_markdown(&res.runs));
    let failed: Vec<&RunResult> = res.runs.iter().filter(|r| r.failed()).collect();
    if !failed.is_empty() {
        s.push_str("\n## Failed runs\n\n");
        for r in failed {
            let _ = writeln!(
                s,
                "- {} {} seed {}{}: {}{}, {} traversals, {:.0} s; {} (map `{}`)",
                r.world,
                r.strategy,
                r.seed,
                if is_own_look(&r.appearance) {
                    String::new()
                } else {
                    format!(" under look {}", r.appearance)
                },
                if r.complete { "complete" } else { "incomplete" },
                if r.doubted_vertices > 0 {
                    format!(", {} vertices doubted", r.doubted_vertices)
                } else {
                    String::new()
                },
                r.crossings_traversed,
                r.exploration_time_s,
                r.reasons.join("; "),
                r.map_file
            );
        }
    }
    s.push_str(
        "\n## Plots\n\n![traversals per path](traversals.svg)\n![failures](failures.svg)\n![exploration time](time.svg)\n",
    );
    s
}

/// The camera looks the runs were rendered under, as a sentence of
/// `results.md` (empty when every run had the world's own look).
fn looks_line(runs: &[RunResult]) -> String {
    let mut looks: Vec<&str> = runs.iter().map(|r| r.appearance.as_str()).collect();
    looks.sort_by_key(|l| look_key(l));
    looks.dedup();
    if looks.iter().all(|l| is_own_look(l)) {
        return String::new();
    }
    format!(
        "\nCamera looks (`--appearance`; `none` is the world's own): {}.\n",
        looks.join(", ")
    )
}
