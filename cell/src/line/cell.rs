//! The orchestrator's side of the line: the [`CellContext`] over iceoryx2 and the event loop.
//!
//! [`IpcCell`] turns the machine's actions into [`SkillCommand`]s for the driver and turns the
//! driver's [`SkillResult`]s and the estimator's final [`EstimateMsg`]s back into [`Event`]s. It
//! owns the policy (hot reloaded once per object, when the object is approached), the journal
//! (each outcome durable before the next object is requested), the wall-clock deadline of the
//! action in flight, the curves for the plots and the run's recording ([`LineRecorder`]: every
//! sample, estimate, decision, transition, fault and log line as it passes through here). [`run_loop`] waits event-driven on results,
//! estimates and samples (a WaitSet, bounded by the deadline and a supervision tick), feeds the
//! machine and watches the children.
//!
//! When the cell decides early ([`IpcCell::with_verdicts`]), it answers each provisional
//! estimate of the squeeze in flight with a [`SqueezeVerdict`]: release once the policy is
//! certain of a class at its `decision.sigmas` ([`skills::classify::certain_class`]), squeeze on
//! otherwise. The certain class goes into the object's record (`early`); the class recorded is
//! still the policy's answer on the final estimate.
//!
//! A squeeze completes when both the driver's result (with the device time the squeeze took)
//! and the estimator's final estimate have arrived, in either order, so timings do not depend on
//! which process was faster: a run is deterministic for a seed.
//!
//! Ground truth never travels on the wire: the material and expected class of an arrival are
//! looked up by its id in the object list the run was given ([`ObjectTruth`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use skills::policy::{Policy, PolicyErrors};

use crate::config::SqueezeParams;
use crate::fault::CommandLink;
use crate::ipc::{
    wait_any, CommandKind, EstimateKind, EstimateMsg, EstimateStatus, GripperSample, Heartbeat,
    IpcError, NodeKind, Receiver, ResultStatus, Sender, SkillCommand, SkillResult, SqueezeVerdict,
};
use crate::orchestrator::{
    Arrival, CellContext, Classification, EarlyDecided, Estimate, Event, Journal, Orchestrator,
    Outcome, Phase, PolicyWatcher,
};
use crate::progress::Tally;

use super::curves::CurveRecorder;
use super::supervisor::Supervisor;
use crate::record::LineRecorder;

/// Parses a policy file's text (the watcher adds the file name to the errors' line and column).
pub type PolicyParser = fn(&str) -> Result<Policy, PolicyErrors>;

/// How often the loop wakes when nothing happens, to watch the children.
const SUPERVISION_TICK: Duration = Duration::from_millis(200);

/// The material name and expected class of each object of the run's list, by id (empty for a
/// real line, where nobody knows them); generated lazily.
pub type ObjectTruth = robots::sim::stream::ObjectStream;

impl CommandLink for Sender<SkillCommand> {
    fn send(&mut self, command: SkillCommand) -> Result<(), IpcError> {
        Sender::send(self, command).map(drop)
    }
}

/// The estimate the machine and journal see: every feature of the estimator's message.
pub fn estimate_from_msg(msg: &EstimateMsg) -> Estimate {
    Estimate::from_features(msg)
}

#[derive(Clone, Copy, Debug)]
struct InFlight {
    seq: u64,
    kind: CommandKind,
    object_id: u64,
    attempt: u32,
}

/// The completion of a squeeze, assembled from the driver's result and the final estimate.
#[derive(Debug, Default)]
struct SqueezeWait {
    result_in: bool,
    estimate: Option<Event>,
}

