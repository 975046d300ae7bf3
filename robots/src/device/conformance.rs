//! The behaviour every implementation of the device traits must show, written once.
//!
//! Each suite drives one device through the trait only and returns the first violated rule as a
//! [`Violation`] (which check, what was seen). The simulated devices run them in `robots`'s
//! tests; the real-protocol drivers run the same suites against their wire twins. A suite
//! leaves the device in a usable state (gripper open, arm at the given home joints) when it
//! passes.
//!
//! - [`gripper`]: position moves, refusals, a squeeze on air, and (with a [`GripperFixture`])
//!   a squeeze on an object and the object-detected flag.
//! - [`arm`]: joint and pose moves, refusals of joints outside the limits, NaN and unreachable
//!   poses (nothing moves), stop at rest.
//! - [`object_source`]: ids increase, measurements are plausible, presence follows delivery.
//! - [`force_sensor`]: readings finite, in range and in time order; tare zeroes the load.

use nalgebra::Isometry3;

use super::arm::{MotionLimits, RobotArm};
use super::conveyor::ObjectSource;
use super::error::DeviceError;
use super::force_sensor::ForceSensor;
use super::gripper::{Gripper, SqueezeCommand, StopCondition};
use super::RawSample;

/// A rule a device broke.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{device}: {check}: {detail}")]
pub struct Violation {
    pub device: String,
    pub check: &'static str,
    pub detail: String,
}

type Checked = Result<(), Violation>;

fn violation(device: &str, check: &'static str, detail: impl Into<String>) -> Violation {
    Violation {
        device: device.to_string(),
        check,
        detail: detail.into(),
    }
}

fn ensure(ok: bool, device: &str, check: &'static str, detail: impl FnOnce() -> String) -> Checked {
    if ok {
        Ok(())
    } else {
        Err(violation(device, check, detail()))
    }
}

fn must<T>(r: Result<T, DeviceError>, device: &str, check: &'static str) -> Result<T, Violation> {
    r.map_err(|e| violation(device, check, format!("unexpected error: {e}")))
}

fn refused<T: std::fmt::Debug>(
    r: Result<T, DeviceError>,
    device: &str,
    check: &'static str,
) -> Checked {
    match r {
        Err(DeviceError::InvalidCommand { .. }) => Ok(()),
        other => Err(violation(
            device,
            check,
            format!("expected InvalidCommand, got {other:?}"),
        )),
    }
}

/// Puts an object between the gripper's jaws for [`gripper`] (and takes it out again): the
/// simulator places one, a wire twin delivers one to the pick pose.
pub trait GripperFixture {
    /// Puts an object of `thickness_mm` between the jaws (which are open).
    fn load(&mut self, gripper: &mut dyn Gripper) -> Result<f64, String>;
}

/// Width tolerance of position reads after a move: a 2F-85 position count is 0.33 mm.
pub const WIDTH_TOLERANCE_MM: f64 = 0.5;

/// The squeeze command the suite uses: a speed every device accepts.
fn probe_squeeze(
    gripper: &dyn Gripper,
    stop: StopCondition,
    thickness_mm: Option<f64>,
) -> SqueezeCommand {
    // The press runs at the study's 30 mm/s; the grippers accept it too (the 2F-85's calibrated
    // range is 1.6-131 mm/s; the RG6 ignores the speed).
    let _ = gripper;
    SqueezeCommand {
        speed_mm_s: 30.0,
        stop,
        thickness_mm,
        profile: Default::default(),
    }
}

fn check_stream(device: &str, samples: &[RawSample], start_mm: f64) -> Checked {
    ensure(
        !samples.is_empty(),
        device,
        "squeeze streams samples",
        || "no sample".into(),
    )?;
    for w in samples.windows(2) {
        ensure(
            w[1].time_s > w[0].time_s,
            device,
            "sample times increase",
            || format!("{} then {}", w[0].time_s, w[1].time_s),
        )?;
    }
    for s in samples {
        ensure(
            s.time_s.is_finite() && s.width_mm.is_finite() && s.effort.is_finite(),
            device,
            "samples are finite",
            || format!("{s:?}"),
        )?;
        ensure(
            s.width_mm <= start_mm + WIDTH_TOLERANCE_MM,
            device,
            "a squeeze never opens past its start",
            || format!("{} mm from {start_mm} mm", s.width_mm),
        )?;
    }
    Ok(())
}

