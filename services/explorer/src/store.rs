//! The explorer's file shell — the one module of this crate that touches
//! files: the state file (a [`ServiceState`] as JSON, written atomically
//! by `vtm_runtime::files::write_atomic` and read without following a
//! symlink by `vtm_runtime::files::read_state`), the strategy's TOML
//! configuration, and the outputs (`map.json`, `map.dot`, `map.svg`,
//! `summary.txt`).

use std::path::Path;

use anyhow::{bail, Context, Result};
use tracing::{info, warn};
use vtm_runtime::files::{read_state, write_atomic};

use crate::output::{summary, Elapsed};
use crate::service::{ServiceState, SHELL_FORMAT};
use crate::strategy::{ExplorerConfig, StrategyKind};
use crate::{to_dot, to_svg, Explorer};

/// The strategy `kind` with its default tunables, or those of `path` (a
/// TOML file of the strategy's config fields; absent ones keep their default).
pub fn load_config(kind: StrategyKind, path: Option<&Path>) -> Result<ExplorerConfig> {
    let Some(path) = path else {
        return Ok(ExplorerConfig::new(kind));
    };
    Ok(match kind {
        StrategyKind::Paper => ExplorerConfig::Paper(vtm_runtime::config::load_toml(path)?),
        StrategyKind::Default => ExplorerConfig::Default(vtm_runtime::config::load_toml(path)?),
    })
}

/// Creates the output directory and the (private) directory of the state file.
pub fn prepare_dirs(out: &Path, state: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output directory {}", out.display()))?;
    if let Some(d) = state.parent().filter(|d| !d.as_os_str().is_empty()) {
        vtm_runtime::files::private_dir(d).context("the state directory")?;
    }
    Ok(())
}

/// Writes `st` to `path` atomically.
pub fn save(path: &Path, st: &ServiceState) -> Result<()> {
    write_atomic(path, serde_json::to_string(st)?.as_bytes())?;
    Ok(())
}

/// The saved state of run `run` at `path`, or a fresh one (written at
/// once). A state of another run is moved aside to `<path>.other-run` and
/// never resumed; an unreadable one is an error (start with `fresh`).
pub fn load_or_new(
    path: &Path,
    fresh: bool,
    run: &str,
    cfg: ExplorerConfig,
    seed: u64,
) -> Result<ServiceState> {
    let bytes = if fresh { None } else { read_state(path)? };
    if let Some(bytes) = bytes {
        let st: ServiceState = serde_json::from_slice(&bytes).with_context(|| {
            format!(
                "the state file {} is unreadable; move it away or start with --fresh",
                path.display()
            )
        })?;
        if st.format != SHELL_FORMAT {
            bail!(
                "{}: state format {:?} is not {SHELL_FORMAT:?}; start with --fresh",
                path.display(),
                st.format
            );
        }
        if st.run == run {
            Explorer::from_state_json(&st.explorer).with_context(|| {
                format!("{}: the explorer state is inconsistent", path.display())
            })?;
            info!(state = %path.display(), run, "resuming from the saved state");
            return Ok(st);
        }
        let aside = path.with_extension("json.other-run");
        std::fs::rename(path, &aside).with_context(|| {
            format!(
                "moving the state of run {:?} aside to {}",
                st.run,
                aside.display()
            )
        })?;
        warn!(
            state = %path.display(),
            "the state file belongs to run {:?}, not {run:?}: not resumed, kept as {}; starting afresh",
            st.run,
            aside.display()
        );
    }
    let st = ServiceState::new(run, &Explorer::new(cfg, seed))?;
    save(path, &st)?;
    Ok(st)
}

/// Writes map.json, map.dot, map.svg and summary.txt into `out`; returns
/// the summary line.
pub fn write_outputs(out: &Path, explorer: &Explorer, elapsed: Elapsed) -> Result<String> {
    let map = explorer.map();
    write_atomic(&out.join("map.json"), map.to_json_string()?.as_bytes())?;
    write_atomic(&out.join("map.dot"), to_dot(&map).as_bytes())?;
    write_atomic(&out.join("map.svg"), to_svg(&map).as_bytes())?;
    let line = summary(explorer, &map, elapsed);
    write_atomic(&out.join("summary.txt"), format!("{line}\n").as_bytes())?;
    Ok(line)
}
