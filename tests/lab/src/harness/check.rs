//! A closed-loop run judged against the world: every report compared with
//! the true crossing ([`ReportCheck`]), the run's summary ([`HarnessReport`]),
//! and the harness's own ground-truth route planning.

use std::collections::{HashSet, VecDeque};
use vtm_vision::CrossingReport;
use vtm_world::geometry::{azimuth_diff_deg, Pose2};
use vtm_world::World;

/// One report compared with the world.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportCheck {
    pub time_s: f64,
    /// The robot's true position when reporting, `[east, north]` m.
    pub position_m: [f64; 2],
    /// The true crossing (None: a false crossing, no crossing near).
    pub crossing: Option<usize>,
    /// Distance of the robot from the true centre when reporting, m.
    pub centre_error_m: f64,
    pub reported: Vec<f64>,
    pub truth: Vec<f64>,
    /// Absolute azimuth errors of the matched exits, degrees.
    pub errors_deg: Vec<f64>,
    pub missing: usize,
    pub extra: usize,
    pub entry_error_deg: f64,
    pub dead_end_ok: bool,
    pub base_ok: bool,
    pub unavailable: bool,
    /// Frames analysed / frames with a crossing-centre estimate.
    pub frames: u32,
    pub centre_frames: u32,
    /// The reported dead-reckoned position against the true crossing centre
    /// relative to the start position, m (NaN for a false crossing).
    pub dr_error_m: f64,
}

/// The summary of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HarnessReport {
    pub world: String,
    pub sim_time_s: f64,
    pub frames: u64,
    /// Crossing arrivals (the robot within 1 m of a true centre, from a path).
    pub visits: usize,
    /// Arrivals that produced a report.
    pub recognised: usize,
    /// Every arrival in order: (crossing, whether it produced a report).
    pub arrivals: Vec<(usize, bool)>,
    pub false_reports: usize,
    pub checks: Vec<ReportCheck>,
    /// (crossing, path) departures taken / all such pairs.
    pub exits_taken: usize,
    pub exits_total: usize,
    /// The robot left the paths (run aborted).
    pub lost: Option<String>,
    /// For every turn at a crossing: the true heading's distance from the
    /// chosen azimuth when GeNav ended the turn (started departing), degrees.
    pub turn_errors_deg: Vec<f64>,
    /// The most reversals of the commanded turn direction within one turn.
    pub max_turn_reversals: u32,
    /// Searches for a lost path GeNav started.
    pub searches: u64,
    /// GeNav restarts from its saved state (see [`HarnessOptions::restart_every_frames`]).
    pub restarts: u32,
    /// Odometry restarts at zero.
    pub odom_resets: u32,
    /// The robot's true track, `(time s, [east, north] m)` per frame, when
    /// [`super::HarnessOptions::record_track`] asks for it.
    pub track: Vec<(f64, [f64; 2])>,
    /// GeNav's segmentation quality of every frame (`vtm_vision::quality`).
    pub quality: Vec<f32>,
    /// Stops GeNav made because it could not see (quality low), and the
    /// frames it steered in mode `behaviour::WAIT_SEE`, with the largest
    /// turn rate it commanded in them, rad/s.
    pub low_quality_stops: u64,
    pub wait_see_frames: u64,
    pub wait_see_max_turn_radps: f64,
    /// Reports GeNav flagged uncertain.
    pub uncertain_reports: usize,
}

impl HarnessReport {
    pub fn exits_matched(&self) -> usize {
        self.checks.iter().map(|c| c.errors_deg.len()).sum()
    }
    pub fn exits_within(&self, tol_deg: f64) -> usize {
        self.checks
            .iter()
            .flat_map(|c| &c.errors_deg)
            .filter(|e| **e <= tol_deg)
            .count()
    }
    pub fn exits_missing(&self) -> usize {
        self.checks.iter().map(|c| c.missing).sum()
    }
    pub fn exits_extra(&self) -> usize {
        self.checks.iter().map(|c| c.extra).sum()
    }
    pub fn max_error_deg(&self) -> f64 {
        self.checks
            .iter()
            .flat_map(|c| &c.errors_deg)
            .fold(0.0, |a, b| a.max(*b))
    }
    pub fn mean_error_deg(&self) -> f64 {
        let e: Vec<f64> = self
            .checks
            .iter()
            .flat_map(|c| c.errors_deg.iter().copied())
            .collect();
        if e.is_empty() {
            0.0
        } else {
            e.iter().sum::<f64>() / e.len() as f64
        }
    }
    pub fn dead_ends(&self, world: &World) -> (usize, usize) {
        let de: Vec<&ReportCheck> = self
            .checks
            .iter()
            .filter(|c| c.crossing.is_some_and(|k| world.degree(k) == 1))
            .collect();
        (de.iter().filter(|c| c.dead_end_ok).count(), de.len())
    }
    pub fn bases(&self, world: &World) -> (usize, usize) {
        let b: Vec<&ReportCheck> = self
            .checks
            .iter()
            .filter(|c| c.crossing == Some(world.base.crossing))
            .collect();
        (b.iter().filter(|c| c.base_ok).count(), b.len())
    }
    /// Reports at non-base crossings that claimed the base.
    pub fn base_false(&self, world: &World) -> usize {
        self.checks
            .iter()
            .filter(|c| c.crossing.is_some_and(|k| k != world.base.crossing) && !c.base_ok)
            .count()
    }
}

