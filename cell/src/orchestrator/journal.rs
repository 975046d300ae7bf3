//! The journal: one JSON line per [`Outcome`], appended and synced before the next object.
//!
//! - [`Journal`]: `open` reads the existing records (the set of recorded ids, the next id) and
//!   repairs a torn last line; `append` writes one line and `sync_data`s it.
//! - [`TailRepair`]: what `open` did to a last line without its newline (a crash mid-write).
//! - [`JournalError`]: every error names the file (and the line, for content errors).
//! - [`read_outcomes`]: read a journal without opening it for writing (reports, plots).
//! - [`recorded_ids`] / [`RecordedIds`]: the SET of recorded ids, split into those of the run's
//!   stream (never sorted again) and those outside it (reported, not trusted), so that a run
//!   resumes from the set, not from the largest id.
//!
//! Format: UTF-8 JSON, one record per line, each line ending in `\n`, object ids unique except
//! that a stop record ([`Outcome::is_stop`]: the run was stopped at once with the object in the
//! cell) may be followed by the object's record of a later run, which supersedes it
//! ([`settled`](super::outcome::settled)); the recorded ids are the objects settled for good. A
//! record is written with a single `write` of line + newline, so a crash leaves at most the
//! last line incomplete: without its newline. If that tail is still a complete record (the
//! crash hit just before the newline) the newline is added, otherwise the tail is cut off; both
//! with a warning. A malformed line anywhere else is an error: the file is not ours to fix.
//! Blank lines (an editor's trailing newline) are skipped. The journal is read through
//! [`crate::input`]: only a regular file, at most [`JOURNAL_MAX_BYTES`].

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use tracing::warn;

use super::outcome::{settled, Outcome};
use crate::input::{check_file, read_file, InputError};

/// Largest journal read: 2 GiB, [`robots::sim::stream::MAX_OBJECTS`] records of 2 kB each (a
/// record is about 0.7 kB).
pub const JOURNAL_MAX_BYTES: u64 = 2 << 30;

/// Why the journal cannot be opened, read or appended to.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// Not a regular file, too large, unreadable.
    #[error("journal {0}")]
    Input(#[from] InputError),
    #[error("journal {}: {action}: {source}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: io::Error,
    },
    #[error("journal {}:{line}: malformed record: {source}", path.display())]
    Malformed {
        path: PathBuf,
        line: usize,
        #[source]
        source: serde_json::Error,
    },
    #[error(
        "journal {}:{line}: object {object_id} is recorded twice (first on line {first_line})",
        path.display()
    )]
    DuplicateInFile {
        path: PathBuf,
        line: usize,
        first_line: usize,
        object_id: u64,
    },
    #[error("journal {}: object {object_id} is already recorded", path.display())]
    AlreadyRecorded { path: PathBuf, object_id: u64 },
    #[error(
        "journal {}: the record of object {object_id} would not read back: {source}",
        path.display()
    )]
    Unwritable {
        path: PathBuf,
        object_id: u64,
        #[source]
        source: serde_json::Error,
    },
}

/// What `open` did with a last line that had no newline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TailRepair {
    /// The line was a complete record: its newline was added and the record kept.
    Completed { line: usize },
    /// The line was cut mid-record: its `bytes` were removed.
    Truncated { line: usize, bytes: u64 },
}

/// An open journal file.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    recorded: BTreeSet<u64>,
    next_object_id: u64,
    records: usize,
    len_bytes: u64,
    repair: Option<TailRepair>,
}

/// The parse of a journal's bytes.
struct Parsed {
    outcomes: Vec<Outcome>,
    /// Length of the part made of complete (newline-terminated) lines.
    complete_len: usize,
    /// A last line without newline: its 1-based line number and whether it is a full record.
    tail: Option<(usize, Option<Outcome>)>,
}

