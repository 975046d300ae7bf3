//! The validated policy model: what a policy file means once it passed every check.
//!
//! - [`Policy`]: version, reject bin, and the classes in the order they are checked.
//! - [`Class`]: id, bin, priority, optional description, and its boxes (any box matches).
//!
//! Values are built only by [`Policy::from_yaml_str`] (see the `validate` module), so every
//! invariant of the file format holds. `Serialize` writes the same schema the file uses.

use super::range::FeatureBox;
use serde::Serialize;

/// The only policy file version this build reads.
pub const SUPPORTED_VERSION: u32 = 1;

/// The class an estimate gets when no class matches; reserved, no file may define it.
pub const UNKNOWN_CLASS: &str = "unknown";

/// One class: where its items go and which estimates belong to it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Class {
    pub(super) id: String,
    pub(super) bin: String,
    pub(super) priority: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) description: Option<String>,
    #[serde(rename = "match")]
    pub(super) boxes: Vec<FeatureBox>,
}

impl Class {
    /// Unique id (letters, digits, `_`, `-`; never `unknown`).
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The bin its items are dropped in.
    pub fn bin(&self) -> &str {
        &self.bin
    }

    /// Lower is checked first.
    pub fn priority(&self) -> u32 {
        self.priority
    }

    /// Free text for people (e.g. "PET and plastic, beverage cartons included").
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The boxes, in file order; the class matches when any of them does. Never empty.
    pub fn boxes(&self) -> &[FeatureBox] {
        &self.boxes
    }
}

/// A validated classification policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Policy {
    pub(super) version: u32,
    pub(super) reject_bin: String,
    pub(super) classes: Vec<Class>,
}

impl Policy {
    /// The file format version (always [`SUPPORTED_VERSION`]).
    pub fn version(&self) -> u32 {
        self.version
    }

    /// Where items of class [`UNKNOWN_CLASS`] go.
    pub fn reject_bin(&self) -> &str {
        &self.reject_bin
    }

    /// The classes in check order: ascending priority, file order among equal priorities.
    pub fn classes(&self) -> &[Class] {
        &self.classes
    }

    /// The class with this id.
    pub fn class(&self, id: &str) -> Option<&Class> {
        self.classes.iter().find(|c| c.id == id)
    }

    /// Class ids in check order.
    pub fn class_ids(&self) -> impl Iterator<Item = &str> {
        self.classes.iter().map(|c| c.id.as_str())
    }

    /// Every bin the policy can send an item to, the reject bin included, each once, in
    /// check order with the reject bin last (unless a class uses it too). The cell needs a
    /// place pose for each.
    pub fn bins(&self) -> Vec<&str> {
        let mut bins: Vec<&str> = Vec::new();
        let all = self.classes.iter().map(|c| c.bin.as_str());
        for bin in all.chain(std::iter::once(self.reject_bin.as_str())) {
            if !bins.contains(&bin) {
                bins.push(bin);
            }
        }
        bins
    }
}
