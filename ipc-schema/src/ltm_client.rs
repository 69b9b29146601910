//! The client side of `ltm/query`: one question to `spoac ltm`, encoded with
//! postcard, resent every [`LTM_RETRY`] until it is answered or the timeout passes
//! (a role process may start before long-term memory is up). Cold path only.

use core::time::Duration;
use std::time::Instant;

use crate::docs::{self, CodecError, LtmRequest, LtmResponse, ScenarioDefinition};
use crate::services;
use crate::transport::{PortError, Transport, TransportError, wait_response_bytes};

/// How long one request waits before it is sent again.
pub const LTM_RETRY: Duration = Duration::from_millis(500);

/// Asking long-term memory failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LtmQueryError {
    /// The `ltm/query` client could not be opened.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Sending or receiving failed.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The request or the answer could not be (de)coded.
    #[error(transparent)]
    Codec(#[from] CodecError),
    /// Nobody answered.
    #[error("no answer from `spoac ltm` in group {group:?} within {timeout:?} (is it running?)")]
    NoAnswer {
        /// The group asked.
        group: String,
        /// How long it waited.
        timeout: Duration,
    },
    /// Long-term memory answered something other than what was asked for.
    #[error("long-term memory answered {0:?}")]
    Unexpected(Box<LtmResponse>),
}

/// Sends `request` to the group's long-term memory and returns its answer.
pub fn ask_ltm(transport: &Transport, request: &LtmRequest, timeout: Duration) -> Result<LtmResponse, LtmQueryError> {
    let client = transport.byte_client(&services::LTM_QUERY)?;
    let bytes = docs::encode(request)?;
    let deadline = Instant::now() + timeout;
    loop {
        let pending = client.request_bytes(&bytes)?;
        let wait = LTM_RETRY.min(deadline.saturating_duration_since(Instant::now())).max(Duration::from_millis(1));
        if let Some(response) = wait_response_bytes(&pending, wait)? {
            return Ok(docs::decode(response.payload())?);
        }
        if Instant::now() >= deadline {
            return Err(LtmQueryError::NoAnswer { group: transport.group().to_owned(), timeout });
        }
    }
}

/// getScenario through [`ask_ltm`].
pub fn get_scenario(transport: &Transport, name: &str, timeout: Duration) -> Result<ScenarioDefinition, LtmQueryError> {
    match ask_ltm(transport, &LtmRequest::GetScenario(name.to_owned()), timeout)? {
        LtmResponse::Scenario(scenario) => Ok(scenario),
        other => Err(LtmQueryError::Unexpected(Box::new(other))),
    }
}
