//! `spoac bench link`: the snapshot's one-way latency across the link between
//! two hosts (two network namespaces joined by a veth pair, [`crate::netns`]),
//! against the same snapshot through shared memory on one host and against the
//! same bytes over a plain TCP socket on the same veth, in one run; and what the
//! link puts on the wire per second at 30 Hz.
//!
//! One way is measurable here because both namespaces read the machine's one
//! `CLOCK_MONOTONIC`: the publisher stamps each snapshot when it writes it, the
//! receiver subtracts the stamp from its clock when it has the sample. The
//! receiver sleeps on the service's wake event, as the planner does, with a
//! 1 ms timeout (a wake the link relays ahead of its sample is not lost).

use std::io::{Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use spoac_ipc_schema::services::CEA_SNAPSHOT;
use spoac_ipc_schema::{InPlace, Name, Role, StmSnapshot, Transport, Value, monotonic_ns};

use crate::netns::{Host, Hosts, OFFBOARD_ADDRESS, ROBOT_ADDRESS};

/// Objects in each benchmark snapshot: about a kitchen's (the make-drink
/// scenario's robot, hands, places, doors and things).
pub const OBJECTS: usize = 12;
/// Properties set on each object.
pub const PROPERTIES: usize = 6;
/// The TCP port of the plain-socket baseline.
const TCP_PORT: u16 = 7450;
/// The link's port.
const LINK_PORT: u16 = 7447;
/// How long a sender stays after its last sample, so that it is taken.
const SENDER_LINGER: Duration = Duration::from_secs(1);
/// A receiver gives up this long after the last sample was due.
const RECEIVE_GRACE: Duration = Duration::from_secs(10);

/// How one path did: one-way latencies in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathResult {
    /// Samples measured.
    pub samples: u64,
    /// Samples sent in the measured window and never received.
    pub lost: u64,
    /// Percentiles and maximum, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
}

impl PathResult {
    fn from_line(line: &str) -> Result<PathResult, String> {
        let mut fields = line.split_whitespace().skip(1).map(|f| f.parse::<f64>());
        let mut next = || fields.next().and_then(Result::ok).ok_or_else(|| format!("a receiver said {line:?}"));
        Ok(PathResult {
            samples: next()? as u64,
            lost: next()? as u64,
            p50_us: next()?,
            p99_us: next()?,
            p999_us: next()?,
            max_us: next()?,
        })
    }
}

/// The `q` quantile (0 to 1) of `sorted` by nearest rank; `None` when it is empty.
pub(crate) fn nearest_rank<T: Copy>(sorted: &[T], q: f64) -> Option<T> {
    let rank = ((sorted.len() as f64 * q).ceil() as usize).clamp(1, sorted.len().max(1));
    sorted.get(rank - 1).copied()
}

/// Latencies as the receivers print them: `result SAMPLES LOST P50 P99 P999 MAX`.
fn result_line(latencies_ns: &mut [u64], lost: u64) -> String {
    latencies_ns.sort_unstable();
    let at = |q: f64| nearest_rank(latencies_ns, q).map_or(0.0, |ns| ns as f64 / 1000.0);
    format!("result {} {lost} {:.1} {:.1} {:.1} {:.1}", latencies_ns.len(), at(0.5), at(0.99), at(0.999), at(1.0))
}

/// Writes the benchmark snapshot number `sequence` into `slot`, stamped now.
fn write_snapshot(slot: &mut core::mem::MaybeUninit<StmSnapshot>, sequence: u64) -> InPlace {
    let snapshot = StmSnapshot::init(slot);
    snapshot.sequence = sequence;
    snapshot.tick = sequence;
    for i in 0..OBJECTS {
        let id = Name::new(&format!("object{i}")).expect("short");
        if let Ok(object) = snapshot.push_object(id) {
            for p in 0..PROPERTIES {
                let key = Name::new(&format!("key{p}")).expect("short");
                let _ = object.set(key, Value::Int((sequence + p as u64) as i64), 0, 1000);
            }
        }
    }
    snapshot.timestamp_ns = monotonic_ns();
    // SAFETY: `StmSnapshot::init` wrote every field that is not `MaybeUninit`.
    unsafe { InPlace::written() }
}

