//! [`RecordingReader`]: a recording's objects, streamed from the file.
//!
//! Reads the data section linearly (the `mcap` crate's sans-io linear reader and record parser,
//! records borrowed from its buffer: memory bounded by the largest chunk), so the summary
//! section and its indexes are optional: a file whose writer was killed reads as well as a
//! finished one. Messages are grouped per object; an object is handed
//! out when its [`Decision`] arrives (the last record the line writes for it). Chunks are
//! checked against their CRC before any of their messages is used.
//!
//! [`ReadMode::Strict`] reports any damage as an error. [`ReadMode::Recover`] stops at the
//! first damage instead (a file cut short mid-chunk, a chunk with a bad CRC, no footer) and
//! keeps every object decided before it; [`RecordingReader::stopped`] says why it stopped and
//! [`RecordingReader::unfinished`] how many objects it dropped. At the clean end of a finished
//! file, objects that never got a decision (a run stopped mid-object) are handed out last,
//! without one.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::schema::{
    Decision, FaultRecord, PolicyRecord, RecordError, RecordedEstimate, RecordedSample,
    SqueezeBegin, SqueezeEnd, SqueezeEvent, Topic,
};

/// How damage to a file is handled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReadMode {
    /// Any damage is an error.
    Strict,
    /// Stop at the first damage and keep the objects decided before it.
    Recover,
}

/// One squeeze as recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedSqueeze {
    pub begin: SqueezeBegin,
    pub samples: Vec<RecordedSample>,
    /// `None`: the stream stopped without an end.
    pub end: Option<SqueezeEnd>,
    /// The line's final estimate; `None` when it published none.
    pub estimate: Option<RecordedEstimate>,
}

/// One object as recorded: its squeezes in order, its faults and the decision.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedObject {
    pub object_id: u64,
    pub squeezes: Vec<RecordedSqueeze>,
    pub faults: Vec<FaultRecord>,
    /// `None` only for an object of a finished file that was never decided.
    pub decision: Option<Decision>,
}

impl RecordedObject {
    fn new(object_id: u64) -> Self {
        RecordedObject {
            object_id,
            squeezes: Vec::new(),
            faults: Vec::new(),
            decision: None,
        }
    }

    /// The squeeze the class was decided on: the decision's attempt, else the last one with a
    /// usable recorded estimate, else the last one.
    pub fn decided_squeeze(&self) -> Option<&RecordedSqueeze> {
        let attempt = self.decision.as_ref().and_then(|d| d.attempt);
        if let Some(a) = attempt {
            return self.squeezes.iter().rev().find(|s| s.begin.attempt == a);
        }
        self.squeezes
            .iter()
            .rev()
            .find(|s| s.estimate.as_ref().is_some_and(RecordedEstimate::is_ok))
            .or(self.squeezes.last())
    }
}

/// Largest record or chunk accepted (a damaged length field must not make the reader buffer
/// gigabytes).
const RECORD_LENGTH_LIMIT: usize = 256 << 20;

/// Streams the objects of one recording (see the module doc).
pub struct RecordingReader<R> {
    source: R,
    linear: LinearReader,
    state: State,
}

/// Everything but the byte source and the linear reader (so that a record borrowed from the
/// reader's buffer can be handled).
struct State {
    name: String,
    mode: ReadMode,
    /// Channel id → topic, from the channel records.
    topics: HashMap<u16, Option<Topic>>,
    pending: BTreeMap<u64, RecordedObject>,
    ready: VecDeque<RecordedObject>,
    policies: BTreeMap<String, PolicyRecord>,
    stopped: Option<String>,
    unfinished: usize,
    objects: usize,
    /// Past the data end record: the summary section repeats channels, holds no message.
    past_data: bool,
    done: bool,
}

impl<R> std::fmt::Debug for RecordingReader<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingReader")
            .field("name", &self.state.name)
            .field("objects", &self.state.objects)
            .finish_non_exhaustive()
    }
}

