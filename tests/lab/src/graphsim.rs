//! A stepped, abstract-world simulator for the explorer (no images).
//!
//! Main entry: [`run`]. The robot is always on a path of a
//! [`GroundTruth`] graph; at each crossing vision reports the exits (seeded
//! error model [`VisionErrors`]), the explorer decides, and the robot takes
//! the world exit nearest the decided azimuth (or reports the exit
//! unavailable when none is within [`UNAVAILABLE_DEG`]). The position vision
//! reports (its compass-aided dead reckoning) is the true displacement with a
//! per-run scale error, a heading bias random walk and per-metre noise
//! ([`OdomDrift`]). Noise comes from one seeded generator through
//! [`vtm_world::robot::gaussian`] (`rand_distr`), as in every simulator.

use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_explorer::{CrossingObs, Decision, Explorer, ExplorerConfig};
use vtm_world::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};
use vtm_world::map::TopoMap;
use vtm_world::robot::gaussian;
use vtm_world::score::{score_truth, GroundTruth, Score};

pub use crate::vision_errors::VisionErrors;
use crate::vision_errors::{chance, spurious_exits, turn_one_exit, MidPath, REPEAT_AFTER_M};

/// A decided azimuth farther than this from every exit is "unavailable".
pub const UNAVAILABLE_DEG: f64 = 35.0;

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
    /// The explorer declared completion and did not give the run up.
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
    /// The explorer's progress at the end (closures, base merges).
    pub progress: vtm_explorer::Progress,
    /// How often each path of the ground truth (`GroundTruthExit::path`)
    /// was driven, by its index.
    #[serde(default)]
    pub path_drives: Vec<u32>,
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
    /// Report `seq` is a spurious three- or four-way crossing mid-path.
    SpuriousBranch { seq: u64 },
    /// Report `seq` is a spurious dead end mid-path.
    SpuriousEnd { seq: u64 },
    /// Report `seq` at `crossing` has one exit off by 20-60 degrees.
    WrongAngle { seq: u64, crossing: usize },
    /// Report `seq` repeats the report of `crossing`, 0.5-2 m on.
    Repeated { seq: u64, crossing: usize },
    /// Report `seq` at `crossing` is a dead end (every exit but the way
    /// in dropped).
    FalseEnd { seq: u64, crossing: usize },
}

/// The explorer's configuration for an experiment: `strategy`'s defaults,
/// or the JSON of an [`ExplorerConfig`] in `VTM_EXPLORER_JSON` (e.g.
/// `{"Default":{"verify_every_dead_end":true}}`, the fields not given at
/// their defaults), to compare a variant without rebuilding.
///
/// # Panics
/// When that variable is set and is not such JSON (the message says why).
pub fn explorer_config_from_env(strategy: vtm_explorer::StrategyKind) -> ExplorerConfig {
    match std::env::var("VTM_EXPLORER_JSON") {
        Ok(s) => serde_json::from_str(&s)
            .unwrap_or_else(|e| panic!("VTM_EXPLORER_JSON is no explorer config: {e}: {s}")),
        Err(_) => ExplorerConfig::new(strategy),
    }
}

/// The start of a world, in simulator form, in the vertices of its ground
/// truth ([`GroundTruth::from_world`]: the loader refuses a start at a bend,
/// so both ends are vertices and the start path is not joined to another).
pub fn start_of(world: &vtm_world::World) -> SimStart {
    let truth = GroundTruth::from_world(world);
    let vertex = |c: usize| {
        truth
            .vertex_of(c)
            .expect("the loader refuses a start at a bend")
    };
    SimStart {
        from: vertex(world.start.from),
        toward: vertex(world.start.toward),
        path: world.start.path,
        fraction: world.start.fraction,
    }
}

struct Odom {
    pos: [f64; 2],
    scale: f64,
    bias_rad: f64,
}

