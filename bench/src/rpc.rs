//! Request/response round trips to real role processes, against a Unix-socket
//! request/response baseline with the same payloads, in one run:
//!
//! * getActionConfig to `spoac ltm` (`ltm/action-config`, fixed-size request and
//!   response) — and to a `spoac bench rpc-server --serve ltm` child that serves
//!   the same library over a `SOCK_STREAM` socket;
//! * PlannerInfo to `spoac planner` (`plan/info`) — and to a `--serve
//!   planner-info` child that answers with the bytes of the real planner's answer.
//!
//! Both servers sleep until a request arrives (the role processes on their
//! iceoryx2 wake-up listener or waitset, the socket servers in a blocking read) and
//! run on the other CPU; the client (this process) busy-polls for the answer on
//! both paths, as a latency benchmark may. The socket baseline copies the
//! `#[repr(C)]` bytes (no encoding), the cheapest a socket can do.

use std::io::{Read, Write};
use std::mem::{MaybeUninit, size_of};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use spoac_group::ReadyWhen;
use spoac_ipc_schema::keys::{self, ids};
use spoac_ipc_schema::services::{LTM_ACTION_CONFIG, PLAN_INFO};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ConfigStatus, InPlace, Name, OacInstance, PLAN_LIST_CAPACITY,
    PlannerInfoQuery, PlannerInfoRequest, PlannerInfoResponse, PlannerState, PortError, Role, Transport, Value,
};
use spoac_memory::Library;

use iceoryx2::prelude::{CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use spoac_ipc_schema::Ipc;

use crate::machine::{PinGuard, monotonic_ns};
use crate::process::{self, READY_TIMEOUT};
use crate::stats::Latency;
use crate::{ArgError, BenchError};

/// How long one round trip may take before the run fails.
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(10);
/// The CPU of the client (this process).
pub const CLIENT_CPU: usize = 0;
/// The CPU of every server process.
pub const SERVER_CPU: usize = 1;
/// The role name in a socket server's ready line (`rpc server ready: ltm`).
pub const SERVER_ROLE: &str = "rpc server";

/// The getActionConfig requests, cycled: (label, OAC, parameters, the first
/// parameter's `ivt.name`).
pub const LTM_CASES: [(&str, &str, &[&str], Option<&str>); 3] = [
    ("grasp burti (rule 2 matches)", "grasp", &["burti1", ids::STOVE, ids::RIGHT_HAND], Some("burti")),
    ("grasp cup (no rule, default)", "grasp", &["cup1", ids::STOVE, ids::RIGHT_HAND], Some("cup")),
    ("open-complete (super-OAC)", "open-complete", &[ids::FRIDGE, ids::LEFT_HAND], None),
];

/// Writes getActionConfig request `id` for one of [`LTM_CASES`] into `slot`:
/// the OAC instance, the first parameter's perceived data and `self`'s location.
pub fn fill_action_config_request<'a>(
    slot: &'a mut MaybeUninit<ActionConfigRequest>,
    id: u64,
    oac: &str,
    params: &[&str],
    ivt_name: Option<&str>,
) -> &'a mut ActionConfigRequest {
    let name = |s: &str| Name::new(s).expect("short benchmark names");
    let request = ActionConfigRequest::init(slot, id, OacInstance::new(id, oac, params).expect("benchmark OAC"));
    if let Some(ivt_name) = ivt_name {
        let object = request.push_object(name(params[0])).expect("capacity");
        object.set(name(keys::IVT_NAME), Value::Symbol(name(ivt_name)), 0, 0).expect("capacity");
        object.set(name(keys::IS_OBJECT), Value::Bool(true), 0, 0).expect("capacity");
    }
    let robot = request.push_object(name(ids::SELF)).expect("capacity");
    robot.set(name(keys::ROBOT_LOCATION), Value::Ref(name(ids::STOVE)), 0, 0).expect("capacity");
    request
}

/// A boxed request for case `index` of [`LTM_CASES`].
pub fn boxed_action_config_request(id: u64, index: usize) -> Box<ActionConfigRequest> {
    let (_, oac, params, ivt_name) = LTM_CASES[index % LTM_CASES.len()];
    let mut slot = zeroed_box::<ActionConfigRequest>();
    fill_action_config_request(&mut slot, id, oac, params, ivt_name);
    // SAFETY: zeroed, then every field that is not MaybeUninit written by `fill`.
    unsafe { slot.assume_init() }
}

