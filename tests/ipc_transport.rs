//! The contracts on real iceoryx2, across OS processes.
//!
//! Every test that needs a peer spawns this very test binary again as a child
//! process (`child_process_entry`, selected by an environment variable), so the
//! two ends are separate processes with separate address spaces — not threads,
//! not a mock. Each test uses its own process group, so tests running in parallel
//! (and a group running on the same host) never see each other.

use std::io::{BufRead, BufReader, Write};
use std::mem::MaybeUninit;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use spoac_ipc_schema::alloc_audit::{self, CountingAllocator};
use spoac_ipc_schema::iceoryx2::prelude::ZeroCopySend;
use spoac_ipc_schema::services::{self, Topic};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ConfigStatus, InPlace, Name, OacInstance, Role, STM_MAX_OBJECTS,
    STM_MAX_PROPERTIES, StmObject, StmSnapshot, Transport, TransportError, Value, respond_in_place, wait_response,
};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

const CHILD_ROLE_ENV: &str = "SPOAC_IPC_TEST_CHILD";
const CHILD_GROUP_ENV: &str = "SPOAC_IPC_TEST_GROUP";
/// Every wait in these tests gives up (and fails the test) after this long.
const HANG_GUARD: Duration = Duration::from_secs(20);

fn unique_group(tag: &str) -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    format!("t-{tag}-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed))
}

/// A child process running `child_process_entry` in a role; killed on drop.
struct Peer {
    child: Child,
    stdin: Option<ChildStdin>,
    stdout: BufReader<ChildStdout>,
}

impl Peer {
    fn spawn(role: &str, group: &str) -> Peer {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "child_process_entry", "--ignored", "--nocapture", "--test-threads=1"])
            .env(CHILD_ROLE_ENV, role)
            .env(CHILD_GROUP_ENV, group)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("spawn child test process");
        let stdin = child.stdin.take();
        let stdout = BufReader::new(child.stdout.take().unwrap());
        Peer { child, stdin, stdout }
    }

    /// Reads the child's stdout until a line contains `prefix` (libtest prefixes the first line with the test name); returns it.
    fn expect_line(&mut self, prefix: &str) -> String {
        let mut line = String::new();
        loop {
            line.clear();
            let read = self.stdout.read_line(&mut line).expect("read child stdout");
            assert!(read > 0, "child exited before printing {prefix:?}");
            if line.contains(prefix) {
                return line.trim_end().to_owned();
            }
        }
    }

    /// Closes the child's stdin (its signal to finish) and waits for a clean exit.
    fn finish(mut self) {
        drop(self.stdin.take());
        let deadline = Instant::now() + HANG_GUARD;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                assert!(status.success(), "child failed: {status}");
                return;
            }
            assert!(Instant::now() < deadline, "child did not exit after stdin closed");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn name(s: &str) -> Name {
    Name::new(s).unwrap()
}

/// A snapshot filled to capacity (64 objects × 32 properties, every value kind),
/// deterministic in `sequence`.
fn fill_full_snapshot(snapshot: &mut StmSnapshot, sequence: u64) {
    snapshot.sequence = sequence;
    snapshot.tick = sequence * 10;
    snapshot.timestamp_ns = 1_000_000_007 * sequence;
    for o in 0..STM_MAX_OBJECTS {
        let object = snapshot.push_object(name(&format!("object-{o:02}"))).unwrap();
        fill_object(object, o, sequence);
    }
}

fn fill_object(object: &mut StmObject, o: usize, sequence: u64) {
    for p in 0..STM_MAX_PROPERTIES {
        let value = match p % 6 {
            0 => Value::Bool(p % 4 == 0),
            1 => Value::Int((o * 1000 + p) as i64 - 500),
            2 => Value::Float(o as f64 + p as f64 / 7.0),
            3 => Value::Symbol(name(&format!("sym-{o}-{p}"))),
            4 => Value::Ref(name(&format!("object-{:02}", (o + p) % STM_MAX_OBJECTS))),
            _ => Value::Vec3([o as f32, p as f32, sequence as f32]),
        };
        object.set(name(&format!("key.{p:02}")), value, sequence * 100 + p as u64, (p * 10) as u32).unwrap();
    }
}

