//! The simulated cell: an arm, a squeezing device and a conveyor that share one world, each
//! implementing its device trait.
//!
//! - [`SimCell`]: built from a [`SimCellSetup`]; its fields [`SimCell::arm`] ([`RobotArm`]),
//!   [`SimCell::gripper`] ([`Gripper`]) and [`SimCell::conveyor`] ([`ObjectSource`]) are handed
//!   to the skills like real devices; [`SimCell::clock`] is their [`CellClock`].
//! - The world they share: the simulated clock (every operation advances it by its duration,
//!   and waits for the wall clock when paced), the TCP pose, the object lying at the pick pose,
//!   the object between the jaws, and where released objects landed ([`Landing`]).
//!
//! Objects move between the belt, the jaws and the bins by the rules of [`super::handling`]:
//! closing jaws at an object's grasp pose take it, opening fully releases it where the TCP is.
//!
//! Deterministic for a seed: the conveyor draws each grasp from the seed, the device noise from
//! another stream of it.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::rc::Rc;

use nalgebra::Isometry3;

use crate::device::arm::{JointState, MotionLimits, MoveReport, RobotArm};
use crate::device::clock::CellClock;
use crate::device::conveyor::{ObjectInfo, ObjectSource};
use crate::device::gripper::{Gripper, JawMove, SqueezeCommand, SqueezeControl, SqueezeReport};
use crate::device::{Device, DeviceError, RawSample};
use crate::kinematics::{Arm, JointMove, KinematicsError, RetargetMove, SimArm};

use super::clock::{Pacing, SimClock};
use super::gripper::SimGripper;
use super::handling::{Handling, Landing};
use super::stream::ObjectStream;

/// Everything a simulated cell is built from.
#[derive(Clone, Debug)]
pub struct SimCellSetup {
    /// The arm's kinematics (it starts at the arm's home joints).
    pub arm: Arm,
    /// The squeezing device.
    pub device: Device,
    /// The objects the conveyor carries, in order (their index is their id).
    pub objects: ObjectStream,
    /// Ids never delivered (recorded by an earlier run).
    pub skip_ids: BTreeSet<u64>,
    pub seed: u64,
    /// The nominal pick pose (`base_from_tcp` of a grasp of an object at zero offset).
    pub base_from_pick: Isometry3<f64>,
    /// Named places objects can be released over (the bins).
    pub places: Vec<(String, Isometry3<f64>)>,
    pub pacing: Pacing,
}

#[derive(Debug)]
struct World {
    clock: SimClock,
    base_from_tcp: Isometry3<f64>,
    handling: Handling,
}

impl World {
    fn advance(&mut self, dt_s: f64) {
        self.clock.advance(dt_s);
        self.clock.pace();
    }

    fn advance_to(&mut self, time_s: f64) {
        self.clock.advance_to(time_s);
        self.clock.pace();
    }
}

type Shared = Rc<RefCell<World>>;

/// A simulated cell (see the module doc).
#[derive(Debug)]
pub struct SimCell {
    pub arm: SimArmDevice,
    pub gripper: SimGripperDevice,
    pub conveyor: SimConveyor,
    pub clock: SimCellClock,
    world: Shared,
}

impl SimCell {
    pub fn new(setup: SimCellSetup) -> Result<SimCell, DeviceError> {
        let arm = SimArm::at_home(setup.arm);
        let base_from_tcp = arm
            .base_from_tcp()
            .map_err(|e| kinematics_error(arm.arm().name(), e))?;
        let world = Rc::new(RefCell::new(World {
            clock: SimClock::new(setup.pacing),
            base_from_tcp,
            handling: Handling::new(
                setup.objects,
                setup.seed,
                setup.skip_ids,
                setup.base_from_pick,
                setup.places,
            ),
        }));
        Ok(SimCell {
            arm: SimArmDevice {
                name: arm.arm().name().to_string(),
                arm,
                world: world.clone(),
                moving: None,
            },
            gripper: SimGripperDevice {
                inner: SimGripper::new(setup.device, setup.seed ^ 0x6772_6970),
                world: world.clone(),
            },
            conveyor: SimConveyor {
                world: world.clone(),
            },
            clock: SimCellClock {
                world: world.clone(),
            },
            world,
        })
    }

    /// Where every released or passed-by object landed so far, in order.
    pub fn landings(&self) -> Vec<Landing> {
        self.world.borrow().handling.landings().to_vec()
    }

    /// The id of the object between the jaws, if any.
    pub fn held(&self) -> Option<u64> {
        self.world.borrow().handling.held()
    }

    /// The simulated ground truth of object `id`: its material and class (tests and the
    /// simulator's own checks only; the cell never sees it).
    pub fn truth(&self, id: u64) -> Option<(String, Option<String>)> {
        let world = self.world.borrow();
        let (m, c) = world.handling.truth(id)?;
        Some((m.to_string(), c.map(str::to_string)))
    }
}

