//! A stepped, abstract-world simulator for the explorer (no images).
//!
//! Main entry: [`run`]. The robot is always on a path of a
//! [`GroundTruth`] graph; at each crossing vision reports the exits (seeded
//! error model [`VisionErrors`]), the explorer decides, and the robot takes
//! the world exit nearest the decided azimuth (or reports the exit
//! unavailable when none is within [`UNAVAILABLE_DEG`]). Odometry is the true
//! displacement with a per-run scale error, a heading bias random walk and
//! per-metre noise ([`OdomDrift`]).

use crate::{CrossingObs, Decision, Explorer, ExplorerConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_world::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};
use vtm_world::map::TopoMap;
use vtm_world::score::{score_truth, GroundTruth, Score};

/// A decided azimuth farther than this from every exit is "unavailable".
pub const UNAVAILABLE_DEG: f64 = 35.0;

/// Seeded vision error model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisionErrors {
    /// Gaussian noise on every reported azimuth (degrees).
    pub azimuth_sigma_deg: f64,
    /// Probability that a crossing is driven through unreported (straight on).
    pub miss_p: f64,
    /// Probability per path traversal of a spurious degree-2 report mid-path.
    pub spurious_p: f64,
    /// Probability that a report drops one exit or adds a non-existent one.
    pub wrong_count_p: f64,
}

impl VisionErrors {
    pub const NONE: VisionErrors = VisionErrors {
        azimuth_sigma_deg: 0.0,
        miss_p: 0.0,
        spurious_p: 0.0,
        wrong_count_p: 0.0,
    };
    /// The error condition of the experiment (GeNav's ~98% recognition rate).
    pub const TYPICAL: VisionErrors = VisionErrors {
        azimuth_sigma_deg: 4.0,
        miss_p: 0.02,
        spurious_p: 0.02,
        wrong_count_p: 0.03,
    };
}

/// Odometry error model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OdomDrift {
    /// Per-run scale error drawn uniformly in `[-scale_err, scale_err]`.
    pub scale_err: f64,
    /// Heading bias random walk, degrees per sqrt(100 m).
    pub heading_walk_deg: f64,
    /// Position noise, metres per sqrt(metre).
    pub noise_m_per_sqrt_m: f64,
}

impl OdomDrift {
    pub const NONE: OdomDrift = OdomDrift {
        scale_err: 0.0,
        heading_walk_deg: 0.0,
        noise_m_per_sqrt_m: 0.0,
    };
    /// 2-5 % of distance plus heading drift.
    pub const TYPICAL: OdomDrift = OdomDrift {
        scale_err: 0.04,
        heading_walk_deg: 1.5,
        noise_m_per_sqrt_m: 0.05,
    };
}

/// Where the robot starts: on the path `path` from crossing `from`, driving
/// toward `toward`, `fraction` of the way along.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimStart {
    pub from: usize,
    pub toward: usize,
    pub path: usize,
    pub fraction: f64,
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub errors: VisionErrors,
    pub drift: OdomDrift,
    /// Give up after this many crossing reports.
    pub max_steps: u64,
    pub speed_mps: f64,
    /// Serialise the explorer to JSON and restore it after this many reports
    /// (a simulated restart), or never.
    pub restart_at: Option<u64>,
}

impl SimConfig {
    pub fn new(errors: VisionErrors, drift: OdomDrift) -> Self {
        SimConfig {
            errors,
            drift,
            max_steps: 2000,
            speed_mps: 0.5,
            restart_at: None,
        }
    }
}

/// What one simulated exploration gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The explorer declared completion.
    pub complete: bool,
    /// Complete and the scorer accepts the map.
    pub correct: bool,
    /// Crossing reports (arrivals at real crossings and spurious ones).
    pub traversals: u64,
    /// Paths driven (real path traversals).
    pub paths_driven: u64,
    pub unavailable: u64,
    pub map: TopoMap,
    pub score: Score,
    /// The decision sequence, for determinism checks.
    pub decisions: Vec<Decision>,
    /// The vision errors that happened, in order (for diagnosis).
    pub events: Vec<SimEvent>,
    /// The true crossing of every report (`None` for a spurious one).
    pub visited: Vec<Option<usize>>,
}

/// A simulated vision error, with the report number it preceded or affected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SimEvent {
    /// Crossing `crossing` was driven through unreported before report `seq`.
    Missed { seq: u64, crossing: usize },
    /// Report `seq` is a spurious crossing mid-path.
    Spurious { seq: u64 },
    /// Report `seq` at `crossing` dropped one real exit.
    Dropped { seq: u64, crossing: usize },
    /// Report `seq` at `crossing` added a non-existent exit.
    Phantom { seq: u64, crossing: usize },
}

