//! From YAML text to a [`Policy`], collecting every problem with its position.
//!
//! [`policy_from_yaml_str`] parses the text into a positioned tree ([`super::yaml`]), then walks
//! it against the schema (keys, types, names, ranges), then checks the classes against each
//! other (duplicate ids, [`super::overlap`]). It keeps going after a problem so that one run
//! reports all of them; only a YAML syntax error or an unsupported `version` stops it early.

use super::error::{PolicyError, PolicyErrorKind, PolicyErrors, Position};
use super::feature::Feature;
use super::overlap::overlap_errors;
use super::range::{FeatureBox, Range};
use super::schema::{Class, Decision, MadeFor, Policy, SUPPORTED_VERSION, UNKNOWN_CLASS};
use super::yaml::{parse, Node, Value};
use robots::device::{SpeedChange, SqueezeProfile, MAX_SPEED_CHANGES};
use robots::text::excerpt;
use std::collections::BTreeMap;

const TOP_KEYS: &[&str] = &["version", "reject_bin", "classes", "made_for", "decision"];
const MADE_FOR_KEYS: &[&str] = &["speed_mm_s", "speed_changes"];
const CHANGE_KEYS: &[&str] = &["at_strain", "at_force_n", "not_before_strain", "speed_mm_s"];
const DECISION_KEYS: &[&str] = &["sigmas"];
/// Longest class id or bin name (they are ids in logs, journals and configs).
pub(super) const MAX_NAME_CHARS: usize = 64;
const CLASS_KEYS: &[&str] = &["id", "bin", "priority", "description", "match"];
const RANGE_KEYS: &[&str] = &["min", "max"];

/// A class that passed its own checks, with the positions the cross-class checks report.
pub(super) struct PlacedClass {
    pub class: Class,
    pub id_position: Position,
    pub box_positions: Vec<Position>,
}

/// See [`Policy::from_yaml_str`].
pub(super) fn policy_from_yaml_str(text: &str) -> Result<Policy, PolicyErrors> {
    let root = parse(text).map_err(|e| PolicyErrors::new(vec![e]))?;
    let mut walker = Walker::default();
    let policy = walker.policy(&root);
    match policy {
        Some(policy) if walker.errors.is_empty() => Ok(policy),
        _ => Err(PolicyErrors::new(walker.errors)),
    }
}

/// The mapping entries whose keys the schema knows (first of any duplicates), by key.
struct Fields<'a> {
    position: Position,
    context: String,
    entries: Vec<(&'static str, &'a Node)>,
}

impl<'a> Fields<'a> {
    fn get(&self, key: &str) -> Option<&'a Node> {
        self.entries
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| *v)
    }
}

#[derive(Default)]
struct Walker {
    errors: Vec<PolicyError>,
}

impl Walker {
    fn error(&mut self, position: Position, kind: PolicyErrorKind) {
        self.errors.push(PolicyError::new(position, kind));
    }

    fn wrong_type(&mut self, node: &Node, what: impl Into<String>, expected: &'static str) {
        let kind = PolicyErrorKind::WrongType {
            what: what.into(),
            expected,
            found: node.describe(),
        };
        self.error(node.position, kind);
    }

