//! The exploration strategies over the [`Graph`] model.

use crate::model::Graph;
use crate::{CrossingObs, Decision, ExplorerError, ExplorerErrorKind, Progress};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_world::geometry::{azimuth_diff_deg, bearing_deg, wrap_deg};
use vtm_world::map::TopoMap;

/// Version tag of [`Explorer::to_state_json`].
pub const STATE_FORMAT: &str = "vtm-explorer-state/1";

/// Which exploration strategy to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StrategyKind {
    /// Košnar, Krajník, Přeučil: exactly as published.
    Paper,
    /// Odometry-checked loop closures plus the paper's base merging.
    Default,
}

impl std::str::FromStr for StrategyKind {
    type Err = ExplorerError;
    fn from_str(s: &str) -> Result<Self, ExplorerError> {
        match s {
            "paper" => Ok(StrategyKind::Paper),
            "default" => Ok(StrategyKind::Default),
            _ => Err(ExplorerError::new(
                ExplorerErrorKind::Config,
                format!("unknown strategy {s:?}: use \"paper\" or \"default\""),
            )),
        }
    }
}

/// Tunables of both strategies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExplorerConfig {
    pub strategy: StrategyKind,
    /// Azimuth precision: two exits are of the same type within it (degrees).
    pub precision_deg: f64,
    /// Paper metric heuristic: after this long without seeing the base,
    /// unexplored exits are chosen by a roulette wheel favouring the base direction.
    pub heuristic_after_s: f64,
    /// Roulette weight of an exit: `180 - deviation + heuristic_floor`.
    pub heuristic_floor: f64,
    /// Default strategy: an arrival is a known vertex when its odometric
    /// estimate is within `r_min_m + drift_frac * (metres of the leg)`.
    pub r_min_m: f64,
    pub drift_frac: f64,
    pub max_slot_mismatch: usize,
    /// A closure is taken only if no other candidate scores within this factor.
    pub ambiguity_ratio: f64,
    /// A degree-2 report whose exits are within this of straight on is
    /// treated as a spurious crossing by the default strategy.
    pub straight_tol_deg: f64,
    /// Default strategy: an exit leads straight to a vertex when its azimuth
    /// is within this of the bearing between their estimated positions.
    #[serde(default = "default_geometry_tol")]
    pub geometry_tol_deg: f64,
    /// Default strategy: before completing, revisit every crossing reported
    /// only once with two exits (vision may have dropped a third one that
    /// leads to a branch reachable only through it). Costs up to 0.7 m on the shipped worlds.
    #[serde(default)]
    pub verify_once_seen: bool,
}

fn default_geometry_tol() -> f64 {
    40.0
}

impl ExplorerConfig {
    pub fn new(strategy: StrategyKind) -> Self {
        ExplorerConfig {
            strategy,
            precision_deg: 20.0,
            heuristic_after_s: 300.0,
            heuristic_floor: 20.0,
            r_min_m: 5.0,
            drift_frac: 0.10,
            max_slot_mismatch: 1,
            ambiguity_ratio: 2.0,
            straight_tol_deg: 30.0,
            geometry_tol_deg: default_geometry_tol(),
            verify_once_seen: false,
        }
    }
}

/// Where the robot is going: the exit it left by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Leg {
    from: usize,
    azimuth_deg: f64,
    /// Odometry when leaving `from`.
    odom_m: [f64; 2],
    /// Metres accumulated over pass-through reports on this leg.
    length_m: f64,
}

/// A straight-through degree-2 report driven on as a possible spurious
/// crossing (default strategy), kept until the next report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct PassThrough {
    seq: u64,
    entry_deg: f64,
    odom_m: [f64; 2],
    time_ns: u64,
}

/// The explorer: the map, the robot's place in it, the seeded RNG and the
/// decision it owes. Serialisable as a whole (see [`Explorer::to_state_json`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Explorer {
    format: String,
    cfg: ExplorerConfig,
    g: Graph,
    rng: ChaCha8Rng,
    /// Current vertex (after the last arrival).
    at: Option<usize>,
    /// Odometry at the current vertex.
    at_odom: [f64; 2],
    leg: Option<Leg>,
    #[serde(default)]
    passed: Option<PassThrough>,
    last: Option<(u64, Decision)>,
    traversals: u64,
    first_time_ns: Option<u64>,
    last_time_ns: u64,
    last_base_ns: Option<u64>,
    complete: bool,
    /// Loop closures taken (default strategy) and base merges.
    closures: u64,
    base_merges: u64,
}

