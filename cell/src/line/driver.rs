//! The driver process (`sortcell node driver`): the simulated arm, gripper, conveyor and clock.
//!
//! It serves [`SkillCommand`]s one at a time and answers each with a [`SkillResult`] carrying the
//! simulated time; a squeeze streams its samples on `gripper_samples` (begin, samples, end) as
//! fast as the machine allows (or paced to the wall clock with `--real-time`). Simulated time
//! lives here, so a run is deterministic for a seed. On a real cell this process talks to the
//! hardware behind the same commands.
//!
//! Faults for scenario tests arrive as flags on the command ([`fault`]): the driver corrupts the
//! stream or stalls exactly as asked, so the rest of the cell meets them as it would on a line.

use std::time::Duration;

use anyhow::Context;
use nalgebra::{Isometry3, Vector3};
use robots::device::gripper::{Gripper, SqueezeCommand, StopCondition};
use robots::device::{contact_area_mm2, Device, RawSample};
use robots::kinematics::SimArm;
use robots::sim::clock::{Pacing, SimClock};
use robots::sim::conveyor::{Arrival, Conveyor};
use robots::sim::gripper::SimGripper;
use robots::sim::material::Material;
use robots::sim::noise::Noise;
use robots::sim::APPROACH_MM;

use crate::config::CellConfig;
use crate::ipc::payload::fault;
use crate::ipc::{
    CommandKind, GripperSample, Heartbeat, IpcConfig, NodeKind, Receiver, ResultStatus, Sender,
    SkillCommand, SkillResult,
};

use super::parent_alive;

/// Jaw speed used to move the gripper to the object and to open it (not the squeeze speed).
const JAW_TRAVEL_MM_S: f64 = 100.0;

/// Everything the driver needs to build its world.
#[derive(Debug)]
pub struct DriverSetup {
    pub ipc: IpcConfig,
    pub config: CellConfig,
    pub objects: Vec<Material>,
    pub seed: u64,
    pub real_time: bool,
}

struct World {
    config: CellConfig,
    arm: SimArm,
    gripper: SimGripper,
    objects: Vec<Material>,
    seed: u64,
    conveyor: Conveyor,
    next_index: u64,
    current: Option<Arrival>,
    clock: SimClock,
}

impl World {
    fn new(setup: &DriverSetup) -> anyhow::Result<World> {
        let arm = setup.config.arm.load().context("loading the arm")?;
        let gripper = SimGripper::new(setup.config.gripper.device(), setup.seed ^ 0x6772_6970);
        let pacing = if setup.real_time {
            Pacing::WallClock { speedup: 1.0 }
        } else {
            Pacing::AsFastAsPossible
        };
        Ok(World {
            config: setup.config.clone(),
            arm: SimArm::at_home(arm),
            gripper,
            objects: setup.objects.clone(),
            seed: setup.seed,
            conveyor: Conveyor::new(setup.objects.clone(), setup.seed),
            next_index: 0,
            current: None,
            clock: SimClock::new(pacing),
        })
    }

    /// The arrival with conveyor index `index` (the conveyor is rewound or skipped as needed, so
    /// a restarted driver delivers the same object for the same index).
    fn arrival(&mut self, index: u64) -> Option<Arrival> {
        if index < self.next_index {
            self.conveyor = Conveyor::new(self.objects.clone(), self.seed);
            self.next_index = 0;
        }
        while self.next_index < index {
            self.conveyor.next()?;
            self.next_index += 1;
        }
        self.next_index += 1;
        self.conveyor.next()
    }

    fn move_to(&mut self, base_from_tcp: &Isometry3<f64>) -> Result<f64, String> {
        let report = self
            .arm
            .move_to_pose(base_from_tcp)
            .map_err(|e| e.to_string())?;
        let duration_s = report.duration_s();
        self.clock.advance(duration_s);
        Ok(duration_s)
    }

    fn jaws_to(&mut self, width_mm: f64) -> Result<f64, String> {
        let travel_mm = (self.gripper.width_mm() - width_mm).abs();
        self.gripper
            .move_to_width(width_mm)
            .map_err(|e| e.to_string())?;
        let duration_s = travel_mm / JAW_TRAVEL_MM_S;
        self.clock.advance(duration_s);
        Ok(duration_s)
    }

    fn pick_pose(&self, arrival: &Arrival) -> Isometry3<f64> {
        let mut pose = self.config.base_from_pick;
        pose.translation.vector +=
            Vector3::new(arrival.grasp_offset_m.x, arrival.grasp_offset_m.y, 0.0);
        pose
    }
}