/// The gripper suite. Without a fixture only the checks that need no object run.
pub fn gripper(g: &mut dyn Gripper, fixture: Option<&mut dyn GripperFixture>) -> Checked {
    let name = g.name().to_string();
    let d = name.as_str();
    let max_mm = g.max_width_mm();
    ensure(max_mm.is_finite() && max_mm > 0.0, d, "max width", || {
        format!("{max_mm}")
    })?;

    must(g.open(), d, "open")?;
    let w = must(g.width_mm(), d, "width after open")?;
    ensure(
        (w - max_mm).abs() <= WIDTH_TOLERANCE_MM,
        d,
        "open reaches the max width",
        || format!("{w} mm, max {max_mm} mm"),
    )?;
    ensure(
        !must(g.object_detected(), d, "object flag")?,
        d,
        "no object when open and empty",
        || "flag set".into(),
    )?;

    let target = 0.5 * max_mm;
    let moved = must(g.move_to_width(target), d, "move to half width")?;
    ensure(
        moved.duration_s > 0.0 && moved.duration_s.is_finite(),
        d,
        "a move takes time",
        || format!("{} s", moved.duration_s),
    )?;
    let w = must(g.width_mm(), d, "width after move")?;
    ensure(
        (w - target).abs() <= WIDTH_TOLERANCE_MM,
        d,
        "move reaches its width",
        || format!("{w} mm, asked {target} mm"),
    )?;

    for bad in [-1.0, max_mm + 10.0, f64::NAN, f64::INFINITY] {
        refused(
            g.move_to_width(bad),
            d,
            "widths outside the range are refused",
        )?;
        let w = must(g.width_mm(), d, "width after a refused move")?;
        ensure(
            (w - target).abs() <= WIDTH_TOLERANCE_MM,
            d,
            "a refused move moves nothing",
            || format!("{w} mm after asking {bad} mm"),
        )?;
    }

    let none = StopCondition {
        target_strain: None,
        force_limit_n: None,
        target_width_mm: None,
    };
    refused(
        g.squeeze(&probe_squeeze(g, none, None), &mut |_| {}),
        d,
        "a squeeze without a stop condition is refused",
    )?;
    let mut nan_speed = probe_squeeze(g, StopCondition::strain_or_force(0.5, 20.0), None);
    nan_speed.speed_mm_s = f64::NAN;
    refused(
        g.squeeze(&nan_speed, &mut |_| {}),
        d,
        "a NaN speed is refused",
    )?;

    // A squeeze on air: closes to its target width, streams, ends back at the start.
    let start_mm = must(g.width_mm(), d, "width before squeeze")?;
    let stop_at = StopCondition {
        target_strain: None,
        force_limit_n: Some(20.0),
        target_width_mm: Some(0.25 * max_mm),
    };
    let mut samples = Vec::new();
    let report = must(
        g.squeeze(&probe_squeeze(g, stop_at, None), &mut |s| samples.push(s)),
        d,
        "squeeze on air",
    )?;
    ensure(
        report.samples == samples.len(),
        d,
        "the report counts the samples",
        || format!("{} reported, {} streamed", report.samples, samples.len()),
    )?;
    if !samples.is_empty() {
        check_stream(d, &samples, start_mm)?;
    }
    ensure(report.duration_s > 0.0, d, "a squeeze takes time", || {
        format!("{} s", report.duration_s)
    })?;
    let end_mm = must(g.width_mm(), d, "width after squeeze")?;
    ensure(
        (end_mm - start_mm).abs() <= 1.0 + WIDTH_TOLERANCE_MM,
        d,
        "a squeeze ends at its start width",
        || format!("{end_mm} mm, started at {start_mm} mm"),
    )?;

    if let Some(fixture) = fixture {
        must(g.open(), d, "open before loading")?;
        let thickness_mm = fixture
            .load(g)
            .map_err(|e| violation(d, "fixture loads an object", e))?;
        must(
            g.move_to_width(thickness_mm + 5.0),
            d,
            "close to just above the object",
        )?;
        let cmd = probe_squeeze(
            g,
            StopCondition::strain_or_force(0.6, 40.0),
            Some(thickness_mm),
        );
        let start_mm = must(g.width_mm(), d, "width before squeezing the object")?;
        let mut samples = Vec::new();
        let report = must(
            g.squeeze(&cmd, &mut |s| samples.push(s)),
            d,
            "squeeze an object",
        )?;
        check_stream(d, &samples, start_mm)?;
        ensure(
            report.peak_force_n > 1.0,
            d,
            "squeezing an object measures force",
            || format!("peak {} N", report.peak_force_n),
        )?;
        ensure(
            report.min_width_mm < thickness_mm,
            d,
            "the squeeze compresses the object",
            || format!("min {} mm, object {thickness_mm} mm", report.min_width_mm),
        )?;
        must(
            g.move_to_width(thickness_mm * 0.9),
            d,
            "close onto the object",
        )?;
        ensure(
            must(g.object_detected(), d, "object flag")?,
            d,
            "object detected when closed on it",
            || "flag not set".into(),
        )?;
        must(g.open(), d, "open after the object")?;
        ensure(
            !must(g.object_detected(), d, "object flag")?,
            d,
            "no object detected once open",
            || "flag still set".into(),
        )?;
    }
    must(g.open(), d, "open at the end")?;
    Ok(())
}

