//! The files a service keeps between runs, kept safe from other local users.
//!
//! - [`private_dir`]: creates a directory mode 0700, or checks an existing one:
//!   a real directory (not a symlink), owned by this user, closed to group and
//!   others. The run directory and the state directory go through it.
//! - [`default_run_dir`]: `$XDG_RUNTIME_DIR/vtm-<ns>`, else
//!   `<tmp>/vtm-<uid>-<ns>` (per user, so another user cannot pre-create it).
//! - [`default_state_dir`]: where state that must outlive a reboot lives:
//!   systemd's `$STATE_DIRECTORY`, else `$XDG_STATE_HOME/vtm`, else
//!   `~/.local/state/vtm`.
//! - [`write_atomic`] and [`read_state`]: whole-file writes (temporary file,
//!   fsync, rename, directory fsync) and reads that refuse symlinks, so a link
//!   planted at a state-file path is an error, not a redirection.
//!
//! Every error names the path and says what to do.

use std::fmt;
use std::io::{Read, Write};
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// A file or directory that cannot be used safely, with the path and a hint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileError {
    pub path: PathBuf,
    pub message: String,
    pub hint: &'static str,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} ({})",
            self.path.display(),
            self.message,
            self.hint
        )
    }
}

impl std::error::Error for FileError {}

fn err(path: &Path, message: impl Into<String>, hint: &'static str) -> FileError {
    FileError {
        path: path.to_path_buf(),
        message: message.into(),
        hint,
    }
}

fn uid() -> u32 {
    // SAFETY: getuid has no preconditions and cannot fail.
    unsafe { libc::getuid() }
}

/// Creates `dir` (and missing parents) with mode 0700, or checks that an
/// existing `dir` is a directory, not a symlink, owned by this user and not
/// open to group or others. Refuses anything else.
pub fn private_dir(dir: &Path) -> Result<(), FileError> {
    if let Some(parent) = dir.parent() {
        if !parent.as_os_str().is_empty() && !parent.exists() {
            std::fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(parent)
                .map_err(|e| {
                    err(
                        parent,
                        format!("cannot create: {e}"),
                        "check the permissions of its parent",
                    )
                })?;
        }
    }
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => {
            return Err(err(
                dir,
                format!("cannot create: {e}"),
                "check the permissions of its parent",
            ))
        }
    }
    let meta = std::fs::symlink_metadata(dir)
        .map_err(|e| err(dir, format!("cannot stat: {e}"), "check the path"))?;
    if meta.file_type().is_symlink() {
        return Err(err(
            dir,
            "is a symlink; refused",
            "remove it, or point the run/state directory elsewhere",
        ));
    }
    if !meta.is_dir() {
        return Err(err(
            dir,
            "is not a directory",
            "remove it, or point the run/state directory elsewhere",
        ));
    }
    if meta.uid() != uid() {
        return Err(err(
            dir,
            format!(
                "is owned by uid {}, not by this user ({})",
                meta.uid(),
                uid()
            ),
            "another user may have planted it: remove it, or use another directory",
        ));
    }
    if meta.mode() & 0o077 != 0 {
        // Ours, but open: close it rather than refuse (an older vtm made it 0755).
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700)).map_err(|e| {
            err(
                dir,
                format!(
                    "mode {:o} is open to others and cannot be closed: {e}",
                    meta.mode() & 0o777
                ),
                "chmod 700 it",
            )
        })?;
    }
    Ok(())
}

/// The run directory of namespace `ns` when none is configured:
/// `$XDG_RUNTIME_DIR/vtm-<ns>` where that is set (a per-user tmpfs, 0700),
/// else `<tmp>/vtm-<uid>-<ns>`. Not created here: see [`private_dir`].
pub fn default_run_dir(ns: &str) -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(d) if !d.is_empty() && Path::new(&d).is_absolute() => {
            Path::new(&d).join(format!("vtm-{ns}"))
        }
        _ => std::env::temp_dir().join(format!("vtm-{}-{ns}", uid())),
    }
}

/// The directory of state that must survive a reboot (the explorer's map on
/// the robot): systemd's `$STATE_DIRECTORY` (`StateDirectory=vtm`), else
/// `$XDG_STATE_HOME/vtm`, else `$HOME/.local/state/vtm`, else
/// `/var/lib/vtm`. Not created here: see [`private_dir`].
pub fn default_state_dir() -> PathBuf {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty() && Path::new(v).is_absolute());
    if let Some(d) = var("STATE_DIRECTORY") {
        // systemd may give several, separated by ':'; the first is ours.
        let s = d.to_string_lossy().into_owned();
        return PathBuf::from(s.split(':').next().unwrap_or(&s));
    }
    if let Some(d) = var("XDG_STATE_HOME") {
        return Path::new(&d).join("vtm");
    }
    if let Some(h) = var("HOME") {
        return Path::new(&h).join(".local/state/vtm");
    }
    PathBuf::from("/var/lib/vtm")
}

