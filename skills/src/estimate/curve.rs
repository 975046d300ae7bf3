//! The stress-strain curve of one squeeze, from validated samples and a contact span.
//!
//! - [`Curve`]: per in-contact sample strain, stress (Pa) and, for devices with a rate, the
//!   strain rate (1/s); the contact, peak (maximum strain) and end indices; `L0` and the area.
//! - [`build_curve`]: strain `(L0 - w) / L0`, stress `F / A` (A in m²), strain rate `-(dw/dt) / L0`
//!   with `dw/dt = (SG d/di of w) / (SG d/di of t)` (Savitzky-Golay over the whole recording,
//!   so contact and release edges see the free-air neighbours).
//! - [`Curve::fit_set`]: the samples the viscoelastic fits use.
//!
//! The jaw reverses at the peak, where the rate jumps from `+v/L0` to `-v/L0`; any smoothing
//! window that straddles the reversal blurs it. The fits therefore leave out the samples within
//! half a window of the peak (`guard`).
//!
//! A squeeze whose compression changed speed ([`Curve::use_speed_segments`]: more than one
//! piece of [`super::segments::speed_segments`]) takes its rates from the pieces instead: each
//! sample the speed of its piece's straight line, the compression's and the release's pieces
//! found apart. The fits then leave out [`BREAK_GUARD`] samples on each side of every change
//! and of the peak (where a real device decelerates), and the compression alone tells `eta`
//! from `K` (the stress changes with the rate at the same strain).

use robots::device::RawSample;

use super::savgol::SavGol;
use super::segments::{speed_segments, MIN_RELATIVE_CHANGE};
use super::EstimateOptions;

/// Samples left out of the fits on each side of a speed change and of the peak, when the
/// rates come from the speed segments.
pub const BREAK_GUARD: usize = 2;
/// Largest standard error of a piece's speed, relative to it, for its samples to be fitted
/// (a short piece read in position counts, such as the first samples after the jaws slowed
/// down, has too uncertain a speed: its samples are left out).
pub const MAX_PIECE_SPEED_ERROR: f64 = 0.05;

/// Automatic Savitzky-Golay window: about a tenth of the compression samples, odd, in
/// `[AUTO_WINDOW_MIN, AUTO_WINDOW_MAX]`.
pub const AUTO_WINDOW_MIN: usize = 5;
pub const AUTO_WINDOW_MAX: usize = 31;

/// One squeeze's curve. Vectors are indexed from the contact sample (`0` = contact).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Absolute index of the contact sample.
    pub contact: usize,
    /// Absolute index of the first sample out of contact (or the sample count).
    pub end: usize,
    /// Index of the maximum-strain sample, relative to `contact`.
    pub peak: usize,
    pub l0_mm: f64,
    pub area_m2: f64,
    pub strain: Vec<f64>,
    pub stress_pa: Vec<f64>,
    pub rate_per_s: Option<Vec<f64>>,
    /// Samples on each side of the peak left out of the viscoelastic fits.
    pub guard: usize,
    /// Mean jaw closing speed over the compression (mm/s), for devices with a rate.
    pub compression_speed_mm_s: Option<f64>,
    /// Which samples' stress the readings pin down, where a quantised readout was rebuilt
    /// ([`super::dequantize`]); the viscoelastic fits use only those. `None`: all.
    pub pinned: Option<Vec<bool>>,
    /// Where the compression changed speed: the first sample (relative to `contact`) of each
    /// piece after the first ([`Curve::use_speed_segments`]); empty at one speed.
    pub breaks: Vec<usize>,
    /// With speed segments: for each sample, the piece it belongs to (compression pieces
    /// first, then the release's), `None` for a piece whose speed is too uncertain
    /// ([`MAX_PIECE_SPEED_ERROR`]); empty otherwise.
    pub pieces: Vec<Option<usize>>,
}

/// The samples of a viscoelastic fit: strain, stress and rate (if any), plus how many of them
/// are from compression and from release.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitSet {
    /// The samples' indices in the curve.
    pub indices: Vec<usize>,
    pub strain: Vec<f64>,
    pub stress_pa: Vec<f64>,
    pub rate_per_s: Option<Vec<f64>>,
    pub compression: usize,
    pub release: usize,
    /// With speed segments, how many pieces (each at its own speed) the samples come from.
    pub pieces: usize,
}

