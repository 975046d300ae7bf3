//! The run's summary, from the journal's outcome records.
//!
//! [`Summary::from_outcomes`] counts objects per class and bin, accuracy against the simulated
//! ground truth (an object is correct when its class is its expected class), the confusion matrix
//! (expected → class), mean cycle time per object and per phase (simulated seconds, phases in
//! the order of a cycle) and objects per minute of simulated time. [`Summary::table`] prints it
//! for people (`-` is an object rejected before it got a class or a bin: the table says so);
//! [`Summary::to_json`] is the `--json` form and `summary.json`, its outcomes keyed as in the
//! journal (`object_id`). Without objects that have an expected class there is no accuracy
//! (`-` in the table, `null` in JSON).

use std::collections::BTreeMap;

use serde_json::{json, Value};

use crate::orchestrator::Outcome;

const UNCLASSIFIED: &str = "-";

/// The phases of a cycle, in order (the journal's timings).
const PHASES: [&str; 5] = ["approach", "grasp", "squeeze", "classify", "place"];

/// Aggregates of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub objects: usize,
    pub correct: usize,
    /// Objects with a ground truth (the denominator of the accuracy).
    pub with_truth: usize,
    pub per_class: BTreeMap<String, usize>,
    pub per_bin: BTreeMap<String, usize>,
    /// (expected, class) → count.
    pub confusion: BTreeMap<(String, String), usize>,
    pub cycle_time_s_mean: f64,
    /// Phase name and mean simulated seconds, in the order of a cycle.
    pub phase_s_mean: Vec<(&'static str, f64)>,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
}

impl Summary {
    pub fn from_outcomes(outcomes: &[Outcome], wall_time_s: f64) -> Summary {
        let mut s = Summary {
            objects: outcomes.len(),
            correct: 0,
            with_truth: 0,
            per_class: BTreeMap::new(),
            per_bin: BTreeMap::new(),
            confusion: BTreeMap::new(),
            cycle_time_s_mean: 0.0,
            phase_s_mean: PHASES.iter().map(|p| (*p, 0.0)).collect(),
            sim_time_s: 0.0,
            wall_time_s,
        };
        let class_of = |o: &Outcome| o.class.clone().unwrap_or_else(|| UNCLASSIFIED.to_string());
        for o in outcomes {
            *s.per_class.entry(class_of(o)).or_default() += 1;
            *s.per_bin
                .entry(o.bin.clone().unwrap_or_else(|| UNCLASSIFIED.to_string()))
                .or_default() += 1;
            if let Some(expected) = &o.expected {
                s.with_truth += 1;
                if o.class.as_ref() == Some(expected) {
                    s.correct += 1;
                }
                *s.confusion
                    .entry((expected.clone(), class_of(o)))
                    .or_default() += 1;
            }
            let t = &o.timings;
            let times = [
                t.approach_s,
                t.grasp_s,
                t.squeeze_s,
                t.classify_s,
                t.place_s,
            ];
            for ((_, sum), v) in s.phase_s_mean.iter_mut().zip(times) {
                *sum += v;
            }
            s.cycle_time_s_mean += t.cycle_s;
            s.sim_time_s = s.sim_time_s.max(o.arrived_sim_s + t.cycle_s);
        }
        if !outcomes.is_empty() {
            let n = outcomes.len() as f64;
            s.cycle_time_s_mean /= n;
            s.phase_s_mean.iter_mut().for_each(|(_, v)| *v /= n);
        }
        s
    }

    /// Correct over objects with a ground truth (`None` for a run without any).
    pub fn accuracy(&self) -> Option<f64> {
        (self.with_truth > 0).then(|| self.correct as f64 / self.with_truth as f64)
    }

    /// Objects per minute of simulated time.
    pub fn objects_per_min(&self) -> f64 {
        if self.sim_time_s > 0.0 {
            self.objects as f64 * 60.0 / self.sim_time_s
        } else {
            0.0
        }
    }

