//! Writing a recording: an MCAP file with zstd chunks, one channel per recorded
//! service and document, and the metadata record that names the group.
//!
//! Chunks are closed and flushed at least every [`FLUSH_PERIOD`], so a recorder
//! killed with -9 (or a full disk) leaves a file readable up to its last complete
//! chunk: at most that much is lost.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Duration;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use crate::channels::{
    EXACT_ENCODING, LAYOUT_ENCODING, METADATA_NAME, PROFILE, RECORDED_TOPICS, STATS_JSON_SCHEMA, STATS_SCHEMA,
    STATS_TOPIC, recorded_schemas,
};

/// Longest time data waits in an open chunk.
pub const FLUSH_PERIOD: Duration = Duration::from_secs(1);
/// Uncompressed bytes per chunk: about five full snapshots.
pub const CHUNK_SIZE: u64 = 1 << 20;

/// Writing the recording failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The file could not be created.
    #[error("cannot create recording {path}")]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed (disk full, closed file).
    #[error("writing recording {path} failed")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: mcap::McapError,
    },
}

/// How a file is chunked and compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Packing {
    /// While recording: small chunks ([`CHUNK_SIZE`]), fast zstd, so a killed
    /// recorder loses little and the recorder keeps up.
    Live,
    /// For keeping (a test's fixture): one big chunk per [`ARCHIVE_CHUNK_SIZE`] at
    /// a high zstd level, so consecutive snapshots compress against each other.
    Archive,
}

/// Uncompressed bytes per chunk of an [`Packing::Archive`] file.
pub const ARCHIVE_CHUNK_SIZE: u64 = 1 << 30;
/// zstd level of an [`Packing::Archive`] file.
pub const ARCHIVE_ZSTD_LEVEL: u32 = 19;

/// Who made the recording: the metadata record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingInfo {
    /// The process group.
    pub group: String,
    /// `CLOCK_REALTIME − CLOCK_MONOTONIC` at the start (ns): payload stamps are
    /// monotonic, MCAP times are Unix times; this maps one onto the other.
    pub monotonic_to_unix_ns: i128,
}

/// A channel a message is written to: a recorded service or one added later.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelId(u16);

/// An open recording.
pub struct RecordingWriter {
    path: PathBuf,
    mcap: Writer<BufWriter<File>>,
    topics: Vec<u16>,
    stats: u16,
    extra: BTreeMap<String, u16>,
    sequence: u32,
}

impl core::fmt::Debug for RecordingWriter {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RecordingWriter").field("path", &self.path).finish_non_exhaustive()
    }
}

impl RecordingWriter {
    /// Creates `path` (replacing it), writes the header, the metadata and the
    /// schema and channel of every recorded service.
    pub fn create(path: &Path, info: &RecordingInfo) -> Result<RecordingWriter, WriteError> {
        RecordingWriter::create_packed(path, info, Packing::Live)
    }