/// The [`CellContext`] over iceoryx2.
pub struct IpcCell {
    commands: Box<dyn CommandLink>,
    truth: ObjectTruth,
    squeeze: SqueezeParams,
    seq: u64,
    in_flight: Option<InFlight>,
    /// The object that arrived last and is not yet recorded.
    in_cell: Option<u64>,
    squeeze_wait: SqueezeWait,
    deadline: Option<(Instant, Phase)>,
    /// When the last phase deadline was armed (the command's start).
    armed_at: Option<Instant>,
    /// When the object requested last must have arrived (`timeouts.object_s`).
    object_deadline: Option<Instant>,
    object_timeout: Duration,
    /// Set when the object deadline passed: the device node is to be restarted (why).
    driver_overdue: Option<String>,
    sim_now_s: f64,
    policy: PolicyWatcher<Policy, PolicyParser>,
    journal: Journal,
    curves: CurveRecorder,
    recording: Option<LineRecorder>,
    stop: Arc<AtomicBool>,
    send_error: Option<String>,
    record_error: Option<String>,
    tally: Tally,
    /// Where the early decision's verdicts go (the cell decides early).
    verdicts: Option<Sender<SqueezeVerdict>>,
    /// The early decision of the object in the cell.
    early: Option<EarlyDecided>,
}

impl std::fmt::Debug for IpcCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IpcCell")
            .field("seq", &self.seq)
            .field("in_flight", &self.in_flight)
            .finish_non_exhaustive()
    }
}

impl IpcCell {
    /// A context that continues `journal`, sending its commands over `commands`.
    pub fn new(
        commands: Box<dyn CommandLink>,
        truth: ObjectTruth,
        squeeze: SqueezeParams,
        policy: PolicyWatcher<Policy, PolicyParser>,
        journal: Journal,
        stop: Arc<AtomicBool>,
    ) -> IpcCell {
        IpcCell {
            commands,
            truth,
            squeeze,
            seq: 0,
            in_flight: None,
            in_cell: None,
            squeeze_wait: SqueezeWait::default(),
            deadline: None,
            armed_at: None,
            object_deadline: None,
            object_timeout: Duration::from_secs(60),
            driver_overdue: None,
            sim_now_s: 0.0,
            policy,
            journal,
            curves: CurveRecorder::default(),
            recording: None,
            stop,
            send_error: None,
            record_error: None,
            tally: Tally::default(),
            verdicts: None,
            early: None,
        }
    }

    /// Decides early: answers the estimator's provisional estimates on `verdicts`.
    pub fn with_verdicts(mut self, verdicts: Sender<SqueezeVerdict>) -> IpcCell {
        self.verdicts = Some(verdicts);
        self
    }

    /// Answers a provisional estimate of the squeeze in flight (unless it already released).
    fn on_provisional(&mut self, msg: &EstimateMsg) {
        let Some(verdicts) = self.verdicts.as_ref() else {
            return;
        };
        let Some(flight) = self.in_flight else {
            return;
        };
        let current = flight.kind == CommandKind::Squeeze
            && (msg.object_id, msg.attempt) == (flight.object_id, flight.attempt);
        let released = self
            .early
            .as_ref()
            .is_some_and(|e| e.attempt == msg.attempt);
        if !current || released {
            return;
        }
        let policy = self.policy.policy();
        let certain = policy.decision().and_then(|d| {
            skills::classify::certain_class(policy, msg, msg.hc_errors().as_ref(), d.sigmas)
        });
        if let Err(e) = verdicts.send(SqueezeVerdict::answering(msg, certain.is_some())) {
            tracing::error!(error = %e, "sending a verdict to the device node");
            return;
        }
        if let Some(r) = self.recording.as_mut() {
            r.provisional(msg, certain.as_ref().map(|c| c.class.as_str()));
        }
        if let Some(c) = certain {
            tracing::debug!(object = msg.object_id, class = %c.class, at_s = msg.time_s, "certain early");
            self.early = Some(EarlyDecided {
                class: c.class,
                attempt: msg.attempt,
                at_s: msg.time_s,
                samples: msg.samples,
            });
        }
    }

    /// The deadline for the next object's arrival (wall time). A request left unanswered so
    /// long means the device node does not answer: it is restarted ([`IpcCell::take_overdue`]),
    /// and the restarted node, which starts from the first unrecorded object, is asked again.
    /// (Asking a live node again would make it deliver two objects, one of them into a busy
    /// cell.)
    pub fn with_object_timeout(mut self, timeout: Duration) -> IpcCell {
        self.object_timeout = timeout;
        self
    }