/// Reads a whole state file. `Ok(None)` when it does not exist; an error when
/// it is a symlink (refused, never followed), not a regular file, or unreadable.
pub fn read_state(path: &Path) -> Result<Option<Vec<u8>>, FileError> {
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path);
    let mut f = match f {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) if e.raw_os_error() == Some(libc::ELOOP) => {
            return Err(err(
                path,
                "is a symlink; refused (state files are never followed)",
                "remove the link; someone may have planted it",
            ))
        }
        Err(e) => {
            return Err(err(
                path,
                format!("cannot open: {e}"),
                "check its permissions",
            ))
        }
    };
    let meta = f
        .metadata()
        .map_err(|e| err(path, format!("cannot stat: {e}"), "check its permissions"))?;
    if !meta.is_file() {
        return Err(err(path, "is not a regular file", "remove it"));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.read_to_end(&mut bytes)
        .map_err(|e| err(path, format!("cannot read: {e}"), "check the disk"))?;
    Ok(Some(bytes))
}

/// Writes `bytes` to `path` atomically: a new temporary file (created
/// exclusively, mode 0600) in the same directory is written, fsynced and
/// renamed over `path`, then the directory is fsynced. A crash leaves the
/// old or the new file, never a torn one. A symlink at `path` is refused.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    if let Ok(m) = std::fs::symlink_metadata(path) {
        if m.file_type().is_symlink() {
            return Err(err(
                path,
                "is a symlink; refused (state files are never followed)",
                "remove the link; someone may have planted it",
            ));
        }
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(
            ".{}.",
            path.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ))
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(|e| {
            err(
                &dir,
                format!("cannot create a temporary file: {e}"),
                "check the directory exists and is writable",
            )
        })?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .map_err(|e| err(tmp.path(), format!("cannot write: {e}"), "check the disk"))?;
    tmp.persist(path).map_err(|e| {
        err(
            path,
            format!("cannot rename the temporary file onto it: {}", e.error),
            "check the directory is writable",
        )
    })?;
    if let Ok(d) = std::fs::File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vtm-files-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn private_dir_is_created_0700_and_open_ones_are_closed() {
        let d = scratch("mode").join("run");
        private_dir(&d).unwrap();
        let m = std::fs::metadata(&d).unwrap();
        assert_eq!(m.mode() & 0o777, 0o700);
        assert_eq!(m.uid(), uid());
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755)).unwrap();
        private_dir(&d).unwrap();
        assert_eq!(std::fs::metadata(&d).unwrap().mode() & 0o777, 0o700);
        std::fs::remove_dir_all(d.parent().unwrap()).unwrap();
    }

    #[test]
    fn a_symlinked_directory_is_refused() {
        let base = scratch("dirlink");
        std::fs::create_dir_all(base.join("elsewhere")).unwrap();
        std::os::unix::fs::symlink(base.join("elsewhere"), base.join("run")).unwrap();
        let e = private_dir(&base.join("run")).unwrap_err();
        assert!(e.message.contains("symlink"), "{e}");
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn a_directory_of_another_owner_is_refused() {
        // Only root can make a directory owned by someone else.
        if uid() != 0 {
            return;
        }
        let d = scratch("owner");
        std::fs::create_dir_all(&d).unwrap();
        std::os::unix::fs::chown(&d, Some(65534), None).unwrap();
        let e = private_dir(&d).unwrap_err();
        assert!(e.message.contains("owned by uid 65534"), "{e}");
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn a_planted_symlink_at_a_state_file_is_refused_and_its_target_untouched() {
        let base = scratch("filelink");
        std::fs::create_dir_all(&base).unwrap();
        let victim = base.join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        let state = base.join("explorer-state.json");
        std::os::unix::fs::symlink(&victim, &state).unwrap();
        let e = write_atomic(&state, b"{}").unwrap_err();
        assert!(e.message.contains("symlink"), "{e}");
        let e = read_state(&state).unwrap_err();
        assert!(e.message.contains("symlink"), "{e}");
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn write_atomic_replaces_the_whole_file_and_leaves_no_temporary() {
        let base = scratch("atomic");
        std::fs::create_dir_all(&base).unwrap();
        let p = base.join("s.json");
        assert_eq!(read_state(&p).unwrap(), None);
        write_atomic(&p, b"a long first version").unwrap();
        write_atomic(&p, b"v2").unwrap();
        assert_eq!(read_state(&p).unwrap().unwrap(), b"v2");
        assert_eq!(std::fs::metadata(&p).unwrap().mode() & 0o777, 0o600);
        assert_eq!(std::fs::read_dir(&base).unwrap().count(), 1);
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn default_run_dir_is_per_user() {
        let d = default_run_dir("ns1");
        let s = d.display().to_string();
        assert!(
            s.ends_with("/vtm-ns1") && std::env::var_os("XDG_RUNTIME_DIR").is_some()
                || s.ends_with(&format!("/vtm-{}-ns1", uid())),
            "{s}"
        );
    }
}