/// The PlannerInfo request every round trip sends.
pub const PLANNER_INFO_REQUEST: PlannerInfoRequest =
    PlannerInfoRequest { query: PlannerInfoQuery::All, max: PLAN_LIST_CAPACITY as u32 };

/// What to run.
#[derive(Debug, Clone)]
pub struct RpcConfig {
    /// The `spoac` binary.
    pub exe: PathBuf,
    /// The LTM library both LTM servers serve.
    pub library: PathBuf,
    /// Recorded getActionConfig round trips per path.
    pub requests: usize,
    /// Recorded PlannerInfo round trips per path (each waits for the planner's
    /// wake-up, so fewer).
    pub planner_requests: usize,
    /// Round trips before them (not recorded; a tenth of it for PlannerInfo).
    pub warmup: usize,
}

/// One measured path.
#[derive(Debug, Clone)]
pub struct RpcPath {
    /// `iceoryx2` or `uds`.
    pub transport: &'static str,
    /// What serves: `spoac ltm`, `socket server (same library)`, …
    pub server: String,
    /// Round-trip latency.
    pub latency: Latency,
}

/// One request/response service and its paths.
#[derive(Debug, Clone)]
pub struct RpcService {
    /// `getActionConfig` or `PlannerInfo`.
    pub name: &'static str,
    /// Request bytes.
    pub request_bytes: usize,
    /// Response bytes.
    pub response_bytes: usize,
    /// iceoryx2 first, the socket baseline second.
    pub paths: Vec<RpcPath>,
    /// Something a reader of the figures must know.
    pub note: String,
}

/// How long a timed wait with nothing to wake it really sleeps.
#[derive(Debug, Clone)]
pub struct TimedWait {
    /// What waits (`Listener::timed_wait`, `WaitSet` …).
    pub what: &'static str,
    /// The timeout asked for.
    pub timeout: Duration,
    /// The time it slept.
    pub slept: Latency,
}

/// Timed waits measured per kind and timeout.
pub const TIMED_WAIT_SAMPLES: usize = 20;

/// Measures how long iceoryx2's two ways of waiting with a timeout sleep when
/// nothing arrives: a listener's `timed_wait` (SPOAC's `TopicSubscriber::wait`,
/// used by the planner's loop) and a waitset (used by `spoac ltm`).
pub fn timed_waits() -> Result<Vec<TimedWait>, BenchError> {
    let transport = Transport::open(&group("wait"), Role::Bench)?;
    let subscriber = transport.subscriber(&spoac_ipc_schema::services::CEA_SNAPSHOT)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| BenchError::Failed { what: "creating a waitset".into(), message: format!("{e:?}") })?;
    let _guard = waitset
        .attach_notification(subscriber.listener())
        .map_err(|e| BenchError::Failed { what: "attaching a listener".into(), message: format!("{e:?}") })?;
    let mut waits = Vec::new();
    for timeout in [Duration::from_millis(1), Duration::from_millis(5)] {
        let mut slept = Latency::new();
        for _ in 0..TIMED_WAIT_SAMPLES {
            let start = monotonic_ns();
            subscriber.wait(timeout).map_err(port_error("timed wait"))?;
            slept.record_interval(start, monotonic_ns());
        }
        waits.push(TimedWait { what: "Listener::timed_wait (TopicSubscriber::wait)", timeout, slept });
        let mut slept = Latency::new();
        for _ in 0..TIMED_WAIT_SAMPLES {
            let start = monotonic_ns();
            waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
                .map_err(|e| BenchError::Failed { what: "waitset wait".into(), message: format!("{e:?}") })?;
            slept.record_interval(start, monotonic_ns());
        }
        waits.push(TimedWait { what: "WaitSet::wait_and_process_once_with_timeout", timeout, slept });
    }
    Ok(waits)
}

