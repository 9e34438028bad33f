//! Legs linked checked against the map geometry: through missed
//! crossings, contradicted guesses undone, edges split at a crossing found
//! on them.

use super::MetricMap;
use crate::model::{Graph, SlotId, VertexId};
use crate::strategy::dist;

impl MetricMap<'_> {
    /// How far `x` is off the straight way from `a` to `b` (metres of detour).
    fn detour(&self, a: VertexId, x: VertexId, b: VertexId) -> f64 {
        let (pa, px, pb) = (self.g[a].pos, self.g[x].pos, self.g[b].pos);
        dist(pa, px) + dist(px, pb) - dist(pa, pb)
    }

    /// Whether `x` lies between `a` and `b` (a crossing driven through).
    fn between(&self, a: VertexId, x: VertexId, b: VertexId) -> bool {
        let (pa, px, pb) = (self.g[a].pos, self.g[x].pos, self.g[b].pos);
        let dab = dist(pa, pb);
        let near = 0.2 * dab;
        dist(pa, px) > near
            && dist(px, pb) > near
            && self.detour(a, x, b) < self.cfg.r_min_m * 0.4 + 0.12 * dab
    }

    /// The known vertices a leg from `u.ku` into `v.kv` passed unreported,
    /// nearest `u` first: between the two, with a slot toward each, which
    /// the leg's exits point at.
    fn passed(&self, u: VertexId, ku: SlotId, v: VertexId, kv: Option<SlotId>) -> Vec<VertexId> {
        let mut via: Vec<VertexId> = self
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
            let pu = self.g[u].pos;
            dist(pu, self.g[a].pos).total_cmp(&dist(pu, self.g[b].pos))
        });
        via
    }

    /// Links the leg that left `u` by slot `ku` and entered `v` by slot
    /// `kv` (`measured` apart, in `duration_s`), through the known
    /// vertices it must have passed unreported. A leg whose exits do not
    /// point at each other is linked when it is a curved path, else left
    /// unlinked the first time (the exit stays unexplored and is driven
    /// again; [`Self::refuse_unfit`]).
    pub(super) fn connect(
        &mut self,
        u: VertexId,
        ku: SlotId,
        v: VertexId,
        kv: Option<SlotId>,
        measured: [f64; 2],
        duration_s: Option<f64>,
    ) {
        if u == v {
            return;
        }
        let via = self.passed(u, ku, v, kv);
        self.g.missed_found += via.len() as u32;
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
            if last == 1 && fits {
                self.record_pace(measured, duration_s);
            }
            if last == 1
                && !fits
                && self.g[p].slots[kp].to.is_none()
                && self.refuse_unfit(p, kp, q, kq, measured, duration_s)
            {
                continue;
            }
            self.link(p, kp, q, kq, (last == 1).then_some(measured));
        }
    }

    /// Sets `p.kp -> q` and `q.kq -> p` unless either already leads
    /// elsewhere. When only `q.kq` does (the leg contradicts the map: one
    /// of its ends was placed wrongly), `p.kp` stays unexplored and is
    /// driven again once; the second contradiction records it one way, so
    /// that no exit is driven for ever (before: runs that never ended).
    pub(super) fn link(
        &mut self,
        p: VertexId,
        kp: SlotId,
        q: VertexId,
        kq: Option<SlotId>,
        measured: Option<[f64; 2]>,
    ) {
        fn free(g: &Graph, x: VertexId, k: SlotId, y: VertexId) -> bool {
            g[x].slots[k].to.is_none_or(|t| g.find(t) == y)
        }
        if !free(self.g, p, kp, q) {
            return;
        }
        if let Some(k) = kq.filter(|&k| !free(self.g, q, k, p)) {
            self.unguess(p, kp, q, k, measured.is_some());
        }
        let len = dist(self.g[p].pos, self.g[q].pos);
        if kq.is_some_and(|k| !free(self.g, q, k, p)) {
            let s = &mut self.g[p].slots[kp];
            s.suspect += 1;
            if s.suspect >= 2 {
                s.to = Some(q);
                s.length_m.get_or_insert(len);
            }
            return;
        }
        let s = &mut self.g[p].slots[kp];
        s.to = Some(q);
        s.traversals += 1;
        s.through = measured.is_none() && s.delta_n == 0;
        s.length_m.get_or_insert(len);
        if let Some(d) = measured {
            s.measure(d);
        }
        if let Some(k) = kq {
            let s = &mut self.g[q].slots[k];
            s.to = Some(p);
            s.traversals += 1;
            s.through = measured.is_none() && s.delta_n == 0;
            s.length_m.get_or_insert(len);
            if let Some(d) = measured {
                s.measure([-d[0], -d[1]]);
            }
        }
    }

    /// A leg driven from `p` by slot `kp` entered `q` by slot `kq`, which
    /// leads elsewhere only by an inferred link (`Slot::through`): a leg
    /// that passed a known crossing unreported is linked through it by the
    /// exits nearest its bearing, and vision may have shown two exits as
    /// one there (seen on a generated network with 2% missed crossings,
    /// issue 13: the inference took an exit 36 degrees off, and the next
    /// leg in by that exit from another crossing made a false closure).
    /// When this leg was measured and points along both slots, the inferred
    /// link is undone at both of its ends (the other end's exit is driven
    /// again) and `q.kq` is free for the leg.
    fn unguess(&mut self, p: VertexId, kp: SlotId, q: VertexId, kq: SlotId, measured: bool) {
        let s = &self.g[q].slots[kq];
        if !measured || !s.through || !self.points_at(p, kp, q) || !self.points_at(q, kq, p) {
            return;
        }
        let Some(t) = s.to.map(|t| self.g.find(t)) else {
            return;
        };
        self.g[q].slots[kq].unlink();
        for j in self.g[t].slots.ids() {
            let st = &self.g[t].slots[j];
            if st.through && st.to.map(|x| self.g.find(x)) == Some(q) {
                self.g[t].slots[j].unlink();
            }
        }
    }

    /// A leg driven out along a known edge `u.ku -> t` arrived at a new
    /// crossing `v` nearer than `t`, entering by a slot `kv` that points
    /// back at `u`, with a free slot pointing on at `t`, where `t`'s end of
    /// the edge points back at `v`: the edge was recorded by a leg that
    /// drove through `v` unreported. The edge is split: `u.ku` is left free
    /// for this leg and `v` is linked on to `t` (an inferred link, undone
    /// by a measured leg that contradicts it). [`Self::split_through`]
    /// does this for a vertex that lies near the straight line between the
    /// two ends; this one also holds where the path bends at `v` (seen on a
    /// generated tree with 2% missed crossings, issue 13: a corridor
    /// crossing bending 80 degrees was driven through unreported, found
    /// 5.4 m off the straight line by the next leg along the edge, and left
    /// unlinked; the map split into two parts and the run never ended).
    pub(super) fn found_on_edge(
        &mut self,
        u: VertexId,
        ku: SlotId,
        v: VertexId,
        kv: SlotId,
        measured: [f64; 2],
    ) {
        let Some(t) = self.g[u].slots[ku].to.map(|t| self.g.find(t)) else {
            return;
        };
        let (pu, pv, pt) = (self.g[u].pos, self.g[v].pos, self.g[t].pos);
        if t == u || t == v || dist(pu, pv) >= dist(pu, pt) || !self.points_at(v, kv, u) {
            return;
        }
        let Some(kt) = self.g[t].slots.ids().find(|&k| {
            self.g[t].slots[k].to.map(|x| self.g.find(x)) == Some(u) && self.points_at(t, k, v)
        }) else {
            return;
        };
        let Some(kvt) = self.slot_toward(v, t).filter(|&k| k != kv) else {
            return;
        };
        let whole = self.g[u].slots[ku].delta_m;
        self.g.missed_found += 1;
        self.g[u].slots[ku].unlink();
        self.g[t].slots[kt].unlink();
        self.link(v, kvt, t, Some(kt), None);
        if let Some(d) = whole {
            // The rest of the edge's measured displacement is `v`'s part of
            // it: the loop the edge closed stays closed for the relaxation
            // (without it the loop opened, the relaxation moved the vertex
            // the robot was at by 5 m, and the next arrival was placed at
            // the wrong neighbour: seen on a generated ring-60).
            let rest = [d[0] - measured[0], d[1] - measured[1]];
            self.g[v].slots[kvt].measure(rest);
            self.g[t].slots[kt].measure([-rest[0], -rest[1]]);
        }
    }

    /// A vertex `x` found between the two ends of a known edge splits it:
    /// vision drove through `x` unreported when that edge was recorded.
    pub(super) fn split_through(&mut self, x: VertexId) {
        for _ in 0..4 {
            let mut found = None;
            'search: for a in self.g.alive() {
                if a == x {
                    continue;
                }
                for (ka, s) in self.g[a].slots.enumerate() {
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
                        || self.g[x].slots[ka2].to.is_some()
                        || self.g[x].slots[kb2].to.is_some()
                    {
                        continue;
                    }
                    let Some(kb) = self.g[b]
                        .slots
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
            self.g.missed_found += 1;
            self.g[a].slots[ka].unlink();
            self.g[b].slots[kb].unlink();
            self.link(a, ka, x, Some(xa), None);
            self.link(x, xb, b, Some(kb), None);
        }
    }
}
