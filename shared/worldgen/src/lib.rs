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
//!   curved;
//! - `corridor`: a long corridor (a spine heading one way) with side loops,
//!   elbows and dead ends;
//! - `web`: a spider web, rings of rings: a hub, 5-7 spokes, concentric
//!   rings (an outer ring with twice the crossings where arcs grow long), the
//!   outermost partial;
//! - `campus`: random planar neighbourhood networks: 1-6 clusters of random
//!   points joined by a pruned Gabriel graph (its spanning tree kept).
//!
//! [`Kind::parse_list`] reads a comma list, `all` (the first six: a set named
//! before the last three were added keeps its worlds) or `every` (all nine).
//!
//! Varieties ([`Variety`], [`generate_with`]; [`generate`] is the plain one):
//! - `plain`: the kind's network alone: one path between a pair of crossings
//!   at most, no two-path crossing where the path runs on nearly straight
//!   ([`straight_corner`]), widths 1.2-2 m. The worlds of the first six
//!   kinds are pinned byte for byte (a test holds their digests);
//! - `garden` (module [`garden`]): what real gardens have, added to the
//!   kind's network: parallel paths (two, sometimes three, paths between one
//!   pair of crossings, one curving round a bed, some long and short),
//!   near-straight two-path crossings (turning 0-55 degrees: bends of one
//!   edge, the map contract's grey band and just above it), bends (via
//!   points) on ordinary paths, widths 0.8-4 m. The world's `description`
//!   says what it has ([`Summary::note`]); [`Summary::of`] reads it off any
//!   world, by the map contract's classes (`vtm_geom::contract`).
//!
//! Set specs of experiments (`vtm-experiment`): `gen:KINDS[@VARIETY]:SIZES:SEEDS`,
//! the kinds part read by [`parse_kinds_spec`], e.g. `gen:every@garden:10,40:7-8`.
//!
//! Pure: no I/O, the randomness is a `ChaCha8Rng` from the seed. The binary
//! `vtm-worldgen` writes the file.

use std::fmt::Write as _;

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};

mod fit;
pub mod garden;
mod kinds;
mod shapes;
mod summary;
use rand_chacha::ChaCha8Rng;
use shapes::{grid, lattice, ring, scattered, tree};
pub use summary::{Summary, NOTE_TURN_DEG};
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
    Corridor,
    Web,
    Campus,
}

impl Kind {
    /// The six first kinds: what `all` names (sets named before the new
    /// kinds keep their worlds).
    pub const ALL: [Kind; 6] = [
        Kind::Grid,
        Kind::Lattice,
        Kind::Ring,
        Kind::Garden,
        Kind::Tree,
        Kind::Random,
    ];

    /// Every kind: what `every` names.
    pub const EVERY: [Kind; 9] = [
        Kind::Grid,
        Kind::Lattice,
        Kind::Ring,
        Kind::Garden,
        Kind::Tree,
        Kind::Random,
        Kind::Corridor,
        Kind::Web,
        Kind::Campus,
    ];

    /// A comma list of kind names, or `all` (the six first kinds) or
    /// `every` (all nine).
    pub fn parse_list(s: &str) -> Result<Vec<Kind>, GenError> {
        match s {
            "all" => Ok(Kind::ALL.to_vec()),
            "every" => Ok(Kind::EVERY.to_vec()),
            _ => s.split(',').map(|k| k.trim().parse()).collect(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::Grid => "grid",
            Kind::Lattice => "lattice",
            Kind::Ring => "ring",
            Kind::Garden => "garden",
            Kind::Tree => "tree",
            Kind::Random => "random",
            Kind::Corridor => "corridor",
            Kind::Web => "web",
            Kind::Campus => "campus",
        }
    }
}

impl std::str::FromStr for Kind {
    type Err = GenError;
    fn from_str(s: &str) -> Result<Kind, GenError> {
        Kind::EVERY
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                GenError(format!(
                    "unknown kind {s:?}; one of grid, lattice, ring, garden, tree, random, \
                     corridor, web, campus (or all, every)"
                ))
            })
    }
}

/// What a world has beyond its kind's network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Variety {
    /// The kind's network alone: no two paths between one pair of crossings,
    /// no two-path crossing where a path runs on nearly straight
    /// ([`straight_corner`]), widths 1.2-2 m.
    #[default]
    Plain,
    /// What gardens have (module [`garden`]): parallel paths, near-straight
    /// two-path crossings, bends, widths 0.8-4 m.
    Garden,
}

impl Variety {
    pub fn name(self) -> &'static str {
        match self {
            Variety::Plain => "plain",
            Variety::Garden => "garden",
        }
    }

    /// How a set spec names it after its kinds: `""` or `"@garden"`.
    pub fn spec_suffix(self) -> &'static str {
        match self {
            Variety::Plain => "",
            Variety::Garden => "@garden",
        }
    }
}

impl std::str::FromStr for Variety {
    type Err = GenError;
    fn from_str(s: &str) -> Result<Variety, GenError> {
        match s {
            "plain" => Ok(Variety::Plain),
            "garden" => Ok(Variety::Garden),
            _ => Err(GenError(format!(
                "unknown variety {s:?}; plain (the default) or garden"
            ))),
        }
    }
}

