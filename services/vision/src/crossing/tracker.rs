//! [`CrossingTracker`]: the per-frame crossing measurements kept in the
//! odometry frame while the robot approaches, turned into exit azimuths with
//! the compass ([`CrossingTracker::finish`]), and the refined crossing centre.

use nalgebra::Vector2;
use std::collections::VecDeque;
use vtm_geom::geometry::{azimuth_diff_deg, wrap_deg};

pub use super::exit_params::{ExitParams, LOOK_ROUND_BACK_EXCLUSION_DEG};
use super::frame::CrossingFrame;
use super::pose::OdomPose;

/// The exits of a crossing as measured.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossingMeasurement {
    /// Exit azimuths, degrees clockwise from north, excluding the way back.
    pub exits_azimuth_deg: Vec<f64>,
    /// Azimuth, seen from the crossing, of the path the robot came by.
    pub entry_azimuth_deg: f64,
    pub base_seen: bool,
    /// Crossing centre in the odometry frame.
    pub centre_odom: Vector2<f64>,
    /// Frames that contributed.
    pub frames: u32,
    /// Frames with a centre estimate.
    pub centre_frames: u32,
}

/// Principal axis of a point set: (unit axis, sd along, sd across, mean).
pub(crate) fn principal_axis(
    pts: &[Vector2<f64>],
) -> Option<(Vector2<f64>, f64, f64, Vector2<f64>)> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mean = pts.iter().fold(Vector2::zeros(), |a, b| a + b) / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = p - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let (sxx, sxy, syy) = (sxx / n, sxy / n, syy / n);
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((
        Vector2::new(angle.cos(), angle.sin()),
        l1.sqrt(),
        l2.sqrt(),
        mean,
    ))
}

/// What [`CrossingTracker`] measures from one centre.
struct Measured {
    exits: Vec<f64>,
    back_az: f64,
    lines: Vec<(Vector2<f64>, Vector2<f64>)>,
}

/// Per-frame crossing measurements accumulated in the odometry frame.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrossingTracker {
    centre_sum: Vector2<f64>,
    centre_w: f64,
    fallback_centre: Option<Vector2<f64>>,
    /// Region centres (odometry frame), size, frame index.
    points: Vec<(Vector2<f64>, f64, u32)>,
    frames: u32,
    base_frames: u32,
    centre_frames: u32,
    disc_sum: f64,
    /// The largest disc radius one frame measured, m.
    #[serde(default)]
    disc_max_m: f64,
    /// Frames with no centre estimate that looked for the base at the
    /// centre estimated so far, and those of them that found it.
    #[serde(default)]
    guess_frames: u32,
    #[serde(default)]
    guess_base_frames: u32,
    /// Path width of the approach, m.
    path_width_m: f64,
    /// Sum of unit vectors of (compass azimuth + odometry heading) in degrees.
    offset_sum: Vector2<f64>,
    /// Recent robot positions (odometry frame).
    trail: VecDeque<Vector2<f64>>,
}

impl CrossingTracker {
    /// Starts tracking a crossing; `trail` holds the robot's recent positions
    /// (oldest first), used for the direction of the way back.
    pub fn new(trail: impl IntoIterator<Item = Vector2<f64>>) -> Self {
        CrossingTracker {
            trail: trail.into_iter().collect(),
            ..Default::default()
        }
    }

    /// Sets the centre guess used until the disc is measured, and the approach path width.
    pub fn set_fallback_centre(&mut self, c: Vector2<f64>, path_width_m: f64) {
        self.fallback_centre = Some(c);
        self.path_width_m = path_width_m;
    }

    /// Mean measured radius of the crossing disc (or 0.75 x the path width), m.
    pub fn disc_radius_m(&self) -> f64 {
        if self.centre_frames > 0 {
            self.disc_sum / self.centre_frames as f64
        } else {
            0.75 * self.path_width_m
        }
    }

    /// Adds one frame's measurement taken at `odom` with `compass_deg`.
    pub fn add(
        &mut self,
        f: &CrossingFrame,
        odom: &OdomPose,
        compass_deg: f64,
        base_min_area_m2: f64,
    ) {
        if let Some(c) = f.centre {
            // Nearer and more central views of the disc are better.
            let w = 1.0;
            self.centre_sum += odom.to_odom(c) * w;
            self.centre_w += w;
            self.centre_frames += 1;
            self.disc_sum += f.disc_radius_m;
            self.disc_max_m = self.disc_max_m.max(f.disc_radius_m);
            if f.base_area_m2 >= base_min_area_m2 {
                self.base_frames += 1;
            }
        } else if let Some(a) = f.base_area_at_guess_m2 {
            self.guess_frames += 1;
            self.guess_base_frames += u32::from(a >= base_min_area_m2);
        }
        self.add_regions(f, odom, compass_deg);
    }

