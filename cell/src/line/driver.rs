//! The device node (`sortcell node driver`): owns the cell's devices and runs the skills on them.
//!
//! It serves [`SkillCommand`]s one at a time: `next_object` asks the conveyor, `approach` and
//! `grasp` run [`skills::pick`], `squeeze` runs [`skills::squeeze`] with the stream published on
//! `gripper_samples` (begin, samples, end) for the estimator process, `place` runs
//! [`skills::place`]. Each answer is a [`SkillResult`] with the devices' time. The devices come
//! from the config ([`crate::devices::build`]): the simulated cell (arm, gripper, conveyor
//! sharing one world, deterministic for a seed, as fast as the machine allows or paced with
//! `--real-time`), or, with a `drivers:` section, the wire drivers of the real devices (or of
//! their twins), behind the same traits.
//!
//! When the cell decides early, the squeeze listens on `verdicts` for the orchestrator's answer
//! to each provisional estimate the estimator formed ([`EarlyStop`]): a release ends the
//! compression there. On the simulator paced as fast as the machine allows, simulated time does
//! not run while the answer travels, so the node waits for each answer the schedule makes due
//! ([`ProvisionalSchedule`], counted in the messages it published) and a run stays deterministic
//! for a seed; with real devices (or `--real-time`) it never waits: an answer acts on the next
//! sample after it arrives, as it would on hardware.
//!
//! A scenario's faults are decorators of the devices and of the stream, set up here per command
//! from the fault plan ([`crate::fault`]); the commands carry none. On start the node reads the
//! journal, so that its conveyor never delivers an object the line already recorded (a restarted
//! node, or a run resuming its journal).

use std::cell::Cell;
use std::collections::BTreeSet;
use std::time::Duration;

use robots::device::{
    Device, DeviceError, MotionLimits, ObjectInfo, ObjectSource, RawSample, SqueezeControl,
    SqueezeReport,
};
use robots::sim::stream::ObjectStream;
use robots::sim::APPROACH_MM;
use skills::decide::ProvisionalSchedule;
use skills::pick::{self, PickPlan};
use skills::place::{self, PlacePlan};
use skills::squeeze::{self, NoWatch, SampleSink, SqueezePlan, SqueezeStart, SqueezeWatch};
use skills::SkillError;

use crate::config::CellConfig;
use crate::devices::{self, Devices, SimInputs};
use crate::fault::{Fault, FaultPlan, FaultyConveyor, FaultyGripper, FaultyStream};
use crate::ipc::{
    CommandKind, GripperSample, Heartbeat, IpcConfig, IpcError, NodeKind, Receiver, ResultStatus,
    Sender, SkillCommand, SkillResult, SqueezeVerdict,
};

use super::parent_alive;

/// Everything the device node needs to build its devices.
#[derive(Debug)]
pub struct DriverSetup {
    pub ipc: IpcConfig,
    pub config: CellConfig,
    pub objects: ObjectStream,
    pub seed: u64,
    pub real_time: bool,
    /// Simulated time the node starts at (a restarted node continues the cell's time), s.
    pub start_time_s: f64,
    /// The object a previous device node died with: its `kill_driver` is not injected again.
    pub lost_object: Option<u64>,
    /// Objects already recorded: the conveyor never delivers them.
    pub skip_ids: BTreeSet<u64>,
    pub faults: FaultPlan,
}

/// The pick and place plans of a cell config.
pub fn plans(config: &CellConfig) -> (PickPlan, PlacePlan) {
    let pick = PickPlan {
        base_from_pick: config.base_from_pick,
        approach_height_m: config.approach_height_m,
        motion: MotionLimits::DEFAULT,
        grasp_margin_mm: APPROACH_MM,
    };
    let place = PlacePlan {
        lift_height_m: config.approach_height_m,
        blend_radius_m: config.blend_radius_m,
        motion: MotionLimits::DEFAULT,
    };
    (pick, place)
}

/// The devices of the node's config: simulated, or its wire drivers.
pub fn build_devices(setup: &DriverSetup) -> anyhow::Result<Devices> {
    devices::build(
        &setup.config,
        &SimInputs {
            objects: setup.objects.clone(),
            seed: setup.seed,
            skip_ids: setup.skip_ids.clone(),
            real_time: setup.real_time,
        },
    )
}

/// How long the device node waits for the orchestrator's answer to a provisional estimate on
/// the unpaced simulator before it squeezes on without waiting (the estimator or the
/// orchestrator is gone or stalled; the supervisor deals with that).
const VERDICT_WAIT: Duration = Duration::from_secs(2);