impl Explorer {
    pub fn new(cfg: ExplorerConfig, seed: u64) -> Self {
        Explorer {
            format: STATE_FORMAT.to_string(),
            cfg,
            g: Graph::default(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            at: None,
            at_odom: [0.0; 2],
            leg: None,
            passed: None,
            last: None,
            traversals: 0,
            first_time_ns: None,
            last_time_ns: 0,
            last_base_ns: None,
            complete: false,
            closures: 0,
            base_merges: 0,
        }
    }

    pub fn config(&self) -> &ExplorerConfig {
        &self.cfg
    }

    /// The current map in `vtm-map/1` form.
    pub fn map(&self) -> TopoMap {
        self.g.to_map(self.complete)
    }

    /// The decision owed for the last crossing, if any.
    pub fn last_decision(&self) -> Option<Decision> {
        self.last.map(|(_, d)| d)
    }

    pub fn progress(&self) -> Progress {
        Progress {
            vertices: self.g.alive().count(),
            unexplored_exits: self.g.total_unexplored(),
            traversals: self.traversals,
            elapsed_ns: self
                .last_time_ns
                .saturating_sub(self.first_time_ns.unwrap_or(self.last_time_ns)),
            complete: self.complete,
            closures: self.closures,
            base_merges: self.base_merges,
        }
    }

    /// The whole state as JSON (map, position, RNG state, owed decision).
    pub fn to_state_json(&self) -> Result<String, ExplorerError> {
        serde_json::to_string(self).map_err(|e| {
            ExplorerError::new(
                ExplorerErrorKind::State,
                format!("cannot serialise the explorer state: {e}"),
            )
        })
    }

    /// Restores a state written by [`Explorer::to_state_json`].
    pub fn from_state_json(text: &str) -> Result<Self, ExplorerError> {
        let e: Explorer = serde_json::from_str(text).map_err(|e| {
            ExplorerError::new(
                ExplorerErrorKind::State,
                format!(
                    "explorer state does not parse at line {} column {}: {e}; delete the state file to start afresh",
                    e.line(),
                    e.column()
                ),
            )
        })?;
        if e.format != STATE_FORMAT {
            return Err(ExplorerError::new(
                ExplorerErrorKind::State,
                format!(
                    "explorer state has format {:?}, expected {STATE_FORMAT:?}",
                    e.format
                ),
            ));
        }
        let n = e.g.v.len();
        let bad = e.g.fwd.len() != n
            || e.g.fwd.iter().any(|&f| f >= n)
            || e.at.is_some_and(|a| a >= n)
            || e.leg.is_some_and(|l| l.from >= n)
            || e.g.base.is_some_and(|b| b >= n)
            || e.g
                .v
                .iter()
                .any(|v| v.slots.iter().any(|s| s.to.is_some_and(|t| t >= n)));
        if bad {
            return Err(ExplorerError::new(
                ExplorerErrorKind::State,
                "explorer state refers to vertices that do not exist; delete the state file to start afresh",
            ));
        }
        Ok(e)
    }

    /// A crossing was reached. Repeated `seq` values return the decision
    /// already made (the shell re-sends until acknowledged).
    pub fn on_crossing(&mut self, obs: &CrossingObs) -> Decision {
        if let Some((seq, d)) = self.last {
            if obs.seq <= seq {
                return d;
            }
        }
        self.first_time_ns.get_or_insert(obs.time_ns);
        self.last_time_ns = self.last_time_ns.max(obs.time_ns);
        self.traversals += 1;
        if self.complete {
            return self.owe(obs.seq, Decision::Complete { seq: obs.seq });
        }
        let exits: Vec<f64> = obs
            .exits_deg
            .iter()
            .copied()
            .filter(|a| a.is_finite())
            .map(wrap_deg)
            .collect();
        let entry = obs.entry_deg.filter(|a| a.is_finite()).map(wrap_deg);
        let odom = if obs.odom_m.iter().all(|x| x.is_finite()) {
            obs.odom_m
        } else {
            self.at_odom
        };

        // Default strategy: a straight-through degree-2 report is a possible
        // spurious crossing; drive on without changing the map.
        if self.cfg.strategy == StrategyKind::Default && !obs.base_seen {
            if let (Some(en), [only], Some(leg)) = (entry, exits.as_slice(), self.leg.as_mut()) {
                if azimuth_diff_deg(*only, en + 180.0).abs() < self.cfg.straight_tol_deg {
                    let seg = dist(odom, self.at_odom);
                    leg.length_m += seg;
                    self.at_odom = odom;
                    self.passed = Some(PassThrough {
                        seq: obs.seq,
                        entry_deg: en,
                        odom_m: odom,
                        time_ns: obs.time_ns,
                    });
                    let d = Decision::Exit {
                        seq: obs.seq,
                        azimuth_deg: *only,
                    };
                    return self.owe(obs.seq, d);
                }
            }
        }

        self.place(obs.seq, &exits, entry, odom, obs.base_seen, obs.time_ns)
    }

    /// Places a crossing report in the map and decides where to go.
    fn place(
        &mut self,
        seq: u64,
        exits: &[f64],
        entry: Option<f64>,
        odom: [f64; 2],
        base_seen: bool,
        time_ns: u64,
    ) -> Decision {
        self.passed = None;
        let v = match (self.at, self.leg) {
            (Some(_), Some(leg)) if self.cfg.strategy == StrategyKind::Default => {
                self.arrive_default(leg, exits, entry, odom, base_seen)
            }
            (Some(_), Some(leg)) => self.arrive(leg, exits, entry, odom, base_seen),
            _ => {
                // The very first crossing.
                let v = self.g.add_vertex(odom, base_seen);
                for &a in exits {
                    self.g.observe_slot(v, a, self.cfg.precision_deg);
                }
                if let Some(en) = entry {
                    self.g.observe_slot(v, en, self.cfg.precision_deg);
                }
                self.g.v[v].reports = 1;
                v
            }
        };
        let v = self.g.find(v);
        if base_seen {
            self.last_base_ns = Some(time_ns);
        }
        self.at = Some(v);
        self.at_odom = odom;
        self.leg = None;
        let d = self.decide(seq, time_ns);
        self.owe(seq, d)
    }

    /// Vision could not find the exit it was sent to at crossing `seq`: the
    /// exit is removed and a new decision made for the same crossing.
    pub fn on_exit_unavailable(&mut self, seq: u64, azimuth_deg: f64) -> Decision {
        match self.last {
            Some((s, Decision::Exit { azimuth_deg: a, .. }))
                if s == seq && azimuth_diff_deg(a, azimuth_deg).abs() < 1e-6 =>
            {
                if let Some(p) = self.passed.take().filter(|p| p.seq == seq) {
                    // Not a spurious crossing: a real one without a way
                    // straight on. Place it with the exits vision did find.
                    self.leg.get_or_insert(Leg {
                        from: self.at.unwrap_or(0),
                        azimuth_deg: a,
                        odom_m: p.odom_m,
                        length_m: 0.0,
                    });
                    return self.place(seq, &[], Some(p.entry_deg), p.odom_m, false, p.time_ns);
                }
                self.leg = None;
                let Some(v) = self.at else {
                    return Decision::Complete { seq };
                };
                let explored = self
                    .g
                    .slot_near(v, a, self.cfg.precision_deg)
                    .is_some_and(|k| self.g.v[v].slots[k].to.is_some());
                let only_way = self.g.v[v].slots.len() <= 1;
                let d = if explored && only_way {
                    // The only way out (e.g. back from a dead end) cannot be
                    // missing: it was just driven. Vision lost the path; try again.
                    Decision::Exit {
                        seq,
                        azimuth_deg: a,
                    }
                } else if explored {
                    // A known exit is not there: the robot is not where the map
                    // says. Keep the map, go another way this once.
                    let saved = self.g.clone();
                    if let Some(k) = self.g.slot_near(v, a, self.cfg.precision_deg) {
                        self.g.v[v].slots.remove(k);
                    }
                    let d = self.decide(seq, self.last_time_ns);
                    self.g = saved;
                    self.complete = false;
                    d
                } else {
                    self.g.refute(v, a, self.cfg.precision_deg);
                    self.decide(seq, self.last_time_ns)
                };
                self.owe(seq, d)
            }
            Some((_, d)) => d,
            None => Decision::Complete { seq },
        }
    }

    fn owe(&mut self, seq: u64, d: Decision) -> Decision {
        self.last = Some((seq, d));
        if let Decision::Exit { azimuth_deg, .. } = d {
            if let Some(at) = self.at {
                // A pass-through keeps its leg; a fresh decision starts one.
                if self.leg.is_none() {
                    self.leg = Some(Leg {
                        from: at,
                        azimuth_deg,
                        odom_m: self.at_odom,
                        length_m: 0.0,
                    });
                }
            }
        }
        d
    }

    /// Places an arrival in the map; returns the current vertex.
    fn arrive(
        &mut self,
        leg: Leg,
        exits: &[f64],
        entry: Option<f64>,
        odom: [f64; 2],
        base_seen: bool,
    ) -> usize {
        let tol = self.cfg.precision_deg;
        let u = self.g.find(leg.from);
        let length = leg.length_m + dist(odom, self.at_odom);
        let disp = [odom[0] - leg.odom_m[0], odom[1] - leg.odom_m[1]];
        let est = [self.g.v[u].pos[0] + disp[0], self.g.v[u].pos[1] + disp[1]];
        let slot = self.g.slot_near(u, leg.azimuth_deg, tol);
        let known = slot.and_then(|k| self.g.v[u].slots[k].to.map(|t| self.g.find(t)));
        let v = match known {
            Some(t) => t,
            None => {
                // An unexplored exit: a new vertex, with the complementary edge.
                let v = self.g.add_vertex(est, base_seen && self.g.base.is_none());
                let k = match slot {
                    Some(k) => k,
                    None => {
                        self.g.v[u].slots.push(crate::model::Slot {
                            azimuth_deg: wrap_deg(leg.azimuth_deg),
                            to: None,
                            length_m: None,
                            seen: 1,
                            suspect: 0,
                        });
                        self.g.v[u].slots.len() - 1
                    }
                };
                self.g.v[u].slots[k].to = Some(v);
                self.g.v[u].slots[k].length_m = Some(length);
                for &a in exits {
                    self.g.observe_slot(v, a, tol);
                }
                if let Some(en) = entry {
                    let back = match self.g.slot_near(v, en, tol) {
                        Some(b) => b,
                        None => {
                            self.g.v[v].slots.push(crate::model::Slot {
                                azimuth_deg: en,
                                to: None,
                                length_m: None,
                                seen: 1,
                                suspect: 0,
                            });
                            self.g.v[v].slots.len() - 1
                        }
                    };
                    self.g.v[v].slots[back].to = Some(u);
                    self.g.v[v].slots[back].length_m = Some(length);
                }
                self.g.find(v)
            }
        };
        let mut v = self.g.find(v);
        if base_seen {
            match self.g.base {
                None => {
                    self.g.v[v].base = true;
                    self.g.base = Some(v);
                }
                Some(b) if self.g.find(b) != v => {
                    // Merging phase: the current vertex is the base.
                    let b = self.g.find(b);
                    let _ = self.g.merge(b, v, None, tol);
                    self.base_merges += 1;
                    v = self.g.find(b);
                }
                _ => {}
            }
        }
        v
    }

    /// Default strategy: places an arrival by odometry and compass (the
    /// nearest vertex within the drift gate whose exits fit, else a new
    /// vertex) and links the leg it ended, checked against the map geometry.
    fn arrive_default(
        &mut self,
        leg: Leg,
        exits: &[f64],
        entry: Option<f64>,
        odom: [f64; 2],
        base_seen: bool,
    ) -> usize {
        let tol = self.cfg.precision_deg;
        let u = self.g.find(leg.from);
        let travelled = leg.length_m + dist(odom, self.at_odom);
        let up = self.g.v[u].pos;
        let est = [
            up[0] + odom[0] - leg.odom_m[0],
            up[1] + odom[1] - leg.odom_m[1],
        ];
        let ku = self.slot_or_add(u, leg.azimuth_deg);
        let base = self.g.base.map(|b| self.g.find(b));
        let v = match (base_seen, base) {
            (true, Some(b)) => b,
            (true, None) => self.g.add_vertex(est, true),
            (false, _) => match self.associate(u, est, exits, entry, travelled) {
                Some(w) => w,
                None => self.g.add_vertex(est, false),
            },
        };
        let fresh = self.g.v[v].reports == 0;
        for &a in exits {
            self.g.observe_slot(v, a, tol);
        }
        let kv = entry.map(|en| match self.g.observe_slot(v, en, tol) {
            Some(k) => k,
            None => self.slot_or_add(v, en),
        });
        let vx = &mut self.g.v[v];
        vx.reports += 1;
        if !fresh && !vx.base {
            let w = vx.weight.min(4.0);
            for (p, e) in vx.pos.iter_mut().zip(est) {
                *p = (*p * w + e) / (w + 1.0);
            }
            vx.weight += 1.0;
        }
        self.connect(u, ku, v, kv);
        self.split_through(v);
        self.dedupe_slots(v);
        self.dedupe_slots(u);
        v
    }

    /// Fuses slots of `v` of one type (azimuth noise can open a second slot
    /// for an exit before the first one's mean settles) unless they lead
    /// to different vertices.
    fn dedupe_slots(&mut self, v: usize) {
        let tol = self.cfg.precision_deg;
        loop {
            let slots = &self.g.v[v].slots;
            let mut pair = None;
            'find: for i in 0..slots.len() {
                for j in i + 1..slots.len() {
                    let (a, b) = (&slots[i], &slots[j]);
                    let same_to = match (a.to, b.to) {
                        (Some(x), Some(y)) => self.g.find(x) == self.g.find(y),
                        _ => true,
                    };
                    if same_to && azimuth_diff_deg(a.azimuth_deg, b.azimuth_deg).abs() < tol {
                        pair = Some((i, j));
                        break 'find;
                    }
                }
            }
            let Some((i, j)) = pair else { return };
            let b = self.g.v[v].slots.remove(j);
            let a = &mut self.g.v[v].slots[i];
            let (na, nb) = (a.seen.max(1) as f64, b.seen.max(1) as f64);
            a.azimuth_deg = wrap_deg(
                a.azimuth_deg + azimuth_diff_deg(b.azimuth_deg, a.azimuth_deg) * nb / (na + nb),
            );
            a.seen += b.seen;
            a.to = a.to.or(b.to);
            a.length_m = a.length_m.or(b.length_m);
            a.suspect = a.suspect.max(b.suspect);
        }
    }