fn parse(path: &Path, bytes: &[u8]) -> Result<Parsed, JournalError> {
    let mut outcomes: Vec<Outcome> = Vec::new();
    let mut first_line_of = std::collections::BTreeMap::new();
    let mut offset = 0;
    let mut line = 0;
    let mut tail = None;
    while offset < bytes.len() {
        line += 1;
        let rest = &bytes[offset..];
        let Some(newline) = rest.iter().position(|&b| b == b'\n') else {
            tail = Some((line, serde_json::from_slice::<Outcome>(rest).ok()));
            break;
        };
        if rest[..newline].iter().all(u8::is_ascii_whitespace) {
            offset += newline + 1;
            continue;
        }
        let outcome: Outcome =
            serde_json::from_slice(&rest[..newline]).map_err(|source| JournalError::Malformed {
                path: path.to_path_buf(),
                line,
                source,
            })?;
        if let Some(&first_line) = first_line_of.get(&outcome.object_id) {
            return Err(JournalError::DuplicateInFile {
                path: path.to_path_buf(),
                line,
                first_line,
                object_id: outcome.object_id,
            });
        }
        // A stop record may be followed by the object's record of a later run.
        if !outcome.is_stop() {
            first_line_of.insert(outcome.object_id, line);
        }
        outcomes.push(outcome);
        offset += newline + 1;
    }
    if let Some((line, Some(outcome))) = &tail {
        if let Some(&first_line) = first_line_of.get(&outcome.object_id) {
            return Err(JournalError::DuplicateInFile {
                path: path.to_path_buf(),
                line: *line,
                first_line,
                object_id: outcome.object_id,
            });
        }
    }
    Ok(Parsed {
        outcomes,
        complete_len: offset,
        tail,
    })
}

fn io_error<'a>(
    path: &'a Path,
    action: &'static str,
) -> impl FnOnce(io::Error) -> JournalError + 'a {
    move |source| JournalError::Io {
        path: path.to_path_buf(),
        action,
        source,
    }
}

/// Reads every complete record of the journal at `path` (a torn last line is skipped with a
/// warning; the file is not modified).
pub fn read_outcomes(path: impl AsRef<Path>) -> Result<Vec<Outcome>, JournalError> {
    let path = path.as_ref();
    let mut bytes = Vec::new();
    let len = crate::input::read_into(path, JOURNAL_MAX_BYTES, &mut bytes)?;
    bytes.truncate(len);
    let parsed = parse(path, &bytes)?;
    let mut outcomes = parsed.outcomes;
    match parsed.tail {
        Some((_, Some(outcome))) => outcomes.push(outcome),
        Some((line, None)) => {
            warn!(path = %path.display(), line, "journal: torn last line skipped");
        }
        None => {}
    }
    Ok(outcomes)
}

/// The ids a journal records, split by the run's stream (see [`recorded_ids`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordedIds {
    /// Recorded ids inside the stream (below its length): these objects are done.
    pub ids: BTreeSet<u64>,
    /// Recorded ids at or past the stream's end (a journal of another run, an edited file):
    /// reported, not trusted; they neither count as done nor move where the run resumes.
    pub outside: BTreeSet<u64>,
}

impl RecordedIds {
    /// Splits `ids` by a stream of `stream_len` objects (ids `0..stream_len`).
    pub fn split(ids: impl IntoIterator<Item = u64>, stream_len: u64) -> RecordedIds {
        let (ids, outside) = ids.into_iter().partition(|&id| id < stream_len);
        RecordedIds { ids, outside }
    }

    /// The first id of the stream not recorded yet (`None` when every one is): where the run
    /// resumes. Ids outside the stream play no part.
    pub fn first_missing(&self, stream_len: u64) -> Option<u64> {
        let mut expected = 0;
        for &id in &self.ids {
            if id != expected {
                break;
            }
            expected += 1;
        }
        (expected < stream_len).then_some(expected)
    }
}

/// The set of ids settled in the journal at `path` (read as [`read_outcomes`] does; an object
/// whose last record is a stop record is not settled), split by a run's stream of
/// `stream_len` objects.
pub fn recorded_ids(path: impl AsRef<Path>, stream_len: u64) -> Result<RecordedIds, JournalError> {
    let mut recorded = RecordedIds::default();
    for outcome in settled(read_outcomes(path)?) {
        if outcome.object_id >= stream_len {
            recorded.outside.insert(outcome.object_id);
        } else if !outcome.is_stop() {
            // A stop record (not superseded) leaves its object to be sorted again.
            recorded.ids.insert(outcome.object_id);
        }
    }
    Ok(recorded)
}

