//! The explorer survives SIGKILL: a real `vtm-explorer` process is fed
//! crossings by this test (a recorded-data style feeder that drives a
//! perfect robot over a world's ground-truth graph), killed mid-exploration,
//! restarted, and must end with the same map as an unkilled run with the same
//! seed — and that map must be correct for the world.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vtm_runtime::ports::{Publisher, Subscriber};
use vtm_runtime::runtime::create_node;
use vtm_shared::payloads::{crossing_flags, decision_kind, CrossingDescription, ExitDecision};
use vtm_shared::topics::{CROSSING, DECISION};
use vtm_world::geometry::azimuth_diff_deg;
use vtm_world::map::TopoMap;
use vtm_world::World;

use crate::common::{bin, root, scratch, unique_ns};

struct Explorer {
    child: Child,
}

fn start_explorer(ns: &str, dir: &Path, seed: u64) -> Explorer {
    let child = Command::new(bin("vtm-explorer"))
        .args(["--out", dir.join("out").to_str().unwrap()])
        .args(["--state", dir.join("state.json").to_str().unwrap()])
        .args(["--seed", &seed.to_string(), "--exit-on-complete"])
        .env("VTM_NS", ns)
        .env("VTM_TIME_SCALE", "10")
        .env("VTM_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .expect("start vtm-explorer");
    Explorer { child }
}

/// Where the simulated robot is: arriving at `crossing` along `path`.
struct Robot {
    crossing: usize,
    path: usize,
}

fn report(world: &World, r: &Robot, seq: u64, session: u64) -> CrossingDescription {
    let exits = world.exits(r.crossing);
    let back = exits
        .iter()
        .position(|e| e.path == r.path)
        .expect("entry exit");
    let mut d = CrossingDescription {
        seq,
        vision_session: session,
        flags: crossing_flags::HAS_ENTRY,
        entry_azimuth_deg: exits[back].azimuth_deg,
        dr_east_m: world.crossings[r.crossing].at.x,
        dr_north_m: world.crossings[r.crossing].at.y,
        ..Default::default()
    };
    let mut n = 0;
    for (i, e) in exits.iter().enumerate() {
        if i != back {
            d.exits_azimuth_deg[n] = e.azimuth_deg;
            n += 1;
        }
    }
    d.exit_count = n as u32;
    if r.crossing == world.base.crossing {
        d.flags |= crossing_flags::BASE_SEEN;
    }
    d
}

/// Sends crossings until the explorer says complete; SIGKILLs and restarts
/// it after the decisions listed in `kill_after`. Returns the map.
fn explore(world: &World, seed: u64, kill_after: &[u64], tag: &str) -> TopoMap {
    let ns = unique_ns(tag);
    let dir = scratch(&ns);
    let node = create_node("it-feeder").unwrap();
    let publ = Publisher::new_in(&node, &CROSSING, &ns).unwrap();
    let sub = Subscriber::<ExitDecision>::new_in(&node, &DECISION, &ns).unwrap();
    let mut explorer = start_explorer(&ns, &dir, seed);
    let session = 42;
    let mut robot = Robot {
        crossing: world.start.toward,
        path: world.start.path,
    };
    let mut seq = 1;
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        assert!(
            Instant::now() < deadline,
            "exploration did not finish in time"
        );
        let d = report(world, &robot, seq, session);
        // Re-send until the matching decision arrives (bounded).
        let got = crate::common::wait_for(Duration::from_secs(20), || {
            publ.send(&d).unwrap();
            let mut found = None;
            sub.drain(|x| {
                if x.crossing_seq == seq && x.vision_session == session {
                    found = Some(*x);
                }
            })
            .unwrap();
            if found.is_none() {
                std::thread::sleep(Duration::from_millis(40));
            }
            found
        })
        .unwrap_or_else(|| panic!("no decision for crossing {seq}"));
        if kill_after.contains(&seq) {
            explorer.child.kill().unwrap();
            explorer.child.wait().unwrap();
            explorer = start_explorer(&ns, &dir, seed);
        }
        if got.kind == decision_kind::COMPLETE {
            break;
        }
        let exits = world.exits(robot.crossing);
        let e = exits
            .iter()
            .min_by(|a, b| {
                azimuth_diff_deg(a.azimuth_deg, got.azimuth_deg)
                    .abs()
                    .total_cmp(&azimuth_diff_deg(b.azimuth_deg, got.azimuth_deg).abs())
            })
            .unwrap();
        robot = Robot {
            crossing: e.to,
            path: e.path,
        };
        seq += 1;
    }
    let status = crate::common::wait_for(Duration::from_secs(20), || {
        explorer.child.try_wait().unwrap()
    })
    .expect("explorer exits after completion");
    assert!(status.success(), "explorer exit status {status}");
    let text = std::fs::read_to_string(dir.join("out/map.json")).unwrap();
    TopoMap::from_json_str(&text).unwrap()
}

fn world(name: &str) -> World {
    let p: PathBuf = root().join("worlds").join(format!("{name}.toml"));
    World::load(&p).unwrap()
}

#[test]
fn sigkilled_explorer_resumes_and_ends_with_the_same_map() {
    let w = world("middle");
    let plain = explore(&w, 7, &[], "plain");
    // Kill it three times, once right after the first crossing.
    let killed = explore(&w, 7, &[1, 5, 9], "killed");
    assert_eq!(
        plain, killed,
        "a killed and resumed explorer must end with the same map"
    );
    let s = vtm_world::score::score(&killed, &w);
    assert!(s.correct, "the map is wrong: {:?}", s.reasons);
    assert!(killed.complete);
}