/// Runs the driver until told to shut down or the supervisor is gone.
pub fn run(setup: DriverSetup) -> anyhow::Result<()> {
    let mut world = World::new(&setup)?;
    let node = crate::ipc::open_node(&setup.ipc, NodeKind::Driver.name())?;
    let commands = Receiver::<SkillCommand>::open(&node, &setup.ipc)?;
    let results = Sender::<SkillResult>::open(&node, &setup.ipc)?;
    let samples = Sender::<GripperSample>::open(&node, &setup.ipc)?;
    let heartbeat = Sender::<Heartbeat>::open(&node, &setup.ipc)?;
    let mut beat = 0u64;
    heartbeat.send(Heartbeat::new(NodeKind::Driver, beat, world.clock.now_s()))?;
    tracing::info!(cell = %setup.ipc.cell, objects = setup.objects.len(), "driver ready");
    loop {
        let Some(command) = commands.recv_timeout(Duration::from_millis(500))? else {
            if !parent_alive() {
                tracing::warn!("supervisor gone: driver exits");
                return Ok(());
            }
            beat += 1;
            heartbeat.send(Heartbeat::new(NodeKind::Driver, beat, world.clock.now_s()))?;
            continue;
        };
        if command.faults & fault::CRASH != 0 {
            tracing::warn!(object = command.object_id, "fault injection: driver dies");
            std::process::exit(3);
        }
        if command.faults & fault::STALL != 0 && command.fault_param.is_finite() {
            tracing::warn!(
                seconds = command.fault_param,
                "fault injection: driver stalls"
            );
            std::thread::sleep(Duration::from_secs_f64(
                command.fault_param.clamp(0.0, 60.0),
            ));
        }
        let Some(kind) = command.kind() else {
            results.send(SkillResult::failed(&command, "unknown command kind"))?;
            continue;
        };
        let mut result = match kind {
            CommandKind::Shutdown => {
                tracing::info!("driver shuts down");
                return Ok(());
            }
            CommandKind::NextObject => next_object(&mut world, &command),
            CommandKind::Approach => approach(&mut world, &command),
            CommandKind::Grasp => grasp(&mut world, &command),
            CommandKind::Squeeze => squeeze(&mut world, &command, &samples)?,
            CommandKind::Place => place(&mut world, &command),
            CommandKind::Halt => {
                let mut r = SkillResult::for_command(&command, ResultStatus::Ok);
                r.duration_s = 0.0;
                r
            }
        };
        result.sim_time_s = world.clock.now_s();
        results.send(result)?;
        world.clock.pace();
    }
}

fn ok_after(command: &SkillCommand, duration_s: f64) -> SkillResult {
    let mut r = SkillResult::for_command(command, ResultStatus::Ok);
    r.duration_s = duration_s;
    r
}

fn next_object(world: &mut World, command: &SkillCommand) -> SkillResult {
    world.gripper.take();
    match world.arrival(command.object_id) {
        None => {
            world.current = None;
            SkillResult::for_command(command, ResultStatus::NoMoreObjects)
        }
        Some(arrival) => {
            let mut r = ok_after(command, 0.0).with_truth(
                &arrival.material,
                arrival.truth_class.as_deref().unwrap_or(""),
            );
            r.thickness_mm = arrival.thickness_mm;
            if let Some((w, h)) = arrival.face_mm {
                r.face_w_mm = w;
                r.face_h_mm = h;
            }
            world.current = Some(arrival);
            r
        }
    }
}

fn current<'a>(world: &'a World, command: &SkillCommand) -> Result<&'a Arrival, String> {
    match &world.current {
        Some(a) if a.id == command.object_id => Ok(a),
        _ => Err(format!(
            "object {} is not at the pick pose",
            command.object_id
        )),
    }
}

fn approach(world: &mut World, command: &SkillCommand) -> SkillResult {
    let run = |world: &mut World| -> Result<f64, String> {
        let arrival = current(world, command)?.clone();
        if command.faults & fault::UNREACHABLE != 0 {
            return Err("pick pose unreachable (fault injection: object off the belt)".into());
        }
        let pick = world.pick_pose(&arrival);
        let mut above = pick;
        above.translation.vector.z += world.config.approach_height_m;
        let open_s = world.jaws_to(world.gripper.max_width_mm())?;
        Ok(open_s + world.move_to(&above)? + world.move_to(&pick)?)
    };
    match run(world) {
        Ok(duration_s) => ok_after(command, duration_s),
        Err(e) => SkillResult::failed(command, &e),
    }
}

fn grasp(world: &mut World, command: &SkillCommand) -> SkillResult {
    let run = |world: &mut World| -> Result<f64, String> {
        let arrival = current(world, command)?.clone();
        world.gripper.place(arrival.object.clone());
        world.jaws_to(arrival.thickness_mm + APPROACH_MM)
    };
    match run(world) {
        Ok(duration_s) => ok_after(command, duration_s),
        Err(e) => SkillResult::failed(command, &e),
    }
}

