//! The orchestrator: sequences one object after another through the cell.
//!
//! - [`machine`]: the statig state machine ([`Orchestrator`], [`State`]) and its configuration.
//! - [`event`]: what the process loop feeds it ([`Event`], [`Arrival`], [`Estimate`], [`Phase`]).
//! - [`context`]: what it drives ([`CellContext`], [`Classification`]); no I/O in the machine.
//! - [`outcome`]: the record written once per object ([`Outcome`], [`PhaseTimings`]).
//! - [`journal`]: the durable JSON-lines file of outcomes, with restart and torn-line recovery.
//! - [`policy_watch`]: hot reload of the policy file, keeping the last good policy.
//!
//! The process loop (one event at a time, the machine never blocks):
//!
//! ```text
//! let journal = Journal::open(&journal_path)?;            // repairs a torn last line
//! let conveyor_first_id = journal.next_object_id();       // a restart continues numbering
//! let mut orch = Orchestrator::new(machine_config, journal.recorded_ids().iter().copied());
//! let mut ctx = IpcContext { journal, policy: PolicyWatcher::open(policy_path, parse)?, .. };
//! orch.handle(&Event::Start, &mut ctx);
//! while !orch.is_stopped() {
//!     // Wait (WaitSet) until an IPC message or the deadline armed by `arm_timeout`:
//!     //   driver/estimator/conveyor message → ApproachDone, GraspDone, EstimateReady, ...
//!     //   deadline passed (sim clock)       → Event::Timeout(phase)
//!     //   first SIGINT → ctx.stop_requested() = true (finish the object); second → Event::Stop
//!     let event = ctx.next_event()?;
//!     orch.handle(&event, &mut ctx);
//! }
//! ```
//!
//! In `IpcContext`: `record` = `journal.append` (synced); `request_object` first calls
//! `policy.refresh()` (so an edited policy applies from the next object) and then asks the
//! conveyor; `classify` runs `skills::policy` on the watcher's current policy.

pub mod context;
pub mod event;
pub mod journal;
pub mod machine;
pub mod outcome;
pub mod policy_watch;
#[cfg(test)]
pub(crate) mod test_util;

pub use context::{CellContext, Classification};
pub use event::{Arrival, Estimate, Event, Phase};
pub use journal::{read_outcomes, recorded_ids, Journal, JournalError, RecordedIds, TailRepair};
pub use machine::{MachineConfig, MachineConfigError, Orchestrator, PhaseTimeouts, State};
pub use outcome::{settled, EarlyDecided, Outcome, PhaseTimings, WALL_CLOCK_KEY};
pub use policy_watch::{PolicyWatchError, PolicyWatcher};
