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
//! such run that reaches the end of the recording, but only once the force has been above
//! twice the contact margin (`mean + 2 (threshold - mean)`): right after contact a slowly rising,
//! quantised force (a large `n` read through the 2F-85's current) hovers around the threshold,
//! and its dips are not a release.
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
    /// `armed` once the force has risen past twice the contact margin (loss is possible).
    InContact {
        contact: usize,
        threshold_n: Option<f64>,
        below: Option<(usize, usize)>,
        armed: bool,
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
                armed: false,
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

    /// Feeds the next sample's force (N).
    pub fn push(&mut self, force_n: f64) -> Option<ContactEvent> {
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
                            armed: false,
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
                armed,
            } => {
                let armed = armed || force_n > 2.0 * thr - self.baseline_mean;
                let below = if armed && force_n <= thr {
                    let (start, len) = below.unwrap_or((index, 0));
                    Some((start, len + 1))
                } else {
                    None
                };
                match below {
                    Some((start, len)) if len >= CONFIRM_SAMPLES => {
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
                            armed,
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
pub fn detect_contact(forces_n: &[f64], always_in_contact: bool) -> Option<ContactSpan> {
    let mut tracker = ContactTracker::new(always_in_contact);
    for &f in forces_n {
        tracker.push(f);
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

    #[test]
    fn step_is_found_at_its_first_sample() {
        let mut f = vec![0.0; 20];
        f.extend([1.0; 10]);
        f.extend([0.0; 10]);
        let span = detect_contact(&f, false).unwrap();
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
        let span = detect_contact(&f, false).unwrap();
        assert_eq!(span.contact, 35);
        assert_eq!(span.end, f.len());
        let thr = span.threshold_n.unwrap();
        assert!(thr > 0.15 && thr < 0.3, "{thr}");
    }

    #[test]
    fn no_rise_means_no_contact_and_short_tail_runs_end_contact() {
        assert!(detect_contact(&[0.0; 50], false).is_none());
        // Only two samples above: not confirmed.
        let mut f = vec![0.0; 10];
        f.extend([2.0, 2.0]);
        assert!(detect_contact(&f, false).is_none());
        // Contact, then the recording ends with one sample below the threshold.
        let mut f = vec![0.0; 10];
        f.extend([2.0; 6]);
        f.push(0.0);
        let span = detect_contact(&f, false).unwrap();
        assert_eq!((span.contact, span.end), (10, 16));
    }

    #[test]
    fn always_in_contact_devices_start_at_zero() {
        let span = detect_contact(&[20.0, 21.0, 22.0, 0.0, 0.0, 0.0], true).unwrap();
        assert_eq!((span.contact, span.end, span.threshold_n), (0, 6, None));
    }

    #[test]
    fn events_report_contact_and_loss() {
        let mut t = ContactTracker::new(false);
        let mut events = vec![];
        for f in [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0] {
            events.extend(t.push(f));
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
}
