//! Contact detection: where the squeeze starts and where the jaws lose the object.
//!
//! - [`ContactTracker`]: an incremental detector fed one force at a time, shared by the batch
//!   and the online estimator so both find the same contact.
//! - [`ContactSpan`]: the in-contact samples `[contact, end)` and the threshold used.
//!
//! The rule: the free-air baseline is the mean and standard deviation of the first
//! [`BASELINE_MAX_SAMPLES`] samples that were not above the threshold of their time; contact can
//! be declared once it holds [`BASELINE_MIN_SAMPLES`]. Freezing it keeps a slowly rising force
//! (a soft item, a large exponent `n`) from being absorbed into the baseline. The threshold is
//! `mean + max(CONTACT_SIGMAS * std, CONTACT_FLOOR_N)`; the floor covers quantised readouts
//! (a 2F-85 at rest reads a constant current, so its spread is zero). Contact is the first
//! sample of [`CONFIRM_SAMPLES`] consecutive samples above the threshold (the threshold is frozen
//! at the first of them), so a single noise spike is not a contact. Contact is lost at the first
//! sample of [`CONFIRM_SAMPLES`] consecutive samples at or below that threshold, or of a shorter
//! such run that reaches the end of the recording; a run is confirmed only while the jaws are
//! opening (the gap at least [`OPENING_MM`] above its smallest value since contact). During the
//! compression a slowly rising, quantised force (a large `n` read through the 2F-85's 10 mA
//! current counts) falls back to the baseline between counts, and those dips are not a release.
//!
//! The OnRobot RG6 reports a sample only when its force threshold is reached, so every RG6
//! sample is in contact: contact is sample 0 and is never lost.

/// Fewest free-air samples before a contact can be declared.
pub const BASELINE_MIN_SAMPLES: usize = 5;
/// Samples after which the baseline is frozen.
pub const BASELINE_MAX_SAMPLES: usize = 20;
/// Consecutive samples that confirm a contact or its loss.
pub const CONFIRM_SAMPLES: usize = 3;
/// Threshold above the baseline mean, in baseline standard deviations.
pub const CONTACT_SIGMAS: f64 = 4.0;
/// Smallest threshold above the baseline mean (N).
pub const CONTACT_FLOOR_N: f64 = 0.1;
/// How far the gap must have reopened above its smallest value for a loss of contact to count
/// (mm; above the 2F-85's 0.33 mm position counts and the width noise).
pub const OPENING_MM: f64 = 1.0;

/// The samples in contact: indices `contact..end` (0-based, `end` exclusive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSpan {
    pub contact: usize,
    pub end: usize,
    /// The force threshold (N) that marked contact; `None` for devices always in contact.
    pub threshold_n: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum State {
    /// Looking for contact; `run` = (first index, frozen threshold, length) of a run above it.
    FreeAir { run: Option<(usize, f64, usize)> },
    /// In contact since `contact`; `below` = (first index, length) of a run at or below;
    /// `min_width_mm` the smallest gap since contact.
    InContact {
        contact: usize,
        threshold_n: Option<f64>,
        below: Option<(usize, usize)>,
        min_width_mm: f64,
    },
    /// Contact lost at `end`.
    Lost {
        contact: usize,
        end: usize,
        threshold_n: Option<f64>,
    },
}

/// Incremental contact detector (see the module doc for the rule).
#[derive(Clone, Debug, PartialEq)]
pub struct ContactTracker {
    pushed: usize,
    // Welford baseline statistics over the free-air samples.
    baseline_count: usize,
    baseline_mean: f64,
    baseline_m2: f64,
    state: State,
}

/// What a push revealed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactEvent {
    /// Contact confirmed; it started at `contact` (at or before the sample just pushed).
    Contact { contact: usize },
    /// Contact loss confirmed; the first sample out of contact is `end`.
    Lost { end: usize },
}

impl ContactTracker {
    /// A detector; `always_in_contact` for devices that sample only in contact (RG6).
    pub fn new(always_in_contact: bool) -> Self {
        let state = if always_in_contact {
            State::InContact {
                contact: 0,
                threshold_n: None,
                below: None,
                min_width_mm: f64::INFINITY,
            }
        } else {
            State::FreeAir { run: None }
        };
        Self {
            pushed: 0,
            baseline_count: 0,
            baseline_mean: 0.0,
            baseline_m2: 0.0,
            state,
        }
    }