/// Builds the curve of `samples[contact..end]` (`forces_n` calibrated, same length as
/// `samples`).
pub fn build_curve(
    samples: &[RawSample],
    forces_n: &[f64],
    contact: usize,
    end: usize,
    opts: &EstimateOptions,
) -> Curve {
    let contact_width_mm = samples[contact].width_mm;
    let l0_mm = opts.thickness_mm.unwrap_or(contact_width_mm);
    let area_m2 = opts.contact_area_mm2() * 1e-6;
    let strain = strains(&samples[contact..end], l0_mm);
    let stress_pa = stresses_pa(&forces_n[contact..end], area_m2);
    // First maximum of strain.
    let peak = strain
        .iter()
        .enumerate()
        .fold(0, |best, (i, &e)| if e > strain[best] { i } else { best });
    let rate = if opts.device.has_rate() {
        width_rate(samples, contact..end, peak + 1, opts)
    } else {
        None
    };
    let (rate_per_s, guard, compression_speed_mm_s) = match rate {
        Some((dw_dt, window)) => {
            let per_l0 = 1.0 / l0_mm;
            let rate: Vec<f64> = dw_dt.iter().map(|d| -d * per_l0).collect();
            let speed = -dw_dt[..=peak].iter().sum::<f64>() / (peak + 1) as f64;
            (Some(rate), window / 2, Some(speed))
        }
        None => (None, 0, None),
    };
    Curve {
        contact,
        end,
        peak,
        l0_mm,
        area_m2,
        strain,
        stress_pa,
        rate_per_s,
        guard,
        compression_speed_mm_s,
        pinned: None,
        breaks: Vec::new(),
        pieces: Vec::new(),
    }
}

/// The strain `(L0 - w) / L0` at the jaw gap `width_mm`, as `(L0 - w) * (1 / L0)`: over a
/// squeeze the compiler hoists the one division out of the loop.
#[inline]
pub fn strain_at(l0_mm: f64, width_mm: f64) -> f64 {
    (l0_mm - width_mm) * (1.0 / l0_mm)
}

/// The strain ([`strain_at`]) of each sample.
pub fn strains(samples: &[RawSample], l0_mm: f64) -> Vec<f64> {
    samples
        .iter()
        .map(|s| strain_at(l0_mm, s.width_mm))
        .collect()
}

/// The stress `F / A` (Pa) of each force (N) on the area `area_m2`, as `F * (1 / A)`.
pub fn stresses_pa(forces_n: &[f64], area_m2: f64) -> Vec<f64> {
    let per_area = 1.0 / area_m2;
    forces_n.iter().map(|f| f * per_area).collect()
}

/// The Savitzky-Golay window for this squeeze (see [`AUTO_WINDOW_MIN`]), clamped to the
/// recording length; `None` if no window above the order fits.
pub fn savgol_window(
    opts: &EstimateOptions,
    compression_samples: usize,
    total_samples: usize,
) -> Option<usize> {
    let wanted = opts.savgol_window.unwrap_or_else(|| {
        let tenth = compression_samples / 10;
        (tenth | 1).clamp(AUTO_WINDOW_MIN, AUTO_WINDOW_MAX)
    });
    let longest_odd = if total_samples % 2 == 1 {
        total_samples
    } else {
        total_samples.saturating_sub(1)
    };
    let window = wanted.min(longest_odd);
    (window > opts.savgol_order).then_some(window)
}

/// `dw/dt` (mm/s) at the samples of `range` by the SG chain rule (the windows reach into the
/// whole recording), and the window used.
fn width_rate(
    samples: &[RawSample],
    range: std::ops::Range<usize>,
    compression_samples: usize,
    opts: &EstimateOptions,
) -> Option<(Vec<f64>, usize)> {
    let window = savgol_window(opts, compression_samples, samples.len())?;
    let filter = SavGol::new(window, opts.savgol_order, 1).ok()?;
    let widths: Vec<f64> = samples.iter().map(|s| s.width_mm).collect();
    let times: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
    let mut dw_di = vec![0.0; range.len()];
    let mut dt_di = vec![0.0; range.len()];
    filter.apply_range(&widths, range.start, &mut dw_di).ok()?;
    filter.apply_range(&times, range.start, &mut dt_di).ok()?;
    if dt_di.iter().any(|d| *d <= 0.0) {
        return None;
    }
    Some((
        dw_di.iter().zip(&dt_di).map(|(w, t)| w / t).collect(),
        window,
    ))
}

