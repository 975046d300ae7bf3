//! The squeeze CSV schema (DESIGN.md section 3): parse and write, pure text functions.
//!
//! ```text
//! time_s,width_mm,force_n      calibrated force (devices force, ft300); raw threshold for rg6
//! time_s,width_mm,current_a    Robotiq 2F-85 motor current
//! ```
//! [`parse_csv`] checks the header, the cell count, that every cell is a finite number and that
//! time strictly increases; every error names its 1-based line ([`RecordingError`]).
//! [`write_csv`] writes the same schema (6 decimals of time, 4 of width, 5 of effort).

use std::fmt;

use robots::device::RawSample;

use crate::estimate::MIN_SAMPLES;

/// The effort column of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EffortColumn {
    ForceN,
    CurrentA,
}

impl EffortColumn {
    /// The header name: `force_n` or `current_a`.
    pub fn name(self) -> &'static str {
        match self {
            EffortColumn::ForceN => "force_n",
            EffortColumn::CurrentA => "current_a",
        }
    }

    /// Parses a header name.
    pub fn from_name(name: &str) -> Option<EffortColumn> {
        [EffortColumn::ForceN, EffortColumn::CurrentA]
            .into_iter()
            .find(|c| c.name() == name)
    }
}

/// One parsed recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    pub column: EffortColumn,
    pub samples: Vec<RawSample>,
}

/// What is wrong with a recording, and on which line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("empty file (expected the header time_s,width_mm,force_n or time_s,width_mm,current_a, line 1)")]
    Empty,
    #[error("wrong header '{found}' (expected time_s,width_mm,force_n or time_s,width_mm,current_a), line 1")]
    Header { found: String },
    #[error("expected 3 cells, found {found}, line {line}")]
    CellCount { line: usize, found: usize },
    #[error("non-numeric cell '{cell}' in column {column}, line {line}")]
    NotNumeric {
        line: usize,
        column: &'static str,
        cell: String,
    },
    #[error("{value} in column {column} is not a finite number (NaN or infinite), line {line}")]
    NotFinite {
        line: usize,
        column: &'static str,
        value: String,
    },
    #[error("non-monotonic time: {time_s} s is not after {previous_s} s, line {line}")]
    NonMonotonicTime {
        line: usize,
        time_s: f64,
        previous_s: f64,
    },
    #[error("too few samples: {count} (need at least {min}), line {line}")]
    TooFewSamples {
        line: usize,
        count: usize,
        min: usize,
    },
}

const COLUMNS: [&str; 2] = ["time_s", "width_mm"];

/// Parses one recording.
pub fn parse_csv(text: &str) -> Result<Recording, RecordingError> {
    let mut lines = text.lines();
    let header = lines.next().ok_or(RecordingError::Empty)?.trim();
    let column = header
        .strip_prefix("time_s,width_mm,")
        .and_then(|rest| EffortColumn::from_name(rest.trim()))
        .ok_or_else(|| RecordingError::Header {
            found: header.to_string(),
        })?;
    let names = [COLUMNS[0], COLUMNS[1], column.name()];
    let mut samples = Vec::with_capacity(text.len() / 28);
    let mut last_line = 1;
    for (index, line) in lines.enumerate() {
        let line_no = index + 2;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        last_line = line_no;
        let mut values = [0.0; 3];
        let mut count = 0;
        for cell in line.split(',') {
            if count < 3 {
                let cell = cell.trim();
                let value: f64 = cell.parse().map_err(|_| RecordingError::NotNumeric {
                    line: line_no,
                    column: names[count],
                    cell: cell.to_string(),
                })?;
                if !value.is_finite() {
                    return Err(RecordingError::NotFinite {
                        line: line_no,
                        column: names[count],
                        value: cell.to_string(),
                    });
                }
                values[count] = value;
            }
            count += 1;
        }
        if count != 3 {
            return Err(RecordingError::CellCount {
                line: line_no,
                found: count,
            });
        }
        let [time_s, width_mm, effort] = values;
        if let Some(previous) = samples.last().map(|s: &RawSample| s.time_s) {
            if time_s <= previous {
                return Err(RecordingError::NonMonotonicTime {
                    line: line_no,
                    time_s,
                    previous_s: previous,
                });
            }
        }
        samples.push(RawSample {
            time_s,
            width_mm,
            effort,
        });
    }
    if samples.len() < MIN_SAMPLES {
        return Err(RecordingError::TooFewSamples {
            line: last_line,
            count: samples.len(),
            min: MIN_SAMPLES,
        });
    }
    Ok(Recording { column, samples })
}

