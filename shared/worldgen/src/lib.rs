//! `vtm-worldgen`: seeded generator of `vtm-world/1` garden worlds, for tuning
//! and judging on worlds the repository does not contain.
//!
//! Main entry: [`generate`] (`kind`, number of crossings, seed) → [`Generated`]
//! (the TOML text and the loaded [`World`]). Every world it returns has been
//! loaded by [`World::from_toml_str`], so every rule of the loader holds
//! (path lengths, exit separation, no crossing paths, clearance, connectivity).
//! A candidate that breaks a rule is drawn again with less path curvature,
//! then with a new sub-seed, a bounded number of times.
//!
//! Kinds ([`Kind`]), from 6 to 100 crossings:
//! - `grid`: a jittered square lattice of look-alike four-way crossings;
//! - `lattice`: a triangular lattice with some paths removed: look-alike
//!   crossings of three to six exits, many short loops;
//! - `ring`: a ring of crossings with dead-end spokes, reached from the base
//!   along a corridor: loops far from the base;
//! - `garden`: scattered beds, paths of a relative-neighbourhood graph, curved,
//!   some nearly parallel;
//! - `tree`: a spanning tree of scattered crossings: long corridors where
//!   drift grows, no loop to close;
//! - `random`: scattered crossings with a random mix of neighbourhood paths,
//!   curved.
//!
//! Pure: no I/O, the randomness is a `ChaCha8Rng` from the seed. The binary
//! `vtm-worldgen` writes the file.

use std::fmt::Write as _;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};

mod shapes;
use rand_chacha::ChaCha8Rng;
use shapes::{grid, lattice, ring, scattered, tree};
use vtm_world::World;

/// Fewest and most crossings a generated world has.
pub const CROSSINGS_RANGE: (usize, usize) = (6, 100);

/// The shape of a generated network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Grid,
    Lattice,
    Ring,
    Garden,
    Tree,
    Random,
}

impl Kind {
    pub const ALL: [Kind; 6] = [
        Kind::Grid,
        Kind::Lattice,
        Kind::Ring,
        Kind::Garden,
        Kind::Tree,
        Kind::Random,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Grid => "grid",
            Kind::Lattice => "lattice",
            Kind::Ring => "ring",
            Kind::Garden => "garden",
            Kind::Tree => "tree",
            Kind::Random => "random",
        }
    }
}

impl std::str::FromStr for Kind {
    type Err = GenError;
    fn from_str(s: &str) -> Result<Kind, GenError> {
        Kind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                GenError(format!(
                    "unknown kind {s:?}; one of grid, lattice, ring, garden, tree, random"
                ))
            })
    }
}

/// Why no world could be generated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GenError(pub String);

impl std::fmt::Display for GenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GenError {}

/// A generated world: its file text and the world loaded from it.
#[derive(Debug, Clone)]
pub struct Generated {
    pub toml: String,
    pub world: World,
    /// Candidates drawn before this one held every rule.
    pub attempts: u32,
}

/// Spacing of neighbouring crossings, metres (the shipped worlds use 12-18).
pub(crate) const SPACING_M: f64 = 15.0;
/// Candidates tried before giving up.
const MAX_ATTEMPTS: u32 = 40;

/// The network before it is written: crossing positions, paths (with via
/// points), the base and the start.
#[derive(Debug, Clone)]
pub(crate) struct Net {
    at: Vec<Vector2<f64>>,
    /// (a, b, width, via points).
    paths: Vec<(usize, usize, f64, Vec<Vector2<f64>>)>,
    base: usize,
    /// Start on the path from `base` toward this neighbour.
    start_toward: usize,
}

