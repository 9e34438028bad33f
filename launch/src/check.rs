//! The pure check of a launch file: every subscribed topic has a publisher of
//! the same payload type, every topic and binary is known, names are unique,
//! QoS port limits hold.

use std::collections::BTreeMap;
use std::path::Path;

use vtm_shared::topics;

use crate::error::{LaunchError, LaunchErrorKind, LaunchErrors};
use crate::file::{LaunchFile, PortDecl, ServiceSpec};

/// The ports one service opens, resolved from its binary or its declaration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResolvedPorts {
    pub service: String,
    /// `(topic, payload type name, line)`.
    pub publishes: Vec<(String, String, usize)>,
    pub subscribes: Vec<(String, String, usize)>,
}

/// What a successful check found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckReport {
    pub ports: Vec<ResolvedPorts>,
}

impl CheckReport {
    /// A one-line summary, e.g. `5 services, 7 topics wired`.
    pub fn summary(&self) -> String {
        let mut topics: Vec<&str> = self
            .ports
            .iter()
            .flat_map(|p| p.publishes.iter().map(|t| t.0.as_str()))
            .collect();
        topics.sort_unstable();
        topics.dedup();
        format!(
            "{} services, {} topics published: {}",
            self.ports.len(),
            topics.len(),
            topics.join(", ")
        )
    }
}

/// The program name of a binary path (`target/release/vtm-sim` -> `vtm-sim`).
pub fn program_name(binary: &str) -> &str {
    binary.rsplit('/').next().unwrap_or(binary)
}

fn binary_ports(s: &ServiceSpec) -> Option<&'static topics::ServicePorts> {
    let prog = program_name(&s.binary);
    if prog == topics::SIM_CAMERA.binary {
        let sim = s
            .args
            .windows(2)
            .any(|w| w[0] == "--source" && w[1] == "sim")
            || s.args.iter().any(|a| a == "--source=sim");
        if sim {
            return Some(&topics::SIM_CAMERA);
        }
    }
    if prog == topics::REPLAY_CAMERA.binary {
        return Some(replay_ports(&s.args));
    }
    topics::ports_of(prog)
}

/// The ports of `vtm-replay` for its `--replace` argument (default `camera`):
/// the feeder stands in for the processes it names.
fn replay_ports(args: &[String]) -> &'static topics::ServicePorts {
    let value = args
        .windows(2)
        .find(|w| w[0] == "--replace")
        .map(|w| w[1].as_str())
        .or_else(|| args.iter().find_map(|a| a.strip_prefix("--replace=")))
        .unwrap_or("camera");
    let mut parts: Vec<&str> = value.split(',').map(str::trim).collect();
    parts.sort_unstable();
    match parts.as_slice() {
        ["base"] => &topics::REPLAY_BASE,
        ["base", "camera"] => &topics::REPLAY_CAMERA_BASE,
        _ => &topics::REPLAY_CAMERA,
    }
}

/// The errors of one check, each naming the launch file.
struct Errors<'a> {
    path: &'a Path,
    list: Vec<LaunchError>,
}

impl Errors<'_> {
    fn err(&mut self, line: usize, msg: String, hint: &str) {
        self.list.push(LaunchError::new(
            LaunchErrorKind::Check,
            self.path,
            Some(line),
            msg,
            hint,
        ))
    }
}

/// Checks a parsed launch file. Every error names the file and line.
pub fn check(f: &LaunchFile) -> Result<CheckReport, LaunchErrors> {
    let mut e = Errors {
        path: &f.path,
        list: Vec::new(),
    };
    check_names(f, &mut e);
    let ports: Vec<ResolvedPorts> = f.services.iter().map(|s| resolve(s, &mut e)).collect();
    check_wiring(&ports, &mut e);
    check_qos(&ports, &mut e);
    let mut errors = e.list;
    if errors.is_empty() {
        Ok(CheckReport { ports })
    } else {
        errors.sort_by_key(|e| e.line);
        Err(LaunchErrors(errors))
    }
}

/// At least one service, unique names, at most one `ends_run`.
fn check_names(f: &LaunchFile, e: &mut Errors) {
    if f.services.is_empty() {
        e.err(
            1,
            "the launch file has no [[service]] entries".into(),
            "add at least one [[service]] table",
        );
    }
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for s in &f.services {
        if let Some(first) = seen.insert(&s.name, s.line) {
            e.err(
                s.line,
                format!(
                    "duplicate service name {:?} (first defined on line {first})",
                    s.name
                ),
                "give every [[service]] a unique name",
            );
        }
    }
    if let Some(s) = f.services.iter().filter(|s| s.ends_run).nth(1) {
        e.err(
            s.line,
            format!("service {:?} is the second with ends_run = true", s.name),
            "let exactly one service end the run",
        );
    }
}