    /// The `--json` summary; `outcomes` are listed in object order.
    pub fn to_json(&self, outcomes: &[Outcome]) -> Value {
        let list: Vec<Value> = outcomes
            .iter()
            .map(|o| {
                let e = o.estimate.clone().unwrap_or_default();
                json!({
                    "object_id": o.object_id, "material": o.material, "expected": o.expected,
                    "class": o.class, "bin": o.bin, "reason": o.reason,
                    "k_pa": e.k_pa, "eta_pa_s": e.eta_pa_s, "n": e.n,
                    "linear_modulus_pa": e.linear_modulus_pa, "max_strain": e.max_strain,
                })
            })
            .collect();
        let confusion: BTreeMap<String, BTreeMap<String, usize>> =
            self.confusion
                .iter()
                .fold(BTreeMap::new(), |mut m, ((exp, got), n)| {
                    m.entry(exp.clone()).or_default().insert(got.clone(), *n);
                    m
                });
        let phases: serde_json::Map<String, Value> = self
            .phase_s_mean
            .iter()
            .map(|(p, v)| (p.to_string(), json!(v)))
            .collect();
        json!({
            "objects": self.objects,
            "correct": self.correct,
            "accuracy": self.accuracy(),
            "per_class": self.per_class,
            "per_bin": self.per_bin,
            "confusion": confusion,
            "cycle_time_s_mean": self.cycle_time_s_mean,
            "phase_s_mean": phases,
            "objects_per_min": self.objects_per_min(),
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "outcomes": list,
        })
    }

    /// The table for people.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let accuracy = self
            .accuracy()
            .map_or("-".to_string(), |a| format!("{:.1} %", 100.0 * a));
        let _ = writeln!(
            out,
            "objects: {}   correct: {}/{}   accuracy: {accuracy}",
            self.objects, self.correct, self.with_truth,
        );
        let _ = writeln!(out, "\nper class:           per bin:");
        let classes: Vec<_> = self.per_class.iter().collect();
        let bins: Vec<_> = self.per_bin.iter().collect();
        for i in 0..classes.len().max(bins.len()) {
            let c = classes
                .get(i)
                .map_or(String::new(), |(k, v)| format!("{k:<12} {v:>5}"));
            let b = bins
                .get(i)
                .map_or(String::new(), |(k, v)| format!("{k:<12} {v:>5}"));
            let _ = writeln!(out, "  {c:<18}   {b}");
        }
        let expected: Vec<&String> = {
            let mut e: Vec<&String> = self.confusion.keys().map(|(e, _)| e).collect();
            e.dedup();
            e
        };
        let mut columns: Vec<&String> = self.confusion.keys().map(|(_, c)| c).collect();
        columns.sort();
        columns.dedup();
        if !expected.is_empty() {
            let _ = write!(
                out,
                "\nconfusion (rows: expected, columns: class)\n  {:<12}",
                ""
            );
            for c in &columns {
                let _ = write!(out, " {c:>10}");
            }
            let _ = writeln!(out);
            for e in expected {
                let _ = write!(out, "  {e:<12}");
                for c in &columns {
                    let n = self
                        .confusion
                        .get(&((*e).clone(), (*c).clone()))
                        .copied()
                        .unwrap_or(0);
                    let _ = write!(out, " {n:>10}");
                }
                let _ = writeln!(out);
            }
        }
        let unclassified = self.per_class.contains_key(UNCLASSIFIED)
            || self.per_bin.contains_key(UNCLASSIFIED)
            || self.confusion.keys().any(|(_, c)| c == UNCLASSIFIED);
        if unclassified {
            let _ = writeln!(
                out,
                "  ({UNCLASSIFIED}: rejected before a class or a bin was given, e.g. no estimate or \
                 a stop; the journal's reason says why)"
            );
        }
        let _ = writeln!(
            out,
            "\nmean cycle time: {:.1} s (simulated) per object",
            self.cycle_time_s_mean
        );
        for (phase, v) in &self.phase_s_mean {
            let _ = writeln!(out, "  {phase:<10} {v:>8.2} s");
        }
        let _ = writeln!(
            out,
            "objects per minute: {:.2} (simulated)   simulated time: {:.0} s   wall time: {:.2} s",
            self.objects_per_min(),
            self.sim_time_s,
            self.wall_time_s
        );
        out
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::orchestrator::{Estimate, PhaseTimings};