/// Runs both services.
pub fn run(config: &RpcConfig) -> Result<Vec<RpcService>, BenchError> {
    let (iceoryx2, uds) = ltm_round_trips(config)?;
    let ltm = RpcService {
        name: "getActionConfig",
        request_bytes: size_of::<ActionConfigRequest>(),
        response_bytes: size_of::<ActionConfigResponse>(),
        paths: vec![
            RpcPath { transport: "iceoryx2", server: "spoac ltm (waitset wake-up)".into(), latency: iceoryx2 },
            RpcPath { transport: "uds", server: "socket server, same library (blocking read)".into(), latency: uds },
        ],
        note: format!("requests cycle through: {}", LTM_CASES.map(|c| c.0).join("; ")),
    };
    let (iceoryx2, uds) = planner_round_trips(config)?;
    let planner = RpcService {
        name: "PlannerInfo",
        request_bytes: size_of::<PlannerInfoRequest>(),
        response_bytes: size_of::<PlannerInfoResponse>(),
        paths: vec![
            RpcPath { transport: "iceoryx2", server: "spoac planner (make-drink loaded)".into(), latency: iceoryx2 },
            RpcPath {
                transport: "uds",
                server: "socket server replaying the planner's answer (blocking read)".into(),
                latency: uds,
            },
        ],
        note: "`spoac planner` sleeps on a waitset over all its listeners (snapshots, events, plan \
               commands, plan/info, definitions): a PlannerInfo request wakes it at once (target: p50 \
               at most 100 µs; it was 12 ms while the planner slept on the snapshot listener's timed wait)."
            .into(),
    };
    Ok(vec![ltm, planner])
}

fn group(tag: &str) -> String {
    format!("br{}-{tag}", std::process::id())
}

/// Busy-polls `poll` until it yields, failing after [`ANSWER_TIMEOUT`].
fn spin_until<T>(what: &str, mut poll: impl FnMut() -> Result<Option<T>, BenchError>) -> Result<T, BenchError> {
    let start = Instant::now();
    let mut spins = 0u32;
    loop {
        if let Some(value) = poll()? {
            return Ok(value);
        }
        spins = spins.wrapping_add(1);
        if spins.is_multiple_of(1 << 14) && start.elapsed() > ANSWER_TIMEOUT {
            return Err(BenchError::Failed {
                what: what.to_owned(),
                message: format!("no answer in {ANSWER_TIMEOUT:?}"),
            });
        }
        std::hint::spin_loop();
    }
}

fn port_error(what: &'static str) -> impl Fn(PortError) -> BenchError {
    move |e| BenchError::Failed { what: what.to_owned(), message: e.to_string() }
}

/// A real `spoac ltm` serving the configured library in `group`, on the server CPU, ready.
fn spawn_ltm(config: &RpcConfig, group: &str) -> Result<spoac_group::ChildProcess, BenchError> {
    let library = config.library.to_string_lossy().into_owned();
    process::spawn_role(&config.exe, Role::Ltm, group, &["--library", &library], Some(SERVER_CPU))
}

/// getActionConfig round trips through iceoryx2 to a real `spoac ltm`, then
/// through a socket to a server of the same library: (iceoryx2, uds).
pub fn ltm_round_trips(config: &RpcConfig) -> Result<(Latency, Latency), BenchError> {
    let group = group("ltm");
    let ltm = spawn_ltm(config, &group)?;
    let _pin = PinGuard::pin(CLIENT_CPU);
    let transport = Transport::open(&group, Role::Bench)?;
    let client = transport.client(&LTM_ACTION_CONFIG)?;
    let mut iceoryx2 = Latency::new();
    for i in 0..(config.warmup + config.requests) as u64 {
        let (_, oac, params, ivt_name) = LTM_CASES[i as usize % LTM_CASES.len()];
        let start = monotonic_ns();
        let pending = client
            .request_in_place(|slot| {
                fill_action_config_request(slot, i, oac, params, ivt_name);
                // SAFETY: `fill_action_config_request` initialised the request.
                unsafe { InPlace::written() }
            })
            .map_err(port_error("getActionConfig request"))?;
        let response = spin_until("spoac ltm getActionConfig", || {
            pending.receive().map_err(|e| port_error("getActionConfig response")(PortError::Receive(e)))
        })?;
        let end = monotonic_ns();
        check_config(response.payload(), i)?;
        if i >= config.warmup as u64 {
            iceoryx2.record_interval(start, end);
        }
    }
    drop(ltm);

    // The request is built inside the timing on both paths (in place in the loan
    // for iceoryx2, in place in a reused buffer here).
    let mut request = zeroed_box::<ActionConfigRequest>();
    let mut response = zeroed_box::<ActionConfigResponse>();
    let uds = uds_round_trips(config, (config.warmup, config.requests), "ltm", None::<&()>, |stream, i| {
        let (_, oac, params, ivt_name) = LTM_CASES[i as usize % LTM_CASES.len()];
        let start = monotonic_ns();
        let filled = fill_action_config_request(&mut request, i, oac, params, ivt_name);
        // SAFETY: zero-initialised storage with the request written in place.
        stream.write_all(unsafe { as_bytes(&*filled) })?;
        // SAFETY: zeroed storage of exactly one response.
        read_spin(stream, unsafe { as_bytes_mut(&mut response) })?;
        let end = monotonic_ns();
        // SAFETY: overwritten with the bytes of a response built by this binary.
        let answered = unsafe { response.assume_init_ref() };
        Ok((start, end, check_config(answered, i).is_ok()))
    })?;
    Ok((iceoryx2, uds))
}