/// The simulated cell's clock.
#[derive(Debug)]
pub struct SimCellClock {
    world: Shared,
}

impl CellClock for SimCellClock {
    fn now_s(&self) -> f64 {
        self.world.borrow().clock.now_s()
    }
}

/// The device error of a kinematics error of arm `device` (also used by the wire drivers).
pub fn kinematics_error(device: &str, e: KinematicsError) -> DeviceError {
    match e {
        KinematicsError::Unreachable { .. } => DeviceError::Unreachable {
            device: device.to_string(),
            detail: e.to_string(),
        },
        KinematicsError::OutOfLimits {
            value_rad: value, ..
        }
        | KinematicsError::NotFinite {
            value_rad: value, ..
        } => DeviceError::invalid(device, "joints_rad", value, e.to_string()),
        KinematicsError::InvalidParameter { value, .. } => {
            DeviceError::invalid(device, "limits", value, e.to_string())
        }
        KinematicsError::JointCount { got, .. } => {
            DeviceError::invalid(device, "joints_rad", got as f64, e.to_string())
        }
        other => DeviceError::Fault {
            device: device.to_string(),
            code: 0,
            message: other.to_string(),
        },
    }
}

/// The simulated arm: joint-space moves on the URDF chain at the limits' speed and
/// acceleration (capped by each joint's published velocity limit), IK for pose moves. A move
/// started with [`RobotArm::start_move_to_pose`] runs on the world's clock while other devices
/// advance it: the arm's joints at any time follow it ([`Motion`]), the TCP pose the world
/// knows is the target's once the move is waited for, and waiting advances the clock only to
/// its end. [`RobotArm::blend_move_to_pose`] leaves such a move within the blend radius of its
/// target for the next ([`RetargetMove`], from the joint velocities at that instant).
#[derive(Debug)]
pub struct SimArmDevice {
    name: String,
    arm: SimArm,
    world: Shared,
    /// The move under way.
    moving: Option<Motion>,
}

/// A move under way: its pieces on the world's clock and its report.
#[derive(Debug)]
struct Motion {
    /// (start time, piece) in time order; each piece runs from its start until the next's.
    pieces: Vec<(f64, Piece)>,
    /// When the last piece ends (at rest at the target).
    end_s: f64,
    report: MoveReport,
}

#[derive(Debug)]
enum Piece {
    /// From rest.
    Line(JointMove),
    /// Out of the piece before, from its joint velocities.
    Blend(RetargetMove),
}

impl Piece {
    fn duration_s(&self) -> f64 {
        match self {
            Piece::Line(m) => m.duration_s(),
            Piece::Blend(m) => m.duration_s(),
        }
    }

    fn sample(&self, t_s: f64) -> JointState {
        match self {
            Piece::Line(m) => m.sample(t_s),
            Piece::Blend(m) => m.sample(t_s),
        }
    }
}

impl Motion {
    /// The joint state at world time `t_s`.
    fn state_at(&self, t_s: f64) -> Option<JointState> {
        let (start_s, piece) = self
            .pieces
            .iter()
            .rev()
            .find(|(start_s, _)| *start_s <= t_s)
            .or(self.pieces.first())?;
        Some(piece.sample(t_s - start_s))
    }
}

/// Time step of the search for the blend point along a move, s.
const BLEND_SEARCH_DT_S: f64 = 0.004;

impl SimArmDevice {
    fn now_s(&self) -> f64 {
        self.world.borrow().clock.now_s()
    }

    /// Puts `piece` under way from now (the arm is at rest: any move before is finished).
    fn started(&mut self, piece: JointMove) -> Result<MoveReport, DeviceError> {
        self.finish_move()?;
        let now_s = self.now_s();
        let report = MoveReport {
            duration_s: piece.duration_s(),
            joints_rad: self.arm.joints_rad().to_vec(),
        };
        self.moving = Some(Motion {
            end_s: now_s + piece.duration_s(),
            pieces: vec![(now_s, Piece::Line(piece))],
            report: report.clone(),
        });
        Ok(report)
    }

    /// Puts `piece` under way from now and waits for it.
    fn run(&mut self, piece: JointMove) -> Result<MoveReport, DeviceError> {
        let report = self.started(piece)?;
        self.finish_move()?;
        Ok(report)
    }

    fn check_pose(&self, base_from_tcp: &Isometry3<f64>) -> Result<(), DeviceError> {
        let finite = base_from_tcp
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            && base_from_tcp.rotation.coords.iter().all(|v| v.is_finite());
        if finite {
            Ok(())
        } else {
            Err(DeviceError::invalid(
                &self.name,
                "base_from_tcp",
                f64::NAN,
                "pose must be finite",
            ))
        }
    }

