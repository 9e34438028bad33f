//! The explorer: the walk every strategy shares over the [`Graph`] — where
//! the robot is, the decision it owes, the exits vision reported
//! unavailable, the bounds on repeated reports, the terminal condition —
//! driving one [`Strategy`].

use crate::model::Graph;
use crate::strategy::{dist, AnyStrategy, ExplorerConfig, Leg, Report, Strategy};
use crate::{CrossingObs, Decision, ExplorerError, ExplorerErrorKind, Progress};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vtm_geom::geometry::{azimuth_diff_deg, wrap_deg};
use vtm_geom::map::TopoMap;

/// Version tag of [`Explorer::to_state_json`] (2: the strategy and its
/// configuration apart from the walk).
pub const STATE_FORMAT: &str = "vtm-explorer-state/2";

/// Consecutive reports at one place with nothing new before the run is given up.
pub const MAX_REPEATS: u32 = 6;
/// The only way out of a crossing reported unavailable is tried again at most this often.
pub const MAX_ONLY_WAY_RETRIES: usize = 2;
/// Decisions in a row that head for an unexplored exit elsewhere (a route,
/// or a random drive when none is reachable) without ever arriving at one:
/// after `ROUTE_LEGS_PER_VERTEX` per known vertex plus `ROUTE_LEGS_MIN` the
/// map no longer matches the paths driven and the run ends with a failure
/// (before: runs that routed for ever, 2000 reports in the graph simulator).
pub const ROUTE_LEGS_PER_VERTEX: u32 = 4;
pub const ROUTE_LEGS_MIN: u32 = 20;
/// Arrivals closer than this to the previous one (dead-reckoned, m) are "the same place".
pub const SAME_PLACE_M: f64 = 0.5;

/// The explorer: its strategy and the walk (the map, the robot's place in
/// it, the seeded RNG and the decision it owes). Serialisable as a whole
/// (see [`Explorer::to_state_json`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Explorer {
    format: String,
    strategy: AnyStrategy,
    walk: Walk,
}

/// What every strategy shares: the map and the robot's place in it.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Walk {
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
    /// Loop closures taken and base merges.
    closures: u64,
    base_merges: u64,
    /// Exits vision reported unavailable at the current crossing since it
    /// arrived there (none of them is answered again, but the only way out).
    unavailable: Vec<f64>,
    /// Consecutive reports at the same place: unavailable exits at the
    /// current crossing, or arrivals within [`SAME_PLACE_M`] of the last.
    repeats: u32,
    /// Why the exploration was given up (see [`Explorer::failure`]).
    failed: Option<String>,
    /// Decisions in a row that head elsewhere for an unexplored exit (see
    /// [`ROUTE_LEGS_PER_VERTEX`]).
    #[serde(default)]
    routing: u32,
    /// The way in of the report that placed the robot at `at` (refutations
    /// made there record it, see [`Graph::refute`]).
    #[serde(default)]
    at_entry: Option<f64>,
    /// The robot is at a dead end short of `at` (see [`crate::strategy::Placed::short_of_m`]):
    /// the way back is its only way out.
    #[serde(default)]
    short_of: bool,
}

impl Explorer {
    pub fn new(cfg: ExplorerConfig, seed: u64) -> Self {
        Explorer {
            format: STATE_FORMAT.to_string(),
            strategy: AnyStrategy::new(cfg),
            walk: Walk {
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
                unavailable: Vec::new(),
                repeats: 0,
                failed: None,
                routing: 0,
                at_entry: None,
                short_of: false,
            },
        }
    }

    /// Set when the exploration was given up: the same crossing reported
    /// again and again with nothing new (a livelock between vision and the
    /// explorer). The decision then is `Complete`; the map is what it was.
    pub fn failure(&self) -> Option<&str> {
        self.walk.failed.as_deref()
    }

    /// The strategy and its tunables.
    pub fn config(&self) -> ExplorerConfig {
        self.strategy.get().config()
    }

