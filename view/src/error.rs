//! The view's errors.

use std::net::SocketAddr;

/// Starting the live view or encoding a message failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The tokio runtime the live server runs on could not be created.
    #[error("cannot create the live view's tokio runtime: {0}")]
    Runtime(#[source] std::io::Error),
    /// The Foxglove WebSocket server did not start (typically: the port is taken).
    #[error("cannot start the Foxglove WebSocket server on {addr}: {source}")]
    Start {
        /// The address asked for.
        addr: SocketAddr,
        /// What the SDK said.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// A message type without a schema (every type of this crate has one).
    #[error("{type_name} has no schema, so a reader could not decode it")]
    NoSchema {
        /// The Rust type.
        type_name: &'static str,
    },
    /// Serialising a message failed.
    #[error("cannot encode a {schema} message: {message}")]
    Encode {
        /// Its schema name.
        schema: String,
        /// What the encoder said.
        message: String,
    },
}