impl Odom {
    fn drive(&mut self, d: [f64; 2], len: f64, drift: &OdomDrift, rng: &mut ChaCha8Rng) {
        self.bias_rad += gaussian(rng, drift.heading_walk_deg * (len / 100.0).sqrt()).to_radians();
        let (s, c) = self.bias_rad.sin_cos();
        let rx = c * d[0] - s * d[1];
        let ry = s * d[0] + c * d[1];
        let n = drift.noise_m_per_sqrt_m * len.sqrt();
        self.pos[0] += self.scale * rx + gaussian(rng, n);
        self.pos[1] += self.scale * ry + gaussian(rng, n);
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

/// The exit of `to` by which a robot coming from `from` along `path` arrives.
fn entry_of(truth: &GroundTruth, from: usize, to: usize, path: usize) -> usize {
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
}

/// An exploration in progress: the robot on the leg from crossing `prev`
/// into crossing `c` through its exit `entry`.
struct Drive<'a> {
    truth: &'a GroundTruth,
    sim: &'a SimConfig,
    ex: Explorer,
    rng: ChaCha8Rng,
    odom: Odom,
    prev: usize,
    c: usize,
    entry: usize,
    leg_frac: f64,
    leg_len: f64,
    /// Azimuth of the exit of `prev` the leg left by.
    left_by_deg: f64,
    /// The report to repeat on this leg and how far on (a crossing
    /// reported twice).
    repeat: Option<(CrossingObs, f64)>,
    seq: u64,
    time_ns: u64,
    traversals: u64,
    paths_driven: u64,
    unavailable: u64,
    decisions: Vec<Decision>,
    events: Vec<SimEvent>,
    visited: Vec<Option<usize>>,
    path_drives: Vec<u32>,
    complete: bool,
}

/// Runs one exploration with a given explorer (possibly restored).
pub fn run_with(
    truth: &GroundTruth,
    start: SimStart,
    ex: Explorer,
    seed: u64,
    sim: &SimConfig,
) -> RunResult {
    let mut d = Drive::new(truth, start, ex, seed, sim);
    let mut first = true;
    while d.traversals < sim.max_steps {
        if !d.drive_leg(first) {
            break;
        }
        first = false;
        if d.missed() {
            continue;
        }
        if !d.report() {
            break;
        }
    }
    d.finish()
}

impl<'a> Drive<'a> {
    fn new(
        truth: &'a GroundTruth,
        start: SimStart,
        ex: Explorer,
        seed: u64,
        sim: &'a SimConfig,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005E_ED0F_1510_u64);
        let scale = 1.0 + sim.drift.scale_err * (2.0 * rng.gen::<f64>() - 1.0);
        let entry = entry_of(truth, start.from, start.toward, start.path);
        let leg_frac = 1.0 - start.fraction.clamp(0.0, 1.0);
        let mut d = Drive {
            truth,
            sim,
            ex,
            rng,
            odom: Odom {
                pos: truth.positions[start.from],
                scale,
                bias_rad: 0.0,
            },
            prev: start.from,
            c: start.toward,
            entry,
            leg_frac,
            leg_len: truth.exits[start.toward][entry].length_m * leg_frac,
            left_by_deg: 0.0,
            repeat: None,
            seq: 0,
            time_ns: 0,
            traversals: 0,
            paths_driven: 0,
            unavailable: 0,
            decisions: Vec::new(),
            events: Vec::new(),
            visited: Vec::new(),
            path_drives: Vec::new(),
            complete: false,
        };
        // Odometry to the start point.
        let ch = d.chord();
        let f = start.fraction.clamp(0.0, 1.0);
        d.odom.pos[0] += ch[0] * f;
        d.odom.pos[1] += ch[1] * f;
        d
    }

    fn pos(&self, c: usize) -> [f64; 2] {
        self.truth.positions[c]
    }

    /// The chord of the leg being driven, whole.
    fn chord(&self) -> [f64; 2] {
        let (a, b) = (self.pos(self.prev), self.pos(self.c));
        [b[0] - a[0], b[1] - a[1]]
    }

