//! The command line shared by the graph simulator's sweeps over generated
//! worlds (the `generated` and `errors` examples):
//! `[MODE] [SIZES] [WORLD_SEEDS] [RUN_SEEDS] [MORE..]`.

/// What a sweep's command line asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepArgs {
    /// The first argument: an error profile's name, or `default_mode`.
    pub mode: String,
    /// Crossings per world, from a comma list (default `10,20,40,60`).
    pub sizes: Vec<usize>,
    /// World seeds (1..=N) and run seeds (0..N) per kind and size (default 3 each).
    pub world_seeds: u64,
    pub run_seeds: u64,
    /// The arguments after these four, for the sweep's own use.
    pub rest: Vec<String>,
}

/// A sweep argument that does not parse.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("argument {position} ({name}) is {value:?}: {expected}")]
pub struct SweepArgError {
    pub position: usize,
    pub name: &'static str,
    pub value: String,
    pub expected: &'static str,
}

impl SweepArgs {
    /// Parses `args` (the program's arguments without its name).
    pub fn parse(args: &[String], default_mode: &str) -> Result<SweepArgs, SweepArgError> {
        let bad = |position: usize, name, expected| SweepArgError {
            position,
            name,
            value: args[position - 1].clone(),
            expected,
        };
        let sizes = match args.get(1) {
            None => vec![10, 20, 40, 60],
            Some(s) => s
                .split(',')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| bad(2, "SIZES", "a comma list of crossing counts, e.g. 10,20"))?,
        };
        let count = |i: usize, name| match args.get(i) {
            None => Ok(3),
            Some(s) => s.parse().map_err(|_| bad(i + 1, name, "a count, e.g. 3")),
        };
        Ok(SweepArgs {
            mode: args
                .first()
                .map_or(default_mode, |s| s.as_str())
                .to_string(),
            sizes,
            world_seeds: count(2, "WORLD_SEEDS")?,
            run_seeds: count(3, "RUN_SEEDS")?,
            rest: args.iter().skip(4).cloned().collect(),
        })
    }

    /// The program's own arguments, parsed.
    pub fn from_env(default_mode: &str) -> Result<SweepArgs, SweepArgError> {
        let args: Vec<String> = std::env::args().skip(1).collect();
        SweepArgs::parse(&args, default_mode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn no_arguments_give_the_defaults() {
        let a = SweepArgs::parse(&[], "every").expect("parses");
        assert_eq!(a.mode, "every");
        assert_eq!(a.sizes, vec![10, 20, 40, 60]);
        assert_eq!((a.world_seeds, a.run_seeds), (3, 3));
        assert!(a.rest.is_empty());
    }

    #[test]
    fn every_argument_is_read_in_its_place() {
        let a = SweepArgs::parse(&strings(&["miss", "12,30", "2", "5", "grid,ring"]), "every")
            .expect("parses");
        assert_eq!(a.mode, "miss");
        assert_eq!(a.sizes, vec![12, 30]);
        assert_eq!((a.world_seeds, a.run_seeds), (2, 5));
        assert_eq!(a.rest, strings(&["grid,ring"]));
    }

    #[test]
    fn a_bad_argument_is_named_with_its_position() {
        let e = SweepArgs::parse(&strings(&["none", "10,x"]), "every").unwrap_err();
        assert_eq!((e.position, e.name, e.value.as_str()), (2, "SIZES", "10,x"));
        let e = SweepArgs::parse(&strings(&["none", "10", "3", "many"]), "every").unwrap_err();
        assert_eq!((e.position, e.name), (4, "RUN_SEEDS"));
        assert!(e.to_string().contains("\"many\""), "{e}");
    }
}