/// Writes a recording in the CSV schema; `column` is `force_n` or `current_a`.
pub fn write_csv(column: &str, samples: &[RawSample], out: &mut impl fmt::Write) -> fmt::Result {
    writeln!(out, "time_s,width_mm,{column}")?;
    for s in samples {
        writeln!(out, "{:.6},{:.4},{:.5}", s.time_s, s.width_mm, s.effort)?;
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn good(n: usize) -> String {
        let mut text = String::from("time_s,width_mm,force_n\n");
        for i in 0..n {
            text.push_str(&format!(
                "{},{},{}\n",
                i as f64 * 0.1,
                50.0 - i as f64 * 0.1,
                i as f64 * 0.01
            ));
        }
        text
    }

    #[test]
    fn parses_and_round_trips() {
        let r = parse_csv(&good(20)).unwrap();
        assert_eq!(r.column, EffortColumn::ForceN);
        assert_eq!(r.samples.len(), 20);
        let mut out = String::new();
        write_csv(r.column.name(), &r.samples, &mut out).unwrap();
        let back = parse_csv(&out).unwrap();
        for (a, b) in r.samples.iter().zip(&back.samples) {
            assert!((a.time_s - b.time_s).abs() < 1e-6 && (a.width_mm - b.width_mm).abs() < 1e-4);
        }
        let crlf = good(12).replace('\n', "\r\n");
        assert_eq!(parse_csv(&crlf).unwrap().samples.len(), 12);
        let current = good(12).replacen("force_n", "current_a", 1);
        assert_eq!(parse_csv(&current).unwrap().column, EffortColumn::CurrentA);
    }

    #[test]
    fn every_error_names_its_line() {
        let text = good(20);
        let mut rows: Vec<String> = text.lines().map(str::to_string).collect();
        let with = |i: usize, row: &str| {
            let mut r = rows.clone();
            r[i] = row.to_string();
            r.join("\n")
        };
        let err = parse_csv(&with(0, "t,w,f")).unwrap_err();
        assert!(err.to_string().contains("line 1"), "{err}");
        let err = parse_csv(&with(4, "0.35,abc,0.1")).unwrap_err();
        assert_eq!(
            err,
            RecordingError::NotNumeric {
                line: 5,
                column: "width_mm",
                cell: "abc".into()
            }
        );
        let err = parse_csv(&with(6, "0.55,44.5,NaN")).unwrap_err();
        assert!(
            matches!(
                err,
                RecordingError::NotFinite {
                    line: 7,
                    column: "force_n",
                    ..
                }
            ),
            "{err}"
        );
        let err = parse_csv(&with(3, "0.25,44.5")).unwrap_err();
        assert_eq!(err, RecordingError::CellCount { line: 4, found: 2 });
        let err = parse_csv(&with(8, "0.1,44.5,0.1")).unwrap_err();
        assert!(
            matches!(err, RecordingError::NonMonotonicTime { line: 9, .. }),
            "{err}"
        );
        rows.truncate(5);
        let err = parse_csv(&rows.join("\n")).unwrap_err();
        assert!(
            matches!(err, RecordingError::TooFewSamples { count: 4, .. }),
            "{err}"
        );
        assert_eq!(parse_csv("").unwrap_err(), RecordingError::Empty);
    }
}