    /// IK from the current joints and a move there within `limits` (not yet under way).
    fn plan_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<JointMove, DeviceError> {
        limits.validate(&self.name)?;
        self.check_pose(base_from_tcp)?;
        self.finish_move()?;
        let solution = self
            .arm
            .arm()
            .ik(base_from_tcp, self.arm.joints_rad())
            .map_err(|e| kinematics_error(&self.name, e))?;
        self.arm
            .move_joints_capped(
                &solution.joints_rad,
                limits.joint_speed_rad_s,
                limits.joint_accel_rad_s2,
            )
            .map(|report| report.joint_move)
            .map_err(|e| kinematics_error(&self.name, e))
    }

    /// The first time from now on at which the move under way has its TCP within
    /// `radius_m` of its target (its end if it never does before; now if it has ended).
    fn blend_time_s(&self, motion: &Motion, radius_m: f64) -> Result<f64, DeviceError> {
        let kinematics = |e| kinematics_error(&self.name, e);
        let target = self.arm.base_from_tcp().map_err(kinematics)?;
        let mut t_s = self.now_s();
        while t_s < motion.end_s {
            let Some(state) = motion.state_at(t_s) else {
                break;
            };
            let tcp = self
                .arm
                .arm()
                .fk_tcp(&state.positions_rad)
                .map_err(kinematics)?;
            if (tcp.translation.vector - target.translation.vector).norm() <= radius_m {
                return Ok(t_s);
            }
            t_s += BLEND_SEARCH_DT_S;
        }
        Ok(t_s.min(motion.end_s).max(self.now_s()))
    }

    /// [`RobotArm::blend_move_to_pose`] without the wait: the blended move is left under way.
    fn blend(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        blend_radius_m: f64,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        if !(blend_radius_m.is_finite() && blend_radius_m >= 0.0) {
            return Err(DeviceError::invalid(
                &self.name,
                "blend_radius_m",
                blend_radius_m,
                "must be finite and >= 0",
            ));
        }
        let under_way = self.moving.as_ref().filter(|_| blend_radius_m > 0.0);
        let Some(motion) = under_way else {
            let planned = self.plan_to_pose(base_from_tcp, limits)?;
            return self.started(planned);
        };
        limits.validate(&self.name)?;
        self.check_pose(base_from_tcp)?;
        let kinematics = |e| kinematics_error(&self.name, e);
        let blend_s = self.blend_time_s(motion, blend_radius_m)?;
        let Some(state) = motion.state_at(blend_s) else {
            let planned = self.plan_to_pose(base_from_tcp, limits)?;
            return self.started(planned);
        };
        // Solved from where the move under way was going (the arm's joints are its target).
        let solution = self
            .arm
            .arm()
            .ik(base_from_tcp, self.arm.joints_rad())
            .map_err(kinematics)?;
        let (to_rad, cap, accel) = (
            &solution.joints_rad,
            limits.joint_speed_rad_s,
            limits.joint_accel_rad_s2,
        );
        let line = |from_rad: &[f64]| {
            JointMove::plan_capped(self.arm.arm(), from_rad, to_rad, cap, accel).map(Piece::Line)
        };
        // At rest there (the move under way has ended): a straight line, as from rest. A blend
        // that no trajectory within the limits makes (a joint moving towards its limit, say)
        // waits for the move under way instead, as a controller refusing the blend would.
        let (blend_s, piece) = if state.velocities_rad_s.iter().all(|v| *v == 0.0) {
            (blend_s, line(&state.positions_rad))
        } else {
            match RetargetMove::plan(self.arm.arm(), &state, to_rad, cap, accel) {
                Ok(blend) => (blend_s, Ok(Piece::Blend(blend))),
                Err(KinematicsError::NoTrajectory { .. }) => {
                    (motion.end_s, line(self.arm.joints_rad()))
                }
                Err(e) => (blend_s, Err(e)),
            }
        };
        let piece = piece.map_err(kinematics)?;
        // Planned: from here on the move under way changes (on an error above it runs on).
        self.arm.set_joints(to_rad).map_err(kinematics)?;
        let end_s = blend_s + piece.duration_s();
        let report = MoveReport {
            duration_s: end_s - self.now_s(),
            joints_rad: solution.joints_rad.clone(),
        };
        if let Some(motion) = self.moving.as_mut() {
            motion.pieces.retain(|(start_s, _)| *start_s <= blend_s);
            motion.pieces.push((blend_s, piece));
            motion.end_s = end_s;
            motion.report = report.clone();
        }
        Ok(report)
    }
}

impl RobotArm for SimArmDevice {
    fn name(&self) -> &str {
        &self.name
    }

    fn dof(&self) -> usize {
        self.arm.arm().dof()
    }

    fn joint_state(&mut self) -> Result<JointState, DeviceError> {
        self.finish_move()?;
        Ok(self.arm.state())
    }

