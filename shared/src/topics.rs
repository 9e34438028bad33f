//! Every topic of the pipeline: its name, payload type and QoS, in one place.
//!
//! Services never spell a service name or a QoS value: they open ports through
//! `vtm_runtime::ports` with one of the [`Topic`] constants below. QoS is fixed by
//! whichever process creates a service first, so creators and openers must
//! agree; defining it here makes them agree.
//!
//! Names are `<namespace>/<topic>` where the namespace comes from the
//! environment variable `VTM_NS` (default `vtm`), so that parallel test runs
//! and launches never see each other.

use std::marker::PhantomData;

use crate::payloads::*;

/// Quality of service of a publish-subscribe topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub history_size: usize,
    pub subscriber_max_buffer_size: usize,
    pub subscriber_max_borrowed_samples: usize,
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub max_nodes: usize,
    /// Safe overflow: a full subscriber buffer drops its oldest sample
    /// instead of blocking the publisher. On for every topic: a killed
    /// subscriber must never freeze a publisher. Reliability for crossings and
    /// decisions comes from re-sending until acknowledged, not from blocking.
    pub safe_overflow: bool,
    /// Samples a publisher may hold loaned at once.
    pub publisher_max_loaned_samples: usize,
}

/// The static description of a topic, independent of its payload type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    /// Name below the namespace, e.g. `camera/frame`.
    pub name: &'static str,
    /// The payload type's versioned type name.
    pub type_name: &'static str,
    pub qos: Qos,
    /// For slice payloads: the number of bytes a sample holds.
    pub slice_len: Option<usize>,
}

impl TopicSpec {
    /// The full iceoryx2 service name for the namespace in `VTM_NS`.
    pub fn service_name(&self) -> String {
        self.service_name_in(&namespace())
    }

    /// The full service name in namespace `ns`.
    pub fn service_name_in(&self, ns: &str) -> String {
        format!("{ns}/{}", self.name)
    }

    /// The name of the event service that wakes this topic's subscribers.
    pub fn event_name(&self) -> String {
        self.event_name_in(&namespace())
    }

    /// The event service name in namespace `ns`.
    pub fn event_name_in(&self, ns: &str) -> String {
        format!("{ns}/{}/event", self.name)
    }
}

/// A typed topic: a [`TopicSpec`] tied to its payload type.
#[derive(Debug)]
pub struct Topic<T: ?Sized> {
    pub spec: TopicSpec,
    _payload: PhantomData<fn() -> *const T>,
}

impl<T: ?Sized> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T: ?Sized> Copy for Topic<T> {}

impl<T: ?Sized> Topic<T> {
    const fn new(spec: TopicSpec) -> Self {
        Topic {
            spec,
            _payload: PhantomData,
        }
    }
}

/// The namespace for service names: `$VTM_NS`, or `vtm`.
pub fn namespace() -> String {
    match std::env::var("VTM_NS") {
        Ok(ns) if !ns.is_empty() => ns,
        _ => "vtm".to_string(),
    }
}

const SMALL: Qos = Qos {
    history_size: 1,
    subscriber_max_buffer_size: 16,
    subscriber_max_borrowed_samples: 2,
    max_publishers: 2,
    max_subscribers: 6,
    max_nodes: 16,
    safe_overflow: true,
    publisher_max_loaned_samples: 2,
};

/// Camera frames: 640x480 RGB8 as a `[u8]` slice with a [`FrameHeader`].
/// No history (a stale frame is useless), two buffered frames per subscriber.
pub const CAMERA_FRAME: Topic<[u8]> = Topic::new(TopicSpec {
    name: "camera/frame",
    type_name: "vtm.FrameHeader.v1+[u8]",
    qos: Qos {
        history_size: 0,
        subscriber_max_buffer_size: 2,
        // `FrameSubscriber::latest` holds one frame while taking the next.
        subscriber_max_borrowed_samples: 2,
        max_publishers: 2,
        max_subscribers: 3,
        max_nodes: 16,
        safe_overflow: true,
        publisher_max_loaned_samples: 1,
    },
    slice_len: Some(FRAME_BYTES),
});

/// Velocity commands from vision to the base driver.
pub const STEERING: Topic<Steering> = Topic::new(TopicSpec {
    name: "vision/steering",
    type_name: "vtm.Steering.v2",
    qos: SMALL,
    slice_len: None,
});

/// Crossing descriptions from vision to the explorer (re-sent until decided).
pub const CROSSING: Topic<CrossingDescription> = Topic::new(TopicSpec {
    name: "vision/crossing",
    type_name: "vtm.CrossingDescription.v1",
    qos: Qos {
        history_size: 4,
        ..SMALL
    },
    slice_len: None,
});

/// Exit decisions from the explorer to vision (re-published periodically).
pub const DECISION: Topic<ExitDecision> = Topic::new(TopicSpec {
    name: "explorer/decision",
    type_name: "vtm.ExitDecision.v1",
    qos: Qos {
        history_size: 4,
        ..SMALL
    },
    slice_len: None,
});

/// Odometry from the base driver.
pub const ODOMETRY: Topic<Odometry> = Topic::new(TopicSpec {
    name: "base/odometry",
    type_name: "vtm.Odometry.v1",
    qos: SMALL,
    slice_len: None,
});

/// Compass heading from the base driver.
pub const COMPASS: Topic<CompassHeading> = Topic::new(TopicSpec {
    name: "base/compass",
    type_name: "vtm.CompassHeading.v1",
    qos: SMALL,
    slice_len: None,
});