    /// What a restarted device node needs to go on where this one stopped: the cell's
    /// simulated time, and the object it was lost with (its one-shot process faults, e.g.
    /// `kill_driver`, already happened).
    pub fn driver_restart_args(&self) -> Vec<String> {
        let mut args = vec!["--start-time-s".to_string(), format!("{}", self.sim_now_s)];
        if let Some(id) = self.in_cell {
            args.extend(["--lost-object".to_string(), id.to_string()]);
        }
        args
    }

    /// The event for a node that was restarted, for the action in flight: a restarted device
    /// node lost the object and the command ([`Event::DeviceLost`]); a restarted estimator
    /// fails the squeeze in flight at once (its estimate will never come).
    pub fn on_restart(&mut self, kind: NodeKind) -> Option<Event> {
        match kind {
            NodeKind::Driver => {
                self.in_flight = None;
                self.in_cell = None;
                self.deadline = None;
                self.object_deadline = None;
                Some(Event::DeviceLost(
                    "the device node died and was restarted".to_string(),
                ))
            }
            NodeKind::Estimator => {
                let flight = self.in_flight?;
                if flight.kind != CommandKind::Squeeze {
                    return None;
                }
                self.in_flight = None;
                self.squeeze_wait = SqueezeWait::default();
                Some(Event::ActionFailed(
                    Phase::Squeeze,
                    "the estimator died during the squeeze".to_string(),
                ))
            }
            NodeKind::Orchestrator => None,
        }
    }

    /// Asks the driver to exit (at the end of a run).
    pub fn shutdown_driver(&mut self) {
        self.seq += 1;
        if let Err(e) = self
            .commands
            .send(SkillCommand::new(self.seq, 0, CommandKind::Shutdown))
        {
            tracing::warn!(error = %e, "asking the driver to shut down");
        }
    }

    /// The journal's recorded ids (for the machine).
    pub fn recorded_ids(&self) -> Vec<u64> {
        self.journal.recorded_ids().iter().copied().collect()
    }

    /// Records the run from now on (samples, estimates, decisions, transitions, faults, logs).
    pub fn set_recording(&mut self, recording: LineRecorder) {
        self.recording = Some(recording);
    }

    /// The recording, taken back at the end of the run.
    pub fn take_recording(&mut self) -> Option<LineRecorder> {
        self.recording.take()
    }

    /// The curves recorded so far.
    pub fn curves(&self) -> &CurveRecorder {
        &self.curves
    }

    /// Why an outcome could not be recorded (the cell stopped there), if that happened.
    pub fn record_error(&self) -> Option<&str> {
        self.record_error.as_deref()
    }

    /// The policy in force.
    pub fn policy(&self) -> &Policy {
        self.policy.policy()
    }

    fn send(&mut self, object_id: u64, kind: CommandKind, build: impl FnOnce(&mut SkillCommand)) {
        self.seq += 1;
        let mut command = SkillCommand::new(self.seq, object_id, kind);
        build(&mut command);
        self.in_flight = Some(InFlight {
            seq: self.seq,
            kind,
            object_id,
            attempt: command.attempt,
        });
        if let Err(e) = self.commands.send(command) {
            tracing::error!(error = %e, "sending a command to the driver");
            self.send_error = Some(e.to_string());
        }
    }