fn expected_snapshot(sequence: u64) -> Box<StmSnapshot> {
    let mut snapshot = StmSnapshot::new_boxed();
    fill_full_snapshot(&mut snapshot, sequence);
    snapshot
}

fn publish_full_snapshot(publisher: &spoac_ipc_schema::TopicPublisher<StmSnapshot>, sequence: u64) {
    publisher
        .publish_in_place(|slot| {
            let snapshot = StmSnapshot::init(slot);
            fill_full_snapshot(snapshot, sequence);
            // SAFETY: `StmSnapshot::init` initialised every non-MaybeUninit field.
            unsafe { InPlace::written() }
        })
        .expect("publish snapshot");
}

/// Waits (sleeping on the wake-up listener) for the next sample, failing loudly
/// after [`HANG_GUARD`].
fn receive_within<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
    subscriber: &spoac_ipc_schema::TopicSubscriber<T>,
) -> T {
    let deadline = Instant::now() + HANG_GUARD;
    loop {
        if let Some(sample) = subscriber.receive().unwrap() {
            return *sample;
        }
        assert!(Instant::now() < deadline, "no sample on {} within {HANG_GUARD:?}", subscriber.service());
        subscriber.wait(Duration::from_millis(50)).unwrap();
    }
}

fn wait_for_stdin_eof() {
    let mut sink = String::new();
    while std::io::stdin().read_line(&mut sink).map(|n| n > 0).unwrap_or(false) {}
}

/// Entry point of the child processes; does nothing unless spawned by a test.
#[test]
#[ignore = "entry point of the child processes that the other tests spawn"]
fn child_process_entry() {
    // Run by hand (`--include-ignored`) it has nothing to do: only a test spawns it with a role.
    let Ok(role) = std::env::var(CHILD_ROLE_ENV) else { return };
    let group = std::env::var(CHILD_GROUP_ENV).unwrap();
    match role.as_str() {
        // Publishes snapshots 1, 2, 3, says so, and keeps connecting new
        // subscribers (delivering history) until told to stop.
        "publish-snapshots" => {
            let transport = Transport::open(&group, Role::Executive).unwrap();
            let publisher = transport.publisher(&services::CEA_SNAPSHOT).unwrap();
            for sequence in 1..=3 {
                publish_full_snapshot(&publisher, sequence);
            }
            println!("SENT 3");
            std::io::stdout().flush().unwrap();
            let (done_tx, done_rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                wait_for_stdin_eof();
                let _ = done_tx.send(());
            });
            while done_rx.recv_timeout(Duration::from_millis(5)).is_err() {
                publisher.update_connections().unwrap();
            }
        }
        // Serves getActionConfig: answers `<oac name>` → action `Echo-<first param>`,
        // config `params` = number of parameters, `objects` = objects carried.
        "config-server" => {
            let transport = Transport::open(&group, Role::Ltm).unwrap();
            let server = transport.server(&services::LTM_ACTION_CONFIG).unwrap();
            println!("READY");
            std::io::stdout().flush().unwrap();
            let (done_tx, done_rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                wait_for_stdin_eof();
                let _ = done_tx.send(());
            });
            while done_rx.try_recv().is_err() {
                server.wait(Duration::from_millis(20)).unwrap();
                while let Some(request) = server.receive().unwrap() {
                    let asked: &ActionConfigRequest = request.payload();
                    let mut response = ActionConfigResponse::empty(asked.request_id, ConfigStatus::Matched);
                    let first = asked.oac.params().first().map(|p| p.as_str()).unwrap_or("none");
                    response.action = name(&format!("Echo-{first}"));
                    response.push_config(name("params"), Value::Int(asked.oac.params().len() as i64)).unwrap();
                    response.push_config(name("objects"), Value::Int(asked.objects().len() as i64)).unwrap();
                    let colour = asked.object("cup1").and_then(|o| o.value("ivt.color"));
                    if let Some(colour) = colour {
                        response.push_config(name("colour"), colour).unwrap();
                    }
                    respond_in_place(&request, |slot| {
                        slot.write(response);
                        // SAFETY: the whole value was written.
                        unsafe { InPlace::written() }
                    })
                    .unwrap();
                }
            }
        }
        other => panic!("unknown child role {other}"),
    }
}

