//! [`LineRecorder`]: what a run of the line records, taken where it flows.
//!
//! The orchestrator's process (`sortcell run`) is the one place every record passes through:
//! it subscribes to the device node's `gripper_samples` stream (each squeeze as the device
//! node's squeeze skill streamed it to the estimator: begin, every reading with its raw
//! effort, end or abort; the topic is lossless, so the device node waits rather than drop a
//! sample for a slow subscriber), receives the estimator's final estimates, runs the machine
//! (state transitions, the faults it meets) and writes the journal (the decisions, with the
//! ground truth of [`crate::line::cell::ObjectTruth`]). It feeds the MCAP [`Recorder`] and the
//! [`LiveServer`] with the records of the mapping in [`super`].
//!
//! Recording never stops the line: if the file cannot be written (disk full, ...), the error is
//! logged, the file is left as a killed run would leave it (every object decided before the
//! error readable) and the run goes on; [`LineRecorder::finish`] reports it. The same for the
//! live view.

use std::path::{Path, PathBuf};

use super::schema::{
    Decision, FaultRecord, LogLine, PolicyRecord, Record, RecordError, RecordedEstimate,
    RecordedProvisional, RecordedSample, SqueezeBegin, SqueezeEnd, StateTransition,
};
use super::{LiveServer, RecordSink, Recorder, RecordingStats};
use crate::config::SqueezeParams;
use crate::fault::FaultPlan;
use crate::ipc::payload::device_from_code;
use crate::ipc::{EstimateMsg, GripperSample, SampleKind};
use crate::orchestrator::{Event, Outcome};

/// The recording sinks of one run and what they need from the line (see the module doc).
pub struct LineRecorder {
    file: Option<Recorder>,
    path: Option<PathBuf>,
    live: Option<LiveServer>,
    squeeze: SqueezeParams,
    faults: FaultPlan,
    /// The policy text last recorded and its SHA-256.
    policy: Option<(String, String)>,
    /// Why the file stopped being written.
    file_error: Option<String>,
}

impl std::fmt::Debug for LineRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LineRecorder")
            .field("path", &self.path)
            .field("live", &self.live)
            .finish_non_exhaustive()
    }
}

/// How a run's recording ended.
#[derive(Debug)]
pub struct RecordingEnd {
    /// The file, if one was written.
    pub path: Option<PathBuf>,
    /// Its statistics once finished; `Err`: why it was cut short (still readable up to its last
    /// decided object).
    pub stats: Option<Result<RecordingStats, String>>,
}

impl LineRecorder {
    /// Records into `file` and/or serves `live`; `squeeze` is the squeeze the line commands,
    /// `faults` the faults the run injects (recorded when their object arrives).
    pub fn new(
        file: Option<Recorder>,
        live: Option<LiveServer>,
        squeeze: SqueezeParams,
        faults: FaultPlan,
    ) -> Self {
        LineRecorder {
            path: file.as_ref().map(|r| r.path().to_path_buf()),
            file,
            live,
            squeeze,
            faults,
            policy: None,
            file_error: None,
        }
    }

