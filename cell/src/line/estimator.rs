//! The estimator process (`sortcell node estimator`): the online estimator on the sample stream.
//!
//! Each squeeze arrives on `gripper_samples` as begin (device, thickness, contact area), samples,
//! end. The estimator feeds the stream into a [`skills::squeeze::EstimatorSink`] (the same sink an
//! in-process squeeze uses, so both give the same numbers), publishes a running estimate every
//! [`RUNNING_EVERY`] samples and the final estimate at the end. When the cell decides early
//! (`--provisional`), it also publishes a provisional estimate with its standard errors on the
//! early decision's schedule ([`skills::decide::ProvisionalSchedule`], counted in the stream's
//! messages like the device node counts them): the orchestrator answers each with a verdict. A bad stream (NaN, repeated or
//! backwards time, too few samples, no contact) gives a final message with status `rejected`
//! and the reason, never a made-up estimate. While idle it blocks on the samples event; while a
//! squeeze streams it polls (a blocking wake-up costs ~100 us on this VM, a poll ~1 us).
//! Samples of a squeeze whose begin it did not see (it was restarted mid-squeeze) are ignored.

use std::time::Duration;

use skills::decide::{provisional, ProvisionalSchedule};
use skills::estimate::{MaterialEstimate, Provisional};
use skills::squeeze::{EstimatorSink, SampleSink, SqueezeStart};

use crate::fault::EstimatorFault;
use crate::ipc::payload::MODULI_STRAINS;
use crate::ipc::{
    EstimateKind, EstimateMsg, GripperSample, Heartbeat, IpcConfig, NodeKind, Receiver, SampleKind,
    Sender,
};

use super::parent_alive;

/// A running estimate is published every this many samples.
pub const RUNNING_EVERY: u64 = 64;
/// How long the estimator polls for the next sample of a squeeze before blocking again.
const STREAM_POLL: Duration = Duration::from_millis(2);

struct Squeeze {
    object_id: u64,
    attempt: u32,
    samples: u64,
    sink: EstimatorSink,
    schedule: ProvisionalSchedule,
}

/// The estimator message of an estimate (final, or provisional).
pub fn estimate_msg(
    object_id: u64,
    attempt: u32,
    kind: EstimateKind,
    e: &MaterialEstimate,
) -> EstimateMsg {
    let mut msg = EstimateMsg::absent(object_id, attempt, kind);
    msg.samples = u32::try_from(e.samples).unwrap_or(u32::MAX);
    msg.contact_width_mm = e.contact_width_mm;
    msg.l0_mm = e.l0_mm;
    msg.contact_area_mm2 = e.contact_area_mm2;
    msg.max_strain = e.max_strain;
    msg.max_force_n = e.max_force_n;
    msg.linear_modulus_pa = e.linear_modulus_pa.unwrap_or(f64::NAN);
    for (slot, (local, strain)) in msg
        .moduli_pa
        .iter_mut()
        .zip(e.moduli.iter().zip(MODULI_STRAINS))
    {
        debug_assert!((local.strain - strain).abs() < 1e-12);
        *slot = local.fit.map_or(f64::NAN, |f| f.modulus_pa);
    }
    if let Some(kv) = &e.kelvin_voigt {
        msg.kv_k_pa = kv.k_pa;
        msg.kv_eta_pa_s = kv.eta_pa_s.unwrap_or(f64::NAN);
        msg.kv_r2 = kv.r2;
    }
    if let Some(hc) = &e.hunt_crossley {
        msg.hc_k_pa = hc.k_pa;
        msg.hc_eta_pa_s = hc.eta_pa_s.unwrap_or(f64::NAN);
        msg.hc_n = hc.n;
        msg.hc_r2 = hc.r2;
    }
    msg.hysteresis_energy_j = e.hysteresis_energy_j.unwrap_or(f64::NAN);
    msg
}