/// The start of a world, in simulator form.
pub fn start_of(world: &vtm_world::World) -> SimStart {
    SimStart {
        from: world.start.from,
        toward: world.start.toward,
        path: world.start.path,
        fraction: world.start.fraction,
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-12);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

struct Odom {
    pos: [f64; 2],
    scale: f64,
    bias_rad: f64,
}

impl Odom {
    fn drive(&mut self, d: [f64; 2], len: f64, drift: &OdomDrift, rng: &mut ChaCha8Rng) {
        self.bias_rad += (drift.heading_walk_deg * (len / 100.0).sqrt() * gauss(rng)).to_radians();
        let (s, c) = self.bias_rad.sin_cos();
        let rx = c * d[0] - s * d[1];
        let ry = s * d[0] + c * d[1];
        let n = drift.noise_m_per_sqrt_m * len.sqrt();
        self.pos[0] += self.scale * rx + n * gauss(rng);
        self.pos[1] += self.scale * ry + n * gauss(rng);
    }
}

/// Runs one exploration of `truth` from `start` with a fresh explorer.
pub fn run(
    truth: &GroundTruth,
    start: SimStart,
    cfg: ExplorerConfig,
    seed: u64,
    sim: &SimConfig,
) -> RunResult {
    run_with(truth, start, Explorer::new(cfg, seed), seed, sim)
}

/// Runs one exploration with a given explorer (possibly restored).
pub fn run_with(
    truth: &GroundTruth,
    start: SimStart,
    mut ex: Explorer,
    seed: u64,
    sim: &SimConfig,
) -> RunResult {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005E_ED0F_1510_u64);
    let e = &sim.errors;
    let mut odom = Odom {
        pos: truth.positions[start.from],
        scale: 1.0 + sim.drift.scale_err * (2.0 * rng.gen::<f64>() - 1.0),
        bias_rad: 0.0,
    };
    let pos = |c: usize| truth.positions[c];
    let chord = |a: usize, b: usize| [pos(b)[0] - pos(a)[0], pos(b)[1] - pos(a)[1]];
    // The leg being driven: from crossing `prev` into crossing `c` through its exit `entry`.
    let entry_of = |from: usize, to: usize, path: usize| -> usize {
        let back = truth.exits[from]
            .iter()
            .find(|x| x.to == to && x.path == path);
        let mut best = 0;
        let mut bd = f64::INFINITY;
        for (i, x) in truth.exits[to].iter().enumerate() {
            let ok = x.to == from && x.path == path;
            let d = back
                .map(|b| azimuth_diff_deg(x.azimuth_deg, b.back_azimuth_deg).abs())
                .unwrap_or(0.0);
            if ok && d < bd {
                bd = d;
                best = i;
            }
        }
        best
    };
    let mut prev = start.from;
    let mut c = start.toward;
    let mut entry = entry_of(start.from, start.toward, start.path);
    let mut leg_frac = 1.0 - start.fraction.clamp(0.0, 1.0);
    let mut odom_start_frac = start.fraction.clamp(0.0, 1.0);
    let mut seq = 0u64;
    let mut time_ns = 0u64;
    let mut traversals = 0;
    let mut paths_driven = 0;
    let mut unavailable = 0;
    let mut decisions = Vec::new();
    let mut events = Vec::new();
    let mut visited = Vec::new();
    let mut complete = false;
    let mut first = true;
    let mut leg_len = truth.exits[c][entry].length_m * leg_frac;
    // Odometry to the start point.
    {
        let d = chord(prev, c);
        odom.pos[0] += d[0] * odom_start_frac;
        odom.pos[1] += d[1] * odom_start_frac;
    }
    'outer: while traversals < sim.max_steps {
        paths_driven += 1;
        let d = chord(prev, c);
        let d = [d[0] * leg_frac, d[1] * leg_frac];
        let path_az = bearing_deg(
            nalgebra::Vector2::new(pos(prev)[0], pos(prev)[1]),
            nalgebra::Vector2::new(pos(c)[0], pos(c)[1]),
        );
        // A spurious degree-2 report mid-path.
        if rng.gen::<f64>() < e.spurious_p && !first {
            let half = [d[0] * 0.5, d[1] * 0.5];
            odom.drive(half, leg_len * 0.5, &sim.drift, &mut rng);
            time_ns += (leg_len * 0.5 / sim.speed_mps * 1e9) as u64;
            seq += 1;
            traversals += 1;
            events.push(SimEvent::Spurious { seq });
            visited.push(None);
            let obs = CrossingObs {
                seq,
                exits_deg: vec![wrap_deg(path_az + e.azimuth_sigma_deg * gauss(&mut rng))],
                entry_deg: Some(wrap_deg(
                    path_az + 180.0 + e.azimuth_sigma_deg * gauss(&mut rng),
                )),
                base_seen: false,
                odom_m: odom.pos,
                time_ns,
            };
            let dec = ex.on_crossing(&obs);
            decisions.push(dec);
            if let Decision::Complete { .. } = dec {
                complete = true;
                break 'outer;
            }
            odom.drive(half, leg_len * 0.5, &sim.drift, &mut rng);
        } else {
            odom.drive(d, leg_len, &sim.drift, &mut rng);
        }
        time_ns += (leg_len / sim.speed_mps * 1e9) as u64;
        first = false;
        let exits = &truth.exits[c];
        // A missed crossing: drive straight on, if there is a way on.
        if exits.len() > 1 && rng.gen::<f64>() < e.miss_p {
            let opp = exits[entry].azimuth_deg + 180.0;
            let (k, _) = exits
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != entry)
                .map(|(i, x)| (i, azimuth_diff_deg(x.azimuth_deg, opp).abs()))
                .fold(
                    (usize::MAX, f64::INFINITY),
                    |a, b| if b.1 < a.1 { b } else { a },
                );
            if k != usize::MAX {
                events.push(SimEvent::Missed {
                    seq: seq + 1,
                    crossing: c,
                });
                let x = &exits[k];
                entry = entry_of(c, x.to, x.path);
                leg_len = x.length_m;
                prev = c;
                c = x.to;
                leg_frac = 1.0;
                continue;
            }
        }
        // The report.
        seq += 1;
        traversals += 1;
        let mut seen: Vec<f64> = exits
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != entry)
            .map(|(_, x)| wrap_deg(x.azimuth_deg + e.azimuth_sigma_deg * gauss(&mut rng)))
            .collect();
        if rng.gen::<f64>() < e.wrong_count_p {
            if !seen.is_empty() && rng.gen::<bool>() {
                let i = rng.gen_range(0..seen.len());
                seen.remove(i);
                events.push(SimEvent::Dropped { seq, crossing: c });
            } else {
                for _ in 0..20 {
                    let a = rng.gen::<f64>() * 360.0;
                    if exits
                        .iter()
                        .all(|x| azimuth_diff_deg(x.azimuth_deg, a).abs() > 50.0)
                    {
                        seen.push(a);
                        events.push(SimEvent::Phantom { seq, crossing: c });
                        break;
                    }
                }
            }
        }
        visited.push(Some(c));
        let obs = CrossingObs {
            seq,
            exits_deg: seen,
            entry_deg: Some(wrap_deg(
                exits[entry].azimuth_deg + e.azimuth_sigma_deg * gauss(&mut rng),
            )),
            base_seen: c == truth.base,
            odom_m: odom.pos,
            time_ns,
        };
        let mut dec = ex.on_crossing(&obs);
        // A simulated restart: the explorer is rebuilt from its JSON state and
        // the shell re-sends the report it has not seen acknowledged.
        if sim.restart_at == Some(seq) {
            match ex
                .to_state_json()
                .and_then(|j| Explorer::from_state_json(&j))
            {
                Ok(restored) => ex = restored,
                Err(_) => break 'outer,
            }
            // A restored explorer re-emits the decision it owed (callers
            // compare decision sequences with an uninterrupted run).
            dec = ex.on_crossing(&obs);
        }
        let mut tries = 0;
        loop {
            decisions.push(dec);
            match dec {
                Decision::Complete { .. } => {
                    complete = true;
                    break 'outer;
                }
                Decision::Exit { azimuth_deg, .. } => {
                    let (k, dd) = exits
                        .iter()
                        .enumerate()
                        .map(|(i, x)| (i, azimuth_diff_deg(x.azimuth_deg, azimuth_deg).abs()))
                        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
                    if dd > UNAVAILABLE_DEG {
                        unavailable += 1;
                        tries += 1;
                        if tries > 20 {
                            break 'outer;
                        }
                        dec = ex.on_exit_unavailable(seq, azimuth_deg);
                        continue;
                    }
                    let x = &exits[k];
                    entry = entry_of(c, x.to, x.path);
                    leg_len = x.length_m;
                    prev = c;
                    c = x.to;
                    leg_frac = 1.0;
                    odom_start_frac = 0.0;
                    break;
                }
            }
        }
    }
    let _ = odom_start_frac;
    let map = ex.map();
    let score = score_truth(&map, truth);
    RunResult {
        complete,
        correct: complete && score.correct,
        traversals,
        paths_driven,
        unavailable,
        map,
        score,
        decisions,
        events,
        visited,
    }
}