/// Publishes a squeeze's stream on `gripper_samples`.
struct Publisher<'a> {
    samples: &'a Sender<GripperSample>,
    object_id: u64,
    attempt: u32,
    device: Device,
    /// Samples published (after the stream's faults: what the estimator counts).
    sent: &'a Cell<u32>,
}

/// Ends a squeeze's compression on the orchestrator's verdict (module doc).
struct EarlyStop<'a> {
    verdicts: &'a Receiver<SqueezeVerdict>,
    object_id: u64,
    attempt: u32,
    sent: &'a Cell<u32>,
    schedule: ProvisionalSchedule,
    /// Messages already run through the schedule.
    scheduled: u32,
    /// Wait for each due verdict (the unpaced simulator).
    lockstep: bool,
    released: bool,
    /// A verdict could not be received (why): the squeeze goes on to its budget.
    error: Option<IpcError>,
}

impl EarlyStop<'_> {
    /// Takes every verdict that has arrived; with `wait_for`, waits for that one's first.
    fn take_verdicts(&mut self, mut wait_for: Option<u32>) -> Result<(), IpcError> {
        let verdicts = self.verdicts;
        loop {
            let verdict = match wait_for {
                Some(_) => verdicts.recv_timeout(VERDICT_WAIT)?,
                None => verdicts.try_recv()?,
            };
            let Some(v) = verdict else {
                if let Some(samples) = wait_for {
                    tracing::warn!(
                        object = self.object_id,
                        samples,
                        "no verdict within {VERDICT_WAIT:?}: squeezing on without waiting"
                    );
                    self.lockstep = false;
                }
                return Ok(());
            };
            if (v.object_id, v.attempt) != (self.object_id, self.attempt) {
                continue;
            }
            self.released |= v.releases();
            if self.released || wait_for.is_some_and(|s| v.samples >= s) {
                wait_for = None;
            }
        }
    }

    /// Takes the verdicts, logging (once) a receiver that fails.
    fn poll(&mut self, wait_for: Option<u32>) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.take_verdicts(wait_for) {
            tracing::error!(error = %e, "receiving verdicts: squeezing on to the budget");
            self.error = Some(e);
        }
    }
}

impl SqueezeWatch for EarlyStop<'_> {
    fn begin(&mut self, _start: &SqueezeStart) {
        // Verdicts that came after earlier squeezes ended.
        self.poll(None);
    }

    fn sample(&mut self, _sample: &RawSample) -> SqueezeControl {
        let mut due = None;
        while self.scheduled < self.sent.get() {
            self.scheduled += 1;
            if self.schedule.due(self.scheduled as usize) {
                due = Some(self.scheduled);
            }
        }
        self.poll(due.filter(|_| self.lockstep && !self.released));
        if self.released {
            SqueezeControl::Release
        } else {
            SqueezeControl::Continue
        }
    }
}

impl SampleSink for Publisher<'_> {
    fn begin(&mut self, start: &SqueezeStart) -> Result<(), String> {
        let reading = RawSample {
            time_s: 0.0,
            width_mm: start.width_mm,
            effort: f64::NAN,
        };
        let begin = GripperSample::begin(
            self.object_id,
            self.attempt,
            self.device,
            reading,
            start.thickness_mm,
            start.contact_area_mm2,
        );
        self.samples
            .send(begin)
            .map(drop)
            .map_err(|e| e.to_string())
    }

    fn sample(&mut self, sample: RawSample) -> Result<(), String> {
        let msg = GripperSample::sample(self.object_id, self.attempt, self.device, sample);
        self.samples.send(msg).map_err(|e| e.to_string())?;
        self.sent.set(self.sent.get() + 1);
        Ok(())
    }

    fn end(&mut self, report: &SqueezeReport) -> Result<(), String> {
        let end = GripperSample::finish(
            self.object_id,
            self.attempt,
            self.device,
            report.duration_s,
            false,
        );
        self.samples.send(end).map(drop).map_err(|e| e.to_string())
    }

    fn abort(&mut self, _why: &str) -> Result<(), String> {
        let abort =
            GripperSample::finish(self.object_id, self.attempt, self.device, f64::NAN, true);
        self.samples
            .send(abort)
            .map(drop)
            .map_err(|e| e.to_string())
    }
}

/// The node's state between commands.
struct Node<'a> {
    setup: &'a DriverSetup,
    cell: Devices,
    pick: PickPlan,
    place: PlacePlan,
    /// The object the conveyor delivered last, until it is placed.
    current: Option<ObjectInfo>,
    /// The arm lifted the object while squeezing it (config `squeeze.lift_while_squeezing`):
    /// the place only carries it.
    lifted: bool,
}

