//! Typed iceoryx2 ports built from the [`vtm_shared::topics`] contracts.
//!
//! Every publisher owns a notifier on the topic's event service and notifies
//! after each send; every subscriber owns a listener, so consumers sleep in a
//! WaitSet ([`crate::runtime::EventLoop`]) and never busy-poll.

use std::fmt::Debug;
use std::mem::MaybeUninit;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::error::{IpcError, IpcErrorKind};
use vtm_shared::payloads::FrameHeader;
use vtm_shared::topics::{Topic, TopicSpec};

/// The iceoryx2 service flavour used by every process (inter-process).
pub type Svc = ipc::Service;
/// A node of this project.
pub type VtmNode = Node<Svc>;
/// A received camera frame, borrowed in place from shared memory.
pub type FrameSample = Sample<Svc, [u8], FrameHeader>;

fn make_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| {
        IpcError::new(
            IpcErrorKind::Open,
            name,
            format!("invalid service name: {e:?}"),
        )
    })
}

fn open_event(node: &VtmNode, spec: &TopicSpec, ename: &str) -> Result<PortFactoryEvent, IpcError> {
    let name = make_name(ename)?;
    node.service_builder(&name)
        .event()
        .max_notifiers(spec.qos.max_publishers + 2)
        .max_listeners(spec.qos.max_subscribers + 2)
        .max_nodes(spec.qos.max_nodes)
        .open_or_create()
        .map_err(|e| IpcError::open(ename, e))
}

type PortFactoryEvent = iceoryx2::service::port_factory::event::PortFactory<Svc>;
macro_rules! apply_qos {
    ($builder:expr, $q:expr) => {
        $builder
            .history_size($q.history_size)
            .subscriber_max_buffer_size($q.subscriber_max_buffer_size)
            .subscriber_max_borrowed_samples($q.subscriber_max_borrowed_samples)
            .max_publishers($q.max_publishers)
            .max_subscribers($q.max_subscribers)
            .max_nodes($q.max_nodes)
            .enable_safe_overflow($q.safe_overflow)
    };
}

type PubSubFactory<T, U> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, T, U>;

/// The names of a topic's pub-sub and event services in namespace `ns`.
fn names(spec: &TopicSpec, ns: &str) -> (String, String) {
    (spec.service_name_in(ns), spec.event_name_in(ns))
}

fn open_struct<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &VtmNode,
    spec: &TopicSpec,
    sname: &str,
) -> Result<PubSubFactory<T, ()>, IpcError> {
    apply_qos!(
        node.service_builder(&make_name(sname)?)
            .publish_subscribe::<T>(),
        spec.qos
    )
    .open_or_create()
    .map_err(|e| IpcError::open(sname, e))
}

fn open_frames(
    node: &VtmNode,
    spec: &TopicSpec,
    sname: &str,
) -> Result<PubSubFactory<[u8], FrameHeader>, IpcError> {
    apply_qos!(
        node.service_builder(&make_name(sname)?)
            .publish_subscribe::<[u8]>()
            .user_header::<FrameHeader>(),
        spec.qos
    )
    .open_or_create()
    .map_err(|e| IpcError::open(sname, e))
}

fn notifier(node: &VtmNode, spec: &TopicSpec, ename: &str) -> Result<Notifier<Svc>, IpcError> {
    open_event(node, spec, ename)?
        .notifier_builder()
        .create()
        .map_err(|e| IpcError::port(ename, "notifier", e))
}

fn listener(node: &VtmNode, spec: &TopicSpec, ename: &str) -> Result<Listener<Svc>, IpcError> {
    open_event(node, spec, ename)?
        .listener_builder()
        .create()
        .map_err(|e| IpcError::port(ename, "listener", e))
}