    /// The slot of `v` of the type of `az`, added when there is none (an
    /// exit the robot drove through is real even if it was refuted before).
    fn slot_or_add(&mut self, v: usize, az: f64) -> usize {
        let tol = self.cfg.precision_deg;
        if let Some(k) = self.g.slot_near(v, az, tol) {
            return k;
        }
        self.g.v[v]
            .refuted
            .retain(|r| azimuth_diff_deg(*r, az).abs() >= tol);
        self.g.v[v].slots.push(crate::model::Slot {
            azimuth_deg: wrap_deg(az),
            to: None,
            length_m: None,
            seen: 1,
            suspect: 0,
        });
        self.g.v[v].slots.len() - 1
    }

    /// The known vertex an arrival at `est` is, if any: within the drift
    /// gate, exits matching up to two (a dropped and a phantom exit), the
    /// nearest in gate units with a penalty per mismatched exit.
    fn associate(
        &self,
        u: usize,
        est: [f64; 2],
        exits: &[f64],
        entry: Option<f64>,
        travelled: f64,
    ) -> Option<usize> {
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * travelled;
        let mut best: Option<(f64, usize)> = None;
        for w in self.g.alive() {
            if w == u || self.g.v[w].base {
                continue;
            }
            let d = dist(self.g.v[w].pos, est);
            if d >= gate {
                continue;
            }
            let mism = self.mismatch(w, exits, entry);
            if mism > 2 {
                continue;
            }
            let score = d / gate + 0.25 * mism as f64;
            if best.is_none_or(|(b, _)| score < b) {
                best = Some((score, w));
            }
        }
        best.map(|(_, w)| w)
    }