    /// Drives the leg into crossing `c`, with a spurious report mid-path
    /// now and then (never on the first leg) and the crossing left reported
    /// again when that was drawn. `false` ends the run.
    fn drive_leg(&mut self, first: bool) -> bool {
        self.paths_driven += 1;
        let e = self.sim.errors;
        let two_way = self.rng.gen::<f64>() < e.spurious_p && !first;
        let shape = if first {
            None
        } else {
            e.mid_path(two_way, &mut self.rng)
        };
        if let Some((obs, after_m)) = self.repeat.take() {
            if after_m < self.leg_len && !self.repeated(obs, after_m) {
                return false;
            }
        }
        match shape {
            None => self.advance(1.0),
            Some(MidPath::TwoWay) => return self.two_way(),
            Some(shape) => {
                let (a, b) = (self.pos(self.prev), self.pos(self.c));
                let path_az = bearing_deg(Vector2::new(a[0], a[1]), Vector2::new(b[0], b[1]));
                self.advance(0.5);
                let sigma = e.azimuth_sigma_deg;
                let (exits, back) = spurious_exits(shape, path_az, sigma, &mut self.rng);
                let obs = self.mid_obs(exits, back);
                self.events.push(match shape {
                    MidPath::DeadEnd => SimEvent::SpuriousEnd { seq: obs.seq },
                    _ => SimEvent::SpuriousBranch { seq: obs.seq },
                });
                if !self.stop_mid_leg(&obs, path_az) {
                    return false;
                }
                self.advance(1.0);
            }
        }
        true
    }

    /// A spurious two-way report half way: the explorer's answer is not
    /// followed (vision never stopped), unless it ends the run.
    fn two_way(&mut self) -> bool {
        let ch = self.chord();
        let d = [ch[0] * self.leg_frac, ch[1] * self.leg_frac];
        let (a, b) = (self.pos(self.prev), self.pos(self.c));
        let path_az = bearing_deg(Vector2::new(a[0], a[1]), Vector2::new(b[0], b[1]));
        let (e, drift, len) = (self.sim.errors, self.sim.drift, self.leg_len);
        let half = [d[0] * 0.5, d[1] * 0.5];
        self.odom.drive(half, len * 0.5, &drift, &mut self.rng);
        self.time_ns += (len * 0.5 / self.sim.speed_mps * 1e9) as u64;
        let sigma = e.azimuth_sigma_deg;
        let (exits, back) = spurious_exits(MidPath::TwoWay, path_az, sigma, &mut self.rng);
        let obs = self.mid_obs(exits, back);
        self.events.push(SimEvent::Spurious { seq: obs.seq });
        let dec = self.ex.on_crossing(&obs);
        self.decisions.push(dec);
        if let Decision::Complete { .. } = dec {
            self.complete = true;
            return false;
        }
        self.odom.drive(half, len * 0.5, &drift, &mut self.rng);
        self.time_ns += (len / self.sim.speed_mps * 1e9) as u64;
        true
    }

    /// The report `obs` of the crossing just left, again `after_m` on.
    /// `false` ends the run.
    fn repeated(&mut self, obs: CrossingObs, after_m: f64) -> bool {
        self.advance(after_m / self.leg_len);
        let again = self.mid_obs(obs.exits_deg, obs.entry_deg.unwrap_or(0.0));
        let again = CrossingObs {
            entry_deg: obs.entry_deg,
            base_seen: obs.base_seen,
            ..again
        };
        self.events.push(SimEvent::Repeated {
            seq: again.seq,
            crossing: self.prev,
        });
        self.stop_mid_leg(&again, self.left_by_deg)
    }

    /// Drives `part` of what is left of the leg.
    fn advance(&mut self, part: f64) {
        let ch = self.chord();
        let (f, len) = (self.leg_frac * part, self.leg_len * part);
        let drift = self.sim.drift;
        self.odom
            .drive([ch[0] * f, ch[1] * f], len, &drift, &mut self.rng);
        self.time_ns += (len / self.sim.speed_mps * 1e9) as u64;
        self.leg_frac -= f;
        self.leg_len -= len;
    }