impl Node<'_> {
    fn current(&self, command: &SkillCommand) -> Result<ObjectInfo, String> {
        match &self.current {
            Some(o) if o.id == command.object_id => Ok(o.clone()),
            _ => Err(format!(
                "object {} is not at the pick pose",
                command.object_id
            )),
        }
    }

    fn next_object(&mut self, command: &SkillCommand) -> SkillResult {
        let mut conveyor = FaultyConveyor {
            inner: &mut *self.cell.conveyor,
            plan: &self.setup.faults,
        };
        match conveyor.next_object() {
            Ok(None) => {
                self.current = None;
                SkillResult::for_command(command, ResultStatus::NoMoreObjects)
            }
            Ok(Some(info)) => {
                self.lifted = false;
                let mut r = ok_after(command, 0.0);
                r.object_id = info.id;
                r.thickness_mm = info.thickness_mm.unwrap_or(f64::NAN);
                if let Some((w, h)) = info.face_mm {
                    r.face_w_mm = w;
                    r.face_h_mm = h;
                }
                self.current = Some(info);
                r
            }
            Err(e) => SkillResult::failed(command, &e.to_string()),
        }
    }

    fn approach(&mut self, command: &SkillCommand) -> Result<f64, String> {
        let object = self.current(command)?;
        let cell = &mut self.cell;
        pick::approach(&mut *cell.arm, &mut *cell.gripper, &self.pick, &object)
            .map_err(|e| e.to_string())
    }

    fn grasp(&mut self, command: &SkillCommand) -> Result<f64, String> {
        let object = self.current(command)?;
        pick::grasp(&mut *self.cell.gripper, &self.pick, &object).map_err(|e| e.to_string())
    }

    /// Streams one squeeze; its result carries the samples sent.
    fn squeeze(
        &mut self,
        command: &SkillCommand,
        samples: &Sender<GripperSample>,
        verdicts: &Receiver<SqueezeVerdict>,
    ) -> SkillResult {
        let object = match self.current(command) {
            Ok(o) => o,
            Err(e) => return SkillResult::failed(command, &e),
        };
        let params = &self.setup.config.squeeze;
        let plan = SqueezePlan {
            speed_mm_s: command.speed_mm_s,
            profile: params.profile,
            target_strain: command.target_strain,
            force_limit_n: command.force_limit_n,
            budget_s: params.budget_s,
            start_margin_mm: APPROACH_MM,
        };
        let lift = params.lift_while_squeezing && !self.lifted;
        let (id, attempt) = (command.object_id, command.attempt);
        let sent = Cell::new(0);
        let mut early = params.early_decision.then(|| EarlyStop {
            verdicts,
            object_id: id,
            attempt,
            sent: &sent,
            schedule: ProvisionalSchedule::default(),
            scheduled: 0,
            lockstep: self.setup.config.drivers.is_none() && !self.setup.real_time,
            released: false,
            error: None,
        });
        let watch: &mut dyn SqueezeWatch = match early.as_mut() {
            Some(e) => e,
            None => &mut NoWatch,
        };
        let faults = self.setup.faults.of_squeeze(id, attempt);
        // The node this one replaces already died (or hung and was killed) of this object's
        // process fault.
        let replayed: Vec<Fault>;
        let faults = if self.setup.lost_object == Some(id) {
            replayed = faults
                .iter()
                .filter(|f| !f.ends_the_node())
                .cloned()
                .collect();
            &replayed[..]
        } else {
            faults
        };
        let device = self.cell.gripper.device();
        let mut publisher = Publisher {
            samples,
            object_id: id,
            attempt,
            device,
            sent: &sent,
        };
        let seed = self.setup.seed ^ id.rotate_left(17) ^ u64::from(attempt);
        let mut stream = FaultyStream::new(&mut publisher, faults, device, seed);
        let mut gripper = FaultyGripper {
            inner: &mut *self.cell.gripper,
            faults,
        };
        let result = if lift {
            let plans = (&plan, &self.place);
            let arm = &mut *self.cell.arm;
            place::squeeze_and_lift(arm, &mut gripper, plans, &object, &mut stream, watch)
                .map(|done| done.squeeze.duration_s)
        } else {
            squeeze::squeeze_watched(&mut gripper, &plan, &object, &mut stream, watch)
                .map(|report| report.duration_s)
        };
        self.lifted |= lift && result.is_ok();
        let sent = sent.get();
        match result {
            Ok(duration_s) => {
                let mut r = ok_after(command, duration_s);
                r.samples = sent;
                r
            }
            Err(e @ SkillError::Sink(_)) => {
                tracing::error!(error = %e, "publishing the squeeze");
                SkillResult::failed(command, &e.to_string())
            }
            Err(e) => SkillResult::failed(command, &e.to_string()),
        }
    }

    fn place(&mut self, command: &SkillCommand) -> Result<f64, String> {
        let bin = command.bin_str();
        let Some(pose) = self.setup.config.base_from_bins.get(bin).copied() else {
            return Err(format!("no bin '{bin}' in the cell config"));
        };
        let cell = &mut self.cell;
        let seconds = if self.lifted {
            place::carry(&mut *cell.arm, &mut *cell.gripper, &self.place, &pose)
        } else {
            place::place(&mut *cell.arm, &mut *cell.gripper, &self.place, &pose)
        }
        .map_err(|e| e.to_string())?;
        self.current = None;
        self.lifted = false;
        Ok(seconds)
    }

    fn halt(&mut self) -> Result<f64, String> {
        self.cell
            .arm
            .stop()
            .map(|()| 0.0)
            .map_err(|e: DeviceError| e.to_string())
    }
}