    /// Exits of a report not at `w` plus exits of `w` not in the report.
    fn mismatch(&self, w: usize, exits: &[f64], entry: Option<f64>) -> usize {
        let tol = self.cfg.precision_deg;
        let seen: Vec<f64> = exits.iter().copied().chain(entry).collect();
        let extra = seen
            .iter()
            .filter(|a| self.g.slot_near(w, **a, tol).is_none())
            .count();
        let missing = self.g.v[w]
            .slots
            .iter()
            .filter(|s| {
                !seen
                    .iter()
                    .any(|a| azimuth_diff_deg(*a, s.azimuth_deg).abs() < tol)
            })
            .count();
        extra + missing
    }

    /// How far `x` is off the straight way from `a` to `b` (metres of detour).
    fn detour(&self, a: usize, x: usize, b: usize) -> f64 {
        let (pa, px, pb) = (self.g.v[a].pos, self.g.v[x].pos, self.g.v[b].pos);
        dist(pa, px) + dist(px, pb) - dist(pa, pb)
    }

    /// Whether `x` lies between `a` and `b` (a crossing driven through).
    fn between(&self, a: usize, x: usize, b: usize) -> bool {
        let (pa, px, pb) = (self.g.v[a].pos, self.g.v[x].pos, self.g.v[b].pos);
        let dab = dist(pa, pb);
        let near = 0.2 * dab;
        dist(pa, px) > near
            && dist(px, pb) > near
            && self.detour(a, x, b) < self.cfg.r_min_m * 0.4 + 0.12 * dab
    }