/// Calls `send` with sequence numbers `0..count`, each at its due time on a
/// `rate_hz` grid from now (absolute: a late one does not delay the next), then
/// lingers [`SENDER_LINGER`] so that the receiver takes the last ones.
fn paced(count: u64, rate_hz: f64, mut send: impl FnMut(u64) -> Result<(), String>) -> Result<(), String> {
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let start = Instant::now();
    for sequence in 0..count {
        let due = start + period.mul_f64(sequence as f64);
        if let Some(left) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(left);
        }
        send(sequence)?;
    }
    std::thread::sleep(SENDER_LINGER);
    Ok(())
}

/// `bench-peer publish`: `warmup + samples` snapshots at `rate_hz` on `group`'s `cea/snapshot`.
pub fn publish(group: &str, warmup: u64, samples: u64, rate_hz: f64) -> Result<(), String> {
    let transport = Transport::open(group, Role::Bench).map_err(|e| e.to_string())?;
    let publisher = transport.publisher(&CEA_SNAPSHOT).map_err(|e| e.to_string())?;
    paced(warmup + samples, rate_hz, |sequence| {
        publisher.publish_in_place(|slot| write_snapshot(slot, sequence)).map(|_| ()).map_err(|e| e.to_string())
    })
}

/// `bench-peer receive`: the one-way latency of the snapshots numbered from
/// `warmup` on, until the last (`warmup + samples - 1`) or a timeout.
pub fn receive(group: &str, warmup: u64, samples: u64, rate_hz: f64) -> Result<String, String> {
    let transport = Transport::open(group, Role::Bench).map_err(|e| e.to_string())?;
    let subscriber = transport.subscriber(&CEA_SNAPSHOT).map_err(|e| e.to_string())?;
    println!("receiving");
    let last = warmup + samples - 1;
    let mut latencies = Vec::with_capacity(samples as usize);
    let mut started: Option<Instant> = None;
    let window = Duration::from_secs_f64((warmup + samples) as f64 / rate_hz) + RECEIVE_GRACE;
    loop {
        while let Some(sample) = subscriber.receive().map_err(|e| e.to_string())? {
            let now = monotonic_ns();
            let snapshot = sample.payload();
            started.get_or_insert_with(Instant::now);
            if snapshot.sequence >= warmup {
                latencies.push(now.saturating_sub(snapshot.timestamp_ns));
            }
            if snapshot.sequence >= last {
                let lost = samples - latencies.len() as u64;
                return Ok(result_line(&mut latencies, lost));
            }
        }
        if started.is_some_and(|s| s.elapsed() > window) {
            let lost = samples - latencies.len() as u64;
            return Ok(result_line(&mut latencies, lost));
        }
        subscriber.wait(Duration::from_millis(1)).map_err(|e| e.to_string())?;
    }
}

/// One frame of the TCP baseline: the stamp, the sequence, the snapshot's bytes.
const TCP_HEADER: usize = 16;

