//! Reading a recording back: every message in log-time order, the metadata, and
//! where a file cut short ends.
//!
//! The reader uses the `mcap` crate's linear reader with chunk CRCs checked and the
//! end magic not required, so a file whose recorder was killed reads up to its
//! last complete chunk, and [`End::Truncated`] says where it stopped and why.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::read::Options;
use mcap::records::Record;
use spoac_ipc_schema::exact::{ExactBytes, ExactError};

use crate::channels::{EXACT_ENCODING, METADATA_NAME, RECORDED_TOPICS, recorded_schemas};

/// Reading a recording failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read recording {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not MCAP at all.
    #[error("{path} is not an MCAP recording: it does not start with the MCAP magic bytes")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file is MCAP but its header or first records are damaged.
    #[error("{path}: damaged MCAP header")]
    Header {
        /// The file.
        path: PathBuf,
        /// What the MCAP reader said.
        #[source]
        source: mcap::McapError,
    },
    /// A service was recorded with another schema version than this build reads.
    #[error(
        "{path}: channel {topic} was recorded as {found}, but this build reads {expected}: \
         replay it with the SPOAC version that recorded it"
    )]
    SchemaMismatch {
        /// The file.
        path: PathBuf,
        /// The channel.
        topic: String,
        /// The schema in the file.
        found: String,
        /// The schema of this build.
        expected: &'static str,
    },
    /// A message does not decode as its schema.
    #[error("{path}: message {index} on {topic} at {log_ns} ns does not decode")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The channel.
        topic: String,
        /// Index of the message in the file.
        index: usize,
        /// Its log time.
        log_ns: u64,
        /// Why.
        #[source]
        source: Box<DecodeError>,
    },
}

/// Why one message does not decode.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// Exact bytes of a hot-path payload are invalid.
    #[error(transparent)]
    Exact(#[from] ExactError),
    /// A postcard document is invalid.
    #[error(transparent)]
    Postcard(#[from] spoac_ipc_schema::docs::CodecError),
    /// A JSON document is invalid.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// The message's channel has another schema than asked for.
    #[error("schema {found}, expected {expected}")]
    Schema {
        /// In the file.
        found: String,
        /// Asked for.
        expected: &'static str,
    },
}

/// How the file ends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum End {
    /// Summary and footer are there: the recorder finished.
    Complete,
    /// The file stops early (recorder killed, disk full): everything before the
    /// first damaged or missing record was read.
    Truncated {
        /// Bytes of the file.
        file_bytes: u64,
        /// What the reader found where the file stops being readable.
        reason: String,
    },
}

impl core::fmt::Display for End {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            End::Complete => f.write_str("complete"),
            End::Truncated { file_bytes, reason } => {
                write!(
                    f,
                    "cut short: readable up to its last complete chunk ({file_bytes} bytes in the file; {reason})"
                )
            }
        }
    }
}

/// One recorded message.
#[derive(Debug, Clone)]
pub struct Message {
    /// Channel topic (`cea/events`, `/scene`).
    pub topic: String,
    /// Schema name, if the channel has one.
    pub schema: Option<String>,
    /// Message encoding.
    pub encoding: String,
    /// When the recorder received it (Unix ns).
    pub log_ns: u64,
    /// When it was sent (Unix ns).
    pub publish_ns: u64,
    /// The bytes.
    pub data: Vec<u8>,
}

impl Message {
    /// Decodes a hot-path payload, checking the schema name first.
    pub fn decode<T: ExactBytes>(&self) -> Result<Box<T>, DecodeError> {
        match &self.schema {
            Some(found) if found == T::SCHEMA => Ok(T::decode(&self.data)?),
            found => Err(DecodeError::Schema { found: found.clone().unwrap_or_default(), expected: T::SCHEMA }),
        }
    }

    /// Decodes a postcard document.
    pub fn document<T: serde::de::DeserializeOwned>(&self) -> Result<T, DecodeError> {
        Ok(spoac_ipc_schema::docs::decode(&self.data)?)
    }
}

/// A channel's schema and encodings, as the file declares them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelDef {
    /// Schema name (empty when the channel has none).
    pub schema_name: String,
    /// Schema encoding.
    pub schema_encoding: String,
    /// Schema data.
    pub schema_data: Vec<u8>,
    /// Message encoding.
    pub message_encoding: String,
}

/// A recording read into memory.
#[derive(Debug)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// The `spoac` metadata record (group, clock offset, versions).
    pub metadata: BTreeMap<String, String>,
    /// Every channel that has a message, by topic.
    pub channels: BTreeMap<String, ChannelDef>,
    /// Every readable message, in file order (log-time order within a recorder run).
    pub messages: Vec<Message>,
    /// How the file ends.
    pub end: End,
}

