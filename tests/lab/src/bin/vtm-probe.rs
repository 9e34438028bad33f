//! `vtm-probe`: listens to every fixed-size topic of a namespace for a few
//! seconds and prints how many samples arrived, the rate, and the last one
//! (for vision's overlay, a one-line digest of it: its rows and points
//! would fill a screen).
//! An operator's first look at a running pipeline (like `iox2 service hz`).
//!
//! `cargo run -p vtm-lab --bin vtm-probe -- [SECONDS]` (namespace from `VTM_NS`, default `vtm`).

use std::fmt::Debug;
use std::time::{Duration, Instant};

use vtm_runtime::ports::{FrameSubscriber, Subscriber};
use vtm_runtime::runtime::create_node;
use vtm_shared::payloads::VisionOverlay;
use vtm_shared::topics::{
    Topic, CAMERA_FRAME, COMPASS, CROSSING, DECISION, GROUND_TRUTH, ODOMETRY, STEERING,
    VISION_OVERLAY,
};

struct Probe<T: Debug + Copy + iceoryx2::prelude::ZeroCopySend + 'static> {
    name: &'static str,
    sub: Subscriber<T>,
    count: u64,
    last: Option<T>,
    /// How the last sample is printed.
    show: fn(&T) -> String,
}

impl<T: Debug + Copy + iceoryx2::prelude::ZeroCopySend + 'static> Probe<T> {
    fn new(node: &vtm_runtime::ports::VtmNode, t: &Topic<T>) -> anyhow::Result<Self> {
        Ok(Probe {
            name: t.spec.name,
            sub: Subscriber::new(node, t)?,
            count: 0,
            last: None,
            show: |v| format!("{v:?}"),
        })
    }
    fn poll(&mut self) -> anyhow::Result<()> {
        let (c, l) = (&mut self.count, &mut self.last);
        self.sub.drain(|v| {
            *c += 1;
            *l = Some(*v);
        })?;
        Ok(())
    }
    fn print(&self, secs: f64) {
        println!(
            "{:<20} {:>6} samples {:>7.1} Hz  last: {:?}",
            self.name,
            self.count,
            self.count as f64 / secs,
            self.last.as_ref().map(self.show)
        );
    }
}

/// The overlay's digest: what vision was doing and how well it saw.
fn overlay_digest(o: &VisionOverlay) -> String {
    format!(
        "seq {} frame {} mode {} rows {} exits {} quality {:.2}",
        o.seq, o.frame_seq, o.mode, o.row_count, o.exit_count, o.segmentation_quality
    )
}

fn main() -> anyhow::Result<()> {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let node = create_node("vtm-probe")?;
    let mut steering = Probe::new(&node, &STEERING)?;
    let mut crossing = Probe::new(&node, &CROSSING)?;
    let mut decision = Probe::new(&node, &DECISION)?;
    let mut odometry = Probe::new(&node, &ODOMETRY)?;
    let mut compass = Probe::new(&node, &COMPASS)?;
    let mut truth = Probe::new(&node, &GROUND_TRUTH)?;
    let mut overlay = Probe {
        show: overlay_digest,
        ..Probe::new(&node, &VISION_OVERLAY)?
    };
    let frames = FrameSubscriber::new(&node, &CAMERA_FRAME)?;
    let (mut nframes, mut last_header) = (0u64, None);
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < secs {
        steering.poll()?;
        crossing.poll()?;
        decision.poll()?;
        odometry.poll()?;
        compass.poll()?;
        truth.poll()?;
        overlay.poll()?;
        while let Some(f) = frames.next()? {
            nframes += 1;
            last_header = Some(*f.user_header());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let s = start.elapsed().as_secs_f64();
    println!(
        "{:<20} {:>6} samples {:>7.1} Hz  last: {:?}",
        "camera/frame",
        nframes,
        nframes as f64 / s,
        last_header
    );
    steering.print(s);
    crossing.print(s);
    decision.print(s);
    odometry.print(s);
    compass.print(s);
    truth.print(s);
    overlay.print(s);
    Ok(())
}
