//! The sender side of a cell: `spoac bench peer`, started by the receiver and
//! paced through its stdin.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::path::Path;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections as _;
use spoac_group::{ChildProcess, ReadyWhen};
use spoac_ipc_schema::{InPlace, Ipc, PortError, Role, StmSnapshot, Transport};

use super::iceoryx2::{raw_service, topic};
use super::{BENCH_PRIORITY, Mode, PEER_ROLE, PathKind, Plan, SENDER_CPU, Size, pause};
use crate::BenchError;
use crate::machine::{FifoGuard, monotonic_ns};
use crate::payload::{
    BenchHeader, BenchPayload, EmptySnapshot, Payload1K, Payload16K, Payload64, Payload64K, encode_frame,
    frame_capacity,
};
use crate::process::{self, GO, READY_TIMEOUT};

/// The command line of a `spoac bench peer` for one cell.
pub(super) fn peer_args<'a>(
    path: PathKind,
    mode: Mode,
    size: Size,
    group: &'a str,
    socket: &'a str,
    plan: &Plan,
) -> Vec<String> {
    vec![
        "bench".into(),
        "peer".into(),
        "--path".into(),
        path.as_str().into(),
        "--mode".into(),
        mode.as_str().into(),
        "--size".into(),
        size.as_str().into(),
        "--group".into(),
        group.into(),
        "--socket".into(),
        socket.into(),
        "--count".into(),
        plan.total().to_string(),
        "--gap-ns".into(),
        plan.gap_ns.to_string(),
        "--realtime".into(),
        plan.realtime.to_string(),
    ]
}

/// A sender peer pinned to [`SENDER_CPU`], once it printed its ready line.
pub(super) fn spawn_peer(exe: &Path, args: &[String]) -> Result<ChildProcess, BenchError> {
    let mut peer = process::spawn("sender peer", exe, args, Some(SENDER_CPU))?;
    peer.wait_ready(&ReadyWhen::role(PEER_ROLE), READY_TIMEOUT)?;
    Ok(peer)
}

/// What a `spoac bench peer` sender does.
#[derive(Debug, Clone)]
pub struct PeerSpec {
    /// Path (not crossbeam).
    pub path: PathKind,
    /// The receiver's mode: decides how the sender pauses.
    pub mode: Mode,
    /// Payload.
    pub size: Size,
    /// iceoryx2 group.
    pub group: String,
    /// Socket path for `uds`.
    pub socket: String,
    /// Messages to send.
    pub count: u64,
    /// Pause before each send (ns).
    pub gap_ns: u64,
    /// Send under SCHED_FIFO.
    pub realtime: bool,
}

/// Runs a sender peer: prints its ready line ([`PEER_ROLE`]), then sends one message per
/// [`GO`] byte on stdin until [`QUIT`](crate::process::QUIT), end of input
/// or `count` messages.
pub fn run_peer(spec: &PeerSpec) -> Result<(), BenchError> {
    match spec.size {
        Size::B64 => peer_typed::<Payload64>(spec),
        Size::K1 => peer_typed::<Payload1K>(spec),
        Size::K16 => peer_typed::<Payload16K>(spec),
        Size::K64 => peer_typed::<Payload64K>(spec),
        Size::Snapshot => peer_typed::<StmSnapshot>(spec),
        Size::EmptySnapshot => peer_typed::<EmptySnapshot>(spec),
    }
}

fn ready(spec: &PeerSpec) {
    let detail = format!("{} {} {}", spec.path.as_str(), spec.mode.as_str(), spec.size.as_str());
    let _ = spoac_ipc_schema::ready::announce(PEER_ROLE, &detail);
}

/// Blocks until the receiver lets the next message go; false on quit or EOF.
fn next_go(stdin: &mut std::io::StdinLock<'_>) -> bool {
    let mut byte = [0u8];
    matches!(stdin.read_exact(&mut byte), Ok(()) if byte[0] == GO)
}

fn peer_typed<P: BenchPayload>(spec: &PeerSpec) -> Result<(), BenchError> {
    let _fifo = FifoGuard::new(spec.realtime, BENCH_PRIORITY);
    let template = P::template();
    let mut stdin = std::io::stdin().lock();
    let port = |e: PortError| BenchError::Failed { what: "sender".into(), message: e.to_string() };
    match spec.path {
        PathKind::Iceoryx2 => {
            let transport = Transport::open(&spec.group, Role::Bench)?;
            let publisher = transport.publisher(&topic::<P>())?;
            publisher.update_connections().map_err(port)?;
            ready(spec);
            for sequence in 0..spec.count {
                if !next_go(&mut stdin) {
                    break;
                }
                pause(spec.gap_ns, spec.mode);
                publisher
                    .publish_in_place(|slot| {
                        P::write(slot, &template, sequence);
                        // SAFETY: `write` initialised the whole payload.
                        unsafe { slot.assume_init_mut() }.stamp(monotonic_ns());
                        // SAFETY: as above.
                        unsafe { InPlace::written() }
                    })
                    .map_err(port)?;
            }
        }
        PathKind::Iceoryx2Raw => {
            let transport = Transport::open(&spec.group, Role::Bench)?;
            let publisher: Publisher<Ipc, P, ()> = raw_service::<P>(&transport)?
                .publisher_builder()
                .create()
                .map_err(|e| BenchError::Failed { what: "raw publisher".into(), message: format!("{e:?}") })?;
            publisher.update_connections().map_err(|e| port(PortError::Connection(e)))?;
            ready(spec);
            for sequence in 0..spec.count {
                if !next_go(&mut stdin) {
                    break;
                }
                pause(spec.gap_ns, spec.mode);
                let mut sample = publisher.loan_uninit().map_err(|e| port(PortError::Loan(e)))?;
                P::write(sample.payload_mut(), &template, sequence);
                // SAFETY: `write` initialised the whole payload.
                let mut sample = unsafe { sample.assume_init() };
                sample.payload_mut().stamp(monotonic_ns());
                sample.send().map_err(|e| port(PortError::Send(e)))?;
            }
        }
        PathKind::Uds => {
            let mut stream = UnixStream::connect(&spec.socket)
                .map_err(|source| BenchError::Io { what: format!("connecting to {}", spec.socket), source })?;
            let mut doc = P::doc(&template);
            let mut buffer = vec![0u8; frame_capacity::<P>()];
            ready(spec);
            for sequence in 0..spec.count {
                if !next_go(&mut stdin) {
                    break;
                }
                pause(spec.gap_ns, spec.mode);
                P::set_doc_header(&mut doc, BenchHeader { sequence, sent_ns: monotonic_ns() });
                let len = encode_frame(&doc, &mut buffer)
                    .map_err(|e| BenchError::Failed { what: "encoding".into(), message: e.to_string() })?;
                stream
                    .write_all(&buffer[..len])
                    .map_err(|source| BenchError::Io { what: "writing a frame".into(), source })?;
            }
        }
        PathKind::Crossbeam => {
            return Err(BenchError::Failed {
                what: "sender peer".into(),
                message: "crossbeam runs in process; no peer".into(),
            });
        }
    }
    // Keep the publisher (and its samples) alive until the receiver says quit.
    let mut rest = Vec::new();
    let _ = stdin.read_to_end(&mut rest);
    Ok(())
}
