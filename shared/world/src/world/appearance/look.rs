//! Which look a tool draws a world under, as its `--appearance` names it
//! (`vtm-picture`, `vtm-experiment`): `none` (the world's own look: its
//! `[appearance]` if it has one, else the built-in look), `random:SEED`
//! (the seeded look [`Appearance::random`] draws for that world), or the
//! path of a TOML file holding an `[appearance]` table (read by the world
//! loader's own code and checked against each world it is drawn on; a
//! world file with such a table will do, its other tables are not read).
//! In a list, `random:A-B` stands for the looks of seeds A to B.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use super::{parse, Appearance};
use crate::error::{WorldError, WorldErrorKind};
use crate::world::World;

/// One look to draw a world under.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Look {
    /// `none`: the world as it is.
    Own,
    /// `random:SEED`: [`Appearance::random`] of the seed.
    Random(u64),
    /// A TOML file with an `[appearance]` table.
    File(PathBuf),
}

/// What an `--appearance` entry may be.
const FORMS: &str =
    "none, random:SEED, random:A-B (seeds A to B) or a .toml file with an [appearance] table";

/// Most looks one `random:A-B` entry may name.
pub const MAX_RANDOM_LOOKS: u64 = 10_000;

fn bad(message: String) -> WorldError {
    WorldError::new(WorldErrorKind::Invalid, message).for_item("--appearance")
}

impl Look {
    /// One look: `none`, `random:SEED` or a file (`random:A-B` is refused:
    /// it names several).
    pub fn parse(s: &str) -> Result<Look, WorldError> {
        let mut looks = Self::parse_entry(s)?;
        if looks.len() != 1 {
            return Err(bad(format!(
                "{s:?} names {} looks; give one, e.g. random:{}",
                looks.len(),
                looks[0].name().trim_start_matches("random:")
            )));
        }
        Ok(looks.remove(0))
    }

    /// The looks of one list entry, in order.
    pub fn parse_entry(entry: &str) -> Result<Vec<Look>, WorldError> {
        let s = entry.trim();
        if s == "none" {
            return Ok(vec![Look::Own]);
        }
        if let Some(spec) = s.strip_prefix("random:") {
            let Some((a, b)) = seeds_of(spec) else {
                return Err(bad(format!(
                    "{s:?}: after random: give a seed (random:7) or a range of seeds \
                     (random:1-50, the first not above the last, at most {MAX_RANDOM_LOOKS} looks)"
                )));
            };
            return Ok((a..=b).map(Look::Random).collect());
        }
        let path = Path::new(s);
        if path.extension().is_some_and(|e| e == "toml") && path.file_stem().is_some() {
            return Ok(vec![Look::File(path.to_path_buf())]);
        }
        Err(bad(format!("{s:?} is not a look; give {FORMS}")))
    }

    /// The looks of a comma list (`none,random:1-50,sunny.toml`), each
    /// named once.
    pub fn parse_list(list: &str) -> Result<Vec<Look>, WorldError> {
        Self::parse_entries(list.split(','))
    }

    /// The looks of list entries, each named once.
    pub fn parse_entries<'a>(
        entries: impl IntoIterator<Item = &'a str>,
    ) -> Result<Vec<Look>, WorldError> {
        let mut out = Vec::new();
        let mut names = HashSet::new();
        for entry in entries {
            for look in Self::parse_entry(entry)? {
                if !names.insert(look.name()) {
                    return Err(bad(format!(
                        "the look {:?} is named twice (entry {:?}); name each look once \
                         (two files need different file names)",
                        look.name(),
                        entry.trim()
                    )));
                }
                out.push(look);
            }
        }
        Ok(out)
    }

    /// What results call it: `none`, `random:SEED`, or the file's name
    /// without its extension.
    pub fn name(&self) -> String {
        match self {
            Look::Own => "none".into(),
            Look::Random(seed) => format!("random:{seed}"),
            Look::File(p) => p
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        }
    }

    /// The appearance `world` is drawn with under this look (`None`: the
    /// built-in look). A file is read each time; its errors name it.
    pub fn appearance_for(&self, world: &World) -> Result<Option<Appearance>, WorldError> {
        match self {
            Look::Own => Ok(world.appearance.clone()),
            Look::Random(seed) => Ok(Some(Appearance::random(*seed, world))),
            Look::File(path) => from_file(path, world).map(Some),
        }
    }

    /// `world` under this look.
    pub fn apply(&self, world: &World) -> Result<World, WorldError> {
        let mut w = world.clone();
        w.appearance = self.appearance_for(world)?;
        Ok(w)
    }
}

/// `7` → 7..=7, `1-50` → 1..=50.
fn seeds_of(spec: &str) -> Option<(u64, u64)> {
    let (a, b) = match spec.split_once('-') {
        Some((a, b)) => (a.trim().parse().ok()?, b.trim().parse().ok()?),
        None => {
            let n: u64 = spec.trim().parse().ok()?;
            (n, n)
        }
    };
    (a <= b && b - a < MAX_RANDOM_LOOKS).then_some((a, b))
}

/// The `[appearance]` of the file at `path`, checked against `world`.
fn from_file(path: &Path, world: &World) -> Result<Appearance, WorldError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        WorldError::new(
            WorldErrorKind::Io,
            format!("cannot read the appearance file: {e}; --appearance takes {FORMS}"),
        )
        .in_file(path)
    })?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| {
        let mut err = WorldError::new(
            WorldErrorKind::Syntax,
            format!("{}; an appearance file is TOML", e.message().trim()),
        )
        .in_file(path);
        err.line = e
            .span()
            .map(|s| 1 + text[..s.start.min(text.len())].matches('\n').count());
        err
    })?;
    let Some(value) = table.remove("appearance") else {
        return Err(WorldError::new(
            WorldErrorKind::Invalid,
            "no [appearance] table; write one (its keys are documented in vtm_world::world::appearance)",
        )
        .in_file(path));
    };
    let on_world = |mut e: WorldError| {
        e.message = format!("{} (drawn on world {:?})", e.message, world.name);
        e.in_file(path)
    };
    let appearance = parse(Some(value), &text, world, path.parent()).map_err(on_world)?;
    appearance.ok_or_else(|| on_world(bad("no appearance read".into())))
}
