//! `vtm-latency`: the frame-to-wheel latency files `vtm-base --latency-out` writes, as a
//! per-hop table (`table`), or as the page `docs/latency.md` (`doc`: idle and loaded runs,
//! with the command and the commit that measured them).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use vtm_base::latency::{summarize, table, Summary, FORMAT};

#[derive(Parser, Debug)]
#[command(name = "vtm-latency", about = "Frame-to-wheel latency tables")]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Prints the per-hop table of the runs in FILES (their samples merged).
    Table { files: Vec<PathBuf> },
    /// Prints how many frames the runs in FILES sampled, together.
    Frames { files: Vec<PathBuf> },
    /// Writes the latency page: the idle runs and the runs with the other core loaded.
    Doc {
        #[arg(long, num_args = 1.., required = true)]
        idle: Vec<PathBuf>,
        #[arg(long, num_args = 1.., required = true)]
        hog: Vec<PathBuf>,
        /// The command that made the runs (quoted on the page).
        #[arg(long)]
        command: String,
        /// The commit measured.
        #[arg(long)]
        commit: String,
        /// What else the page should say about the runs (machine, world).
        #[arg(long, default_value = "")]
        note: String,
        #[arg(long, default_value = "docs/latency.md")]
        out: PathBuf,
    },
}

/// One latency file, checked to be one.
fn load(path: &Path) -> Result<Summary> {
    let text = std::fs::read(path).with_context(|| {
        format!(
            "reading the latency file {} (vtm-base --latency-out writes it)",
            path.display()
        )
    })?;
    let s: Summary = serde_json::from_slice(&text)
        .with_context(|| format!("{} is not a {FORMAT} latency file", path.display()))?;
    if s.format != FORMAT {
        bail!(
            "{}: format {:?}, this tool reads {FORMAT}",
            path.display(),
            s.format
        );
    }
    Ok(s)
}

/// The runs in `files`, their samples merged.
fn merged(files: &[PathBuf]) -> Result<Summary> {
    if files.is_empty() {
        bail!("no latency file given");
    }
    let mut samples = Vec::new();
    let mut dropped = 0;
    for f in files {
        let s = load(f)?;
        samples.extend(s.samples);
        dropped += s.dropped;
    }
    Ok(summarize(samples, dropped))
}

fn section(title: &str, s: &Summary) -> String {
    format!(
        "## {title}\n\n{} frames sampled, {} with ARCOS bytes written \
         (the others' command was unchanged: no bytes carry it).\n\n{}\n",
        s.frames,
        s.written,
        table(s)
    )
}

fn doc(idle: &Summary, hog: &Summary, command: &str, commit: &str, note: &str) -> String {
    let mut out = String::from("# Frame-to-wheel latency\n\n");
    out.push_str(&format!(
        "Written by `vtm-latency doc` from the runs of\n\n```\n{command}\n```\n\n\
         at commit `{commit}`. {note}\n\n\
         Hops (launch clock, shared by every process): the camera's capture stamp (the frame \
         exists: the simulated camera stamps it once rendered, just before publishing); vision takes \
         the frame; vision is done and publishes `vision/steering`; vtm-base receives it; the \
         VEL/RVEL bytes built from it are written to the robot's port. Percentiles are \
         nearest-rank over every frame of the runs.\n\n"
    ));
    out.push_str(&section("Idle machine", idle));
    out.push_str(&section("The other core loaded by a CPU hog", hog));
    out
}

fn main() -> Result<()> {
    match Args::parse().cmd {
        Cmd::Table { files } => {
            let s = merged(&files)?;
            print!(
                "{} frames, {} with ARCOS bytes written\n{}",
                s.frames,
                s.written,
                table(&s)
            );
        }
        Cmd::Frames { files } => println!("{}", merged(&files)?.frames),
        Cmd::Doc {
            idle,
            hog,
            command,
            commit,
            note,
            out,
        } => {
            let text = doc(&merged(&idle)?, &merged(&hog)?, &command, &commit, &note);
            std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
            eprintln!("vtm-latency: wrote {}", out.display());
        }
    }
    Ok(())
}
