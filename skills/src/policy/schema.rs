//! The validated policy model: what a policy file means once it passed every check.
//!
//! - [`Policy`]: version, reject bin, and the classes in the order they are checked.
//! - [`Class`]: id, bin, priority, optional description, and its boxes (any box matches).
//!
//! Values are built only by [`Policy::from_yaml_str`] (see the `validate` module), so every
//! invariant of the file format holds. `Serialize` writes the same schema the file uses.

use super::range::FeatureBox;
use robots::device::{SpeedChange, SqueezeProfile};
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

/// The squeeze a policy's ranges were derived with (YAML `made_for:`): its closing speed and
/// speed changes. The estimate's features that the model makes speed-independent (K, eta, n)
/// hold at other squeezes too, the others (linear modulus, forces, energies) do not; a cell
/// whose squeeze differs is warned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MadeFor {
    pub speed_mm_s: f64,
    pub profile: SqueezeProfile,
}

impl MadeFor {
    /// Whether a squeeze at `speed_mm_s` with `profile` is this one (speeds and strains within
    /// 1e-6 relative, forces within 1e-6 N).
    pub fn is(&self, speed_mm_s: f64, profile: &SqueezeProfile) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0);
        let same = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => close(a, b),
            (None, None) => true,
            _ => false,
        };
        let changes = |p: &SqueezeProfile| p.changes().collect::<Vec<SpeedChange>>();
        let (mine, theirs) = (changes(&self.profile), changes(profile));
        close(self.speed_mm_s, speed_mm_s)
            && mine.len() == theirs.len()
            && mine.iter().zip(&theirs).all(|(a, b)| {
                close(a.speed_mm_s, b.speed_mm_s)
                    && same(a.at_strain, b.at_strain)
                    && same(a.at_force_n, b.at_force_n)
                    && same(a.not_before_strain, b.not_before_strain)
            })
    }
}

impl std::fmt::Display for MadeFor {
    /// `131.33 mm/s, then 30 mm/s from strain 0.3 or 30 N` (at most three decimals).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} mm/s", short(self.speed_mm_s))?;
        for c in self.profile.changes() {
            write!(f, ", then {} mm/s from", short(c.speed_mm_s))?;
            match (c.at_strain, c.at_force_n) {
                (Some(e), Some(n)) => write!(f, " strain {} or {} N", short(e), short(n))?,
                (Some(e), None) => write!(f, " strain {}", short(e))?,
                (None, Some(n)) => write!(f, " {} N", short(n))?,
                (None, None) => {}
            }
            if let Some(e) = c.not_before_strain {
                write!(f, " (not before strain {})", short(e))?;
            }
        }
        Ok(())
    }
}

/// `x` with at most three decimals and no trailing zeros (`9.137`, `40`).
fn short(x: f64) -> String {
    let text = format!("{x:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// How sure a decision during a squeeze must be (YAML `decision:`): the estimate's interval is
/// the estimate plus and minus `sigmas` standard errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Decision {
    pub sigmas: f64,
}

/// A validated classification policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Policy {
    pub(super) version: u32,
    pub(super) reject_bin: String,
    pub(super) classes: Vec<Class>,
    #[serde(skip)]
    pub(super) made_for: Option<MadeFor>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) decision: Option<Decision>,
}

impl Policy {
    /// The file format version (always [`SUPPORTED_VERSION`]).
    pub fn version(&self) -> u32 {
        self.version
    }

    /// The squeeze the ranges were derived with, if the file says.
    pub fn made_for(&self) -> Option<&MadeFor> {
        self.made_for.as_ref()
    }

    /// How sure a decision during a squeeze must be; `None`: the policy asks for none (the
    /// squeeze runs to its end).
    pub fn decision(&self) -> Option<&Decision> {
        self.decision.as_ref()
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