/// Publisher of a fixed-size payload, with its wake-up notifier.
pub struct Publisher<T: Debug + ZeroCopySend + Copy + 'static> {
    name: String,
    publisher: IoxPublisher<Svc, T, ()>,
    notifier: Notifier<Svc>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Publisher<T> {
    /// Opens (or creates, with the contract's QoS) the topic and a publisher
    /// on it, in the namespace of `$VTM_NS` (see [`vtm_shared::topics::namespace`]).
    pub fn new(node: &VtmNode, topic: &Topic<T>) -> Result<Self, IpcError> {
        Self::new_in(node, topic, &vtm_shared::topics::namespace())
    }

    /// Opens the port in namespace `ns`.
    pub fn new_in(node: &VtmNode, topic: &Topic<T>, ns: &str) -> Result<Self, IpcError> {
        let spec = topic.spec;
        let (sname, ename) = names(&spec, ns);
        let publisher = open_struct::<T>(node, &spec, &sname)?
            .publisher_builder()
            .max_loaned_samples(spec.qos.publisher_max_loaned_samples)
            .create()
            .map_err(|e| IpcError::port(&sname, "publisher", e))?;
        Ok(Publisher {
            notifier: notifier(node, &spec, &ename)?,
            name: sname,
            publisher,
        })
    }

    /// Sends a copy of `value` (payloads are small) and wakes the subscribers.
    /// Returns the number of subscribers reached.
    pub fn send(&self, value: &T) -> Result<usize, IpcError> {
        let n = self
            .publisher
            .send_copy(*value)
            .map_err(|e| IpcError::io(&self.name, "send", e))?;
        self.notify();
        Ok(n)
    }

    fn notify(&self) {
        // A failed notification only delays the subscriber until its timeout.
        let _ = self.notifier.notify();
    }
}

/// Subscriber of a fixed-size payload, with its wake-up listener.
pub struct Subscriber<T: Debug + ZeroCopySend + Copy + 'static> {
    name: String,
    subscriber: IoxSubscriber<Svc, T, ()>,
    listener: Listener<Svc>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Subscriber<T> {
    /// Opens (or creates, with the contract's QoS) the topic and a subscriber
    /// on it, in the namespace of `$VTM_NS` (see [`vtm_shared::topics::namespace`]).
    pub fn new(node: &VtmNode, topic: &Topic<T>) -> Result<Self, IpcError> {
        Self::new_in(node, topic, &vtm_shared::topics::namespace())
    }

    /// Opens the port in namespace `ns`.
    pub fn new_in(node: &VtmNode, topic: &Topic<T>, ns: &str) -> Result<Self, IpcError> {
        let spec = topic.spec;
        let (sname, ename) = names(&spec, ns);
        let subscriber = open_struct::<T>(node, &spec, &sname)?
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::port(&sname, "subscriber", e))?;
        Ok(Subscriber {
            listener: listener(node, &spec, &ename)?,
            name: sname,
            subscriber,
        })
    }

    /// The listener to attach to an [`crate::runtime::EventLoop`].
    pub fn listener(&self) -> &Listener<Svc> {
        &self.listener
    }

    /// Calls `f` with every sample waiting, oldest first; returns how many.
    pub fn drain(&self, mut f: impl FnMut(&T)) -> Result<usize, IpcError> {
        let mut n = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    n += 1;
                    f(sample.payload());
                }
                Ok(None) => return Ok(n),
                Err(e) => return Err(IpcError::io(&self.name, "receive", e)),
            }
        }
    }

    /// The newest waiting sample, dropping older ones.
    pub fn latest(&self) -> Result<Option<T>, IpcError> {
        let mut last = None;
        self.drain(|v| last = Some(*v))?;
        Ok(last)
    }
}

/// Publisher of camera frames: writes straight into the loaned shared memory.
pub struct FramePublisher {
    name: String,
    publisher: IoxPublisher<Svc, [u8], FrameHeader>,
    notifier: Notifier<Svc>,
    len: usize,
}

impl FramePublisher {
    /// Opens the port in the namespace of `$VTM_NS` (see [`vtm_shared::topics::namespace`]).
    pub fn new(node: &VtmNode, topic: &Topic<[u8]>) -> Result<Self, IpcError> {
        Self::new_in(node, topic, &vtm_shared::topics::namespace())
    }