    fn tcp_pose(&mut self) -> Result<Isometry3<f64>, DeviceError> {
        self.finish_move()?;
        Ok(self.world.borrow().base_from_tcp)
    }

    fn move_joints(
        &mut self,
        target_rad: &[f64],
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        limits.validate(&self.name)?;
        self.finish_move()?;
        let planned = self
            .arm
            .move_joints_capped(
                target_rad,
                limits.joint_speed_rad_s,
                limits.joint_accel_rad_s2,
            )
            .map_err(|e| kinematics_error(&self.name, e))?;
        self.run(planned.joint_move)
    }

    fn move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        let planned = self.plan_to_pose(base_from_tcp, limits)?;
        self.run(planned)
    }

    fn stop(&mut self) -> Result<(), DeviceError> {
        // Moves run to their end (a started one too): there is never one to cut short.
        self.finish_move().map(drop)
    }

    fn start_move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        limits: &MotionLimits,
    ) -> Result<(), DeviceError> {
        let planned = self.plan_to_pose(base_from_tcp, limits)?;
        self.started(planned).map(drop)
    }

    fn finish_move(&mut self) -> Result<Option<MoveReport>, DeviceError> {
        let Some(motion) = self.moving.take() else {
            return Ok(None);
        };
        let pose = self
            .arm
            .base_from_tcp()
            .map_err(|e| kinematics_error(&self.name, e))?;
        let mut world = self.world.borrow_mut();
        world.base_from_tcp = pose;
        world.clock.advance_to(motion.end_s);
        world.clock.pace();
        Ok(Some(motion.report))
    }

    fn blend_move_to_pose(
        &mut self,
        base_from_tcp: &Isometry3<f64>,
        blend_radius_m: f64,
        limits: &MotionLimits,
    ) -> Result<MoveReport, DeviceError> {
        let report = self.blend(base_from_tcp, blend_radius_m, limits)?;
        self.finish_move()?;
        Ok(report)
    }
}

/// The simulated squeezing device in the world: takes and releases objects (module doc).
#[derive(Debug)]
pub struct SimGripperDevice {
    inner: SimGripper,
    world: Shared,
}

impl SimGripperDevice {
    /// Closing jaws take the object at the pick pose if the TCP is at its grasp pose.
    fn take_object_if_there(&mut self) {
        let mut world = self.world.borrow_mut();
        let tcp = world.base_from_tcp;
        if let Some(object) = world.handling.take(&tcp) {
            self.inner.place(object);
        }
    }

    /// Opened fully: what the jaws held falls where the TCP is.
    fn release(&mut self) {
        let Some(object) = self.inner.take() else {
            return;
        };
        let mut world = self.world.borrow_mut();
        let (tcp, now_s) = (world.base_from_tcp, world.clock.now_s());
        world.handling.release(object, &tcp, now_s);
    }
}

impl Gripper for SimGripperDevice {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn device(&self) -> Device {
        self.inner.device()
    }

    fn max_width_mm(&self) -> f64 {
        self.inner.max_width_mm()
    }

    fn width_mm(&mut self) -> Result<f64, DeviceError> {
        self.inner.width_mm()
    }

    fn move_to_width(&mut self, width_mm: f64) -> Result<JawMove, DeviceError> {
        let current_mm = self.inner.width_mm()?;
        if width_mm < current_mm {
            self.take_object_if_there();
        }
        let moved = self.inner.move_to_width(width_mm)?;
        self.world.borrow_mut().advance(moved.duration_s);
        if width_mm >= self.inner.max_width_mm() {
            self.release();
        }
        Ok(moved)
    }

    fn squeeze(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample),
    ) -> Result<SqueezeReport, DeviceError> {
        self.squeeze_controlled(cmd, &mut crate::device::never_release(on_sample))
    }

    /// The world's clock follows the samples (so that what the caller does at a sample, such
    /// as starting the arm, happens at that sample's time), paced once at the end.
    fn squeeze_controlled(
        &mut self,
        cmd: &SqueezeCommand,
        on_sample: &mut dyn FnMut(RawSample) -> SqueezeControl,
    ) -> Result<SqueezeReport, DeviceError> {
        cmd.validate(self.inner.name())?;
        self.take_object_if_there();
        let start_s = self.world.borrow().clock.now_s();
        let world = &self.world;
        let report = self.inner.squeeze_controlled(cmd, &mut |s| {
            // Paced per sample: with a wall clock the samples come at the device's rate, so
            // whoever watches them (an early decision) answers in the device's time.
            world.borrow_mut().advance_to(start_s + s.time_s);
            on_sample(s)
        })?;
        let mut world = self.world.borrow_mut();
        world.clock.advance_to(start_s + report.duration_s);
        world.clock.pace();
        Ok(report)
    }

    fn object_detected(&mut self) -> Result<bool, DeviceError> {
        self.inner.object_detected()
    }
}

