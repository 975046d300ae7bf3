//! The estimator process (`sortcell node estimator`): the online estimator on the sample stream.
//!
//! Each squeeze arrives on `gripper_samples` as begin (device, thickness, contact area), samples,
//! end. The estimator pushes every sample into a [`skills::estimate::OnlineEstimator`], publishes
//! a running estimate every [`RUNNING_EVERY`] samples and the final estimate at the end. A bad
//! stream (NaN, repeated or backwards time, too few samples, no contact) gives a final message
//! with status `rejected` and the reason, never a made-up estimate. While idle it blocks on the
//! samples event; while a squeeze streams it polls (DESIGN.md 8: wake-ups cost ~100 µs here).
//! Samples of a squeeze whose begin it did not see (it was restarted mid-squeeze) are ignored.

use std::time::Duration;

use robots::device::Device;
use skills::estimate::{EstimateOptions, MaterialEstimate, OnlineEstimator};

use crate::ipc::payload::MODULI_STRAINS;
use crate::ipc::{
    EstimateMsg, GripperSample, Heartbeat, IpcConfig, NodeKind, Receiver, SampleKind, Sender,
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
    estimator: OnlineEstimator,
    /// The first error of the stream; the rest of it is drained and the squeeze rejected.
    error: Option<String>,
}

/// The estimator message of a finished estimate.
pub fn estimate_msg(
    object_id: u64,
    attempt: u32,
    is_final: bool,
    e: &MaterialEstimate,
) -> EstimateMsg {
    let mut msg = EstimateMsg::absent(object_id, attempt, is_final);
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

fn options(begin: &GripperSample) -> Option<EstimateOptions> {
    let device: Device = begin.device()?;
    let mut opts = EstimateOptions::new(device);
    opts.thickness_mm = begin.thickness_mm.is_finite().then_some(begin.thickness_mm);
    opts.contact_area_mm2 = begin
        .contact_area_mm2
        .is_finite()
        .then_some(begin.contact_area_mm2);
    Some(opts)
}

/// Runs the estimator until the supervisor is gone.
pub fn run(ipc: &IpcConfig) -> anyhow::Result<()> {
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
        match sample.kind() {
            Some(SampleKind::Begin) => {
                current = match options(&sample) {
                    Some(opts) => match OnlineEstimator::new(opts) {
                        Ok(estimator) => Some(Squeeze {
                            object_id: sample.object_id,
                            attempt: sample.attempt,
                            samples: 0,
                            estimator,
                            error: None,
                        }),
                        Err(e) => {
                            estimates.send(EstimateMsg::rejected(
                                sample.object_id,
                                sample.attempt,
                                0,
                                &e.to_string(),
                            ))?;
                            None
                        }
                    },
                    None => {
                        estimates.send(EstimateMsg::rejected(
                            sample.object_id,
                            sample.attempt,
                            0,
                            "unknown device code",
                        ))?;
                        None
                    }
                };
            }
            Some(SampleKind::Sample) => {
                let Some(squeeze) = current.as_mut() else {
                    continue;
                };
                if sample.object_id != squeeze.object_id || sample.attempt != squeeze.attempt {
                    continue;
                }
                squeeze.samples += 1;
                if squeeze.error.is_none() {
                    if let Err(e) = squeeze.estimator.push(sample.raw()) {
                        squeeze.error = Some(e.to_string());
                    } else if squeeze.samples % RUNNING_EVERY == 0 {
                        let running = squeeze.estimator.running();
                        let mut msg =
                            EstimateMsg::absent(squeeze.object_id, squeeze.attempt, false);
                        msg.samples = u32::try_from(squeeze.samples).unwrap_or(u32::MAX);
                        msg.max_strain = running.max_strain.unwrap_or(f64::NAN);
                        msg.max_force_n = running.max_force_n.unwrap_or(f64::NAN);
                        msg.linear_modulus_pa = running.linear_modulus_pa.unwrap_or(f64::NAN);
                        estimates.send(msg)?;
                    }
                }
            }
            Some(SampleKind::End) | Some(SampleKind::Abort) => {
                let Some(squeeze) = current.take() else {
                    continue;
                };
                if sample.object_id != squeeze.object_id || sample.attempt != squeeze.attempt {
                    continue;
                }
                let (id, attempt) = (squeeze.object_id, squeeze.attempt);
                let count = u32::try_from(squeeze.samples).unwrap_or(u32::MAX);
                let msg = if sample.kind() == Some(SampleKind::Abort) {
                    EstimateMsg::rejected(id, attempt, count, "squeeze aborted by the driver")
                } else if let Some(error) = squeeze.error {
                    EstimateMsg::rejected(id, attempt, count, &error)
                } else {
                    match squeeze.estimator.finish() {
                        Ok(estimate) => estimate_msg(id, attempt, true, &estimate),
                        Err(e) => EstimateMsg::rejected(id, attempt, count, &e.to_string()),
                    }
                };
                estimates.send(msg)?;
            }
            None => tracing::warn!(kind = sample.kind, "unknown sample kind ignored"),
        }
    }
}