/// What the arm suite needs to know of the arm under test.
#[derive(Clone, Debug)]
pub struct ArmCase {
    /// Joints inside the limits the arm can be moved to (its home).
    pub home_rad: Vec<f64>,
    /// A second joint target inside the limits.
    pub other_rad: Vec<f64>,
    /// Joints outside the limits (or of the wrong count): must be refused.
    pub outside_rad: Vec<f64>,
    /// A TCP pose the arm reaches from home.
    pub reachable: Isometry3<f64>,
    /// A TCP pose no joints reach.
    pub unreachable: Isometry3<f64>,
}

/// Joint tolerance after a move, rad.
pub const JOINT_TOLERANCE_RAD: f64 = 1e-3;
/// TCP position tolerance after a pose move, m.
pub const POSE_TOLERANCE_M: f64 = 1e-3;

fn same_joints(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= JOINT_TOLERANCE_RAD)
}

/// The arm suite.
pub fn arm(a: &mut dyn RobotArm, case: &ArmCase) -> Checked {
    let name = a.name().to_string();
    let d = name.as_str();
    let limits = MotionLimits::DEFAULT;
    let dof = a.dof();
    let state = must(a.joint_state(), d, "joint state")?;
    ensure(
        state.positions_rad.len() == dof && state.velocities_rad_s.len() == dof,
        d,
        "joint state has one value per joint",
        || {
            format!(
                "{} positions, {} velocities, dof {dof}",
                state.positions_rad.len(),
                state.velocities_rad_s.len()
            )
        },
    )?;

    let report = must(a.move_joints(&case.home_rad, &limits), d, "move home")?;
    ensure(
        report.duration_s >= 0.0 && report.duration_s.is_finite(),
        d,
        "move duration",
        || format!("{} s", report.duration_s),
    )?;
    let report = must(
        a.move_joints(&case.other_rad, &limits),
        d,
        "move to the other joints",
    )?;
    ensure(report.duration_s > 0.0, d, "a real move takes time", || {
        format!("{} s", report.duration_s)
    })?;
    let state = must(a.joint_state(), d, "joint state after move")?;
    ensure(
        same_joints(&state.positions_rad, &case.other_rad),
        d,
        "joint move reaches its target",
        || format!("{:?} vs {:?}", state.positions_rad, case.other_rad),
    )?;
    ensure(
        state.velocities_rad_s.iter().all(|v| v.abs() < 1e-3),
        d,
        "at rest after a move",
        || format!("{:?}", state.velocities_rad_s),
    )?;

    // Slower limits take longer for the same move.
    must(a.move_joints(&case.home_rad, &limits), d, "move home")?;
    let fast = must(a.move_joints(&case.other_rad, &limits), d, "fast move")?;
    must(a.move_joints(&case.home_rad, &limits), d, "move home")?;
    let slow_limits = MotionLimits {
        joint_speed_rad_s: 0.2,
        joint_accel_rad_s2: 0.5,
    };
    let slow = must(a.move_joints(&case.other_rad, &slow_limits), d, "slow move")?;
    ensure(
        slow.duration_s > fast.duration_s,
        d,
        "lower limits make a slower move",
        || format!("{} s vs {} s", slow.duration_s, fast.duration_s),
    )?;
    must(a.move_joints(&case.home_rad, &limits), d, "move home")?;

    let before = must(a.joint_state(), d, "joint state")?.positions_rad;
    refused(
        a.move_joints(&case.outside_rad, &limits),
        d,
        "joints outside the limits are refused",
    )?;
    let mut nan = case.home_rad.clone();
    nan[0] = f64::NAN;
    refused(a.move_joints(&nan, &limits), d, "NaN joints are refused")?;
    let bad_limits = MotionLimits {
        joint_speed_rad_s: -1.0,
        ..limits
    };
    refused(
        a.move_joints(&case.other_rad, &bad_limits),
        d,
        "bad limits are refused",
    )?;
    match a.move_to_pose(&case.unreachable, &limits) {
        Err(DeviceError::Unreachable { .. }) => {}
        other => {
            return Err(violation(
                d,
                "an unreachable pose is refused",
                format!("got {other:?}"),
            ))
        }
    }
    let after = must(a.joint_state(), d, "joint state")?.positions_rad;
    ensure(
        same_joints(&before, &after),
        d,
        "refused moves move nothing",
        || format!("{before:?} -> {after:?}"),
    )?;

    must(
        a.move_to_pose(&case.reachable, &limits),
        d,
        "move to a reachable pose",
    )?;
    let pose = must(a.tcp_pose(), d, "tcp pose")?;
    let error_m = (pose.translation.vector - case.reachable.translation.vector).norm();
    let error_rad = pose.rotation.angle_to(&case.reachable.rotation);
    ensure(
        error_m <= POSE_TOLERANCE_M && error_rad <= 1e-2,
        d,
        "a pose move reaches its pose",
        || format!("{error_m:.2e} m, {error_rad:.2e} rad off"),
    )?;
    must(a.stop(), d, "stop at rest")?;
    must(a.move_joints(&case.home_rad, &limits), d, "move home")?;

    // A move that blends out of the one under way ends at its own target, at rest; one that
    // cannot be made is refused and the move under way still ends at its target.
    let home_pose = must(a.tcp_pose(), d, "tcp pose at home")?;
    let off_m = |a: &mut dyn RobotArm, to: &Isometry3<f64>| -> Result<f64, Violation> {
        let pose = must(a.tcp_pose(), d, "tcp pose")?;
        Ok((pose.translation.vector - to.translation.vector).norm())
    };
    must(
        a.start_move_to_pose(&case.reachable, &limits),
        d,
        "start a pose move",
    )?;
    let blended = must(
        a.blend_move_to_pose(&home_pose, 0.05, &limits),
        d,
        "blend into a move back",
    )?;
    let error_m = off_m(a, &home_pose)?;
    ensure(
        error_m <= POSE_TOLERANCE_M && blended.duration_s > 0.0,
        d,
        "a blended move reaches its pose",
        || format!("{error_m:.2e} m off after {} s", blended.duration_s),
    )?;
    must(
        a.start_move_to_pose(&case.reachable, &limits),
        d,
        "start a pose move",
    )?;
    match a.blend_move_to_pose(&case.unreachable, 0.05, &limits) {
        Err(DeviceError::Unreachable { .. }) => {}
        other => {
            return Err(violation(
                d,
                "an unreachable blend target is refused",
                format!("got {other:?}"),
            ))
        }
    }
    let error_m = off_m(a, &case.reachable)?;
    ensure(
        error_m <= POSE_TOLERANCE_M,
        d,
        "a refused blend leaves the move under way to its target",
        || format!("{error_m:.2e} m off"),
    )?;
    let state = must(a.joint_state(), d, "joint state")?;
    ensure(
        state.velocities_rad_s.iter().all(|v| v.abs() < 1e-3),
        d,
        "at rest after a blended move",
        || format!("{:?}", state.velocities_rad_s),
    )?;
    must(
        a.move_joints(&case.home_rad, &limits),
        d,
        "move home at the end",
    )?;
    Ok(())
}