/// The simulated conveyor with its vision stub.
#[derive(Debug)]
pub struct SimConveyor {
    world: Shared,
}

impl ObjectSource for SimConveyor {
    fn name(&self) -> &str {
        "conveyor"
    }

    fn next_object(&mut self) -> Result<Option<ObjectInfo>, DeviceError> {
        let mut world = self.world.borrow_mut();
        let now_s = world.clock.now_s();
        Ok(world.handling.next_object(now_s))
    }

    fn object_present(&mut self) -> Result<bool, DeviceError> {
        Ok(self.world.borrow().handling.object_present())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::device::conformance::{self, ArmCase, GripperFixture};
    use crate::device::gripper::StopCondition;
    use crate::kinematics::ArmModel;
    use crate::sim::material::shipped_library;
    use nalgebra::{Translation3, UnitQuaternion};

    fn down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(0.0, 1.0, 0.0, 0.0)),
        )
    }

    fn setup(device: Device, names: &[&str]) -> SimCellSetup {
        let lib = shipped_library();
        let model = match device {
            Device::OnRobotRg6 | Device::RobotiqFt300 => ArmModel::Ur10,
            _ => ArmModel::KinovaGen3,
        };
        SimCellSetup {
            arm: model.load().unwrap(),
            device,
            objects: names.iter().map(|n| lib.get(n).unwrap().clone()).collect(),
            skip_ids: BTreeSet::new(),
            seed: 3,
            base_from_pick: down(0.45, 0.0, 0.10),
            places: vec![("metal".into(), down(0.10, -0.50, 0.25))],
            pacing: Pacing::AsFastAsPossible,
        }
    }

    /// What a lift from the pick that blends into the move to `bin` did, sampled every 2 ms.
    struct Blended {
        /// From the lift's start until at rest over the bin, s.
        duration_s: f64,
        /// The lowest TCP height once the arm left the lift, m.
        lowest_after_blend_m: f64,
        /// Largest joint speed / velocity limit, and largest |dv/dt| / acceleration limit.
        speed_ratio: f64,
        accel_ratio: f64,
        end: Isometry3<f64>,
    }

    fn lift_then_blend(device: Device, bin: &Isometry3<f64>, radius_m: f64) -> Blended {
        let limits = MotionLimits::DEFAULT;
        let mut cell = SimCell::new(setup(device, &["steel_can"])).unwrap();
        cell.arm
            .move_to_pose(&down(0.45, 0.0, 0.10), &limits)
            .unwrap();
        let t0_s = cell.clock.now_s();
        cell.arm
            .start_move_to_pose(&down(0.45, 0.0, 0.25), &limits)
            .unwrap();
        cell.arm.blend(bin, radius_m, &limits).unwrap();
        let motion = cell.arm.moving.as_ref().unwrap();
        let arm = cell.arm.arm.arm().clone();
        let blend_s = motion.pieces.last().unwrap().0;
        let dt_s = 0.002;
        let mut previous = motion.state_at(t0_s).unwrap();
        let (mut speed_ratio, mut accel_ratio, mut lowest) = (0.0_f64, 0.0_f64, f64::INFINITY);
        let mut t_s = t0_s + dt_s;
        while t_s <= motion.end_s + dt_s {
            let state = motion.state_at(t_s).unwrap();
            for (j, joint) in arm.joints().iter().enumerate() {
                let v = state.velocities_rad_s[j];
                speed_ratio = speed_ratio.max(v.abs() / joint.velocity_limit_rad_s);
                let a = (v - previous.velocities_rad_s[j]).abs() / dt_s;
                accel_ratio = accel_ratio.max(a / limits.joint_accel_rad_s2);
            }
            if t_s >= blend_s {
                let z = arm
                    .fk_tcp(&state.positions_rad)
                    .unwrap()
                    .translation
                    .vector
                    .z;
                lowest = lowest.min(z);
            }
            previous = state;
            t_s += dt_s;
        }
        cell.arm.finish_move().unwrap();
        Blended {
            duration_s: cell.clock.now_s() - t0_s,
            lowest_after_blend_m: lowest,
            speed_ratio,
            accel_ratio,
            end: cell.arm.tcp_pose().unwrap(),
        }
    }

    #[test]
    fn a_lift_blends_into_the_carry_without_stopping_within_the_limits() {
        for device in [Device::Robotiq2F85, Device::OnRobotRg6] {
            for bin in [down(0.10, -0.50, 0.25), down(-0.20, 0.45, 0.25)] {
                let stop_and_go = lift_then_blend(device, &bin, 0.0);
                let blended = lift_then_blend(device, &bin, 0.05);
                let (a, b) = (stop_and_go.duration_s, blended.duration_s);
                assert!(
                    b < a - 0.1,
                    "{device:?}: blended {b:.3} s, stop and go {a:.3} s"
                );
                for run in [&stop_and_go, &blended] {
                    let off = (run.end.translation.vector - bin.translation.vector).norm();
                    assert!(off < 1e-4, "{off}");
                    assert!(run.speed_ratio <= 1.0 + 1e-9, "{}", run.speed_ratio);
                    // Finite differences across a piece boundary: 1 % slack.
                    assert!(run.accel_ratio <= 1.01, "{}", run.accel_ratio);
                }
                // It leaves the lift within 5 cm of its top (z 0.25 m) and does not sink
                // towards the belt on the way (the bins are as high as the lift's top).
                let lowest = blended.lowest_after_blend_m;
                assert!(lowest > 0.25 - 0.05 - 0.005, "{device:?}: {lowest:.4} m");
            }
        }
    }

    #[test]
    fn cycles_of_lift_and_blend_reach_every_bin_waiting_where_a_joint_limit_forbids_the_blend() {
        // 400 picks (grasp offsets within the conveyor's 2 cm) lifted and blended into the
        // carry to one of five bins, the arm's joints carried over from cycle to cycle (IK
        // starts from where the arm is). Where IK puts a joint at its limit over the bin
        // (joint_6 at 2.09 rad), no trajectory from the lift's velocities stops it there without
        // passing it: the arm then finishes the lift and moves from rest (measured: 3 of 400).
        let limits = MotionLimits::DEFAULT;
        let bins = [
            down(0.10, 0.50, 0.25),
            down(-0.20, 0.45, 0.25),
            down(0.10, -0.50, 0.25),
            down(-0.20, -0.45, 0.25),
            down(-0.40, 0.0, 0.25),
        ];
        let mut cell = SimCell::new(setup(Device::Robotiq2F85, &["steel_can"])).unwrap();
        let mut x: u64 = 12345;
        let (mut blended, mut waited) = (0, 0);
        for _ in 0..400 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let bin = &bins[(x >> 33) as usize % bins.len()];
            let dx = ((x >> 20) % 41) as f64 * 0.001 - 0.02;
            let dy = ((x >> 10) % 41) as f64 * 0.001 - 0.02;
            cell.arm
                .move_to_pose(&down(0.45 + dx, dy, 0.25), &limits)
                .unwrap();
            cell.arm
                .move_to_pose(&down(0.45 + dx, dy, 0.10), &limits)
                .unwrap();
            cell.arm
                .start_move_to_pose(&down(0.45 + dx, dy, 0.25), &limits)
                .unwrap();
            let lift_end_s = cell.arm.moving.as_ref().unwrap().end_s;
            cell.arm.blend(bin, 0.05, &limits).unwrap();
            let motion = cell.arm.moving.as_ref().unwrap();
            match motion.pieces.last().unwrap() {
                (_, Piece::Blend(_)) => blended += 1,
                (start_s, Piece::Line(_)) => {
                    assert_eq!(*start_s, lift_end_s, "a line starts at rest");
                    waited += 1;
                }
            }
            cell.arm.finish_move().unwrap();
            let reached = cell.arm.tcp_pose().unwrap();
            assert!((reached.translation.vector - bin.translation.vector).norm() < 1e-4);
        }
        assert!(
            waited >= 1 && blended >= 390,
            "{blended} blended, {waited} waited"
        );
    }

    #[test]
    fn a_blend_that_cannot_be_planned_leaves_the_move_under_way() {
        let limits = MotionLimits::DEFAULT;
        let mut cell = SimCell::new(setup(Device::Robotiq2F85, &["steel_can"])).unwrap();
        let lifted = down(0.45, 0.0, 0.25);
        cell.arm.start_move_to_pose(&lifted, &limits).unwrap();
        let far = down(4.0, 0.0, 0.25);
        assert!(matches!(
            cell.arm.blend_move_to_pose(&far, 0.05, &limits),
            Err(DeviceError::Unreachable { .. })
        ));
        assert!(matches!(
            cell.arm.blend_move_to_pose(&lifted, f64::NAN, &limits),
            Err(DeviceError::InvalidCommand {
                field: "blend_radius_m",
                ..
            })
        ));
        let reached = cell.arm.tcp_pose().unwrap();
        assert!((reached.translation.vector - lifted.translation.vector).norm() < 1e-4);
        // With nothing under way a blended move is a move.
        let bin = down(0.10, -0.50, 0.25);
        let report = cell.arm.blend_move_to_pose(&bin, 0.05, &limits).unwrap();
        assert!(report.duration_s > 0.1);
        let reached = cell.arm.tcp_pose().unwrap();
        assert!((reached.translation.vector - bin.translation.vector).norm() < 1e-4);
    }

    fn pick_pose(info: &ObjectInfo) -> Isometry3<f64> {
        let mut p = down(0.45, 0.0, 0.10);
        p.translation.vector += info.grasp_offset_m;
        p
    }

    #[test]
    fn an_object_goes_from_the_belt_through_the_jaws_into_the_bin() {
        let mut cell = SimCell::new(setup(Device::Robotiq2F85, &["steel_can"])).unwrap();
        let limits = MotionLimits::DEFAULT;
        let info = cell.conveyor.next_object().unwrap().unwrap();
        assert!(cell.conveyor.object_present().unwrap());
        assert_eq!(
            cell.truth(info.id),
            Some(("steel_can".to_string(), Some("metal".to_string())))
        );
        let t0 = cell.clock.now_s();
        cell.arm.move_to_pose(&pick_pose(&info), &limits).unwrap();
        assert!(cell.clock.now_s() > t0, "moves take simulated time");
        let thickness = info.thickness_mm.unwrap();
        cell.gripper.move_to_width(thickness + 5.0).unwrap();
        assert_eq!(cell.held(), Some(info.id));
        assert!(!cell.conveyor.object_present().unwrap());
        let cmd = SqueezeCommand {
            speed_mm_s: 30.0,
            stop: StopCondition::strain_or_force(0.5, 50.0),
            thickness_mm: Some(thickness),
            profile: Default::default(),
        };
        let report = cell.gripper.squeeze(&cmd, &mut |_| {}).unwrap();
        assert!(report.peak_force_n > 5.0, "{report:?}");
        cell.arm
            .move_to_pose(&down(0.10, -0.50, 0.25), &limits)
            .unwrap();
        cell.gripper.open().unwrap();
        assert_eq!(cell.held(), None);
        let landings = cell.landings();
        assert_eq!(landings.len(), 1);
        assert_eq!(
            (landings[0].object_id, landings[0].place.as_str()),
            (0, "metal")
        );
        assert_eq!(cell.conveyor.next_object().unwrap(), None);
    }

    #[test]
    fn the_arm_lifts_while_the_gripper_squeezes_and_the_clock_takes_the_longer() {
        let lift_during = |speed_mm_s: f64, start_at: usize| {
            let mut cell = SimCell::new(setup(Device::Robotiq2F85, &["steel_can"])).unwrap();
            let limits = MotionLimits::DEFAULT;
            let info = cell.conveyor.next_object().unwrap().unwrap();
            let grasp = pick_pose(&info);
            cell.arm.move_to_pose(&grasp, &limits).unwrap();
            let thickness = info.thickness_mm.unwrap();
            cell.gripper.move_to_width(thickness + 5.0).unwrap();
            let mut lifted = grasp;
            lifted.translation.vector.z += 0.15;
            let cmd = SqueezeCommand {
                speed_mm_s,
                stop: StopCondition::strain_or_force(0.5, 50.0),
                thickness_mm: Some(thickness),
                profile: Default::default(),
            };
            let t0 = cell.clock.now_s();
            let (arm, mut started_s, mut count) = (&mut cell.arm, None, 0);
            let clock = &cell.clock;
            let report = cell
                .gripper
                .squeeze_controlled(&cmd, &mut |s| {
                    if count == start_at {
                        // The world's clock is at this sample while the squeeze runs.
                        assert!((clock.now_s() - (t0 + s.time_s)).abs() < 1e-9);
                        arm.start_move_to_pose(&lifted, &limits).unwrap();
                        started_s = Some(s.time_s);
                    }
                    count += 1;
                    SqueezeControl::Continue
                })
                .unwrap();
            let lift = cell.arm.finish_move().unwrap().unwrap();
            assert_eq!(cell.arm.finish_move().unwrap(), None);
            let tcp = cell.arm.tcp_pose().unwrap();
            assert!((tcp.translation.vector - lifted.translation.vector).norm() < 1e-3);
            assert_eq!(cell.held(), Some(info.id), "still between the jaws");
            let end = started_s.unwrap() + lift.duration_s;
            let elapsed = cell.clock.now_s() - t0;
            assert!(
                (elapsed - end.max(report.duration_s)).abs() < 1e-9,
                "{elapsed} vs lift {end}, squeeze {}",
                report.duration_s
            );
            (lift.duration_s, report.duration_s, elapsed)
        };
        // The lift (about 0.6 s) outlasts a 131 mm/s squeeze started with it ...
        let (lift_s, squeeze_s, elapsed) = lift_during(131.33, 0);
        assert!(lift_s > squeeze_s && (elapsed - lift_s).abs() < 1e-9);
        // ... and is over long before a 30 mm/s one, even started part-way.
        let (lift_s, squeeze_s, elapsed) = lift_during(30.0, 20);
        assert!(squeeze_s > lift_s && (elapsed - squeeze_s).abs() < 1e-9);
    }

    #[test]
    fn jaws_closing_away_from_the_object_take_nothing_and_passed_objects_are_recorded() {
        let mut cell = SimCell::new(setup(Device::Robotiq2F85, &["small_box", "carton"])).unwrap();
        let info = cell.conveyor.next_object().unwrap().unwrap();
        let mut off = pick_pose(&info);
        off.translation.vector.x += 0.05;
        cell.arm.move_to_pose(&off, &MotionLimits::DEFAULT).unwrap();
        cell.gripper.move_to_width(20.0).unwrap();
        assert_eq!(cell.held(), None);
        assert!(!cell.gripper.object_detected().unwrap());
        cell.conveyor.next_object().unwrap().unwrap();
        assert_eq!(cell.landings()[0].place, "belt_end");
    }

    #[test]
    fn released_at_the_pick_pose_the_object_goes_with_the_belt() {
        let mut cell = SimCell::new(setup(Device::Robotiq2F85, &["small_bottle"])).unwrap();
        let info = cell.conveyor.next_object().unwrap().unwrap();
        cell.arm
            .move_to_pose(&pick_pose(&info), &MotionLimits::DEFAULT)
            .unwrap();
        cell.gripper.move_to_width(50.0).unwrap();
        assert_eq!(cell.held(), Some(0));
        cell.gripper.open().unwrap();
        assert!(!cell.conveyor.object_present().unwrap());
        assert_eq!(cell.landings()[0].place, "belt");
        // Closing again catches nothing.
        cell.gripper.move_to_width(50.0).unwrap();
        assert_eq!(cell.held(), None);
    }

    #[test]
    fn skipped_ids_are_never_delivered() {
        let mut s = setup(Device::Robotiq2F85, &["small_box", "carton", "steel_can"]);
        s.skip_ids = [0, 2].into_iter().collect();
        let mut cell = SimCell::new(s).unwrap();
        assert_eq!(cell.conveyor.next_object().unwrap().unwrap().id, 1);
        assert_eq!(cell.conveyor.next_object().unwrap(), None);
    }

    /// Delivers the next object and brings the arm to its grasp pose.
    struct Deliver<'a> {
        arm: &'a mut SimArmDevice,
        conveyor: &'a mut SimConveyor,
        base_from_pick: Isometry3<f64>,
    }

    impl GripperFixture for Deliver<'_> {
        fn load(&mut self, _gripper: &mut dyn Gripper) -> Result<f64, String> {
            let info = self
                .conveyor
                .next_object()
                .map_err(|e| e.to_string())?
                .ok_or("no object")?;
            let mut pose = self.base_from_pick;
            pose.translation.vector += info.grasp_offset_m;
            self.arm
                .move_to_pose(&pose, &MotionLimits::DEFAULT)
                .map_err(|e| e.to_string())?;
            info.thickness_mm.ok_or_else(|| "no thickness".to_string())
        }
    }

    #[test]
    fn simulated_grippers_pass_the_gripper_suite() {
        for device in Device::ALL {
            let s = setup(device, &["steel_can"]);
            let base_from_pick = s.base_from_pick;
            let mut cell = SimCell::new(s).unwrap();
            let mut fixture = Deliver {
                arm: &mut cell.arm,
                conveyor: &mut cell.conveyor,
                base_from_pick,
            };
            conformance::gripper(&mut cell.gripper, Some(&mut fixture))
                .unwrap_or_else(|v| panic!("{device:?}: {v}"));
            // Released at the pick pose, the can went with the belt.
            let landings = cell.landings();
            assert_eq!(landings.len(), 1, "{landings:?}");
            assert_eq!(landings[0].place, "belt");
        }
    }

    #[test]
    fn simulated_arms_pass_the_arm_suite() {
        for (device, reachable) in [
            (Device::Robotiq2F85, down(0.45, 0.0, 0.10)),
            (Device::RobotiqFt300, down(0.8, 0.0, 0.10)),
            (Device::OnRobotRg6, down(0.6, 0.3, 0.30)),
        ] {
            let mut cell = SimCell::new(setup(device, &[])).unwrap();
            let home = cell.arm.joint_state().unwrap().positions_rad;
            let mut other = home.clone();
            other[0] += 0.5;
            other[1] += 0.2;
            let mut outside = home.clone();
            outside[1] = 10.0;
            if device == Device::Robotiq2F85 {
                outside[1] = 3.0; // Gen3 joint 2 is limited to +-2.41 rad
            }
            let case = ArmCase {
                home_rad: home,
                other_rad: other,
                outside_rad: outside,
                reachable,
                unreachable: down(3.0, 0.0, 0.1),
            };
            conformance::arm(&mut cell.arm, &case).unwrap();
        }
    }

    #[test]
    fn the_simulated_conveyor_passes_the_object_source_suite() {
        let mut cell = SimCell::new(setup(
            Device::Robotiq2F85,
            &["small_box", "carton", "steel_can"],
        ))
        .unwrap();
        conformance::object_source(&mut cell.conveyor, 10).unwrap();
    }
}