    /// The entries of a mapping with a fixed key set; reports non-mappings, non-string,
    /// unknown and duplicate keys.
    fn fields<'a>(
        &mut self,
        node: &'a Node,
        context: String,
        known: &'static [&'static str],
        expected: &'static str,
    ) -> Option<Fields<'a>> {
        let Value::Map(entries) = &node.value else {
            self.wrong_type(node, context, expected);
            return None;
        };
        let mut fields = Fields {
            position: node.position,
            context,
            entries: Vec::new(),
        };
        let mut first_lines: Vec<(&str, u32)> = Vec::new();
        for (key, value) in entries {
            let Some(name) = key.as_str() else {
                self.wrong_type(key, format!("a key in {}", fields.context), "a string");
                continue;
            };
            if let Some((_, first_line)) = first_lines.iter().find(|(k, _)| *k == name) {
                let kind = PolicyErrorKind::DuplicateKey {
                    key: excerpt(name),
                    first_line: *first_line,
                };
                self.error(key.position, kind);
                continue;
            }
            first_lines.push((name, key.position.line));
            match known.iter().find(|k| **k == name) {
                Some(known_key) => fields.entries.push((known_key, value)),
                None => {
                    let kind = PolicyErrorKind::UnknownKey {
                        key: excerpt(name),
                        context: fields.context.clone(),
                        expected: known.join(", "),
                    };
                    self.error(key.position, kind);
                }
            }
        }
        Some(fields)
    }

    fn required<'a>(&mut self, fields: &Fields<'a>, key: &'static str) -> Option<&'a Node> {
        let node = fields.get(key);
        if node.is_none() {
            let kind = PolicyErrorKind::MissingKey {
                key,
                context: fields.context.clone(),
            };
            self.error(fields.position, kind);
        }
        node
    }

    /// A bin or class id: a string of letters, digits, `_`, `-`.
    fn name(&mut self, node: &Node, what: &'static str) -> Option<String> {
        let Some(name) = node.as_str() else {
            self.wrong_type(node, what, "a string");
            return None;
        };
        let valid = !name.is_empty()
            && name.len() <= MAX_NAME_CHARS
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid {
            let kind = PolicyErrorKind::InvalidName {
                what,
                name: excerpt(name),
            };
            self.error(node.position, kind);
            return None;
        }
        Some(name.to_owned())
    }

    fn policy(&mut self, root: &Node) -> Option<Policy> {
        if root.value == Value::Null {
            let kind = PolicyErrorKind::WrongType {
                what: "the policy".to_owned(),
                expected: "a mapping with version, reject_bin and classes",
                found: "an empty document".to_owned(),
            };
            self.error(Position::START, kind);
            return None;
        }
        let top = self.fields(
            root,
            "the policy".to_owned(),
            TOP_KEYS,
            "a mapping with version, reject_bin and classes",
        )?;
        if let Some(version) = self.required(&top, "version") {
            if version.value != Value::Int(SUPPORTED_VERSION.into()) {
                let kind = PolicyErrorKind::UnsupportedVersion {
                    found: version.describe(),
                };
                self.error(version.position, kind);
                // Another version may mean another schema: the rest would be noise.
                return None;
            }
        }
        let reject_bin = self
            .required(&top, "reject_bin")
            .and_then(|node| self.name(node, "reject_bin"));
        let classes = self
            .required(&top, "classes")
            .and_then(|node| self.classes(node));
        let errors_before = self.errors.len();
        let made_for = top.get("made_for").and_then(|node| self.made_for(node));
        let decision = top.get("decision").and_then(|node| self.decision(node));
        let (reject_bin, mut classes) = (reject_bin?, classes?);
        if self.errors.len() != errors_before {
            return None;
        }
        // Stable: file order among equal priorities.
        classes.sort_by_key(|c| c.priority);
        Some(Policy {
            version: SUPPORTED_VERSION,
            reject_bin,
            classes,
            made_for,
            decision,
        })
    }

    /// `made_for: {speed_mm_s, speed_changes: [{at_strain, at_force_n, speed_mm_s}]}`.
    fn made_for(&mut self, node: &Node) -> Option<MadeFor> {
        let expected = "a mapping like `{speed_mm_s: 1.6}`";
        let fields = self.fields(node, "made_for".to_owned(), MADE_FOR_KEYS, expected)?;
        let speed = self
            .required(&fields, "speed_mm_s")
            .and_then(|n| self.positive(n, "made_for.speed_mm_s"));
        let mut changes = Vec::new();
        if let Some(list) = fields.get("speed_changes") {
            let Value::Seq(items) = &list.value else {
                self.wrong_type(list, "made_for.speed_changes", "a list of speed changes");
                return None;
            };
            if items.len() > MAX_SPEED_CHANGES {
                self.wrong_type(
                    list,
                    "made_for.speed_changes",
                    "a list of at most 2 changes",
                );
                return None;
            }
            for item in items {
                changes.push(self.speed_change(item)?);
            }
        }
        let profile = SqueezeProfile::with_changes(&changes)?;
        Some(MadeFor {
            speed_mm_s: speed?,
            profile,
        })
    }

    fn speed_change(&mut self, node: &Node) -> Option<SpeedChange> {
        let expected = "a mapping like `{at_strain: 0.3, speed_mm_s: 30}`";
        let fields = self.fields(node, "a speed change".to_owned(), CHANGE_KEYS, expected)?;
        let speed = self
            .required(&fields, "speed_mm_s")
            .and_then(|n| self.positive(n, "speed_changes.speed_mm_s"));
        let at_strain = fields.get("at_strain").and_then(|n| {
            let e = n.as_finite_f64().filter(|e| (0.0..1.0).contains(e));
            if e.is_none() {
                self.wrong_type(n, "speed_changes.at_strain", "a strain in [0, 1)");
            }
            e
        });
        let at_force_n = fields
            .get("at_force_n")
            .and_then(|n| self.positive(n, "speed_changes.at_force_n"));
        let not_before_strain = fields.get("not_before_strain").and_then(|n| {
            let e = n.as_finite_f64().filter(|e| (0.0..1.0).contains(e));
            if e.is_none() {
                self.wrong_type(n, "speed_changes.not_before_strain", "a strain in [0, 1)");
            }
            e
        });
        if at_strain.is_none() && at_force_n.is_none() {
            let kind = PolicyErrorKind::MissingKey {
                key: "at_strain",
                context: "a speed change (give at_strain, at_force_n or both)".to_owned(),
            };
            self.error(fields.position, kind);
            return None;
        }
        Some(SpeedChange {
            at_strain,
            at_force_n,
            not_before_strain,
            speed_mm_s: speed?,
        })
    }

    /// `decision: {sigmas}`.
    fn decision(&mut self, node: &Node) -> Option<Decision> {
        let expected = "a mapping like `{sigmas: 4}`";
        let fields = self.fields(node, "decision".to_owned(), DECISION_KEYS, expected)?;
        let sigmas = self
            .required(&fields, "sigmas")
            .and_then(|n| self.positive(n, "decision.sigmas"))?;
        Some(Decision { sigmas })
    }

    /// A finite number above zero.
    fn positive(&mut self, node: &Node, what: &'static str) -> Option<f64> {
        let value = node.as_finite_f64().filter(|x| *x > 0.0);
        if value.is_none() {
            self.wrong_type(node, what, "a finite number above 0");
        }
        value
    }

    /// All classes, or `None` when any of them (or their cross-checks) failed.
    fn classes(&mut self, node: &Node) -> Option<Vec<Class>> {
        let Value::Seq(items) = &node.value else {
            self.wrong_type(node, "classes", "a list of classes");
            return None;
        };
        if items.is_empty() {
            self.error(node.position, PolicyErrorKind::NoClasses);
            return None;
        }
        let errors_before = self.errors.len();
        let mut placed: Vec<PlacedClass> = Vec::new();
        let mut first_ids: BTreeMap<String, u32> = BTreeMap::new();
        for (index, item) in items.iter().enumerate() {
            let Some(class) = self.class(item, index) else {
                continue;
            };
            if let Some(first_line) = first_ids.get(&class.class.id) {
                let kind = PolicyErrorKind::DuplicateClassId {
                    id: class.class.id.clone(),
                    first_line: *first_line,
                };
                self.error(class.id_position, kind);
                continue;
            }
            first_ids.insert(class.class.id.clone(), class.id_position.line);
            placed.push(class);
        }
        self.errors.extend(overlap_errors(&placed));
        (self.errors.len() == errors_before).then(|| placed.into_iter().map(|p| p.class).collect())
    }

    /// One class, `None` when it has any problem of its own (all of them reported).
    fn class(&mut self, node: &Node, index: usize) -> Option<PlacedClass> {
        let context = match peek_id(node) {
            Some(id) => format!("class `{}`", excerpt(id)),
            None => format!("classes[{index}]"),
        };
        let expected = "a mapping with id, bin, priority and match";
        let fields = self.fields(node, context.clone(), CLASS_KEYS, expected)?;
        let errors_before = self.errors.len();

        let id_node = self.required(&fields, "id");
        let id = id_node.and_then(|n| self.name(n, "class id"));
        if let (Some(id), Some(id_node)) = (&id, id_node) {
            if id.eq_ignore_ascii_case(UNKNOWN_CLASS) {
                self.error(id_node.position, PolicyErrorKind::ReservedClassId);
            }
        }
        // Messages about this class's boxes name it by id when it has a usable one.
        let label = id.clone().unwrap_or_else(|| format!("classes[{index}]"));

        let bin = self
            .required(&fields, "bin")
            .and_then(|n| self.name(n, "bin"));
        let priority = self
            .required(&fields, "priority")
            .and_then(|n| self.priority(n, &label));
        let description = match fields.get("description") {
            None => None,
            Some(node) => match node.as_str() {
                Some(text) => Some(text.to_owned()),
                None => {
                    self.wrong_type(node, format!("description of class `{label}`"), "a string");
                    None
                }
            },
        };
        let boxes = self
            .required(&fields, "match")
            .and_then(|n| self.boxes(n, &label));

        if self.errors.len() != errors_before {
            return None;
        }
        let ((boxes, box_positions), id_node) = (boxes?, id_node?);
        Some(PlacedClass {
            class: Class {
                id: id?,
                bin: bin?,
                priority: priority?,
                description,
                boxes,
            },
            id_position: id_node.position,
            box_positions,
        })
    }

    fn priority(&mut self, node: &Node, label: &str) -> Option<u32> {
        let value = match node.value {
            Value::Int(i) => u32::try_from(i).ok(),
            _ => None,
        };
        if value.is_none() {
            let what = format!("priority of class `{label}`");
            self.wrong_type(node, what, "a whole number from 0 to 4294967295");
        }
        value
    }

    fn boxes(&mut self, node: &Node, label: &str) -> Option<(Vec<FeatureBox>, Vec<Position>)> {
        let Value::Seq(items) = &node.value else {
            let what = format!("match of class `{label}`");
            self.wrong_type(
                node,
                what,
                "a list of boxes (`- feature: {min: .., max: ..}`)",
            );
            return None;
        };
        if items.is_empty() {
            let kind = PolicyErrorKind::EmptyMatch {
                class: label.to_owned(),
            };
            self.error(node.position, kind);
            return None;
        }
        let mut boxes = Vec::new();
        let mut positions = Vec::new();
        for (index, item) in items.iter().enumerate() {
            if let Some(feature_box) = self.feature_box(item, label, index) {
                boxes.push(feature_box);
                positions.push(item.position);
            }
        }
        (boxes.len() == items.len()).then_some((boxes, positions))
    }

    fn feature_box(&mut self, node: &Node, label: &str, index: usize) -> Option<FeatureBox> {
        let Value::Map(entries) = &node.value else {
            let what = format!("box {label}.match[{index}]");
            self.wrong_type(node, what, "a mapping of features to ranges");
            return None;
        };
        if entries.is_empty() {
            let kind = PolicyErrorKind::EmptyBox {
                class: label.to_owned(),
                index,
            };
            self.error(node.position, kind);
            return None;
        }
        let errors_before = self.errors.len();
        let mut ranges: BTreeMap<Feature, Range> = BTreeMap::new();
        let mut first_lines: BTreeMap<Feature, u32> = BTreeMap::new();
        for (key, value) in entries {
            let Some(name) = key.as_str() else {
                let what = format!("a key in box {label}.match[{index}]");
                self.wrong_type(key, what, "a feature name");
                continue;
            };
            let Some(feature) = Feature::from_name(name) else {
                let kind = PolicyErrorKind::UnknownFeature {
                    name: excerpt(name),
                    known: known_features_text(),
                };
                self.error(key.position, kind);
                continue;
            };
            if let Some(first_line) = first_lines.get(&feature) {
                let kind = PolicyErrorKind::DuplicateKey {
                    key: name.to_owned(),
                    first_line: *first_line,
                };
                self.error(key.position, kind);
                continue;
            }
            first_lines.insert(feature, key.position.line);
            if let Some(range) = self.range(key, value, feature) {
                ranges.insert(feature, range);
            }
        }
        (self.errors.len() == errors_before).then(|| FeatureBox::new_unchecked(ranges))
    }

    /// A range `{min, max}`; problems of the whole range point at the feature key.
    fn range(&mut self, key: &Node, node: &Node, feature: Feature) -> Option<Range> {
        let context = format!("range of {feature}");
        let fields = self.fields(
            node,
            context,
            RANGE_KEYS,
            "a mapping like `{min: 1, max: 2}`",
        )?;
        let errors_before = self.errors.len();
        let min = fields
            .get("min")
            .and_then(|n| self.bound(n, "min", feature));
        let max = fields
            .get("max")
            .and_then(|n| self.bound(n, "max", feature));
        if self.errors.len() != errors_before {
            return None;
        }
        match (min, max) {
            (None, None) => {
                self.error(key.position, PolicyErrorKind::EmptyRange { feature });
                None
            }
            (Some(min), Some(max)) if min > max => {
                let kind = PolicyErrorKind::InvertedRange { feature, min, max };
                self.error(key.position, kind);
                None
            }
            (min, max) => Some(Range::new_unchecked(min, max)),
        }
    }

    fn bound(&mut self, node: &Node, which: &'static str, feature: Feature) -> Option<f64> {
        let Some(value) = node.as_finite_f64() else {
            self.wrong_type(node, format!("{which} of {feature}"), "a finite number");
            return None;
        };
        let range = feature.bound_range();
        if !range.contains(&value) {
            let kind = PolicyErrorKind::BoundOutOfRange {
                feature,
                which,
                value,
                min: *range.start(),
                max: *range.end(),
            };
            self.error(node.position, kind);
            return None;
        }
        Some(value)
    }
}

