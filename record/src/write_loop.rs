//! The recorder's write thread: takes [`Item`]s off the queue, writes them, and
//! writes the Foxglove channels derived from them.

use std::time::Instant;

use crossbeam::channel::{Receiver, RecvTimeoutError};

use crate::channels::{
    POSTCARD_ENCODING, SCENARIO_SCHEMA, SCENARIO_TOPIC, STEP_COSTS_SCHEMA, STEP_COSTS_TOPIC, TRUTH_SCHEMA, TRUTH_TOPIC,
};
use crate::foxglove::{Derive, Derived, Out};
use crate::recorder::Item;
use crate::writer::{FLUSH_PERIOD, RecordingWriter, WriteError};

/// Where the write thread puts what it gets.
#[derive(Debug)]
pub enum Sink {
    /// An MCAP file: every message, and the Foxglove channels derived from them.
    File(Box<RecordingWriter>),
    /// A live Foxglove WebSocket server: the derived channels only.
    Live(spoac_view::LiveView),
}

/// Writes until the queue's senders are gone, then finishes the file; returns its
/// size (0 for a live view).
pub fn write_loop(sink: Sink, items: &Receiver<Item>, foxglove: bool) -> Result<u64, WriteError> {
    match sink {
        Sink::File(file) => write_file(*file, items, foxglove),
        Sink::Live(live) => {
            publish_live(&live, items);
            live.stop();
            Ok(0)
        }
    }
}

/// Derives and publishes until the queue's senders are gone.
fn publish_live(live: &spoac_view::LiveView, items: &Receiver<Item>) {
    let mut derive = Derive::new();
    while let Ok(item) = items.recv() {
        let derived = match &item {
            Item::Message { topic, log_ns, bytes, .. } => derive.message(*topic, bytes, *log_ns),
            Item::Truth { log_ns, bytes } => derive.truth(bytes, *log_ns),
            Item::Scenario { .. } | Item::StepCosts { .. } | Item::Stats { .. } => Vec::new(),
        };
        for out in derived {
            match &out.message {
                Derived::Scene(m) => live.publish_scene(m, out.at_ns),
                Derived::Frames(m) => live.publish_frames(m, out.at_ns),
                Derived::Log(m) => live.publish_log(m, out.at_ns),
                Derived::Plan(m) => live.publish_plan(m, out.at_ns),
            }
        }
    }
}

fn write_file(mut file: RecordingWriter, items: &Receiver<Item>, foxglove: bool) -> Result<u64, WriteError> {
    let mut derive = foxglove.then(Derive::new);
    let mut next_flush = Instant::now() + FLUSH_PERIOD;
    loop {
        match items.recv_timeout(FLUSH_PERIOD) {
            Ok(item) => {
                let derived = write_item(&mut file, &item, derive.as_mut())?;
                for out in derived {
                    write_derived(&mut file, &out)?;
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if Instant::now() >= next_flush {
            next_flush = Instant::now() + FLUSH_PERIOD;
            file.flush()?;
        }
    }
    let path = file.path().to_owned();
    file.finish()?;
    Ok(std::fs::metadata(&path).map_or(0, |m| m.len()))
}

fn write_item(file: &mut RecordingWriter, item: &Item, derive: Option<&mut Derive>) -> Result<Vec<Out>, WriteError> {
    match item {
        Item::Message { topic, publish_ns, log_ns, bytes } => {
            file.write(file.topic(*topic), *publish_ns, *log_ns, bytes)?;
            Ok(derive.map(|d| d.message(*topic, bytes, *log_ns)).unwrap_or_default())
        }
        Item::Truth { log_ns, bytes } => {
            let channel = file.channel(TRUTH_TOPIC, Some((TRUTH_SCHEMA, "", &[])), POSTCARD_ENCODING)?;
            file.write(channel, *log_ns, *log_ns, bytes)?;
            Ok(derive.map(|d| d.truth(bytes, *log_ns)).unwrap_or_default())
        }
        Item::Scenario { log_ns, bytes } => {
            let channel = file.channel(SCENARIO_TOPIC, Some((SCENARIO_SCHEMA, "", &[])), POSTCARD_ENCODING)?;
            file.write(channel, *log_ns, *log_ns, bytes)?;
            Ok(Vec::new())
        }
        Item::StepCosts { log_ns, bytes } => {
            let channel = file.channel(STEP_COSTS_TOPIC, Some((STEP_COSTS_SCHEMA, "", &[])), POSTCARD_ENCODING)?;
            file.write(channel, *log_ns, *log_ns, bytes)?;
            Ok(Vec::new())
        }
        Item::Stats { log_ns, stats } => {
            let json = serde_json::to_vec(stats).unwrap_or_default();
            file.write(file.stats_channel(), *log_ns, *log_ns, &json)?;
            Ok(Vec::new())
        }
    }
}

/// A derived message that does not encode is left out (the raw channels keep what
/// it came from); one warning says so.
fn write_derived(file: &mut RecordingWriter, out: &Out) -> Result<(), WriteError> {
    let encoded = match out.encode() {
        Ok(e) => e,
        Err(e) => {
            tracing::warn!("recorder: {} not written: {e}", out.topic());
            return Ok(());
        }
    };
    let schema = (encoded.schema_name.as_str(), encoded.schema_encoding.as_str(), &*encoded.schema_data);
    let channel = file.channel(out.topic(), Some(schema), &encoded.message_encoding)?;
    file.write(channel, out.at_ns, out.at_ns, &encoded.bytes)
}