#[test]
fn full_snapshot_published_by_one_process_arrives_intact_in_another() {
    let group = unique_group("snap");
    let transport = Transport::open(&group, Role::Planner).unwrap();
    let subscriber = transport.subscriber(&services::CEA_SNAPSHOT).unwrap();
    let mut peer = Peer::spawn("publish-snapshots", &group);
    peer.expect_line("SENT");
    // The subscriber's buffer holds two; the newest must be snapshot 3, intact.
    let mut last = receive_within(&subscriber);
    while let Some(sample) = subscriber.receive().unwrap() {
        last = *sample;
    }
    assert_eq!(last.sequence, 3);
    assert_eq!(last.objects().len(), STM_MAX_OBJECTS);
    assert!(last.objects().iter().all(|o| o.properties().len() == STM_MAX_PROPERTIES));
    assert!(last == *expected_snapshot(3), "snapshot content differs after crossing processes");
    peer.finish();
}

#[test]
fn late_subscriber_gets_the_last_snapshot_only() {
    let group = unique_group("late");
    let mut peer = Peer::spawn("publish-snapshots", &group);
    peer.expect_line("SENT");
    // Subscribe after all three were sent: history 1 delivers exactly the last.
    let transport = Transport::open(&group, Role::Monitor).unwrap();
    let subscriber = transport.subscriber(&services::CEA_SNAPSHOT).unwrap();
    let first = receive_within(&subscriber);
    assert_eq!(first.sequence, 3, "history must deliver the newest snapshot");
    assert!(first == *expected_snapshot(3));
    std::thread::sleep(Duration::from_millis(100));
    assert!(subscriber.receive().unwrap().is_none(), "history 1 must deliver one snapshot, not more");
    peer.finish();
}

#[test]
fn request_response_round_trip_across_processes() {
    let group = unique_group("rpc");
    let mut peer = Peer::spawn("config-server", &group);
    peer.expect_line("READY");
    let transport = Transport::open(&group, Role::Executive).unwrap();
    let client = transport.client(&services::LTM_ACTION_CONFIG).unwrap();
    for (request_id, cup_colour) in [(41u64, "blue"), (42, "green")] {
        let oac = OacInstance::new(request_id, "grasp", &["cup1", "Stove", "rightHand"]).unwrap();
        let pending = client
            .request_in_place(|slot| {
                let request = ActionConfigRequest::init(slot, request_id, oac);
                let cup = request.push_object(name("cup1")).unwrap();
                cup.set(name("ivt.color"), Value::Symbol(name(cup_colour)), 1, 0).unwrap();
                request.push_object(name("self")).unwrap();
                // SAFETY: `ActionConfigRequest::init` initialised every non-MaybeUninit field.
                unsafe { InPlace::written() }
            })
            .unwrap();
        let response = wait_response(&pending, HANG_GUARD).unwrap().expect("no response within the hang guard");
        assert_eq!(response.request_id, request_id);
        assert_eq!(response.status, ConfigStatus::Matched);
        assert_eq!(response.action, "Echo-cup1");
        assert_eq!(response.config_value("params"), Some(Value::Int(3)));
        assert_eq!(response.config_value("objects"), Some(Value::Int(2)));
        assert_eq!(response.config_value("colour"), Some(Value::Symbol(name(cup_colour))));
    }
    peer.finish();
}

