//! Recordings made by the simulator alone, without the line's processes (`sortcell sim squeeze
//! --mcap`, `sortcell sim record`, tests and benchmarks).
//!
//! [`record_squeeze`] records one squeeze as one object: begin (device, thickness, contact
//! area, the commanded squeeze), samples, end, the estimate the line's estimator gives it
//! ([`super::replay::reestimate`]) and a decision (the class of `policy`, or none).
//! [`record_waste_run`] does so for the conveyor's waste-sorting stream, as the line's driver
//! squeezes it: each object's own grasp, thickness and face from the conveyor, the config's
//! squeeze, fresh measurement noise per object. Times are simulated; the run's clock advances by
//! each squeeze's duration.

use robots::device::gripper::{SqueezeCommand, StopCondition};
use robots::device::{contact_area_mm2, Device, RawSample};
use robots::sim::conveyor::Conveyor;
use robots::sim::material::MaterialLibrary;
use robots::sim::simulate_object_squeeze;
use skills::policy::Policy;

use super::reader::RecordedSqueeze;
use super::replay::reestimate;
use super::schema::{
    Decision, PolicyRecord, Record, RecordError, RecordedEstimate, RecordedSample, SqueezeBegin,
    SqueezeEnd,
};
use super::RecordSink;
use crate::config::SqueezeParams;
use crate::orchestrator::{Outcome, PhaseTimings};

/// The object a squeeze belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct SqueezedObject {
    pub object_id: u64,
    pub material: String,
    pub expected: Option<String>,
    pub thickness_mm: Option<f64>,
    pub contact_area_mm2: Option<f64>,
    /// The run's clock at the squeeze's start.
    pub clock_s: f64,
}

/// The policy decisions are made with, and its recorded text.
#[derive(Clone, Copy, Debug)]
pub struct DecidingPolicy<'a> {
    pub policy: &'a Policy,
    pub record: &'a PolicyRecord,
}

/// Records one squeeze of `object` as one object (see the module doc) and returns its outcome.
pub fn record_squeeze(
    sink: &mut dyn RecordSink,
    object: &SqueezedObject,
    device: Device,
    squeeze: &SqueezeParams,
    samples: &[RawSample],
    policy: Option<DecidingPolicy<'_>>,
) -> Result<Outcome, RecordError> {
    let (id, attempt) = (object.object_id, 0);
    let start = samples.first().copied().unwrap_or(RawSample {
        time_s: 0.0,
        width_mm: f64::NAN,
        effort: f64::NAN,
    });
    let begin = SqueezeBegin {
        object_id: id,
        attempt,
        device,
        clock_s: object.clock_s,
        start_time_s: start.time_s,
        start_width_mm: start.width_mm,
        thickness_mm: object.thickness_mm,
        contact_area_mm2: object.contact_area_mm2,
        speed_mm_s: Some(squeeze.speed_mm_s),
        target_strain: Some(squeeze.target_strain),
        force_limit_n: Some(squeeze.force_limit_n),
    };
    sink.record(Record::SqueezeBegin(&begin))?;
    let recorded: Vec<RecordedSample> = samples
        .iter()
        .map(|s| RecordedSample::from_raw(id, attempt, device, *s))
        .collect();
    for s in &recorded {
        sink.record(Record::Sample(s))?;
    }
    let end_s = samples.last().map_or(start.time_s, |s| s.time_s);
    let end = SqueezeEnd {
        object_id: id,
        attempt,
        time_s: end_s,
        aborted: false,
    };
    sink.record(Record::SqueezeEnd(&end))?;
    let squeeze_record = RecordedSqueeze {
        begin,
        samples: recorded,
        end: Some(end),
        estimate: None,
    };
    let estimate = reestimate(&squeeze_record)
        .unwrap_or_else(|| RecordedEstimate::rejected(id, attempt, 0, "no end"));
    sink.record(Record::Estimate(&estimate))?;
    let classification = match (policy, estimate.is_ok()) {
        (Some(p), true) => Some(p.policy.classify(&estimate)),
        _ => None,
    };
    if let Some(p) = policy {
        sink.record(Record::Policy(p.record))?;
    }
    let duration_s = (end_s - start.time_s).max(0.0);
    let decision = Decision {
        object_id: id,
        time_s: object.clock_s + duration_s,
        material: object.material.clone(),
        expected: object.expected.clone(),
        class: classification.as_ref().map(|c| c.class.clone()),
        bin: match (&classification, policy) {
            (Some(c), _) => Some(c.bin.clone()),
            (None, Some(p)) => Some(p.policy.reject_bin().to_string()),
            (None, None) => None,
        },
        reason: (!estimate.is_ok())
            .then(|| format!("squeeze: estimate rejected: {}", estimate.reason)),
        attempt: Some(attempt),
        policy_file: policy.map_or(String::new(), |p| p.record.file.clone()),
        policy_sha256: policy.map_or(String::new(), |p| p.record.sha256.clone()),
        squeeze_attempts: 1,
        place_attempts: u32::from(policy.is_some()),
        early: None,
        timings: PhaseTimings {
            squeeze_s: duration_s,
            cycle_s: duration_s,
            ..PhaseTimings::default()
        },
        arrived_sim_s: object.clock_s,
    };
    sink.record(Record::Decision(&decision))?;
    let usable = estimate.is_ok().then(|| estimate.to_estimate().sanitized());
    Ok(decision.to_outcome(usable))
}