    /// Opens the port in namespace `ns`.
    pub fn new_in(node: &VtmNode, topic: &Topic<[u8]>, ns: &str) -> Result<Self, IpcError> {
        let spec = topic.spec;
        let (sname, ename) = names(&spec, ns);
        let len = spec.slice_len.unwrap_or(vtm_shared::payloads::FRAME_BYTES);
        let publisher = open_frames(node, &spec, &sname)?
            .publisher_builder()
            .initial_max_slice_len(len)
            .max_loaned_samples(spec.qos.publisher_max_loaned_samples)
            .create()
            .map_err(|e| IpcError::port(&sname, "publisher", e))?;
        Ok(FramePublisher {
            notifier: notifier(node, &spec, &ename)?,
            name: sname,
            publisher,
            len,
        })
    }

    /// The frame length in bytes every loaned sample has.
    pub fn frame_len(&self) -> usize {
        self.len
    }

    /// Loans a frame (zeroed), lets `fill` write it in place, sends it with
    /// `header` and wakes the subscribers. When `fill` fails nothing is sent.
    /// Returns the number of subscribers reached.
    pub fn publish_with<E>(
        &self,
        header: FrameHeader,
        fill: impl FnOnce(&mut [u8]) -> Result<(), E>,
    ) -> Result<Result<usize, E>, IpcError> {
        let mut sample = self
            .publisher
            .loan_slice(self.len)
            .map_err(|e| IpcError::io(&self.name, "loan", e))?;
        *sample.user_header_mut() = header;
        if let Err(e) = fill(sample.payload_mut()) {
            return Ok(Err(e));
        }
        self.send(sample).map(Ok)
    }

    /// [`FramePublisher::publish_with`] without zeroing the loaned frame
    /// first: `fill` writes straight into uninitialised shared memory, which
    /// only a [`FillFrame`] implementor (an `unsafe impl`) may do.
    pub fn publish_filled<F: FillFrame>(
        &self,
        header: FrameHeader,
        fill: F,
    ) -> Result<Result<usize, F::Error>, IpcError> {
        self.publish_filled_stamped(fill, || header)
    }

    /// [`FramePublisher::publish_filled`] with the header made by `header`
    /// after `fill` returned, just before the send: a camera whose frame
    /// exists only once drawn (the simulated camera renders it) stamps its
    /// capture time there (see [`FrameHeader::capture_time_ns`]).
    pub fn publish_filled_stamped<F: FillFrame>(
        &self,
        fill: F,
        header: impl FnOnce() -> FrameHeader,
    ) -> Result<Result<usize, F::Error>, IpcError> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(self.len)
            .map_err(|e| IpcError::io(&self.name, "loan", e))?;
        if let Err(e) = fill.fill(sample.payload_mut()) {
            return Ok(Err(e));
        }
        *sample.user_header_mut() = header();
        // SAFETY: `FillFrame::fill` returned Ok, which its (unsafe) trait
        // contract defines as every byte of the slice written.
        let sample = unsafe { sample.assume_init() };
        self.send(sample).map(Ok)
    }

    fn send(
        &self,
        sample: iceoryx2::sample_mut::SampleMut<Svc, [u8], FrameHeader>,
    ) -> Result<usize, IpcError> {
        let n = sample
            .send()
            .map_err(|e| IpcError::io(&self.name, "send", e))?;
        let _ = self.notifier.notify();
        Ok(n)
    }
}

/// Something that writes a whole frame into uninitialised memory, for
/// [`FramePublisher::publish_filled`].
///
/// # Safety
///
/// When [`FillFrame::fill`] returns `Ok`, it must have written every byte of
/// `buf`, whatever its length. Returning `Err` (for instance because `buf`
/// is not the size it renders) is always allowed.
pub unsafe trait FillFrame {
    type Error;
    fn fill(self, buf: &mut [MaybeUninit<u8>]) -> Result<(), Self::Error>;
}

/// A frame that is ready in the producer's memory, copied into the loan
/// (a recording being replayed, a benchmark's pattern). A source of another
/// length is refused.
pub struct CopyFrame<'a>(pub &'a [u8]);

/// A [`CopyFrame`] of the wrong length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLenMismatch {
    pub source_bytes: usize,
    pub frame_bytes: usize,
}

impl std::fmt::Display for FrameLenMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a frame of {} bytes cannot fill a {}-byte camera frame",
            self.source_bytes, self.frame_bytes
        )
    }
}

impl std::error::Error for FrameLenMismatch {}