/// The object-source suite: takes up to `count` objects (the source must have at least one).
pub fn object_source(s: &mut dyn ObjectSource, count: usize) -> Checked {
    let name = s.name().to_string();
    let d = name.as_str();
    let mut last: Option<u64> = None;
    for _ in 0..count {
        let Some(info) = must(s.next_object(), d, "next object")? else {
            ensure(last.is_some(), d, "the source delivers an object", || {
                "none".into()
            })?;
            ensure(
                !must(s.object_present(), d, "presence")?,
                d,
                "nothing present after the last",
                || "presence set".into(),
            )?;
            return Ok(());
        };
        ensure(last.is_none_or(|l| info.id > l), d, "ids increase", || {
            format!("{last:?} then {}", info.id)
        })?;
        last = Some(info.id);
        ensure(
            must(s.object_present(), d, "presence")?,
            d,
            "an object is present once delivered",
            || format!("object {} not present", info.id),
        )?;
        if let Some(t) = info.thickness_mm {
            ensure(t.is_finite() && t > 0.0, d, "thickness is positive", || {
                format!("{t}")
            })?;
        }
        if let Some((w, h)) = info.face_mm {
            ensure(
                w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite(),
                d,
                "face is positive",
                || format!("{w} x {h}"),
            )?;
        }
        ensure(
            info.grasp_offset_m.iter().all(|v| v.is_finite()) && info.grasp_offset_m.z == 0.0,
            d,
            "the grasp offset lies on the belt",
            || format!("{:?}", info.grasp_offset_m),
        )?;
    }
    ensure(last.is_some(), d, "the source delivers an object", || {
        "none".into()
    })
}

