//! The orchestrator's side of the line: the [`CellContext`] over iceoryx2 and the event loop.
//!
//! [`IpcCell`] turns the machine's actions into [`SkillCommand`]s for the driver and turns the
//! driver's [`SkillResult`]s and the estimator's final [`EstimateMsg`]s back into [`Event`]s. It
//! owns the policy (hot reloaded before each object), the journal (each outcome durable before
//! the next object is requested), the wall-clock deadline of the action in flight and the curves
//! for the plots. [`run_loop`] waits event-driven on results, estimates and samples (a WaitSet,
//! bounded by the deadline and a supervision tick), feeds the machine and watches the children.
//!
//! A squeeze completes when both the driver's result (with the simulated time the squeeze took)
//! and the estimator's final estimate have arrived, in either order, so timings do not depend on
//! which process was faster: a run is deterministic for a seed.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use skills::policy::{Feature, FeatureSource, Policy, PolicyErrors};

use crate::config::SqueezeParams;
use crate::ipc::payload::{fault, present};
use crate::ipc::{
    wait_any, CommandKind, EstimateMsg, EstimateStatus, GripperSample, Heartbeat, NodeKind,
    Receiver, ResultStatus, Sender, SkillCommand, SkillResult,
};
use crate::orchestrator::{
    Arrival, CellContext, Classification, Estimate, Event, Journal, Orchestrator, Outcome, Phase,
    PolicyWatcher,
};

use super::curves::CurveRecorder;
use super::supervisor::Supervisor;

/// Parses a policy file's text (the watcher adds the file name to the errors' line and column).
pub type PolicyParser = fn(&str) -> Result<Policy, PolicyErrors>;

/// How often the loop wakes when nothing happens, to watch the children.
const SUPERVISION_TICK: Duration = Duration::from_millis(200);

/// A fault a scenario injects into one object.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    /// SIGKILL the estimator while the object's first squeeze streams.
    KillEstimator,
    /// The driver dies on the object's first squeeze command.
    KillDriver,
    /// The driver sleeps this long before answering the object's first squeeze.
    StallDriver { seconds: f64 },
    /// Flags (see [`fault`]) and parameter on the object's first squeeze.
    Stream { flags: u32, param: f64 },
    /// Before the object is requested, the policy file's content becomes `text`.
    PolicyEdit { text: String },
    /// The object's pick pose cannot be reached (it lies off the belt).
    UnreachablePick,
    /// The supervisor (this process) is SIGKILLed right after the object's first squeeze starts.
    KillSupervisor,
}

/// The faults of a run, by object id.
pub type FaultPlan = std::collections::BTreeMap<u64, Vec<Fault>>;

impl FeatureSource for Estimate {
    fn feature(&self, feature: Feature) -> Option<f64> {
        match feature {
            Feature::HcKPa => self.k_pa,
            Feature::HcEtaPaS => self.eta_pa_s,
            Feature::HcN => self.n,
            Feature::HcR2 => self.r2,
            Feature::LinearModulusPa => self.linear_modulus_pa,
            Feature::MaxStrain => self.max_strain,
            Feature::MaxForceN => self.max_force_n,
            Feature::KvKPa | Feature::KvEtaPaS | Feature::HysteresisEnergyJ => None,
        }
    }
}

/// The estimate the machine and journal see, from the estimator's message.
pub fn estimate_from_msg(msg: &EstimateMsg) -> Estimate {
    Estimate {
        k_pa: present(msg.hc_k_pa),
        eta_pa_s: present(msg.hc_eta_pa_s),
        n: present(msg.hc_n),
        r2: present(msg.hc_r2),
        linear_modulus_pa: present(msg.linear_modulus_pa),
        max_strain: present(msg.max_strain),
        max_force_n: present(msg.max_force_n),
    }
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
    commands: Sender<SkillCommand>,
    squeeze: SqueezeParams,
    seq: u64,
    in_flight: Option<InFlight>,
    squeeze_wait: SqueezeWait,
    deadline: Option<(Instant, Phase)>,
    sim_now_s: f64,
    next_object_id: u64,
    policy: PolicyWatcher<Policy, PolicyParser>,
    policy_path: PathBuf,
    journal: Journal,
    curves: CurveRecorder,
    faults: FaultPlan,
    stop: Arc<AtomicBool>,
    kill_estimator_now: bool,
    send_error: Option<String>,
    done: u64,
    correct: u64,
}

