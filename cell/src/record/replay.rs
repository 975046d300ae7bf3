//! Replay: re-estimate recorded squeezes exactly as the line did and classify them again.
//!
//! - [`reestimate`]: one squeeze through the line's estimator path: the start the estimator
//!   reads from the begin message, every sample fed into a [`skills::squeeze::EstimatorSink`]
//!   in order, the stream ended by [`finish_stream`] as the estimator process ends it: the same
//!   rejections with the same reasons (a bad sample rejects the squeeze, an aborted squeeze is
//!   discarded, a stream without an end gives no estimate). The result equals the recorded estimate bit for bit on this build;
//!   [`REL_TOLERANCE`] allows for another build's floating-point contractions.
//! - [`replay_object`]: re-estimates every squeeze of an object, compares each with the
//!   recorded estimate and classifies the decided squeeze's estimate with a policy.
//! - [`PolicyBook`]: the policies to classify with: one given, or the recorded one of each
//!   object (by the hash its decision names).

use std::collections::BTreeMap;

use skills::policy::Policy;
use skills::squeeze::{EstimatorSink, SampleSink};

use super::reader::{RecordedObject, RecordedSqueeze};
use super::schema::{PolicyRecord, RecordedEstimate};
use crate::line::estimator::finish_stream;
use crate::orchestrator::Outcome;

/// Largest relative difference accepted between a recorded and a re-estimated quantity.
pub const REL_TOLERANCE: f64 = 1e-9;

/// The line's final estimate of a recorded squeeze (see the module doc); `None` when the
/// stream has no end (the line's estimator then publishes no final estimate).
pub fn reestimate(squeeze: &RecordedSqueeze) -> Option<RecordedEstimate> {
    let (id, attempt) = (squeeze.begin.object_id, squeeze.begin.attempt);
    let end = squeeze.end.as_ref()?;
    let mut sink = EstimatorSink::new();
    // An EstimatorSink never refuses a message; a bad start or sample shows at the end.
    let _ = sink.begin(&squeeze.begin.start());
    for sample in &squeeze.samples {
        let _ = sink.sample(sample.raw());
    }
    Some(match finish_stream(sink, end.aborted) {
        Ok(e) => RecordedEstimate::from_estimate(id, attempt, &e),
        Err(reason) => {
            RecordedEstimate::rejected(id, attempt, squeeze.samples.len() as u64, &reason)
        }
    })
}

/// A re-estimate that differs from the recorded one.
#[derive(Clone, Debug, PartialEq)]
pub struct Mismatch {
    pub object_id: u64,
    pub attempt: u32,
    pub what: String,
}

/// One object replayed.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayedObject {
    /// The decision with the replayed class and bin, and the re-estimate it was made on.
    pub outcome: Outcome,
    /// The class the line gave it.
    pub recorded_class: Option<String>,
    /// The re-estimate of the decided squeeze.
    pub estimate: Option<RecordedEstimate>,
    /// Squeezes re-estimated.
    pub squeezes: usize,
    /// Where the re-estimates differ from the recorded ones.
    pub mismatches: Vec<Mismatch>,
}

impl ReplayedObject {
    /// Whether the replayed class differs from the recorded one.
    pub fn changed(&self) -> bool {
        self.outcome.class != self.recorded_class
    }
}

/// Re-estimates every squeeze of `object` and classifies the decided one with `policy`. An
/// object without a usable re-estimate keeps its recorded bin and no class; its reason (the
/// faults it went through) is kept either way.
pub fn replay_object(object: &RecordedObject, policy: &Policy) -> ReplayedObject {
    let mut mismatches = Vec::new();
    let mut estimates: Vec<Option<RecordedEstimate>> = Vec::with_capacity(object.squeezes.len());
    for squeeze in &object.squeezes {
        let replayed = reestimate(squeeze);
        let what = match (&squeeze.estimate, &replayed) {
            (Some(recorded), Some(replayed)) => recorded.difference(replayed, REL_TOLERANCE),
            (None, None) => None,
            (Some(_), None) => Some("recorded an estimate, replay gives none".to_string()),
            (None, Some(_)) => Some("recorded no estimate, replay gives one".to_string()),
        };
        if let Some(what) = what {
            mismatches.push(Mismatch {
                object_id: object.object_id,
                attempt: squeeze.begin.attempt,
                what,
            });
        }
        estimates.push(replayed);
    }
    let decided = object.decided_squeeze().and_then(|d| {
        let i = object.squeezes.iter().position(|s| std::ptr::eq(s, d))?;
        estimates.get_mut(i)?.take()
    });
    let usable = decided.clone().filter(RecordedEstimate::is_ok);
    let decision = object
        .decision
        .clone()
        .unwrap_or_else(|| empty_decision(object));
    let mut outcome = decision.to_outcome(usable.as_ref().map(|e| e.to_estimate().sanitized()));
    match &usable {
        Some(e) => {
            let c = policy.classify(e);
            outcome.class = Some(c.class);
            outcome.bin = Some(c.bin);
        }
        None => outcome.class = None,
    }
    ReplayedObject {
        outcome,
        recorded_class: decision.class,
        estimate: decided,
        squeezes: object.squeezes.len(),
        mismatches,
    }
}

/// The decision of an object the file never decided (a run stopped mid-object).
fn empty_decision(object: &RecordedObject) -> super::schema::Decision {
    super::schema::Decision {
        object_id: object.object_id,
        time_s: 0.0,
        material: String::new(),
        expected: None,
        class: None,
        bin: None,
        reason: Some("not decided in the recording".to_string()),
        attempt: None,
        policy_file: String::new(),
        policy_sha256: String::new(),
        squeeze_attempts: object.squeezes.len() as u32,
        place_attempts: 0,
        early: None,
        timings: Default::default(),
        arrived_sim_s: 0.0,
    }
}

/// The policies replay classifies with.
#[derive(Debug)]
pub enum PolicyBook {
    /// One policy for every object (`--policy`).
    Given(Policy),
    /// Each object's recorded policy, parsed once per hash.
    Recorded(BTreeMap<String, Policy>),
}

impl PolicyBook {
    /// Adds the recorded policies not parsed yet (no-op for a given policy). A recorded text
    /// that no longer parses is an error naming its file and hash.
    pub fn learn(&mut self, policies: &BTreeMap<String, PolicyRecord>) -> Result<(), String> {
        let PolicyBook::Recorded(book) = self else {
            return Ok(());
        };
        for (sha, record) in policies {
            if book.contains_key(sha) {
                continue;
            }
            let policy = Policy::from_yaml_str(&record.text).map_err(|e| {
                format!(
                    "the recorded policy {} ({}) does not parse: {e}",
                    record.file,
                    &sha[..sha.len().min(12)]
                )
            })?;
            book.insert(sha.clone(), policy);
        }
        Ok(())
    }

    /// The policy to classify `object` with.
    pub fn policy_for(&self, object: &RecordedObject) -> Result<&Policy, String> {
        match self {
            PolicyBook::Given(policy) => Ok(policy),
            PolicyBook::Recorded(book) => {
                let sha = object
                    .decision
                    .as_ref()
                    .map_or("", |d| d.policy_sha256.as_str());
                book.get(sha).ok_or_else(|| {
                    format!(
                        "object {}: the recording holds no policy text with hash '{sha}' (give one with --policy)",
                        object.object_id
                    )
                })
            }
        }
    }
}