    /// The current map in `vtm-map/1` form. Not `complete` when the
    /// exploration was given up ([`Explorer::failure`]): exits may be left
    /// unexplored.
    pub fn map(&self) -> TopoMap {
        let s = self.strategy.get();
        let g = &self.walk.g;
        let complete = self.walk.complete && self.walk.failed.is_none();
        let mut map = g.to_map(complete, &s.doubts(g));
        map.confidence = s.confidence(g);
        map
    }

    /// The vertex the robot is at (the explorer's internal id, as in its
    /// state; for diagnosis), if any.
    pub fn at_vertex(&self) -> Option<usize> {
        self.walk.at.map(|a| self.walk.g.find(a))
    }

    /// The decision owed for the last crossing, if any.
    pub fn last_decision(&self) -> Option<Decision> {
        self.walk.last.map(|(_, d)| d)
    }

    pub fn progress(&self) -> Progress {
        let w = &self.walk;
        Progress {
            vertices: w.g.alive().count(),
            unexplored_exits: w.g.total_unexplored(),
            traversals: w.traversals,
            elapsed_ns: w
                .last_time_ns
                .saturating_sub(w.first_time_ns.unwrap_or(w.last_time_ns)),
            complete: w.complete,
            closures: w.closures,
            base_merges: w.base_merges,
        }
    }

    /// The whole state as JSON (strategy, map, position, RNG state, owed decision).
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
        let (w, n) = (&e.walk, e.walk.g.v.len());
        let bad = w.g.fwd.len() != n
            || w.g.fwd.iter().any(|&f| f >= n)
            || w.at.is_some_and(|a| a >= n)
            || w.leg.is_some_and(|l| l.from >= n)
            || w.g.base.is_some_and(|b| b >= n)
            || w.g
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
        self.walk.on_crossing(self.strategy.get_mut(), obs)
    }

    /// Vision could not find the exit it was sent to at crossing `seq`: the
    /// exit is removed and a new decision made for the same crossing.
    pub fn on_exit_unavailable(&mut self, seq: u64, azimuth_deg: f64) -> Decision {
        self.walk
            .on_exit_unavailable(self.strategy.get_mut(), seq, azimuth_deg)
    }
}

impl Walk {
    fn give_up(&mut self, seq: u64, why: String) -> Decision {
        tracing::error!("exploration given up: {why}");
        self.failed = Some(why);
        self.complete = true;
        self.owe(seq, Decision::Complete { seq })
    }

    fn on_crossing(&mut self, s: &mut dyn Strategy, obs: &CrossingObs) -> Decision {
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
        self.unavailable.clear();
        let same_place = self.at.is_some()
            && obs.odom_m.iter().all(|x| x.is_finite())
            && dist(obs.odom_m, self.at_odom) < SAME_PLACE_M;
        self.repeats = if same_place { self.repeats + 1 } else { 0 };
        if self.repeats >= MAX_REPEATS {
            return self.give_up(
                obs.seq,
                format!(
                    "{} arrivals in a row at the same place ({:.1}, {:.1}) m without driving anywhere",
                    self.repeats + 1,
                    obs.odom_m[0],
                    obs.odom_m[1]
                ),
            );
        }
        let exits: Vec<f64> = obs
            .exits_deg
            .iter()
            .copied()
            .filter(|a| a.is_finite())
            .map(wrap_deg)
            .collect();
        let r = Report {
            seq: obs.seq,
            exits: &exits,
            entry: obs.entry_deg.filter(|a| a.is_finite()).map(wrap_deg),
            odom_m: if obs.odom_m.iter().all(|x| x.is_finite()) {
                obs.odom_m
            } else {
                self.at_odom
            },
            base_seen: obs.base_seen,
            time_ns: obs.time_ns,
        };
        let at_odom = self.at_odom;
        if let Some(leg) = self.leg.as_mut() {
            if let Some(azimuth_deg) = s.pass_through(leg, at_odom, &r) {
                self.at_odom = r.odom_m;
                let d = Decision::Exit {
                    seq: r.seq,
                    azimuth_deg,
                };
                return self.owe(r.seq, d);
            }
        }
        self.place(s, &r)
    }

