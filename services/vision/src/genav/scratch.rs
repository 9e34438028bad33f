//! The transient kind of [`super::Genav`]'s state: [`PerFrame`], what a
//! restart may lose. The buffers a frame is worked in (the path traversal,
//! the crossing analysis' work buffers), the diagnostics of the last frames
//! (the analysis of the last frame, the last crossing measurement, the
//! frame count), and two things rebuilt within a few frames: the odometry
//! turn-rate history and the adaptive colour table.

use std::collections::VecDeque;
use vtm_geom::geometry::wrap_pi;

use super::io::FrameAnalysis;
use crate::adapt::ColorAdapter;
use crate::color::ColorLut;
use crate::config::VisionConfig;
use crate::crossing::{CrossingMeasurement, Scratch};
use crate::traverse::Traversal;

/// Never saved. See the module documentation.
pub(crate) struct PerFrame {
    /// The crossing analysis' work buffers.
    pub crossing: Scratch,
    /// The path traversal of the frame.
    pub trav: Traversal,
    /// What the last frame showed (debugging pictures).
    pub analysis: FrameAnalysis,
    /// The last crossing measurement (for the harness and debugging).
    pub last_measurement: Option<CrossingMeasurement>,
    /// Frames stepped.
    pub frames: u64,
    pub turn_rate: TurnRate,
    /// The adaptive path colour (`colour.adaptive_color`) and the table it
    /// learnt last, used instead of the configuration's when there is one.
    pub adapter: Option<ColorAdapter>,
    pub adapted_lut: Option<ColorLut>,
}

impl PerFrame {
    pub fn new(cfg: &VisionConfig) -> PerFrame {
        PerFrame {
            crossing: Scratch::default(),
            trav: Traversal::default(),
            analysis: FrameAnalysis::default(),
            last_measurement: None,
            frames: 0,
            turn_rate: TurnRate::default(),
            adapter: cfg.colour.adaptive_color.then(|| ColorAdapter::new(cfg)),
            adapted_lut: None,
        }
    }
}

/// The odometry turn rate over the last ~0.3 s (the compass is too noisy
/// frame to frame): a turn is settled only when it is small.
#[derive(Debug, Clone)]
pub(crate) struct TurnRate {
    /// Recent odometry headings (time ns, rad).
    hist: VecDeque<(u64, f64)>,
    /// Degrees/s (infinite: unknown).
    pub degps: f64,
}

impl Default for TurnRate {
    fn default() -> Self {
        TurnRate {
            hist: VecDeque::new(),
            degps: f64::INFINITY,
        }
    }
}

impl TurnRate {
    pub fn clear(&mut self) {
        *self = TurnRate::default();
    }

    pub fn update(&mut self, now: u64, heading_rad: f64) {
        if self.hist.back().is_some_and(|b| b.0 > now) {
            self.hist.clear();
        }
        self.hist.push_back((now, heading_rad));
        while self.hist.len() > 64 || self.hist.get(1).is_some_and(|e| now - e.0 >= 300_000_000) {
            self.hist.pop_front();
        }
        self.degps = match self.hist.front() {
            Some(&(t0, h0)) if now - t0 >= 200_000_000 => {
                wrap_pi(heading_rad - h0).to_degrees() / ((now - t0) as f64 * 1e-9)
            }
            _ => f64::INFINITY,
        };
    }
}
