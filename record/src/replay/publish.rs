//! `spoac replay FILE --group G`: the recorded messages published into a group
//! with their recorded spacing (scaled by a rate), or as fast as possible, so that
//! any role can be fed a recorded run.

use core::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use spoac_ipc_schema::services::{self, Topic};
use spoac_ipc_schema::{
    CeaCommand, CeaEvent, InPlace, LoopStats, MotorCommand, PlanCommand, PlannerEvent, SensorFrame, StmSnapshot,
    TopicPublisher, Transport, TransportError,
};

use crate::channels::RECORDED_TOPICS;
use crate::reader::{ReadError, Recording};
use crate::recorder::Recorded;

/// How long the ports stay open after the last message, so that the group's
/// subscribers take the tail of the replay: a sample nobody has taken yet goes
/// with its publisher.
pub const DRAIN: Duration = Duration::from_millis(500);

/// How fast to replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rate {
    /// Recorded spacing divided by this factor (1.0 = as recorded).
    Times(f64),
    /// No waiting between messages.
    AsFastAsPossible,
}

/// Replaying into a group failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PublishError {
    /// A publisher could not be opened (the group already has one for a service
    /// that allows one: replay into a group without that role).
    #[error("cannot publish {topic} into the group")]
    Transport {
        /// The service.
        topic: String,
        /// Why.
        #[source]
        source: TransportError,
    },
    /// A topic asked for is not a recorded service.
    #[error("{topic:?} is not a recorded service; recorded are: {known}")]
    UnknownTopic {
        /// Asked for.
        topic: String,
        /// The recorded services.
        known: String,
    },
    /// A message of the recording does not decode.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Sending failed.
    #[error("sending on {topic} failed: {error}")]
    Send {
        /// The service.
        topic: &'static str,
        /// The port error.
        error: spoac_ipc_schema::PortError,
    },
}

/// What a replay sent.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Published {
    /// Messages sent, per service in [`RECORDED_TOPICS`] order.
    pub sent: Vec<u64>,
    /// The replay was stopped before the end.
    pub interrupted: bool,
}

/// Checks a `--topics` list against the recorded services.
pub fn parse_topics(list: &[String]) -> Result<Vec<&'static str>, PublishError> {
    if list.is_empty() {
        return Ok(RECORDED_TOPICS.to_vec());
    }
    list.iter()
        .map(|t| {
            RECORDED_TOPICS
                .iter()
                .copied()
                .find(|p| p == t)
                .ok_or_else(|| PublishError::UnknownTopic { topic: t.clone(), known: RECORDED_TOPICS.join(", ") })
        })
        .collect()
}

enum Port {
    Snapshot(TopicPublisher<StmSnapshot>),
    Event(TopicPublisher<CeaEvent>),
    Command(TopicPublisher<CeaCommand>),
    Stats(TopicPublisher<LoopStats>),
    PlanCommand(TopicPublisher<PlanCommand>),
    PlanEvent(TopicPublisher<PlannerEvent>),
    Sensors(TopicPublisher<SensorFrame>),
    Motor(TopicPublisher<MotorCommand>),
}

fn open<T: Recorded>(transport: &Transport, topic: &Topic<T>) -> Result<TopicPublisher<T>, PublishError> {
    transport.publisher(topic).map_err(|source| PublishError::Transport { topic: topic.path.to_owned(), source })
}

fn open_port(transport: &Transport, path: &str) -> Result<Port, PublishError> {
    Ok(match path {
        p if p == services::CEA_SNAPSHOT.path => Port::Snapshot(open(transport, &services::CEA_SNAPSHOT)?),
        p if p == services::CEA_EVENTS.path => Port::Event(open(transport, &services::CEA_EVENTS)?),
        p if p == services::CEA_COMMANDS.path => Port::Command(open(transport, &services::CEA_COMMANDS)?),
        p if p == services::CEA_STATS.path => Port::Stats(open(transport, &services::CEA_STATS)?),
        p if p == services::PLAN_COMMANDS.path => Port::PlanCommand(open(transport, &services::PLAN_COMMANDS)?),
        p if p == services::PLAN_EVENTS.path => Port::PlanEvent(open(transport, &services::PLAN_EVENTS)?),
        p if p == services::ROBOT_SENSORS.path => Port::Sensors(open(transport, &services::ROBOT_SENSORS)?),
        _ => Port::Motor(open(transport, &services::ROBOT_COMMANDS)?),
    })
}

/// Sends a decoded payload from its box, copying it straight into the loaned sample.
fn send<T: Recorded + Copy>(port: &TopicPublisher<T>, value: &T, topic: &'static str) -> Result<(), PublishError> {
    port.publish_in_place(|slot| {
        slot.write(*value);
        // SAFETY: the whole value was written.
        unsafe { InPlace::written() }
    })
    .map(|_| ())
    .map_err(|error| PublishError::Send { topic, error })
}

/// Publishes the messages of `topics` from `recording` into the group of
/// `transport`, until the end or `stop`; at the end the ports stay open for
/// [`DRAIN`].
pub fn publish(
    recording: &Recording,
    transport: &Transport,
    topics: &[&'static str],
    rate: Rate,
    stop: &AtomicBool,
) -> Result<Published, PublishError> {
    let mut ports = Vec::new();
    for path in topics {
        ports.push((*path, open_port(transport, path)?));
    }
    let mut published = Published { sent: vec![0; RECORDED_TOPICS.len()], interrupted: false };
    let start = Instant::now();
    let first = recording.span().map_or(0, |(a, _)| a);
    for (index, message) in recording.messages.iter().enumerate() {
        let Some((path, port)) = ports.iter().find(|(p, _)| *p == message.topic) else { continue };
        if stop.load(Ordering::SeqCst) {
            published.interrupted = true;
            break;
        }
        if let Rate::Times(factor) = rate {
            let due = start + Duration::from_secs_f64(message.log_ns.saturating_sub(first) as f64 / 1e9 / factor);
            while Instant::now() < due && !stop.load(Ordering::SeqCst) {
                std::thread::sleep((due - Instant::now()).min(Duration::from_millis(50)));
            }
        }
        match port {
            Port::Snapshot(p) => send(p, &*recording.decode::<StmSnapshot>(index)?, path)?,
            Port::Event(p) => send(p, &*recording.decode::<CeaEvent>(index)?, path)?,
            Port::Command(p) => send(p, &*recording.decode::<CeaCommand>(index)?, path)?,
            Port::Stats(p) => send(p, &*recording.decode::<LoopStats>(index)?, path)?,
            Port::PlanCommand(p) => send(p, &*recording.decode::<PlanCommand>(index)?, path)?,
            Port::PlanEvent(p) => send(p, &*recording.decode::<PlannerEvent>(index)?, path)?,
            Port::Sensors(p) => send(p, &*recording.decode::<SensorFrame>(index)?, path)?,
            Port::Motor(p) => send(p, &*recording.decode::<MotorCommand>(index)?, path)?,
        }
        if let Some(i) = RECORDED_TOPICS.iter().position(|p| p == path) {
            published.sent[i] += 1;
        }
    }
    let drained = Instant::now() + DRAIN;
    while !published.interrupted && Instant::now() < drained && !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(published)
}
