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
