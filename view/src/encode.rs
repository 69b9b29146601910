//! Any Foxglove message as schema + bytes, for a writer that controls its own
//! channels and times (an MCAP writer with publish and log time), and the time
//! conversion every message uses.

use std::borrow::Cow;

use foxglove::Encode;
use foxglove::messages::Timestamp;

use crate::ViewError;

/// One message as an MCAP writer needs it: the channel's schema and encoding, and
/// the message's bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodedMessage {
    /// Schema name (`foxglove.SceneUpdate`, `spoac.v1.PlanText`).
    pub schema_name: String,
    /// Schema encoding (`protobuf` for the well-known types, `jsonschema`).
    pub schema_encoding: String,
    /// The schema itself (a serialised `FileDescriptorSet`, or a JSON Schema).
    pub schema_data: Cow<'static, [u8]>,
    /// Message encoding (`protobuf`, `json`).
    pub message_encoding: String,
    /// The encoded message.
    pub bytes: Vec<u8>,
}

/// Encodes `message` with its schema. The well-known types report schema encoding
/// and message encoding `protobuf` and a static descriptor set, so `schema_data`
/// borrows and a writer may register it once per channel.
pub fn encode_message<M: Encode>(message: &M) -> Result<EncodedMessage, ViewError> {
    let schema = M::get_schema().ok_or(ViewError::NoSchema { type_name: std::any::type_name::<M>() })?;
    let mut bytes = Vec::with_capacity(message.encoded_len().unwrap_or(256));
    message
        .encode(&mut bytes)
        .map_err(|e| ViewError::Encode { schema: schema.name.clone(), message: e.to_string() })?;
    Ok(EncodedMessage {
        schema_name: schema.name,
        schema_encoding: schema.encoding,
        schema_data: schema.data,
        message_encoding: M::get_message_encoding(),
        bytes,
    })
}

/// `ns` nanoseconds as a Foxglove time (seconds and nanoseconds on the same
/// clock); past the range of `u32` seconds (year 2106) it saturates.
pub fn timestamp(ns: u64) -> Timestamp {
    let sec = ns / 1_000_000_000;
    match u32::try_from(sec) {
        Ok(sec) => Timestamp::new(sec, (ns % 1_000_000_000) as u32),
        Err(_) => Timestamp::MAX,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_split_nanoseconds_and_saturate() {
        let t = timestamp(3_000_000_007);
        assert_eq!((t.sec(), t.nsec()), (3, 7));
        assert_eq!(t.total_nanos(), 3_000_000_007);
        assert_eq!(timestamp(0), Timestamp::MIN);
        assert_eq!(timestamp(u64::MAX), Timestamp::MAX);
    }
}
