//! SPOAC's iceoryx2 transport and a bare iceoryx2 service: the receiver of a
//! cell, and the services both ends open.

use std::path::Path;
use std::time::{Duration, Instant};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use spoac_ipc_schema::services::{CEA_SNAPSHOT, Topic, service_name};
use spoac_ipc_schema::{Ipc, PortError, Role, Transport};

use super::peer::{peer_args, spawn_peer};
use super::{MESSAGE_TIMEOUT, Mode, PathKind, Plan, RAW_SERVICE_PATH, Size, mismatch};
use crate::BenchError;
use crate::machine::monotonic_ns;
use crate::payload::BenchPayload;
use crate::process;
use crate::stats::Latency;

/// The benchmark topic for `P`: the QoS of `cea/snapshot`, retyped (each cell
/// has its own group, so nothing else lives on it).
pub(super) fn topic<P: BenchPayload>() -> Topic<P> {
    CEA_SNAPSHOT.retyped::<P>()
}

/// The bare service for `iceoryx2-raw`: same QoS as [`topic`], no event.
pub(super) fn raw_service<P: BenchPayload>(
    transport: &Transport,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, P, ()>, BenchError> {
    let topic = topic::<P>();
    let full = service_name(transport.group(), RAW_SERVICE_PATH);
    let failed = |message: String| BenchError::Failed { what: format!("opening {full}"), message };
    let name = ServiceName::new(&full).map_err(|e| failed(format!("{e:?}")))?;
    transport
        .node()
        .service_builder(&name)
        .publish_subscribe::<P>()
        .history_size(topic.history)
        .subscriber_max_buffer_size(topic.subscriber_buffer)
        .max_publishers(topic.max_publishers)
        .max_subscribers(topic.max_subscribers)
        .enable_safe_overflow(topic.safe_overflow)
        .open_or_create()
        .map_err(|e| failed(format!("{e:?}")))
}

enum Receiver<P: BenchPayload> {
    Ours(Box<spoac_ipc_schema::TopicSubscriber<P>>),
    Raw(Subscriber<Ipc, P, ()>),
}

impl<P: BenchPayload> Receiver<P> {
    fn receive(&self) -> Result<Option<Sample<Ipc, P, ()>>, PortError> {
        match self {
            Receiver::Ours(subscriber) => subscriber.receive(),
            Receiver::Raw(subscriber) => subscriber.receive().map_err(PortError::Receive),
        }
    }
}

pub(super) fn iceoryx2_cell<P: BenchPayload>(
    exe: &Path,
    group: &str,
    path: PathKind,
    mode: Mode,
    size: Size,
    plan: &Plan,
) -> Result<Latency, BenchError> {
    let transport = Transport::open(group, Role::Bench)?;
    let receiver = match path {
        PathKind::Iceoryx2 => Receiver::Ours(Box::new(transport.subscriber(&topic::<P>())?)),
        _ => Receiver::Raw(raw_service::<P>(&transport)?.subscriber_builder().create().map_err(|e| {
            BenchError::Failed { what: "creating the raw subscriber".into(), message: format!("{e:?}") }
        })?),
    };
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| BenchError::Failed { what: "creating a waitset".into(), message: format!("{e:?}") })?;
    let _guard = match (&receiver, mode) {
        (Receiver::Ours(subscriber), Mode::Event) => {
            Some(waitset.attach_notification(subscriber.listener()).map_err(|e| BenchError::Failed {
                what: "attaching the wake-up listener".into(),
                message: format!("{e:?}"),
            })?)
        }
        _ => None,
    };
    let template = P::template();
    let mut peer = spawn_peer(exe, &peer_args(path, mode, size, group, "-", plan))?;
    let port = |e: PortError| BenchError::Failed { what: format!("{} receive", path.as_str()), message: e.to_string() };
    let mut latency = Latency::new();
    for sequence in 0..plan.total() as u64 {
        process::go(&mut peer)?;
        let start = Instant::now();
        let mut spins = 0u32;
        let sample = loop {
            if let Some(sample) = receiver.receive().map_err(port)? {
                break sample;
            }
            match mode {
                Mode::Busy => {
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1 << 16) && start.elapsed() > MESSAGE_TIMEOUT {
                        return Err(peer.failure("sent nothing within the message timeout").into());
                    }
                    std::hint::spin_loop();
                }
                Mode::Event => {
                    waitset
                        .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, MESSAGE_TIMEOUT)
                        .map_err(|e| BenchError::Failed { what: "waitset wait".into(), message: format!("{e:?}") })?;
                    if start.elapsed() > MESSAGE_TIMEOUT {
                        return Err(peer.failure("sent nothing within the message timeout").into());
                    }
                }
            }
        };
        let received = monotonic_ns();
        let header = sample.payload().header();
        if !sample.payload().verify(&template, sequence) {
            return Err(mismatch(path.as_str(), sequence, header));
        }
        if sequence >= plan.warmup as u64 {
            latency.record_interval(header.sent_ns, received);
        }
        drop(sample);
        if let Receiver::Ours(subscriber) = &receiver {
            // Every send notifies; drop the wake-up of this message (busy mode too,
            // so the event's buffer never fills).
            let _ = subscriber.clear_wakeups();
        }
    }
    process::finish(peer, Duration::from_secs(10))?;
    Ok(latency)
}