    /// [`RecordingWriter::create`] with another packing.
    pub fn create_packed(path: &Path, info: &RecordingInfo, packing: Packing) -> Result<RecordingWriter, WriteError> {
        let file = File::create(path).map_err(|source| WriteError::Create { path: path.to_owned(), source })?;
        let mcap_error = |source| WriteError::Mcap { path: path.to_owned(), source };
        let options = WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("spoac-record ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd));
        let options = match packing {
            Packing::Live => options.chunk_size(Some(CHUNK_SIZE)),
            Packing::Archive => options.chunk_size(Some(ARCHIVE_CHUNK_SIZE)).compression_level(ARCHIVE_ZSTD_LEVEL),
        };
        let mut mcap = options.create(BufWriter::new(file)).map_err(mcap_error)?;
        let metadata = BTreeMap::from([
            ("group".to_owned(), info.group.clone()),
            ("monotonic_to_unix_ns".to_owned(), info.monotonic_to_unix_ns.to_string()),
            ("schema_version".to_owned(), spoac_ipc_schema::SCHEMA_VERSION.to_string()),
            ("spoac".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
        ]);
        mcap.write_metadata(&Metadata { name: METADATA_NAME.to_owned(), metadata }).map_err(mcap_error)?;
        let mut topics = Vec::with_capacity(RECORDED_TOPICS.len());
        for (path, (schema, layout)) in RECORDED_TOPICS.iter().zip(recorded_schemas()) {
            let schema_id = mcap.add_schema(schema, LAYOUT_ENCODING, layout.as_bytes()).map_err(mcap_error)?;
            topics.push(mcap.add_channel(schema_id, path, EXACT_ENCODING, &BTreeMap::new()).map_err(mcap_error)?);
        }
        let schema_id =
            mcap.add_schema(STATS_SCHEMA, "jsonschema", STATS_JSON_SCHEMA.as_bytes()).map_err(mcap_error)?;
        let stats = mcap.add_channel(schema_id, STATS_TOPIC, "json", &BTreeMap::new()).map_err(mcap_error)?;
        Ok(RecordingWriter { path: path.to_owned(), mcap, topics, stats, extra: BTreeMap::new(), sequence: 0 })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn error(&self, source: mcap::McapError) -> WriteError {
        WriteError::Mcap { path: self.path.clone(), source }
    }

    /// The channel of recorded service `id` ([`crate::channels::TopicId`]).
    pub fn topic(&self, id: usize) -> ChannelId {
        ChannelId(self.topics[id])
    }

    /// The recorder's statistics channel.
    pub fn stats_channel(&self) -> ChannelId {
        ChannelId(self.stats)
    }

    /// The channel `topic`, added with its schema on first use (a recorded
    /// service's channel exists from the start).
    pub fn channel(
        &mut self,
        topic: &str,
        schema: Option<(&str, &str, &[u8])>,
        message_encoding: &str,
    ) -> Result<ChannelId, WriteError> {
        if let Some(id) = RECORDED_TOPICS.iter().position(|p| *p == topic) {
            return Ok(self.topic(id));
        }
        if let Some(id) = self.extra.get(topic) {
            return Ok(ChannelId(*id));
        }
        let schema_id = match schema {
            Some((name, encoding, data)) => self.mcap.add_schema(name, encoding, data).map_err(|e| self.error(e))?,
            None => 0,
        };
        let id =
            self.mcap.add_channel(schema_id, topic, message_encoding, &BTreeMap::new()).map_err(|e| self.error(e))?;
        self.extra.insert(topic.to_owned(), id);
        Ok(ChannelId(id))
    }

    /// Writes one message: `publish_ns` when it was sent, `log_ns` when the recorder
    /// received it (both Unix ns).
    pub fn write(&mut self, channel: ChannelId, publish_ns: u64, log_ns: u64, data: &[u8]) -> Result<(), WriteError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel.0,
            sequence: self.sequence,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        self.mcap.write_to_known_channel(&header, data).map_err(|e| self.error(e))
    }

    /// Closes the open chunk and writes it out.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.mcap.flush().map_err(|e| self.error(e))
    }

    /// Writes the summary and footer: the file is complete.
    pub fn finish(mut self) -> Result<(), WriteError> {
        self.mcap.finish().map_err(|e| self.error(e))?;
        Ok(())
    }
}

/// `CLOCK_REALTIME` now (ns since the Unix epoch).
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// `CLOCK_REALTIME − CLOCK_MONOTONIC` now (ns).
pub fn monotonic_to_unix_ns() -> i128 {
    i128::from(unix_ns()) - i128::from(spoac_ipc_schema::monotonic_ns())
}

/// A monotonic stamp as Unix ns, by `offset` ([`monotonic_to_unix_ns`]).
pub fn to_unix(monotonic_ns: u64, offset: i128) -> u64 {
    (i128::from(monotonic_ns) + offset).clamp(0, i128::from(u64::MAX)) as u64
}

/// Writes `recording` (as read, perhaps edited in memory) to a new file `path`
/// with the same channels, times and metadata: how a test edits a recording.
pub fn rewrite(recording: &crate::Recording, path: &Path) -> Result<(), WriteError> {
    rewrite_packed(recording, path, Packing::Live, |_| true)
}

/// Writes the messages of `recording` that `keep` accepts to `path`, packed so.
pub fn rewrite_packed(
    recording: &crate::Recording,
    path: &Path,
    packing: Packing,
    keep: impl Fn(&crate::Message) -> bool,
) -> Result<(), WriteError> {
    let offset = recording.metadata.get("monotonic_to_unix_ns").and_then(|v| v.parse().ok()).unwrap_or(0);
    let info = RecordingInfo { group: recording.group().unwrap_or_default().to_owned(), monotonic_to_unix_ns: offset };
    let mut file = RecordingWriter::create_packed(path, &info, packing)?;
    for message in recording.messages.iter().filter(|m| keep(m)) {
        let def = &recording.channels[&message.topic];
        let schema = (!def.schema_name.is_empty()).then_some((
            def.schema_name.as_str(),
            def.schema_encoding.as_str(),
            def.schema_data.as_slice(),
        ));
        let channel = file.channel(&message.topic, schema, &def.message_encoding)?;
        file.write(channel, message.publish_ns, message.log_ns, &message.data)?;
    }
    file.finish()
}
