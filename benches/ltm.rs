//! Long-term memory timing.
//!
//! 1. getActionConfig service time, in process (criterion): the compiled `match`
//!    rules of the shipped library for a rule hit (`grasp` of a burti), a miss
//!    after two rules (`grasp` of a cup) and a super-OAC (`open-complete`).
//!    Target: under 5 µs.
//! 2. getActionConfig round trip to another process, p50/p99/max over many
//!    requests: through iceoryx2 against the real `spoac ltm` (the client
//!    busy-polls the response, as a latency benchmark may), and against a
//!    Unix-domain-socket baseline measured in the same run — a child process
//!    serving the same library, the same fixed-size request and response copied
//!    through a `SOCK_STREAM` socket with blocking reads.
//!
//! `cargo bench --bench ltm` runs both; without `--bench` (e.g. `cargo test
//! --benches`) the round trips run only a few requests to check they work.

use std::hint::black_box;
use std::io::{BufRead, BufReader, Read, Write};
use std::mem::{MaybeUninit, size_of};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::Criterion;
use spoac_ipc_schema::services::LTM_ACTION_CONFIG;
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ConfigStatus, InPlace, Name, OacInstance, Role, Transport, Value,
};
use spoac_memory::{BUILTIN_LIBRARY_DIR, Library};

const UDS_SERVER_ENV: &str = "SPOAC_BENCH_LTM_UDS_SERVER";
const HANG_GUARD: Duration = Duration::from_secs(20);

fn library() -> Library {
    Library::load(BUILTIN_LIBRARY_DIR).expect("read the library").into_clean().expect("clean shipped library")
}

/// (label, oac, params, the first parameter's `ivt.name`).
const CASES: [(&str, &str, &[&str], Option<&str>); 3] = [
    ("grasp burti (rule 2 matches)", "grasp", &["burti1", "Stove", "rightHand"], Some("burti")),
    ("grasp cup (no rule, default)", "grasp", &["cup1", "Stove", "rightHand"], Some("cup")),
    ("open-complete (super-OAC)", "open-complete", &["Fridge", "leftHand"], None),
];

fn fill_request<'a>(
    slot: &'a mut MaybeUninit<ActionConfigRequest>,
    id: u64,
    oac: &str,
    params: &[&str],
    ivt_name: Option<&str>,
) -> &'a mut ActionConfigRequest {
    let request = ActionConfigRequest::init(slot, id, OacInstance::new(id, oac, params).unwrap());
    if let Some(ivt_name) = ivt_name {
        let object = request.push_object(Name::new(params[0]).unwrap()).unwrap();
        object.set(Name::new("ivt.name").unwrap(), Value::Symbol(Name::new(ivt_name).unwrap()), 0, 0).unwrap();
        object.set(Name::new("isObject").unwrap(), Value::Bool(true), 0, 0).unwrap();
    }
    let robot = request.push_object(Name::new("self").unwrap()).unwrap();
    robot.set(Name::new("robotLocation").unwrap(), Value::Ref(Name::new("Stove").unwrap()), 0, 0).unwrap();
    request
}

fn boxed_request(id: u64, oac: &str, params: &[&str], ivt_name: Option<&str>) -> Box<ActionConfigRequest> {
    let mut slot = Box::<ActionConfigRequest>::new_uninit();
    fill_request(&mut slot, id, oac, params, ivt_name);
    // SAFETY: `fill_request` initialised every field that is not MaybeUninit.
    unsafe { slot.assume_init() }
}

fn bench_service_time(c: &mut Criterion) {
    let library = library();
    let mut group = c.benchmark_group("ltm/get_action_config (in process)");
    for (label, oac, params, ivt_name) in CASES {
        let request = boxed_request(1, oac, params, ivt_name);
        let mut slot = Box::<ActionConfigResponse>::new_uninit();
        group.bench_function(label, |b| {
            b.iter(|| {
                let response = library.action_config(black_box(&request), &mut slot);
                black_box(response.status)
            })
        });
    }
    group.finish();
}

struct Percentiles {
    p50: Duration,
    p99: Duration,
    max: Duration,
    count: usize,
}

fn percentiles(mut samples: Vec<Duration>) -> Percentiles {
    samples.sort_unstable();
    let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
    Percentiles { p50: at(0.50), p99: at(0.99), max: *samples.last().unwrap(), count: samples.len() }
}

fn print_row(label: &str, p: &Percentiles) {
    println!(
        "{label:<44} n={:<6} p50 {:>8.1} µs   p99 {:>8.1} µs   max {:>8.1} µs",
        p.count,
        p.p50.as_secs_f64() * 1e6,
        p.p99.as_secs_f64() * 1e6,
        p.max.as_secs_f64() * 1e6
    );
}

/// A child process killed on drop.
struct ChildGuard(Child);

impl Drop for ChildGuard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_for_line(child: &mut Child, prefix: &str) {
    let stdout = child.stdout.take().unwrap();
    let (sender, receiver) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = sender.send(line);
        }
    });
    let line = receiver.recv_timeout(HANG_GUARD).unwrap_or_else(|e| panic!("no {prefix:?} line from child: {e}"));
    assert!(line.starts_with(prefix), "unexpected line {line:?}");
}