    /// A report made here, mid-leg (not at a crossing), numbered.
    fn mid_obs(&mut self, exits_deg: Vec<f64>, entry_deg: f64) -> CrossingObs {
        self.seq += 1;
        self.traversals += 1;
        self.visited.push(None);
        CrossingObs {
            seq: self.seq,
            exits_deg,
            entry_deg: Some(entry_deg),
            base_seen: false,
            odom_m: self.odom.pos,
            time_ns: self.time_ns,
            uncertain: false,
        }
    }

    /// The explorer decides on `obs`, made mid-leg where the path runs on
    /// at `ahead_deg` and back: the robot drives on or turns back (the leg
    /// is then the way back); any other exit is unavailable. `false` ends
    /// the run.
    fn stop_mid_leg(&mut self, obs: &CrossingObs, ahead_deg: f64) -> bool {
        let mut dec = self.ex.on_crossing(obs);
        for _ in 0..=20 {
            self.decisions.push(dec);
            let Decision::Exit { azimuth_deg, .. } = dec else {
                self.complete = true;
                return false;
            };
            if azimuth_diff_deg(azimuth_deg, ahead_deg).abs() <= UNAVAILABLE_DEG {
                return true;
            }
            if azimuth_diff_deg(azimuth_deg, ahead_deg + 180.0).abs() <= UNAVAILABLE_DEG {
                self.turn_back();
                return true;
            }
            self.unavailable += 1;
            dec = self.ex.on_exit_unavailable(obs.seq, azimuth_deg);
        }
        false
    }

    /// The robot turns back mid-leg: the leg is now the way back to `prev`.
    fn turn_back(&mut self) {
        let x = &self.truth.exits[self.c][self.entry];
        let (path, total) = (x.path, x.length_m);
        self.entry = entry_of(self.truth, self.c, self.prev, path);
        std::mem::swap(&mut self.prev, &mut self.c);
        self.leg_frac = 1.0 - self.leg_frac;
        self.leg_len = (total - self.leg_len).max(0.0);
        self.left_by_deg = wrap_deg(self.left_by_deg + 180.0);
    }

    /// The robot leaves crossing `c` by its exit `k`.
    fn leave_by(&mut self, k: usize) {
        let x = &self.truth.exits[self.c][k];
        if self.path_drives.len() <= x.path {
            self.path_drives.resize(x.path + 1, 0);
        }
        self.path_drives[x.path] += 1;
        self.left_by_deg = x.azimuth_deg;
        self.entry = entry_of(self.truth, self.c, x.to, x.path);
        self.leg_len = x.length_m;
        self.prev = self.c;
        self.c = x.to;
        self.leg_frac = 1.0;
    }

    /// A missed crossing: vision drives straight on unreported, if there is
    /// a way on. `true` when it happened.
    fn missed(&mut self) -> bool {
        let exits = &self.truth.exits[self.c];
        if exits.len() <= 1 || self.rng.gen::<f64>() >= self.sim.errors.miss_p {
            return false;
        }
        let opp = exits[self.entry].azimuth_deg + 180.0;
        let (k, _) = exits
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != self.entry)
            .map(|(i, x)| (i, azimuth_diff_deg(x.azimuth_deg, opp).abs()))
            .fold(
                (usize::MAX, f64::INFINITY),
                |a, b| if b.1 < a.1 { b } else { a },
            );
        if k == usize::MAX {
            return false;
        }
        self.events.push(SimEvent::Missed {
            seq: self.seq + 1,
            crossing: self.c,
        });
        self.leave_by(k);
        true
    }