// SAFETY: returns Ok only when the lengths match, after writing every byte.
unsafe impl FillFrame for CopyFrame<'_> {
    type Error = FrameLenMismatch;
    fn fill(self, buf: &mut [MaybeUninit<u8>]) -> Result<(), FrameLenMismatch> {
        if self.0.len() != buf.len() {
            return Err(FrameLenMismatch {
                source_bytes: self.0.len(),
                frame_bytes: buf.len(),
            });
        }
        // SAFETY: both slices are `len` bytes (checked above), `buf` is
        // exclusively borrowed so they cannot overlap, and `MaybeUninit<u8>`
        // has the layout of `u8`. One memcpy, as `copy_from_slice` would be
        // (`<[MaybeUninit<u8>]>::write_copy_of_slice` needs Rust 1.93, above
        // the workspace's MSRV).
        unsafe {
            std::ptr::copy_nonoverlapping(self.0.as_ptr(), buf.as_mut_ptr().cast::<u8>(), buf.len())
        };
        Ok(())
    }
}

/// Subscriber of camera frames: samples are read in place, never copied.
pub struct FrameSubscriber {
    name: String,
    subscriber: IoxSubscriber<Svc, [u8], FrameHeader>,
    listener: Listener<Svc>,
}

impl FrameSubscriber {
    /// Opens the port in the namespace of `$VTM_NS` (see [`vtm_shared::topics::namespace`]).
    pub fn new(node: &VtmNode, topic: &Topic<[u8]>) -> Result<Self, IpcError> {
        Self::new_in(node, topic, &vtm_shared::topics::namespace())
    }

