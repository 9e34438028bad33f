//! The honesty rule as a fact of the crate graph: perception (`vtm-vision`,
//! `vtm-explorer`) cannot name ground truth. Their normal (non-dev)
//! dependency closure, read from `cargo metadata`, contains neither
//! `vtm-world` (the world, ground truth, scorer, simulated robot), nor
//! `vtm-render` (frames from the world), nor `vtm-lab` (the simulators and
//! experiments that combine them) or `vtm-tests`. And every binary a user
//! runs is built from a product package, none from `vtm-lab` or
//! `vtm-tests`, and none of those packages depends on them.

use std::collections::{BTreeSet, HashMap};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const FORBIDDEN: [&str; 4] = ["vtm-world", "vtm-render", "vtm-lab", "vtm-tests"];

/// The lab and the tests: no product binary is built from them.
const NOT_PRODUCT: [&str; 2] = ["vtm-lab", "vtm-tests"];

/// The host's target triple (`rustc -vV`).
fn host() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc)
        .arg("-vV")
        .output()
        .expect("rustc -vV runs");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_string))
        .expect("rustc -vV names the host")
}

/// `cargo metadata --format-version 1` of this workspace for the host
/// platform (no other platform's packages to fetch), killed after 120 s.
fn metadata() -> serde_json::Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut child = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--locked",
            "--filter-platform",
        ])
        .arg(host())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("cargo metadata starts");
    let mut out = child.stdout.take().expect("piped stdout");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).map(|_| s)
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for cargo metadata") {
            break st;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("cargo metadata took more than 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "cargo metadata failed: {status}");
    let text = reader.join().expect("reader thread").expect("utf-8 output");
    serde_json::from_str(&text).expect("cargo metadata is JSON")
}

/// The names of the packages `root` depends on through normal dependencies,
/// transitively (build and dev dependencies left out).
fn normal_closure(meta: &serde_json::Value, root: &str) -> BTreeSet<String> {
    let packages = meta["packages"].as_array().expect("packages");
    let name_of: HashMap<&str, &str> = packages
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    let nodes = meta["resolve"]["nodes"].as_array().expect("resolve graph");
    let deps_of: HashMap<&str, Vec<&str>> = nodes
        .iter()
        .map(|n| {
            let normal = n["deps"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| {
                    d["dep_kinds"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .any(|k| k["kind"].is_null())
                })
                .map(|d| d["pkg"].as_str().unwrap())
                .collect();
            (n["id"].as_str().unwrap(), normal)
        })
        .collect();
    let root_id = name_of
        .iter()
        .find(|(_, n)| **n == root)
        .map(|(id, _)| *id)
        .unwrap_or_else(|| panic!("{root} is not in the workspace"));
    let mut seen = BTreeSet::new();
    let mut stack = vec![root_id];
    while let Some(id) = stack.pop() {
        for d in deps_of.get(id).into_iter().flatten() {
            if seen.insert(name_of[d].to_string()) {
                stack.push(d);
            }
        }
    }
    seen
}

fn assert_perception_only(root: &str) {
    let closure = normal_closure(&metadata(), root);
    assert!(
        closure.contains("vtm-geom"),
        "{root} uses vtm-geom: {closure:?}"
    );
    for f in FORBIDDEN {
        assert!(
            !closure.contains(f),
            "{root} depends on {f} (ground truth) outside its dev-dependencies"
        );
    }
}

#[test]
fn vision_cannot_name_ground_truth() {
    assert_perception_only("vtm-vision");
}

#[test]
fn explorer_cannot_name_ground_truth() {
    assert_perception_only("vtm-explorer");
}

/// The test itself can fail: the ground-truth side does see the world.
#[test]
fn the_check_sees_a_dependency_on_the_world() {
    let closure = normal_closure(&metadata(), "vtm-sim");
    assert!(closure.contains("vtm-world"), "{closure:?}");
}

/// Every binary a user runs (`launch/vtm` and the launch files start them):
/// built from a product package, never from the lab or the tests.
const PRODUCT_BINARIES: [&str; 12] = [
    "vtm-launch",
    "vtm-sim",
    "vtm-camera",
    "vtm-base",
    "vtm-vision",
    "vtm-explorer",
    "vtm-record",
    "vtm-replay",
    "vtm-view",
    "vtm-score",
    "vtm-picture",
    "vtm-worldgen",
];

/// The package that builds binary `bin`.
fn package_of_binary<'m>(meta: &'m serde_json::Value, bin: &str) -> &'m str {
    let packages = meta["packages"].as_array().expect("packages");
    let is_bin = |t: &serde_json::Value| {
        t["name"] == bin && t["kind"].as_array().unwrap().iter().any(|k| k == "bin")
    };
    packages
        .iter()
        .find(|p| p["targets"].as_array().unwrap().iter().any(is_bin))
        .and_then(|p| p["name"].as_str())
        .unwrap_or_else(|| panic!("no package builds binary {bin}"))
}

#[test]
fn product_binaries_are_built_from_no_test_crate() {
    let meta = metadata();
    for bin in PRODUCT_BINARIES {
        let package = package_of_binary(&meta, bin);
        assert!(
            !NOT_PRODUCT.contains(&package),
            "{bin} is built from {package}, not a product package"
        );
        let closure = normal_closure(&meta, package);
        for lab in NOT_PRODUCT {
            assert!(
                !closure.contains(lab),
                "{bin} (package {package}) depends on {lab} outside its dev-dependencies"
            );
        }
    }
}

/// The product check can fail: the lab's own tools are in the lab crate,
/// and the supervisor tests' stand-in service in the test crate.
#[test]
fn the_check_sees_a_lab_binary() {
    let meta = metadata();
    assert_eq!(package_of_binary(&meta, "vtm-experiment"), "vtm-lab");
    assert_eq!(package_of_binary(&meta, "vtm-probe"), "vtm-lab");
    assert_eq!(package_of_binary(&meta, "vtm-heartbeat"), "vtm-tests");
}

/// The message contract (`vtm-shared`) holds no process runtime: the
/// runtime (`vtm-runtime`: ports, signals, sd_notify, files) depends on it,
/// never the other way.
#[test]
fn the_contract_holds_no_runtime() {
    let meta = metadata();
    let contract = normal_closure(&meta, "vtm-shared");
    for runtime in [
        "vtm-runtime",
        "ctrlc",
        "sd-notify",
        "tempfile",
        "tracing-subscriber",
    ] {
        assert!(
            !contract.contains(runtime),
            "vtm-shared depends on {runtime}: {contract:?}"
        );
    }
    assert!(normal_closure(&meta, "vtm-runtime").contains("vtm-shared"));
}