impl Curve {
    /// If the compression (contact through peak of `samples`, the whole recording) changed
    /// speed, takes the rates from the speed segments (module doc) and returns `true`;
    /// otherwise leaves the curve as it is. `resolution_noise_mm`: the width noise of a device
    /// that reads in counts (0 for others). Needs a rate (devices without one: `false`).
    pub fn use_speed_segments(&mut self, samples: &[RawSample], resolution_noise_mm: f64) -> bool {
        if self.rate_per_s.is_none() {
            return false;
        }
        // The pieces reach into the free air before contact and after the release (the jaws
        // move at the same speed there): the first and last pieces in contact are longer, and
        // their speeds better known.
        let times: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
        let widths: Vec<f64> = samples.iter().map(|s| s.width_mm).collect();
        let peak = self.contact + self.peak;
        let compression = speed_segments(&times[..=peak], &widths[..=peak], resolution_noise_mm);
        let breaks: Vec<usize> = compression
            .iter()
            .skip(1)
            .filter(|s| s.start > self.contact)
            .map(|s| s.start - self.contact)
            .collect();
        // At least two pieces in contact at clearly different, well-known speeds (else this is
        // a constant-speed squeeze, perhaps with its acceleration ramps).
        let speeds: Vec<f64> = compression
            .iter()
            .filter(|s| s.end > self.contact + 1 && s.speed_known_to(MAX_PIECE_SPEED_ERROR))
            .map(|s| s.width_rate_mm_s.abs())
            .collect();
        let (slowest, fastest) = speeds
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        if breaks.is_empty() || fastest - slowest < MIN_RELATIVE_CHANGE * fastest {
            return false;
        }
        // The release from the peak on (the peak is the corner of both lines).
        let release = speed_segments(&times[peak..], &widths[peak..], resolution_noise_mm);
        let per_l0 = 1.0 / self.l0_mm;
        let len = self.end - self.contact;
        let mut rate = vec![0.0; len];
        let mut pieces = vec![None; len];
        let known = |seg: &super::segments::Segment, index: usize| {
            seg.speed_known_to(MAX_PIECE_SPEED_ERROR).then_some(index)
        };
        // Piece `seg` (absolute indices `seg.start + offset..`) onto the in-contact samples.
        let mut place = |seg: &super::segments::Segment, offset: usize, index: usize| {
            let start = (seg.start + offset).max(self.contact) - self.contact;
            let end = (seg.end + offset)
                .min(self.end)
                .saturating_sub(self.contact);
            if start < end {
                rate[start..end].fill(-seg.width_rate_mm_s * per_l0);
                pieces[start..end].fill(known(seg, index));
            }
        };
        for (index, seg) in compression.iter().enumerate() {
            place(seg, 0, index);
        }
        for (index, seg) in release.iter().enumerate() {
            // The peak itself stays the compression's.
            let seg = super::segments::Segment {
                start: seg.start.max(1),
                ..*seg
            };
            place(&seg, peak, compression.len() + index);
        }
        self.rate_per_s = Some(rate);
        self.pieces = pieces;
        self.breaks = breaks;
        self.guard = BREAK_GUARD;
        true
    }

    /// Strain and stress of the compression (contact through peak).
    pub fn compression(&self) -> (&[f64], &[f64]) {
        (&self.strain[..=self.peak], &self.stress_pa[..=self.peak])
    }

    /// Number of release samples (after the peak, still in contact).
    pub fn release_samples(&self) -> usize {
        self.strain.len() - self.peak - 1
    }