impl std::fmt::Debug for IpcCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IpcCell")
            .field("seq", &self.seq)
            .field("next_object_id", &self.next_object_id)
            .finish_non_exhaustive()
    }
}

impl IpcCell {
    /// A context that continues `journal` (its next id is the first object requested).
    pub fn new(
        commands: Sender<SkillCommand>,
        squeeze: SqueezeParams,
        policy: PolicyWatcher<Policy, PolicyParser>,
        policy_path: PathBuf,
        journal: Journal,
        faults: FaultPlan,
        stop: Arc<AtomicBool>,
    ) -> IpcCell {
        let next_object_id = journal.next_object_id();
        IpcCell {
            commands,
            squeeze,
            seq: 0,
            in_flight: None,
            squeeze_wait: SqueezeWait::default(),
            deadline: None,
            sim_now_s: 0.0,
            next_object_id,
            policy,
            policy_path,
            journal,
            curves: CurveRecorder::default(),
            faults,
            stop,
            kill_estimator_now: false,
            send_error: None,
            done: 0,
            correct: 0,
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

    /// The curves recorded so far.
    pub fn curves(&self) -> &CurveRecorder {
        &self.curves
    }

    /// The policy in force.
    pub fn policy(&self) -> &Policy {
        self.policy.policy()
    }

    fn faults_of(&self, object_id: u64) -> &[Fault] {
        self.faults.get(&object_id).map_or(&[], Vec::as_slice)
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
        let status = result.status();
        let failed = |phase| Event::ActionFailed(phase, result.error_str().to_string());
        let event = match (flight.kind, status) {
            (CommandKind::NextObject, Some(ResultStatus::NoMoreObjects)) => Event::NoMoreObjects,
            (CommandKind::NextObject, Some(ResultStatus::Ok)) => {
                let truth = result.truth_class_str();
                let face_mm = if result.face_w_mm.is_finite() && result.face_h_mm.is_finite() {
                    [result.face_w_mm, result.face_h_mm]
                } else {
                    [f64::INFINITY, f64::INFINITY]
                };
                Event::ObjectArrived(Arrival {
                    object_id: result.object_id,
                    material: result.material_str().to_string(),
                    expected: (!truth.is_empty()).then(|| truth.to_string()),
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

    /// A deadline that has passed, as its timeout event (disarmed).
    fn expired(&mut self, now: Instant) -> Option<Event> {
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
            .map(|(at, _)| at.saturating_duration_since(now))
    }
}

impl CellContext for IpcCell {
    type RecordError = String;

    fn request_object(&mut self) {
        let id = self.next_object_id;
        for fault in self.faults_of(id).to_vec() {
            if let Fault::PolicyEdit { text } = fault {
                tracing::warn!(object = id, file = %self.policy_path.display(), "fault injection: policy edited");
                if let Err(e) = std::fs::write(&self.policy_path, text) {
                    tracing::error!(error = %e, "editing the policy file");
                }
            }
        }
        self.policy.refresh();
        self.next_object_id += 1;
        self.send(id, CommandKind::NextObject, |_| {});
    }

    fn approach(&mut self, arrival: &Arrival) {
        let off_belt = self
            .faults_of(arrival.object_id)
            .contains(&Fault::UnreachablePick);
        self.send(arrival.object_id, CommandKind::Approach, |c| {
            if off_belt {
                c.faults = fault::UNREACHABLE;
            }
        });
    }

    fn grasp(&mut self, arrival: &Arrival) {
        self.send(arrival.object_id, CommandKind::Grasp, |_| {});
    }

    fn squeeze(&mut self, arrival: &Arrival, attempt: u32) {
        self.squeeze_wait = SqueezeWait::default();
        let params = self.squeeze;
        let faults: Vec<Fault> = if attempt == 1 {
            self.faults_of(arrival.object_id).to_vec()
        } else {
            Vec::new()
        };
        let mut flags = 0;
        let mut param = f64::NAN;
        for fault in &faults {
            match fault {
                Fault::KillEstimator => {
                    flags |= fault::PAUSE_MIDWAY;
                    self.kill_estimator_now = true;
                }
                Fault::KillDriver => flags |= fault::CRASH,
                Fault::StallDriver { seconds } => {
                    flags |= fault::STALL;
                    param = *seconds;
                }
                Fault::Stream { flags: f, param: p } => {
                    flags |= f;
                    param = *p;
                }
                Fault::PolicyEdit { .. } | Fault::UnreachablePick | Fault::KillSupervisor => {}
            }
        }
        self.send(arrival.object_id, CommandKind::Squeeze, |c| {
            c.attempt = attempt;
            c.speed_mm_s = params.speed_mm_s;
            c.target_strain = params.target_strain;
            c.force_limit_n = params.force_limit_n;
            c.faults = flags;
            c.fault_param = param;
        });
        if faults.contains(&Fault::KillSupervisor) {
            tracing::warn!(
                object = arrival.object_id,
                "fault injection: SIGKILL the supervisor mid-squeeze"
            );
            kill_process(std::process::id());
        }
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
        self.journal.append(outcome).map_err(|e| e.to_string())?;
        self.curves.file(
            outcome.object_id,
            outcome.class.as_deref().unwrap_or("unknown"),
        );
        self.done += 1;
        if outcome.class.is_some() && outcome.class == outcome.expected {
            self.correct += 1;
        }
        Ok(())
    }

    fn arm_timeout(&mut self, phase: Phase, seconds: f64) {
        let wait = Duration::try_from_secs_f64(seconds).unwrap_or(Duration::from_secs(60));
        self.deadline = Some((Instant::now() + wait, phase));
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
}

/// The receivers the loop waits on.
#[derive(Debug)]
pub struct Inputs {
    pub results: Receiver<SkillResult>,
    pub estimates: Receiver<EstimateMsg>,
    pub samples: Receiver<GripperSample>,
    pub heartbeats: Receiver<Heartbeat>,
}

/// Live progress: objects done, state, accuracy so far.
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64, &str);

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
    machine.handle(&Event::Start, cell);
    let mut stop_sent = false;
    while !machine.is_stopped() {
        if cell.kill_estimator_now {
            cell.kill_estimator_now = false;
            // The driver pauses half-way through this squeeze's stream: kill the estimator then.
            std::thread::sleep(Duration::from_millis(100));
            if let Some(pid) = supervisor.pid(NodeKind::Estimator) {
                tracing::warn!(pid, "fault injection: SIGKILL the estimator mid-squeeze");
                kill_process(pid);
            }
        }
        let now = Instant::now();
        let wait = cell
            .time_to_deadline(now)
            .map_or(SUPERVISION_TICK, |d| d.min(SUPERVISION_TICK));
        wait_any(&[&inputs.results, &inputs.estimates, &inputs.samples], wait)?;
        while let Some(sample) = inputs.samples.try_recv()? {
            cell.curves.push(&sample);
        }
        while let Some(msg) = inputs.estimates.try_recv()? {
            if let Some(event) = cell.on_estimate(&msg) {
                machine.handle(&event, cell);
            }
        }
        while let Some(result) = inputs.results.try_recv()? {
            if let Some(event) = cell.on_result(&result) {
                machine.handle(&event, cell);
            }
        }
        while inputs.heartbeats.try_recv()?.is_some() {}
        if let Some(event) = cell.expired(Instant::now()) {
            tracing::warn!(?event, "deadline passed");
            machine.handle(&event, cell);
        }
        if let Some(error) = cell.send_error.take() {
            tracing::error!(%error, "the driver cannot be reached");
        }
        let restarted = supervisor
            .check(&inputs.heartbeats)
            .context("supervising the nodes")?;
        for kind in restarted {
            tracing::warn!(node = kind.name(), "node restarted");
        }
        let count = interrupts.load(Ordering::SeqCst);
        if count >= 1 {
            cell.stop.store(true, Ordering::SeqCst);
        }
        if count >= 2 && !stop_sent {
            stop_sent = true;
            machine.handle(&Event::Stop, cell);
        }
        progress(cell.done, cell.correct, &format!("{:?}", machine.state()));
    }
    Ok(())
}

/// Sends SIGKILL to a process (fault injection only).
fn kill_process(pid: u32) {
    let status = std::process::Command::new("kill")
        .arg("-KILL")
        .arg(pid.to_string())
        .status();
    if let Err(e) = status {
        tracing::error!(error = %e, pid, "kill -KILL failed");
    }
}