/// The ports of service `s`: declared, else those of its binary.
fn resolve(s: &ServiceSpec, e: &mut Errors) -> ResolvedPorts {
    let mut rp = ResolvedPorts {
        service: s.name.clone(),
        publishes: vec![],
        subscribes: vec![],
    };
    let known = binary_ports(s);
    if known.is_none() && (s.publishes.is_none() || s.subscribes.is_none()) {
        e.err(
            s.binary_line,
            format!(
                "service {:?}: binary {:?} is not a vtm service binary and does not declare its ports",
                s.name, s.binary
            ),
            "declare publishes = [...] and subscribes = [...] (both, [] for none), or fix the binary name (known: vtm-sim, vtm-camera, vtm-base, vtm-vision, vtm-explorer, vtm-record, vtm-view, vtm-replay)",
        );
    }
    resolve_side(
        s,
        &s.publishes,
        known.map(|k| k.publishes),
        &mut rp.publishes,
        e,
    );
    resolve_side(
        s,
        &s.subscribes,
        known.map(|k| k.subscribes),
        &mut rp.subscribes,
        e,
    );
    rp
}

/// One side (publishes or subscribes) of [`resolve`].
fn resolve_side(
    s: &ServiceSpec,
    decls: &Option<Vec<PortDecl>>,
    builtin: Option<&'static [&'static str]>,
    out: &mut Vec<(String, String, usize)>,
    e: &mut Errors,
) {
    match (decls, builtin) {
        (Some(d), _) => {
            for p in d {
                match topics::by_name(&p.topic) {
                    None => e.err(
                        p.line,
                        format!("service {:?}: unknown topic {:?}", s.name, p.topic),
                        &format!("known topics: {}", known_topics()),
                    ),
                    Some(t) => {
                        if let Some(ty) = &p.type_name {
                            if ty != t.type_name {
                                e.err(
                                    p.line,
                                    format!(
                                        "service {:?}: topic {:?} declared with payload type {ty:?}, but the contract's type is {:?}",
                                        s.name, p.topic, t.type_name
                                    ),
                                    "rebuild the binary against the current vtm-shared and update the declared type",
                                );
                            }
                        }
                        out.push((
                            p.topic.clone(),
                            p.type_name.clone().unwrap_or(t.type_name.to_string()),
                            p.line,
                        ));
                    }
                }
            }
        }
        (None, Some(b)) => {
            // topics::SERVICES names only declared topics (tested in vtm-shared).
            for spec in b.iter().filter_map(|t| topics::by_name(t)) {
                out.push((spec.name.to_string(), spec.type_name.to_string(), s.line));
            }
        }
        (None, None) => {}
    }
}

/// Every subscription needs a publisher of the same payload type.
fn check_wiring(ports: &[ResolvedPorts], e: &mut Errors) {
    for p in ports {
        for (topic, ty, line) in &p.subscribes {
            let pubs: Vec<(&str, &str)> = ports
                .iter()
                .flat_map(|q| {
                    q.publishes
                        .iter()
                        .filter(|t| &t.0 == topic)
                        .map(move |t| (q.service.as_str(), t.1.as_str()))
                })
                .collect();
            if pubs.is_empty() {
                e.err(
                    *line,
                    format!(
                        "service {:?} subscribes to {topic:?} but no service publishes it",
                        p.service
                    ),
                    "add the service that publishes it, or remove the subscriber",
                );
            } else if let Some((who, other)) = pubs.iter().find(|(_, t)| t != ty) {
                e.err(
                    *line,
                    format!(
                        "service {:?} subscribes to {topic:?} as {ty:?} but {who:?} publishes it as {other:?}",
                        p.service
                    ),
                    "build both binaries against the same vtm-shared",
                );
            }
        }
    }
}

/// QoS port limits.
fn check_qos(ports: &[ResolvedPorts], e: &mut Errors) {
    for spec in topics::ALL {
        let count = |f: fn(&ResolvedPorts) -> &Vec<(String, String, usize)>| {
            ports
                .iter()
                .flat_map(|p| f(p).iter())
                .filter(|t| t.0 == spec.name)
                .collect::<Vec<_>>()
        };
        let pubs = count(|p| &p.publishes);
        let subs = count(|p| &p.subscribes);
        if pubs.len() > spec.qos.max_publishers {
            e.err(
                pubs[spec.qos.max_publishers].2,
                format!(
                    "{} publishers of {:?}, its QoS allows {}",
                    pubs.len(),
                    spec.name,
                    spec.qos.max_publishers
                ),
                "remove a publisher (QoS is defined in shared/src/topics.rs)",
            );
        }
        if subs.len() > spec.qos.max_subscribers {
            e.err(
                subs[spec.qos.max_subscribers].2,
                format!(
                    "{} subscribers of {:?}, its QoS allows {}",
                    subs.len(),
                    spec.name,
                    spec.qos.max_subscribers
                ),
                "remove a subscriber (QoS is defined in shared/src/topics.rs)",
            );
        }
    }
}

fn known_topics() -> String {
    topics::ALL
        .iter()
        .map(|t| t.name)
        .collect::<Vec<_>>()
        .join(", ")
}
