//! Typed channels over a pub-sub service plus its `/ready` event service.
//!
//! - [`Sender<T>`]: publisher + notifier. [`Sender::send`] writes the value into a sample loaned
//!   beforehand, delivers it, then loans the next one (so that loaning, and reclaiming what the
//!   subscribers released, is not on the way of the next delivery: about 0.15 µs less per
//!   sample here) and signals the event (cheap when the receiver has not yet consumed the
//!   previous signal: iceoryx2 coalesces pending notifications into one atomic flag).
//! - [`Receiver<T>`]: subscriber + listener. [`Receiver::try_recv`] returns a copy of the value
//!   and hands the sample back to the publisher only at the next receive (again off the way of
//!   the delivery). It never blocks,
//!   [`Receiver::recv_timeout`] blocks on the event while empty (idle phases),
//!   [`Receiver::poll_for`] busy-polls (while a squeeze streams: ~1 µs instead of ~60-120 µs
//!   wake-ups, measured in BENCHMARKS.md).
//! - [`wait_any`]: blocks until any of several receivers has data (one iceoryx2 WaitSet).
//!
//! # Quality of service (fixed per [`Topic`])
//! | topic | subscriber buffer | delivery | publishers | subscribers |
//! |---|---|---|---|---|
//! | `gripper_samples` | 4096 | lossless | 2 | 2 (estimator, orchestrator) |
//! | `estimates` | 1024 | latest wins (safe overflow) | 2 | 8 (orchestrator, observers) |
//! | `commands` | 64 | lossless | 2 | 1 (the device node) |
//! | `results` | 64 | lossless | 2 | 1 (the orchestrator) |
//! | `heartbeat` | 16 | latest wins (safe overflow) | 4 | 8 |
//! | `verdicts` | 64 | lossless | 2 | 1 (the device node) |
//!
//! Lossless: no safe overflow; a full subscriber buffer makes `send` retry until the
//! subscriber takes samples, for at most the send timeout (default 2 s, see
//! [`Sender::open_with_timeout`]); then `send` fails with [`IpcError::Backpressure`] (that
//! subscriber is stuck or dead). So that no foreign reader can stall the control path, a
//! lossless topic admits only its control readers (a further subscriber is refused when it is
//! created; a dead reader's port is removed before its node is restarted), and the topics an
//! observer may read never wait for their readers: on `estimates` a reader that falls behind
//! loses the oldest messages (a squeeze's final estimate is its last message, so the
//! orchestrator, which drains every wake-up, keeps it). Up to 16 listeners per topic. A
//! subscriber only receives what was sent after it was created (no history): create receivers
//! before commanding the peer that produces.
//!
//! # Connection pitfalls (iceoryx2 0.10, measured)
//! - A subscriber connects to a new publisher lazily, on its next receive. Samples queue for
//!   it meanwhile, but **they are lost if the publisher is dropped before that receive**: keep
//!   a `Sender` alive until its messages were taken (e.g. send `Shutdown` on the long-lived
//!   commands sender, not on a sender opened just for it and dropped at once).
//! - [`Sender::open`] signals `/ready` once, so receivers blocked in `recv_timeout`/`wait_any`
//!   wake (with no data) and connect; callers must treat a wake-up without data as normal.

use std::cell::RefCell;
use std::marker::PhantomData;
use std::mem::MaybeUninit;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{BackpressureAction, SendError};
use iceoryx2::prelude::{
    ipc, BackpressureStrategy, CallbackProgression, ServiceName, SignalHandlingMode, WaitSetBuilder,
};
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2::service::port_factory::{event, publish_subscribe, PortFactory as _};

use super::names::Topic;
use super::node::IpcNode;
use super::payload::Message;
use super::{IpcConfig, IpcError};

/// Default time a lossless `send` waits for a full subscriber buffer to drain.
pub const DEFAULT_SEND_TIMEOUT: Duration = Duration::from_secs(2);

struct Qos {
    buffer: usize,
    lossless: bool,
    max_publishers: usize,
    max_subscribers: usize,
}

