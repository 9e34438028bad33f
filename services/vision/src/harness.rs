//! A stepped closed loop of [`Genav`] against a simulated world, for the
//! accuracy figures: unicycle kinematics at 15 Hz driven by GeNav's
//! steering, frames rendered from the true pose by a [`FrameSource`], compass
//! = true azimuth plus seeded noise, odometry = true pose. At each crossing the
//! harness plays the explorer: it picks, in turn, exits not yet taken from that
//! crossing, and compares every report with the world ([`World::exits`]).
//!
//! [`GtRenderer`] is a small ground-truth renderer (flat colours, texture and
//! sensor noise) for tests that must not depend on the real renderer; the
//! `accuracy` example plugs in `vtm_render` as well.

use nalgebra::Vector2;
use std::collections::HashSet;
use vtm_world::geometry::{azimuth_diff_deg, yaw_to_azimuth, Pose2};
use vtm_world::{CameraModel, Surface, World};

use crate::config::VisionConfig;
use crate::crossing::OdomPose;
use crate::genav::{Decision, Genav, StepInput};

/// Renders the camera frame seen from a true pose.
pub trait FrameSource {
    /// Writes a `width * height * 3` RGB8 frame for `pose` into `out`.
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]);
}

#[inline]
fn hash(a: u32, b: u32, c: u32) -> u32 {
    let mut h =
        a.wrapping_mul(0x9E37_79B1) ^ b.wrapping_mul(0x85EB_CA77) ^ c.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^ (h >> 15)
}

/// A ground-truth renderer: the world's surface classes rasterised at 4 cm,
/// drawn through the camera model with per-cell texture and per-frame noise.
pub struct GtRenderer {
    lo: Vector2<f64>,
    cell: f64,
    nx: usize,
    ny: usize,
    raster: Vec<u8>,
    /// Robot-frame ground point of every pixel (`None`: sky or beyond 40 m).
    rays: Vec<Option<Vector2<f32>>>,
    seed: u32,
}

impl GtRenderer {
    pub fn new(world: &World, camera: &CameraModel, seed: u32) -> Self {
        let (lo, hi) = world.bounds();
        let cell = 0.04;
        let nx = (((hi.x - lo.x) / cell).ceil() as usize).max(1);
        let ny = (((hi.y - lo.y) / cell).ceil() as usize).max(1);
        let mut raster = vec![0u8; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let p = lo + Vector2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                raster[j * nx + i] = match world.surface_at(p) {
                    Surface::Grass => 0,
                    Surface::Path => 1,
                    Surface::BaseMarker => 2,
                };
            }
        }
        let (w, h) = (camera.width_px() as usize, camera.height_px() as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                rays.push(
                    camera
                        .pixel_to_ground(u as f64, v as f64)
                        .filter(|g| g.x < 40.0)
                        .map(|g| Vector2::new(g.x as f32, g.y as f32)),
                );
            }
        }
        GtRenderer {
            lo,
            cell,
            nx,
            ny,
            raster,
            rays,
            seed,
        }
    }
}

impl FrameSource for GtRenderer {
    fn render(&mut self, pose: &Pose2, seq: u64, out: &mut [u8]) {
        let (s, c) = (pose.yaw_rad.sin() as f32, pose.yaw_rad.cos() as f32);
        let (e, n) = (pose.east_m as f32, pose.north_m as f32);
        let inv = 1.0 / self.cell as f32;
        let (lx, ly) = (self.lo.x as f32, self.lo.y as f32);
        for (k, (ray, px)) in self.rays.iter().zip(out.chunks_exact_mut(3)).enumerate() {
            let noise = (hash(k as u32, seq as u32, self.seed) & 15) as i32 - 8;
            let rgb: [i32; 3] = match ray {
                None => [150, 180, 220],
                Some(g) => {
                    let wx = e + c * g.x - s * g.y;
                    let wy = n + s * g.x + c * g.y;
                    let i = ((wx - lx) * inv).floor();
                    let j = ((wy - ly) * inv).floor();
                    let (cls, tex) =
                        if i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny
                        {
                            let (i, j) = (i as usize, j as usize);
                            (
                                self.raster[j * self.nx + i],
                                (hash(i as u32, j as u32, 77) % 31) as i32 - 15,
                            )
                        } else {
                            (0, 0)
                        };
                    match cls {
                        1 => [165 + tex, 145 + tex, 115 + tex],
                        2 => [210 + tex / 3, 40, 40],
                        _ => [75 + tex, 125 + tex, 55 + tex / 2],
                    }
                }
            };
            for ch in 0..3 {
                px[ch] = (rgb[ch] + noise).clamp(0, 255) as u8;
            }
        }
    }
}