/// The robot comes this near a point (m) to begin a visit of it, and leaves
/// this far (m) to end it: the harness's crossing visits and [`passes`].
pub const VISIT_ENTER_M: f64 = 6.0;
pub const VISIT_LEAVE_M: f64 = 6.5;

/// One visit of the robot to a point of the world: from coming within
/// [`VISIT_ENTER_M`] of it to leaving beyond [`VISIT_LEAVE_M`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Visit {
    pub enter_s: f64,
    /// The end of the visit (the track's end if the robot never left).
    pub leave_s: f64,
    /// The robot's closest approach to the point, m.
    pub closest_m: f64,
}

impl Visit {
    /// Whether a report made at `time_s` was made during this visit.
    pub fn holds(&self, time_s: f64) -> bool {
        (self.enter_s..=self.leave_s).contains(&time_s)
    }
}

/// The visits of a recorded track ([`HarnessReport::track`]) to `point`.
pub fn visits(track: &[(f64, [f64; 2])], point: [f64; 2]) -> Vec<Visit> {
    let mut out = Vec::new();
    let mut open: Option<Visit> = None;
    for &(t, p) in track {
        let d = (p[0] - point[0]).hypot(p[1] - point[1]);
        match open.as_mut() {
            None if d < VISIT_ENTER_M => {
                open = Some(Visit {
                    enter_s: t,
                    leave_s: t,
                    closest_m: d,
                })
            }
            Some(v) if d > VISIT_LEAVE_M => {
                out.push(*v);
                open = None;
            }
            Some(v) => {
                v.leave_s = t;
                v.closest_m = v.closest_m.min(d);
            }
            None => {}
        }
    }
    out.extend(open);
    out
}

/// The path to leave `from` by to reach, in the fewest crossings, one that
/// still has an exit not taken.
pub(super) fn first_step_to_untaken(
    world: &World,
    from: usize,
    taken: &HashSet<(usize, usize)>,
) -> Option<usize> {
    let n = world.crossings.len();
    let mut first: Vec<Option<usize>> = vec![None; n];
    let mut seen = vec![false; n];
    let mut queue = VecDeque::new();
    seen[from] = true;
    queue.push_back(from);
    while let Some(c) = queue.pop_front() {
        if c != from && world.exits(c).iter().any(|e| !taken.contains(&(c, e.path))) {
            return first[c];
        }
        for e in world.exits(c) {
            if !seen[e.to] {
                seen[e.to] = true;
                first[e.to] = if c == from { Some(e.path) } else { first[c] };
                queue.push_back(e.to);
            }
        }
    }
    None
}

/// Compares one report with the world at the true pose.
pub(super) fn check_report(
    world: &World,
    pose: &Pose2,
    entry_path: usize,
    r: &CrossingReport,
    t: f64,
) -> ReportCheck {
    let p = pose.position();
    let (k, d) = world
        .crossings
        .iter()
        .enumerate()
        .map(|(i, c)| (i, (c.at - p).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, f64::INFINITY));
    let mut c = ReportCheck {
        time_s: t,
        position_m: [p.x, p.y],
        crossing: None,
        centre_error_m: d,
        reported: r.exits_azimuth_deg.clone(),
        truth: Vec::new(),
        errors_deg: Vec::new(),
        missing: 0,
        extra: 0,
        entry_error_deg: f64::NAN,
        dead_end_ok: false,
        base_ok: false,
        unavailable: r.unavailable_azimuth_deg.is_some(),
        frames: 0,
        centre_frames: 0,
        dr_error_m: f64::NAN,
    };
    if d > 1.5 {
        return c;
    }
    c.crossing = Some(k);
    let exits = world.exits(k);
    // The way back is the exit of the path the robot came by.
    let entry = exits
        .iter()
        .find(|e| e.path == entry_path)
        .map(|e| e.azimuth_deg);
    if let (Some(e), Some(re)) = (entry, r.entry_azimuth_deg) {
        c.entry_error_deg = azimuth_diff_deg(e, re).abs();
    }
    let mut truth: Vec<f64> = exits
        .iter()
        .filter(|e| Some(e.path) != Some(entry_path))
        .map(|e| e.azimuth_deg)
        .collect();
    if let Some(u) = r.unavailable_azimuth_deg {
        truth.retain(|a| azimuth_diff_deg(*a, u).abs() > 20.0);
    }
    c.truth = truth.clone();
    // Greedy matching by smallest difference, within 25 degrees.
    let mut rep: Vec<f64> = r.exits_azimuth_deg.clone();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, a) in truth.iter().enumerate() {
        for (j, b) in rep.iter().enumerate() {
            pairs.push((azimuth_diff_deg(*a, *b).abs(), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ti = vec![false; truth.len()];
    let mut rj = vec![false; rep.len()];
    for (e, i, j) in pairs {
        if e > 25.0 || ti[i] || rj[j] {
            continue;
        }
        ti[i] = true;
        rj[j] = true;
        c.errors_deg.push(e);
    }
    c.missing = ti.iter().filter(|x| !**x).count();
    c.extra = rj.iter().filter(|x| !**x).count();
    rep.clear();
    let dead = world.degree(k) == 1;
    c.dead_end_ok = dead == r.dead_end;
    c.base_ok = (k == world.base.crossing) == r.base_seen;
    c
}