/// The provisional message after `samples` stream messages whose last sample is at `time_s`:
/// the estimate with its standard errors, or every quantity absent when none could be formed.
pub fn provisional_msg(
    object_id: u64,
    attempt: u32,
    samples: u64,
    time_s: f64,
    provisional: Option<&Provisional>,
) -> EstimateMsg {
    let kind = EstimateKind::Provisional;
    let mut msg = match provisional {
        Some(p) => estimate_msg(object_id, attempt, kind, &p.estimate),
        None => EstimateMsg::absent(object_id, attempt, kind),
    };
    if let Some(errors) = provisional.and_then(|p| p.errors.as_ref()) {
        msg.hc_k_se_pa = errors.k_pa;
        msg.hc_eta_se_pa_s = errors.eta_pa_s.unwrap_or(f64::NAN);
        msg.hc_n_se = errors.n;
    }
    msg.samples = u32::try_from(samples).unwrap_or(u32::MAX);
    msg.time_s = time_s;
    msg
}

/// The final estimate of a squeeze's stream once its end (`aborted`: its abort) arrived, or why
/// there is none. Replay ends recorded squeezes here too, so both give the same estimate and
/// the same reasons.
pub fn finish_stream(mut sink: EstimatorSink, aborted: bool) -> Result<MaterialEstimate, String> {
    if aborted {
        // An EstimatorSink never refuses a message.
        let _ = sink.abort("by the driver");
    } else {
        sink.ended();
    }
    sink.finish()
}

/// How the squeeze of a `begin` message starts; `None` for an unknown device code.
fn start_of(begin: &GripperSample) -> Option<SqueezeStart> {
    Some(SqueezeStart {
        device: begin.device()?,
        width_mm: begin.width_mm,
        thickness_mm: begin.thickness_mm.is_finite().then_some(begin.thickness_mm),
        contact_area_mm2: begin.contact_area_mm2,
    })
}