/// Streams one squeeze; only a failure to publish (an IPC error) is an `Err`.
fn squeeze(
    world: &mut World,
    command: &SkillCommand,
    samples: &Sender<GripperSample>,
) -> anyhow::Result<SkillResult> {
    let arrival = match current(world, command) {
        Ok(a) => a.clone(),
        Err(e) => return Ok(SkillResult::failed(command, &e)),
    };
    let device = world.config.gripper.device();
    let pad_mm2 = device.default_pad_area_mm2();
    let area_mm2 = contact_area_mm2(pad_mm2, arrival.face_mm);
    if command.faults & fault::SLIP != 0 {
        // The object slipped out: the jaws close on nothing.
        world.gripper.take();
    }
    // A re-squeeze starts from just above the object again.
    if let Err(e) = world.jaws_to(arrival.thickness_mm + APPROACH_MM) {
        return Ok(SkillResult::failed(command, &e));
    }
    let squeeze = SqueezeCommand {
        speed_mm_s: command.speed_mm_s,
        stop: StopCondition {
            target_strain: Some(command.target_strain),
            force_limit_n: Some(command.force_limit_n),
        },
        thickness_mm: Some(arrival.thickness_mm),
    };
    let (id, attempt) = (command.object_id, command.attempt);
    let start = RawSample {
        time_s: 0.0,
        width_mm: world.gripper.width_mm(),
        effort: f64::NAN,
    };
    samples.send(GripperSample::begin(
        id,
        attempt,
        device,
        start,
        Some(arrival.thickness_mm),
        area_mm2,
    ))?;
    let mut corrupt = Corruption::new(
        command,
        device,
        world.seed ^ id.rotate_left(17) ^ u64::from(attempt),
    );
    let mut send_error = None;
    let mut sent = 0u32;
    let report = world.gripper.squeeze(&squeeze, &mut |raw: RawSample| {
        if send_error.is_some() {
            return;
        }
        for raw in corrupt.apply(raw) {
            match samples.send(GripperSample::sample(id, attempt, device, raw)) {
                Ok(_) => sent += 1,
                Err(e) => send_error = Some(e),
            }
        }
    });
    if let Some(e) = send_error {
        return Err(e.into());
    }
    let report = match report {
        Ok(report) => report,
        Err(e) => {
            samples.send(GripperSample::finish(id, attempt, device, f64::NAN, true))?;
            return Ok(SkillResult::failed(command, &e.to_string()));
        }
    };
    world.clock.advance(report.duration_s);
    if command.faults & fault::STREAM_STOPS == 0 {
        samples.send(GripperSample::finish(
            id,
            attempt,
            device,
            report.duration_s,
            false,
        ))?;
    }
    let mut r = ok_after(command, report.duration_s);
    r.samples = sent;
    Ok(r)
}

fn place(world: &mut World, command: &SkillCommand) -> SkillResult {
    let run = |world: &mut World| -> Result<f64, String> {
        let bin = command.bin_str().to_string();
        let Some(pose) = world.config.base_from_bins.get(&bin).copied() else {
            return Err(format!("no bin '{bin}' in the cell config"));
        };
        let mut above_pick = world.arm.base_from_tcp().map_err(|e| e.to_string())?;
        above_pick.translation.vector.z += world.config.approach_height_m;
        let lift_s = world.move_to(&above_pick)?;
        let move_s = world.move_to(&pose)?;
        let open_s = world.jaws_to(world.gripper.max_width_mm())?;
        world.gripper.take();
        world.current = None;
        Ok(lift_s + move_s + open_s)
    };
    match run(world) {
        Ok(duration_s) => ok_after(command, duration_s),
        Err(e) => SkillResult::failed(command, &e),
    }
}

/// Applies the stream faults of a squeeze command to each sample, deterministically.
struct Corruption {
    faults: u32,
    param: f64,
    index: u64,
    full_scale: f64,
    noise: Noise,
    last_time_s: f64,
}

impl Corruption {
    fn new(command: &SkillCommand, device: Device, seed: u64) -> Corruption {
        Corruption {
            faults: command.faults,
            param: command.fault_param,
            index: 0,
            full_scale: device.effort_full_scale().unwrap_or(1e3),
            noise: Noise::new(seed),
            last_time_s: 0.0,
        }
    }

    /// The samples to send for one true sample (none when dropped, two when repeated).
    fn apply(&mut self, mut raw: RawSample) -> Vec<RawSample> {
        self.index += 1;
        let f = self.faults;
        if f & fault::PAUSE_MIDWAY != 0 && self.index == 100 {
            std::thread::sleep(Duration::from_millis(300));
        }
        if f & fault::DROP_SAMPLES != 0 && self.noise.unit() < self.param.clamp(0.0, 1.0) {
            return Vec::new();
        }
        if f & fault::NAN_SAMPLES != 0 && self.index % 50 == 25 {
            raw.effort = f64::NAN;
        }
        if f & fault::INF_SAMPLES != 0 && self.index % 50 == 25 {
            raw.width_mm = f64::INFINITY;
        }
        if f & fault::SATURATE != 0 && self.index >= 40 {
            // A stuck sensor: it reads its full scale (or, without one, a constant).
            raw.effort = self.full_scale;
        }
        if f & fault::BACKWARDS_TIME != 0 && self.index % 60 == 30 {
            raw.time_s = self.last_time_s - 0.01;
        }
        self.last_time_s = raw.time_s;
        if f & fault::REPEAT_TIME != 0 && self.index % 60 == 30 {
            return vec![raw, raw];
        }
        vec![raw]
    }
}