    /// Feeds the next sample's force (N) and jaw gap (mm).
    pub fn push(&mut self, force_n: f64, width_mm: f64) -> Option<ContactEvent> {
        let index = self.pushed;
        self.pushed += 1;
        match self.state {
            State::FreeAir { run } => {
                let threshold = self.threshold_n();
                // Samples above the threshold (spikes, a starting contact) stay out of the baseline.
                if self.baseline_count < BASELINE_MAX_SAMPLES
                    && threshold.is_none_or(|thr| force_n <= thr)
                {
                    self.add_to_baseline(force_n);
                }
                let run = match (run, threshold) {
                    (Some((start, thr, len)), _) if force_n > thr => Some((start, thr, len + 1)),
                    (_, Some(thr)) if force_n > thr => Some((index, thr, 1)),
                    _ => None,
                };
                match run {
                    Some((start, thr, len)) if len >= CONFIRM_SAMPLES => {
                        self.state = State::InContact {
                            contact: start,
                            threshold_n: Some(thr),
                            below: None,
                            min_width_mm: width_mm,
                        };
                        Some(ContactEvent::Contact { contact: start })
                    }
                    _ => {
                        self.state = State::FreeAir { run };
                        None
                    }
                }
            }
            State::InContact {
                contact,
                threshold_n: Some(thr),
                below,
                min_width_mm,
            } => {
                let min_width_mm = min_width_mm.min(width_mm);
                let opening = width_mm >= min_width_mm + OPENING_MM;
                let below = if force_n <= thr {
                    let (start, len) = below.unwrap_or((index, 0));
                    Some((start, len + 1))
                } else {
                    None
                };
                match below {
                    Some((start, len)) if len >= CONFIRM_SAMPLES && opening => {
                        self.state = State::Lost {
                            contact,
                            end: start,
                            threshold_n: Some(thr),
                        };
                        Some(ContactEvent::Lost { end: start })
                    }
                    _ => {
                        self.state = State::InContact {
                            contact,
                            threshold_n: Some(thr),
                            below,
                            min_width_mm,
                        };
                        None
                    }
                }
            }
            State::InContact {
                threshold_n: None, ..
            }
            | State::Lost { .. } => None,
        }
    }

    /// The current contact threshold (N) for the next free-air sample, once the baseline has
    /// enough samples.
    fn threshold_n(&self) -> Option<f64> {
        if self.baseline_count < BASELINE_MIN_SAMPLES {
            return None;
        }
        let std = (self.baseline_m2 / (self.baseline_count - 1) as f64).sqrt();
        Some(self.baseline_mean + (CONTACT_SIGMAS * std).max(CONTACT_FLOOR_N))
    }

    fn add_to_baseline(&mut self, force_n: f64) {
        self.baseline_count += 1;
        let delta = force_n - self.baseline_mean;
        self.baseline_mean += delta / self.baseline_count as f64;
        self.baseline_m2 += delta * (force_n - self.baseline_mean);
    }

    /// Index of the contact sample, once confirmed.
    pub fn contact(&self) -> Option<usize> {
        match self.state {
            State::FreeAir { .. } => None,
            State::InContact { contact, .. } | State::Lost { contact, .. } => Some(contact),
        }
    }

    /// Whether contact has been confirmed lost.
    pub fn is_lost(&self) -> bool {
        matches!(self.state, State::Lost { .. })
    }

    /// The in-contact span of everything pushed so far, treating the end of the data as the end
    /// of the recording (a pending run below the threshold ends the contact). `None` without a
    /// confirmed contact.
    pub fn span(&self) -> Option<ContactSpan> {
        match self.state {
            State::FreeAir { .. } => None,
            State::InContact {
                contact,
                threshold_n,
                below,
                ..
            } => Some(ContactSpan {
                contact,
                end: below.map_or(self.pushed, |(start, _)| start),
                threshold_n,
            }),
            State::Lost {
                contact,
                end,
                threshold_n,
            } => Some(ContactSpan {
                contact,
                end,
                threshold_n,
            }),
        }
    }
}

