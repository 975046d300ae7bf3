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
    #[error(
        "dropped samples: {gaps} of {intervals} sample intervals are longer than {ratio}x the \
         typical period (the first after sample {index})"
    )]
    DroppedSamples {
        index: usize,
        gaps: usize,
        intervals: usize,
        ratio: f64,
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
            | EstimateError::Saturated { index, .. }
            | EstimateError::DroppedSamples { index, .. } => Some(*index),
            _ => None,
        }
    }
}

/// Checks one sample: all fields finite, the effort below the device's full scale (a saturated
/// sensor says nothing about the force), time strictly after `previous_time_s` (if any).
#[inline]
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

/// An interval longer than this many typical (median) periods is a gap in the stream.
pub const GAP_RATIO: f64 = 1.5;
/// More gaps than this fraction of the intervals means the stream lost samples.
pub const MAX_GAP_FRACTION: f64 = 0.02;

/// Checks that a continuously sampled stream has not lost samples: devices that stream at a
/// fixed period (2F-85, FT300, calibrated force) may show an odd late sample, but more than
/// [`MAX_GAP_FRACTION`] of intervals above [`GAP_RATIO`] median periods means dropped samples.
/// The RG6 reports only when a threshold is reached, so its intervals are irregular by design.
pub fn check_sampling(samples: &[RawSample], device: Device) -> Result<(), EstimateError> {
    if !device.has_rate() || samples.len() < 3 {
        return Ok(());
    }
    let intervals: Vec<f64> = samples
        .windows(2)
        .map(|w| w[1].time_s - w[0].time_s)
        .collect();
    // The median is at least the shortest interval: when no interval is longer than
    // GAP_RATIO shortest ones, none is a gap, and the median need not be found.
    let (shortest, longest) = intervals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &dt| {
            (lo.min(dt), hi.max(dt))
        });
    if longest <= GAP_RATIO * shortest {
        return Ok(());
    }
    let mut sorted = intervals.clone();
    let middle = sorted.len() / 2;
    let median = *sorted.select_nth_unstable_by(middle, f64::total_cmp).1;
    let long = |dt: &f64| *dt > GAP_RATIO * median;
    let gaps = intervals.iter().filter(|dt| long(dt)).count();
    if gaps as f64 > MAX_GAP_FRACTION * intervals.len() as f64 {
        let index = intervals.iter().position(long).unwrap_or(0);
        return Err(EstimateError::DroppedSamples {
            index,
            gaps,
            intervals: intervals.len(),
            ratio: GAP_RATIO,
        });
    }
    Ok(())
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

    #[test]
    fn a_stream_that_lost_samples_is_refused_and_an_odd_late_one_is_not() {
        let times: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let stream = |keep: &dyn Fn(usize) -> bool| -> Vec<RawSample> {
            times
                .iter()
                .enumerate()
                .filter(|(i, _)| keep(*i))
                .map(|(_, t)| s(*t, 50.0, 0.0))
                .collect()
        };
        assert!(check_sampling(&stream(&|_| true), Device::Force).is_ok());
        // One sample missing: a late sample, not a lossy stream.
        assert!(check_sampling(&stream(&|i| i != 50), Device::Force).is_ok());
        // Every third sample from 30 on missing.
        let lossy = stream(&|i| i < 30 || i % 3 != 0);
        let e = check_sampling(&lossy, Device::Robotiq2F85).unwrap_err();
        assert!(
            matches!(e, EstimateError::DroppedSamples { index: 29, .. }),
            "{e}"
        );
        // The RG6 samples only at its thresholds: irregular intervals are normal.
        assert!(check_sampling(&lossy, Device::OnRobotRg6).is_ok());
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