/// `bench-peer tcp-send`: the same snapshots' bytes over TCP to `to`.
pub fn tcp_send(to: &str, warmup: u64, samples: u64, rate_hz: f64) -> Result<(), String> {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut stream = loop {
        match TcpStream::connect(to) {
            Ok(stream) => break stream,
            Err(e) if Instant::now() > deadline => return Err(format!("connect {to}: {e}")),
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    stream.set_nodelay(true).map_err(|e| e.to_string())?;
    let mut snapshot = Box::<StmSnapshot>::new_uninit();
    let size = core::mem::size_of::<StmSnapshot>();
    let mut frame = vec![0u8; TCP_HEADER + size];
    paced(warmup + samples, rate_hz, |sequence| {
        write_snapshot(&mut snapshot, sequence);
        // SAFETY: `write_snapshot` initialised the header; the object slots are
        // plain bytes sent as they are, as the link sends a sample's.
        let bytes = unsafe { core::slice::from_raw_parts(snapshot.as_ptr().cast::<u8>(), size) };
        frame[TCP_HEADER..].copy_from_slice(bytes);
        frame[8..16].copy_from_slice(&sequence.to_le_bytes());
        frame[..8].copy_from_slice(&monotonic_ns().to_le_bytes());
        stream.write_all(&frame).map_err(|e| e.to_string())
    })
}

/// `bench-peer tcp-receive`: listens on `at`, measures as [`receive`].
pub fn tcp_receive(at: &str, warmup: u64, samples: u64) -> Result<String, String> {
    let listener = TcpListener::bind(at).map_err(|e| format!("bind {at}: {e}"))?;
    println!("receiving");
    let (mut stream, _) = listener.accept().map_err(|e| e.to_string())?;
    stream.set_nodelay(true).map_err(|e| e.to_string())?;
    let mut frame = vec![0u8; TCP_HEADER + core::mem::size_of::<StmSnapshot>()];
    let mut latencies = Vec::with_capacity(samples as usize);
    for _ in 0..warmup + samples {
        if stream.read_exact(&mut frame).is_err() {
            break;
        }
        let now = monotonic_ns();
        let stamp = u64::from_le_bytes(frame[..8].try_into().expect("8 bytes"));
        let sequence = u64::from_le_bytes(frame[8..16].try_into().expect("8 bytes"));
        if sequence >= warmup {
            latencies.push(now.saturating_sub(stamp));
        }
    }
    let lost = samples - latencies.len() as u64;
    Ok(result_line(&mut latencies, lost))
}

/// What the whole benchmark measured.
#[derive(Debug, Clone, Copy)]
pub struct LinkBench {
    /// Snapshots measured per path.
    pub samples: u64,
    /// Their rate.
    pub rate_hz: f64,
    /// Shared memory on one host.
    pub same_host: PathResult,
    /// Across the link.
    pub link: PathResult,
    /// A plain TCP socket on the same veth.
    pub tcp: PathResult,
    /// Bytes the robot's end of the veth sent per second while the link carried the snapshots.
    pub link_bytes_per_s: f64,
    /// Bytes the same per second over plain TCP.
    pub tcp_bytes_per_s: f64,
}

/// Starts `spoac-link bench-peer ARGS` on `host` and waits for its "receiving" line if `receiver`.
fn peer(hosts: &Hosts, host: Host, exe: &Path, args: &[String], receiver: bool) -> Result<Child, String> {
    let mut child = hosts
        .command(host, exe)
        .arg("bench-peer")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("bench-peer: {e}"))?;
    if receiver {
        let mut line = String::new();
        let stdout = child.stdout.as_mut().expect("piped");
        let mut byte = [0u8; 1];
        while stdout.read(&mut byte).map_err(|e| e.to_string())? == 1 && byte[0] != b'\n' {
            line.push(byte[0] as char);
        }
        if line != "receiving" {
            return Err(format!("a receiver said {line:?}"));
        }
    }
    Ok(child)
}

/// Waits for a peer and returns its result line, if it prints one.
fn finish(child: Child, what: &str) -> Result<Option<String>, String> {
    let output = child.wait_with_output().map_err(|e| e.to_string())?;
    if !output.status.success() {
        return Err(format!("{what} failed ({})", output.status));
    }
    Ok(String::from_utf8_lossy(&output.stdout).lines().find(|l| l.starts_with("result ")).map(str::to_owned))
}

/// One path: a receiver on `to`, a sender on `from`; returns the receiver's
/// result and the bytes per second the robot's end of the veth sent meanwhile.
fn measure(
    hosts: &Hosts,
    exe: &Path,
    (to, receive_args): (Host, Vec<String>),
    (from, send_args): (Host, Vec<String>),
) -> Result<(PathResult, f64), String> {
    let receiver = peer(hosts, to, exe, &receive_args, true)?;
    let bytes_before = hosts.sent_bytes(Host::Robot)?;
    let started = Instant::now();
    let sender = peer(hosts, from, exe, &send_args, false)?;
    finish(sender, "the sender")?;
    // The sender sent for its run less the second it lingers at the end.
    let sending = started.elapsed().saturating_sub(SENDER_LINGER).max(Duration::from_millis(1));
    let bytes = hosts.sent_bytes(Host::Robot)?.saturating_sub(bytes_before);
    let line = finish(receiver, "the receiver")?.ok_or("the receiver printed no result")?;
    Ok((PathResult::from_line(&line)?, bytes as f64 / sending.as_secs_f64()))
}

/// Runs the three paths (`exe` is this binary) with `samples` snapshots each at `rate_hz`.
pub fn run(exe: &Path, samples: u64, rate_hz: f64) -> Result<LinkBench, String> {
    let hosts = Hosts::make(&format!("b{}", std::process::id() % 10_000))?;
    let warmup = (rate_hz * 3.0).ceil() as u64;
    // `MODE FLAG VALUE` and the measuring window, for one bench peer.
    let peer_args = |mode: &str, flag: &str, value: &str| {
        [
            mode,
            flag,
            value,
            "--warmup",
            &warmup.to_string(),
            "--samples",
            &samples.to_string(),
            "--rate",
            &rate_hz.to_string(),
        ]
        .map(str::to_owned)
        .to_vec()
    };

    let same = format!("bench-same-{}", std::process::id());
    let (same_host, _) = measure(
        &hosts,
        exe,
        (Host::Robot, peer_args("receive", "--group", &same)),
        (Host::Robot, peer_args("publish", "--group", &same)),
    )?;

    let linked = format!("bench-link-{}", std::process::id());
    let link_args = |endpoint: &str, address: String| {
        vec![
            "--group".to_owned(),
            linked.clone(),
            endpoint.to_owned(),
            address,
            "--services".into(),
            "cea/snapshot".into(),
        ]
    };
    let robot_link = hosts
        .command(Host::Robot, exe)
        .args(link_args("--listen", format!("tcp/{ROBOT_ADDRESS}:{LINK_PORT}")))
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| e.to_string())?;
    let offboard_link = hosts
        .command(Host::Offboard, exe)
        .args(link_args("--connect", format!("tcp/{ROBOT_ADDRESS}:{LINK_PORT}")))
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| e.to_string())?;
    let linked_result = measure(
        &hosts,
        exe,
        (Host::Offboard, peer_args("receive", "--group", &linked)),
        (Host::Robot, peer_args("publish", "--group", &linked)),
    );
    for mut link in [robot_link, offboard_link] {
        let _ = link.kill();
        let _ = link.wait();
    }
    let (link, link_bytes_per_s) = linked_result?;

    let address = format!("{OFFBOARD_ADDRESS}:{TCP_PORT}");
    let (tcp, tcp_bytes_per_s) = measure(
        &hosts,
        exe,
        (Host::Offboard, peer_args("tcp-receive", "--at", &address)),
        (Host::Robot, peer_args("tcp-send", "--to", &address)),
    )?;
    Ok(LinkBench { samples, rate_hz, same_host, link, tcp, link_bytes_per_s, tcp_bytes_per_s })
}

