//! The exploration strategies over the [`Graph`] model.

use crate::model::{Graph, MergeCheck};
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
    /// Default strategy: loop-closure gate (see [`MergeCheck`]).
    pub r_min_m: f64,
    pub drift_frac: f64,
    pub max_slot_mismatch: usize,
    /// A closure is taken only if no other candidate scores within this factor.
    pub ambiguity_ratio: f64,
    /// A degree-2 report whose exits are within this of straight on is
    /// treated as a spurious crossing by the default strategy.
    pub straight_tol_deg: f64,
}

impl ExplorerConfig {
    pub fn new(strategy: StrategyKind) -> Self {
        ExplorerConfig {
            strategy,
            precision_deg: 20.0,
            heuristic_after_s: 300.0,
            heuristic_floor: 20.0,
            r_min_m: 4.0,
            drift_frac: 0.08,
            max_slot_mismatch: 1,
            ambiguity_ratio: 2.0,
            straight_tol_deg: 30.0,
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
                    let d = Decision::Exit {
                        seq: obs.seq,
                        azimuth_deg: *only,
                    };
                    return self.owe(obs.seq, d);
                }
            }
        }

        let v = match (self.at, self.leg) {
            (Some(_), Some(leg)) => self.arrive(leg, &exits, entry, odom, obs.base_seen, 0),
            _ => {
                // The very first crossing.
                let v = self.g.add_vertex(odom, obs.base_seen);
                for &a in &exits {
                    self.g.observe_slot(v, a, self.cfg.precision_deg);
                }
                if let Some(en) = entry {
                    self.g.observe_slot(v, en, self.cfg.precision_deg);
                }
                v
            }
        };
        let v = self.g.find(v);
        if obs.base_seen {
            self.last_base_ns = Some(obs.time_ns);
        }
        self.at = Some(v);
        self.at_odom = odom;
        self.leg = None;
        let d = self.decide(obs.seq, obs.time_ns);
        self.owe(obs.seq, d)
    }

    /// Vision could not find the exit it was sent to at crossing `seq`: the
    /// exit is removed and a new decision made for the same crossing.
    pub fn on_exit_unavailable(&mut self, seq: u64, azimuth_deg: f64) -> Decision {
        match self.last {
            Some((s, Decision::Exit { azimuth_deg: a, .. }))
                if s == seq && azimuth_diff_deg(a, azimuth_deg).abs() < 1e-6 =>
            {
                self.leg = None;
                let Some(v) = self.at else {
                    return Decision::Complete { seq };
                };
                let explored = self
                    .g
                    .slot_near(v, a, self.cfg.precision_deg)
                    .is_some_and(|k| self.g.v[v].slots[k].to.is_some());
                let d = if explored {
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
        depth: u32,
    ) -> usize {
        let tol = self.cfg.precision_deg;
        let u = self.g.find(leg.from);
        let length = leg.length_m + dist(odom, self.at_odom);
        let disp = [odom[0] - leg.odom_m[0], odom[1] - leg.odom_m[1]];
        let est = [self.g.v[u].pos[0] + disp[0], self.g.v[u].pos[1] + disp[1]];
        let slot = self.g.slot_near(u, leg.azimuth_deg, tol);
        let known = slot.and_then(|k| self.g.v[u].slots[k].to.map(|t| self.g.find(t)));
        let v = match known {
            Some(t)
                if self.cfg.strategy == StrategyKind::Paper
                    || self.consistent(t, est, length, exits, entry, base_seen) =>
            {
                if self.cfg.strategy == StrategyKind::Default {
                    self.vote(t, exits, entry);
                }
                t
            }
            Some(t) => {
                // The arrival does not look like `t`: most likely vision missed
                // `t` and drove straight through it. Continue from `t`.
                let through = if depth < 2 {
                    self.straight_slot(t, u)
                } else {
                    None
                };
                match through {
                    Some(k) => {
                        let az = self.g.v[t].slots[k].azimuth_deg;
                        let tpos = self.g.v[t].pos;
                        let sub = Leg {
                            from: t,
                            azimuth_deg: az,
                            odom_m: [odom[0] - (est[0] - tpos[0]), odom[1] - (est[1] - tpos[1])],
                            length_m: 0.0,
                        };
                        let saved = self.at_odom;
                        self.at_odom = sub.odom_m;
                        let r = self.arrive(sub, exits, entry, odom, base_seen, depth + 1);
                        self.at_odom = saved;
                        r
                    }
                    None => t,
                }
            }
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
                            });
                            self.g.v[v].slots.len() - 1
                        }
                    };
                    self.g.v[v].slots[back].to = Some(u);
                    self.g.v[v].slots[back].length_m = Some(length);
                }
                if self.cfg.strategy == StrategyKind::Default && !base_seen {
                    self.try_close(v);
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
        if self.cfg.strategy == StrategyKind::Default && !self.g.v[v].base {
            self.try_close(v);
            v = self.g.find(v);
        }
        v
    }

    /// Whether an observation agrees with the predicted vertex `t`.
    fn consistent(
        &self,
        t: usize,
        est: [f64; 2],
        length: f64,
        exits: &[f64],
        entry: Option<f64>,
        base_seen: bool,
    ) -> bool {
        let vt = &self.g.v[t];
        if vt.base && !base_seen {
            return false;
        }
        let gate = self.cfg.r_min_m + self.cfg.drift_frac * length;
        if dist(vt.pos, est) > gate {
            return false;
        }
        let mut seen: Vec<f64> = exits.to_vec();
        seen.extend(entry);
        let extra = seen
            .iter()
            .filter(|a| self.g.slot_near(t, **a, self.cfg.precision_deg).is_none())
            .count();
        let missing = vt
            .slots
            .iter()
            .filter(|s| {
                !seen
                    .iter()
                    .any(|a| azimuth_diff_deg(*a, s.azimuth_deg).abs() < self.cfg.precision_deg)
            })
            .count();
        extra + missing <= 2
    }

    /// Adds the exits seen on a repeated visit (wrong exit counts get voted).
    fn vote(&mut self, t: usize, exits: &[f64], entry: Option<f64>) {
        for &a in exits.iter().chain(entry.iter()) {
            self.g.observe_slot(t, a, self.cfg.precision_deg);
        }
    }

    /// The slot of `t` straight on for a robot that entered `t` from `u`.
    fn straight_slot(&self, t: usize, u: usize) -> Option<usize> {
        let back = self.g.v[t]
            .slots
            .iter()
            .position(|s| s.to.map(|x| self.g.find(x)) == Some(u))?;
        let opp = self.g.v[t].slots[back].azimuth_deg + 180.0;
        let mut best: Option<(f64, usize)> = None;
        for (k, s) in self.g.v[t].slots.iter().enumerate() {
            let d = azimuth_diff_deg(s.azimuth_deg, opp).abs();
            if k != back && d < 45.0 && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, k));
            }
        }
        best.map(|(_, k)| k)
    }

    /// Default strategy: merge `v` with the one vertex it is consistently
    /// the same place as (checked merge on a copy), if unambiguous.
    fn try_close(&mut self, v: usize) {
        let check = MergeCheck {
            precision_deg: self.cfg.precision_deg,
            r_min_m: self.cfg.r_min_m,
            drift_frac: self.cfg.drift_frac,
            max_slot_mismatch: self.cfg.max_slot_mismatch,
        };
        let mut cands: Vec<(f64, usize, Graph)> = Vec::new();
        for w in self.g.alive().collect::<Vec<_>>() {
            if w == v || self.g.v[w].base {
                continue;
            }
            let mut trial = self.g.clone();
            match trial.merge(v, w, Some((&check, &self.g)), self.cfg.precision_deg) {
                Ok(cost) => cands.push((cost, w, trial)),
                Err(_) => {
                    // Maybe vision missed the crossing we just left, earlier,
                    // on the edge of `w` we arrived by: split that edge first.
                    if let Some(split) = self.split_for_miss(v, w) {
                        let mut trial = split.clone();
                        if let Ok(cost) =
                            trial.merge(v, w, Some((&check, &split)), self.cfg.precision_deg)
                        {
                            cands.push((cost + 0.5, w, trial));
                        }
                    }
                }
            }
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut it = cands.into_iter();
        let Some((best, _, graph)) = it.next() else {
            return;
        };
        if let Some((second, _, _)) = it.next() {
            if second < best * self.cfg.ambiguity_ratio + 0.05 {
                return;
            }
        }
        self.g = graph;
        self.closures += 1;
    }

    /// The map with the edge of `w` that fresh vertex `v` entered by split
    /// at `x` (the vertex `v` was reached from), as if vision had driven
    /// through `x` unreported when that edge was explored.
    fn split_for_miss(&self, v: usize, w: usize) -> Option<Graph> {
        let tol = self.cfg.precision_deg;
        let vv = &self.g.v[v];
        let explored: Vec<&crate::model::Slot> =
            vv.slots.iter().filter(|s| s.to.is_some()).collect();
        let [entry] = explored.as_slice() else {
            return None;
        };
        let x = self.g.find(entry.to?);
        let ks = self.g.slot_near(w, entry.azimuth_deg, tol)?;
        let y = self.g.find(self.g.v[w].slots[ks].to?);
        if y == x || y == w || x == w {
            return None;
        }
        let len_wy = self.g.v[w].slots[ks].length_m.unwrap_or(f64::INFINITY);
        let k_xv = self.g.v[x].slots.iter().position(|s| s.to == Some(v))?;
        let opp = self.g.v[x].slots[k_xv].azimuth_deg + 180.0;
        let k2 = (0..self.g.v[x].slots.len()).find(|&k| {
            k != k_xv
                && self.g.v[x].slots[k].to.is_none()
                && azimuth_diff_deg(self.g.v[x].slots[k].azimuth_deg, opp).abs() < 45.0
        })?;
        let (pw, px, py) = (self.g.v[w].pos, self.g.v[x].pos, self.g.v[y].pos);
        if dist(pw, px) + dist(px, py) > 1.3 * len_wy + self.cfg.r_min_m {
            return None;
        }
        let ky = (0..self.g.v[y].slots.len())
            .filter(|&k| self.g.v[y].slots[k].to.map(|t| self.g.find(t)) == Some(w))
            .min_by(|&a, &b| {
                let la = (self.g.v[y].slots[a].length_m.unwrap_or(0.0) - len_wy).abs();
                let lb = (self.g.v[y].slots[b].length_m.unwrap_or(0.0) - len_wy).abs();
                la.total_cmp(&lb)
            })?;
        let mut g = self.g.clone();
        g.v[w].slots[ks].to = Some(x);
        g.v[w].slots[ks].length_m = Some(dist(pw, px));
        g.v[x].slots[k2].to = Some(y);
        g.v[x].slots[k2].length_m = Some(dist(px, py));
        g.v[y].slots[ky].to = Some(x);
        g.v[y].slots[ky].length_m = Some(dist(px, py));
        Some(g)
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
        match g.route_to(at, |x| {
            g.v[x].alive && g.v[x].slots.iter().any(|s| s.to.is_none())
        }) {
            Some((k, _)) => Decision::Exit {
                seq,
                azimuth_deg: self.g.v[at].slots[k].azimuth_deg,
            },
            None => {
                // Terminal condition: no vertex has an unexplored exit.
                self.complete = self.g.total_unexplored() == 0;
                Decision::Complete { seq }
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