    /// The viscoelastic fit samples: in contact, strain > 0, pinned (if [`Curve::pinned`] says),
    /// and (with a rate) farther than `guard` samples from the peak and from every speed change.
    pub fn fit_set(&self) -> FitSet {
        let mut kept: Vec<usize> = (0..self.strain.len())
            .filter(|&i| {
                let unpinned = self.pinned.as_ref().is_some_and(|p| !p[i]);
                let near_peak = self.rate_per_s.is_some() && i.abs_diff(self.peak) <= self.guard;
                // A change's first sample `b` already moves at the new speed: `b - 1` and `b`
                // are the corner.
                let near_break = self
                    .breaks
                    .iter()
                    .any(|&b| i + self.guard >= b && i < b + self.guard);
                let unknown_speed = !self.pieces.is_empty() && self.pieces[i].is_none();
                self.strain[i] > 0.0 && !unpinned && !near_peak && !near_break && !unknown_speed
            })
            .collect();
        let compression = kept.partition_point(|&i| i <= self.peak);
        // With speed segments the compression alone tells eta from K. A release that keeps
        // fewer than MIN_FIT_SAMPLES samples is the object coming off the jaws (contact lost
        // within a few samples), not a curve: one such sample, at the opposite rate, pulled K
        // 29 % off on a generated item.
        if !self.pieces.is_empty() && kept.len() - compression < super::MIN_FIT_SAMPLES {
            kept.truncate(compression);
        }
        let pick = |xs: &[f64]| kept.iter().map(|&i| xs[i]).collect();
        let mut used: Vec<usize> = kept.iter().filter_map(|&i| *self.pieces.get(i)?).collect();
        used.dedup();
        FitSet {
            pieces: used.len(),
            strain: pick(&self.strain),
            stress_pa: pick(&self.stress_pa),
            rate_per_s: self.rate_per_s.as_deref().map(pick),
            compression,
            release: kept.len() - compression,
            indices: kept,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use robots::device::Device;

    fn opts() -> EstimateOptions {
        EstimateOptions {
            thickness_mm: Some(40.0),
            contact_area_mm2: Some(1000.0),
            ..EstimateOptions::new(Device::Force)
        }
    }

    #[test]
    fn strain_stress_and_chain_rule_rate_with_non_uniform_time() {
        // Time stamps drift quadratically (the sampling period grows by 10 % over the file);
        // the gap closes at 2 mm/s, so w is quadratic in the index and the SG chain rule is exact.
        let n = 200;
        let samples: Vec<RawSample> = (0..n)
            .map(|i| {
                let i = i as f64;
                let t = 0.02 * i + 1e-5 * i * i;
                RawSample {
                    time_s: t,
                    width_mm: 45.0 - 2.0 * t,
                    effort: 0.0,
                }
            })
            .collect();
        let forces: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let curve = build_curve(&samples, &forces, 10, n, &opts());
        assert_eq!(curve.peak, n - 11, "maximum strain at the last sample");
        assert!((curve.strain[0] - (40.0 - samples[10].width_mm) / 40.0).abs() < 1e-15);
        assert!((curve.stress_pa[5] - forces[15] / 1e-3).abs() < 1e-9);
        for r in curve.rate_per_s.as_ref().unwrap() {
            assert!((r - 2.0 / 40.0).abs() < 1e-9, "{r}");
        }
        assert!((curve.compression_speed_mm_s.unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(curve.release_samples(), 0);
    }

    #[test]
    fn fit_set_skips_the_reversal_and_non_positive_strain() {
        let mut samples = vec![];
        for i in 0..=100 {
            let closed = if i <= 50 { i } else { 100 - i } as f64 * 0.2;
            samples.push(RawSample {
                time_s: i as f64 * 0.1,
                width_mm: 41.0 - closed,
                effort: 0.0,
            });
        }
        let forces = vec![1.0; samples.len()];
        let curve = build_curve(&samples, &forces, 0, samples.len(), &opts());
        assert_eq!(curve.peak, 50);
        // 51 compression samples / 10 -> auto window 5 -> guard 2.
        assert_eq!(curve.guard, 2);
        let set = curve.fit_set();
        // Strain > 0 means width < 40 mm: samples 6..=94; minus 48..=52 around the peak.
        assert_eq!(set.compression, 42);
        assert_eq!(set.release, 42);
        assert!(set.strain.iter().all(|&e| e > 0.0));
        assert_eq!(set.rate_per_s.unwrap().len(), 84);
    }

    #[test]
    fn windows_are_odd_clamped_and_above_the_order() {
        let o = opts();
        assert_eq!(savgol_window(&o, 500, 1000), Some(AUTO_WINDOW_MAX));
        assert_eq!(savgol_window(&o, 100, 1000), Some(11));
        assert_eq!(savgol_window(&o, 20, 1000), Some(AUTO_WINDOW_MIN));
        let fixed = EstimateOptions {
            savgol_window: Some(51),
            ..o
        };
        assert_eq!(savgol_window(&fixed, 500, 40), Some(39));
        let high = EstimateOptions {
            savgol_order: 4,
            savgol_window: Some(5),
            ..fixed
        };
        assert_eq!(savgol_window(&high, 500, 4), None);
    }
}