    /// The event for a driver result, if it completes the action in flight.
    fn on_result(&mut self, result: &SkillResult) -> Option<Event> {
        let flight = self.in_flight?;
        if result.seq != flight.seq {
            tracing::debug!(seq = result.seq, "stale result ignored");
            return None;
        }
        if result.sim_time_s.is_finite() {
            self.sim_now_s = self.sim_now_s.max(result.sim_time_s);
        }
        if flight.kind == CommandKind::NextObject {
            self.object_deadline = None;
        }
        let status = result.status();
        let failed = |phase| Event::ActionFailed(phase, result.error_str().to_string());
        let event = match (flight.kind, status) {
            (CommandKind::NextObject, Some(ResultStatus::NoMoreObjects)) => Event::NoMoreObjects,
            (CommandKind::NextObject, Some(ResultStatus::Ok)) => {
                let face_mm = if result.face_w_mm.is_finite() && result.face_h_mm.is_finite() {
                    [result.face_w_mm, result.face_h_mm]
                } else {
                    [f64::INFINITY, f64::INFINITY]
                };
                self.in_cell = Some(result.object_id);
                self.early = None;
                let truth = self.truth.get(result.object_id);
                Event::ObjectArrived(Arrival {
                    object_id: result.object_id,
                    material: truth.map(|t| t.name.clone()).unwrap_or_default(),
                    expected: truth.and_then(|t| t.class.clone()),
                    thickness_mm: result.thickness_mm,
                    face_mm,
                })
            }
            (CommandKind::NextObject, _) => {
                tracing::error!(error = result.error_str(), "the conveyor failed: stopping");
                Event::Stop
            }
            (CommandKind::Approach, Some(ResultStatus::Ok)) => Event::ApproachDone,
            (CommandKind::Approach, _) => failed(Phase::Approach),
            (CommandKind::Grasp, Some(ResultStatus::Ok)) => Event::GraspDone,
            (CommandKind::Grasp, _) => failed(Phase::Grasp),
            (CommandKind::Squeeze, Some(ResultStatus::Ok)) => {
                self.squeeze_wait.result_in = true;
                let event = self.squeeze_wait.estimate.take()?;
                self.in_flight = None;
                return Some(event);
            }
            (CommandKind::Squeeze, _) => failed(Phase::Squeeze),
            (CommandKind::Place, Some(ResultStatus::Ok)) => Event::PlaceDone,
            (CommandKind::Place, _) => failed(Phase::Place),
            (CommandKind::Halt | CommandKind::Shutdown, _) => return None,
        };
        self.in_flight = None;
        Some(event)
    }

    /// The event for a final estimate of the squeeze in flight (once its result is in too).
    fn on_estimate(&mut self, msg: &EstimateMsg) -> Option<Event> {
        if let Some(r) = self.recording.as_mut() {
            r.estimate(msg);
        }
        if msg.kind() == Some(EstimateKind::Provisional) {
            self.on_provisional(msg);
            return None;
        }
        let flight = self.in_flight?;
        let matches = flight.kind == CommandKind::Squeeze
            && msg.object_id == flight.object_id
            && msg.attempt == flight.attempt;
        if !msg.is_final() || !matches {
            return None;
        }
        let event = match msg.status() {
            Some(EstimateStatus::Ok) => Event::EstimateReady(estimate_from_msg(msg)),
            _ => Event::EstimateRejected(msg.reason_str().to_string()),
        };
        if self.squeeze_wait.result_in {
            self.in_flight = None;
            Some(event)
        } else {
            self.squeeze_wait.estimate = Some(event);
            None
        }
    }

    /// Why the device node is to be restarted now, once (the object deadline passed).
    pub fn take_overdue(&mut self) -> Option<String> {
        self.driver_overdue.take()
    }

    /// A deadline that has passed, as its timeout event (disarmed). The object deadline has
    /// no event: it marks the device node overdue ([`IpcCell::take_overdue`]).
    fn expired(&mut self, now: Instant) -> Option<Event> {
        if self.object_deadline.is_some_and(|at| now >= at) {
            self.object_deadline = None;
            self.driver_overdue = Some(format!(
                "no object within timeouts.object_s ({:.1} s)",
                self.object_timeout.as_secs_f64()
            ));
        }
        let (at, phase) = self.deadline?;
        if now < at {
            return None;
        }
        self.deadline = None;
        self.in_flight = None;
        Some(Event::Timeout(phase))
    }

    fn time_to_deadline(&self, now: Instant) -> Option<Duration> {
        self.deadline
            .map(|(at, _)| at)
            .into_iter()
            .chain(self.object_deadline)
            .min()
            .map(|at| at.saturating_duration_since(now))
    }
}

impl CellContext for IpcCell {
    type RecordError = String;

    fn request_object(&mut self) {
        self.object_deadline = Some(Instant::now() + self.object_timeout);
        self.send(0, CommandKind::NextObject, |_| {});
    }

    fn approach(&mut self, arrival: &Arrival) {
        self.send(arrival.object_id, CommandKind::Approach, |_| {});
        // Once per object, before it is classified: an edit of the policy file applies from
        // this object on (an invalid one is refused, the last good policy stays).
        self.policy.refresh();
    }

