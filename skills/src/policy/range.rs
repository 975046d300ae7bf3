//! The geometry of a policy: inclusive ranges and boxes over features.
//!
//! - [`Range`]: `min <= x <= max`, either bound optional, at least one present, `min <= max`.
//! - [`FeatureBox`]: one range per named feature; it matches an estimate when every named
//!   feature is present (finite) and inside its range. Unnamed features are unconstrained.
//!
//! Both are built only by the validator ([`super::Policy::from_yaml_str`]), so the invariants
//! above hold for every value a caller can see.

use super::feature::{Feature, FeatureSource};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// An inclusive range with optional bounds (at least one present, `min <= max`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Range {
    #[serde(skip_serializing_if = "Option::is_none")]
    min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max: Option<f64>,
}

impl Range {
    /// Only the validator builds ranges; it has checked the invariants.
    pub(super) fn new_unchecked(min: Option<f64>, max: Option<f64>) -> Range {
        Range { min, max }
    }

    /// Lower bound (inclusive), `None` for unbounded below.
    pub fn min(&self) -> Option<f64> {
        self.min
    }

    /// Upper bound (inclusive), `None` for unbounded above.
    pub fn max(&self) -> Option<f64> {
        self.max
    }

    /// Whether `x` lies in the range. Non-finite values (NaN, inf) never do.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite() && self.min.is_none_or(|lo| x >= lo) && self.max.is_none_or(|hi| x <= hi)
    }

    /// The common part of two ranges (bounds inclusive, so touching ranges meet in a point),
    /// or `None` when they are disjoint.
    pub fn intersection(&self, other: &Range) -> Option<Range> {
        let min = match (self.min, other.min) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
        let max = match (self.max, other.max) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        match (min, max) {
            (Some(lo), Some(hi)) if lo > hi => None,
            _ => Some(Range { min, max }),
        }
    }
}

impl fmt::Display for Range {
    /// `[13000, 26000]`, `[13000, inf)`, `(-inf, 0.05]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.min {
            Some(lo) => write!(f, "[{lo}, ")?,
            None => f.write_str("(-inf, ")?,
        }
        match self.max {
            Some(hi) => write!(f, "{hi}]"),
            None => f.write_str("inf)"),
        }
    }
}

/// A box in feature space: the conjunction of one range per named feature (at least one).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct FeatureBox {
    ranges: BTreeMap<Feature, Range>,
}

impl FeatureBox {
    /// Only the validator builds boxes; it has checked that `ranges` is not empty.
    pub(super) fn new_unchecked(ranges: BTreeMap<Feature, Range>) -> FeatureBox {
        FeatureBox { ranges }
    }

    /// The named features and their ranges, in [`Feature`] order.
    pub fn ranges(&self) -> &BTreeMap<Feature, Range> {
        &self.ranges
    }

    /// The range of `feature`, `None` when the box does not constrain it.
    pub fn range(&self, feature: Feature) -> Option<&Range> {
        self.ranges.get(&feature)
    }

    /// Every named feature is present in `source` and inside its range.
    pub fn matches<S: FeatureSource + ?Sized>(&self, source: &S) -> bool {
        self.ranges
            .iter()
            .all(|(&feature, range)| source.feature(feature).is_some_and(|x| range.contains(x)))
    }

    /// Where an estimate could match both boxes: the intersection on every feature both name,
    /// or `None` when some shared feature's ranges are disjoint. An empty list means the boxes
    /// share no feature, so any estimate with all features inside both boxes matches both.
    pub fn overlap(&self, other: &FeatureBox) -> Option<Vec<(Feature, Range)>> {
        let mut common = Vec::new();
        for (feature, range) in &self.ranges {
            if let Some(other_range) = other.ranges.get(feature) {
                common.push((*feature, range.intersection(other_range)?));
            }
        }
        Some(common)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn range(min: Option<f64>, max: Option<f64>) -> Range {
        Range::new_unchecked(min, max)
    }

    #[test]
    fn bounds_are_inclusive_and_non_finite_never_matches() {
        let r = range(Some(1.0), Some(2.0));
        assert!(r.contains(1.0) && r.contains(2.0) && r.contains(1.5));
        assert!(!r.contains(0.999) && !r.contains(2.001));
        assert!(!r.contains(f64::NAN));
        let open = range(Some(1.0), None);
        assert!(open.contains(1e300));
        assert!(!open.contains(f64::INFINITY));
        assert!(!range(None, Some(0.0)).contains(f64::NEG_INFINITY));
    }

    #[test]
    fn touching_ranges_meet_in_a_point_and_disjoint_ones_do_not() {
        let a = range(Some(1.0), Some(2.0));
        assert_eq!(
            a.intersection(&range(Some(2.0), None)),
            Some(range(Some(2.0), Some(2.0)))
        );
        assert_eq!(a.intersection(&range(Some(2.5), None)), None);
        assert_eq!(
            range(None, Some(5.0)).intersection(&range(None, Some(3.0))),
            Some(range(None, Some(3.0)))
        );
    }

    #[test]
    fn display_marks_open_sides() {
        assert_eq!(
            range(Some(13000.0), Some(26000.0)).to_string(),
            "[13000, 26000]"
        );
        assert_eq!(range(None, Some(0.05)).to_string(), "(-inf, 0.05]");
        assert_eq!(range(Some(1.0), None).to_string(), "[1, inf)");
    }

    #[test]
    fn box_needs_every_named_feature() {
        let b = FeatureBox::new_unchecked(BTreeMap::from([
            (Feature::HcKPa, range(Some(1.0), Some(2.0))),
            (Feature::HcN, range(None, Some(0.5))),
        ]));
        let mut estimate = BTreeMap::from([(Feature::HcKPa, 1.5)]);
        assert!(!b.matches(&estimate), "hc_n missing must not match");
        estimate.insert(Feature::HcN, 0.4);
        assert!(b.matches(&estimate));
        estimate.insert(Feature::HcN, 0.6);
        assert!(!b.matches(&estimate));
    }

    fn bound() -> impl Strategy<Value = Option<f64>> {
        prop::option::of(-10.0f64..10.0)
    }

    fn arb_range() -> impl Strategy<Value = Range> {
        (bound(), bound()).prop_map(|(a, b)| match (a, b) {
            (Some(a), Some(b)) => range(Some(a.min(b)), Some(a.max(b))),
            (None, None) => range(Some(0.0), None),
            (a, b) => range(a, b),
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// A point is in the intersection exactly when it is in both ranges.
        #[test]
        fn intersection_is_set_intersection(a in arb_range(), b in arb_range(), x in -12.0f64..12.0) {
            let both = a.contains(x) && b.contains(x);
            let inter = a.intersection(&b);
            prop_assert_eq!(inter.is_some_and(|r| r.contains(x)), both);
            if let Some(r) = inter {
                // A witness point of a non-empty intersection lies in both ranges.
                let w = match (r.min(), r.max()) {
                    (Some(lo), _) => lo,
                    (None, Some(hi)) => hi,
                    (None, None) => 0.0,
                };
                prop_assert!(a.contains(w) && b.contains(w));
            }
        }
    }
}
