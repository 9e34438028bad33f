//! The walk's steps: an arrival placed, an exit reported unavailable, the
//! decision owed, and the bounds that end a run.

use super::*;
use crate::model::SlotId;
use crate::strategy::PassThrough;

impl Walk {
    fn give_up(&mut self, seq: u64, why: String) -> Decision {
        tracing::error!("exploration given up: {why}");
        self.failed = Some(why);
        self.failed_at = self.at.map(|a| self.g.find(a));
        self.complete = true;
        self.owe(seq, Decision::Complete { seq })
    }

    pub(super) fn on_crossing(&mut self, s: &mut AnyStrategy, obs: &CrossingObs) -> Decision {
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
            uncertain: obs.uncertain,
        };
        self.on_report(s, &r)
    }

    /// A new report, its azimuths and odometry checked: the crossing just
    /// left seen again, a report the strategy drives through, or a report
    /// placed.
    fn on_report(&mut self, s: &mut AnyStrategy, r: &Report) -> Decision {
        let at_odom = self.at_odom;
        if let Some(d) = self.repeat_of_last(s.get(), r) {
            return d;
        }
        if let Some(leg) = self.leg.as_mut() {
            let errors = s.errors_mut();
            if let Some(azimuth_deg) = errors.and_then(|e| e.pass_through(leg, at_odom, r)) {
                self.at_odom = r.odom_m;
                let d = Decision::Exit {
                    seq: r.seq,
                    azimuth_deg,
                };
                return self.owe(r.seq, d);
            }
        }
        self.place(s, r)
    }

    /// The crossing just left reported again a few metres on (vision saw
    /// it twice): within [`REPEAT_MAX_M`] of it, on a leg that has passed
    /// nothing, with the exits it has and the base as seen there. The
    /// report is driven through on the leg's way out, the map unchanged.
    fn repeat_of_last(&mut self, s: &dyn Strategy, r: &Report) -> Option<Decision> {
        let (at, leg) = (self.at?, self.leg.as_mut()?);
        let v = &self.g[self.g.find(at)];
        let tol = s.precision_deg();
        let seen: Vec<f64> = r.exits.iter().copied().chain(r.entry).collect();
        let fits = |a: &f64| {
            v.slots
                .iter()
                .any(|x| azimuth_diff_deg(x.azimuth_deg, *a).abs() < tol)
        };
        let near = dist(r.odom_m, self.at_odom) < REPEAT_MAX_M;
        let same = !seen.is_empty()
            && seen.len().abs_diff(v.slots.len()) <= 1
            && seen.iter().filter(|a| !fits(a)).count() == 0
            && r.base_seen == v.base;
        if !near || !same || leg.length_m > 0.0 || self.short_of {
            return None;
        }
        tracing::info!(
            seq = r.seq,
            vertex = at.index(),
            "the crossing just left reported again: driving on"
        );
        leg.length_m += dist(r.odom_m, self.at_odom);
        let d = Decision::Exit {
            seq: r.seq,
            azimuth_deg: leg.azimuth_deg,
        };
        self.at_odom = r.odom_m;
        self.g.spurious_found += 1;
        Some(self.owe(r.seq, d))
    }

    /// Places a crossing report in the map and decides where to go.
    fn place(&mut self, s: &mut AnyStrategy, r: &Report) -> Decision {
        if let Some(e) = s.errors_mut() {
            e.forget_pass_through();
        }
        let mut short_of_m = None;
        let v = match (self.at, self.leg) {
            (Some(_), Some(leg)) => {
                let travelled = leg.length_m + dist(r.odom_m, self.at_odom);
                let placed = s.get_mut().arrive(&mut self.g, leg, r, travelled);
                if placed.base_merge {
                    self.base_merges += 1;
                }
                short_of_m = placed.short_of_m;
                placed.vertex
            }
            _ => {
                // The very first crossing.
                let tol = s.get().precision_deg();
                let v = self.g.add_vertex(r.odom_m, r.base_seen);
                for &a in r.exits {
                    self.g.observe_slot(v, a, tol, r.entry);
                }
                if let Some(en) = r.entry {
                    self.g.observe_slot(v, en, tol, r.entry);
                }
                self.g[v].reports = 1;
                v
            }
        };
        let v = self.g.find(v);
        if r.uncertain {
            self.g[v].uncertain += 1;
        }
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
        if let Some(why) = self.stale_report() {
            return self.give_up(r.seq, why);
        }
        let d = self.decide(s, r.seq, r.time_ns);
        self.owe(r.seq, d)
    }

    /// Counts a report placed: whether the map has more explored exits
    /// than it ever had; `Some(why)` past the bound on reports without
    /// ([`STALE_MIN`]).
    fn stale_report(&mut self) -> Option<String> {
        let g = &self.g;
        let explored: usize = g
            .alive()
            .map(|v| g[v].slots.iter().filter(|s| s.to.is_some()).count())
            .sum();
        if explored as u32 > self.explored_max {
            self.explored_max = explored as u32;
            self.stale = 0;
            return None;
        }
        self.stale += 1;
        let budget = BUDGET_MIN + BUDGET_PER_VERTEX * g.alive().count() as u64;
        if self.traversals > budget {
            return Some(format!(
                "{} reports, more than the budget of {budget} for a map of {} vertices \
                 ({} exits unexplored): vision's reports no longer add up to a map",
                self.traversals,
                g.alive().count(),
                g.total_unexplored()
            ));
        }
        let bound = STALE_MIN + STALE_PER_VERTEX * g.alive().count() as u32;
        (self.stale > bound).then(|| {
            format!(
                "{} reports in a row without a new explored exit (bound {bound}, {} unexplored): \
                 vision's reports no longer add to the map",
                self.stale,
                g.total_unexplored()
            )
        })
    }

    pub(super) fn on_exit_unavailable(
        &mut self,
        s: &mut AnyStrategy,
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
        if let Some(p) = s.errors_mut().and_then(|e| e.take_pass_through(seq)) {
            return self.place_passed(s, seq, a, p);
        }
        self.leg = None;
        let Some(v) = self.at else {
            return Decision::Complete { seq };
        };
        let tol = s.get().precision_deg();
        let explored = self
            .g
            .slot_near(v, a, tol)
            .is_some_and(|k| self.g[v].slots[k].to.is_some());
        let only_way = self.g[v].slots.len() <= 1 || self.short_of;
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

    /// The way on from the pass-through `p` (report `seq`, driven through
    /// by the exit at `a`) is unavailable: not a spurious crossing but a
    /// real one without a way straight on. It is placed with the exits
    /// vision did find.
    fn place_passed(&mut self, s: &mut AnyStrategy, seq: u64, a: f64, p: PassThrough) -> Decision {
        self.leg.get_or_insert(Leg {
            from: self.at.unwrap_or(VertexId::FIRST),
            azimuth_deg: a,
            odom_m: p.odom_m,
            length_m: 0.0,
            time_ns: p.time_ns,
        });
        let r = Report {
            seq,
            exits: &[],
            entry: Some(p.entry_deg),
            odom_m: p.odom_m,
            base_seen: false,
            time_ns: p.time_ns,
            uncertain: false,
        };
        self.place(s, &r)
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
        s: &mut AnyStrategy,
        seq: u64,
        v: VertexId,
        tol: f64,
    ) -> Result<Decision, Decision> {
        let saved = self.g.clone();
        let mut skipped = false;
        for u in self.unavailable.clone() {
            if let Some(k) = self.g.slot_near(v, u, tol) {
                self.g[v].slots.remove(k);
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
                        time_ns: self.last_time_ns,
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
    fn decide(&mut self, s: &mut AnyStrategy, seq: u64, time_ns: u64) -> Decision {
        let Some(at) = self.at.map(|a| self.g.find(a)) else {
            return Decision::Complete { seq };
        };
        self.at = Some(at);
        let exit = |g: &Graph, k: SlotId| Decision::Exit {
            seq,
            azimuth_deg: g[at].slots[k].azimuth_deg,
        };
        let open = self.g.unexplored(at);
        if !open.is_empty() {
            self.routing = 0;
            let since = self.since_base_s(time_ns);
            let k = s
                .get()
                .choose(&self.g, &mut self.rng, at, &open, self.at_entry, since);
            return exit(&self.g, k);
        }
        let g = &self.g;
        let open_at = |x: VertexId| g[x].alive && g[x].slots.iter().any(|s| s.to.is_none());
        let errors = s.errors();
        let route = g
            .route_to(at, open_at)
            .or_else(|| errors?.verify_route(g, at));
        if route.is_none() && self.g.total_unexplored() == 0 {
            // Terminal condition: no vertex has an unexplored exit.
            if let Some(e) = errors {
                e.finish(&mut self.g);
            }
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
        if let Some(k) = errors.and_then(|e| e.unreachable_exit(&self.g, &mut self.rng, at)) {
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
