//! Shell module (iceoryx2 ports and the map file; used only by the binaries
//! `vtm-record` and `vtm-view`): subscribes to every topic of the pipeline
//! and turns what arrived since the last look into [`Record`]s, converted by
//! [`crate::channels`].

use std::cell::{Cell, RefCell};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use tracing::warn;
use vtm_runtime::ports::{FrameSubscriber, Subscriber, Svc, VtmNode};
use vtm_runtime::IpcError;
use vtm_shared::payloads::{
    CompassHeading, CrossingDescription, ExitDecision, GroundTruthPose, Odometry, Steering,
    VisionOverlay,
};
use vtm_shared::topics::{
    CAMERA_FRAME, COMPASS, CROSSING, DECISION, GROUND_TRUTH, ODOMETRY, STEERING, VISION_OVERLAY,
};

use crate::channels::{Chan, Record, RecordError, TopicSelection};
use crate::map_file::MapWatch;
use crate::profile::Conversion;

/// Which frames are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frames {
    /// Every frame waiting, in order (the recorder).
    All,
    /// The newest only (a viewer needs no backlog).
    Newest,
}

/// How often the map file is looked at.
const MAP_EVERY: Duration = Duration::from_millis(250);

/// A subscriber on every topic, and the map file.
pub struct Taps {
    frames: FrameSubscriber,
    odometry: Subscriber<Odometry>,
    compass: Subscriber<CompassHeading>,
    steering: Subscriber<Steering>,
    crossings: Subscriber<CrossingDescription>,
    decisions: Subscriber<ExitDecision>,
    truth: Subscriber<GroundTruthPose>,
    overlay: Subscriber<VisionOverlay>,
    // Interior mutability: the event loop holds the listeners borrowed
    // while the callback takes what arrived.
    map: RefCell<Option<MapWatch>>,
    last_map: Cell<Option<Instant>>,
    rejected: Cell<u64>,
}

impl Taps {
    /// Subscribes on `node` (namespace `$VTM_NS`); `map`: the explorer's
    /// `map.json` to watch.
    pub fn new(node: &VtmNode, map: Option<PathBuf>) -> Result<Self, IpcError> {
        Ok(Taps {
            frames: FrameSubscriber::new(node, &CAMERA_FRAME)?,
            odometry: Subscriber::new(node, &ODOMETRY)?,
            compass: Subscriber::new(node, &COMPASS)?,
            steering: Subscriber::new(node, &STEERING)?,
            crossings: Subscriber::new(node, &CROSSING)?,
            decisions: Subscriber::new(node, &DECISION)?,
            truth: Subscriber::new(node, &GROUND_TRUTH)?,
            overlay: Subscriber::new(node, &VISION_OVERLAY)?,
            map: RefCell::new(map.map(MapWatch::new)),
            last_map: Cell::new(None),
            rejected: Cell::new(0),
        })
    }

    /// The wake-up listeners of every subscriber.
    pub fn listeners(&self) -> Vec<&Listener<Svc>> {
        vec![
            self.frames.listener(),
            self.odometry.listener(),
            self.compass.listener(),
            self.steering.listener(),
            self.crossings.listener(),
            self.decisions.listener(),
            self.truth.listener(),
            self.overlay.listener(),
        ]
    }

    /// Everything that arrived, as records logged at `now` (launch clock),
    /// converted by `conv`. Every queue is drained; only the selected topics
    /// are converted (a payload that cannot be is logged and skipped).
    pub fn take(
        &self,
        now: u64,
        sel: &TopicSelection,
        conv: &Conversion,
        frames: Frames,
    ) -> Result<Vec<Record>, IpcError> {
        let mut recs: Vec<Record> = Vec::new();
        let want = |name: &str| sel.contains(name);
        let (odo, com, ste) = (
            want(ODOMETRY.spec.name),
            want(COMPASS.spec.name),
            want(STEERING.spec.name),
        );
        let (cro, dec, tru) = (
            want(CROSSING.spec.name),
            want(DECISION.spec.name),
            want(GROUND_TRUTH.spec.name),
        );
        self.odometry.drain(|o| {
            if odo {
                keep(&mut recs, conv.odometry(o, now))
            }
        })?;
        self.compass.drain(|c| {
            if com {
                keep(&mut recs, conv.compass(c, now).map(|r| vec![r]))
            }
        })?;
        self.steering.drain(|s| {
            if ste {
                keep(&mut recs, conv.steering(s, now).map(|r| vec![r]))
            }
        })?;
        self.crossings.drain(|c| {
            if cro {
                keep(&mut recs, conv.crossing(c, now).map(|r| vec![r]))
            }
        })?;
        self.decisions.drain(|d| {
            if dec {
                keep(&mut recs, conv.decision(d, now).map(|r| vec![r]))
            }
        })?;
        self.truth.drain(|g| {
            if tru {
                keep(&mut recs, conv.ground_truth(g, now))
            }
        })?;
        let ovl = want(VISION_OVERLAY.spec.name);
        self.overlay.drain(|o| {
            if ovl {
                keep(&mut recs, conv.overlay(o, now))
            }
        })?;
        let want_frames = want(CAMERA_FRAME.spec.name);
        loop {
            let f = match frames {
                Frames::All => self.frames.next()?,
                Frames::Newest => self.frames.latest()?,
            };
            let Some(f) = f else { break };
            if want_frames {
                match conv.frame(f.user_header(), f.payload(), now) {
                    Ok(r) => recs.extend(r),
                    Err(e) => {
                        let n = self.rejected.get() + 1;
                        self.rejected.set(n);
                        if n.is_power_of_two() {
                            warn!(rejected = n, "frame not taken: {e}");
                        }
                    }
                }
            }
            if frames == Frames::Newest {
                break;
            }
        }
        let map_due = self.last_map.get().is_none_or(|t| t.elapsed() >= MAP_EVERY);
        let mut map = self.map.borrow_mut();
        if let Some(m) = map.as_mut().filter(|_| map_due && want(Chan::Map.topic())) {
            self.last_map.set(Some(Instant::now()));
            if let Some(text) = m.changed() {
                match conv.map(&text, m.updates(), now) {
                    Ok(r) => recs.push(r),
                    Err(e) => warn!(map = %m.path().display(), "map not taken: {e}"),
                }
                match conv.map_scene(&text, m.updates(), now) {
                    Some(Ok(r)) => recs.push(r),
                    Some(Err(e)) => warn!(map = %m.path().display(), "map scene not drawn: {e}"),
                    None => {}
                }
            }
        }
        Ok(recs)
    }
}

/// Appends converted records; a payload that cannot be converted (only a
/// string past 4 GiB in the ros2 profile) is logged and skipped.
fn keep(recs: &mut Vec<Record>, r: Result<Vec<Record>, RecordError>) {
    match r {
        Ok(r) => recs.extend(r),
        Err(e) => warn!("message not taken: {e}"),
    }
}