/// Subscribers of a topic observers may read.
const OBSERVED_SUBSCRIBERS: usize = 8;
const MAX_LISTENERS: usize = 16;

fn qos(topic: Topic) -> Qos {
    match topic {
        Topic::GripperSamples => Qos {
            buffer: 4096,
            lossless: true,
            max_publishers: 2,
            max_subscribers: 2,
        },
        Topic::Estimates => Qos {
            buffer: 1024,
            lossless: false,
            max_publishers: 2,
            max_subscribers: OBSERVED_SUBSCRIBERS,
        },
        Topic::Commands | Topic::Results | Topic::Verdicts => Qos {
            buffer: 64,
            lossless: true,
            max_publishers: 2,
            max_subscribers: 1,
        },
        Topic::Heartbeat => Qos {
            buffer: 16,
            lossless: false,
            max_publishers: 4,
            max_subscribers: OBSERVED_SUBSCRIBERS,
        },
    }
}

fn service_error(service: &str, op: &'static str, cause: impl std::fmt::Debug) -> IpcError {
    IpcError::Service {
        service: service.to_owned(),
        op,
        cause: format!("{cause:?}"),
    }
}

/// The pub-sub service of a topic and its `/ready` event service.
struct Services<T: Message> {
    name: String,
    pubsub: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    events: event::PortFactory<ipc::Service>,
}

/// Opens (or creates) the pub-sub service of `T` and its `/ready` event service.
fn open_services<T: Message>(node: &IpcNode, cfg: &IpcConfig) -> Result<Services<T>, IpcError> {
    let topic = T::TOPIC;
    let q = qos(topic);
    let name = cfg.service_name(topic)?;
    let ready = cfg.ready_name(topic)?;
    let service_name =
        ServiceName::new(&name).map_err(|e| service_error(&name, "naming the service", e))?;
    let ready_name =
        ServiceName::new(&ready).map_err(|e| service_error(&ready, "naming the service", e))?;
    let pubsub = node
        .service_builder(&service_name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(!q.lossless)
        .subscriber_max_buffer_size(q.buffer)
        .history_size(0)
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .open_or_create()
        .map_err(|e| service_error(&name, "opening the publish-subscribe service", e))?;
    let events = node
        .service_builder(&ready_name)
        .event()
        .max_notifiers(q.max_publishers)
        .max_listeners(MAX_LISTENERS)
        .open_or_create()
        .map_err(|e| service_error(&ready, "opening the event service", e))?;
    Ok(Services {
        name,
        pubsub,
        events,
    })
}

/// A sample a port keeps from one call to the next (see [`Sender`] and [`Receiver`]).
struct Held<S>(RefCell<Option<S>>);

impl<S> Held<S> {
    fn new(sample: Option<S>) -> Self {
        Held(RefCell::new(sample))
    }

    fn take(&self) -> Option<S> {
        self.0.borrow_mut().take()
    }

    fn put(&self, sample: Option<S>) {
        *self.0.borrow_mut() = sample;
    }
}

impl<S> std::fmt::Debug for Held<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let held = self.0.try_borrow().map(|s| s.is_some());
        f.debug_tuple("Held").field(&held.ok()).finish()
    }
}

/// Publishes `T` on its topic and signals the topic's `/ready` event.
#[derive(Debug)]
pub struct Sender<T: Message> {
    service: String,
    /// Stamped on every message sent.
    run_id: u32,
    send_timeout: Duration,
    lossless: bool,
    /// The sample the next send writes into, loaned after the previous send (`None` if that
    /// loan failed: the next send loans again and reports why). Declared before the publisher
    /// so that the loan is returned before the publisher goes.
    next: Held<SampleMutUninit<ipc::Service, MaybeUninit<T>, ()>>,
    pubsub: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
}

impl<T: Message> Sender<T> {
    /// A sender on `T::TOPIC` of the cell and arm of `cfg`, with [`DEFAULT_SEND_TIMEOUT`].
    pub fn open(node: &IpcNode, cfg: &IpcConfig) -> Result<Self, IpcError> {
        Self::open_with_timeout(node, cfg, DEFAULT_SEND_TIMEOUT)
    }