    fn grasp(&mut self, arrival: &Arrival) {
        self.send(arrival.object_id, CommandKind::Grasp, |_| {});
    }

    fn squeeze(&mut self, arrival: &Arrival, attempt: u32) {
        self.squeeze_wait = SqueezeWait::default();
        let params = self.squeeze;
        self.send(arrival.object_id, CommandKind::Squeeze, |c| {
            c.attempt = attempt;
            c.speed_mm_s = params.speed_mm_s;
            c.target_strain = params.target_strain;
            c.force_limit_n = params.force_limit_n;
        });
    }

    fn classify(&mut self, estimate: &Estimate) -> Classification {
        let c = self.policy.policy().classify(estimate);
        Classification {
            class: c.class,
            bin: c.bin,
        }
    }

    fn place(&mut self, arrival: &Arrival, bin: &str) {
        let bin = bin.to_string();
        self.send(arrival.object_id, CommandKind::Place, |c| {
            *c = c.with_bin(&bin)
        });
    }

    fn halt(&mut self) {
        let id = self.in_flight.map_or(0, |f| f.object_id);
        self.send(id, CommandKind::Halt, |_| {});
    }

    fn record(&mut self, outcome: &Outcome) -> Result<(), String> {
        self.in_cell = None;
        // The machine does not see the early decision; the record carries it.
        let with_early;
        let outcome = match self.early.take() {
            Some(early) => {
                with_early = Outcome {
                    early: Some(early),
                    ..outcome.clone()
                };
                &with_early
            }
            None => outcome,
        };
        if let Err(e) = self.journal.append(outcome) {
            let e = e.to_string();
            self.record_error = Some(e.clone());
            return Err(e);
        }
        if let Some(r) = self.recording.as_mut() {
            let file = self.policy.path().display().to_string();
            r.decision(outcome, self.sim_now_s, &file, self.policy.text());
        }
        self.curves.file(
            outcome.object_id,
            outcome.class.as_deref().unwrap_or("unknown"),
        );
        self.tally
            .record(outcome.class.as_deref(), outcome.expected.as_deref());
        Ok(())
    }

    fn arm_timeout(&mut self, phase: Phase, seconds: f64) {
        let wait = Duration::try_from_secs_f64(seconds).unwrap_or(Duration::from_secs(60));
        let now = Instant::now();
        self.deadline = Some((now + wait, phase));
        self.armed_at = Some(now);
    }

    fn disarm_timeout(&mut self) {
        self.deadline = None;
    }

    fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    fn now_sim_s(&self) -> f64 {
        self.sim_now_s
    }

    fn transition(&mut self, object_id: Option<u64>, from: &str, to: &str) {
        if let Some(r) = self.recording.as_mut() {
            r.transition(self.sim_now_s, object_id, from, to);
        }
    }
}

impl IpcCell {
    /// One message of the sample stream: for the plots and the recording.
    fn on_sample(&mut self, sample: &GripperSample) {
        self.curves.push(sample);
        if let Some(r) = self.recording.as_mut() {
            r.sample(sample, self.sim_now_s);
        }
    }

    /// Takes every sample that has arrived (how many). Before an estimate is handled: the
    /// estimator published it after the squeeze's last sample, so the recording keeps that
    /// order.
    fn drain_samples(&mut self, samples: &Receiver<GripperSample>) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(sample) = samples.try_recv()? {
            self.on_sample(&sample);
            n += 1;
        }
        Ok(n)
    }
}

/// Hands `event` to the machine, and to the recording first.
fn feed(machine: &mut Orchestrator<IpcCell>, cell: &mut IpcCell, event: &Event) {
    if let Some(r) = cell.recording.as_mut() {
        r.event(event, cell.sim_now_s, machine.current_object());
    }
    machine.handle(event, cell);
}

/// The receivers the loop waits on.
#[derive(Debug)]
pub struct Inputs {
    pub results: Receiver<SkillResult>,
    pub estimates: Receiver<EstimateMsg>,
    pub samples: Receiver<GripperSample>,
    pub heartbeats: Receiver<Heartbeat>,
}