#[test]
fn two_groups_on_one_host_do_not_see_each_other() {
    let group_a = unique_group("ga");
    let group_b = unique_group("gb");
    let transport_b = Transport::open(&group_b, Role::Planner).unwrap();
    let in_b = transport_b.subscriber(&services::CEA_SNAPSHOT).unwrap();
    let mut peer = Peer::spawn("publish-snapshots", &group_a);
    peer.expect_line("SENT");
    // A subscriber of group A receives (so the publisher really is sending)…
    let transport_a = Transport::open(&group_a, Role::Planner).unwrap();
    let in_a = transport_a.subscriber(&services::CEA_SNAPSHOT).unwrap();
    assert_eq!(receive_within(&in_a).sequence, 3);
    // …while the one of group B, same service path, gets nothing.
    assert!(in_b.receive().unwrap().is_none(), "group B received group A's snapshot");
    assert_ne!(in_a.service(), in_b.service());
    peer.finish();
}

/// `StmSnapshot` as a build of a future schema version would define it.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v2.StmSnapshot")]
struct StmSnapshotV2 {
    sequence: u64,
    extra: [u8; 64],
}

/// Same path and QoS as the real snapshot service, other payload type.
const SNAPSHOT_AS_V2: Topic<StmSnapshotV2> = services::CEA_SNAPSHOT.retyped();

#[test]
fn schema_mismatch_fails_cleanly_naming_service_and_versions() {
    let group = unique_group("schema");
    let mut peer = Peer::spawn("publish-snapshots", &group);
    peer.expect_line("SENT");
    let transport = Transport::open(&group, Role::Planner).unwrap();
    let err = transport.subscriber(&SNAPSHOT_AS_V2).map(|_| ()).unwrap_err();
    match &err {
        TransportError::SchemaMismatch { service, expected, found } => {
            assert_eq!(service, &format!("spoac/{group}/cea/snapshot"));
            assert_eq!(expected, "spoac.v2.StmSnapshot");
            assert_eq!(found, "spoac.v1.StmSnapshot");
        }
        other => panic!("expected a schema mismatch, got {other}"),
    }
    let message = err.to_string();
    assert!(message.contains("cea/snapshot") && message.contains("v1") && message.contains("v2"), "{message}");
    peer.finish();
}

/// What `cycles` sends and receives of a snapshot cost in heap allocations, once
/// connected: `(send side, receive side)` in total — totals, so that a single
/// stray allocation in hundreds of cycles shows.
fn allocations_over(objects: usize, cycles: u64) -> (u64, u64) {
    let group = unique_group("alloc");
    let publisher_side = Transport::open(&group, Role::Executive).unwrap();
    let subscriber_side = Transport::open(&group, Role::Planner).unwrap();
    let publisher = publisher_side.publisher(&services::CEA_SNAPSHOT).unwrap();
    let subscriber = subscriber_side.subscriber(&services::CEA_SNAPSHOT).unwrap();
    let keys: Vec<Name> = (0..STM_MAX_PROPERTIES).map(|p| name(&format!("key.{p:02}"))).collect();
    let mut send_allocations = 0;
    let mut receive_allocations = 0;
    for sequence in 0..16 + cycles {
        let before_send = alloc_audit::thread_allocations();
        publisher
            .publish_in_place(|slot: &mut MaybeUninit<StmSnapshot>| {
                let snapshot = StmSnapshot::init(slot);
                snapshot.sequence = sequence;
                for o in 0..objects {
                    let object = snapshot.push_object(Name::from_static("cup")).unwrap();
                    for (p, key) in keys.iter().enumerate() {
                        let value = Value::Vec3([o as f32, p as f32, sequence as f32]);
                        object.set(*key, value, sequence, 0).unwrap();
                    }
                }
                // SAFETY: `StmSnapshot::init` initialised every non-MaybeUninit field.
                unsafe { InPlace::written() }
            })
            .unwrap();
        let before_receive = alloc_audit::thread_allocations();
        let sample = subscriber.receive().unwrap().expect("sample after send");
        assert_eq!(sample.sequence, sequence);
        assert_eq!(sample.objects().len(), objects);
        drop(sample);
        subscriber.clear_wakeups().unwrap();
        let after = alloc_audit::thread_allocations();
        // The first 16 cycles warm up: connections are established lazily.
        if sequence >= 16 {
            send_allocations += before_receive - before_send;
            receive_allocations += after - before_receive;
        }
    }
    (send_allocations, receive_allocations)
}

