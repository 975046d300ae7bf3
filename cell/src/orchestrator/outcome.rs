//! The outcome record: exactly one per object that entered the cell, one JSON line in the
//! journal.
//!
//! - [`Outcome`]: what happened to the object (class, bin, reason), the estimate it was
//!   classified on, and how long each phase took in simulated seconds.
//! - [`PhaseTimings`]: the per-phase durations and the cycle total.
//!
//! Everything except [`Outcome::wall_clock_unix_s`] is a function of the run's inputs and the
//! simulated clock, so two runs of the same scenario give byte-identical journals once that one
//! key is dropped ([`WALL_CLOCK_KEY`]).

use serde::{Deserialize, Serialize};

use super::event::Estimate;

/// The JSON key of the only non-deterministic field of a record.
pub const WALL_CLOCK_KEY: &str = "wall_clock_unix_s";

/// Durations of the phases of one object, in simulated seconds. A phase run twice (re-squeeze,
/// a second place into the reject bin) counts both runs; a phase cut short by a stop counts up
/// to the stop.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseTimings {
    pub approach_s: f64,
    pub grasp_s: f64,
    pub squeeze_s: f64,
    pub classify_s: f64,
    pub place_s: f64,
    /// From the arrival being accepted to the record being written.
    pub cycle_s: f64,
}

/// The class the early decision was certain of during a squeeze (the squeeze released there;
/// the object's `class` is the policy's answer on the final estimate, and may differ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlyDecided {
    pub class: String,
    /// The squeeze attempt it was decided in.
    pub attempt: u32,
    /// Device time of the provisional estimate's last sample (s, on the squeeze's clock).
    pub at_s: f64,
    /// Stream messages the provisional estimate was formed of.
    pub samples: u32,
}

/// What happened to one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outcome {
    pub object_id: u64,
    pub material: String,
    /// Ground-truth class when the arrival carried one.
    pub expected: Option<String>,
    /// The policy's class; `None` when the object was never classified (a fault or a stop
    /// before a usable estimate).
    pub class: Option<String>,
    /// The bin the object was released over; `None` when it was not placed (left at the pick
    /// pose after a failed approach, still in the gripper after a stop or a twice-failed place).
    pub bin: Option<String>,
    /// `None` for the normal path. Otherwise every fault the object went through, in order,
    /// joined with "; " (e.g. "squeeze: timed out; squeeze: estimate rejected: no contact",
    /// "stopped: place"). A successful re-squeeze keeps its cause here too, with a class and bin.
    pub reason: Option<String>,
    /// Squeezes started (0 when the object never reached the squeeze, at most 2).
    pub squeeze_attempts: u32,
    /// Place moves started, into the class bin or the reject bin (at most 2).
    pub place_attempts: u32,
    /// The estimate the class was decided on (the last usable one); non-finite values are
    /// stored as `None`.
    pub estimate: Option<Estimate>,
    /// The early decision, when the cell decides early and one was certain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub early: Option<EarlyDecided>,
    pub timings: PhaseTimings,
    /// Simulated time at which the arrival was accepted.
    pub arrived_sim_s: f64,
    /// Wall-clock time the record was made (seconds since the Unix epoch). Kept as one key so
    /// that comparisons of runs can drop it.
    pub wall_clock_unix_s: f64,
}

impl Outcome {
    /// Whether the object took the normal path: classified, placed in its bin, no fault.
    #[must_use]
    pub fn is_clean(&self) -> bool {
        self.reason.is_none() && self.class.is_some() && self.bin.is_some()
    }

    /// Whether the run was stopped at once with this object in the cell (its last reason is
    /// "stopped: <phase>" and it reached no bin): the object is sorted again on resume, and its
    /// later record supersedes this one.
    #[must_use]
    pub fn is_stop(&self) -> bool {
        self.bin.is_none()
            && self
                .reason
                .as_deref()
                .and_then(|r| r.rsplit("; ").next())
                .is_some_and(|last| last.starts_with("stopped: "))
    }
}

/// The outcome that counts for each object: its last record (a stop record is superseded by
/// the record of the object's next run), in the order the objects first appear.
#[must_use]
pub fn settled(outcomes: Vec<Outcome>) -> Vec<Outcome> {
    let mut index_of = std::collections::HashMap::new();
    let mut settled: Vec<Outcome> = Vec::with_capacity(outcomes.len());
    for outcome in outcomes {
        match index_of.get(&outcome.object_id) {
            Some(&i) => settled[i] = outcome,
            None => {
                index_of.insert(outcome.object_id, settled.len());
                settled.push(outcome);
            }
        }
    }
    settled
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_record_is_superseded_by_the_next_one() {
        let mut stopped = sample();
        stopped.bin = None;
        stopped.reason = Some("squeeze: timed out; stopped: place".into());
        assert!(stopped.is_stop());
        let mut later = sample();
        later.material = "again".into();
        assert!(!later.is_stop());
        let mut other = sample();
        other.object_id = 8;
        let got = settled(vec![stopped, other.clone(), later.clone()]);
        assert_eq!(got, vec![later, other]);
        let mut rejected = sample();
        rejected.reason = Some("stopped: squeeze".into());
        rejected.bin = Some("reject".into());
        assert!(!rejected.is_stop(), "placed objects are settled");
    }

    fn sample() -> Outcome {
        Outcome {
            object_id: 7,
            material: "cardboard".into(),
            expected: Some("paper".into()),
            class: Some("paper".into()),
            bin: Some("blue".into()),
            reason: None,
            squeeze_attempts: 1,
            place_attempts: 1,
            estimate: Some(Estimate {
                k_pa: Some(15569.0),
                eta_pa_s: Some(26466.0),
                n: Some(0.46),
                r2: Some(0.9),
                linear_modulus_pa: None,
                max_strain: Some(0.31),
                max_force_n: Some(40.5),
                ..Estimate::default()
            }),
            early: None,
            timings: PhaseTimings {
                approach_s: 2.0,
                grasp_s: 0.5,
                squeeze_s: 30.25,
                classify_s: 0.0,
                place_s: 3.0,
                cycle_s: 35.75,
            },
            arrived_sim_s: 100.0,
            wall_clock_unix_s: 1.7e9,
        }
    }

    #[test]
    fn json_round_trip_is_exact() {
        let o = sample();
        let line = serde_json::to_string(&o).unwrap();
        let back: Outcome = serde_json::from_str(&line).unwrap();
        assert_eq!(back, o);
        assert!(o.is_clean());
    }

    #[test]
    fn wall_clock_key_is_the_serialized_name_of_the_wall_clock_field() {
        let value = serde_json::to_value(sample()).unwrap();
        let map = value.as_object().unwrap();
        assert_eq!(map[WALL_CLOCK_KEY], serde_json::json!(1.7e9));
        // No other key carries wall-clock time.
        let mut other = sample();
        other.wall_clock_unix_s = 42.0;
        let mut a = serde_json::to_value(sample()).unwrap();
        let mut b = serde_json::to_value(other).unwrap();
        a.as_object_mut().unwrap().remove(WALL_CLOCK_KEY);
        b.as_object_mut().unwrap().remove(WALL_CLOCK_KEY);
        assert_eq!(a, b);
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let mut value = serde_json::to_value(sample()).unwrap();
        value
            .as_object_mut()
            .unwrap()
            .insert("colour".into(), serde_json::json!("red"));
        assert!(serde_json::from_value::<Outcome>(value).is_err());
    }
}