/// Live progress: the objects recorded so far.
pub type Progress<'a> = &'a mut dyn FnMut(&Tally);

/// Feeds the machine until it stops. `interrupt` is set by Ctrl-C: the first one finishes the
/// object in the cell (graceful), a second one stops at once.
pub fn run_loop(
    machine: &mut Orchestrator<IpcCell>,
    cell: &mut IpcCell,
    inputs: &Inputs,
    supervisor: &mut Supervisor,
    interrupts: &Arc<std::sync::atomic::AtomicU32>,
    progress: Progress<'_>,
) -> anyhow::Result<()> {
    feed(machine, cell, &Event::Start);
    let mut stop_sent = false;
    while !machine.is_stopped() {
        let now = Instant::now();
        let wait = cell
            .time_to_deadline(now)
            .map_or(SUPERVISION_TICK, |d| d.min(SUPERVISION_TICK));
        wait_any(&[&inputs.results, &inputs.estimates, &inputs.samples], wait)?;
        if cell.drain_samples(&inputs.samples)? > 0 {
            supervisor.saw(NodeKind::Driver);
        }
        while let Some(msg) = inputs.estimates.try_recv()? {
            supervisor.saw(NodeKind::Estimator);
            if cell.drain_samples(&inputs.samples)? > 0 {
                supervisor.saw(NodeKind::Driver);
            }
            if let Some(event) = cell.on_estimate(&msg) {
                feed(machine, cell, &event);
            }
        }
        while let Some(result) = inputs.results.try_recv()? {
            supervisor.saw(NodeKind::Driver);
            if let Some(event) = cell.on_result(&result) {
                feed(machine, cell, &event);
            }
        }
        while let Some(beat) = inputs.heartbeats.try_recv()? {
            supervisor.beat(&beat);
        }
        if let Some(event) = cell.expired(Instant::now()) {
            let hung = match &event {
                Event::Timeout(phase) => {
                    tracing::warn!(%phase, "deadline passed");
                    // A device action whose deadline passed without a word from the device
                    // node (no sample, result or heartbeat since its command): the node is
                    // hung. It is restarted and the object picked again, rather than the
                    // action counted as failed (a place failed twice stops the cell).
                    let device_action = !matches!(phase, Phase::Halt);
                    device_action
                        && cell
                            .armed_at
                            .is_some_and(|at| supervisor.silent_since(NodeKind::Driver, at))
                }
                _ => false,
            };
            if hung {
                supervisor.kill(
                    NodeKind::Driver,
                    "node hung: nothing from it since the command whose deadline passed",
                )?;
            } else {
                feed(machine, cell, &event);
            }
        }
        if let Some(error) = cell.send_error.take() {
            tracing::error!(%error, "the driver cannot be reached");
        }
        if let Some(why) = cell.take_overdue() {
            supervisor.kill(NodeKind::Driver, &why)?;
        }
        // A restarted device node continues the cell's simulated time.
        supervisor.set_restart_args(NodeKind::Driver, cell.driver_restart_args());
        let restarted = match supervisor.check(&inputs.heartbeats) {
            Ok(restarted) => restarted,
            Err(e) => {
                // Giving up on a node: the object in the cell is recorded as stopped (it is
                // sorted again on resume) before the run ends with the error.
                feed(machine, cell, &Event::Stop);
                return Err(e.context("supervising the nodes"));
            }
        };
        for kind in restarted {
            tracing::warn!(node = kind.name(), "node restarted");
            if let Some(r) = cell.recording.as_mut() {
                r.node_restarted(cell.sim_now_s, kind.name());
            }
            if let Some(event) = cell.on_restart(kind) {
                feed(machine, cell, &event);
            }
        }
        let lines = crate::record::logs::global().drain(cell.sim_now_s);
        if let Some(r) = cell.recording.as_mut() {
            r.logs(&lines);
        }
        let count = interrupts.load(Ordering::SeqCst);
        if count >= 1 {
            cell.stop.store(true, Ordering::SeqCst);
        }
        if count >= 2 && !stop_sent {
            stop_sent = true;
            feed(machine, cell, &Event::Stop);
        }
        progress(&cell.tally);
    }
    Ok(())
}