fn ok_after(command: &SkillCommand, duration_s: f64) -> SkillResult {
    let mut r = SkillResult::for_command(command, ResultStatus::Ok);
    r.duration_s = duration_s;
    r
}

fn timed(command: &SkillCommand, outcome: Result<f64, String>) -> SkillResult {
    match outcome {
        Ok(duration_s) => ok_after(command, duration_s),
        Err(e) => SkillResult::failed(command, &e),
    }
}

/// Runs the device node until told to shut down or the supervisor is gone.
pub fn run(setup: DriverSetup) -> anyhow::Result<()> {
    let (pick, place) = plans(&setup.config);
    let mut node = Node {
        cell: build_devices(&setup)?,
        setup: &setup,
        pick,
        place,
        current: None,
        lifted: false,
    };
    let ipc = &setup.ipc;
    let iox = crate::ipc::open_node(ipc, NodeKind::Driver.name())?;
    let commands = Receiver::<SkillCommand>::open(&iox, ipc)?;
    let results = Sender::<SkillResult>::open(&iox, ipc)?;
    let samples = Sender::<GripperSample>::open(&iox, ipc)?;
    let verdicts = Receiver::<SqueezeVerdict>::open(&iox, ipc)?;
    let heartbeat = Sender::<Heartbeat>::open(&iox, ipc)?;
    let mut beat = 0u64;
    heartbeat.send(Heartbeat::new(
        NodeKind::Driver,
        beat,
        setup.start_time_s + node.cell.clock.now_s(),
    ))?;
    tracing::info!(
        cell = %ipc.cell,
        objects = setup.objects.len(),
        skipped = setup.skip_ids.len(),
        "driver ready"
    );
    loop {
        let Some(command) = commands.recv_timeout(Duration::from_millis(500))? else {
            if !parent_alive() {
                tracing::warn!("supervisor gone: driver exits");
                return Ok(());
            }
            beat += 1;
            heartbeat.send(Heartbeat::new(
                NodeKind::Driver,
                beat,
                setup.start_time_s + node.cell.clock.now_s(),
            ))?;
            continue;
        };
        let Some(kind) = command.kind() else {
            results.send(SkillResult::failed(&command, "unknown command kind"))?;
            continue;
        };
        let mut result = match kind {
            CommandKind::Shutdown => {
                tracing::info!("driver shuts down");
                return Ok(());
            }
            CommandKind::NextObject => node.next_object(&command),
            CommandKind::Approach => {
                let outcome = node.approach(&command);
                timed(&command, outcome)
            }
            CommandKind::Grasp => {
                let outcome = node.grasp(&command);
                timed(&command, outcome)
            }
            CommandKind::Squeeze => node.squeeze(&command, &samples, &verdicts),
            CommandKind::Place => {
                let outcome = node.place(&command);
                timed(&command, outcome)
            }
            CommandKind::Halt => {
                let outcome = node.halt();
                timed(&command, outcome)
            }
        };
        result.sim_time_s = setup.start_time_s + node.cell.clock.now_s();
        results.send(result)?;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_place_plan_blends_as_the_config_says() {
        let fast = include_str!("../../../config/cell_fast.yaml");
        let config = CellConfig::from_yaml_str(fast, "config/cell_fast.yaml").unwrap();
        let (pick, place) = plans(&config);
        assert_eq!(place.blend_radius_m, 0.05);
        assert_eq!(place.lift_height_m, pick.approach_height_m);
        let study = include_str!("../../../config/cell.yaml");
        let config = CellConfig::from_yaml_str(study, "config/cell.yaml").unwrap();
        assert_eq!(plans(&config).1.blend_radius_m, 0.0);
    }
}