impl Journal {
    /// Opens (or creates) the journal at `path` for appending; see the module doc for the
    /// recovery of a torn last line.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, JournalError> {
        let path = path.as_ref().to_path_buf();
        let existed = path.exists();
        // A device or a FIFO would swallow the records (or block): only a regular file keeps
        // them. Refused before it is opened (opening may block), and the opened file is
        // checked again by `read_file`.
        if existed {
            let meta = fs::metadata(&path).map_err(io_error(&path, "opening"))?;
            check_file(&path, &meta, JOURNAL_MAX_BYTES)?;
        }
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&path)
            .map_err(io_error(&path, "opening"))?;
        let mut bytes = Vec::new();
        let len = read_file(&file, &path, JOURNAL_MAX_BYTES, &mut bytes)?;
        if !existed {
            sync_parent_dir(&path)?;
        }
        bytes.truncate(len);
        let parsed = parse(&path, &bytes)?;
        let mut outcomes = parsed.outcomes;
        let mut len_bytes = bytes.len() as u64;
        let repair = match parsed.tail {
            None => None,
            Some((line, Some(outcome))) => {
                file.write_all(b"\n")
                    .and_then(|()| file.sync_data())
                    .map_err(io_error(&path, "completing the last line"))?;
                len_bytes += 1;
                warn!(
                    path = %path.display(),
                    line,
                    object = outcome.object_id,
                    "journal: last line had no newline (crash mid-write?); record kept, newline added"
                );
                outcomes.push(outcome);
                Some(TailRepair::Completed { line })
            }
            Some((line, None)) => {
                let bytes_cut = len_bytes - parsed.complete_len as u64;
                file.set_len(parsed.complete_len as u64)
                    .and_then(|()| file.sync_data())
                    .map_err(io_error(&path, "truncating the torn last line"))?;
                len_bytes = parsed.complete_len as u64;
                warn!(
                    path = %path.display(),
                    line,
                    bytes = bytes_cut,
                    "journal: torn last line (crash mid-write?) removed"
                );
                Some(TailRepair::Truncated {
                    line,
                    bytes: bytes_cut,
                })
            }
        };
        let recorded: BTreeSet<u64> = outcomes
            .iter()
            .filter(|o| !o.is_stop())
            .map(|o| o.object_id)
            .collect();
        let next_object_id = recorded.last().map_or(0, |id| id.saturating_add(1));
        Ok(Self {
            path,
            file,
            records: outcomes.len(),
            recorded,
            next_object_id,
            len_bytes,
            repair,
        })
    }

    /// Appends one record and syncs it to disk before returning. Refuses an object id that is
    /// already recorded, and a record that would not read back (the journal stays readable).
    /// A failed write is cut back off the file, so the journal never holds a torn line in its
    /// middle.
    pub fn append(&mut self, outcome: &Outcome) -> Result<(), JournalError> {
        let object_id = outcome.object_id;
        if self.recorded.contains(&object_id) {
            return Err(JournalError::AlreadyRecorded {
                path: self.path.clone(),
                object_id,
            });
        }
        let unwritable = |source| JournalError::Unwritable {
            path: self.path.clone(),
            object_id,
            source,
        };
        let mut line = serde_json::to_vec(outcome).map_err(unwritable)?;
        // serde_json writes NaN/inf as null, which would not parse back as a number.
        serde_json::from_slice::<Outcome>(&line).map_err(unwritable)?;
        line.push(b'\n');
        if let Err(err) = self
            .file
            .write_all(&line)
            .and_then(|()| self.file.sync_data())
        {
            if let Err(cut) = self.file.set_len(self.len_bytes) {
                warn!(path = %self.path.display(), %cut, "journal: could not cut a failed write");
            }
            return Err(io_error(&self.path, "appending")(err));
        }
        self.len_bytes += line.len() as u64;
        if !outcome.is_stop() {
            self.recorded.insert(object_id);
        }
        self.next_object_id = self.next_object_id.max(object_id.saturating_add(1));
        self.records += 1;
        Ok(())
    }

    /// The file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Ids of every recorded object (seed the orchestrator with them).
    #[must_use]
    pub fn recorded_ids(&self) -> &BTreeSet<u64> {
        &self.recorded
    }

    /// Whether `object_id` is recorded.
    #[must_use]
    pub fn contains(&self, object_id: u64) -> bool {
        self.recorded.contains(&object_id)
    }

    /// One past the largest recorded id (0 for an empty journal): where a restarted conveyor
    /// continues numbering.
    #[must_use]
    pub fn next_object_id(&self) -> u64 {
        self.next_object_id
    }

    /// Number of records.
    #[must_use]
    pub fn len(&self) -> usize {
        self.records
    }

    /// Whether the journal has no record.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.records == 0
    }

    /// What `open` repaired, if anything.
    #[must_use]
    pub fn repair(&self) -> Option<&TailRepair> {
        self.repair.as_ref()
    }
}