    /// Places a crossing report in the map and decides where to go.
    fn place(&mut self, s: &mut dyn Strategy, r: &Report) -> Decision {
        s.forget_pass_through();
        let mut short_of_m = None;
        let v = match (self.at, self.leg) {
            (Some(_), Some(leg)) => {
                let travelled = leg.length_m + dist(r.odom_m, self.at_odom);
                let placed = s.arrive(&mut self.g, leg, r, travelled);
                if placed.base_merge {
                    self.base_merges += 1;
                }
                short_of_m = placed.short_of_m;
                placed.vertex
            }
            _ => {
                // The very first crossing.
                let tol = s.precision_deg();
                let v = self.g.add_vertex(r.odom_m, r.base_seen);
                for &a in r.exits {
                    self.g.observe_slot(v, a, tol, r.entry);
                }
                if let Some(en) = r.entry {
                    self.g.observe_slot(v, en, tol, r.entry);
                }
                self.g.v[v].reports = 1;
                v
            }
        };
        let v = self.g.find(v);
        if r.base_seen {
            self.last_base_ns = Some(r.time_ns);
        }
        self.at = Some(v);
        self.at_odom = r.odom_m;
        self.at_entry = r.entry;
        self.leg = None;
        self.short_of = short_of_m.is_some() && r.entry.is_some();
        if let (Some(off), Some(back)) = (short_of_m, r.entry) {
            // A dead end short of `v`: odometry from here on counts from
            // where `v` is, and the only way on is back.
            self.at_odom = [r.odom_m[0] - off[0], r.odom_m[1] - off[1]];
            let d = Decision::Exit {
                seq: r.seq,
                azimuth_deg: back,
            };
            return self.owe(r.seq, d);
        }
        let d = self.decide(s, r.seq, r.time_ns);
        self.owe(r.seq, d)
    }

    fn on_exit_unavailable(
        &mut self,
        s: &mut dyn Strategy,
        seq: u64,
        azimuth_deg: f64,
    ) -> Decision {
        let a = match self.last {
            Some((l, Decision::Exit { azimuth_deg: a, .. }))
                if l == seq && azimuth_diff_deg(a, azimuth_deg).abs() < 1e-6 =>
            {
                a
            }
            Some((_, d)) => return d,
            None => return Decision::Complete { seq },
        };
        self.repeats += 1;
        self.unavailable.push(a);
        if self.repeats >= MAX_REPEATS {
            return self.give_up(
                seq,
                format!(
                    "{} exits in a row reported unavailable at one crossing (last {a:.1} deg)",
                    self.repeats
                ),
            );
        }
        if let Some(p) = s.take_pass_through(seq) {
            // Not a spurious crossing: a real one without a way
            // straight on. Place it with the exits vision did find.
            self.leg.get_or_insert(Leg {
                from: self.at.unwrap_or(0),
                azimuth_deg: a,
                odom_m: p.odom_m,
                length_m: 0.0,
            });
            let r = Report {
                seq,
                exits: &[],
                entry: Some(p.entry_deg),
                odom_m: p.odom_m,
                base_seen: false,
                time_ns: p.time_ns,
            };
            return self.place(s, &r);
        }
        self.leg = None;
        let Some(v) = self.at else {
            return Decision::Complete { seq };
        };
        let tol = s.precision_deg();
        let explored = self
            .g
            .slot_near(v, a, tol)
            .is_some_and(|k| self.g.v[v].slots[k].to.is_some());
        let only_way = self.g.v[v].slots.len() <= 1 || self.short_of;
        let d = if explored && only_way {
            match self.retry_only_way(seq, a, tol) {
                Ok(d) => d,
                Err(gave_up) => return gave_up,
            }
        } else {
            if !explored {
                self.g.refute(v, a, tol, self.at_entry);
            }
            match self.decide_avoiding_unavailable(s, seq, v, tol) {
                Ok(d) => d,
                Err(gave_up) => return gave_up,
            }
        };
        self.owe(seq, d)
    }

