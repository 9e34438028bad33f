//! The centre found on rays cast in a crossing drawn as the world model
//! draws it: a disc (`vtm_world::CROSSING_DISC_FACTOR` times the widest
//! path) with straight paths out of it, against the disc's true centre.

use super::*;

/// A crossing at the origin: a disc of `radius_m` and paths of
/// `half_width_m` out along each of `exits_rad` (math angles).
struct Junction {
    radius_m: f64,
    half_width_m: f64,
    exits_rad: Vec<f64>,
}

impl Junction {
    fn new(width_m: f64, exits_deg: &[f64]) -> Junction {
        Junction {
            radius_m: 0.75 * width_m,
            half_width_m: 0.5 * width_m,
            exits_rad: exits_deg.iter().map(|d| d.to_radians()).collect(),
        }
    }

    fn open(&self, p: Vector2<f64>) -> bool {
        p.norm() <= self.radius_m
            || self.exits_rad.iter().any(|a| {
                let u = Vector2::new(a.cos(), a.sin());
                p.dot(&u) >= 0.0 && (p - p.dot(&u) * u).norm() <= self.half_width_m
            })
    }

    /// Rays from `from` all round (one every `step_deg`), out to `range_m`.
    fn look_round(&self, from: Vector2<f64>, step_deg: f64, range_m: f64) -> Vec<Ray> {
        self.look_round_blind(from, step_deg, range_m, range_m)
    }

    /// [`Self::look_round`] with edges farther than `blind_m` not told from
    /// the path: those rays run clear to `range_m`.
    fn look_round_blind(
        &self,
        from: Vector2<f64>,
        step_deg: f64,
        range_m: f64,
        blind_m: f64,
    ) -> Vec<Ray> {
        let n = (360.0 / step_deg) as usize;
        (0..n)
            .map(|k| {
                let h = (k as f64 * step_deg).to_radians();
                let u = Vector2::new(h.cos(), h.sin());
                let mut s = 0.0;
                while s < range_m && self.open(from + (s + 0.02) * u) {
                    s += 0.02;
                }
                let edge = s < range_m && s <= blind_m;
                Ray {
                    from,
                    heading_rad: h,
                    clear_m: if edge { s } else { range_m },
                    edge,
                }
            })
            .collect()
    }
}

fn centre_from(j: &Junction, from: [f64; 2]) -> Clearance {
    let rays = j.look_round(Vector2::new(from[0], from[1]), 2.0, 5.5);
    clearance_centre(&rays, 4.0, 10).expect("a centre")
}

#[test]
fn a_cross_of_4_m_paths_seen_from_its_mouth_has_its_centre_found() {
    // The exits take all but 26 degrees of the rim.
    let j = Junction::new(4.0, &[0.0, 90.0, 180.0, 270.0]);
    for from in [[0.0, -2.1], [0.3, -2.5], [-0.4, -1.2]] {
        let c = centre_from(&j, from);
        assert!(c.centre.norm() < 0.25, "from {from:?}: {c:?}");
        assert!((c.clearance_m - 3.0).abs() < 0.15, "from {from:?}: {c:?}");
    }
}

#[test]
fn a_wide_t_and_a_fork_have_their_centres_found() {
    for (width, exits) in [(3.5, [0.0, 180.0, 270.0]), (3.0, [30.0, 150.0, 270.0])] {
        let j = Junction::new(width, &exits);
        let c = centre_from(&j, [0.2, -1.5]);
        assert!(c.centre.norm() < 0.25, "{width} m {exits:?}: {c:?}");
    }
}

/// A fan of 2.5 m paths 60 degrees apart (the way in and two exits
/// doubling back), the exits' sides lost beyond 2.5 m: the far reaches of
/// an exit, bounded only by the view's range, are not deeper than the
/// crossing (they were, counting edge points alone: a centre 4 m out).
#[test]
fn an_exit_whose_sides_fade_out_of_view_does_not_draw_the_centre_out() {
    let j = Junction::new(2.5, &[210.0, 270.0, 330.0]);
    let rays = j.look_round_blind(Vector2::new(0.1, -0.6), 2.0, 5.5, 2.5);
    let c = clearance_centre(&rays, 4.0, 10).expect("a centre");
    assert!(c.centre.norm() < 1.0, "{c:?}");
}

#[test]
fn a_narrow_dead_end_has_its_centre_found() {
    let j = Junction::new(1.0, &[270.0]);
    let c = centre_from(&j, [0.1, -0.3]);
    assert!(c.centre.norm() < 0.15, "{c:?}");
}

#[test]
fn too_few_edge_points_give_no_centre() {
    // Open ground beyond the range all round: no edge seen.
    let j = Junction::new(20.0, &[]);
    let rays = j.look_round(Vector2::zeros(), 2.0, 5.5);
    assert!(rays.iter().all(|r| !r.edge));
    assert_eq!(clearance_centre(&rays, 4.0, 10), None);
    assert_eq!(clearance_centre(&[], 4.0, 10), None);
}