/// Makes a newly created file's directory entry durable.
fn sync_parent_dir(path: &Path) -> Result<(), JournalError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    File::open(parent)
        .and_then(|dir| dir.sync_all())
        .map_err(io_error(path, "syncing the directory"))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    #[test]
    fn a_device_is_no_journal() {
        let err = Journal::open("/dev/null").unwrap_err().to_string();
        assert!(
            err.contains("/dev/null") && err.contains("not a regular file"),
            "{err}"
        );
    }

    use super::*;
    use crate::orchestrator::event::Estimate;
    use crate::orchestrator::outcome::PhaseTimings;
    use crate::orchestrator::test_util::TempDir;
    use proptest::prelude::*;

    fn outcome(object_id: u64) -> Outcome {
        Outcome {
            object_id,
            material: format!("material-{object_id}"),
            expected: Some("plastic".into()),
            class: Some("plastic".into()),
            bin: Some("yellow".into()),
            reason: object_id
                .is_multiple_of(3)
                .then(|| "squeeze: timed out".to_string()),
            squeeze_attempts: 1 + u32::from(object_id.is_multiple_of(3)),
            place_attempts: 1,
            estimate: Some(Estimate {
                k_pa: Some(17711.0 + object_id as f64),
                eta_pa_s: Some(1278.5),
                n: Some(2.55),
                r2: Some(0.98),
                linear_modulus_pa: None,
                max_strain: Some(0.25),
                max_force_n: Some(55.0),
                ..Estimate::default()
            }),
            early: None,
            timings: PhaseTimings {
                approach_s: 1.5,
                grasp_s: 0.25,
                squeeze_s: 25.0,
                classify_s: 0.0,
                place_s: 2.75,
                cycle_s: 29.5,
            },
            arrived_sim_s: 30.0 * object_id as f64,
            wall_clock_unix_s: 1.75e9,
        }
    }

    fn line_of(o: &Outcome) -> String {
        let mut s = serde_json::to_string(o).unwrap();
        s.push('\n');
        s
    }

    #[test]
    fn append_then_reopen_continues_without_duplicates() {
        let dir = TempDir::new("journal-reopen");
        let path = dir.path().join("journal.jsonl");
        {
            let mut j = Journal::open(&path).unwrap();
            assert!(j.is_empty());
            assert_eq!(j.next_object_id(), 0);
            for id in [0, 1, 5] {
                j.append(&outcome(id)).unwrap();
            }
            assert_eq!(j.next_object_id(), 6);
            let err = j.append(&outcome(1)).unwrap_err();
            assert!(matches!(
                err,
                JournalError::AlreadyRecorded { object_id: 1, .. }
            ));
        }
        let mut j = Journal::open(&path).unwrap();
        assert_eq!(j.len(), 3);
        assert_eq!(
            j.recorded_ids().iter().copied().collect::<Vec<_>>(),
            [0, 1, 5]
        );
        assert_eq!(j.next_object_id(), 6);
        assert_eq!(j.repair(), None);
        assert!(j.append(&outcome(5)).is_err());
        j.append(&outcome(6)).unwrap();
        drop(j);
        let all = read_outcomes(&path).unwrap();
        assert_eq!(
            all.iter().map(|o| o.object_id).collect::<Vec<_>>(),
            [0, 1, 5, 6]
        );
        assert_eq!(all[3], outcome(6));
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 4);
        assert!(text.ends_with('\n'));
    }

    #[test]
    fn torn_tail_is_truncated_with_its_line_number() {
        let dir = TempDir::new("journal-torn");
        let path = dir.path().join("j.jsonl");
        let whole = format!("{}{}", line_of(&outcome(0)), line_of(&outcome(1)));
        let torn = &line_of(&outcome(2))[..40];
        fs::write(&path, format!("{whole}{torn}")).unwrap();
        let mut j = Journal::open(&path).unwrap();
        assert_eq!(
            j.repair(),
            Some(&TailRepair::Truncated { line: 3, bytes: 40 })
        );
        assert_eq!(j.len(), 2);
        assert!(!j.contains(2));
        assert_eq!(fs::read_to_string(&path).unwrap(), whole);
        // The object whose record was torn can be recorded now, once.
        j.append(&outcome(2)).unwrap();
        drop(j);
        assert_eq!(read_outcomes(&path).unwrap().len(), 3);
    }

    #[test]
    fn complete_tail_without_newline_is_kept_not_duplicated() {
        let dir = TempDir::new("journal-tail");
        let path = dir.path().join("j.jsonl");
        let first = line_of(&outcome(0));
        let second = line_of(&outcome(1));
        fs::write(&path, format!("{first}{}", second.trim_end())).unwrap();
        let mut j = Journal::open(&path).unwrap();
        assert_eq!(j.repair(), Some(&TailRepair::Completed { line: 2 }));
        assert!(j.contains(1));
        assert!(matches!(
            j.append(&outcome(1)),
            Err(JournalError::AlreadyRecorded { object_id: 1, .. })
        ));
        assert_eq!(
            fs::read_to_string(&path).unwrap(),
            format!("{first}{second}")
        );
    }

    #[test]
    fn malformed_middle_line_names_file_and_line() {
        let dir = TempDir::new("journal-malformed");
        let path = dir.path().join("j.jsonl");
        let text = format!(
            "{}{{\"object_id\": 1, oops}}\n{}",
            line_of(&outcome(0)),
            line_of(&outcome(2))
        );
        fs::write(&path, &text).unwrap();
        let err = Journal::open(&path).unwrap_err();
        assert!(
            matches!(err, JournalError::Malformed { line: 2, .. }),
            "{err}"
        );
        let msg = err.to_string();
        assert!(msg.contains(&format!("{}:2:", path.display())), "{msg}");
        // Untouched.
        assert_eq!(fs::read_to_string(&path).unwrap(), text);
    }

    #[test]
    fn duplicate_ids_in_the_file_are_an_error() {
        let dir = TempDir::new("journal-dup");
        let path = dir.path().join("j.jsonl");
        let text = format!(
            "{}{}{}",
            line_of(&outcome(4)),
            line_of(&outcome(5)),
            line_of(&outcome(4))
        );
        fs::write(&path, text).unwrap();
        let err = Journal::open(&path).unwrap_err();
        assert!(
            matches!(
                err,
                JournalError::DuplicateInFile {
                    line: 3,
                    first_line: 1,
                    object_id: 4,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn non_finite_values_are_refused_before_writing() {
        let dir = TempDir::new("journal-nan");
        let path = dir.path().join("j.jsonl");
        let mut j = Journal::open(&path).unwrap();
        let mut bad = outcome(0);
        bad.timings.squeeze_s = f64::NAN;
        assert!(matches!(
            j.append(&bad),
            Err(JournalError::Unwritable { object_id: 0, .. })
        ));
        assert_eq!(fs::read(&path).unwrap().len(), 0);
        j.append(&outcome(0)).unwrap();
    }

    #[test]
    fn open_in_a_missing_directory_is_an_io_error_naming_the_file() {
        let dir = TempDir::new("journal-missing");
        let path = dir.path().join("no/such/dir/j.jsonl");
        let err = Journal::open(&path).unwrap_err();
        assert!(matches!(
            err,
            JournalError::Io {
                action: "opening",
                ..
            }
        ));
        assert!(err.to_string().contains("no/such/dir/j.jsonl"));
    }

    #[test]
    fn blank_lines_do_not_block_resume() {
        let dir = TempDir::new("journal-blank");
        let path = dir.path().join("j.jsonl");
        let text = format!("{}\n{}  \n\n", line_of(&outcome(0)), line_of(&outcome(1)));
        fs::write(&path, &text).unwrap();
        let mut j = Journal::open(&path).unwrap();
        assert_eq!(j.recorded_ids().iter().copied().collect::<Vec<_>>(), [0, 1]);
        assert_eq!(j.repair(), None);
        j.append(&outcome(2)).unwrap();
        drop(j);
        let recorded = recorded_ids(&path, 3).unwrap();
        assert_eq!(recorded.ids, BTreeSet::from([0, 1, 2]));
    }

    #[test]
    fn recorded_ids_are_a_set_and_ids_outside_the_stream_are_reported_apart() {
        let dir = TempDir::new("journal-set");
        let path = dir.path().join("j.jsonl");
        let mut stopped = outcome(4);
        stopped.bin = None;
        stopped.reason = Some("stopped: place".into());
        let text: String = [outcome(0), outcome(1), outcome(3), outcome(5000), stopped]
            .iter()
            .map(line_of)
            .collect();
        fs::write(&path, text).unwrap();
        // The stop record leaves object 4 to be sorted again.
        let recorded = recorded_ids(&path, 200).unwrap();
        assert_eq!(recorded.ids.iter().copied().collect::<Vec<_>>(), [0, 1, 3]);
        assert_eq!(recorded.outside.iter().copied().collect::<Vec<_>>(), [5000]);
        // The run resumes at the first hole, not past the largest id.
        assert_eq!(recorded.first_missing(200), Some(2));
        let all = RecordedIds::split(0..200, 200);
        assert_eq!(all.first_missing(200), None);
        assert_eq!(RecordedIds::default().first_missing(200), Some(0));
    }

    #[test]
    fn special_files_are_refused_before_they_are_read() {
        let err = read_outcomes("/dev/zero").unwrap_err();
        assert!(err.to_string().contains("character device"), "{err}");
        let err = Journal::open("/dev/null").unwrap_err();
        assert!(err.to_string().contains("/dev/null"), "{err}");
        let dir = TempDir::new("journal-special");
        let err = Journal::open(dir.path()).unwrap_err();
        assert!(err.to_string().contains("directory"), "{err}");
        // One record is about 0.7 kB, so JOURNAL_MAX_BYTES holds MAX_OBJECTS of them.
        let record = line_of(&outcome(999_999)).len() as u64;
        assert!(
            record * robots::sim::stream::MAX_OBJECTS < JOURNAL_MAX_BYTES,
            "{record}"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Arbitrary bytes (and valid records with bytes changed) never panic the reader;
        /// an error names the file, and the line where it is about a record.
        #[test]
        fn arbitrary_bytes_give_a_clear_error(
            bytes in proptest::collection::vec(any::<u8>(), 0..400),
            edits in proptest::collection::vec((0usize..2000, any::<u8>()), 0..4),
        ) {
            let dir = TempDir::new("journal-fuzz");
            let path = dir.path().join("j.jsonl");
            let mut mutated: Vec<u8> = [0, 1, 2].iter().flat_map(|&id| line_of(&outcome(id)).into_bytes()).collect();
            for (at, byte) in edits {
                let at = at % mutated.len();
                mutated[at] = byte;
            }
            for content in [bytes, mutated] {
                fs::write(&path, &content).unwrap();
                let results = [read_outcomes(&path).map(drop), Journal::open(&path).map(drop)];
                for result in results {
                    if let Err(e) = result {
                        let message = e.to_string();
                        prop_assert!(message.contains(&path.display().to_string()), "{}", message);
                        if let JournalError::Malformed { line, .. } = e {
                            prop_assert!(line >= 1);
                        }
                    }
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// A crash at any byte of any append: reopening keeps exactly the records whose line
        /// was written whole (or whole but for its newline), never duplicates, and continues.
        #[test]
        fn crash_at_any_byte_recovers_a_prefix(
            ids in proptest::collection::btree_set(0u64..1000, 1..8),
            cut_frac in 0.0f64..1.0,
        ) {
            let dir = TempDir::new("journal-crash");
            let path = dir.path().join("j.jsonl");
            let ids: Vec<u64> = ids.into_iter().collect();
            let mut j = Journal::open(&path).unwrap();
            for &id in &ids {
                j.append(&outcome(id)).unwrap();
            }
            drop(j);
            let bytes = fs::read(&path).unwrap();
            let cut = ((bytes.len() as f64) * cut_frac) as usize;
            fs::write(&path, &bytes[..cut]).unwrap();

            // Expected survivors: every line whose JSON text lies entirely before the cut.
            let mut end = 0;
            let mut survivors = Vec::new();
            for &id in &ids {
                let line = line_of(&outcome(id));
                if end + line.len() - 1 <= cut {
                    survivors.push(id);
                }
                end += line.len();
            }
            let mut j = Journal::open(&path).unwrap();
            let got: Vec<u64> = j.recorded_ids().iter().copied().collect();
            prop_assert_eq!(&got, &survivors);
            prop_assert_eq!(j.len(), survivors.len());
            // The lost records (the crash interrupted their append) are written again, once.
            for &id in &ids[survivors.len()..] {
                j.append(&outcome(id)).unwrap();
            }
            drop(j);
            let all = read_outcomes(&path).unwrap();
            prop_assert_eq!(all.iter().map(|o| o.object_id).collect::<Vec<_>>(), ids);
            let reopened = Journal::open(&path).unwrap();
            prop_assert_eq!(reopened.repair(), None);
        }
    }
}