    /// The slot of `x` pointing toward `y`: the one already leading there,
    /// else the free one nearest the bearing within the geometry tolerance.
    fn slot_toward(&self, x: usize, y: usize) -> Option<usize> {
        let slots = &self.g.v[x].slots;
        if let Some(k) = slots
            .iter()
            .position(|s| s.to.map(|t| self.g.find(t)) == Some(y))
        {
            return Some(k);
        }
        let b = bearing_deg(vec2(self.g.v[x].pos), vec2(self.g.v[y].pos));
        let mut best: Option<(f64, usize)> = None;
        for (k, s) in slots.iter().enumerate() {
            let d = azimuth_diff_deg(s.azimuth_deg, b).abs();
            if s.to.is_none() && d < self.cfg.geometry_tol_deg && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, k));
            }
        }
        best.map(|(_, k)| k)
    }

    /// Whether slot `k` of `x` may lead straight to `y`.
    fn points_at(&self, x: usize, k: usize, y: usize) -> bool {
        let b = bearing_deg(vec2(self.g.v[x].pos), vec2(self.g.v[y].pos));
        azimuth_diff_deg(self.g.v[x].slots[k].azimuth_deg, b).abs() < self.cfg.geometry_tol_deg
    }

    /// Links the leg that left `u` by slot `ku` and entered `v` by slot
    /// `kv`, through the known vertices it must have passed unreported.
    /// A leg whose geometry does not fit a direct path is left unlinked
    /// the first time (the exit stays unexplored and is driven again).
    fn connect(&mut self, u: usize, ku: usize, v: usize, kv: Option<usize>) {
        if u == v {
            return;
        }
        let mut via: Vec<usize> = self
            .g
            .alive()
            .filter(|&x| x != u && x != v && self.between(u, x, v))
            .filter(|&x| {
                let (a, b) = (self.slot_toward(x, u), self.slot_toward(x, v));
                a.is_some()
                    && b.is_some()
                    && a != b
                    && self.points_at(u, ku, x)
                    && kv.is_none_or(|k| self.points_at(v, k, x))
            })
            .collect();
        via.sort_by(|&a, &b| {
            let pu = self.g.v[u].pos;
            dist(pu, self.g.v[a].pos).total_cmp(&dist(pu, self.g.v[b].pos))
        });
        let mut nodes = vec![u];
        nodes.extend(via);
        nodes.push(v);
        let last = nodes.len() - 1;
        for i in 0..last {
            let (p, q) = (nodes[i], nodes[i + 1]);
            let kp = if i == 0 {
                Some(ku)
            } else {
                self.slot_toward(p, q)
            };
            let kq = if i + 1 == last {
                kv
            } else {
                self.slot_toward(q, p)
            };
            let Some(kp) = kp else { continue };
            let fits = self.points_at(p, kp, q) && kq.is_none_or(|k| self.points_at(q, k, p));
            if last == 1 && !fits && self.g.v[p].slots[kp].to.is_none() {
                let s = &mut self.g.v[p].slots[kp];
                s.suspect += 1;
                if s.suspect < 2 {
                    continue;
                }
            }
            self.link(p, kp, q, kq);
        }
    }

    /// Sets `p.kp -> q` and `q.kq -> p` unless either already leads elsewhere.
    fn link(&mut self, p: usize, kp: usize, q: usize, kq: Option<usize>) {
        let free = |x: usize, k: usize, y: usize| {
            self.g.v[x].slots[k].to.is_none_or(|t| self.g.find(t) == y)
        };
        if !free(p, kp, q) || kq.is_some_and(|k| !free(q, k, p)) {
            return;
        }
        let len = dist(self.g.v[p].pos, self.g.v[q].pos);
        let s = &mut self.g.v[p].slots[kp];
        s.to = Some(q);
        s.length_m.get_or_insert(len);
        if let Some(k) = kq {
            let s = &mut self.g.v[q].slots[k];
            s.to = Some(p);
            s.length_m.get_or_insert(len);
        }
    }

    /// A vertex `x` found between the two ends of a known edge splits it:
    /// vision drove through `x` unreported when that edge was recorded.
    fn split_through(&mut self, x: usize) {
        for _ in 0..4 {
            let mut found = None;
            'search: for a in self.g.alive() {
                if a == x {
                    continue;
                }
                for (ka, s) in self.g.v[a].slots.iter().enumerate() {
                    let Some(b) = s.to.map(|t| self.g.find(t)) else {
                        continue;
                    };
                    if b == x || b == a || !self.between(a, x, b) || !self.points_at(a, ka, x) {
                        continue;
                    }
                    let (Some(ka2), Some(kb2)) = (self.slot_toward(x, a), self.slot_toward(x, b))
                    else {
                        continue;
                    };
                    if ka2 == kb2
                        || self.g.v[x].slots[ka2].to.is_some()
                        || self.g.v[x].slots[kb2].to.is_some()
                    {
                        continue;
                    }
                    let Some(kb) = self.g.v[b]
                        .slots
                        .iter()
                        .position(|s| s.to.map(|t| self.g.find(t)) == Some(a))
                    else {
                        continue;
                    };
                    if !self.points_at(b, kb, x) {
                        continue;
                    }
                    found = Some((a, ka, b, kb, ka2, kb2));
                    break 'search;
                }
            }
            let Some((a, ka, b, kb, xa, xb)) = found else {
                return;
            };
            self.g.v[a].slots[ka].to = None;
            self.g.v[a].slots[ka].length_m = None;
            self.g.v[b].slots[kb].to = None;
            self.g.v[b].slots[kb].length_m = None;
            self.link(a, ka, x, Some(xa));
            self.link(x, xb, b, Some(kb));
        }
    }

    fn decide(&mut self, seq: u64, time_ns: u64) -> Decision {
        let Some(at) = self.at.map(|a| self.g.find(a)) else {
            return Decision::Complete { seq };
        };
        self.at = Some(at);
        let open = self.g.unexplored(at);
        if !open.is_empty() {
            let k = self.choose(at, &open, time_ns);
            return Decision::Exit {
                seq,
                azimuth_deg: self.g.v[at].slots[k].azimuth_deg,
            };
        }
        let g = &self.g;
        let open_at = |x: usize| g.v[x].alive && g.v[x].slots.iter().any(|s| s.to.is_none());
        let mut route = g.route_to(at, open_at);
        if route.is_none()
            && self.cfg.strategy == StrategyKind::Default
            && self.cfg.verify_once_seen
        {
            // Verification before completion: a vertex reported only once
            // with at most two exits may hide an exit vision dropped.
            route = g.route_to(at, |x| {
                g.v[x].alive && g.v[x].reports == 1 && g.v[x].slots.len() == 2
            });
        }
        match route {
            Some((k, _)) => Decision::Exit {
                seq,
                azimuth_deg: self.g.v[at].slots[k].azimuth_deg,
            },
            None if self.cfg.strategy == StrategyKind::Default
                && self.g.total_unexplored() > 0
                && !self.g.v[at].slots.is_empty() =>
            {
                // Unexplored exits the map cannot reach (a leg left unlinked):
                // drive on at random until the map connects them.
                let k = self.rng.gen_range(0..self.g.v[at].slots.len());
                Decision::Exit {
                    seq,
                    azimuth_deg: self.g.v[at].slots[k].azimuth_deg,
                }
            }
            None if self.g.total_unexplored() == 0 => {
                // Terminal condition: no vertex has an unexplored exit.
                self.complete = true;
                Decision::Complete { seq }
            }
            None => {
                // Unexplored exits remain but none can be reached from here
                // (this vertex has no usable exit left): never claim
                // completion; repeat the last way out, or stop if none.
                match self.last {
                    Some((_, Decision::Exit { azimuth_deg, .. })) => {
                        Decision::Exit { seq, azimuth_deg }
                    }
                    _ => Decision::Complete { seq },
                }
            }
        }
    }

    fn choose(&mut self, at: usize, open: &[usize], time_ns: u64) -> usize {
        let since_base_s = self
            .last_base_ns
            .or(self.first_time_ns)
            .map(|t| time_ns.saturating_sub(t) as f64 * 1e-9)
            .unwrap_or(0.0);
        if let Some(b) = self.g.base.map(|b| self.g.find(b)) {
            if b != at
                && self.cfg.strategy == StrategyKind::Paper
                && since_base_s > self.cfg.heuristic_after_s
                && open.len() > 1
            {
                // Metric heuristic: roulette wheel by deviation from the base direction.
                let toward = bearing_deg(vec2(self.g.v[at].pos), vec2(self.g.v[b].pos));
                let w: Vec<f64> = open
                    .iter()
                    .map(|&k| {
                        180.0 - azimuth_diff_deg(self.g.v[at].slots[k].azimuth_deg, toward).abs()
                            + self.cfg.heuristic_floor
                    })
                    .collect();
                let total: f64 = w.iter().sum();
                let mut r = self.rng.gen::<f64>() * total;
                for (i, wi) in w.iter().enumerate() {
                    if r < *wi {
                        return open[i];
                    }
                    r -= wi;
                }
                return open[open.len() - 1];
            }
        }
        open[self.rng.gen_range(0..open.len())]
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn vec2(p: [f64; 2]) -> nalgebra::Vector2<f64> {
    nalgebra::Vector2::new(p[0], p[1])
}

#[cfg(test)]
mod dead_end_tests {
    use super::*;

    fn obs(seq: u64, exits: &[f64], entry: f64, odom: [f64; 2]) -> CrossingObs {
        CrossingObs {
            seq,
            exits_deg: exits.to_vec(),
            entry_deg: Some(entry),
            base_seen: false,
            odom_m: odom,
            time_ns: seq * 1_000_000_000,
        }
    }

    /// Vision failing to find the way back out of a dead end must never end
    /// the exploration while exits remain unexplored (seen in the real
    /// pipeline: the explorer answered COMPLETE with a half-built map).
    #[test]
    fn lost_way_back_from_a_dead_end_is_retried_not_completed() {
        for strategy in [StrategyKind::Default, StrategyKind::Paper] {
            let mut e = Explorer::new(ExplorerConfig::new(strategy), 3);
            let d1 = e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]));
            let Decision::Exit {
                azimuth_deg: a1, ..
            } = d1
            else {
                panic!("{strategy:?}: first decision {d1:?}");
            };
            // Arrive at a dead end 20 m along that exit.
            let back = wrap_deg(a1 + 180.0);
            let far = [20.0 * a1.to_radians().sin(), 20.0 * a1.to_radians().cos()];
            let d2 = e.on_crossing(&obs(2, &[], back, far));
            let Decision::Exit {
                azimuth_deg: a2, ..
            } = d2
            else {
                panic!("{strategy:?}: at the dead end {d2:?}");
            };
            assert!(azimuth_diff_deg(a2, back).abs() < 1.0);
            let d3 = e.on_exit_unavailable(2, a2);
            match d3 {
                Decision::Exit { azimuth_deg, .. } => {
                    assert!(
                        azimuth_diff_deg(azimuth_deg, back).abs() < 1.0,
                        "{strategy:?}: {d3:?}"
                    )
                }
                Decision::Complete { .. } => {
                    panic!("{strategy:?}: completed with unexplored exits")
                }
            }
            assert!(!e.progress().complete);
        }
    }
}
