//! `vtm-worldgen`: writes generated `vtm-world/1` worlds.
//!
//! ```sh
//! vtm-worldgen --kind grid --crossings 12 --seed 3                # to stdout
//! vtm-worldgen --kind grid --crossings 12 --seed 3 --out w.toml
//! vtm-worldgen --kind all --crossings 10,20,40 --seed 1-3 --out-dir worlds-gen
//! ```

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Parser;
use vtm_worldgen::{generate, Kind};

/// Generate garden worlds (vtm-world/1) that the repository does not contain.
#[derive(Debug, Parser)]
#[command(name = "vtm-worldgen", version, about)]
struct Args {
    /// grid, lattice, ring, garden, tree, random; a comma list, or `all`.
    #[arg(long)]
    kind: String,
    /// Number of crossings (6-100); a comma list.
    #[arg(long, value_delimiter = ',')]
    crossings: Vec<usize>,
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
    let kinds: Vec<Kind> = if args.kind == "all" {
        Kind::ALL.to_vec()
    } else {
        args.kind
            .split(',')
            .map(|k| k.trim().parse())
            .collect::<Result<_, _>>()?
    };
    if args.crossings.is_empty() {
        bail!("--crossings N is needed (6-100)");
    }
    let seeds = seeds(&args.seed).context("--seed")?;
    let many = kinds.len() * args.crossings.len() * seeds.len() > 1;
    if many && args.out_dir.is_none() {
        bail!("several worlds asked for: give --out-dir DIR");
    }
    for &kind in &kinds {
        for &n in &args.crossings {
            for &seed in &seeds {
                let g = generate(kind, n, seed)?;
                match (&args.out_dir, &args.out) {
                    (Some(dir), _) => {
                        std::fs::create_dir_all(dir)
                            .with_context(|| format!("creating {}", dir.display()))?;
                        let p = dir.join(format!("{}.toml", g.world.name));
                        std::fs::write(&p, &g.toml)
                            .with_context(|| format!("writing {}", p.display()))?;
                        eprintln!(
                            "{}: {} crossings, {} paths",
                            p.display(),
                            g.world.crossings.len(),
                            g.world.paths.len()
                        );
                    }
                    (None, Some(p)) => std::fs::write(p, &g.toml)
                        .with_context(|| format!("writing {}", p.display()))?,
                    (None, None) => print!("{}", g.toml),
                }
            }
        }
    }
    Ok(())
}