/// The kinds part of a set spec `gen:KINDS[@VARIETY]:SIZES:SEEDS`: a kind
/// list ([`Kind::parse_list`]), optionally `@garden`.
pub fn parse_kinds_spec(s: &str) -> Result<(Vec<Kind>, Variety), GenError> {
    match s.split_once('@') {
        Some((kinds, variety)) => Ok((Kind::parse_list(kinds)?, variety.parse()?)),
        None => Ok((Kind::parse_list(s)?, Variety::Plain)),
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

/// Generates a world of `kind` with exactly `crossings` crossings, plain
/// ([`generate_with`] of [`Variety::Plain`]).
pub fn generate(kind: Kind, crossings: usize, seed: u64) -> Result<Generated, GenError> {
    generate_with(kind, crossings, seed, Variety::Plain)
}

/// Generates a world of `kind` and `variety` with exactly `crossings` crossings.
pub fn generate_with(
    kind: Kind,
    crossings: usize,
    seed: u64,
    variety: Variety,
) -> Result<Generated, GenError> {
    let (lo, hi) = CROSSINGS_RANGE;
    if !(lo..=hi).contains(&crossings) {
        return Err(GenError(format!(
            "--crossings {crossings} is outside {lo}..{hi}"
        )));
    }
    let mut last = String::new();
    for attempt in 0..MAX_ATTEMPTS {
        // Each attempt has its own stream; curvature drops on repeated failure.
        // (A garden stream also depends on the kind and size, so the worlds
        // of one seed are not alike in what they have.)
        let stream = match variety {
            Variety::Plain => 0x5747_454e,
            Variety::Garden => {
                0x4741_5244_454e ^ ((kind as u64 + 1) << 56) ^ ((crossings as u64) << 32)
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (u64::from(attempt) << 48) ^ stream);
        let curve = match attempt % 4 {
            0 => 1.0,
            1 => 0.7,
            2 => 0.5,
            _ => 0.35,
        };
        let splits = match variety {
            Variety::Plain => 0,
            Variety::Garden => garden::splits(crossings, &mut rng),
        };
        let Some(mut net) = draw(kind, crossings - splits, curve, &mut rng) else {
            last = "the drawn network was not connected".into();
            continue;
        };
        if attempt % 4 == 3 && kind == Kind::Ring {
            for p in &mut net.paths {
                p.3.clear();
            }
        }
        if variety == Variety::Garden && !garden::decorate(&mut net, splits, &mut rng) {
            last = format!("{splits} near-straight crossings did not fit");
            continue;
        }
        match written(&net, kind, crossings, seed, variety) {
            Ok(g) => {
                return Ok(Generated {
                    attempts: attempt + 1,
                    ..g
                })
            }
            Err(e) => last = e,
        }
    }
    Err(GenError(format!(
        "no valid {} world of {crossings} crossings for seed {seed} in {MAX_ATTEMPTS} attempts; \
         last rule broken: {last}; try another seed",
        kind.name()
    )))
}

/// The network of `kind` with `n` crossings.
fn draw(kind: Kind, n: usize, curve: f64, rng: &mut ChaCha8Rng) -> Option<Net> {
    match kind {
        Kind::Grid => grid(n, rng),
        Kind::Lattice => lattice(n, rng),
        Kind::Ring => ring(n, rng),
        Kind::Garden => scattered(n, rng, 1.0, curve, 0.0),
        Kind::Tree => tree(n, rng),
        Kind::Random => {
            let keep = rng.gen_range(0.3..0.9);
            scattered(n, rng, keep, curve, 0.35)
        }
        Kind::Corridor => kinds::corridor(n, rng),
        Kind::Web => kinds::web(n, rng),
        Kind::Campus => {
            let keep = rng.gen_range(0.25..0.7);
            let mix = shapes::Mix {
                keep,
                curve: curve * 0.7,
                gabriel: 1.0,
                spread: true,
            };
            shapes::scattered_on(kinds::clusters, n, rng, mix)
        }
    }
}

/// The world file of `net`, loaded and checked (a plain world must have no
/// [`straight_corner`]); a garden-variety world's description carries its
/// [`Summary::note`].
fn written(
    net: &Net,
    kind: Kind,
    n: usize,
    seed: u64,
    variety: Variety,
) -> Result<Generated, String> {
    let (name, command) = match variety {
        Variety::Plain => (
            format!("gen-{}-{n}-s{seed}", kind.name()),
            format!("--kind {} --crossings {n} --seed {seed}", kind.name()),
        ),
        Variety::Garden => (
            format!("gen-{}-{n}-s{seed}-garden", kind.name()),
            format!(
                "--kind {} --crossings {n} --seed {seed} --variety garden",
                kind.name()
            ),
        ),
    };
    let plain = format!(
        "Generated {} world: {n} crossings, {} paths.",
        kind.name(),
        net.paths.len()
    );
    let text = to_toml(net, &name, &command, &plain);
    let world = World::from_toml_str(&text).map_err(|e| e.to_string())?;
    if variety == Variety::Plain {
        if let Some(c) = straight_corner(&world) {
            return Err(format!(
                "crossing {:?} joins two paths almost straight on; vision cannot see it",
                world.crossings[c].id
            ));
        }
        return Ok(Generated {
            toml: text,
            world,
            attempts: 0,
        });
    }
    let description = format!(
        "Generated {} world, garden variety: {n} crossings, {} paths; {}.",
        kind.name(),
        net.paths.len(),
        Summary::of(&world).note()
    );
    let text = to_toml(net, &name, &command, &description);
    let world = World::from_toml_str(&text).map_err(|e| e.to_string())?;
    Ok(Generated {
        toml: text,
        world,
        attempts: 0,
    })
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

fn to_toml(net: &Net, name: &str, command: &str, description: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Generated: vtm-worldgen {command}\n");
    let _ = writeln!(s, "format = \"vtm-world/1\"\nname = \"{name}\"");
    let _ = writeln!(s, "description = \"{description}\"\n");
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
mod tests_contract;
#[cfg(test)]
mod tests_digest;
#[cfg(test)]
mod tests_garden;