fn check_config(response: &ActionConfigResponse, id: u64) -> Result<(), BenchError> {
    if response.request_id == id && matches!(response.status, ConfigStatus::Matched | ConfigStatus::Default) {
        Ok(())
    } else {
        Err(BenchError::Failed {
            what: "getActionConfig".into(),
            message: format!("request {id} answered {:?} for id {}", response.status, response.request_id),
        })
    }
}

/// PlannerInfo round trips through iceoryx2 to a real `spoac planner` (with the
/// `spoac ltm` it loads make-drink from), then through a socket to a server that
/// replays the planner's first answer: (iceoryx2, uds).
pub fn planner_round_trips(config: &RpcConfig) -> Result<(Latency, Latency), BenchError> {
    let group = group("planner");
    let ltm = spawn_ltm(config, &group)?;
    let planner = process::spawn_role(&config.exe, Role::Planner, &group, &[], Some(SERVER_CPU))?;
    let _pin = PinGuard::pin(CLIENT_CPU);
    let transport = Transport::open(&group, Role::Bench)?;
    let client = transport.client(&PLAN_INFO)?;
    let mut iceoryx2 = Latency::new();
    let mut answer = Box::new(PlannerInfoResponse::EMPTY);
    let warmup = (config.warmup / 10).max(1);
    for i in 0..(warmup + config.planner_requests) as u64 {
        let start = monotonic_ns();
        let pending = client.request(PLANNER_INFO_REQUEST).map_err(port_error("PlannerInfo request"))?;
        let response = spin_until("spoac planner PlannerInfo", || {
            pending.receive().map_err(|e| port_error("PlannerInfo response")(PortError::Receive(e)))
        })?;
        let end = monotonic_ns();
        if response.payload().state == PlannerState::Unconfigured || response.payload().scenario.is_empty() {
            return Err(BenchError::Failed {
                what: "PlannerInfo".into(),
                message: format!("the planner answered without a scenario: {:?}", response.payload().state),
            });
        }
        if i == 0 {
            *answer = *response.payload();
        }
        if i >= warmup as u64 {
            iceoryx2.record_interval(start, end);
        }
    }
    drop(planner);
    drop(ltm);

    let mut response = zeroed_box::<PlannerInfoResponse>();
    let counts = (warmup, config.planner_requests);
    let uds = uds_round_trips(config, counts, "planner-info", Some(&*answer), |stream, _| {
        let start = monotonic_ns();
        // SAFETY: a fully initialised Copy value.
        stream.write_all(unsafe { as_bytes(&PLANNER_INFO_REQUEST) })?;
        // SAFETY: the buffer is exactly one response.
        read_spin(stream, unsafe { as_bytes_mut(&mut response) })?;
        let end = monotonic_ns();
        // SAFETY: overwritten with the bytes of the planner's own answer.
        let answered = unsafe { response.assume_init_ref() };
        Ok((start, end, answered.state != PlannerState::Unconfigured))
    })?;
    Ok((iceoryx2, uds))
}