/// The simulator's true pose (simulation only).
pub const GROUND_TRUTH: Topic<GroundTruthPose> = Topic::new(TopicSpec {
    name: "sim/ground_truth",
    type_name: "vtm.GroundTruthPose.v1",
    qos: SMALL,
    slice_len: None,
});

/// What vision saw in each frame it processed, for drawing over the frame
/// (the recorder and the live view): latest only matters.
pub const VISION_OVERLAY: Topic<VisionOverlay> = Topic::new(TopicSpec {
    name: "vision/overlay",
    type_name: "vtm.VisionOverlay.v2",
    qos: SMALL,
    slice_len: None,
});

/// Every topic, for tools (launch-file checks, cleanup, docs).
pub const ALL: &[TopicSpec] = &[
    CAMERA_FRAME.spec,
    STEERING.spec,
    CROSSING.spec,
    VISION_OVERLAY.spec,
    DECISION.spec,
    ODOMETRY.spec,
    COMPASS.spec,
    GROUND_TRUTH.spec,
];

/// Looks a topic up by its name below the namespace (`camera/frame`).
pub fn by_name(name: &str) -> Option<&'static TopicSpec> {
    ALL.iter().find(|t| t.name == name)
}

/// The ports a service binary opens: what the launcher checks a launch file against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServicePorts {
    pub binary: &'static str,
    pub publishes: &'static [&'static str],
    pub subscribes: &'static [&'static str],
}

/// The ports of every service binary of the project. A recorded-data feeder
/// or any other binary declares its ports in the launch file instead.
pub const SERVICES: &[ServicePorts] = &[
    ServicePorts {
        binary: "vtm-sim",
        publishes: &["sim/ground_truth"],
        subscribes: &[],
    },
    ServicePorts {
        binary: "vtm-camera",
        publishes: &["camera/frame"],
        // Only with `--source sim`; the launcher checks the sim source's needs
        // through `SIM_CAMERA` below.
        subscribes: &[],
    },
    ServicePorts {
        binary: "vtm-base",
        publishes: &["base/odometry", "base/compass"],
        subscribes: &["vision/steering"],
    },
    ServicePorts {
        binary: "vtm-vision",
        publishes: &["vision/steering", "vision/crossing", "vision/overlay"],
        subscribes: &[
            "camera/frame",
            "base/compass",
            "base/odometry",
            "explorer/decision",
        ],
    },
    ServicePorts {
        binary: "vtm-explorer",
        publishes: &["explorer/decision"],
        subscribes: &["vision/crossing"],
    },
    // The recorder and the live view tap every topic that is there and need
    // none (a robot has no `sim/ground_truth`): nothing to wire.
    ServicePorts {
        binary: "vtm-record",
        publishes: &[],
        subscribes: &[],
    },
    ServicePorts {
        binary: "vtm-view",
        publishes: &[],
        subscribes: &[],
    },
];

/// The ports of the recorded-data feeder `vtm-replay --replace camera`: it
/// stands in for `vtm-camera`. With `--step` it also reads vision's steering
/// (one per processed frame), crossings and the explorer's decisions, to
/// publish the next frame only once vision is done with the last one.
pub const REPLAY_CAMERA: ServicePorts = ServicePorts {
    binary: "vtm-replay",
    publishes: &["camera/frame"],
    subscribes: &[],
};

/// `vtm-replay --replace camera,base`: it stands in for `vtm-camera` and
/// `vtm-base` (frames, odometry, compass); no robot, no simulator.
pub const REPLAY_CAMERA_BASE: ServicePorts = ServicePorts {
    binary: "vtm-replay",
    publishes: &["camera/frame", "base/odometry", "base/compass"],
    subscribes: &[],
};

/// `vtm-replay --replace base`: odometry and compass only.
pub const REPLAY_BASE: ServicePorts = ServicePorts {
    binary: "vtm-replay",
    publishes: &["base/odometry", "base/compass"],
    subscribes: &[],
};

/// The ports of `vtm-camera --source sim`, which renders from the true pose.
pub const SIM_CAMERA: ServicePorts = ServicePorts {
    binary: "vtm-camera",
    publishes: &["camera/frame"],
    subscribes: &["sim/ground_truth"],
};

/// The declared ports of a project binary.
pub fn ports_of(binary: &str) -> Option<&'static ServicePorts> {
    SERVICES.iter().find(|s| s.binary == binary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_declared() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                assert_ne!(a.name, b.name);
            }
        }
        let extra = [
            &SIM_CAMERA,
            &REPLAY_CAMERA,
            &REPLAY_CAMERA_BASE,
            &REPLAY_BASE,
        ];
        for s in SERVICES.iter().chain(extra) {
            for t in s.publishes.iter().chain(s.subscribes) {
                assert!(by_name(t).is_some(), "{} names unknown topic {t}", s.binary);
            }
        }
    }

    #[test]
    fn every_subscription_has_a_publisher() {
        for s in SERVICES.iter().chain([&SIM_CAMERA]) {
            for t in s.subscribes {
                assert!(
                    SERVICES.iter().any(|p| p.publishes.contains(t)),
                    "nobody publishes {t}"
                );
            }
        }
    }

    #[test]
    fn history_fits_the_buffer() {
        // iceoryx2 rejects a history larger than the subscriber buffer.
        for t in ALL {
            assert!(
                t.qos.history_size <= t.qos.subscriber_max_buffer_size,
                "{}",
                t.name
            );
            assert!(
                t.qos.safe_overflow,
                "{}: safe overflow must stay on",
                t.name
            );
        }
    }
}