    /// As [`Sender::open`], with the longest a lossless send waits for a full subscriber.
    pub fn open_with_timeout(
        node: &IpcNode,
        cfg: &IpcConfig,
        send_timeout: Duration,
    ) -> Result<Self, IpcError> {
        let Services {
            name: service,
            pubsub,
            events,
        } = open_services::<T>(node, cfg)?;
        let publisher = pubsub
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                if info.elapsed_time >= send_timeout {
                    BackpressureAction::DiscardDataAndFail
                } else {
                    BackpressureAction::Retry
                }
            })
            .create()
            .map_err(|e| service_error(&service, "creating the publisher", e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| service_error(&service, "creating the notifier", e))?;
        let sender = Sender {
            service,
            run_id: cfg.run_id,
            send_timeout,
            lossless: qos(T::TOPIC).lossless,
            next: Held::new(publisher.loan_uninit().ok()),
            pubsub,
            publisher,
            notifier,
        };
        // Wake idle receivers so that they connect to the new publisher (see `send`).
        sender.notify()?;
        Ok(sender)
    }

    fn notify(&self) -> Result<(), IpcError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| service_error(&self.service, "notifying", e))
    }

    fn send_once(&self, value: T) -> Result<usize, IpcError> {
        let loaned = match self.next.take() {
            Some(loaned) => loaned,
            None => self
                .publisher
                .loan_uninit()
                .map_err(|e| service_error(&self.service, "loaning a sample", e))?,
        };
        let sent = loaned.write_payload(value).send();
        self.next.put(self.publisher.loan_uninit().ok());
        sent.map_err(|e| match e {
            SendError::UnableToDeliver => IpcError::Backpressure {
                service: self.service.clone(),
                waited: self.send_timeout,
            },
            other => service_error(&self.service, "sending", other),
        })
    }

    /// Delivers `value` to every subscriber and signals `/ready`. Returns how many subscribers
    /// received it (0 when there is none: the value is gone).
    ///
    /// A subscriber connects to a publisher lazily, on its first receive after the publisher
    /// appeared; iceoryx2 drops (without error) a sample for a not-yet-connected subscriber
    /// whose buffer is full. On lossless topics this `send` therefore notices "delivered to
    /// nobody although a subscriber exists", signals the event (so that a blocked receiver
    /// wakes and connects) and retries until delivered or the send timeout passes
    /// ([`IpcError::Backpressure`]). A subscriber that is connected and full makes the send
    /// wait (retry) up to the same timeout.
    pub fn send(&self, mut value: T) -> Result<usize, IpcError> {
        value.set_run_id(self.run_id);
        let mut delivered = self.send_once(value)?;
        if delivered == 0
            && self.lossless
            && self.pubsub.dynamic_config().number_of_subscribers() > 0
        {
            let start = Instant::now();
            while delivered == 0 {
                if start.elapsed() >= self.send_timeout {
                    return Err(IpcError::Backpressure {
                        service: self.service.clone(),
                        waited: self.send_timeout,
                    });
                }
                self.notify()?;
                std::thread::sleep(Duration::from_micros(50));
                delivered = self.send_once(value)?;
            }
        }
        self.notify()?;
        Ok(delivered)
    }

    /// Subscribers currently registered on the service (connected or not yet).
    pub fn subscriber_count(&self) -> usize {
        self.pubsub.dynamic_config().number_of_subscribers()
    }

    /// The pub-sub service name.
    pub fn service_name(&self) -> &str {
        &self.service
    }
}

/// Receives `T` from its topic; can block on the topic's `/ready` event.
#[derive(Debug)]
pub struct Receiver<T: Message> {
    service: String,
    /// Only messages of this run are received (0: of any run).
    run_id: u32,
    /// The sample the last receive copied, handed back to the publisher at the start of the
    /// next receive rather than at once, so that the hand-back (a write into memory the
    /// publisher reads) is not on the way of the delivery. Declared before the subscriber so
    /// that it is returned before the subscriber goes.
    last: Held<Sample<ipc::Service, T, ()>>,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
    _payload: PhantomData<T>,
}