    fn outcome(id: u64, expected: &str, class: &str) -> Outcome {
        Outcome {
            object_id: id,
            material: "m".into(),
            expected: Some(expected.into()),
            class: Some(class.into()),
            bin: Some(class.into()),
            reason: None,
            squeeze_attempts: 1,
            place_attempts: 1,
            estimate: Some(Estimate::default()),
            early: None,
            timings: PhaseTimings {
                approach_s: 1.0,
                grasp_s: 1.0,
                squeeze_s: 10.0,
                classify_s: 0.0,
                place_s: 2.0,
                cycle_s: 14.0,
            },
            arrived_sim_s: id as f64 * 14.0,
            wall_clock_unix_s: 0.0,
        }
    }

    #[test]
    fn accuracy_confusion_and_rates() {
        let outcomes = vec![
            outcome(0, "paper", "paper"),
            outcome(1, "metal", "metal"),
            outcome(2, "paper", "plastic"),
            outcome(3, "metal", "metal"),
        ];
        let s = Summary::from_outcomes(&outcomes, 1.5);
        assert_eq!(s.objects, 4);
        assert_eq!(s.correct, 3);
        assert!((s.accuracy().unwrap() - 0.75).abs() < 1e-12);
        assert_eq!(
            s.confusion[&("paper".to_string(), "plastic".to_string())],
            1
        );
        assert_eq!(s.per_class["metal"], 2);
        assert!((s.cycle_time_s_mean - 14.0).abs() < 1e-12);
        assert!((s.sim_time_s - 56.0).abs() < 1e-12);
        assert!((s.objects_per_min() - 4.0 * 60.0 / 56.0).abs() < 1e-12);
        let json = s.to_json(&outcomes);
        assert_eq!(json["outcomes"].as_array().unwrap().len(), 4);
        assert_eq!(json["outcomes"][2]["class"], "plastic");
        assert_eq!(json["outcomes"][2]["object_id"], 2);
        let table = s.table();
        assert!(table.contains("accuracy: 75.0 %"), "{table}");
        assert!(
            !table.contains("rejected before"),
            "no legend without '-': {table}"
        );
    }

    #[test]
    fn phases_in_cycle_order_in_table_and_json() {
        let s = Summary::from_outcomes(&[outcome(0, "paper", "paper")], 1.0);
        let table = s.table();
        let at = |p: &str| table.find(&format!("  {p} ")).unwrap();
        assert!(
            at("approach") < at("grasp") && at("grasp") < at("squeeze"),
            "{table}"
        );
        assert!(
            at("squeeze") < at("classify") && at("classify") < at("place"),
            "{table}"
        );
        let json = s.to_json(&[]);
        let keys: Vec<&String> = json["phase_s_mean"].as_object().unwrap().keys().collect();
        assert_eq!(keys, PHASES);
    }

    #[test]
    fn no_objects_no_accuracy() {
        let s = Summary::from_outcomes(&[], 0.1);
        assert_eq!(s.accuracy(), None);
        assert!(s.table().contains("accuracy: -"), "{}", s.table());
        assert!(s.to_json(&[])["accuracy"].is_null());
    }

    #[test]
    fn a_rejected_object_gets_a_legend() {
        let mut rejected = outcome(1, "metal", "metal");
        rejected.class = None;
        rejected.bin = None;
        let s = Summary::from_outcomes(&[outcome(0, "paper", "paper"), rejected], 1.0);
        let table = s.table();
        assert!(
            table.contains("(-: rejected before a class or a bin"),
            "{table}"
        );
    }
}