/// Starts a socket server child serving `serve`, sends it `template` first when
/// given, then runs `round_trip` `warmup + requests` times.
fn uds_round_trips<T>(
    config: &RpcConfig,
    (warmup, requests): (usize, usize),
    serve: &str,
    template: Option<&T>,
    mut round_trip: impl FnMut(&mut UnixStream, u64) -> std::io::Result<(u64, u64, bool)>,
) -> Result<Latency, BenchError> {
    let path = std::env::temp_dir().join(format!("spoac-{}-{serve}.sock", group("uds")));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path)
        .map_err(|source| BenchError::Io { what: format!("binding {}", path.display()), source })?;
    let socket = path.to_string_lossy().into_owned();
    let library = config.library.to_string_lossy().into_owned();
    let mut server = process::spawn(
        "socket server",
        &config.exe,
        &["bench", "rpc-server", "--serve", serve, "--socket", &socket, "--library", &library],
        Some(SERVER_CPU),
    )?;
    let accepted = accept_within(&listener, READY_TIMEOUT);
    let _ = std::fs::remove_file(&path);
    let Some(mut stream) = accepted else { return Err(server.failure("did not connect").into()) };
    let io = |source| BenchError::Io { what: format!("{serve} socket client"), source };
    if let Some(template) = template {
        // SAFETY: a fully initialised repr(C) value of this binary.
        stream.write_all(unsafe { as_bytes(template) }).map_err(io)?;
    }
    server.wait_ready(&ReadyWhen::role(SERVER_ROLE), READY_TIMEOUT)?;
    let _pin = PinGuard::pin(CLIENT_CPU);
    stream.set_nonblocking(true).map_err(io)?;
    let mut latency = Latency::new();
    for i in 0..(warmup + requests) as u64 {
        let (start, end, valid) = match round_trip(&mut stream, i) {
            Ok(r) => r,
            Err(e) => return Err(server.failure(format!("round trip {i}: {e}")).into()),
        };
        if !valid {
            return Err(server.failure(format!("round trip {i}: wrong answer")).into());
        }
        if i >= warmup as u64 {
            latency.record_interval(start, end);
        }
    }
    drop(stream);
    process::finish(server, Duration::from_secs(5))?;
    Ok(latency)
}

fn accept_within(listener: &UnixListener, timeout: Duration) -> Option<UnixStream> {
    listener.set_nonblocking(true).ok()?;
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        match listener.accept() {
            Ok((stream, _)) => {
                stream.set_nonblocking(false).ok()?;
                return Some(stream);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(1)),
            Err(_) => return None,
        }
    }
    None
}

/// Zero-initialised heap storage for a `T` (`Box::new_zeroed` needs Rust 1.92).
pub fn zeroed_box<T>() -> Box<MaybeUninit<T>> {
    let layout = std::alloc::Layout::new::<MaybeUninit<T>>();
    assert!(layout.size() > 0, "zero-sized payload");
    // SAFETY: a non-zero layout; the pointer is checked, then owned by the box,
    // which frees it with the same layout.
    unsafe {
        let ptr = std::alloc::alloc_zeroed(layout).cast::<MaybeUninit<T>>();
        if ptr.is_null() {
            std::alloc::handle_alloc_error(layout);
        }
        Box::from_raw(ptr)
    }
}