/// Receiving a snapshot allocates nothing once connected. Loaning + sending
/// costs exactly one small heap allocation per sample inside iceoryx2 0.10
/// (`SampleMutUninit::new` boxes an `Rc<ChunkMutInnerSharedState>` of 48 bytes),
/// the same for a 4-object and a full 64×32 snapshot — which is why the
/// executive's 30 Hz loop never sends itself but hands samples to its I/O thread.
/// If a future iceoryx2 stops allocating there, this test fails and the
/// executive can send from the loop.
#[test]
fn receiving_allocates_nothing_and_sending_costs_one_dependency_allocation_independent_of_size() {
    assert!(alloc_audit::is_installed(), "the counting allocator must be the global allocator");
    let (small_send, small_receive) = allocations_over(4, 500);
    let (full_send, full_receive) = allocations_over(STM_MAX_OBJECTS, 200);
    assert_eq!((small_receive, full_receive), (0, 0), "receiving a snapshot must not allocate, not once");
    assert_eq!(
        (small_send, full_send),
        (500, 200),
        "iceoryx2 0.10 allocates exactly once per loan; payload writes and send add nothing"
    );
}

/// Why the executive reads `is_connected` before it receives: a server sends its
/// answer and then lets the request go, and from then on the pending request
/// reads *not connected* while the answer still waits in its buffer. Reading
/// `is_connected` after an empty receive, with the answer arriving in between,
/// would throw the answer away (a configuration lost, an ltm-timeout 30 ticks later).
#[test]
fn an_answered_request_reads_not_connected_while_its_answer_waits() {
    let group = unique_group("rpc-answered");
    let transport = Transport::open(&group, Role::Executive).unwrap();
    let server = transport.server(&services::LTM_ACTION_CONFIG).unwrap();
    let client = transport.client(&services::LTM_ACTION_CONFIG).unwrap();
    assert_eq!(client.servers(), 1);
    let oac = OacInstance::new(7, "grasp", &["cup1", "Stove", "rightHand"]).unwrap();
    let pending = client
        .request_in_place(|slot| {
            ActionConfigRequest::init(slot, 7, oac);
            // SAFETY: `ActionConfigRequest::init` initialised every non-MaybeUninit field.
            unsafe { InPlace::written() }
        })
        .unwrap();
    assert!(pending.is_connected(), "the server holds the request");
    assert!(matches!(pending.receive(), Ok(None)), "nothing answered yet");
    let request = receive_request_within(&server);
    respond_in_place(&request, |slot| {
        slot.write(ActionConfigResponse::empty(7, ConfigStatus::Matched));
        // SAFETY: the whole value was written.
        unsafe { InPlace::written() }
    })
    .unwrap();
    drop(request);
    assert!(!pending.is_connected(), "the server let the answered request go");
    let answer = pending.receive().unwrap().expect("the answer is still there to take");
    assert_eq!(answer.request_id, 7);
}

fn receive_request_within(
    server: &spoac_ipc_schema::RpcServer<ActionConfigRequest, ActionConfigResponse>,
) -> spoac_ipc_schema::Request<ActionConfigRequest, ActionConfigResponse> {
    let deadline = std::time::Instant::now() + HANG_GUARD;
    loop {
        if let Some(request) = server.receive().unwrap() {
            return request;
        }
        assert!(std::time::Instant::now() < deadline, "the request did not arrive");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}