/// Options of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarnessOptions {
    /// Simulated time limit, s.
    pub max_time_s: f64,
    /// Stop after this many crossing reports.
    pub max_reports: usize,
    /// Compass noise, standard deviation in degrees.
    pub compass_noise_deg: f64,
    pub seed: u64,
    /// Frames between a report and the harness's decision.
    pub decision_delay_frames: u32,
    /// Actuator lag: a steering command takes effect this many frames later.
    pub command_delay_frames: u32,
    /// Sensor latency: GeNav gets the compass and odometry of this many frames ago.
    pub sensor_delay_frames: u32,
    /// Acceleration limits of the simulated base, m/s^2 and rad/s^2.
    pub accel_mps2: f64,
    pub rot_accel_radps2: f64,
    /// The robot starts turned by this much from the world's start pose
    /// (counter-clockwise, degrees) and shifted this much to its left (m).
    pub start_yaw_offset_deg: f64,
    pub start_left_offset_m: f64,
}

impl Default for HarnessOptions {
    fn default() -> Self {
        HarnessOptions {
            max_time_s: 3600.0,
            max_reports: 200,
            compass_noise_deg: 1.0,
            seed: 1,
            decision_delay_frames: 3,
            command_delay_frames: 0,
            sensor_delay_frames: 0,
            accel_mps2: 0.6,
            rot_accel_radps2: 2.0,
            start_yaw_offset_deg: 0.0,
            start_left_offset_m: 0.0,
        }
    }
}

/// One report compared with the world.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportCheck {
    pub time_s: f64,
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