impl RecordingReader<BufReader<File>> {
    /// Opens a recording file: a regular file only (a FIFO or a device is refused before it
    /// is opened, never waited on); any size, it is streamed.
    pub fn open(path: &Path, mode: ReadMode) -> Result<Self, RecordError> {
        let invalid = |e: &dyn std::fmt::Display| RecordError::Invalid(e.to_string());
        let meta = std::fs::metadata(path)
            .map_err(|e| RecordError::Invalid(format!("{}: cannot open: {e}", path.display())))?;
        crate::input::check_file(path, &meta, u64::MAX).map_err(|e| invalid(&e))?;
        let file = File::open(path)
            .map_err(|e| RecordError::Invalid(format!("{}: cannot open: {e}", path.display())))?;
        Ok(RecordingReader::new(
            BufReader::with_capacity(1 << 20, file),
            &path.display().to_string(),
            mode,
        ))
    }
}

impl<R: Read> RecordingReader<R> {
    /// Reads a recording from `source`, named `name` in errors.
    pub fn new(source: R, name: &str, mode: ReadMode) -> Self {
        let options = LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT);
        RecordingReader {
            source,
            linear: LinearReader::new_with_options(options),
            state: State {
                name: name.to_string(),
                mode,
                topics: HashMap::new(),
                pending: BTreeMap::new(),
                ready: VecDeque::new(),
                policies: BTreeMap::new(),
                stopped: None,
                unfinished: 0,
                objects: 0,
                past_data: false,
                done: false,
            },
        }
    }

    /// The policies read so far, by SHA-256 (all of them once the reader is exhausted).
    pub fn policies(&self) -> &BTreeMap<String, PolicyRecord> {
        &self.state.policies
    }

    /// In [`ReadMode::Recover`]: why reading stopped before the end of a finished file.
    pub fn stopped(&self) -> Option<&str> {
        self.state.stopped.as_deref()
    }

    /// In [`ReadMode::Recover`]: objects dropped because the file stopped before their decision.
    pub fn unfinished(&self) -> usize {
        self.state.unfinished
    }

    /// Reads records until an object is ready or the file ends.
    fn fill(&mut self) -> Result<(), RecordError> {
        let state = &mut self.state;
        while state.ready.is_empty() && !state.done {
            let event = match self.linear.next_event() {
                None => {
                    state.done = true;
                    // A finished file: objects never decided come last.
                    let pending = std::mem::take(&mut state.pending);
                    state.ready.extend(pending.into_values());
                    continue;
                }
                Some(Err(e)) => return state.damaged(RecordError::Mcap(e)),
                Some(Ok(event)) => event,
            };
            let handled = match event {
                LinearReadEvent::ReadRequest(need) => {
                    let read = loop {
                        match self.source.read(self.linear.insert(need)) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                            Err(e) => return state.damaged(RecordError::Io(e)),
                        }
                    };
                    self.linear.notify_read(read);
                    Ok(())
                }
                LinearReadEvent::Record { opcode, data } => state.record(opcode, data),
            };
            if let Err(e) = handled {
                return state.damaged(e);
            }
        }
        Ok(())
    }
}

impl State {
    fn object(&mut self, object_id: u64) -> &mut RecordedObject {
        self.pending
            .entry(object_id)
            .or_insert_with(|| RecordedObject::new(object_id))
    }

    fn squeeze(&mut self, object_id: u64, attempt: u32) -> Option<&mut RecordedSqueeze> {
        self.pending
            .get_mut(&object_id)?
            .squeezes
            .iter_mut()
            .rev()
            .find(|s| s.begin.attempt == attempt)
    }