    /// Opens the port in namespace `ns`.
    pub fn new_in(node: &VtmNode, topic: &Topic<[u8]>, ns: &str) -> Result<Self, IpcError> {
        let spec = topic.spec;
        let (sname, ename) = names(&spec, ns);
        let subscriber = open_frames(node, &spec, &sname)?
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::port(&sname, "subscriber", e))?;
        Ok(FrameSubscriber {
            listener: listener(node, &spec, &ename)?,
            name: sname,
            subscriber,
        })
    }

    pub fn listener(&self) -> &Listener<Svc> {
        &self.listener
    }

    /// The newest waiting frame (older ones are released unread), borrowed
    /// from shared memory: `sample.payload()` is the publisher's buffer.
    pub fn latest(&self) -> Result<Option<FrameSample>, IpcError> {
        let mut last: Option<FrameSample> = None;
        loop {
            match self.subscriber.receive() {
                Ok(Some(s)) => last = Some(s),
                Ok(None) => return Ok(last),
                // Holding `last` uses up the borrow budget: return it and
                // let the next call drain the rest.
                Err(_) if last.is_some() => return Ok(last),
                Err(e) => return Err(IpcError::io(&self.name, "receive", e)),
            }
        }
    }

    /// The next waiting frame in order, if any.
    pub fn next(&self) -> Result<Option<FrameSample>, IpcError> {
        self.subscriber
            .receive()
            .map_err(|e| IpcError::io(&self.name, "receive", e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtm_shared::payloads::{source_kind, Steering, FRAME_BYTES};
    use vtm_shared::topics::{CAMERA_FRAME, STEERING};

    fn unique_ns() -> String {
        // Each test process gets its own namespace so parallel runs never meet.
        format!("vtmtest{}", std::process::id())
    }

    #[test]
    fn struct_and_frame_round_trip_in_shared_memory() {
        let ns = unique_ns();
        let node = crate::runtime::create_node("ports-test").unwrap();
        let sub = Subscriber::new_in(&node, &STEERING, &ns).unwrap();
        let publ = Publisher::new_in(&node, &STEERING, &ns).unwrap();
        let cmd = Steering {
            seq: 7,
            forward_mps: 0.4,
            turn_rate_radps: -0.1,
            ..Default::default()
        };
        assert_eq!(publ.send(&cmd).unwrap(), 1);
        // The notification is pending on the listener.
        let n = sub
            .listener()
            .timed_wait(|_| {}, std::time::Duration::from_secs(2))
            .unwrap();
        assert!(n >= 1);
        assert_eq!(sub.latest().unwrap(), Some(cmd));
        assert_eq!(sub.latest().unwrap(), None);

        let fsub = FrameSubscriber::new_in(&node, &CAMERA_FRAME, &ns).unwrap();
        let fpub = FramePublisher::new_in(&node, &CAMERA_FRAME, &ns).unwrap();
        let header = FrameHeader::rgb8(3, 99, source_kind::SIM);
        let sent = fpub
            .publish_with::<()>(header, |buf| {
                assert_eq!(buf.len(), FRAME_BYTES);
                assert!(buf.iter().all(|&b| b == 0), "loaned zeroed");
                for (i, b) in buf.iter_mut().enumerate() {
                    *b = (i % 251) as u8;
                }
                Ok(())
            })
            .unwrap()
            .unwrap();
        assert_eq!(sent, 1);
        // A filler that refuses a frame of the wrong size sends nothing.
        struct Pattern(usize);
        // SAFETY: returns Ok only after writing every byte of `buf`.
        unsafe impl FillFrame for Pattern {
            type Error = String;
            fn fill(self, buf: &mut [MaybeUninit<u8>]) -> Result<(), String> {
                if buf.len() != self.0 {
                    return Err(format!("buffer {} bytes, frame {}", buf.len(), self.0));
                }
                for (i, b) in buf.iter_mut().enumerate() {
                    b.write((i % 251) as u8);
                }
                Ok(())
            }
        }
        let refused = fpub
            .publish_filled(
                FrameHeader::rgb8(9, 99, source_kind::SIM),
                Pattern(320 * 240 * 3),
            )
            .unwrap();
        assert_eq!(
            refused,
            Err(format!("buffer {FRAME_BYTES} bytes, frame 230400"))
        );
        // A second frame queued behind the first: `latest` returns the newer one.
        let h2 = FrameHeader::rgb8(4, 100, source_kind::SIM);
        fpub.publish_filled(h2, Pattern(FRAME_BYTES))
            .unwrap()
            .unwrap();
        let frame = fsub.latest().unwrap().expect("frame arrives");
        assert_eq!(frame.user_header().seq, 4, "the newest frame wins");
        let header = h2;
        assert_eq!(*frame.user_header(), header);
        assert_eq!(frame.payload().len(), FRAME_BYTES);
        assert!(frame
            .payload()
            .iter()
            .enumerate()
            .all(|(i, &b)| b == (i % 251) as u8));
    }

    #[test]
    fn a_stamped_frame_gets_its_header_after_it_is_filled() {
        let ns = format!("{}stamp", unique_ns());
        let node = crate::runtime::create_node("ports-stamp-test").unwrap();
        let fsub = FrameSubscriber::new_in(&node, &CAMERA_FRAME, &ns).unwrap();
        let fpub = FramePublisher::new_in(&node, &CAMERA_FRAME, &ns).unwrap();
        let filled = std::cell::Cell::new(false);
        struct Marks<'a>(&'a std::cell::Cell<bool>);
        // SAFETY: returns Ok only after writing every byte of `buf`.
        unsafe impl FillFrame for Marks<'_> {
            type Error = ();
            fn fill(self, buf: &mut [MaybeUninit<u8>]) -> Result<(), ()> {
                buf.iter_mut().for_each(|b| {
                    b.write(7);
                });
                self.0.set(true);
                Ok(())
            }
        }
        let mut header_made_after_fill = None;
        fpub.publish_filled_stamped(Marks(&filled), || {
            header_made_after_fill = Some(filled.get());
            FrameHeader::rgb8(5, 1234, source_kind::SIM)
        })
        .unwrap()
        .unwrap();
        assert_eq!(header_made_after_fill, Some(true));
        let frame = fsub.latest().unwrap().expect("frame arrives");
        assert_eq!(frame.user_header().capture_time_ns, 1234);
        assert!(frame.payload().iter().all(|&b| b == 7));
        // A fill that fails sends nothing and never makes the header.
        let refused = fpub
            .publish_filled_stamped(CopyFrame(&[1, 2, 3]), || unreachable!("no header"))
            .unwrap();
        assert!(refused.is_err());
        assert!(fsub.latest().unwrap().is_none());
    }
}
