//! Where the jaws changed speed: a run of samples cut into straight lines of width over time.
//!
//! A squeeze that follows a speed profile (`robots::device::SqueezeProfile`: the jaws close at
//! one speed, then at another) is, in width against time, a broken line. [`speed_segments`] finds
//! its pieces: two neighbouring pieces must differ in speed both clearly (by
//! [`MIN_RELATIVE_CHANGE`] of the faster) and significantly (by [`MIN_CHANGE_SIGMAS`] standard
//! errors of the difference of the two slopes, from the width noise). A run that one straight
//! line explains within the noise ([`LINE_NOISE_FACTOR`]) is one piece (a constant-speed squeeze
//! costs one pass). Otherwise it is cut into the most pieces, up to [`MAX_SEGMENTS`], whose
//! least-squares cuts (two independent straight lines on each side of a cut; dynamic
//! programming over prefix sums) keep every neighbouring pair clearly different.
//!
//! The width noise is the device's resolution where it reads in counts (the caller's: the
//! 2F-85's position counts give a count over the square root of 12), else a robust estimate
//! from the second differences of the widths (a straight line has none; `w[i+1] - 2 w[i] +
//! w[i-1]` of white noise has six times its variance; counts are not white noise, so this is
//! not used for them).
//!
//! Each piece's speed is the slope of its straight line: exact for a device that closes at a
//! constant commanded speed, and far less noisy than a local derivative of position counts.

use super::ols::LineSums;

/// The least width noise assumed (mm): noise-free widths (a simulation without noise) still
/// carry rounding, and against no noise at all no piece would be straight.
pub const MIN_WIDTH_NOISE_MM: f64 = 1e-6;
/// Fewest samples of one piece.
pub const MIN_SEGMENT_SAMPLES: usize = 5;
/// Most pieces one run is cut into.
pub const MAX_SEGMENTS: usize = 4;
/// Smallest speed change kept, relative to the faster of the two speeds.
pub const MIN_RELATIVE_CHANGE: f64 = 0.2;
/// Smallest speed change kept, in standard errors of the difference of the two slopes.
pub const MIN_CHANGE_SIGMAS: f64 = 8.0;
/// A run whose straight line leaves at most this many times the noise variance per sample is
/// one piece.
pub const LINE_NOISE_FACTOR: f64 = 4.0;

/// One piece at a constant speed: samples `start..end` of the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub start: usize,
    pub end: usize,
    /// The slope of width over time (mm/s; negative while the jaws close).
    pub width_rate_mm_s: f64,
    /// Its standard error (mm/s) from the width noise; infinite without a line.
    pub width_rate_se_mm_s: f64,
    /// Whether its straight line explains its widths within the noise ([`LINE_NOISE_FACTOR`]):
    /// a piece where the jaws accelerate is not.
    pub straight: bool,
}

impl Segment {
    /// Whether the piece is straight and its speed known to `max_relative` (standard error
    /// over speed).
    pub fn speed_known_to(&self, max_relative: f64) -> bool {
        self.straight && self.width_rate_se_mm_s <= max_relative * self.width_rate_mm_s.abs()
    }
}

/// The pieces of `times_s`/`widths_mm` (same length) in order, covering every sample; one
/// piece for a run too short to cut or without a clear change. `resolution_noise_mm`: the width
/// noise of a device that reads in counts (its resolution), 0 for the others.
pub fn speed_segments(
    times_s: &[f64],
    widths_mm: &[f64],
    resolution_noise_mm: f64,
) -> Vec<Segment> {
    let len = times_s.len().min(widths_mm.len());
    let (times_s, widths_mm) = (&times_s[..len], &widths_mm[..len]);
    let noise_mm = if resolution_noise_mm > 0.0 {
        resolution_noise_mm
    } else {
        robust_noise_mm(widths_mm)
    };
    let prefix = prefix_sums(times_s, widths_mm);
    let whole = vec![0, len];
    // A constant speed (the study's squeezes) ends here, after two passes over the samples:
    // one straight line within the noise, and no clear single cut.
    let variance = noise_mm * noise_mm;
    let line_fits = prefix[len].residual_sse() <= LINE_NOISE_FACTOR * len as f64 * variance;
    let cut_is_clear = best_split(&prefix).is_some_and(|lines| clear_change(lines, noise_mm));
    if len < 2 * MIN_SEGMENT_SAMPLES || (line_fits && !cut_is_clear) {
        return segments_of(&prefix, &whole, noise_mm);
    }
    // The most pieces whose every neighbouring pair differs clearly and significantly (a fast,
    // slow, fast profile may show no clear cut into two).
    let mut best = whole;
    for cuts in optimal_cuts(&prefix, MAX_SEGMENTS).into_iter().skip(1) {
        let clear = cuts.windows(3).all(|w| {
            let (Some(left), Some(right)) = (
                line_of(&prefix[w[1]].minus(&prefix[w[0]])),
                line_of(&prefix[w[2]].minus(&prefix[w[1]])),
            ) else {
                return false;
            };
            clear_change((left, right), noise_mm)
        });
        if clear {
            best = cuts;
        }
    }
    segments_of(&prefix, &best, noise_mm)
}

