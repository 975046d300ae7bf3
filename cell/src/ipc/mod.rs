//! iceoryx2 inter-process communication of a cell.
//!
//! - [`names`]: [`IpcConfig`] (cell + arm), [`Topic`]s and the service naming scheme
//!   `sortcell/<cell>/<arm>/<topic>` (+ `/ready` event services), [`NodeKind`].
//! - [`payload`]: the `#[repr(C)]` payload types shared by every process, with their layout.
//! - [`node`]: per-cell iceoryx2 `Config` (own prefix and root directory), [`open_node`],
//!   [`cleanup_stale`] for the resources of killed processes.
//! - [`channel`]: [`Sender`] (publish + notify) and [`Receiver`] (poll, or block on the event
//!   with a timeout), [`wait_any`] over several receivers.
//! - [`IpcError`]: every failure, naming the cell or service.

pub mod channel;
pub mod names;
pub mod node;
pub mod payload;

mod error;

pub use channel::{wait_any, Receiver, Sender, Waitable};
pub use error::IpcError;
pub use names::{IpcConfig, NodeKind, Topic};
pub use node::{
    cleanup_stale, iceoryx2_config, node_census, open_node, remove_cell_files, IpcNode, NodeCensus,
};
pub use payload::{
    CommandKind, EstimateKind, EstimateMsg, EstimateStatus, GripperSample, Heartbeat, Message,
    ResultStatus, SampleKind, SkillCommand, SkillResult, SqueezeVerdict,
};