    /// Forgets the exit regions measured so far (the frames still count).
    pub fn clear_regions(&mut self) {
        self.points.clear();
    }

    /// Adds one frame's exit regions taken at `odom` with `compass_deg`
    /// (while looking round on the spot: the frame's centre and disc, found
    /// along the view's axis and not the approach, do not count).
    pub fn add_regions(&mut self, f: &CrossingFrame, odom: &OdomPose, compass_deg: f64) {
        self.frames += 1;
        let k = (compass_deg + odom.heading_rad.to_degrees()).to_radians();
        self.offset_sum += Vector2::new(k.cos(), k.sin());
        for r in f.regions.iter().filter(|r| r.connected) {
            self.points
                .push((odom.to_odom(r.ground), r.size_m, self.frames));
        }
        self.note_position(odom.position());
    }

    /// Whether `q` (odometry frame) lies within `within_m` of the robot's
    /// trail (the path driven).
    pub fn near_trail(&self, q: Vector2<f64>, within_m: f64) -> bool {
        self.trail.iter().any(|p| (p - q).norm() <= within_m)
    }

    /// The largest disc radius one frame measured (0 before any), m.
    pub fn disc_max_m(&self) -> f64 {
        self.disc_max_m
    }

    /// Path width of the approach, m.
    pub fn path_width_m(&self) -> f64 {
        self.path_width_m
    }

    /// Records a robot position (while approaching without analysis).
    pub fn note_position(&mut self, p: Vector2<f64>) {
        if self.trail.back().is_none_or(|q| (q - p).norm() > 0.05) {
            self.trail.push_back(p);
            if self.trail.len() > 400 {
                self.trail.pop_front();
            }
        }
    }

    /// The current centre estimate (odometry frame).
    pub fn centre(&self) -> Option<Vector2<f64>> {
        if self.centre_w > 0.0 {
            Some(self.centre_sum / self.centre_w)
        } else {
            self.fallback_centre
        }
    }

    pub fn frames(&self) -> u32 {
        self.frames
    }
    pub fn centre_frames(&self) -> u32 {
        self.centre_frames
    }

    /// Odometry heading (CCW degrees) to compass azimuth offset.
    fn offset_deg(&self) -> f64 {
        wrap_deg(self.offset_sum.y.atan2(self.offset_sum.x).to_degrees())
    }

    /// Azimuth of an odometry-frame direction angle (CCW radians).
    fn azimuth_of(&self, angle_rad: f64) -> f64 {
        wrap_deg(self.offset_deg() - angle_rad.to_degrees())
    }

    /// Exits (azimuths), the way back (azimuth) and the exit centrelines
    /// (mean point, unit axis, odometry frame) seen from centre `c`.
    fn measure(&self, c: Vector2<f64>, p: &ExitParams) -> Option<Measured> {
        if self.frames == 0 {
            return None;
        }
        let mut lines = Vec::new();
        // The way back: toward where the robot was ~3 m before the centre, on
        // this approach (walking the trail back from the newest point: older
        // points may be on another exit of the same crossing, passed before).
        let back = self.recent_trail(c, 3.0).last()?;
        let back_dir = back - c;
        if back_dir.norm() < 0.5 {
            return None;
        }
        let back_angle = back_dir.y.atan2(back_dir.x);
        let back_az = self.azimuth_of(back_angle);
        let b = self.bearings(c, back_az, p);
        let mut exits: Vec<f64> = clusters(b, p.merge_deg)
            .iter()
            .filter_map(|cl| self.exit_of(cl, c, p, &mut lines))
            .collect();
        exits.sort_by(f64::total_cmp);
        Some(Measured {
            exits,
            back_az,
            lines,
        })
    }