/// The string value of the first `id` key of a mapping, to name the class in messages.
fn peek_id(node: &Node) -> Option<&str> {
    let Value::Map(entries) = &node.value else {
        return None;
    };
    let (_, id) = entries.iter().find(|(k, _)| k.as_str() == Some("id"))?;
    id.as_str().filter(|id| !id.is_empty())
}

fn known_features_text() -> String {
    let names: Vec<&str> = Feature::ALL.iter().map(|f| f.name()).collect();
    names.join(", ")
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::TestCaseError;
    use robots::text::fuzz::{any_text, check_clear, mutations_of};

    /// Two valid classes; line 8 holds the soft box, line 13 the hard box.
    const BASE: &str = "\
version: 1
reject_bin: reject
classes:
  - id: soft
    bin: soft_bin
    priority: 1
    match:
      - hc_k_pa: {min: 1000, max: 20000}
  - id: hard
    bin: hard_bin
    priority: 1
    match:
      - hc_k_pa: {min: 30000}
";

    fn with(line: usize, replacement: &str) -> String {
        let mut lines: Vec<&str> = BASE.lines().collect();
        lines[line - 1] = replacement;
        lines.join("\n") + "\n"
    }

    fn errors(text: &str) -> Vec<PolicyError> {
        Policy::from_yaml_str(text)
            .expect_err("policy should be rejected")
            .errors()
            .to_vec()
    }

    /// The only error of `text`, checked for its position.
    fn single(text: &str, line: u32, column: u32) -> PolicyErrorKind {
        let errors = errors(text);
        assert_eq!(errors.len(), 1, "expected one error, got {errors:#?}");
        assert_eq!(
            (errors[0].line(), errors[0].column()),
            (line, column),
            "{}",
            errors[0]
        );
        errors[0].kind.clone()
    }

    #[test]
    fn base_is_valid_and_accessors_report_it() {
        let policy = Policy::from_yaml_str(BASE).unwrap();
        assert_eq!(policy.version(), 1);
        assert_eq!(policy.reject_bin(), "reject");
        assert_eq!(policy.class_ids().collect::<Vec<_>>(), ["soft", "hard"]);
        assert_eq!(policy.bins(), ["soft_bin", "hard_bin", "reject"]);
        let soft = policy.class("soft").unwrap();
        assert_eq!(
            (soft.bin(), soft.priority(), soft.description()),
            ("soft_bin", 1, None)
        );
        let range = soft.boxes()[0].range(Feature::HcKPa).unwrap();
        assert_eq!((range.min(), range.max()), (Some(1000.0), Some(20000.0)));
    }

    #[test]
    fn made_for_and_decision_are_read_and_checked() {
        let text = BASE.to_owned()
            + "made_for:\n  speed_mm_s: 131.33\n  speed_changes:\n    \
               - {at_strain: 0.3, at_force_n: 30, speed_mm_s: 30}\ndecision: {sigmas: 4}\n";
        let policy = Policy::from_yaml_str(&text).unwrap();
        let made_for = policy.made_for().unwrap();
        let change = SpeedChange {
            at_strain: Some(0.3),
            at_force_n: Some(30.0),
            not_before_strain: None,
            speed_mm_s: 30.0,
        };
        let profile = SqueezeProfile::with_changes(&[change]).unwrap();
        assert!(made_for.is(131.33, &profile));
        assert!(!made_for.is(131.33, &SqueezeProfile::CONSTANT));
        assert!(!made_for.is(1.6, &profile));
        assert_eq!(
            made_for.to_string(),
            "131.33 mm/s, then 30 mm/s from strain 0.3 or 30 N"
        );
        let scaled = MadeFor {
            speed_mm_s: 30.0,
            profile: profile.scaled(30.0 / 131.33, &(1.6..=131.33)),
        };
        assert_eq!(
            scaled.to_string(),
            "30 mm/s, then 6.853 mm/s from strain 0.3 or 10.672 N",
            "at most three decimals"
        );
        assert_eq!(policy.decision(), Some(&Decision { sigmas: 4.0 }));
        assert_eq!(Policy::from_yaml_str(BASE).unwrap().decision(), None);

        let kind = single(&(BASE.to_owned() + "decision: {sigmas: -1}\n"), 14, 20);
        assert!(
            matches!(kind, PolicyErrorKind::WrongType { ref what, .. } if what == "decision.sigmas")
        );
        let found = errors(&(BASE.to_owned() + "made_for: {speed: 3}\n"));
        assert!(
            matches!(&found[1].kind, PolicyErrorKind::UnknownKey { key, .. } if key == "speed"),
            "{found:#?}"
        );
        assert!(matches!(
            &found[0].kind,
            PolicyErrorKind::MissingKey {
                key: "speed_mm_s",
                ..
            }
        ));
        let bad_change = "made_for: {speed_mm_s: 80, speed_changes: [{speed_mm_s: 20}]}\n";
        let errors = errors(&(BASE.to_owned() + bad_change));
        assert!(
            errors.iter().any(|e| e.to_string().contains("at_strain")),
            "{errors:#?}"
        );
    }

    #[test]
    fn classes_are_kept_in_priority_then_file_order() {
        let text = with(6, "    priority: 7").replace("    priority: 1\n", "    priority: 3\n");
        let policy = Policy::from_yaml_str(&text).unwrap();
        assert_eq!(policy.class_ids().collect::<Vec<_>>(), ["hard", "soft"]);
    }

    #[test]
    fn syntax_error() {
        let kind = single(&with(8, "      - hc_k_pa: {min: 1000, max: 20000"), 9, 7);
        assert!(matches!(kind, PolicyErrorKind::Syntax(_)), "{kind:?}");
    }

    #[test]
    fn unknown_keys_at_every_level() {
        let kind = single(&(BASE.to_owned() + "rejects: 3\n"), 14, 1);
        assert!(matches!(kind, PolicyErrorKind::UnknownKey { ref key, .. } if key == "rejects"));
        let kind = single(&with(6, "    priority: 1\n    priorty: 1"), 7, 5);
        assert!(matches!(kind, PolicyErrorKind::UnknownKey { ref key, .. } if key == "priorty"));
        let kind = single(&with(8, "      - hc_k_pa: {min: 1000, mx: 20000}"), 8, 30);
        assert!(matches!(kind, PolicyErrorKind::UnknownKey { ref key, .. } if key == "mx"));
    }

    #[test]
    fn unknown_feature() {
        let kind = single(&with(13, "      - hc_k: {min: 30000}"), 13, 9);
        assert!(matches!(kind, PolicyErrorKind::UnknownFeature { ref name, .. } if name == "hc_k"));
        assert!(kind.to_string().contains("hysteresis_energy_j"), "{kind}");
    }

    #[test]
    fn inverted_range_message_names_feature_and_bounds() {
        let errors = errors(&with(8, "      - hc_k_pa: {min: 30000, max: 20000}"));
        assert_eq!(errors.len(), 1, "{errors:#?}");
        assert_eq!(
            errors[0].to_string(),
            "line 8, column 9: inverted range for hc_k_pa: min 30000 > max 20000"
        );
        // A single value is a valid range.
        assert!(Policy::from_yaml_str(&with(8, "      - hc_k_pa: {min: 5000, max: 5000}")).is_ok());
    }

    #[test]
    fn empty_range_box_and_match() {
        let kind = single(&with(8, "      - hc_k_pa: {}"), 8, 9);
        assert_eq!(
            kind,
            PolicyErrorKind::EmptyRange {
                feature: Feature::HcKPa
            }
        );
        let kind = single(&with(8, "      - {}"), 8, 9);
        assert_eq!(
            kind,
            PolicyErrorKind::EmptyBox {
                class: "soft".into(),
                index: 0
            }
        );
        let text =
            with(7, "    match: []").replace("      - hc_k_pa: {min: 1000, max: 20000}\n", "");
        let kind = single(&text, 7, 12);
        assert_eq!(
            kind,
            PolicyErrorKind::EmptyMatch {
                class: "soft".into()
            }
        );
    }

    #[test]
    fn overlapping_ranges_at_equal_priority() {
        let kind = single(&with(13, "      - hc_k_pa: {min: 15000}"), 13, 9);
        let PolicyErrorKind::Overlap {
            class,
            index,
            other_class,
            other_index,
            other_line,
            priority,
            region,
        } = kind
        else {
            panic!("expected an overlap, got {kind:?}");
        };
        assert_eq!(
            (class.as_str(), index, other_class.as_str(), other_index),
            ("hard", 0, "soft", 0)
        );
        assert_eq!((other_line, priority), (8, 1));
        assert_eq!(
            region.to_string(),
            "both match where hc_k_pa in [15000, 20000]"
        );
    }

    #[test]
    fn touching_ranges_overlap_because_bounds_are_inclusive() {
        let kind = single(&with(13, "      - hc_k_pa: {min: 20000}"), 13, 9);
        assert!(
            kind.to_string().contains("hc_k_pa in [20000, 20000]"),
            "{kind}"
        );
    }

    #[test]
    fn boxes_sharing_no_feature_overlap() {
        let kind = single(&with(13, "      - hc_n: {min: 2}"), 13, 9);
        assert!(kind.to_string().contains("no feature in common"), "{kind}");
    }

    #[test]
    fn one_disjoint_shared_feature_separates_and_priority_allows_overlap() {
        // hc_n intersects but hc_k_pa does not: no overlap.
        let text = with(
            8,
            "      - {hc_k_pa: {min: 1000, max: 20000}, hc_n: {max: 3}}",
        )
        .replace(
            "      - hc_k_pa: {min: 30000}\n",
            "      - {hc_k_pa: {min: 30000}, hc_n: {min: 1}}\n",
        );
        assert!(Policy::from_yaml_str(&text).is_ok());
        // Same boxes as an overlap, but different priorities: allowed.
        let text = with(13, "      - hc_k_pa: {min: 15000}").replace(
            "    priority: 1\n    match:\n      - hc_k_pa: {min: 15",
            "    priority: 2\n    match:\n      - hc_k_pa: {min: 15",
        );
        assert!(Policy::from_yaml_str(&text).is_ok(), "{text}");
    }

    #[test]
    fn boxes_of_one_class_may_overlap() {
        let text = with(
            8,
            "      - hc_k_pa: {min: 1000, max: 20000}\n      - hc_k_pa: {min: 2000, max: 3000}",
        );
        assert!(Policy::from_yaml_str(&text).is_ok());
    }

    #[test]
    fn missing_bin_points_at_the_class() {
        let kind = single(&with(5, "    description: no bin here"), 4, 5);
        assert_eq!(
            kind,
            PolicyErrorKind::MissingKey {
                key: "bin",
                context: "class `soft`".into()
            }
        );
    }

    #[test]
    fn missing_priority_and_match() {
        let errors = errors(
            &with(6, "    #").replace("    match:\n      - hc_k_pa: {min: 1000, max: 20000}\n", ""),
        );
        let keys: Vec<_> = errors
            .iter()
            .map(|e| (e.line(), e.column(), e.kind.to_string()))
            .collect();
        assert_eq!(
            keys,
            [
                (4, 5, "missing `priority` in class `soft`".to_owned()),
                (4, 5, "missing `match` in class `soft`".to_owned())
            ]
        );
    }

    #[test]
    fn class_without_id_is_named_by_index() {
        let kind = single(&with(9, "  - description: no id"), 9, 5);
        assert_eq!(
            kind,
            PolicyErrorKind::MissingKey {
                key: "id",
                context: "classes[1]".into()
            }
        );
    }

    #[test]
    fn duplicate_and_reserved_ids() {
        let kind = single(&with(9, "  - id: soft"), 9, 9);
        assert_eq!(
            kind,
            PolicyErrorKind::DuplicateClassId {
                id: "soft".into(),
                first_line: 4
            }
        );
        let kind = single(&with(4, "  - id: unknown"), 4, 9);
        assert_eq!(kind, PolicyErrorKind::ReservedClassId);
        let kind = single(&with(4, "  - id: Unknown"), 4, 9);
        assert_eq!(kind, PolicyErrorKind::ReservedClassId);
    }

    #[test]
    fn invalid_names() {
        let kind = single(&with(5, "    bin: \"soft bin\""), 5, 10);
        assert!(
            matches!(kind, PolicyErrorKind::InvalidName { what: "bin", .. }),
            "{kind:?}"
        );
        let kind = single(&with(2, "reject_bin: \"\""), 2, 13);
        assert!(
            matches!(
                kind,
                PolicyErrorKind::InvalidName {
                    what: "reject_bin",
                    ..
                }
            ),
            "{kind:?}"
        );
        let kind = single(&with(4, "  - id: [a]"), 4, 9);
        assert!(
            matches!(kind, PolicyErrorKind::WrongType { .. }),
            "{kind:?}"
        );
    }

    #[test]
    fn version_missing_or_unsupported() {
        let kind = single(&with(1, "#"), 2, 1);
        assert_eq!(
            kind,
            PolicyErrorKind::MissingKey {
                key: "version",
                context: "the policy".into()
            }
        );
        // Another version stops the check: its schema may differ.
        let text = with(1, "version: 2").replace("id: soft", "id: unknown");
        let kind = single(&text, 1, 10);
        assert_eq!(
            kind,
            PolicyErrorKind::UnsupportedVersion {
                found: "the number 2".into()
            }
        );
        let kind = single(&with(1, "version: \"1\""), 1, 10);
        assert!(
            matches!(kind, PolicyErrorKind::UnsupportedVersion { .. }),
            "{kind:?}"
        );
    }

    #[test]
    fn wrong_types_of_values() {
        let kind = single(&with(6, "    priority: -1"), 6, 15);
        assert!(
            kind.to_string()
                .starts_with("priority of class `soft` must be a whole number"),
            "{kind}"
        );
        let kind = single(&with(6, "    priority: high"), 6, 15);
        assert!(
            kind.to_string().ends_with("found the string \"high\""),
            "{kind}"
        );
        let kind = single(&with(13, "      - hc_k_pa: {min: abc}"), 13, 24);
        assert!(
            kind.to_string()
                .starts_with("min of hc_k_pa must be a finite number"),
            "{kind}"
        );
        let kind = single(&with(13, "      - hc_k_pa: {min: .inf}"), 13, 24);
        assert!(kind.to_string().contains("finite"), "{kind}");
        let kind = single(&with(13, "      - hc_k_pa: 30000"), 13, 18);
        assert!(
            kind.to_string()
                .starts_with("range of hc_k_pa must be a mapping"),
            "{kind}"
        );
        let kind = single(&with(13, "      - [hc_k_pa]"), 13, 9);
        assert!(
            kind.to_string()
                .starts_with("box hard.match[0] must be a mapping"),
            "{kind}"
        );
        let kind = single(
            &with(12, "    match: {hc_k_pa: {min: 1}}")
                .replace("      - hc_k_pa: {min: 30000}\n", ""),
            12,
            12,
        );
        assert!(
            kind.to_string()
                .starts_with("match of class `hard` must be a list"),
            "{kind}"
        );
    }

    #[test]
    fn duplicate_keys() {
        let kind = single(&with(6, "    bin: again\n    priority: 1"), 6, 5);
        assert_eq!(
            kind,
            PolicyErrorKind::DuplicateKey {
                key: "bin".into(),
                first_line: 5
            }
        );
        let kind = single(
            &with(13, "      - {hc_k_pa: {min: 30000}, hc_k_pa: {min: 40000}}"),
            13,
            33,
        );
        assert_eq!(
            kind,
            PolicyErrorKind::DuplicateKey {
                key: "hc_k_pa".into(),
                first_line: 13
            }
        );
    }

    #[test]
    fn empty_documents_and_lists() {
        let kind = single("", 1, 1);
        assert!(
            kind.to_string().contains("found an empty document"),
            "{kind}"
        );
        let kind = single("version: 1\nreject_bin: r\nclasses: []\n", 3, 10);
        assert_eq!(kind, PolicyErrorKind::NoClasses);
        let kind = single("- 1\n", 1, 1);
        assert!(
            kind.to_string().starts_with("the policy must be a mapping"),
            "{kind}"
        );
    }

    #[test]
    fn all_errors_are_collected_sorted_and_printed_one_per_line() {
        let text = BASE
            .replace("reject_bin: reject", "reject_bin: reject\ncolour: red")
            .replace("id: soft", "id: unknown")
            .replace("{min: 1000, max: 20000}", "{min: 30000, max: 20000}")
            .replace("hc_k_pa: {min: 30000}", "hc_kk: {min: 30000}");
        let errors = Policy::from_yaml_str(&text).unwrap_err();
        assert_eq!(errors.len(), 4, "{errors}");
        let printed = errors.to_string();
        let lines: Vec<&str> = printed.lines().collect();
        assert_eq!(lines.len(), 4, "{printed}");
        assert!(
            lines[0].starts_with("line 3, column 1: unknown key `colour`"),
            "{printed}"
        );
        assert!(
            lines[1].starts_with("line 5, column 9: class id `unknown` is reserved"),
            "{printed}"
        );
        assert_eq!(
            lines[2],
            "line 9, column 9: inverted range for hc_k_pa: min 30000 > max 20000"
        );
        assert!(
            lines[3].starts_with("line 14, column 9: unknown feature `hc_kk`"),
            "{printed}"
        );
    }

    #[test]
    fn bounds_outside_what_a_feature_can_take_are_refused() {
        let kind = single(&with(8, "      - hc_k_pa: {min: 1000, max: 1e300}"), 8, 35);
        assert_eq!(
            kind,
            PolicyErrorKind::BoundOutOfRange {
                feature: Feature::HcKPa,
                which: "max",
                value: 1e300,
                min: 0.0,
                max: 1e12
            }
        );
        let kind = single(&with(13, "      - max_strain: {min: -0.5}"), 13, 27);
        assert!(kind.to_string().contains("[0, 1]"), "{kind}");
        let kind = single(&with(13, "      - hc_n: {min: 4294967296}"), 13, 21);
        assert!(
            matches!(kind, PolicyErrorKind::BoundOutOfRange { .. }),
            "{kind}"
        );
    }

    #[test]
    fn long_names_and_keys_are_quoted_as_excerpts() {
        // YAML keys stop at 1024 characters; values do not.
        let errors = errors(&format!("{BASE}{}: 1\n", "k".repeat(1000)));
        let printed = errors[0].to_string();
        assert!(
            printed.len() < 300 && printed.contains("unknown key"),
            "{printed}"
        );
        let long = "k".repeat(100_000);
        let errors = errors_of(&with(5, &format!("    bin: {long}")));
        assert!(
            errors.to_string().len() < 400,
            "{}",
            errors.to_string().len()
        );
        let kind = single(&with(5, &format!("    bin: {}", "b".repeat(65))), 5, 10);
        assert!(
            matches!(kind, PolicyErrorKind::InvalidName { .. }),
            "{kind}"
        );
    }

    fn errors_of(text: &str) -> PolicyErrors {
        Policy::from_yaml_str(text).expect_err("policy should be rejected")
    }

    /// A rejected policy has at least one error, each placed (line, column >= 1) and short.
    fn assert_clear(result: Result<Policy, PolicyErrors>) -> Result<(), TestCaseError> {
        if let Err(errors) = result {
            prop_assert!(!errors.is_empty());
            for e in errors.errors() {
                let place = (u64::from(e.line()), u64::from(e.column()));
                check_clear(Some(place), &e.kind.to_string())?;
            }
        }
        Ok(())
    }

    const SHIPPED: &str = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../policies/recycling.yaml"
    ));

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Arbitrary text never panics the validator; every error is placed and short.
        #[test]
        fn arbitrary_text_gives_clear_errors(text in any_text(300)) {
            assert_clear(Policy::from_yaml_str(&text))?;
            assert_clear(Policy::from_yaml_str(&format!("{BASE}{text}")))?;
        }

        /// The shipped policy with characters replaced, inserted or cut never panics it.
        #[test]
        fn mutated_policies_give_clear_errors(text in mutations_of(SHIPPED, 6)) {
            assert_clear(Policy::from_yaml_str(&text))?;
        }
    }
}