    /// Vision's report at crossing `c` under the error model.
    fn observe(&mut self) -> CrossingObs {
        let (c, entry, e) = (self.c, self.entry, self.sim.errors);
        let exits = &self.truth.exits[c];
        let seq = self.seq;
        let rng = &mut self.rng;
        let mut seen: Vec<f64> = exits
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != entry)
            .map(|(_, x)| wrap_deg(x.azimuth_deg + gaussian(rng, e.azimuth_sigma_deg)))
            .collect();
        if rng.gen::<f64>() < e.wrong_count_p {
            if !seen.is_empty() && rng.gen::<bool>() {
                let i = rng.gen_range(0..seen.len());
                seen.remove(i);
                self.events.push(SimEvent::Dropped { seq, crossing: c });
            } else {
                for _ in 0..20 {
                    let a = rng.gen::<f64>() * 360.0;
                    if exits
                        .iter()
                        .all(|x| azimuth_diff_deg(x.azimuth_deg, a).abs() > 50.0)
                    {
                        seen.push(a);
                        self.events.push(SimEvent::Phantom { seq, crossing: c });
                        break;
                    }
                }
            }
        }
        if chance(rng, e.wrong_angle_p) && turn_one_exit(&mut seen, rng) {
            self.events.push(SimEvent::WrongAngle { seq, crossing: c });
        }
        if exits.len() >= 2 && !seen.is_empty() && chance(rng, e.false_end_p) {
            seen.clear();
            self.events.push(SimEvent::FalseEnd { seq, crossing: c });
        }
        CrossingObs {
            seq,
            exits_deg: seen,
            entry_deg: Some(wrap_deg(
                exits[entry].azimuth_deg + gaussian(rng, e.azimuth_sigma_deg),
            )),
            base_seen: c == self.truth.base,
            odom_m: self.odom.pos,
            time_ns: self.time_ns,
            uncertain: false,
        }
    }

    /// The report at crossing `c`, the explorer's decision (with a simulated
    /// restart when configured) and the departure. `false` ends the run.
    fn report(&mut self) -> bool {
        self.seq += 1;
        self.traversals += 1;
        let obs = self.observe();
        self.visited.push(Some(self.c));
        let mut dec = self.ex.on_crossing(&obs);
        // A simulated restart: the explorer is rebuilt from its JSON state and
        // the shell re-sends the report it has not seen acknowledged.
        if self.sim.restart_at == Some(self.seq) {
            match self
                .ex
                .to_state_json()
                .and_then(|j| Explorer::from_state_json(&j))
            {
                Ok(restored) => self.ex = restored,
                Err(_) => return false,
            }
            // A restored explorer re-emits the decision it owed (callers
            // compare decision sequences with an uninterrupted run).
            dec = self.ex.on_crossing(&obs);
        }
        let mut tries = 0;
        loop {
            self.decisions.push(dec);
            let azimuth_deg = match dec {
                Decision::Complete { .. } => {
                    self.complete = true;
                    return false;
                }
                Decision::Exit { azimuth_deg, .. } => azimuth_deg,
            };
            let (k, dd) = self.truth.exits[self.c]
                .iter()
                .enumerate()
                .map(|(i, x)| (i, azimuth_diff_deg(x.azimuth_deg, azimuth_deg).abs()))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            if dd <= UNAVAILABLE_DEG {
                if chance(&mut self.rng, self.sim.errors.repeat_p) {
                    let after_m = self.rng.gen_range(REPEAT_AFTER_M);
                    self.repeat = Some((obs.clone(), after_m));
                }
                self.leave_by(k);
                return true;
            }
            self.unavailable += 1;
            tries += 1;
            if tries > 20 {
                return false;
            }
            dec = self.ex.on_exit_unavailable(self.seq, azimuth_deg);
        }
    }

    fn finish(self) -> RunResult {
        let map = self.ex.map();
        let score = score_truth(&map, self.truth);
        // A given-up exploration's map is not complete.
        let complete = self.complete && map.complete;
        RunResult {
            complete,
            correct: complete && score.correct,
            traversals: self.traversals,
            paths_driven: self.paths_driven,
            unavailable: self.unavailable,
            map,
            score,
            decisions: self.decisions,
            events: self.events,
            visited: self.visited,
            progress: self.ex.progress(),
            path_drives: self.path_drives,
        }
    }
}