    /// The only way out (e.g. back from a dead end) cannot be missing: it
    /// was just driven. Vision lost the path; try again, a bounded number
    /// of times (`Err`: given up).
    fn retry_only_way(&mut self, seq: u64, a: f64, tol: f64) -> Result<Decision, Decision> {
        let tries = self
            .unavailable
            .iter()
            .filter(|u| azimuth_diff_deg(**u, a).abs() <= tol)
            .count();
        if tries > MAX_ONLY_WAY_RETRIES {
            return Err(self.give_up(
                seq,
                format!("the only way out, {a:.1} deg, reported unavailable {tries} times"),
            ));
        }
        tracing::warn!(
            azimuth = a,
            tries,
            "the only way out reported unavailable: trying it again"
        );
        Ok(Decision::Exit {
            seq,
            azimuth_deg: a,
        })
    }

    /// Known exits vision did not find at `v` are not the map's fault (the
    /// robot may not be where the map says): they stay in the map, but
    /// vision is not sent to any of them again from this crossing (`Err`:
    /// given up, every way out was reported unavailable).
    fn decide_avoiding_unavailable(
        &mut self,
        s: &mut dyn Strategy,
        seq: u64,
        v: usize,
        tol: f64,
    ) -> Result<Decision, Decision> {
        let saved = self.g.clone();
        let mut skipped = false;
        for u in self.unavailable.clone() {
            if let Some(k) = self.g.slot_near(v, u, tol) {
                self.g.v[v].slots.remove(k);
                skipped = true;
            }
        }
        let d = self.decide(s, seq, self.last_time_ns);
        if skipped {
            self.g = saved;
            // Complete only because known exits were skipped (a run given
            // up inside `decide` keeps its own reason).
            if matches!(d, Decision::Complete { .. }) && self.failed.is_none() {
                self.complete = false;
                return Err(self.give_up(
                    seq,
                    format!(
                        "every way out of the crossing reported unavailable ({:?} deg)",
                        self.unavailable
                            .iter()
                            .map(|u| u.round())
                            .collect::<Vec<_>>()
                    ),
                ));
            }
        }
        Ok(d)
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

    /// Seconds since the base was last seen (or since the first report).
    fn since_base_s(&self, time_ns: u64) -> f64 {
        self.last_base_ns
            .or(self.first_time_ns)
            .map(|t| time_ns.saturating_sub(t) as f64 * 1e-9)
            .unwrap_or(0.0)
    }

    /// The greedy search: an unexplored exit here (the strategy chooses),
    /// else the way to the nearest vertex with one (fewest hops, then
    /// fewest metres), else what the strategy does when none is reachable,
    /// else complete when nothing is unexplored, else the last exit again.
    fn decide(&mut self, s: &mut dyn Strategy, seq: u64, time_ns: u64) -> Decision {
        let Some(at) = self.at.map(|a| self.g.find(a)) else {
            return Decision::Complete { seq };
        };
        self.at = Some(at);
        let exit = |g: &Graph, k: usize| Decision::Exit {
            seq,
            azimuth_deg: g.v[at].slots[k].azimuth_deg,
        };
        let open = self.g.unexplored(at);
        if !open.is_empty() {
            self.routing = 0;
            let since = self.since_base_s(time_ns);
            let k = s.choose(&self.g, &mut self.rng, at, &open, self.at_entry, since);
            return exit(&self.g, k);
        }
        let g = &self.g;
        let open_at = |x: usize| g.v[x].alive && g.v[x].slots.iter().any(|s| s.to.is_none());
        let route = g.route_to(at, open_at).or_else(|| s.verify_route(g, at));
        if route.is_none() && self.g.total_unexplored() == 0 {
            // Terminal condition: no vertex has an unexplored exit.
            self.complete = true;
            return Decision::Complete { seq };
        }
        // Heading elsewhere for an unexplored exit: bounded.
        self.routing += 1;
        let bound = ROUTE_LEGS_MIN + ROUTE_LEGS_PER_VERTEX * self.g.alive().count() as u32;
        if self.routing > bound {
            let why = format!(
                "{} decisions in a row headed for one of the {} unexplored exits without reaching \
                 one (bound {bound}): the map no longer matches the paths driven",
                self.routing - 1,
                self.g.total_unexplored()
            );
            return self.give_up(seq, why);
        }
        if let Some((k, _)) = route {
            return exit(&self.g, k);
        }
        if let Some(k) = s.unreachable_exit(&self.g, &mut self.rng, at) {
            return exit(&self.g, k);
        }
        // Unexplored exits remain but none can be reached from here (this
        // vertex has no usable exit left): never claim completion; repeat
        // the last way out, or stop if none.
        match self.last {
            Some((_, Decision::Exit { azimuth_deg, .. })) => Decision::Exit { seq, azimuth_deg },
            _ => Decision::Complete { seq },
        }
    }
}

#[cfg(test)]
mod dead_end_tests {
    use super::*;
    use crate::StrategyKind;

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