/// Runs the tracker over a whole series of forces.
pub fn detect_contact(
    forces_n: &[f64],
    widths_mm: &[f64],
    always_in_contact: bool,
) -> Option<ContactSpan> {
    let mut tracker = ContactTracker::new(always_in_contact);
    for (&f, &w) in forces_n.iter().zip(widths_mm) {
        tracker.push(f, w);
        if tracker.is_lost() {
            break;
        }
    }
    tracker.span()
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// Gaps of a squeeze for these forces: closing 0.1 mm per sample up to the last sample above
    /// zero force, then 2 mm open (past [`OPENING_MM`]).
    fn widths(forces_n: &[f64]) -> Vec<f64> {
        let last = forces_n.iter().rposition(|f| *f > 0.5).map_or(0, |i| i + 1);
        (0..forces_n.len())
            .map(|i| {
                if i < last {
                    50.0 - 0.1 * i as f64
                } else {
                    52.0 - 0.1 * last as f64
                }
            })
            .collect()
    }

    fn detect(forces_n: &[f64], always_in_contact: bool) -> Option<ContactSpan> {
        detect_contact(forces_n, &widths(forces_n), always_in_contact)
    }

    #[test]
    fn step_is_found_at_its_first_sample() {
        let mut f = vec![0.0; 20];
        f.extend([1.0; 10]);
        f.extend([0.0; 10]);
        let span = detect(&f, false).unwrap();
        assert_eq!((span.contact, span.end), (20, 30));
        assert_eq!(span.threshold_n, Some(CONTACT_FLOOR_N));
    }

    #[test]
    fn single_spikes_are_not_contact_and_noise_sets_the_threshold() {
        // Baseline alternating +-0.05 N: std ~0.05, threshold ~0.2 N (4 sigma above the floor).
        let mut f: Vec<f64> = (0..30)
            .map(|i| if i % 2 == 0 { 0.05 } else { -0.05 })
            .collect();
        f[12] = 5.0; // a spike
        f[13] = -0.05;
        f.extend([0.15; 5]); // below 4 sigma; the spike stayed out of the baseline
        f.extend([3.0; 5]);
        let span = detect(&f, false).unwrap();
        assert_eq!(span.contact, 35);
        assert_eq!(span.end, f.len());
        let thr = span.threshold_n.unwrap();
        assert!(thr > 0.15 && thr < 0.3, "{thr}");
    }

    #[test]
    fn no_rise_means_no_contact_and_short_tail_runs_end_contact() {
        assert!(detect(&[0.0; 50], false).is_none());
        // Only two samples above: not confirmed.
        let mut f = vec![0.0; 10];
        f.extend([2.0, 2.0]);
        assert!(detect(&f, false).is_none());
        // Contact, then the recording ends with one sample below the threshold.
        let mut f = vec![0.0; 10];
        f.extend([2.0; 6]);
        f.push(0.0);
        let span = detect(&f, false).unwrap();
        assert_eq!((span.contact, span.end), (10, 16));
    }

    #[test]
    fn always_in_contact_devices_start_at_zero() {
        let span = detect(&[20.0, 21.0, 22.0, 0.0, 0.0, 0.0], true).unwrap();
        assert_eq!((span.contact, span.end, span.threshold_n), (0, 6, None));
    }

    #[test]
    fn events_report_contact_and_loss() {
        let mut t = ContactTracker::new(false);
        let mut events = vec![];
        let f = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        for (f, w) in f.iter().zip(widths(&f)) {
            events.extend(t.push(*f, w));
        }
        assert_eq!(
            events,
            vec![
                ContactEvent::Contact { contact: 5 },
                ContactEvent::Lost { end: 9 }
            ]
        );
        assert_eq!(t.contact(), Some(5));
    }

    #[test]
    fn dips_to_the_baseline_while_the_jaws_still_close_do_not_end_contact() {
        // A force read in coarse counts: one count, back to zero, one count, ... while closing.
        let mut f = vec![0.0; 20];
        f.extend([
            2.0, 2.0, 2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 2.0, 0.0, 0.0, 0.0, 4.0, 4.0, 4.0,
        ]);
        let closing: Vec<f64> = (0..f.len()).map(|i| 50.0 - 0.1 * i as f64).collect();
        let span = detect_contact(&f, &closing, false).unwrap();
        assert_eq!((span.contact, span.end), (20, f.len()));
        // The same dips while the jaws open: contact is lost at the first of them.
        let mut opening = closing.clone();
        for w in opening.iter_mut().skip(23) {
            *w += 3.0;
        }
        let span = detect_contact(&f, &opening, false).unwrap();
        assert_eq!((span.contact, span.end), (20, 23));
    }
}