/// A simulated waste-sorting run to record.
#[derive(Clone, Copy, Debug)]
pub struct WasteRun<'a> {
    pub library: &'a MaterialLibrary,
    pub device: Device,
    pub squeeze: SqueezeParams,
    pub count: u64,
    pub seed: u64,
    pub policy: Option<DecidingPolicy<'a>>,
}

/// The measurement-noise seed of object `id` in a run of `seed` (every object its own stream).
fn noise_seed(seed: u64, id: u64) -> u64 {
    seed.rotate_left(29) ^ (id + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// Records the conveyor's waste-sorting stream (see the module doc); returns the outcomes.
pub fn record_waste_run(
    sink: &mut dyn RecordSink,
    run: &WasteRun<'_>,
) -> Result<Vec<Outcome>, RecordError> {
    let conveyor = Conveyor::waste_sorting(run.library, run.count, run.seed)
        .map_err(|e| RecordError::Invalid(e.to_string()))?;
    let cmd = SqueezeCommand {
        speed_mm_s: run.squeeze.speed_mm_s,
        profile: run.squeeze.profile,
        stop: StopCondition::strain_or_force(run.squeeze.target_strain, run.squeeze.force_limit_n),
        thickness_mm: None,
    };
    let mut clock_s = 0.0;
    let mut outcomes = Vec::new();
    for arrival in conveyor {
        let cmd = SqueezeCommand {
            thickness_mm: Some(arrival.thickness_mm),
            ..cmd
        };
        let (device, samples, report) = simulate_object_squeeze(
            arrival.object.clone(),
            run.device,
            &cmd,
            Some(noise_seed(run.seed, arrival.id)),
        )
        .map_err(|e| RecordError::Invalid(format!("object {}: {e}", arrival.id)))?;
        let object = SqueezedObject {
            object_id: arrival.id,
            material: arrival.material.clone(),
            expected: arrival.truth_class.clone(),
            thickness_mm: Some(arrival.thickness_mm),
            contact_area_mm2: Some(contact_area_mm2(
                device.default_pad_area_mm2(),
                arrival.face_mm,
            )),
            clock_s,
        };
        outcomes.push(record_squeeze(
            sink,
            &object,
            device,
            &run.squeeze,
            &samples,
            run.policy,
        )?);
        clock_s += report.duration_s;
    }
    Ok(outcomes)
}
