//! What one sample of a service reads from `/proc`, parsed from the files' text (pure: the
//! binary `vtm-soak` reads the files).

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use super::SoakError;

/// One service process at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ProcSample {
    /// Resident set size (`VmRSS` of `/proc/PID/status`), KiB.
    pub rss_kb: u64,
    /// Threads (`Threads` of `/proc/PID/status`).
    pub threads: u64,
    /// Open file descriptors (entries of `/proc/PID/fd`).
    pub fds: u64,
}

/// `VmRSS` (KiB) and `Threads` of a `/proc/PID/status` text; `what` names the file in errors.
pub fn parse_status(text: &str, what: &str) -> Result<(u64, u64), SoakError> {
    let field = |name: &str| -> Result<u64, SoakError> {
        let (line_no, line) = text
            .lines()
            .enumerate()
            .find(|(_, l)| l.starts_with(name) && l[name.len()..].starts_with(':'))
            .ok_or_else(|| SoakError::Proc {
                what: what.to_string(),
                why: format!("no {name} line (is it a Linux /proc/PID/status file?)"),
            })?;
        let value = line[name.len() + 1..]
            .split_whitespace()
            .next()
            .and_then(|v| v.parse().ok());
        value.ok_or_else(|| SoakError::Proc {
            what: format!("{what}:{}", line_no + 1),
            why: format!("{name} is not a whole number: {line:?}"),
        })
    };
    Ok((field("VmRSS")?, field("Threads")?))
}

/// The `/dev/shm` files a process maps, from its `/proc/PID/maps` text (the pathname is the
/// sixth column; a file deleted while mapped is named with a ` (deleted)` tail, kept).
pub fn shm_files(maps: &str) -> BTreeSet<String> {
    maps.lines()
        .filter_map(|l| {
            let path = after_columns(l, 5)?;
            path.starts_with("/dev/shm/").then(|| path.to_string())
        })
        .collect()
}

/// The rest of `line` after `n` whitespace-separated columns (columns may be padded).
fn after_columns(line: &str, n: usize) -> Option<&str> {
    let mut rest = line.trim_start();
    for _ in 0..n {
        let end = rest.find(char::is_whitespace)?;
        rest = rest[end..].trim_start();
    }
    Some(rest)
}

/// Does a `/proc/PID/environ` text (NUL-separated `KEY=VALUE`) set `key` to `value`?
pub fn environ_has(environ: &[u8], key: &str, value: &str) -> bool {
    environ.split(|&b| b == 0).any(|kv| {
        kv.len() == key.len() + 1 + value.len()
            && kv.starts_with(key.as_bytes())
            && kv[key.len()] == b'='
            && kv.ends_with(value.as_bytes())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The head of a real `/proc/self/status` (Linux 6.1), trimmed.
    const STATUS: &str = "Name:\tvtm-vision\nUmask:\t0022\nState:\tS (sleeping)\n\
        Tgid:\t4242\nPid:\t4242\nVmPeak:\t  312440 kB\nVmSize:\t  312436 kB\n\
        VmHWM:\t   48212 kB\nVmRSS:\t   47876 kB\nRssAnon:\t   20100 kB\n\
        Threads:\t5\nSigQ:\t0/31421\n";

    #[test]
    fn status_gives_rss_and_threads() {
        assert_eq!(parse_status(STATUS, "status").unwrap(), (47876, 5));
    }

    #[test]
    fn status_without_rss_or_with_garbage_says_what_and_where() {
        // A kernel thread has no VmRSS line.
        let e = parse_status("Name:\tkworker\nThreads:\t1\n", "/proc/2/status").unwrap_err();
        assert!(e.to_string().contains("no VmRSS line"), "{e}");
        let e = parse_status("VmRSS:\tlots kB\nThreads:\t1\n", "/proc/9/status").unwrap_err();
        assert!(e.to_string().contains("/proc/9/status:1"), "{e}");
        // VmRSSx is not VmRSS.
        assert!(parse_status("VmRSSx:\t1 kB\nThreads:\t1\n", "s").is_err());
    }

    #[test]
    fn maps_give_the_shared_memory_files_once_each() {
        let maps = "\
55d0c0a00000-55d0c0a21000 r--p 00000000 08:01 131 /work/target/release/vtm-vision
7f1c00000000-7f1c00e10000 rw-s 00000000 00:19 77                         /dev/shm/iox2_ab12_data.service
7f1c01000000-7f1c01001000 rw-s 00000000 00:19 78 /dev/shm/iox2_cd34.dynamic
7f1c02000000-7f1c02e10000 r--s 00000000 00:19 77 /dev/shm/iox2_ab12_data.service
7f1c03000000-7f1c03001000 rw-s 00000000 00:19 79 /dev/shm/iox2 gone (deleted)
7f1c04000000-7f1c04021000 rw-p 00000000 00:00 0 
7ffd1c000000-7ffd1c021000 rw-p 00000000 00:00 0 [stack]
";
        let files: Vec<String> = shm_files(maps).into_iter().collect();
        assert_eq!(
            files,
            [
                "/dev/shm/iox2 gone (deleted)",
                "/dev/shm/iox2_ab12_data.service",
                "/dev/shm/iox2_cd34.dynamic"
            ]
        );
    }

    #[test]
    fn environ_matches_whole_entries_only() {
        let env = b"HOME=/root\0VTM_NS=soak42\0VTM_NSX=soak1\0";
        assert!(environ_has(env, "VTM_NS", "soak42"));
        assert!(!environ_has(env, "VTM_NS", "soak4"));
        assert!(!environ_has(env, "VTM_NS", "soak1"));
        assert!(!environ_has(b"", "VTM_NS", ""));
    }
}
