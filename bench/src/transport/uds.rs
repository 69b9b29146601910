//! The Unix-socket baseline: a length-prefixed postcard document per message
//! through a `SOCK_STREAM` socket.

use std::io::Read;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use spoac_group::{ChildProcess, ReadyWhen};

use super::peer::peer_args;
use super::{MESSAGE_TIMEOUT, Mode, PEER_ROLE, PathKind, Plan, SENDER_CPU, Size, mismatch};
use crate::BenchError;
use crate::machine::monotonic_ns;
use crate::payload::{BenchPayload, frame_capacity};
use crate::process::{self, READY_TIMEOUT};
use crate::stats::Latency;

fn read_exact_spin(stream: &mut UnixStream, buffer: &mut [u8], start: Instant) -> std::io::Result<()> {
    let mut filled = 0;
    let mut spins = 0u32;
    while filled < buffer.len() {
        match stream.read(&mut buffer[filled..]) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                spins = spins.wrapping_add(1);
                if spins.is_multiple_of(1 << 12) && start.elapsed() > MESSAGE_TIMEOUT {
                    return Err(std::io::ErrorKind::TimedOut.into());
                }
                std::hint::spin_loop();
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

fn read_frame<'b>(
    stream: &mut UnixStream,
    buffer: &'b mut [u8],
    mode: Mode,
    start: Instant,
) -> std::io::Result<&'b [u8]> {
    let mut prefix = [0u8; 4];
    match mode {
        Mode::Busy => read_exact_spin(stream, &mut prefix, start)?,
        Mode::Event => stream.read_exact(&mut prefix)?,
    }
    let len = u32::from_le_bytes(prefix) as usize;
    if len > buffer.len() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, format!("frame of {len} bytes")));
    }
    match mode {
        Mode::Busy => read_exact_spin(stream, &mut buffer[..len], start)?,
        Mode::Event => stream.read_exact(&mut buffer[..len])?,
    }
    Ok(&buffer[..len])
}

fn socket_path(group: &str) -> PathBuf {
    std::env::temp_dir().join(format!("spoac-{group}.sock"))
}

/// Removes the socket file when the cell ends, however it ends.
struct SocketFile(PathBuf);

impl Drop for SocketFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn accept(listener: &UnixListener, peer: &mut ChildProcess) -> Result<UnixStream, BenchError> {
    listener
        .set_nonblocking(true)
        .map_err(|source| BenchError::Io { what: "socket listener non-blocking".into(), source })?;
    let deadline = Instant::now() + READY_TIMEOUT;
    loop {
        match listener.accept() {
            Ok((stream, _)) => {
                stream
                    .set_nonblocking(false)
                    .map_err(|source| BenchError::Io { what: "socket blocking mode".into(), source })?;
                return Ok(stream);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(_) => return Err(peer.failure("did not connect to the socket").into()),
        }
    }
}

pub(super) fn uds_cell<P: BenchPayload>(
    exe: &Path,
    group: &str,
    mode: Mode,
    size: Size,
    plan: &Plan,
) -> Result<(Latency, usize), BenchError> {
    let path = socket_path(group);
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path)
        .map_err(|source| BenchError::Io { what: format!("binding {}", path.display()), source })?;
    let _file = SocketFile(path.clone());
    let socket = path.to_string_lossy().into_owned();
    let args = peer_args(PathKind::Uds, mode, size, group, &socket, plan);
    let mut peer = process::spawn("sender peer", exe, &args, Some(SENDER_CPU))?;
    let mut stream = accept(&listener, &mut peer)?;
    peer.wait_ready(&ReadyWhen::role(PEER_ROLE), READY_TIMEOUT)?;
    let io = |source| BenchError::Io { what: "uds receiver".into(), source };
    match mode {
        Mode::Busy => stream.set_nonblocking(true).map_err(io)?,
        Mode::Event => stream.set_read_timeout(Some(MESSAGE_TIMEOUT)).map_err(io)?,
    }
    let mut buffer = vec![0u8; frame_capacity::<P>()];
    let mut latency = Latency::new();
    let mut wire_bytes = 0;
    for sequence in 0..plan.total() as u64 {
        process::go(&mut peer)?;
        let start = Instant::now();
        let frame = match read_frame(&mut stream, &mut buffer, mode, start) {
            Ok(frame) => frame,
            Err(e) => return Err(peer.failure(format!("socket read failed: {e}")).into()),
        };
        let doc: P::Doc<'_> = postcard::from_bytes(frame)
            .map_err(|e| BenchError::Failed { what: "uds receiver: decoding".into(), message: e.to_string() })?;
        let received = monotonic_ns();
        let header = P::doc_header(&doc);
        if header.sequence != sequence {
            return Err(mismatch("uds", sequence, header));
        }
        wire_bytes = 4 + frame.len();
        if sequence >= plan.warmup as u64 {
            latency.record_interval(header.sent_ns, received);
        }
    }
    process::finish(peer, Duration::from_secs(10))?;
    Ok((latency, wire_bytes))
}