fn gauss(state: &mut u64) -> f64 {
    let mut u = || {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let (a, b) = (u(), u());
    (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

/// Runs GeNav in closed loop on `world` until every exit of every crossing
/// has been taken, the time limit, the report limit, or the robot is lost.
pub fn run(
    world: &World,
    camera: &CameraModel,
    cfg: &VisionConfig,
    source: &mut dyn FrameSource,
    opts: &HarnessOptions,
) -> HarnessReport {
    let dt = 1.0 / 15.0;
    let mut genav = Genav::new(cfg.clone(), *camera);
    let mut pose = world.start_pose();
    pose.yaw_rad =
        vtm_world::geometry::wrap_pi(pose.yaw_rad + opts.start_yaw_offset_deg.to_radians());
    pose.east_m -= opts.start_left_offset_m * pose.yaw_rad.sin();
    pose.north_m += opts.start_left_offset_m * pose.yaw_rad.cos();
    let (mut v_act, mut w_act) = (0.0f64, 0.0f64);
    let mut commands: std::collections::VecDeque<(f64, f64)> = std::collections::VecDeque::new();
    let mut sensors: std::collections::VecDeque<(f64, OdomPose)> =
        std::collections::VecDeque::new();
    let mut chosen_az: Option<f64> = None;
    let mut last_mode = 0u32;
    let (mut reversals, mut last_turn_sign) = (0u32, 0.0f64);
    let mut frame = vec![0u8; camera.width_px() as usize * camera.height_px() as usize * 3];
    let mut rng = opts.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut rep = HarnessReport {
        world: world.name.clone(),
        exits_total: (0..world.crossings.len()).map(|c| world.degree(c)).sum(),
        ..Default::default()
    };
    let mut taken: HashSet<(usize, usize)> = HashSet::new();
    let mut pending: Option<(u32, Decision)> = None;
    // The crossing being approached or passed: (index, reached within 1 m, reported).
    let mut visit: Option<(usize, bool, bool)> = None;
    let mut last_reached: Option<usize> = None;
    let mut current_path = world.start.path;
    let mut t = 0.0;
    let mut seq = 0u64;
    // Stall watch: where the robot was a while ago.
    let mut anchor = (pose.position(), pose.yaw_rad, 0.0f64);
    while t < opts.max_time_s && rep.checks.len() < opts.max_reports {
        seq += 1;
        source.render(&pose, seq, &mut frame);
        let compass = vtm_world::geometry::wrap_deg(
            pose.azimuth_deg() + opts.compass_noise_deg * gauss(&mut rng),
        );
        sensors.push_back((
            compass,
            OdomPose {
                x_m: pose.east_m,
                y_m: pose.north_m,
                heading_rad: pose.yaw_rad,
                session: 1,
            },
        ));
        while sensors.len() > opts.sensor_delay_frames as usize + 1 {
            sensors.pop_front();
        }
        let (compass, odom) = sensors[0];
        let inp = StepInput {
            now_ns: (t * 1e9) as u64,
            compass_deg: Some(compass),
            odom: Some(odom),
        };
        let out = genav.step(&frame, &inp);
        let mode = out.steering.mode;
        if mode == vtm_shared::payloads::behaviour::TURN && !genav.searching() {
            let sign = out.steering.turn_rate_radps.signum();
            if out.steering.turn_rate_radps != 0.0 {
                if last_turn_sign != 0.0 && sign != last_turn_sign {
                    reversals += 1;
                    rep.max_turn_reversals = rep.max_turn_reversals.max(reversals);
                }
                last_turn_sign = sign;
            }
        } else if mode != vtm_shared::payloads::behaviour::FAULT {
            reversals = 0;
            last_turn_sign = 0.0;
        }
        if last_mode == vtm_shared::payloads::behaviour::TURN
            && mode == vtm_shared::payloads::behaviour::DEPART
        {
            if let Some(az) = chosen_az {
                rep.turn_errors_deg
                    .push(azimuth_diff_deg(pose.azimuth_deg(), az).abs());
            }
        }
        last_mode = mode;
        if let Some(r) = &out.crossing {
            let mut check = check_report(world, &pose, current_path, r, t);
            if let Some(m) = genav.last_measurement() {
                check.frames = m.frames;
                check.centre_frames = m.centre_frames;
            }
            if let Some(k) = check.crossing {
                if let Some((c, _, seen)) = visit.as_mut() {
                    if *c == k {
                        *seen = true;
                    }
                }
                // Choose an exit: one not yet taken from here, else the next in turn.
                let mut options: Vec<f64> = r.exits_azimuth_deg.clone();
                if let Some(e) = r.entry_azimuth_deg {
                    options.push(e);
                }
                let exits = world.exits(k);
                let path_of = |az: f64| {
                    exits
                        .iter()
                        .min_by(|a, b| {
                            azimuth_diff_deg(a.azimuth_deg, az)
                                .abs()
                                .total_cmp(&azimuth_diff_deg(b.azimuth_deg, az).abs())
                        })
                        .map(|x| x.path)
                };
                let usable: Vec<f64> = options
                    .iter()
                    .copied()
                    .filter(|a| {
                        r.unavailable_azimuth_deg
                            .is_none_or(|u| azimuth_diff_deg(*a, u).abs() > 20.0)
                    })
                    .collect();
                // An exit not taken yet from here; else the first step toward
                // the nearest crossing that still has one (breadth-first on the world).
                let choice = usable
                    .iter()
                    .copied()
                    .find(|a| path_of(*a).is_some_and(|p| !taken.contains(&(k, p))))
                    .or_else(|| {
                        let step = first_step_to_untaken(world, k, &taken)?;
                        usable.iter().copied().find(|a| path_of(*a) == Some(step))
                    })
                    .or_else(|| {
                        let n = usable.len().max(1);
                        usable.get((rep.checks.len() * 7 + 3) % n).copied()
                    });
                let d = match choice {
                    Some(az) => Decision::Exit {
                        seq: r.seq,
                        azimuth_deg: az,
                    },
                    None => Decision::Complete { seq: r.seq },
                };
                pending = Some((opts.decision_delay_frames, d));
            } else {
                rep.false_reports += 1;
                // A false crossing: send the robot on straight ahead.
                pending = Some((
                    opts.decision_delay_frames,
                    Decision::Exit {
                        seq: r.seq,
                        azimuth_deg: pose.azimuth_deg(),
                    },
                ));
            }
            rep.checks.push(check);
        }
        if let Some((n, d)) = pending {
            if n == 0 {
                genav.on_decision(&d);
                if let Decision::Exit { azimuth_deg, .. } = d {
                    chosen_az = Some(azimuth_deg);
                }
                if matches!(d, Decision::Complete { .. }) {
                    break;
                }
                pending = None;
            } else {
                pending = Some((n - 1, d));
            }
        }
        if seq.is_multiple_of(5) {
            tracing::debug!(
                t,
                e = pose.east_m,
                n = pose.north_m,
                az = pose.azimuth_deg(),
                mode = out.steering.mode,
                v = out.steering.forward_mps,
                w = out.steering.turn_rate_radps,
                fault = ?out.fault,
                "harness"
            );
        }
        // Kinematics with acceleration limits.
        commands.push_back((out.steering.forward_mps, out.steering.turn_rate_radps));
        while commands.len() > opts.command_delay_frames as usize + 1 {
            commands.pop_front();
        }
        let (v_cmd, w_cmd) = commands[0];
        let a_max = opts.accel_mps2 * dt;
        let al_max = opts.rot_accel_radps2 * dt;
        v_act += (v_cmd - v_act).clamp(-a_max, a_max);
        w_act += (w_cmd - w_act).clamp(-al_max, al_max);
        pose.yaw_rad = vtm_world::geometry::wrap_pi(pose.yaw_rad + w_act * dt);
        pose.east_m += v_act * dt * pose.yaw_rad.cos();
        pose.north_m += v_act * dt * pose.yaw_rad.sin();
        t += dt;
        rep.frames += 1;

        // Ground truth bookkeeping.
        let p = pose.position();
        let (path, dist, _) = world.nearest_path(p);
        let near = world
            .crossings
            .iter()
            .enumerate()
            .map(|(i, c)| (i, (c.at - p).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((ci, d)) = near {
            match visit.as_mut() {
                None if d < 6.0 => visit = Some((ci, d < 1.0, false)),
                Some(v) if v.0 == ci && d < 1.0 => v.1 = true,
                _ => {}
            }
            if let Some((k, reached, reported)) = visit {
                if (world.crossings[k].at - p).norm() > 6.5 {
                    if reached {
                        rep.visits += 1;
                        rep.recognised += reported as usize;
                        last_reached = Some(k);
                    }
                    visit = None;
                }
            }
            if d > 3.0 {
                if let Some(from) = last_reached.take() {
                    taken.insert((from, path));
                }
                current_path = path;
            }
        }
        if dist > 0.5 * world.paths[path].width_m + 0.6
            && near.is_none_or(|n| n.1 > world.crossing_radius_m(n.0) + 0.6)
        {
            rep.lost = Some(format!(
                "left the path at t={t:.1}s at ({:.1}, {:.1}), {dist:.2} m from path {path}",
                pose.east_m, pose.north_m
            ));
            break;
        }
        rep.exits_taken = taken.len();
        if taken.len() >= rep.exits_total {
            break;
        }
        if (pose.position() - anchor.0).norm() > 0.5
            || (pose.yaw_rad - anchor.1).abs() > 0.5
            || pending.is_some()
        {
            anchor = (pose.position(), pose.yaw_rad, t);
        } else if t - anchor.2 > 60.0 {
            rep.lost = Some(format!(
                "stuck for 60 s at t={t:.1}s at ({:.1}, {:.1}), mode {}, fault {:?}",
                pose.east_m, pose.north_m, out.steering.mode, out.fault
            ));
            break;
        }
    }
    if let Some((_, true, reported)) = visit {
        rep.visits += 1;
        rep.recognised += reported as usize;
    }
    rep.sim_time_s = t;
    rep.exits_taken = taken.len();
    rep.searches = genav.searches();
    rep
}

/// The path to leave `from` by to reach, in the fewest crossings, one that
/// still has an exit not taken.
fn first_step_to_untaken(
    world: &World,
    from: usize,
    taken: &HashSet<(usize, usize)>,
) -> Option<usize> {
    let n = world.crossings.len();
    let mut first: Vec<Option<usize>> = vec![None; n];
    let mut seen = vec![false; n];
    let mut queue = std::collections::VecDeque::new();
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
fn check_report(
    world: &World,
    pose: &Pose2,
    entry_path: usize,
    r: &crate::genav::CrossingReport,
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
    let _ = yaw_to_azimuth;
    c
}