    /// The file being written.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    fn write(&mut self, record: Record<'_>) {
        if let Some(file) = self.file.as_mut() {
            if let Err(e) = file.record(record) {
                let text = format!(
                    "recording {}: {e}; the line goes on without it",
                    file.path().display()
                );
                tracing::error!("{text}");
                self.file_error = Some(text);
                if let Some(file) = self.file.take() {
                    file.abandon();
                }
            }
        }
        if let Some(live) = self.live.as_mut() {
            if let Err(e) = live.record(record) {
                tracing::error!("live view: {e}; the line goes on without it");
                self.live = None;
            }
        }
    }

    /// One message of the `gripper_samples` stream; `clock_s`: the run's clock now.
    pub fn sample(&mut self, msg: &GripperSample, clock_s: f64) {
        let (object_id, attempt) = (msg.object_id, msg.attempt);
        // The estimator refuses a squeeze of an unknown device; so does the recording.
        let Some(device) = device_from_code(msg.device) else {
            return;
        };
        match msg.kind() {
            Some(SampleKind::Begin) => {
                let finite = |v: f64| Some(v).filter(|v| v.is_finite());
                let begin = SqueezeBegin {
                    object_id,
                    attempt,
                    device,
                    clock_s,
                    start_time_s: msg.time_s,
                    start_width_mm: msg.width_mm,
                    thickness_mm: finite(msg.thickness_mm),
                    contact_area_mm2: finite(msg.contact_area_mm2),
                    speed_mm_s: Some(self.squeeze.speed_mm_s),
                    target_strain: Some(self.squeeze.target_strain),
                    force_limit_n: Some(self.squeeze.force_limit_n),
                };
                self.write(Record::SqueezeBegin(&begin));
            }
            Some(SampleKind::Sample) => {
                let s = RecordedSample::from_raw(object_id, attempt, device, msg.raw());
                self.write(Record::Sample(&s));
            }
            Some(kind @ (SampleKind::End | SampleKind::Abort)) => {
                let end = SqueezeEnd {
                    object_id,
                    attempt,
                    time_s: msg.time_s,
                    aborted: kind == SampleKind::Abort,
                };
                self.write(Record::SqueezeEnd(&end));
            }
            None => {}
        }
    }

    /// An estimator message (only final ones are recorded).
    pub fn estimate(&mut self, msg: &EstimateMsg) {
        if msg.is_final() {
            self.write(Record::Estimate(&RecordedEstimate::from_msg(msg)));
        }
    }

    /// A provisional estimate and the early decision's verdict on it.
    pub fn provisional(&mut self, msg: &EstimateMsg, certain_class: Option<&str>) {
        self.write(Record::Provisional(&RecordedProvisional::from_msg(
            msg,
            certain_class,
        )));
    }

    /// An object's journal record, decided with the policy of `policy_file` parsed from
    /// `policy_text`, at `time_s` on the run's clock. Ends the object in the file.
    pub fn decision(
        &mut self,
        outcome: &Outcome,
        time_s: f64,
        policy_file: &str,
        policy_text: &str,
    ) {
        let recorded = self
            .policy
            .as_ref()
            .is_some_and(|(text, _)| text == policy_text);
        if !recorded {
            let record = PolicyRecord::new(policy_file, policy_text, time_s);
            self.write(Record::Policy(&record));
            self.policy = Some((record.text, record.sha256));
        }
        let sha = self.policy.as_ref().map_or("", |(_, sha)| sha.as_str());
        let decision = Decision::from_outcome(outcome, time_s, policy_file, sha);
        self.write(Record::Decision(&decision));
    }

    /// A state change of the machine.
    pub fn transition(&mut self, time_s: f64, object_id: Option<u64>, from: &str, to: &str) {
        let t = StateTransition {
            time_s,
            object_id,
            from: from.to_string(),
            to: to.to_string(),
        };
        self.write(Record::State(&t));
    }

    fn fault(&mut self, time_s: f64, object_id: Option<u64>, kind: &str, detail: String) {
        let f = FaultRecord {
            time_s,
            object_id,
            kind: kind.to_string(),
            detail,
        };
        self.write(Record::Fault(&f));
    }

    /// An event for the machine: an arrival records the faults the run injects into that
    /// object; a failure, timeout or rejected estimate is recorded as the fault it is.
    pub fn event(&mut self, event: &Event, time_s: f64, object_id: Option<u64>) {
        match event {
            Event::ObjectArrived(arrival) => {
                let id = arrival.object_id;
                let injected: Vec<(String, String)> = self
                    .faults
                    .of(id)
                    .iter()
                    .map(|f| {
                        let mut value = serde_json::to_value(f).unwrap_or_default();
                        let kind = value
                            .as_object_mut()
                            .and_then(|m| m.remove("kind"))
                            .and_then(|k| k.as_str().map(str::to_string))
                            .unwrap_or_default();
                        (format!("injected {kind}"), value.to_string())
                    })
                    .collect();
                for (kind, detail) in injected {
                    self.fault(time_s, Some(id), &kind, detail);
                }
            }
            Event::ActionFailed(phase, why) => {
                self.fault(time_s, object_id, &format!("{phase}_failed"), why.clone());
            }
            Event::Timeout(phase) => {
                self.fault(
                    time_s,
                    object_id,
                    &format!("{phase}_timeout"),
                    String::new(),
                );
            }
            Event::EstimateRejected(why) => {
                self.fault(time_s, object_id, "estimate_rejected", why.clone());
            }
            _ => {}
        }
    }

    /// A node the supervisor restarted.
    pub fn node_restarted(&mut self, time_s: f64, node: &str) {
        self.fault(time_s, None, "node_restarted", node.to_string());
    }

    /// Log lines of this process.
    pub fn logs(&mut self, lines: &[LogLine]) {
        for line in lines {
            self.write(Record::Log(line));
        }
    }

    /// Finishes the file (summary and footer) and stops the live view.
    pub fn finish(self) -> RecordingEnd {
        let LineRecorder {
            file,
            path,
            live,
            file_error,
            ..
        } = self;
        if let Some(live) = live {
            live.stop();
        }
        let stats = match (file, file_error) {
            (_, Some(e)) => Some(Err(e)),
            (Some(file), None) => Some(file.finish().map_err(|e: RecordError| e.to_string())),
            (None, None) => None,
        };
        RecordingEnd { path, stats }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use robots::device::{contact_area_mm2, Device, RawSample};

    use super::*;
    use crate::fault::Fault;
    use crate::line::estimator::estimate_msg;
    use crate::orchestrator::{Arrival, Phase, PhaseTimings};
    use crate::record::replay::replay_object;
    use crate::record::tests::{library, scratch, GEN3_SQUEEZE};
    use crate::record::{ReadMode, RecorderOptions, RecordingReader};

    /// The line's payloads of one object, in the order the orchestrator's process sees them,
    /// read back as the object they describe: the stream exactly, the estimator's message as
    /// its record, the decision with the policy text's hash, the faults met and injected; and
    /// the replay re-estimates the recorded estimate.
    #[test]
    fn the_line_payloads_of_an_object_read_back_as_that_object() {
        let path = scratch("line-recorder");
        let mut opts = RecorderOptions::new("sortcell", "t", "gen3");
        opts.sync_each_object = false;
        let mut faults = FaultPlan::new();
        faults.add(7, Fault::NanSamples);
        let mut r = LineRecorder::new(
            Some(Recorder::create(&path, &opts).unwrap()),
            None,
            GEN3_SQUEEZE,
            faults,
        );
        let lib = library();
        let can = lib.get("steel_can").unwrap();
        let (device, samples) =
            robots::sim::simulate_squeeze(can, Device::Robotiq2F85, 1.6, 3).unwrap();
        let area = contact_area_mm2(device.default_pad_area_mm2(), Some((73.0, 105.0)));
        let arrival = Arrival {
            object_id: 7,
            material: "steel_can".into(),
            expected: Some("metal".into()),
            thickness_mm: can.thickness_mm,
            face_mm: [73.0, 105.0],
        };
        r.event(&Event::ObjectArrived(arrival), 10.0, None);
        r.transition(10.0, Some(7), "WaitingForObject", "Approaching");
        r.event(&Event::Timeout(Phase::Squeeze), 11.0, Some(7));
        let start = RawSample {
            time_s: 0.0,
            width_mm: samples[0].width_mm,
            effort: f64::NAN,
        };
        let begin = GripperSample::begin(7, 2, device, start, Some(can.thickness_mm), area);
        r.sample(&begin, 12.0);
        for s in &samples {
            r.sample(&GripperSample::sample(7, 2, device, *s), 12.0);
        }
        let end_s = samples.last().unwrap().time_s;
        r.sample(&GripperSample::finish(7, 2, device, end_s, false), 12.0);
        let mut opts = skills::estimate::EstimateOptions::new(device);
        opts.thickness_mm = Some(can.thickness_mm);
        opts.contact_area_mm2 = Some(area);
        let e = skills::estimate::estimate(&samples, &opts).unwrap();
        let mut running = estimate_msg(7, 2, crate::ipc::EstimateKind::Running, &e);
        running.hc_k_pa = 1.0;
        r.estimate(&running);
        let msg = estimate_msg(7, 2, crate::ipc::EstimateKind::Final, &e);
        r.estimate(&msg);
        let outcome = Outcome {
            object_id: 7,
            material: "steel_can".into(),
            expected: Some("metal".into()),
            class: Some("metal".into()),
            bin: Some("metal".into()),
            reason: Some("squeeze: timed out".into()),
            squeeze_attempts: 2,
            place_attempts: 1,
            estimate: None,
            early: None,
            timings: PhaseTimings::default(),
            arrived_sim_s: 10.0,
            wall_clock_unix_s: 0.0,
        };
        r.decision(&outcome, 60.0, "policies/recycling.yaml", "version: 1\n");
        let end = r.finish();
        assert_eq!(end.stats.unwrap().unwrap().objects, 1);

        let mut reader = RecordingReader::open(&path, ReadMode::Strict).unwrap();
        let object = reader.next().unwrap().unwrap();
        assert!(reader.next().is_none());
        assert_eq!(object.object_id, 7);
        let squeeze = &object.squeezes[0];
        assert_eq!(squeeze.begin.attempt, 2);
        assert_eq!(squeeze.begin.clock_s, 12.0);
        assert_eq!(squeeze.begin.speed_mm_s, Some(GEN3_SQUEEZE.speed_mm_s));
        let raw: Vec<RawSample> = squeeze.samples.iter().map(|s| s.raw()).collect();
        assert_eq!(raw, samples, "the stream, bit for bit");
        assert_eq!(
            squeeze.estimate.as_ref(),
            Some(&RecordedEstimate::from_msg(&msg)),
            "only the final estimate"
        );
        let decision = object.decision.as_ref().unwrap();
        assert_eq!(
            decision.policy_sha256,
            crate::record::policy_sha256("version: 1\n")
        );
        assert_eq!(decision.expected.as_deref(), Some("metal"));
        let kinds: Vec<&str> = object.faults.iter().map(|f| f.kind.as_str()).collect();
        assert_eq!(kinds, ["injected nan_samples", "squeeze_timeout"]);
        assert_eq!(reader.policies().len(), 1);

        let policy = skills::policy::Policy::from_yaml_str(
            &std::fs::read_to_string(crate::record::tests::repo_file("policies/recycling.yaml"))
                .unwrap(),
        )
        .unwrap();
        let replayed = replay_object(&object, &policy);
        assert!(replayed.mismatches.is_empty(), "{:?}", replayed.mismatches);
        assert_eq!(replayed.outcome.class.as_deref(), Some("metal"));
        std::fs::remove_file(&path).unwrap();
    }
}
