//! The `vtm-record` binary against frames this test publishes in its own
//! namespace: a SIGKILLed recorder leaves a file readable up to its last
//! finished chunk; a full disk (`/dev/full`) and an unwritable path are
//! clear errors that stop the recorder (exit status 1). Every wait is
//! bounded; the test publishes on a timer and watches the file and the
//! process, never sleeping in place of a condition.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vtm_record::reader::{ReadError, Replayed};
use vtm_record::recording::Recording;
use vtm_runtime::ports::{CopyFrame, FramePublisher};
use vtm_runtime::runtime::create_node;
use vtm_shared::payloads::{source_kind, FrameHeader, FRAME_BYTES};
use vtm_shared::topics::CAMERA_FRAME;

fn unique_ns(tag: &str) -> String {
    format!("vtmrec{tag}{}", std::process::id())
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn recorder(ns: &str, out: &Path, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_vtm-record"))
        .arg("--out")
        .arg(out)
        .args(extra)
        .env("VTM_NS", ns)
        .env("VTM_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vtm-record")
}

/// Publishes frames (content changing with `seq`, so chunks do not
/// compress to nothing) every 20 ms until `done` says stop or `limit` passed.
fn publish_until(ns: &str, limit: Duration, mut done: impl FnMut(u64) -> bool) -> u64 {
    let node = create_node("recorder-test").unwrap();
    let publisher = FramePublisher::new_in(&node, &CAMERA_FRAME, ns).unwrap();
    let mut px = vec![0u8; FRAME_BYTES];
    let t0 = Instant::now();
    let mut seq = 0u64;
    while t0.elapsed() < limit {
        seq += 1;
        for (i, p) in px.iter_mut().enumerate().step_by(97) {
            *p = (i as u64 ^ seq.wrapping_mul(2654435761)) as u8;
        }
        let h = FrameHeader::rgb8(seq, seq * 66_000_000, source_kind::SIM);
        publisher
            .publish_filled(h, CopyFrame(&px))
            .unwrap()
            .unwrap();
        if done(seq) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    seq
}

#[test]
fn a_sigkilled_recorder_leaves_a_file_readable_to_its_last_chunk() {
    let ns = unique_ns("kill");
    let dir = scratch("kill");
    let out = dir.join("rec.mcap");
    // Chunks of 1 MiB (about one frame) and closed every 100 ms.
    let mut child = recorder(&ns, &out, &["--chunk-kib", "1024", "--flush-ms", "100"]);
    // Until the file holds a few chunks (at most 60 s).
    publish_until(&ns, Duration::from_secs(60), |_| {
        std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0) > 3 << 20
    });
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let size = std::fs::metadata(&out).unwrap().len();
    assert!(size > 3 << 20, "the recorder wrote only {size} bytes");
    let (mut frames, mut errors) = (0, vec![]);
    for r in Recording::open(&out).unwrap() {
        match r {
            Ok(i) => frames += matches!(i.msg, Replayed::Frame(..)) as u32,
            Err(e) => errors.push(e),
        }
    }
    eprintln!("{size} bytes, {frames} frames readable, then {errors:?}");
    assert!(frames >= 2, "{frames} frames readable of {size} bytes");
    // No summary or footer: the end is reported, naming file and offset.
    assert_eq!(errors.len(), 1, "{errors:?}");
    let ReadError::Corrupt { offset, .. } = &errors[0] else {
        panic!("{errors:?}")
    };
    assert!(*offset <= size);
    let msg = errors[0].to_string();
    assert!(msg.contains("rec.mcap") && msg.contains("at byte"), "{msg}");
}

fn wait_exit(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return Some(st);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr_of(child: &mut Child) -> String {
    let mut s = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut s).unwrap();
    s
}

#[test]
fn a_full_disk_stops_the_recorder_with_a_clear_error() {
    let ns = unique_ns("full");
    let out = Path::new("/dev/full");
    let mut child = recorder(&ns, out, &["--flush-ms", "100"]);
    let mut status = None;
    publish_until(&ns, Duration::from_secs(60), |_| {
        status = child.try_wait().unwrap();
        status.is_some()
    });
    let status = status
        .or_else(|| wait_exit(&mut child, Duration::from_secs(10)))
        .expect("the recorder did not stop on a full disk");
    let err = stderr_of(&mut child);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("/dev/full") && err.contains("No space left") && err.contains("free space"),
        "{err}"
    );
}

#[test]
fn an_unwritable_path_is_a_clear_error() {
    let ns = unique_ns("path");
    let out = Path::new("/nonexistent-vtm-dir/rec.mcap");
    let mut child = recorder(&ns, out, &[]);
    let status = wait_exit(&mut child, Duration::from_secs(30)).expect("vtm-record hangs");
    let err = stderr_of(&mut child);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot create the recording /nonexistent-vtm-dir/rec.mcap"),
        "{err}"
    );
}
