//! [`IpcError`]: what failed in the IPC layer, and on which cell or service.

use std::time::Duration;

/// A failure of the IPC layer. iceoryx2's own error enums are kept as their `Debug` text in
/// `cause`.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A cell or arm name breaks the naming rules (see [`IpcConfig`](super::IpcConfig)).
    #[error("invalid {what} {value:?}: {reason}")]
    InvalidName {
        what: &'static str,
        value: String,
        reason: &'static str,
    },
    /// Setting up, listing or cleaning the nodes of a cell failed.
    #[error("cell {cell:?}: {op} failed: {cause}")]
    Node {
        cell: String,
        op: &'static str,
        cause: String,
    },
    /// Opening a service or port, sending or receiving failed.
    #[error("service {service:?}: {op} failed: {cause}")]
    Service {
        service: String,
        op: &'static str,
        cause: String,
    },
    /// A lossless send gave up: a subscriber's buffer stayed full (it is stuck or dead).
    #[error("service {service:?}: a subscriber's buffer stayed full for {waited:?}; sample not delivered to it")]
    Backpressure { service: String, waited: Duration },
    /// Waiting on several receivers failed.
    #[error("waiting on {services:?}: {op} failed: {cause}")]
    Wait {
        services: Vec<String>,
        op: &'static str,
        cause: String,
    },
}