/// The line sums of the first `i` samples, for `i` in `0..=len`.
fn prefix_sums(times_s: &[f64], widths_mm: &[f64]) -> Vec<LineSums> {
    let mut prefix = Vec::with_capacity(times_s.len() + 1);
    let mut sums = LineSums::default();
    prefix.push(sums);
    for (&t, &w) in times_s.iter().zip(widths_mm) {
        sums.push(t, w);
        prefix.push(sums);
    }
    prefix
}

fn segments_of(prefix: &[LineSums], cuts: &[usize], noise_mm: f64) -> Vec<Segment> {
    cuts.windows(2)
        .map(|w| {
            let sums = prefix[w[1]].minus(&prefix[w[0]]);
            let line = line_of(&sums);
            let bound = LINE_NOISE_FACTOR * (w[1] - w[0]) as f64 * noise_mm * noise_mm;
            Segment {
                start: w[0],
                end: w[1],
                width_rate_mm_s: line.map_or(0.0, |l| l.slope),
                width_rate_se_mm_s: line.map_or(f64::INFINITY, |l| noise_mm / l.sxx.sqrt()),
                straight: line.is_some() && sums.residual_sse() <= bound,
            }
        })
        .collect()
}

/// Whether two neighbouring lines differ clearly and significantly (module doc).
fn clear_change((left, right): (Line, Line), noise_mm: f64) -> bool {
    let change = (left.slope - right.slope).abs();
    let faster = left.slope.abs().max(right.slope.abs());
    let se = noise_mm * (1.0 / left.sxx + 1.0 / right.sxx).sqrt();
    change >= MIN_RELATIVE_CHANGE * faster && change >= MIN_CHANGE_SIGMAS * se
}

/// For 1, 2, ... up to `pieces` pieces (as many as [`MIN_SEGMENT_SAMPLES`] allow), the cuts
/// (`0`, ..., `len`) into that many straight lines with the least total squared error (dynamic
/// programming over the prefix sums).
fn optimal_cuts(prefix: &[LineSums], pieces: usize) -> Vec<Vec<usize>> {
    let len = prefix.len() - 1;
    let m = MIN_SEGMENT_SAMPLES;
    let pieces = pieces.min(len / m);
    if pieces == 0 {
        return Vec::new();
    }
    let sse = |a: usize, b: usize| prefix[b].minus(&prefix[a]).residual_sse();
    // cost[j]: best error of the first j samples in the pieces so far; from[k][j]: the last cut.
    let mut cost: Vec<f64> = (0..=len)
        .map(|j| if j >= m { sse(0, j) } else { f64::INFINITY })
        .collect();
    let mut from = vec![vec![0; len + 1]];
    let mut all = vec![vec![0, len]];
    for k in 2..=pieces {
        let mut next = vec![f64::INFINITY; len + 1];
        let mut back = vec![0; len + 1];
        for j in k * m..=len {
            for (i, cost_i) in cost.iter().enumerate().take(j - m + 1).skip((k - 1) * m) {
                let c = cost_i + sse(i, j);
                if c < next[j] {
                    next[j] = c;
                    back[j] = i;
                }
            }
        }
        cost = next;
        from.push(back);
        let mut cuts = vec![len];
        let mut j = len;
        for back in from.iter().skip(1).rev() {
            j = back[j];
            cuts.push(j);
        }
        cuts.push(0);
        cuts.reverse();
        all.push(cuts);
    }
    all
}

/// A fitted straight line.
#[derive(Clone, Copy, Debug)]
struct Line {
    slope: f64,
    /// Sum of squared time deviations (for the slope's standard error).
    sxx: f64,
}

fn line_of(sums: &LineSums) -> Option<Line> {
    Some(Line {
        slope: sums.fit()?.slope,
        sxx: sums.x_spread(),
    })
}

/// The two lines of the cut into two with the least squared error (each side at least
/// [`MIN_SEGMENT_SAMPLES`] long).
fn best_split(prefix: &[LineSums]) -> Option<(Line, Line)> {
    let len = prefix.len() - 1;
    if len < 2 * MIN_SEGMENT_SAMPLES {
        return None;
    }
    let mut best: Option<(f64, Line, Line)> = None;
    for cut in MIN_SEGMENT_SAMPLES..=len - MIN_SEGMENT_SAMPLES {
        let (first, rest) = (prefix[cut], prefix[len].minus(&prefix[cut]));
        let sse = first.residual_sse() + rest.residual_sse();
        if best.as_ref().is_none_or(|b| sse < b.0) {
            if let (Some(left), Some(right)) = (line_of(&first), line_of(&rest)) {
                best = Some((sse, left, right));
            }
        }
    }
    best.map(|(_, left, right)| (left, right))
}