/// Runs the estimator until the supervisor is gone; `provisional`: publish the early decision's
/// provisional estimates.
pub fn run(
    ipc: &IpcConfig,
    fault: &EstimatorFault,
    provisional_wanted: bool,
) -> anyhow::Result<()> {
    let node = crate::ipc::open_node(ipc, NodeKind::Estimator.name())?;
    let samples = Receiver::<GripperSample>::open(&node, ipc)?;
    let estimates = Sender::<EstimateMsg>::open(&node, ipc)?;
    let heartbeat = Sender::<Heartbeat>::open(&node, ipc)?;
    let mut beat = 0u64;
    heartbeat.send(Heartbeat::new(NodeKind::Estimator, beat, f64::NAN))?;
    tracing::info!(cell = %ipc.cell, "estimator ready");
    let mut current: Option<Squeeze> = None;
    loop {
        let next = if current.is_some() {
            match samples.poll_for(STREAM_POLL)? {
                Some(s) => Some(s),
                None => samples.recv_timeout(Duration::from_millis(500))?,
            }
        } else {
            samples.recv_timeout(Duration::from_millis(500))?
        };
        let Some(sample) = next else {
            if !parent_alive() {
                tracing::warn!("supervisor gone: estimator exits");
                return Ok(());
            }
            beat += 1;
            heartbeat.send(Heartbeat::new(NodeKind::Estimator, beat, f64::NAN))?;
            continue;
        };
        let (id, attempt) = (sample.object_id, sample.attempt);
        match sample.kind() {
            Some(SampleKind::Begin) => {
                let Some(start) = start_of(&sample) else {
                    estimates.send(EstimateMsg::rejected(id, attempt, 0, "unknown device code"))?;
                    current = None;
                    continue;
                };
                let mut sink = EstimatorSink::new();
                // An EstimatorSink never refuses a message; a bad start shows at the end.
                let _ = sink.begin(&start);
                current = Some(Squeeze {
                    object_id: id,
                    attempt,
                    samples: 0,
                    sink,
                    schedule: ProvisionalSchedule::default(),
                });
            }
            Some(SampleKind::Sample) => {
                let Some(squeeze) = current.as_mut() else {
                    continue;
                };
                if id != squeeze.object_id || attempt != squeeze.attempt {
                    continue;
                }
                squeeze.samples += 1;
                fault.on_sample(id, attempt, squeeze.samples);
                let _ = squeeze.sink.sample(sample.raw());
                let count = usize::try_from(squeeze.samples).unwrap_or(usize::MAX);
                if provisional_wanted && squeeze.schedule.due(count) {
                    let p = match squeeze.sink.failed() {
                        None => squeeze.sink.estimator().and_then(provisional),
                        Some(_) => None,
                    };
                    let msg =
                        provisional_msg(id, attempt, squeeze.samples, sample.time_s, p.as_ref());
                    estimates.send(msg)?;
                }
                if squeeze.samples % RUNNING_EVERY == 0 && squeeze.sink.failed().is_none() {
                    if let Some(estimator) = squeeze.sink.estimator() {
                        let running = estimator.running();
                        let mut msg = EstimateMsg::absent(id, attempt, EstimateKind::Running);
                        msg.samples = u32::try_from(squeeze.samples).unwrap_or(u32::MAX);
                        msg.max_strain = running.max_strain.unwrap_or(f64::NAN);
                        msg.max_force_n = running.max_force_n.unwrap_or(f64::NAN);
                        msg.linear_modulus_pa = running.linear_modulus_pa.unwrap_or(f64::NAN);
                        estimates.send(msg)?;
                    }
                }
            }
            Some(kind @ (SampleKind::End | SampleKind::Abort)) => {
                let Some(squeeze) = current.take() else {
                    continue;
                };
                if id != squeeze.object_id || attempt != squeeze.attempt {
                    continue;
                }
                let count = u32::try_from(squeeze.samples).unwrap_or(u32::MAX);
                let msg = match finish_stream(squeeze.sink, kind == SampleKind::Abort) {
                    Ok(estimate) => estimate_msg(id, attempt, EstimateKind::Final, &estimate),
                    Err(reason) => EstimateMsg::rejected(id, attempt, count, &reason),
                };
                estimates.send(msg)?;
            }
            None => tracing::warn!(kind = sample.kind, "unknown sample kind ignored"),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::line::cell::estimate_from_msg;
    use crate::orchestrator::Estimate;
    use robots::device::Device;
    use robots::sim::material::MaterialLibrary;
    use skills::estimate::{estimate, EstimateOptions};
    use skills::policy::{Feature, FeatureSource};

    /// `sortcell estimate --policy` reads a batch estimate; the line reads the estimator's
    /// message and then the journal's record. For the same squeeze every feature the policy can
    /// name has the same value on the three paths.
    #[test]
    fn the_line_and_the_cli_read_the_same_value_of_every_feature() {
        let library =
            MaterialLibrary::from_yaml_str(include_str!("../../../config/materials.yaml")).unwrap();
        for (name, device, speed) in [
            ("steel_can", Device::Robotiq2F85, 1.6),
            ("small_bottle", Device::Force, 30.0),
            ("rl5045", Device::RobotiqFt300, 30.0),
        ] {
            let material = library.get(name).unwrap();
            let (device, samples) =
                robots::sim::simulate_squeeze(material, device, speed, 9).unwrap();
            let mut opts = EstimateOptions::new(device);
            opts.thickness_mm = Some(material.thickness_mm);
            let cli = estimate(&samples, &opts).unwrap();
            let msg = estimate_msg(4, 1, EstimateKind::Final, &cli);
            let line = estimate_from_msg(&msg);
            let json = serde_json::to_string(&line.sanitized()).unwrap();
            let journal: Estimate = serde_json::from_str(&json).unwrap();
            let mut present = 0;
            for feature in Feature::ALL {
                let want = cli.feature(feature);
                assert_eq!(msg.feature(feature), want, "{name}: {feature} on the wire");
                assert_eq!(
                    line.feature(feature),
                    want,
                    "{name}: {feature} in the machine"
                );
                assert_eq!(
                    journal.feature(feature),
                    want,
                    "{name}: {feature} in the journal"
                );
                present += usize::from(want.is_some());
            }
            assert!(present >= 8, "{name}: only {present} features estimated");
        }
    }

    /// The orchestrator decides on the provisional estimate as published: for every estimate
    /// the schedule makes due in a fast squeeze of each waste item, the class certain over the
    /// wire (the message's features and standard errors) is the class certain in process; the
    /// boxes and cans become certain before their compression ends (the bottle, whose K and
    /// eta lie near its box's edges, does not).
    #[test]
    fn the_provisional_message_is_as_certain_as_the_estimate_it_carries() {
        use robots::device::{Gripper, SpeedChange, SqueezeCommand, SqueezeProfile, StopCondition};
        use robots::sim::gripper::SimGripper;
        use robots::sim::object::SimObject;
        use skills::classify::certain_class;
        use skills::estimate::OnlineEstimator;
        use skills::policy::Policy;
        use skills::squeeze::estimate_options;

        let library =
            MaterialLibrary::from_yaml_str(include_str!("../../../config/materials.yaml")).unwrap();
        let policy =
            Policy::from_yaml_str(include_str!("../../../policies/recycling_fast.yaml")).unwrap();
        let sigmas = policy.decision().unwrap().sigmas;
        let device = Device::Robotiq2F85;
        let mut decided = Vec::new();
        for name in [
            "small_box",
            "carton",
            "small_bottle",
            "steel_can",
            "aluminium_can",
        ] {
            let m = library.get(name).unwrap();
            let object = SimObject::nominal(m);
            let start = SqueezeStart {
                device,
                width_mm: m.thickness_mm + 5.0,
                thickness_mm: Some(m.thickness_mm),
                contact_area_mm2: object.contact_area_mm2(device.default_pad_area_mm2()),
            };
            let mut gripper = SimGripper::new(device, 3);
            gripper.place(object);
            gripper.move_to_width(start.width_mm).unwrap();
            let command = SqueezeCommand {
                speed_mm_s: 131.33,
                profile: SqueezeProfile::with_changes(&[SpeedChange {
                    at_strain: None,
                    at_force_n: Some(32.0),
                    not_before_strain: None,
                    speed_mm_s: 40.0,
                }])
                .unwrap(),
                stop: StopCondition::strain_or_force(0.8, 50.0),
                thickness_mm: Some(m.thickness_mm),
            };
            let mut estimator = OnlineEstimator::new(estimate_options(&start)).unwrap();
            let mut schedule = ProvisionalSchedule::default();
            let (mut count, mut certain_at) = (0u64, None);
            gripper
                .squeeze_controlled(&command, &mut |sample| {
                    estimator.push(sample).unwrap();
                    count += 1;
                    if schedule.due(count as usize) {
                        let p = provisional(&estimator);
                        let msg = provisional_msg(1, 1, count, sample.time_s, p.as_ref());
                        let wire = certain_class(&policy, &msg, msg.hc_errors().as_ref(), sigmas);
                        let here = p.as_ref().and_then(|p| {
                            certain_class(&policy, &p.estimate, p.errors.as_ref(), sigmas)
                        });
                        assert_eq!(wire, here, "{name} after {count} samples");
                        assert_eq!((msg.samples, msg.time_s), (count as u32, sample.time_s));
                        if here.is_some() && certain_at.is_none() {
                            certain_at = Some(count);
                        }
                    }
                    robots::device::SqueezeControl::Continue
                })
                .unwrap();
            if certain_at.is_some_and(|c| (c as usize) < estimator.running().samples) {
                decided.push(name);
            }
        }
        assert_eq!(
            decided,
            ["small_box", "carton", "steel_can", "aluminium_can"]
        );
    }
}
