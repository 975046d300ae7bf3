//! Object lists: which objects the simulated conveyor delivers, in order.
//!
//! The YAML shape (`--objects FILE`, and the `objects:` of a scenario):
//! ```yaml
//! objects:
//!   - material: steel_can          # a name from config/materials.yaml
//!     expect: metal                # optional: the class the cell must give it
//!   - material:                    # or a material defined inline (robots::sim::material)
//!       name: yogurt_cup
//!       hunt_crossley: {k_pa: 18500, eta_pa_s: 1500, n: 3.0}
//!       thickness_mm: 70
//!     expect: plastic
//!     repeat: 5                    # optional, default 1
//!     bin: plastic                 # optional: the bin it must land in (scenarios check it)
//! ```
//! [`resolve`] expands repeats and looks names up in the library; the expected class becomes the
//! material's ground-truth class, which the simulator reports with each arrival.

use robots::sim::material::{Material, MaterialLibrary};
use serde::Deserialize;
use serde_saphyr::Spanned;

/// One entry of an object list.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    pub material: Spanned<MaterialRef>,
    #[serde(default)]
    pub expect: Option<Spanned<String>>,
    #[serde(default)]
    pub repeat: Option<Spanned<usize>>,
    /// Optional: the bin it must land in (scenarios check it; e.g. after a policy edit).
    #[serde(default)]
    pub bin: Option<Spanned<String>>,
}

/// A material by library name, or defined inline.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum MaterialRef {
    Name(String),
    Inline(Box<Material>),
}

/// A whole `--objects` file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectList {
    pub objects: Vec<ObjectEntry>,
}

/// An entry that cannot be resolved: line, column and what.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct ResolveError {
    pub line: u64,
    pub column: u64,
    pub message: String,
}

/// Expands repeats and resolves names; the expected class (when given) replaces the material's
/// ground-truth class. `classes`, when given, lists the ids an expectation may name (the
/// supervisor checks them; the driver, given an already checked list, passes `None`).
pub fn resolve(
    entries: &[ObjectEntry],
    library: &MaterialLibrary,
    classes: Option<&[String]>,
) -> Result<Vec<Material>, ResolveError> {
    let mut objects = Vec::new();
    for entry in entries {
        let at = |loc: &serde_saphyr::Location, message: String| ResolveError {
            line: loc.line(),
            column: loc.column(),
            message,
        };
        let mut material = match &entry.material.value {
            MaterialRef::Name(name) => library.get(name).cloned().ok_or_else(|| {
                at(
                    &entry.material.referenced,
                    format!("unknown material '{name}' (not in the material library)"),
                )
            })?,
            MaterialRef::Inline(material) => (**material).clone(),
        };
        if let Some(expect) = &entry.expect {
            if let Some(classes) = classes.filter(|c| !c.contains(&expect.value)) {
                return Err(at(
                    &expect.referenced,
                    format!(
                        "unknown class '{}' (known: {})",
                        expect.value,
                        classes.join(", ")
                    ),
                ));
            }
            material.class = Some(expect.value.clone());
        }
        let repeat = entry.repeat.as_ref().map_or(1, |r| r.value);
        if repeat == 0 {
            if let Some(r) = &entry.repeat {
                return Err(at(&r.referenced, "repeat must be at least 1".to_string()));
            }
        }
        objects.extend(std::iter::repeat_n(material, repeat));
    }
    Ok(objects)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const LIBRARY: &str = include_str!("../../../config/materials.yaml");

    fn classes() -> Vec<String> {
        ["paper", "plastic", "metal", "too_stiff", "unknown"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn names_inline_materials_and_repeats_resolve() {
        let text = "objects:\n  - material: steel_can\n    expect: metal\n  - material:\n      name: yogurt_cup\n      hunt_crossley: {k_pa: 18500, eta_pa_s: 1500, n: 3.0}\n      thickness_mm: 70\n    expect: plastic\n    repeat: 3\n";
        let list: ObjectList = serde_saphyr::from_str(text).unwrap();
        let library = MaterialLibrary::from_yaml_str(LIBRARY).unwrap();
        let objects = resolve(&list.objects, &library, Some(&classes())).unwrap();
        assert_eq!(objects.len(), 4);
        assert_eq!(objects[0].name, "steel_can");
        assert_eq!(objects[3].name, "yogurt_cup");
        assert_eq!(objects[3].class.as_deref(), Some("plastic"));
    }

    #[test]
    fn unknown_material_and_class_name_their_line() {
        let library = MaterialLibrary::from_yaml_str(LIBRARY).unwrap();
        let text = "objects:\n  - material: steel_can\n  - material: unobtainium\n";
        let list: ObjectList = serde_saphyr::from_str(text).unwrap();
        let err = resolve(&list.objects, &library, Some(&classes())).unwrap_err();
        assert_eq!(err.line, 3, "{err}");
        assert!(err.message.contains("unobtainium"), "{err}");

        let text = "objects:\n  - material: steel_can\n    expect: glass\n";
        let list: ObjectList = serde_saphyr::from_str(text).unwrap();
        let err = resolve(&list.objects, &library, Some(&classes())).unwrap_err();
        assert_eq!(err.line, 3, "{err}");
        assert!(err.message.contains("glass"), "{err}");
    }
}
