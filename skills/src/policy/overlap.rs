//! The rule that keeps classes of equal priority unambiguous.
//!
//! Two boxes of different classes with the same priority overlap when, on every feature both
//! boxes name, their ranges intersect (bounds are inclusive, so ranges that touch at one value
//! intersect). A feature named by only one box is unconstrained in the other, so an estimate
//! that has every feature can then match both boxes, and file order alone would decide. Boxes
//! that share no feature therefore always overlap. An overlap is an error reported at the later
//! box; the fix is a gap on one shared feature or different priorities. Boxes of one class may
//! overlap freely (any of them matching gives the same class).

use super::error::{OverlapRegion, PolicyError, PolicyErrorKind};
use super::validate::PlacedClass;

/// One error per overlapping pair of boxes among `classes` (in file order).
pub(super) fn overlap_errors(classes: &[PlacedClass]) -> Vec<PolicyError> {
    let mut errors = Vec::new();
    for (a, first) in classes.iter().enumerate() {
        for second in &classes[a + 1..] {
            if first.class.priority != second.class.priority {
                continue;
            }
            let pairs = second
                .class
                .boxes
                .iter()
                .zip(&second.box_positions)
                .enumerate();
            for (index, (later_box, position)) in pairs {
                let earlier = first
                    .class
                    .boxes
                    .iter()
                    .zip(&first.box_positions)
                    .enumerate();
                for (other_index, (earlier_box, other_position)) in earlier {
                    let Some(region) = later_box.overlap(earlier_box) else {
                        continue;
                    };
                    let kind = PolicyErrorKind::Overlap {
                        class: second.class.id.clone(),
                        index,
                        other_class: first.class.id.clone(),
                        other_index,
                        other_line: other_position.line,
                        priority: second.class.priority,
                        region: OverlapRegion(region),
                    };
                    errors.push(PolicyError::new(*position, kind));
                }
            }
        }
    }
    errors
}