impl<T: Message> Receiver<T> {
    /// A receiver on `T::TOPIC` of the cell and arm of `cfg`.
    pub fn open(node: &IpcNode, cfg: &IpcConfig) -> Result<Self, IpcError> {
        let Services {
            name: service,
            pubsub,
            events,
        } = open_services::<T>(node, cfg)?;
        let subscriber = pubsub
            .subscriber_builder()
            .buffer_size(qos(T::TOPIC).buffer)
            .create()
            .map_err(|e| service_error(&service, "creating the subscriber", e))?;
        let listener = events
            .listener_builder()
            .create()
            .map_err(|e| service_error(&service, "creating the listener", e))?;
        Ok(Receiver {
            service,
            run_id: cfg.run_id,
            last: Held::new(None),
            subscriber,
            listener,
            _payload: PhantomData,
        })
    }

    /// The oldest value of this receiver's run not yet received, if any (values of another
    /// run are dropped, with a warning). Never blocks.
    pub fn try_recv(&self) -> Result<Option<T>, IpcError> {
        loop {
            self.last.put(None);
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    let value = *sample;
                    self.last.put(Some(sample));
                    if self.run_id == 0 || value.run_id() == self.run_id {
                        return Ok(Some(value));
                    }
                    tracing::warn!(
                        service = %self.service,
                        run = value.run_id(),
                        "message of another run dropped"
                    );
                }
                Ok(None) => return Ok(None),
                Err(e) => return Err(service_error(&self.service, "receiving", e)),
            }
        }
    }

    /// The next value, blocking on the `/ready` event while none is there, for at most
    /// `timeout` (`Ok(None)` then). For idle phases: no CPU while waiting, but each wake-up
    /// costs tens of microseconds.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<T>, IpcError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            if let Some(value) = self.try_recv()? {
                return Ok(Some(value));
            }
            let remaining = match deadline {
                Some(deadline) => {
                    let now = Instant::now();
                    if now >= deadline {
                        return Ok(None);
                    }
                    deadline - now
                }
                None => Duration::from_secs(3600),
            };
            match self.listener.timed_wait(|_| {}, remaining) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(service_error(&self.service, "waiting on the event", e)),
            }
        }
    }

    /// The next value, busy-polling for at most `timeout` (`Ok(None)` then). For the streaming
    /// phase of a squeeze: about a microsecond from send to receipt, one core busy meanwhile.
    pub fn poll_for(&self, timeout: Duration) -> Result<Option<T>, IpcError> {
        let start = Instant::now();
        loop {
            if let Some(value) = self.try_recv()? {
                return Ok(Some(value));
            }
            if start.elapsed() >= timeout {
                return Ok(None);
            }
            std::hint::spin_loop();
        }
    }

    /// The pub-sub service name.
    pub fn service_name(&self) -> &str {
        &self.service
    }
}

/// Something [`wait_any`] can wait on: a [`Receiver`] of any payload type.
pub trait Waitable {
    /// The listener of the `/ready` event.
    fn listener(&self) -> &Listener<ipc::Service>;
    /// True when a value is waiting.
    fn has_pending(&self) -> Result<bool, IpcError>;
    /// The pub-sub service name (for errors).
    fn service_name(&self) -> &str;
}

impl<T: Message> Waitable for Receiver<T> {
    fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    fn has_pending(&self) -> Result<bool, IpcError> {
        self.subscriber
            .has_samples()
            .map_err(|e| service_error(&self.service, "checking for samples", e))
    }

    fn service_name(&self) -> &str {
        &self.service
    }
}