/// Generates a world of `kind` with exactly `crossings` crossings.
pub fn generate(kind: Kind, crossings: usize, seed: u64) -> Result<Generated, GenError> {
    let (lo, hi) = CROSSINGS_RANGE;
    if !(lo..=hi).contains(&crossings) {
        return Err(GenError(format!(
            "--crossings {crossings} is outside {lo}..{hi}"
        )));
    }
    let mut last = String::new();
    for attempt in 0..MAX_ATTEMPTS {
        // Each attempt has its own stream; curvature drops on repeated failure.
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (u64::from(attempt) << 48) ^ 0x5747_454e);
        let curve = match attempt % 4 {
            0 => 1.0,
            1 => 0.7,
            2 => 0.5,
            _ => 0.35,
        };
        let net = match kind {
            Kind::Grid => grid(crossings, &mut rng),
            Kind::Lattice => lattice(crossings, &mut rng),
            Kind::Ring => ring(crossings, &mut rng),
            Kind::Garden => scattered(crossings, &mut rng, 1.0, curve, 0.0),
            Kind::Tree => tree(crossings, &mut rng),
            Kind::Random => {
                let keep = rng.gen_range(0.3..0.9);
                scattered(crossings, &mut rng, keep, curve, 0.35)
            }
        };
        let Some(mut net) = net else {
            last = "the drawn network was not connected".into();
            continue;
        };
        if attempt % 4 == 3 && kind == Kind::Ring {
            for p in &mut net.paths {
                p.3.clear();
            }
        }
        let name = format!("gen-{}-{crossings}-s{seed}", kind.name());
        let text = to_toml(&net, &name, kind, crossings, seed);
        match World::from_toml_str(&text) {
            Ok(world) => match straight_corner(&world) {
                None => {
                    return Ok(Generated {
                        toml: text,
                        world,
                        attempts: attempt + 1,
                    })
                }
                Some(c) => {
                    last = format!(
                        "crossing {:?} joins two paths almost straight on; vision cannot see it",
                        world.crossings[c].id
                    )
                }
            },
            Err(e) => last = e.to_string(),
        }
    }
    Err(GenError(format!(
        "no valid {} world of {crossings} crossings for seed {seed} in {MAX_ATTEMPTS} attempts; \
         last rule broken: {last}; try another seed",
        kind.name()
    )))
}

/// The widest angle between the two exits of a two-path crossing that still
/// reads as a corner. The shipped worlds' corners are 80-95 degrees; a
/// crossing where a path runs on nearly straight is invisible to vision.
pub const MAX_CORNER_DEG: f64 = 115.0;

/// A crossing of two paths whose exits are more than [`MAX_CORNER_DEG`] apart
/// both ways round (the path runs on nearly straight), if there is one.
pub fn straight_corner(world: &World) -> Option<usize> {
    (0..world.crossings.len()).find(|&c| {
        let ex = world.exits(c);
        ex.len() == 2 && {
            let gap = (ex[1].azimuth_deg - ex[0].azimuth_deg).rem_euclid(360.0);
            gap.min(360.0 - gap) > MAX_CORNER_DEG
        }
    })
}

/// Crossing ids: A..Z, then A1..Z1, A2.. (short, as in the shipped worlds).
fn id(i: usize) -> String {
    let letter = (b'A' + (i % 26) as u8) as char;
    match i / 26 {
        0 => letter.to_string(),
        k => format!("{letter}{k}"),
    }
}

fn to_toml(net: &Net, name: &str, kind: Kind, n: usize, seed: u64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Generated: vtm-worldgen --kind {} --crossings {n} --seed {seed}\n",
        kind.name()
    );
    let _ = writeln!(s, "format = \"vtm-world/1\"\nname = \"{name}\"");
    let _ = writeln!(
        s,
        "description = \"Generated {} world: {n} crossings, {} paths.\"\n",
        kind.name(),
        net.paths.len()
    );
    for (i, p) in net.at.iter().enumerate() {
        let _ = writeln!(
            s,
            "[[crossing]]\nid = \"{}\"\nat = [{:.2}, {:.2}]\n",
            id(i),
            p.x,
            p.y
        );
    }
    for (a, b, w, via) in &net.paths {
        let _ = write!(
            s,
            "[[path]]\nbetween = [\"{}\", \"{}\"]\nwidth_m = {w:.1}\n",
            id(*a),
            id(*b)
        );
        if !via.is_empty() {
            let v: Vec<_> = via
                .iter()
                .map(|v| format!("[{:.2}, {:.2}]", v.x, v.y))
                .collect();
            let _ = writeln!(s, "via = [{}]", v.join(", "));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "[base]\ncrossing = \"{}\"\ncolor = \"#d22828\"\nradius_m = 0.5\n",
        id(net.base)
    );
    let _ = writeln!(
        s,
        "[start]\nfrom = \"{}\"\ntoward = \"{}\"\nfraction = 0.4",
        id(net.base),
        id(net.start_toward)
    );
    s
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod tests_digest;