impl core::fmt::Display for LinkBench {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let size = core::mem::size_of::<StmSnapshot>();
        writeln!(
            f,
            "spoac bench link: {} snapshots of {size} bytes per path at {} Hz, one way (µs)",
            self.samples, self.rate_hz
        )?;
        writeln!(f, "{:<34} {:>9} {:>9} {:>9} {:>9} {:>6}", "path", "p50", "p99", "p99.9", "max", "lost")?;
        for (name, r) in [
            ("same host (shared memory)", &self.same_host),
            ("across the link (two hosts)", &self.link),
            ("plain TCP, same bytes (two hosts)", &self.tcp),
        ] {
            writeln!(
                f,
                "{name:<34} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>6}",
                r.p50_us, r.p99_us, r.p999_us, r.max_us, r.lost
            )?;
        }
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
        writeln!(
            f,
            "link ÷ same host: p50 {:.1}×, p99 {:.1}×; link ÷ plain TCP: p50 {:.2}×, p99 {:.2}×",
            ratio(self.link.p50_us, self.same_host.p50_us),
            ratio(self.link.p99_us, self.same_host.p99_us),
            ratio(self.link.p50_us, self.tcp.p50_us),
            ratio(self.link.p99_us, self.tcp.p99_us),
        )?;
        let payload = size as f64 * self.rate_hz;
        let used = 32 + OBJECTS * core::mem::size_of::<spoac_ipc_schema::StmObject>();
        writeln!(
            f,
            "on the wire (robot → other host): link {:.2} MB/s, plain TCP {:.2} MB/s, for {:.2} MB/s of snapshots",
            self.link_bytes_per_s / 1e6,
            self.tcp_bytes_per_s / 1e6,
            payload / 1e6
        )?;
        write!(
            f,
            "a snapshot of {OBJECTS} objects uses {used} of its {size} bytes ({:.0} %): the rest are empty slots sent as they are",
            100.0 * used as f64 / size as f64
        )
    }
}
