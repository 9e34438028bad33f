//! `vtm-soak`: the process shell of `launch/vtm soak`.
//!
//! - `sample`: every `--every` seconds, one line of `samples.jsonl`: each service process
//!   of the namespace (`VTM_NS` in its environment; the launcher, the services and the
//!   recorder) with its RSS, threads and open descriptors from `/proc`, the `/dev/shm` files
//!   they map and the `iox2_*` entries of `/dev/shm`. It stops on SIGTERM/SIGINT.
//! - `report`: the Markdown report and the SVG plot from the samples and the verdicts.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use vtm_launch::soak::{self, procfs, ProcSample, Sample};

/// The processes a soak samples, by command name.
const SERVICES: [&str; 7] = [
    "vtm-launch",
    "vtm-sim",
    "vtm-camera",
    "vtm-base",
    "vtm-vision",
    "vtm-explorer",
    "vtm-record",
];

#[derive(Parser, Debug)]
#[command(name = "vtm-soak", about = "Sampler and report of launch/vtm soak")]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Samples the namespace's processes until stopped.
    Sample {
        #[arg(long)]
        namespace: String,
        /// Seconds of real time between samples.
        #[arg(long)]
        every: f64,
        /// The launches' time scale (simulated seconds per real second).
        #[arg(long)]
        time_scale: f64,
        /// The verdicts file the explorations append to (its lines count the explorations).
        #[arg(long)]
        verdicts: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Writes the report and the plot.
    Report {
        #[arg(long)]
        samples: PathBuf,
        #[arg(long)]
        verdicts: PathBuf,
        /// A Markdown file whose text heads the report (command, commit, setup).
        #[arg(long)]
        head: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        svg: PathBuf,
    },
}

fn main() -> Result<()> {
    match Args::parse().cmd {
        Cmd::Sample {
            namespace,
            every,
            time_scale,
            verdicts,
            out,
        } => sample_loop(&namespace, every, time_scale, &verdicts, &out),
        Cmd::Report {
            samples,
            verdicts,
            head,
            out,
            svg,
        } => report(&samples, &verdicts, &head, &out, &svg),
    }
}

fn sample_loop(ns: &str, every: f64, scale: f64, verdicts: &Path, out: &Path) -> Result<()> {
    anyhow::ensure!(
        every > 0.0 && scale > 0.0,
        "--every and --time-scale must be positive"
    );
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, std::sync::atomic::Ordering::SeqCst))
        .context("installing the SIGTERM/SIGINT handler")?;
    let mut file = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out)
        .with_context(|| format!("opening {}", out.display()))?;
    let t0 = Instant::now();
    let period = Duration::from_secs_f64(every);
    let mut next = t0;
    while !stop.load(std::sync::atomic::Ordering::SeqCst) {
        let exploration = fs::read_to_string(verdicts).map_or(0, |t| t.lines().count()) as u32 + 1;
        let s = take(ns, t0.elapsed().as_secs_f64() * scale / 3600.0, exploration);
        writeln!(file, "{}", serde_json::to_string(&s)?)
            .with_context(|| format!("writing {}", out.display()))?;
        next += period;
        // Sleep in short steps so a stop request is seen soon (this is a timer, not a sync).
        while Instant::now() < next && !stop.load(std::sync::atomic::Ordering::SeqCst) {
            let left = next.saturating_duration_since(Instant::now());
            std::thread::sleep(left.min(Duration::from_millis(100)));
        }
    }
    Ok(())
}

/// One sample of the processes whose environment has `VTM_NS=ns`.
fn take(ns: &str, sim_h: f64, exploration: u32) -> Sample {
    let mut services = BTreeMap::new();
    let mut shm = BTreeSet::new();
    for pid in pids() {
        let dir = PathBuf::from(format!("/proc/{pid}"));
        let Ok(comm) = fs::read_to_string(dir.join("comm")) else {
            continue;
        };
        let comm = comm.trim();
        if !SERVICES.contains(&comm) {
            continue;
        }
        if !fs::read(dir.join("environ")).is_ok_and(|e| procfs::environ_has(&e, "VTM_NS", ns)) {
            continue;
        }
        // A process that ends between the reads is skipped.
        let Some(p) = proc_sample(&dir) else { continue };
        if let Ok(maps) = fs::read_to_string(dir.join("maps")) {
            shm.extend(procfs::shm_files(&maps));
        }
        services.insert(comm.to_string(), p);
    }
    let shm_entries = fs::read_dir("/dev/shm").map_or(0, |d| {
        d.filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("iox2_"))
            .count()
    });
    Sample {
        sim_h,
        exploration,
        services,
        shm_mapped: shm.len(),
        shm_entries,
    }
}

fn pids() -> Vec<u32> {
    fs::read_dir("/proc").map_or_else(
        |_| Vec::new(),
        |d| {
            d.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
                .collect()
        },
    )
}

fn proc_sample(dir: &Path) -> Option<ProcSample> {
    let status_path = dir.join("status");
    let status = fs::read_to_string(&status_path).ok()?;
    let (rss_kb, threads) =
        procfs::parse_status(&status, &status_path.display().to_string()).ok()?;
    let fds = fs::read_dir(dir.join("fd")).ok()?.count() as u64;
    Some(ProcSample {
        rss_kb,
        threads,
        fds,
    })
}

fn report(samples: &Path, verdicts: &Path, head: &Path, out: &Path, svg: &Path) -> Result<()> {
    let read = |p: &Path| fs::read_to_string(p).with_context(|| format!("reading {}", p.display()));
    let s = soak::parse_samples(&read(samples)?, &samples.display().to_string())?;
    let v = soak::parse_verdicts(
        &read(verdicts).unwrap_or_default(),
        &verdicts.display().to_string(),
    )?;
    let svg_name = svg
        .file_name()
        .map_or("soak.svg".into(), |n| n.to_string_lossy().into_owned());
    fs::write(svg, soak::plot(&s)).with_context(|| format!("writing {}", svg.display()))?;
    let md = soak::report(&read(head)?, &s, &v, &svg_name);
    fs::write(out, md).with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "vtm-soak: report {} and plot {}",
        out.display(),
        svg.display()
    );
    Ok(())
}
