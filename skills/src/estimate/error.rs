//! Why a recording cannot be estimated, and the per-sample checks that find out.
//!
//! - [`EstimateError`]: unusable recording (too few samples, non-finite value, time not strictly
//!   increasing, no contact) or an invalid option; sample errors carry the 0-based index
//!   (the CSV line is `index + 2`).
//! - [`check_sample`]: the check every sample passes, shared by the batch and online paths.

use robots::device::{Device, RawSample};

/// Fewest samples a recording must have to be estimated.
pub const MIN_SAMPLES: usize = 10;

/// An unusable recording or option set. Parts of the estimate that the data cannot support are
/// `None` in the estimate instead; this error is for recordings that give no estimate at all.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error("too few samples: {count} (need at least {min})")]
    TooFewSamples { count: usize, min: usize },
    #[error("sample {index}: {field} is not finite ({value})")]
    NonFinite {
        index: usize,
        field: &'static str,
        value: f64,
    },
    #[error(
        "sample {index}: time {time_s} s does not increase (previous sample at {previous_s} s)"
    )]
    NonMonotonicTime {
        index: usize,
        time_s: f64,
        previous_s: f64,
    },
    #[error(
        "sample {index}: effort {value} is at the sensor's full scale {full_scale} (saturated)"
    )]
    Saturated {
        index: usize,
        value: f64,
        full_scale: f64,
    },
    #[error("no contact: the force never rose clearly above the free-air baseline")]
    NoContact,
    #[error("invalid option {name}: {reason}")]
    InvalidOption { name: &'static str, reason: String },
}

impl EstimateError {
    /// The 0-based index of the offending sample, for errors about one sample.
    pub fn sample_index(&self) -> Option<usize> {
        match self {
            EstimateError::NonFinite { index, .. }
            | EstimateError::NonMonotonicTime { index, .. }
            | EstimateError::Saturated { index, .. } => Some(*index),
            _ => None,
        }
    }
}

/// Checks one sample: all fields finite, the effort below the device's full scale (a saturated
/// sensor says nothing about the force), time strictly after `previous_time_s` (if any).
pub fn check_sample(
    index: usize,
    sample: &RawSample,
    previous_time_s: Option<f64>,
    device: Device,
) -> Result<(), EstimateError> {
    for (field, value) in [
        ("time_s", sample.time_s),
        ("width_mm", sample.width_mm),
        ("effort", sample.effort),
    ] {
        if !value.is_finite() {
            return Err(EstimateError::NonFinite {
                index,
                field,
                value,
            });
        }
    }
    if let Some(full_scale) = device.effort_full_scale() {
        if sample.effort.abs() >= full_scale {
            return Err(EstimateError::Saturated {
                index,
                value: sample.effort,
                full_scale,
            });
        }
    }
    match previous_time_s {
        Some(previous_s) if sample.time_s <= previous_s => Err(EstimateError::NonMonotonicTime {
            index,
            time_s: sample.time_s,
            previous_s,
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn a_reading_at_full_scale_is_saturated() {
        let e = check_sample(5, &s(0.1, 50.0, 1.0), None, Device::Robotiq2F85).unwrap_err();
        assert_eq!(e.sample_index(), Some(5));
        assert!(e.to_string().contains("saturated"), "{e}");
        assert!(check_sample(5, &s(0.1, 50.0, 0.99), None, Device::Robotiq2F85).is_ok());
        assert!(check_sample(5, &s(0.1, 50.0, 1.0), None, Device::Force).is_ok());
    }

    fn s(time_s: f64, width_mm: f64, effort: f64) -> RawSample {
        RawSample {
            time_s,
            width_mm,
            effort,
        }
    }

    #[test]
    fn sample_checks_name_field_and_index() {
        assert!(check_sample(0, &s(0.0, 50.0, 0.0), None, Device::Force).is_ok());
        assert!(check_sample(1, &s(0.1, 50.0, 0.0), Some(0.0), Device::Force).is_ok());
        let e = check_sample(7, &s(0.1, f64::NAN, 0.0), Some(0.0), Device::Force).unwrap_err();
        assert!(matches!(
            e,
            EstimateError::NonFinite {
                index: 7,
                field: "width_mm",
                ..
            }
        ));
        assert_eq!(e.sample_index(), Some(7));
        let e = check_sample(3, &s(0.1, 50.0, f64::INFINITY), None, Device::Force).unwrap_err();
        assert!(matches!(
            e,
            EstimateError::NonFinite {
                field: "effort",
                ..
            }
        ));
        let e = check_sample(4, &s(0.1, 50.0, 0.0), Some(0.1), Device::Force).unwrap_err();
        assert!(matches!(
            e,
            EstimateError::NonMonotonicTime { index: 4, .. }
        ));
        assert_eq!(EstimateError::NoContact.sample_index(), None);
    }
}