    /// Bearings of connected region centres from the crossing centre `c`,
    /// sorted by azimuth. Regions near the disc are cuts of the disc itself
    /// or neighbouring exits merged where they leave it: only those clearly
    /// beyond count, and none toward the way back.
    fn bearings(&self, c: Vector2<f64>, back_az: f64, p: &ExitParams) -> Vec<Bearing> {
        let min_dist = self.disc_radius_m() + p.beyond_disc_m;
        let mut b: Vec<Bearing> = Vec::new();
        for &(q, size, frame) in &self.points {
            let d = q - c;
            let dist = d.norm();
            if dist < min_dist {
                continue;
            }
            let az = self.azimuth_of(d.y.atan2(d.x));
            if azimuth_diff_deg(az, back_az).abs() < p.back_exclusion_deg {
                continue;
            }
            b.push((az, dist * size.clamp(0.2, 3.0), frame, q));
        }
        b.sort_by(|x, y| x.0.total_cmp(&y.0));
        b
    }

    /// The exit azimuth of cluster `cl` seen from `c` (`None`: seen in too
    /// few frames); its centreline goes into `lines` when it gives the
    /// direction.
    fn exit_of(
        &self,
        cl: &[Bearing],
        c: Vector2<f64>,
        p: &ExitParams,
        lines: &mut Vec<(Vector2<f64>, Vector2<f64>)>,
    ) -> Option<f64> {
        let mut frames: Vec<u32> = cl.iter().map(|x| x.2).collect();
        frames.sort_unstable();
        frames.dedup();
        if (frames.len() as u32) < p.min_frames {
            return None;
        }
        let mut s = Vector2::zeros();
        for &(az, w, _, _) in cl {
            let r = az.to_radians();
            s += Vector2::new(r.cos(), r.sin()) * w;
        }
        let from_centre = wrap_deg(s.y.atan2(s.x).to_degrees());
        // The region centres of one exit, seen from successive
        // positions, lie along its centreline: their principal axis
        // gives the exit direction without relying on the centre.
        let pts: Vec<Vector2<f64>> = cl.iter().map(|x| x.3).collect();
        let dir = match principal_axis(&pts) {
            Some((axis, along_sd, across_sd, mean))
                if along_sd >= p.line_min_spread_m
                    && across_sd <= p.line_max_scatter_m.min(0.5 * along_sd) =>
            {
                let axis = if axis.dot(&(mean - c)) < 0.0 {
                    -axis
                } else {
                    axis
                };
                let az = self.azimuth_of(axis.y.atan2(axis.x));
                if azimuth_diff_deg(az, from_centre).abs() <= p.line_max_disagreement_deg {
                    lines.push((mean, axis));
                    az
                } else {
                    from_centre
                }
            }
            _ => from_centre,
        };
        Some(dir)
    }

    /// The trail of this approach, newest first, up to and including the
    /// first point at least `reach_m` from `c`.
    fn recent_trail(
        &self,
        c: Vector2<f64>,
        reach_m: f64,
    ) -> impl Iterator<Item = Vector2<f64>> + '_ {
        let mut done = false;
        self.trail.iter().rev().copied().take_while(move |q| {
            if done {
                return false;
            }
            done = (q - c).norm() >= reach_m;
            true
        })
    }

    /// The approach centreline from the robot's trail near the crossing.
    fn approach_line(&self, c: Vector2<f64>) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let pts: Vec<Vector2<f64>> = self
            .recent_trail(c, 4.5)
            .filter(|q| (q - c).norm() >= 1.0)
            .collect();
        match principal_axis(&pts) {
            Some((axis, along, across, mean)) if along >= 0.4 && across <= 0.25 * along => {
                Some((mean, axis))
            }
            _ => None,
        }
    }

    /// The crossing centre: where the exit centrelines and the approach
    /// centreline meet (least squares), when at least two well-crossing lines
    /// are known; otherwise the mean of the per-frame disc centres.
    pub fn refined_centre(&self, p: &ExitParams) -> Option<Vector2<f64>> {
        let c0 = self.centre()?;
        let Some(m) = self.measure(c0, p) else {
            return Some(c0);
        };
        let mut lines = m.lines;
        lines.extend(self.approach_line(c0));
        if lines.len() < 2 {
            return Some(c0);
        }
        let mut a = nalgebra::Matrix2::<f64>::zeros();
        let mut bv = Vector2::zeros();
        for (q, u) in &lines {
            let proj = nalgebra::Matrix2::identity() - u * u.transpose();
            a += proj;
            bv += proj * q;
        }
        let eig = a.symmetric_eigen();
        let min_eig = eig.eigenvalues.min();
        if min_eig < 0.3 * (lines.len() as f64 - 1.0).max(1.0) * 0.5 {
            return Some(c0);
        }
        let c1 = a.try_inverse()? * bv;
        if (c1 - c0).norm() > 1.5 || !c1.x.is_finite() {
            return Some(c0);
        }
        Some(c1)
    }

    /// Turns the accumulated measurements into exits. `None` when nothing was measured.
    pub fn finish(&self, p: &ExitParams) -> Option<CrossingMeasurement> {
        self.finish_at(self.refined_centre(p)?, p)
    }

    /// [`Self::finish`] with the crossing centre `c` measured otherwise
    /// (odometry frame).
    pub fn finish_at(&self, c: Vector2<f64>, p: &ExitParams) -> Option<CrossingMeasurement> {
        let m = self.measure(c, p)?;
        // With no frame that found the disc, the base as seen at the
        // centre estimated (a dead end the base fills, its disc never
        // measured whole, was reported without it).
        let (base, of) = if self.centre_frames > 0 {
            (self.base_frames, self.centre_frames)
        } else {
            (self.guess_base_frames, self.guess_frames)
        };
        let base_seen = of > 0 && base as f64 >= p.base_min_frame_ratio * of as f64;
        Some(CrossingMeasurement {
            exits_azimuth_deg: m.exits,
            entry_azimuth_deg: m.back_az,
            base_seen,
            centre_odom: c,
            frames: self.frames,
            centre_frames: self.centre_frames,
        })
    }
}

