//! `vtm-worldgen`: writes generated `vtm-world/1` worlds.
//!
//! ```sh
//! vtm-worldgen --kind grid --crossings 12 --seed 3                # to stdout
//! vtm-worldgen --kind grid --crossings 12 --seed 3 --out w.toml
//! vtm-worldgen --kind all --crossings 10,20,40 --seed 1-3 --out-dir worlds-gen
//! vtm-worldgen --kind every --variety garden --crossings 10-80 --seed 1-2 --out-dir g
//! ```
//!
//! With `--out-dir` it prints, per world, what it has ([`Summary`]: parallel
//! pairs, two-path crossings by the map contract's class, widths), and at the
//! end the share of worlds with parallel paths and with near-straight
//! two-path crossings (the quotas of an evaluation set).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Parser;
use vtm_worldgen::{generate_with, Kind, Summary, Variety};

/// Generate garden worlds (vtm-world/1) that the repository does not contain.
#[derive(Debug, Parser)]
#[command(name = "vtm-worldgen", version, about)]
struct Args {
    /// grid, lattice, ring, garden, tree, random, corridor, web, campus; a
    /// comma list, `all` (the first six) or `every` (all nine).
    #[arg(long)]
    kind: String,
    /// Number of crossings (6-100); a comma list, or a range `A-B`.
    #[arg(long)]
    crossings: String,
    /// plain (the kind's network alone) or garden (parallel paths,
    /// near-straight two-path crossings, bends, widths 0.8-4 m).
    #[arg(long, default_value = "plain")]
    variety: String,
    /// Seed; a comma list, or a range `A-B`.
    #[arg(long, default_value = "1")]
    seed: String,
    /// Write the one world to this file (default: standard output).
    #[arg(long, conflicts_with = "out_dir")]
    out: Option<PathBuf>,
    /// Write every world to DIR/gen-<kind>-<n>-s<seed>.toml.
    #[arg(long)]
    out_dir: Option<PathBuf>,
}

/// A comma list of numbers and ranges `A-B`.
fn seeds(s: &str) -> Result<Vec<u64>> {
    let mut v = Vec::new();
    for part in s.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (u64, u64) = (a.trim().parse()?, b.trim().parse()?);
                if b < a || b - a > 10_000 {
                    bail!("seed range {part} is empty or too long");
                }
                v.extend(a..=b);
            }
            None => v.push(
                part.trim()
                    .parse()
                    .with_context(|| format!("seed {part:?}"))?,
            ),
        }
    }
    Ok(v)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let kinds = Kind::parse_list(&args.kind)?;
    let variety: Variety = args.variety.parse()?;
    let sizes: Vec<usize> = seeds(&args.crossings)
        .context("--crossings")?
        .into_iter()
        .map(|n| n as usize)
        .collect();
    let seeds = seeds(&args.seed).context("--seed")?;
    let many = kinds.len() * sizes.len() * seeds.len() > 1;
    if many && args.out_dir.is_none() {
        bail!("several worlds asked for: give --out-dir DIR");
    }
    if sizes.is_empty() {
        bail!("--crossings N is needed (6-100)");
    }
    let mut tally = Tally::default();
    for &kind in &kinds {
        for &n in &sizes {
            for &seed in &seeds {
                let g = generate_with(kind, n, seed, variety)?;
                let summary = Summary::of(&g.world);
                match (&args.out_dir, &args.out) {
                    (Some(dir), _) => {
                        std::fs::create_dir_all(dir)
                            .with_context(|| format!("creating {}", dir.display()))?;
                        let p = dir.join(format!("{}.toml", g.world.name));
                        std::fs::write(&p, &g.toml)
                            .with_context(|| format!("writing {}", p.display()))?;
                        eprintln!(
                            "{}: {} crossings, {} paths; {summary}",
                            p.display(),
                            g.world.crossings.len(),
                            g.world.paths.len()
                        );
                        tally.add(&summary);
                    }
                    (None, Some(p)) => std::fs::write(p, &g.toml)
                        .with_context(|| format!("writing {}", p.display()))?,
                    (None, None) => print!("{}", g.toml),
                }
            }
        }
    }
    if many {
        eprintln!("{tally}");
    }
    Ok(())
}

/// A set against the quotas.
#[derive(Default)]
struct Tally {
    worlds: usize,
    parallel: usize,
    near_straight: usize,
    widths: Option<(f64, f64)>,
}

impl Tally {
    fn add(&mut self, s: &Summary) {
        self.worlds += 1;
        self.parallel += usize::from(s.has_parallel());
        self.near_straight += usize::from(s.has_near_straight());
        let (lo, hi) = self.widths.unwrap_or(s.width_range_m);
        self.widths = Some((lo.min(s.width_range_m.0), hi.max(s.width_range_m.1)));
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pc = |k: usize| 100.0 * k as f64 / self.worlds.max(1) as f64;
        let (lo, hi) = self.widths.unwrap_or((0.0, 0.0));
        write!(
            f,
            "{} worlds: {} with parallel paths ({:.0}%), {} with near-straight two-path \
             crossings ({:.0}%; turning less than the contract's vertex threshold), \
             widths {lo:.1}-{hi:.1} m",
            self.worlds,
            self.parallel,
            pc(self.parallel),
            self.near_straight,
            pc(self.near_straight)
        )
    }
}