impl Recording {
    /// Reads `path`: refuses a file that is not MCAP or that was recorded with
    /// another schema version; reads a file cut short up to its last complete chunk.
    pub fn open(path: &Path) -> Result<Recording, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io { path: path.to_owned(), source })?;
        Recording::from_bytes(path, &bytes)
    }

    /// Reads a recording held in memory (`path` names it in errors).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, ReadError> {
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(ReadError::NotMcap { path: path.to_owned() });
        }
        let metadata = read_metadata(path, bytes)?;
        let options = Options::IgnoreEndMagic | Options::ValidateChunkCrcs;
        let stream = mcap::MessageStream::new_with_options(bytes, options)
            .map_err(|source| ReadError::Header { path: path.to_owned(), source })?;
        let mut messages = Vec::new();
        let mut channels = BTreeMap::new();
        let mut failure = None;
        for item in stream {
            match item {
                Ok(m) => messages.push(Message {
                    topic: {
                        if !channels.contains_key(&m.channel.topic) {
                            let schema = m.channel.schema.as_ref();
                            channels.insert(
                                m.channel.topic.clone(),
                                ChannelDef {
                                    schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                                    schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                                    schema_data: schema.map(|s| s.data.to_vec()).unwrap_or_default(),
                                    message_encoding: m.channel.message_encoding.clone(),
                                },
                            );
                        }
                        m.channel.topic.clone()
                    },
                    schema: m.channel.schema.as_ref().map(|s| s.name.clone()),
                    encoding: m.channel.message_encoding.clone(),
                    log_ns: m.log_time,
                    publish_ns: m.publish_time,
                    data: m.data.into_owned(),
                }),
                Err(e) => {
                    failure = Some(e.to_string());
                    break;
                }
            }
        }
        let complete = failure.is_none() && bytes.ends_with(mcap::MAGIC) && bytes.len() > 2 * mcap::MAGIC.len();
        let end = if complete {
            End::Complete
        } else {
            let reason = failure.unwrap_or_else(|| "no summary and footer".to_owned());
            End::Truncated { file_bytes: bytes.len() as u64, reason }
        };
        let recording = Recording { path: path.to_owned(), metadata, channels, messages, end };
        recording.check_schemas()?;
        Ok(recording)
    }

    /// Every recorded service must carry this build's schema.
    fn check_schemas(&self) -> Result<(), ReadError> {
        let expected: BTreeMap<&str, &'static str> =
            RECORDED_TOPICS.iter().copied().zip(recorded_schemas().map(|(name, _)| name)).collect();
        let mut seen = std::collections::BTreeSet::new();
        for message in self.messages.iter().filter(|m| m.encoding == EXACT_ENCODING) {
            if !seen.insert(message.topic.as_str()) {
                continue;
            }
            let found = message.schema.clone().unwrap_or_default();
            match expected.get(message.topic.as_str()) {
                Some(want) if *want == found => {}
                Some(want) => {
                    return Err(ReadError::SchemaMismatch {
                        path: self.path.clone(),
                        topic: message.topic.clone(),
                        found,
                        expected: want,
                    });
                }
                None => {}
            }
        }
        Ok(())
    }

    /// The process group the recording was made of.
    pub fn group(&self) -> Option<&str> {
        self.metadata.get("group").map(String::as_str)
    }

    /// The messages of `topic`, in order, with their index in [`Recording::messages`].
    pub fn topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = (usize, &'a Message)> + 'a {
        self.messages.iter().enumerate().filter(move |(_, m)| m.topic == topic)
    }

    /// Decodes message `index` as `T`, naming it on failure.
    pub fn decode<T: ExactBytes>(&self, index: usize) -> Result<Box<T>, ReadError> {
        let message = &self.messages[index];
        message.decode::<T>().map_err(|source| ReadError::Decode {
            path: self.path.clone(),
            topic: message.topic.clone(),
            index,
            log_ns: message.log_ns,
            source: Box::new(source),
        })
    }

    /// First and last log time (Unix ns), if any message was read.
    pub fn span(&self) -> Option<(u64, u64)> {
        let first = self.messages.iter().map(|m| m.log_ns).min()?;
        let last = self.messages.iter().map(|m| m.log_ns).max()?;
        Some((first, last))
    }
}

/// The `spoac` metadata record, found by scanning records from the start (the
/// writer puts it first, before any chunk).
fn read_metadata(path: &Path, bytes: &[u8]) -> Result<BTreeMap<String, String>, ReadError> {
    let reader = mcap::read::LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .map_err(|source| ReadError::Header { path: path.to_owned(), source })?;
    for record in reader {
        match record {
            Ok(Record::Metadata(m)) if m.name == METADATA_NAME => return Ok(m.metadata),
            Ok(Record::Chunk { .. }) | Err(_) => break,
            Ok(_) => {}
        }
    }
    Ok(BTreeMap::new())
}