    /// Issue 10's livelock: after a base restart vision reported the way
    /// back out of a dead end unavailable, the explorer answered that same
    /// azimuth, and so on 20 times a second. The only way out is now tried a
    /// bounded number of times, then the run ends with a clear failure.
    #[test]
    fn the_dead_end_livelock_of_issue_10_ends() {
        for strategy in [StrategyKind::Default, StrategyKind::Paper] {
            let mut e = Explorer::new(ExplorerConfig::new(strategy), 3);
            let Decision::Exit {
                azimuth_deg: a1, ..
            } = e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]))
            else {
                panic!("first decision");
            };
            let back = wrap_deg(a1 + 180.0);
            let far = [20.0 * a1.to_radians().sin(), 20.0 * a1.to_radians().cos()];
            let mut d = e.on_crossing(&obs(2, &[], back, far));
            let mut answers = 0;
            let ended = loop {
                match d {
                    Decision::Complete { .. } => break true,
                    Decision::Exit { azimuth_deg, .. } if answers < 1000 => {
                        answers += 1;
                        d = e.on_exit_unavailable(2, azimuth_deg);
                    }
                    Decision::Exit { .. } => break false,
                }
            };
            assert!(
                ended,
                "{strategy:?}: still answering after {answers} reports"
            );
            assert!(
                answers <= MAX_ONLY_WAY_RETRIES + 1,
                "{strategy:?}: {answers}"
            );
            let why = e.failure().expect("a failure, not a completion");
            assert!(why.contains("only way out"), "{why}");
            // The map does not claim to be complete.
            assert!(
                !e.map().complete,
                "{strategy:?}: a given-up map is not complete"
            );
            // A restarted explorer keeps the verdict.
            let e2 = Explorer::from_state_json(&e.to_state_json().unwrap()).unwrap();
            assert!(e2.failure().is_some() && e2.progress().complete);
            assert!(!e2.map().complete);
        }
    }

    /// Known exits vision cannot find at a crossing (the robot is not where
    /// the map says) are skipped, never answered again from there: two
    /// explored exits reported unavailable in turn used to alternate forever.
    #[test]
    fn an_exit_just_reported_unavailable_is_never_answered_again_there() {
        let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
        // A crossing with three exits besides the way in.
        let mut d = e.on_crossing(&obs(1, &[0.0, 90.0, 270.0], 180.0, [0.0, 0.0]));
        let mut refused: Vec<f64> = Vec::new();
        for _ in 0..20 {
            let Decision::Exit { azimuth_deg, .. } = d else {
                break;
            };
            assert!(
                refused
                    .iter()
                    .all(|r| azimuth_diff_deg(*r, azimuth_deg).abs() > 1.0),
                "answered {azimuth_deg} again after it was reported unavailable: {refused:?}"
            );
            refused.push(azimuth_deg);
            d = e.on_exit_unavailable(1, azimuth_deg);
        }
        assert!(
            matches!(d, Decision::Complete { .. }),
            "the reports did not end: {d:?}"
        );
        assert!(refused.len() <= MAX_REPEATS as usize, "{refused:?}");
    }

    /// Arrivals again and again at the same place with nothing new end the run.
    #[test]
    fn the_same_arrival_over_and_over_ends_the_run() {
        let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
        let mut d = e.on_crossing(&obs(1, &[0.0, 90.0], 180.0, [0.0, 0.0]));
        let mut n = 1;
        while let Decision::Exit { .. } = d {
            n += 1;
            assert!(n < 100, "never ends");
            d = e.on_crossing(&obs(n, &[], 45.0, [0.1, 0.0]));
        }
        assert!(
            e.failure().is_some_and(|w| w.contains("same place")),
            "{:?}",
            e.failure()
        );
    }

    /// Recorded from the real vision on a held-out generated lattice
    /// (issue 13, `gen-lattice-40-s5` seed 1, reports 26, 38, 74-76): a
    /// five-exit crossing W known from an earlier report, the robot leaves
    /// U by its exit at 44.6 degrees toward W and vision loses the path
    /// 4.7 m short of W, reporting a dead end with the way in at 213.1
    /// (W's unexplored exit back to U is at 211.2). Before, the dead end
    /// was a 41st vertex for 40 crossings. It is W: the edge is linked, the
    /// robot drives back, no vertex is added, and the next arrival at U is U.
    #[test]
    fn a_dead_end_short_of_a_known_crossing_is_that_crossing() {
        use crate::model::Graph;
        let mut g = Graph::default();
        let mut vertex =
            |pos: [f64; 2], slots: &[(f64, Option<usize>)]| g.test_vertex(pos, slots, 2);
        // U's and W's other neighbours (far away; only their ids matter).
        let n: Vec<usize> = (0..6)
            .map(|i| vertex([100.0 + 20.0 * i as f64, 100.0], &[(0.0, None)]))
            .collect();
        let u = vertex(
            [-39.3, 24.6],
            &[
                (51.0, None),
                (89.0, Some(n[0])),
                (149.0, Some(n[1])),
                (268.0, Some(n[2])),
                (331.0, Some(n[3])),
            ],
        );
        let w = vertex(
            [-31.0, 38.7],
            &[
                (20.0, None),
                (86.9, Some(n[4])),
                (211.2, None),
                (271.3, Some(n[5])),
                (330.5, None),
            ],
        );
        let vertices = g.alive().count();
        let mut e = Explorer::new(ExplorerConfig::new(StrategyKind::Default), 5);
        e.walk.g = g;
        e.walk.at = Some(u);
        e.walk.at_odom = [-39.86, 24.99];
        e.walk.last = Some((
            74,
            Decision::Exit {
                seq: 74,
                azimuth_deg: 44.6,
            },
        ));
        e.walk.leg = Some(Leg {
            from: u,
            azimuth_deg: 44.6,
            odom_m: [-39.86, 24.99],
            length_m: 0.0,
        });
        let d = e.on_crossing(&obs(75, &[], 213.1, [-33.38, 34.29]));
        assert!(
            matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 213.1).abs() < 1e-9),
            "{d:?}"
        );
        assert_eq!(e.at_vertex(), Some(w));
        let g = &e.walk.g;
        assert_eq!(g.alive().count(), vertices, "a vertex was added");
        let ku = g.slot_near(u, 44.6, 20.0).unwrap();
        let kw = g.slot_near(w, 213.1, 20.0).unwrap();
        assert_eq!(
            (g.v[u].slots[ku].to, g.v[w].slots[kw].to),
            (Some(w), Some(u))
        );
        // W itself is not moved to the dead end, nor counted as reported.
        assert_eq!((g.v[w].pos, g.v[w].reports), ([-31.0, 38.7], 2));
        // The way back is its only way out: retried, not replaced by
        // W's other exits (which the robot, short of W, cannot see).
        let d = e.on_exit_unavailable(75, 213.1);
        assert!(
            matches!(d, Decision::Exit { azimuth_deg, .. } if (azimuth_deg - 213.1).abs() < 1e-9),
            "{d:?}"
        );
        // Back at U (report 76): U, along the edge just linked.
        let d = e.on_crossing(&obs(
            76,
            &[80.6, 142.9, 270.4, 337.5],
            33.8,
            [-39.17, 25.68],
        ));
        assert!(matches!(d, Decision::Exit { .. }), "{d:?}");
        assert_eq!(e.at_vertex(), Some(u));
        assert_eq!(e.walk.g.alive().count(), vertices, "a vertex was added");
        // And the state survives a restart.
        let e2 = Explorer::from_state_json(&e.to_state_json().unwrap()).unwrap();
        assert_eq!(e2.at_vertex(), Some(u));
    }
}
