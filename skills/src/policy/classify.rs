//! The decision: which class (and bin) an estimate belongs to.
//!
//! [`Policy::classify`] checks classes in ascending priority (file order among equals) and
//! each class's boxes in file order; the first box that matches decides. No match gives
//! [`UNKNOWN_CLASS`] and the reject bin. [`Classification`] records the decision.

use super::feature::FeatureSource;
use super::schema::{Policy, UNKNOWN_CLASS};
use serde::Serialize;

/// The outcome of classifying one estimate.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Classification {
    /// The class id, or [`UNKNOWN_CLASS`] when no class matched.
    pub class: String,
    /// Where the item goes (the reject bin for `unknown`).
    pub bin: String,
    /// Index of the matching box in the class's `match` list; `None` for `unknown`.
    pub matched_box: Option<usize>,
}

impl Classification {
    /// Whether no class matched.
    pub fn is_unknown(&self) -> bool {
        self.matched_box.is_none()
    }
}

impl Policy {
    /// The class of the first box (in check order) that `source` matches, else `unknown`.
    /// A feature the source lacks, or reports as NaN/inf, matches no range.
    pub fn classify<S: FeatureSource + ?Sized>(&self, source: &S) -> Classification {
        for class in &self.classes {
            if let Some(index) = class.boxes.iter().position(|b| b.matches(source)) {
                return Classification {
                    class: class.id.clone(),
                    bin: class.bin.clone(),
                    matched_box: Some(index),
                };
            }
        }
        Classification {
            class: UNKNOWN_CLASS.to_owned(),
            bin: self.reject_bin.clone(),
            matched_box: None,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::policy::Feature;
    use proptest::prelude::*;
    use std::collections::BTreeMap;

    const POLICY: &str = "\
version: 1
reject_bin: reject
classes:
  - id: soft
    bin: soft_bin
    priority: 2
    match:
      - {hc_k_pa: {min: 1000, max: 20000}, hc_eta_pa_s: {max: 5000}}
      - {hc_k_pa: {min: 1000, max: 20000}, hc_n: {min: 1.0}}
  - id: stiff
    bin: stiff_bin
    priority: 1
    match:
      - max_strain: {max: 0.05}
";

    fn estimate(pairs: &[(Feature, f64)]) -> BTreeMap<Feature, f64> {
        pairs.iter().copied().collect()
    }

    #[test]
    fn first_matching_box_of_the_first_matching_class_decides() {
        let policy = Policy::from_yaml_str(POLICY).unwrap();
        let e = estimate(&[(Feature::HcKPa, 5000.0), (Feature::HcN, 2.0)]);
        let c = policy.classify(&e);
        assert_eq!(
            (c.class.as_str(), c.bin.as_str(), c.matched_box),
            ("soft", "soft_bin", Some(1))
        );
        // Both soft boxes match: the first wins.
        let e = estimate(&[
            (Feature::HcKPa, 5000.0),
            (Feature::HcN, 2.0),
            (Feature::HcEtaPaS, 10.0),
        ]);
        assert_eq!(policy.classify(&e).matched_box, Some(0));
    }

    #[test]
    fn lower_priority_number_is_checked_first_whatever_the_file_order() {
        let policy = Policy::from_yaml_str(POLICY).unwrap();
        let e = estimate(&[
            (Feature::HcKPa, 5000.0),
            (Feature::HcN, 2.0),
            (Feature::MaxStrain, 0.01),
        ]);
        let c = policy.classify(&e);
        assert_eq!(
            (c.class.as_str(), c.bin.as_str(), c.matched_box),
            ("stiff", "stiff_bin", Some(0))
        );
    }

    #[test]
    fn no_match_is_unknown_in_the_reject_bin() {
        let policy = Policy::from_yaml_str(POLICY).unwrap();
        let e = estimate(&[
            (Feature::HcKPa, 50000.0),
            (Feature::HcN, 2.0),
            (Feature::MaxStrain, 0.3),
        ]);
        let c = policy.classify(&e);
        assert_eq!(
            (c.class.as_str(), c.bin.as_str(), c.matched_box),
            (UNKNOWN_CLASS, "reject", None)
        );
        assert!(c.is_unknown());
    }

    #[test]
    fn a_missing_or_non_finite_feature_never_matches() {
        let policy = Policy::from_yaml_str(POLICY).unwrap();
        // hc_n and hc_eta_pa_s absent: neither soft box can match.
        let e = estimate(&[(Feature::HcKPa, 5000.0)]);
        assert!(policy.classify(&e).is_unknown());
        let e = estimate(&[(Feature::HcKPa, 5000.0), (Feature::HcN, f64::NAN)]);
        assert!(policy.classify(&e).is_unknown());
        let e = estimate(&[(Feature::HcKPa, 5000.0), (Feature::HcN, f64::INFINITY)]);
        assert!(policy.classify(&e).is_unknown());
        let e = estimate(&[(Feature::MaxStrain, f64::NEG_INFINITY)]);
        assert!(policy.classify(&e).is_unknown());
    }

    /// A policy of `bands` classes, class i owning hc_k_pa in [edges[i], edges[i] + width[i]]
    /// (disjoint), plus a second box per class on hc_n, all at one priority so the validator
    /// must accept them as non-overlapping.
    fn banded_policy(edges: &[f64], widths: &[f64]) -> String {
        let mut text = String::from("version: 1\nreject_bin: reject\nclasses:\n");
        for (i, (lo, w)) in edges.iter().zip(widths).enumerate() {
            text += &format!(
                "  - id: c{i}\n    bin: b{i}\n    priority: 5\n    match:\n      \
                 - {{hc_k_pa: {{min: {lo:?}, max: {hi:?}}}, hc_n: {{min: {i}.0, max: {i}.5}}}}\n      \
                 - {{hc_k_pa: {{min: {lo:?}, max: {hi:?}}}, max_strain: {{min: 0.1}}}}\n",
                hi = lo + w,
            );
        }
        text
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A point inside exactly one box (of one class) is classified as that class and box.
        #[test]
        fn point_inside_exactly_one_box_gets_its_class(
            gaps in prop::collection::vec(1.0f64..1e4, 2..6),
            fractions in prop::collection::vec((0.0f64..=1.0, 0.0f64..=1.0), 6),
            pick in 0usize..64,
            second_box in any::<bool>(),
        ) {
            // Disjoint bands on hc_k_pa: band i = [edge_i, edge_i + width_i], gaps between.
            let widths: Vec<f64> = gaps.iter().map(|g| g * 0.5).collect();
            let mut edges = Vec::new();
            let mut at = 0.0;
            for (g, w) in gaps.iter().zip(&widths) {
                at += g;
                edges.push(at);
                at += w;
            }
            let policy = Policy::from_yaml_str(&banded_policy(&edges, &widths)).unwrap();
            let class = pick % edges.len();
            let (fk, fsecond) = fractions[class];
            let k = edges[class] + fk * widths[class];
            // Inside box 0 (hc_n in [i, i+0.5]) or box 1 (max_strain >= 0.1), never both:
            // box 0 leaves max_strain out, box 1 leaves hc_n out.
            let e = if second_box {
                estimate(&[(Feature::HcKPa, k), (Feature::MaxStrain, 0.1 + fsecond)])
            } else {
                estimate(&[(Feature::HcKPa, k), (Feature::HcN, class as f64 + 0.5 * fsecond)])
            };
            let inside: Vec<(usize, usize)> = policy
                .classes()
                .iter()
                .enumerate()
                .flat_map(|(c, cl)| cl.boxes().iter().enumerate().map(move |(b, bx)| (c, b, bx)))
                .filter(|(_, _, bx)| bx.matches(&e))
                .map(|(c, b, _)| (c, b))
                .collect();
            prop_assert_eq!(&inside, &vec![(class, usize::from(second_box))]);
            let c = policy.classify(&e);
            prop_assert_eq!(c.class, format!("c{class}"));
            prop_assert_eq!(c.bin, format!("b{class}"));
            prop_assert_eq!(c.matched_box, Some(usize::from(second_box)));
        }

        /// With random (possibly overlapping) boxes at distinct priorities, the decision is
        /// the lowest-priority class among those with a box containing the point.
        #[test]
        fn decision_is_the_lowest_priority_match(
            classes in prop::collection::vec(
                (0u32..1000, prop::collection::vec((0.0f64..10.0, 0.0f64..10.0, 0.0f64..10.0, 0.0f64..10.0), 1..3)),
                1..5,
            ),
            point in (0.0f64..10.0, 0.0f64..10.0),
        ) {
            let mut text = String::from("version: 1\nreject_bin: r\nclasses:\n");
            for (i, (priority, boxes)) in classes.iter().enumerate() {
                // Distinct priorities: i breaks ties, so no overlap rule applies.
                text += &format!("  - id: c{i}\n    bin: b{i}\n    priority: {}\n    match:\n", priority * 8 + i as u32);
                for (a, b, c, d) in boxes {
                    text += &format!(
                        "      - {{hc_k_pa: {{min: {:?}, max: {:?}}}, hc_n: {{min: {:?}, max: {:?}}}}}\n",
                        a.min(*b), a.max(*b), c.min(*d), c.max(*d)
                    );
                }
            }
            let policy = Policy::from_yaml_str(&text).unwrap();
            let e = estimate(&[(Feature::HcKPa, point.0), (Feature::HcN, point.1)]);
            let expected = classes
                .iter()
                .enumerate()
                .filter_map(|(i, (priority, boxes))| {
                    let hit = boxes.iter().position(|(a, b, c, d)| {
                        (a.min(*b)..=a.max(*b)).contains(&point.0) && (c.min(*d)..=c.max(*d)).contains(&point.1)
                    })?;
                    Some((priority * 8 + i as u32, i, hit))
                })
                .min();
            let c = policy.classify(&e);
            match expected {
                Some((_, i, hit)) => {
                    prop_assert_eq!(c.class, format!("c{i}"));
                    prop_assert_eq!(c.matched_box, Some(hit));
                }
                None => {
                    prop_assert_eq!(c.class, UNKNOWN_CLASS);
                    prop_assert_eq!(c.bin, "r");
                }
            }
        }
    }
}