/// The force-sensor suite: `readings` readings before and after a tare.
pub fn force_sensor(s: &mut dyn ForceSensor, readings: usize) -> Checked {
    let name = s.name().to_string();
    let d = name.as_str();
    let rate = s.rate_hz();
    let range = s.range_n();
    ensure(rate > 0.0 && rate.is_finite(), d, "rate", || {
        format!("{rate}")
    })?;
    ensure(range > 0.0 && range.is_finite(), d, "range", || {
        format!("{range}")
    })?;
    let read = |s: &mut dyn ForceSensor| -> Result<Vec<f64>, Violation> {
        let mut last_t = f64::NEG_INFINITY;
        let mut fz = Vec::with_capacity(readings);
        for _ in 0..readings {
            let w = must(s.read(), d, "read")?;
            ensure(w.time_s > last_t, d, "reading times increase", || {
                format!("{last_t} then {}", w.time_s)
            })?;
            last_t = w.time_s;
            let finite = w
                .force_n
                .iter()
                .chain(w.torque_nm.iter())
                .all(|v| v.is_finite());
            ensure(finite, d, "readings are finite", || format!("{w:?}"))?;
            ensure(
                w.force_n.iter().all(|f| f.abs() <= range),
                d,
                "readings are in range",
                || format!("{w:?}"),
            )?;
            fz.push(w.force_n.z);
        }
        Ok(fz)
    };
    read(s)?;
    must(s.zero(), d, "zero")?;
    let fz = read(s)?;
    let mean = fz.iter().sum::<f64>() / fz.len().max(1) as f64;
    ensure(
        mean.abs() < 0.01 * range,
        d,
        "a tare zeroes the load",
        || format!("mean Fz {mean} N after zero"),
    )
}