/// Blocks until at least one of `receivers` has a value, or `timeout` passes. Returns whether
/// one has a value; the caller then drains them with `try_recv`. A value that is already waiting
/// returns at once. Uses one iceoryx2 WaitSet over the receivers' listeners (created per call:
/// a few microseconds, negligible against the wake-up itself).
pub fn wait_any(receivers: &[&dyn Waitable], timeout: Duration) -> Result<bool, IpcError> {
    let services = || {
        receivers
            .iter()
            .map(|r| r.service_name().to_owned())
            .collect()
    };
    let wait_error = |op, cause: &dyn std::fmt::Debug| IpcError::Wait {
        services: services(),
        op,
        cause: format!("{cause:?}"),
    };
    if receivers.is_empty() {
        return Err(wait_error("waiting", &"no receivers given"));
    }
    for r in receivers {
        if r.has_pending()? {
            return Ok(true);
        }
    }
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| wait_error("creating the WaitSet", &e))?;
    let mut guards = Vec::with_capacity(receivers.len());
    for r in receivers {
        guards.push(
            waitset
                .attach_notification(r.listener())
                .map_err(|e| wait_error("attaching a listener", &e))?,
        );
    }
    waitset
        .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
        .map_err(|e| wait_error("waiting", &e))?;
    drop(guards);
    // Consume the signals so that the next wait blocks again; the data stays queued.
    let mut any = false;
    for r in receivers {
        match r.listener().try_wait(|_| {}) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(service_error(r.service_name(), "consuming the event", e)),
        }
        any |= r.has_pending()?;
    }
    Ok(any)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use std::thread;

    use robots::device::{Device, RawSample};

    use super::*;
    use crate::ipc::node::TestCell;
    use crate::ipc::payload::{
        CommandKind, EstimateMsg, GripperSample, Heartbeat, SampleKind, SkillCommand,
    };
    use crate::ipc::{open_node, NodeKind};

    const LONG: Duration = Duration::from_secs(10);

    fn sample(i: u64) -> GripperSample {
        let raw = RawSample {
            time_s: i as f64 * 1e-3,
            width_mm: 80.0 - i as f64 * 1e-3,
            effort: i as f64,
        };
        GripperSample::sample(42, 0, Device::Robotiq2F85, raw)
    }

    /// Bit-exact identity of a sample (NaN fields compare equal).
    fn bits(s: &GripperSample) -> [u64; 10] {
        [
            s.object_id,
            u64::from(s.attempt),
            u64::from(s.kind),
            u64::from(s.device),
            u64::from(s.run_id),
            s.time_s.to_bits(),
            s.width_mm.to_bits(),
            s.effort.to_bits(),
            s.thickness_mm.to_bits(),
            s.contact_area_mm2.to_bits(),
        ]
    }

    #[test]
    fn ten_thousand_samples_arrive_complete_and_in_order() {
        const N: u64 = 10_000;
        let cell = TestCell::new("stream");
        let cfg = cell.cfg.clone();
        let node = open_node(&cfg, "estimator").unwrap();
        let rx = Receiver::<GripperSample>::open(&node, &cfg).unwrap();

        let producer_cfg = cfg.clone();
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        let producer = thread::spawn(move || {
            let node = open_node(&producer_cfg, "driver").unwrap();
            let tx = Sender::<GripperSample>::open(&node, &producer_cfg).unwrap();
            // The whole stream at once: 10,000 > the 4096 buffer, so the sender must wait.
            let min_delivered = (0..N).map(|i| tx.send(sample(i)).unwrap()).min();
            // A publisher must outlive the receipt of its samples.
            let _ = done_rx.recv_timeout(LONG);
            min_delivered
        });

        let mut next = 0;
        while next < N {
            let got = rx.recv_timeout(LONG).unwrap().expect("stream stalled");
            assert_eq!(bits(&got), bits(&sample(next)), "sample {next}");
            next += 1;
        }
        assert_eq!(rx.try_recv().unwrap(), None);
        done_tx.send(()).unwrap();
        let min_delivered = producer.join().unwrap();
        assert_eq!(min_delivered, Some(1), "every send reached the subscriber");
    }

    #[test]
    fn recv_timeout_wakes_on_a_later_send_and_times_out_when_idle() {
        let cell = TestCell::new("wake");
        let cfg = cell.cfg.clone();
        let node = open_node(&cfg, "driver").unwrap();
        let rx = Receiver::<SkillCommand>::open(&node, &cfg).unwrap();
        assert_eq!(rx.recv_timeout(Duration::from_millis(20)).unwrap(), None);

        let sender_cfg = cfg.clone();
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        let sender = thread::spawn(move || {
            let node = open_node(&sender_cfg, "orchestrator").unwrap();
            let tx = Sender::<SkillCommand>::open(&node, &sender_cfg).unwrap();
            thread::sleep(Duration::from_millis(50));
            let delivered = tx
                .send(SkillCommand::new(7, 1, CommandKind::Approach))
                .unwrap();
            // A publisher must outlive the receipt of its samples.
            let _ = done_rx.recv_timeout(LONG);
            delivered
        });
        let got = rx.recv_timeout(LONG).unwrap().expect("woken by the send");
        assert_eq!((got.seq, got.kind()), (7, Some(CommandKind::Approach)));
        done_tx.send(()).unwrap();
        assert_eq!(sender.join().unwrap(), 1);
        assert_eq!(rx.poll_for(Duration::from_millis(5)).unwrap(), None);
    }

    #[test]
    fn wait_any_reports_the_receiver_that_got_data() {
        let cell = TestCell::new("any");
        let cfg = cell.cfg.clone();
        let node = open_node(&cfg, "orchestrator").unwrap();
        let commands = Receiver::<SkillCommand>::open(&node, &cfg).unwrap();
        let heartbeats = Receiver::<Heartbeat>::open(&node, &cfg).unwrap();
        let both: [&dyn Waitable; 2] = [&commands, &heartbeats];
        assert!(!wait_any(&both, Duration::from_millis(20)).unwrap());

        let sender_cfg = cfg.clone();
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        let sender = thread::spawn(move || {
            let node = open_node(&sender_cfg, "driver").unwrap();
            let tx = Sender::<Heartbeat>::open(&node, &sender_cfg).unwrap();
            thread::sleep(Duration::from_millis(50));
            let delivered = tx.send(Heartbeat::new(NodeKind::Driver, 3, 0.25)).unwrap();
            let _ = done_rx.recv_timeout(LONG);
            delivered
        });
        // Woken first by the new sender (a signal without data, so that receivers connect),
        // then by the heartbeat.
        let start = Instant::now();
        let beat = loop {
            assert!(start.elapsed() < LONG, "no heartbeat");
            if wait_any(&both, LONG).unwrap() {
                assert_eq!(commands.try_recv().unwrap(), None);
                break heartbeats.try_recv().unwrap().expect("has_pending said so");
            }
        };
        assert_eq!((beat.node(), beat.seq), (Some(NodeKind::Driver), 3));
        done_tx.send(()).unwrap();
        assert_eq!(sender.join().unwrap(), 1);
        // The signal was consumed: an idle wait times out again.
        assert!(!wait_any(&both, Duration::from_millis(20)).unwrap());
        assert!(wait_any(&[], Duration::ZERO).is_err());
    }

    #[test]
    fn heartbeats_overflow_keeping_the_latest() {
        let cell = TestCell::new("beat");
        let cfg = cell.cfg.clone();
        let node = open_node(&cfg, "orchestrator").unwrap();
        let rx = Receiver::<Heartbeat>::open(&node, &cfg).unwrap();
        let tx = Sender::<Heartbeat>::open_with_timeout(&node, &cfg, Duration::ZERO).unwrap();
        for seq in 0..100 {
            tx.send(Heartbeat::new(NodeKind::Estimator, seq, f64::NAN))
                .unwrap();
        }
        let mut seqs = Vec::new();
        while let Some(beat) = rx.try_recv().unwrap() {
            seqs.push(beat.seq);
        }
        let buffer = qos(Topic::Heartbeat).buffer as u64;
        assert_eq!(seqs, (100 - buffer..100).collect::<Vec<_>>());
    }

    #[test]
    fn a_full_lossless_buffer_fails_after_the_send_timeout() {
        let cell = TestCell::new("full");
        let cfg = cell.cfg.clone();
        let node = open_node(&cfg, "orchestrator").unwrap();
        let rx = Receiver::<SkillCommand>::open(&node, &cfg).unwrap();
        let tx = Sender::<SkillCommand>::open_with_timeout(&node, &cfg, Duration::from_millis(30))
            .unwrap();
        // Connected subscriber (it received once since the publisher appeared), never reading.
        assert_eq!(rx.try_recv().unwrap(), None);
        let buffer = qos(Topic::Commands).buffer as u64;
        for seq in 0..buffer {
            assert_eq!(
                tx.send(SkillCommand::new(seq, 0, CommandKind::Approach))
                    .unwrap(),
                1
            );
        }
        match tx.send(SkillCommand::new(buffer, 0, CommandKind::Approach)) {
            Err(IpcError::Backpressure { service, .. }) => {
                assert_eq!(service, cfg.service_name(Topic::Commands).unwrap())
            }
            other => panic!("expected backpressure, got {other:?}"),
        }
    }

    #[test]
    fn a_foreign_reader_can_neither_join_the_control_path_nor_stall_an_observed_topic() {
        let cell = TestCell::new("foreign");
        let cfg = cell.cfg.clone();
        let node = open_node(&cfg, "driver").unwrap();
        let _driver = Receiver::<SkillCommand>::open(&node, &cfg).unwrap();
        assert!(matches!(
            Receiver::<SkillCommand>::open(&node, &cfg),
            Err(IpcError::Service { .. })
        ));
        let _estimator = Receiver::<GripperSample>::open(&node, &cfg).unwrap();
        let _orchestrator = Receiver::<GripperSample>::open(&node, &cfg).unwrap();
        assert!(Receiver::<GripperSample>::open(&node, &cfg).is_err());
        // A reader of the estimates that never reads: sends go on at once, and the reader
        // that drains keeps the newest.
        let stalled = Receiver::<EstimateMsg>::open(&node, &cfg).unwrap();
        let reader = Receiver::<EstimateMsg>::open(&node, &cfg).unwrap();
        let tx =
            Sender::<EstimateMsg>::open_with_timeout(&node, &cfg, Duration::from_secs(30)).unwrap();
        let buffer = qos(Topic::Estimates).buffer as u64;
        // A lossless topic would fail these sends with Backpressure once the stalled buffer
        // is full.
        for id in 0..3 * buffer {
            tx.send(EstimateMsg::absent(id, 1, crate::ipc::EstimateKind::Final))
                .unwrap();
            if id % buffer == 0 {
                while reader.try_recv().unwrap().is_some() {}
            }
        }
        let mut last = None;
        while let Some(m) = reader.try_recv().unwrap() {
            last = Some(m.object_id);
        }
        assert_eq!(last, Some(3 * buffer - 1));
        drop(stalled);
    }

    #[test]
    fn cells_do_not_see_each_other() {
        let cell_a = TestCell::new("iso");
        let a = cell_a.cfg.clone();
        let cell_b = TestCell::new("iso");
        let b = cell_b.cfg.clone();
        let node_a = open_node(&a, "driver").unwrap();
        let node_b = open_node(&b, "estimator").unwrap();
        let rx_b = Receiver::<GripperSample>::open(&node_b, &b).unwrap();
        let tx_a = Sender::<GripperSample>::open(&node_a, &a).unwrap();
        let end = GripperSample::finish(1, 0, Device::Force, 1.0, false);
        assert_eq!(end.kind(), Some(SampleKind::End));
        assert_eq!(tx_a.send(end).unwrap(), 0, "no subscriber in cell a");
        assert_eq!(rx_b.poll_for(Duration::from_millis(10)).unwrap(), None);
        // Same cell and arm does connect.
        let tx_b = Sender::<GripperSample>::open(&node_b, &b).unwrap();
        assert_eq!(tx_b.send(end).unwrap(), 1);
        let got = rx_b.try_recv().unwrap().expect("same cell connects");
        assert_eq!(bits(&got), bits(&end));
    }
}