/// A region centre's bearing from a crossing centre: azimuth, weight,
/// frame, the point (odometry frame).
type Bearing = (f64, f64, u32, Vector2<f64>);

/// Circular single-linkage clustering of bearings sorted by azimuth:
/// split at gaps over `merge_deg`, starting after the biggest gap.
fn clusters(b: Vec<Bearing>, merge_deg: f64) -> Vec<Vec<Bearing>> {
    if b.is_empty() {
        return Vec::new();
    }
    let n = b.len();
    let mut split = None;
    let mut biggest = -1.0;
    for i in 0..n {
        let gap = wrap_deg(b[(i + 1) % n].0 - b[i].0);
        let gap = if n == 1 { 360.0 } else { gap };
        if gap > biggest {
            biggest = gap;
            split = Some((i + 1) % n);
        }
    }
    let s = split.unwrap_or(0);
    let order: Vec<Bearing> = (0..n).map(|k| b[(s + k) % n]).collect();
    let mut cluster: Vec<Bearing> = vec![order[0]];
    let mut clusters = Vec::new();
    for w in order.windows(2) {
        if wrap_deg(w[1].0 - w[0].0) > merge_deg {
            clusters.push(std::mem::take(&mut cluster));
        }
        cluster.push(w[1]);
    }
    clusters.push(cluster);
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trail of an earlier pass through the same crossing (in from the
    /// east, out to the south to a dead end) and the return from the south:
    /// the way back and the approach line must come from the return only.
    #[test]
    fn the_way_back_is_taken_from_this_approach_not_an_earlier_pass() {
        let mut trail = Vec::new();
        // Earlier: from (6, 0) west to the centre (0, 0)...
        for k in 0..=120 {
            trail.push(Vector2::new(6.0 - k as f64 * 0.05, 0.0));
        }
        // ...south to (0, -7)...
        for k in 1..=140 {
            trail.push(Vector2::new(0.0, -(k as f64) * 0.05));
        }
        // ...and back north, up to 0.1 m before the centre.
        for k in 1..=138 {
            trail.push(Vector2::new(0.0, -7.0 + k as f64 * 0.05));
        }
        let t = CrossingTracker::new(trail);
        let c = Vector2::new(0.0, 0.0);
        let back = t.recent_trail(c, 3.0).last().expect("a point 3 m back");
        assert!(
            back.x.abs() < 1e-9 && (back.y + 3.0).abs() < 0.06,
            "way back toward the south branch, got {back:?}"
        );
        assert!(t
            .recent_trail(c, 4.5)
            .all(|q| q.x.abs() < 1e-9 && q.y < 0.0));
        let (_, axis) = t.approach_line(c).expect("a straight approach");
        assert!(
            axis.x.abs() < 1e-6,
            "north-south approach line, got {axis:?}"
        );
    }
}