    /// One record of the file (channels and messages matter; the rest is skipped).
    fn record(&mut self, opcode: u8, data: &[u8]) -> Result<(), RecordError> {
        match opcode {
            op::DATA_END => self.past_data = true,
            op::CHANNEL if !self.past_data => {
                if let Record::Channel(c) = mcap::parse_record(opcode, data)? {
                    self.topics.insert(c.id, Topic::from_channel(&c.topic));
                }
            }
            op::MESSAGE if !self.past_data => {
                if let Record::Message { header, data } = mcap::parse_record(opcode, data)? {
                    let topic = self
                        .topics
                        .get(&header.channel_id)
                        .copied()
                        .ok_or_else(|| {
                            RecordError::Invalid(format!(
                                "message {} on channel {} that no channel record defines",
                                header.sequence, header.channel_id
                            ))
                        })?;
                    self.message(topic, header.sequence, &data)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn message(
        &mut self,
        topic: Option<Topic>,
        sequence: u32,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let json = |e: serde_json::Error| {
            let t = topic.map_or("?", Topic::suffix);
            RecordError::Invalid(format!("message {sequence} on {t}: {e}"))
        };
        match topic {
            Some(Topic::GripperSamples) => {
                let s = RecordedSample::from_json(data).map_err(json)?;
                // The line's estimator ignores samples of a squeeze it saw no begin of.
                if let Some(squeeze) = self.squeeze(s.object_id, s.attempt) {
                    squeeze.samples.push(s);
                }
            }
            Some(Topic::Squeezes) => match serde_json::from_slice(data).map_err(json)? {
                SqueezeEvent::Begin(begin) => {
                    self.object(begin.object_id).squeezes.push(RecordedSqueeze {
                        begin,
                        samples: Vec::new(),
                        end: None,
                        estimate: None,
                    });
                }
                SqueezeEvent::End(end) => {
                    if let Some(squeeze) = self.squeeze(end.object_id, end.attempt) {
                        squeeze.end = Some(end);
                    }
                }
            },
            Some(Topic::Estimates) => {
                let e: RecordedEstimate = serde_json::from_slice(data).map_err(json)?;
                if let Some(squeeze) = self.squeeze(e.object_id, e.attempt) {
                    squeeze.estimate = Some(e);
                }
            }
            Some(Topic::Decisions) => {
                let d: Decision = serde_json::from_slice(data).map_err(json)?;
                let mut object = self
                    .pending
                    .remove(&d.object_id)
                    .unwrap_or_else(|| RecordedObject::new(d.object_id));
                object.decision = Some(d);
                self.ready.push_back(object);
            }
            Some(Topic::Policies) => {
                let p: PolicyRecord = serde_json::from_slice(data).map_err(json)?;
                self.policies.insert(p.sha256.clone(), p);
            }
            Some(Topic::Faults) => {
                let f: FaultRecord = serde_json::from_slice(data).map_err(json)?;
                if let Some(id) = f.object_id {
                    self.object(id).faults.push(f);
                }
            }
            // The live view and Foxglove show these; replay and tuning do not need them.
            Some(Topic::States) | Some(Topic::Log) | Some(Topic::Provisionals) | None => {}
        }
        Ok(())
    }

    fn damaged(&mut self, error: RecordError) -> Result<(), RecordError> {
        self.done = true;
        let text = format!(
            "{}: {error} (after {} complete objects)",
            self.name, self.objects
        );
        // Not an MCAP file at all (another magic at its start, before any channel record):
        // nothing to recover.
        let not_mcap =
            matches!(error, RecordError::Mcap(mcap::McapError::BadMagic)) && self.topics.is_empty();
        match self.mode {
            ReadMode::Strict => Err(RecordError::Invalid(text)),
            ReadMode::Recover if not_mcap => Err(RecordError::Invalid(format!(
                "{}: not an MCAP recording (it does not start with the MCAP magic)",
                self.name
            ))),
            ReadMode::Recover => {
                self.unfinished = self.pending.len();
                self.pending.clear();
                self.stopped = Some(text);
                Ok(())
            }
        }
    }
}

impl<R: Read> Iterator for RecordingReader<R> {
    type Item = Result<RecordedObject, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Err(e) = self.fill() {
            return Some(Err(e));
        }
        let object = self.state.ready.pop_front()?;
        self.state.objects += 1;
        Some(Ok(object))
    }
}