/// The white width noise (mm) that explains the widths' second differences: their median
/// absolute value over the normal's 0.6745, over the square root of 6 (0 for fewer than three
/// samples). The breaks of a broken line are few, so the median does not see them.
fn robust_noise_mm(widths_mm: &[f64]) -> f64 {
    let mut second: Vec<f64> = widths_mm
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    if second.is_empty() {
        return 0.0;
    }
    let mid = second.len() / 2;
    let (_, median, _) = second.select_nth_unstable_by(mid, f64::total_cmp);
    (*median / 0.6745 / 6.0_f64.sqrt()).max(MIN_WIDTH_NOISE_MM)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Widths of jaws closing from 60 mm at `speeds` (mm/s) for `counts` samples each, every
    /// `dt_s`, read to `resolution_mm` (0: exactly).
    fn broken_line(
        speeds: &[f64],
        counts: &[usize],
        dt_s: f64,
        resolution_mm: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let (mut t, mut w) = (vec![], vec![]);
        let (mut now, mut width) = (0.0, 60.0);
        for (&v, &count) in speeds.iter().zip(counts) {
            for _ in 0..count {
                t.push(now);
                let read = if resolution_mm > 0.0 {
                    (width / resolution_mm).round() * resolution_mm
                } else {
                    width
                };
                w.push(read);
                now += dt_s;
                width -= v * dt_s;
            }
        }
        (t, w)
    }

    #[test]
    fn a_constant_speed_is_one_piece_even_in_position_counts() {
        for (v, dt) in [(1.6, 0.04375), (30.0, 0.0039), (131.33, 0.0053)] {
            let (t, w) = broken_line(&[v], &[300], dt, 85.0 / 255.0);
            let segments = speed_segments(&t, &w, 85.0 / 255.0 / 12f64.sqrt());
            assert_eq!(segments.len(), 1, "{v}: {segments:?}");
            assert!(
                (segments[0].width_rate_mm_s + v).abs() < 0.02 * v,
                "{segments:?}"
            );
        }
    }

    #[test]
    fn fast_then_slow_is_cut_where_the_speed_changes() {
        let (t, w) = broken_line(&[131.33, 30.0], &[40, 60], 0.0039, 85.0 / 255.0);
        let segments = speed_segments(&t, &w, 85.0 / 255.0 / 12f64.sqrt());
        assert_eq!(segments.len(), 2, "{segments:?}");
        assert!(segments[0].start == 0 && segments[1].end == 100);
        assert!(segments[0].end.abs_diff(40) <= 1, "{segments:?}");
        assert!(
            (segments[0].width_rate_mm_s + 131.33).abs() < 2.0,
            "{segments:?}"
        );
        assert!(
            (segments[1].width_rate_mm_s + 30.0).abs() < 1.0,
            "{segments:?}"
        );
    }

    #[test]
    fn short_runs_are_one_piece() {
        let (t, w) = broken_line(&[100.0, 10.0], &[4, 4], 0.005, 0.0);
        assert_eq!(speed_segments(&t, &w, 0.0).len(), 1);
        assert_eq!(speed_segments(&[], &[], 0.0).len(), 1);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Three speeds, each kept long enough: three pieces, cut within a sample of the truth,
        /// each with its speed.
        #[test]
        fn three_speeds_are_found_with_their_speeds(
            v0 in 60.0f64..131.0, r1 in 0.2f64..0.5, r2 in 2.0f64..4.0,
            n0 in 15usize..80, n1 in 15usize..80, n2 in 15usize..80,
        ) {
            let v1 = v0 * r1;
            let v2 = (v1 * r2).min(131.33);
            let (t, w) = broken_line(&[v0, v1, v2], &[n0, n1, n2], 0.004, 0.0);
            let noisy: Vec<f64> = w.iter().enumerate().map(|(i, w)| w + 0.01 * ((i * 7919 % 13) as f64 / 6.0 - 1.0)).collect();
            let segments = speed_segments(&t, &noisy, 0.01);
            prop_assert_eq!(segments.len(), 3, "{:?}", segments);
            prop_assert!(segments[0].end.abs_diff(n0) <= 1, "{:?}", segments);
            prop_assert!(segments[1].end.abs_diff(n0 + n1) <= 1, "{:?}", segments);
            for (s, v) in segments.iter().zip([v0, v1, v2]) {
                prop_assert!((s.width_rate_mm_s + v).abs() < 0.03 * v, "{:?} vs {}", segments, v);
            }
        }
    }
}