/// The bytes of a `#[repr(C)]` value.
///
/// # Safety
/// `value` must be fully initialised storage (the callers zero-initialise boxes
/// before writing payloads in place, so `MaybeUninit` slots hold zeros).
unsafe fn as_bytes<T>(value: &T) -> &[u8] {
    // SAFETY: per the contract, `size_of::<T>()` initialised bytes.
    unsafe { core::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

/// The bytes of storage for a `T`.
///
/// # Safety
/// The storage must be zero-initialised (e.g. `Box::new_zeroed`).
unsafe fn as_bytes_mut<T>(value: &mut MaybeUninit<T>) -> &mut [u8] {
    // SAFETY: per the contract, `size_of::<T>()` initialised bytes.
    unsafe { core::slice::from_raw_parts_mut(value.as_mut_ptr().cast::<u8>(), size_of::<T>()) }
}

fn read_spin(stream: &mut UnixStream, buffer: &mut [u8]) -> std::io::Result<()> {
    let start = Instant::now();
    let mut filled = 0;
    while filled < buffer.len() {
        match stream.read(&mut buffer[filled..]) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if start.elapsed() > ANSWER_TIMEOUT {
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

/// What a `spoac bench rpc-server` answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Serve {
    /// getActionConfig from a library.
    Ltm,
    /// PlannerInfo with a template answer sent first by the client.
    PlannerInfo,
}

impl Serve {
    /// Parses `ltm` or `planner-info`.
    pub fn parse(text: &str) -> Result<Serve, ArgError> {
        [Serve::Ltm, Serve::PlannerInfo].into_iter().find(|s| s.as_str() == text).ok_or_else(|| ArgError::Unknown {
            what: "--serve",
            text: text.to_owned(),
            expected: "ltm or planner-info",
        })
    }

    /// The command-line name.
    pub const fn as_str(self) -> &'static str {
        match self {
            Serve::Ltm => "ltm",
            Serve::PlannerInfo => "planner-info",
        }
    }
}

/// Runs a socket server: connects to `socket`, prints its ready line
/// ([`SERVER_ROLE`]), answers
/// fixed-size requests with blocking reads until the client closes.
pub fn run_rpc_server(serve: Serve, socket: &Path, library: &Path) -> Result<(), BenchError> {
    let io = |what: &str| {
        let what = what.to_owned();
        move |source| BenchError::Io { what: what.clone(), source }
    };
    let mut stream = UnixStream::connect(socket).map_err(io(&format!("connecting to {}", socket.display())))?;
    match serve {
        Serve::Ltm => {
            let library = Library::load(library).ok().and_then(|loaded| loaded.into_clean().ok()).ok_or_else(|| {
                BenchError::Failed {
                    what: format!("loading {}", library.display()),
                    message: "the library does not load cleanly (`spoac validate` says why)".into(),
                }
            })?;
            let _ = spoac_ipc_schema::ready::announce(SERVER_ROLE, serve.as_str());
            let mut request = zeroed_box::<ActionConfigRequest>();
            let mut response = zeroed_box::<ActionConfigResponse>();
            loop {
                // SAFETY: zeroed storage of exactly one request.
                if stream.read_exact(unsafe { as_bytes_mut(&mut request) }).is_err() {
                    return Ok(()); // the client closed
                }
                // SAFETY: overwritten with the bytes of a valid request of this binary.
                let written = library.action_config(unsafe { request.assume_init_ref() }, &mut response);
                // SAFETY: zero-initialised storage, response written in place.
                stream.write_all(unsafe { as_bytes(&*written) }).map_err(io("writing a response"))?;
            }
        }
        Serve::PlannerInfo => {
            let mut answer = zeroed_box::<PlannerInfoResponse>();
            // SAFETY: zeroed storage of exactly one response.
            stream.read_exact(unsafe { as_bytes_mut(&mut answer) }).map_err(io("reading the template answer"))?;
            let _ = spoac_ipc_schema::ready::announce(SERVER_ROLE, serve.as_str());
            let mut request = zeroed_box::<PlannerInfoRequest>();
            loop {
                // SAFETY: zeroed storage of exactly one request.
                if stream.read_exact(unsafe { as_bytes_mut(&mut request) }).is_err() {
                    return Ok(());
                }
                // SAFETY: zeroed storage overwritten with the bytes of the planner's answer.
                stream.write_all(unsafe { as_bytes(answer.assume_init_ref()) }).map_err(io("writing a response"))?;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_ltm_case_is_answered_by_the_shipped_library() {
        let library = Library::load(spoac_memory::BUILTIN_LIBRARY_DIR).unwrap().into_clean().unwrap();
        for i in 0..LTM_CASES.len() {
            let request = boxed_action_config_request(i as u64, i);
            let mut slot = Box::<ActionConfigResponse>::new_uninit();
            let response = library.action_config(&request, &mut slot);
            check_config(response, i as u64).unwrap();
        }
    }

    #[test]
    fn serve_names_parse_and_bad_ones_are_named() {
        assert_eq!(Serve::parse("ltm").unwrap(), Serve::Ltm);
        assert!(Serve::parse("dns").unwrap_err().to_string().contains("\"dns\""));
    }
}
