//! The orchestrator: sequences one object after another through the cell.
//!
//! - [`machine`]: the statig state machine ([`Orchestrator`], [`State`]) and its configuration.
//! - [`event`]: what the process loop feeds it ([`Event`], [`Arrival`], [`Estimate`], [`Phase`]).
//! - [`context`]: what it drives ([`CellContext`], [`Classification`]); no I/O in the machine.
//! - [`outcome`]: the record written once per object ([`Outcome`], [`PhaseTimings`]).
//! - [`journal`]: the durable JSON-lines file of outcomes, with restart and torn-line recovery.
//! - [`policy_watch`]: hot reload of the policy file, keeping the last good policy.

pub mod context;
pub mod event;
pub mod journal;
pub mod machine;
pub mod outcome;
pub mod policy_watch;
#[cfg(test)]
mod test_util;

pub use context::{CellContext, Classification};
pub use event::{Arrival, Estimate, Event, Phase};
pub use journal::{Journal, JournalError};
pub use machine::{MachineConfig, Orchestrator, PhaseTimeouts, State};
pub use outcome::{Outcome, PhaseTimings, WALL_CLOCK_KEY};
pub use policy_watch::{PolicyWatchError, PolicyWatcher};