fn iceoryx2_round_trips(requests: usize) -> Percentiles {
    let group = format!("bench-ltm-{}", std::process::id());
    let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["ltm", "--group", &group, "--library", BUILTIN_LIBRARY_DIR])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn spoac ltm");
    wait_for_line(&mut child, "ltm ready");
    let _guard = ChildGuard(child);
    let transport = Transport::open(&group, Role::Bench).unwrap();
    let client = transport.client(&LTM_ACTION_CONFIG).unwrap();
    let mut samples = Vec::with_capacity(requests);
    for i in 0..requests + requests / 10 {
        let (_, oac, params, ivt_name) = CASES[i % CASES.len()];
        let start = Instant::now();
        let pending = client
            .request_in_place(|slot| {
                fill_request(slot, i as u64, oac, params, ivt_name);
                // SAFETY: `fill_request` initialised the request in place.
                unsafe { InPlace::written() }
            })
            .unwrap();
        let status = loop {
            if let Some(response) = pending.receive().unwrap() {
                break response.payload().status;
            }
            assert!(start.elapsed() < HANG_GUARD, "no getActionConfig answer from spoac ltm");
            std::hint::spin_loop();
        };
        let elapsed = start.elapsed();
        assert_ne!(status, ConfigStatus::UnknownOac);
        if i >= requests / 10 {
            samples.push(elapsed); // the first tenth warms up
        }
    }
    percentiles(samples)
}

fn as_bytes<T>(value: &T) -> &[u8] {
    // SAFETY: reading the bytes of a live value; the payloads are repr(C) and
    // their unused MaybeUninit slots are sent as they are, as shared memory would.
    unsafe { core::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

fn uds_server(path: &str) {
    let library = library();
    let listener = UnixListener::bind(path).expect("bind");
    println!("uds ready");
    let _ = std::io::stdout().flush();
    let (mut stream, _) = listener.accept().expect("accept");
    let mut request = Box::<ActionConfigRequest>::new_uninit();
    let mut response = Box::<ActionConfigResponse>::new_uninit();
    loop {
        // SAFETY: the buffer is exactly one request; the client sends bytes of a
        // valid request built by this same binary.
        let buffer = unsafe {
            core::slice::from_raw_parts_mut(request.as_mut_ptr().cast::<u8>(), size_of::<ActionConfigRequest>())
        };
        if stream.read_exact(buffer).is_err() {
            return; // client closed
        }
        // SAFETY: fully overwritten by `read_exact` with a valid request's bytes.
        let written = library.action_config(unsafe { request.assume_init_ref() }, &mut response);
        stream.write_all(as_bytes(written)).expect("write response");
    }
}

fn uds_round_trips(requests: usize) -> Percentiles {
    let path = std::env::temp_dir().join(format!("spoac-bench-ltm-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let mut child = Command::new(std::env::current_exe().unwrap())
        .env(UDS_SERVER_ENV, &path)
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn UDS server");
    wait_for_line(&mut child, "uds ready");
    let _guard = ChildGuard(child);
    let mut stream = UnixStream::connect(&path).expect("connect");
    stream.set_read_timeout(Some(HANG_GUARD)).unwrap();
    let mut samples = Vec::with_capacity(requests);
    let mut request = Box::<ActionConfigRequest>::new_uninit();
    let mut response = Box::<ActionConfigResponse>::new_uninit();
    for i in 0..requests + requests / 10 {
        let (_, oac, params, ivt_name) = CASES[i % CASES.len()];
        let start = Instant::now();
        let filled = fill_request(&mut request, i as u64, oac, params, ivt_name);
        stream.write_all(as_bytes(filled)).expect("send request");
        // SAFETY: the buffer is exactly one response.
        let buffer = unsafe {
            core::slice::from_raw_parts_mut(response.as_mut_ptr().cast::<u8>(), size_of::<ActionConfigResponse>())
        };
        stream.read_exact(buffer).expect("UDS response");
        let elapsed = start.elapsed();
        // SAFETY: overwritten with the bytes of a valid response from the server.
        assert_ne!(unsafe { response.assume_init_ref() }.status, ConfigStatus::UnknownOac);
        if i >= requests / 10 {
            samples.push(elapsed);
        }
    }
    drop(stream);
    let _ = std::fs::remove_file(&path);
    percentiles(samples)
}

fn main() {
    if let Ok(path) = std::env::var(UDS_SERVER_ENV) {
        uds_server(&path);
        return;
    }
    let benchmarking = std::env::args().any(|a| a == "--bench");
    let mut criterion = Criterion::default().configure_from_args();
    bench_service_time(&mut criterion);
    criterion.final_summary();

    let requests = if benchmarking { 20_000 } else { 50 };
    println!();
    println!(
        "getActionConfig round trip to another process (request {} B, response {} B), same run:",
        size_of::<ActionConfigRequest>(),
        size_of::<ActionConfigResponse>()
    );
    let iceoryx2 = iceoryx2_round_trips(requests);
    let uds = uds_round_trips(requests);
    print_row("iceoryx2 (spoac ltm, waitset wake-up)", &iceoryx2);
    print_row("Unix domain socket baseline (blocking)", &uds);
    println!(
        "ratio iceoryx2 / UDS: p50 {:.2}, p99 {:.2}",
        iceoryx2.p50.as_secs_f64() / uds.p50.as_secs_f64(),
        iceoryx2.p99.as_secs_f64() / uds.p99.as_secs_f64()
    );
}
