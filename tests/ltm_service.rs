//! The long-term memory as a real process: `spoac ltm` serving the shipped
//! library over iceoryx2, asked by this test process as a client.
//!
//! Each test starts its own `spoac ltm` in its own process group, so tests run in
//! parallel without seeing each other. Every wait fails the test loudly after
//! [`HANG_GUARD`]; nothing here asserts how fast anything is.

use std::io::{BufRead, BufReader};
use std::mem::MaybeUninit;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use spoac_episodes::{EpisodeStore, Filter};
use spoac_ipc_schema::docs::{LtmRequest, LtmResponse, ReliabilityRow, decode, encode};
use spoac_ipc_schema::services::{CEA_EVENTS, LTM_ABOUT, LTM_ACTION_CONFIG, LTM_QUERY, PLAN_COMMANDS, PLAN_EVENTS};
use spoac_ipc_schema::{
    ActionConfigRequest, ActionConfigResponse, ActionOutcome, CeaEvent, CeaEventKind, ConfigStatus, FailureReason,
    InPlace, LtmAbout, Name, OacInstance, PlanCommand, PlanCommandKind, PlannerEvent, PlannerEventKind, Role,
    RpcClient, TopicPublisher, TopicSubscriber, Transport, Value, wait_response, wait_response_bytes,
};

/// Every wait gives up (and fails the test) after this long.
const HANG_GUARD: Duration = Duration::from_secs(20);

fn unique_group(tag: &str) -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    format!("t-ltm-{tag}-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed))
}

/// A `spoac ltm` child process; killed (and reaped) on drop, also when a test panics.
struct LtmProcess {
    child: Child,
    stdout: Receiver<String>,
}

impl LtmProcess {
    fn spawn(args: &[&str]) -> LtmProcess {
        let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
            .arg("ltm")
            .args(args)
            .env_remove("SPOAC_LIBRARY")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn `spoac ltm`");
        let (sender, stdout) = channel();
        let pipe = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
        LtmProcess { child, stdout }
    }

    /// Starts `spoac ltm --group GROUP` and waits for its readiness line.
    fn serving(group: &str) -> LtmProcess {
        LtmProcess::serving_with(group, &[]).0
    }

    /// [`LtmProcess::serving`] with more arguments; also returns the readiness line.
    fn serving_with(group: &str, args: &[&str]) -> (LtmProcess, String) {
        let mut all = vec!["--group", group];
        all.extend_from_slice(args);
        let mut process = LtmProcess::spawn(&all);
        let line = match process.stdout.recv_timeout(HANG_GUARD) {
            Ok(line) => line,
            Err(e) => {
                let status = process.child.try_wait().ok().flatten();
                panic!("`spoac ltm` printed no readiness line within {HANG_GUARD:?} ({e}); exit status: {status:?}")
            }
        };
        assert!(line.starts_with("ltm ready: group "), "unexpected first line {line:?}");
        (process, line)
    }

    /// Waits for the process to exit, failing the test after [`HANG_GUARD`].
    fn wait_exit(&mut self) -> ExitStatus {
        let deadline = Instant::now() + HANG_GUARD;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < deadline, "`spoac ltm` did not exit within {HANG_GUARD:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for LtmProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct Client {
    _transport: Transport,
    query: RpcClient<[u8], [u8]>,
    config: RpcClient<ActionConfigRequest, ActionConfigResponse>,
}

impl Client {
    fn open(group: &str) -> Client {
        let transport = Transport::open(group, Role::Cli).unwrap();
        let query = transport.byte_client(&LTM_QUERY).unwrap();
        let config = transport.client(&LTM_ACTION_CONFIG).unwrap();
        Client { _transport: transport, query, config }
    }

    fn ask_bytes(&self, bytes: &[u8]) -> LtmResponse {
        let pending = self.query.request_bytes(bytes).unwrap();
        let response = wait_response_bytes(&pending, HANG_GUARD)
            .unwrap()
            .unwrap_or_else(|| panic!("no ltm/query answer within {HANG_GUARD:?}"));
        decode(response.payload()).expect("the LTM answers postcard LtmResponse bytes")
    }

    fn ask(&self, request: &LtmRequest) -> LtmResponse {
        self.ask_bytes(&encode(request).unwrap())
    }

    /// getActionConfig for `oac(params)` with the given objects' properties.
    fn configure(&self, oac: &str, params: &[&str], objects: &[(&str, &[(&str, Value)])]) -> ActionConfigResponse {
        self.configure_instance(OacInstance::new(77, oac, params).unwrap(), objects)
    }

    /// getActionConfig for one instance.
    fn configure_instance(&self, instance: OacInstance, objects: &[(&str, &[(&str, Value)])]) -> ActionConfigResponse {
        let pending = self
            .config
            .request_in_place(|slot| {
                let request = ActionConfigRequest::init(slot, 5, instance);
                for (id, props) in objects {
                    let object = request.push_object(Name::new(id).unwrap()).unwrap();
                    for (key, value) in *props {
                        object.set(Name::new(key).unwrap(), *value, 0, 0).unwrap();
                    }
                }
                // SAFETY: `init` wrote every field that is not MaybeUninit.
                unsafe { InPlace::written() }
            })
            .unwrap();
        let response = wait_response(&pending, HANG_GUARD)
            .unwrap()
            .unwrap_or_else(|| panic!("no ltm/action-config answer within {HANG_GUARD:?}"));
        let mut copy = MaybeUninit::<ActionConfigResponse>::uninit();
        copy.write(*response.payload());
        // SAFETY: written on the line above.
        unsafe { copy.assume_init() }
    }
}

fn sym(s: &str) -> Value {
    Value::Symbol(Name::new(s).unwrap())
}

#[test]
fn get_scenario_and_get_action_answer_from_the_shipped_library() {
    let group = unique_group("docs");
    let _ltm = LtmProcess::serving(&group);
    let client = Client::open(&group);

    match client.ask(&LtmRequest::GetScenario("make-drink".into())) {
        LtmResponse::Scenario(scenario) => {
            assert_eq!(scenario.name, "make-drink");
            assert_eq!(
                scenario.activity_controllers,
                ["PlannerBridge", "SearchObjectsController", "DropRecoveryController"]
            );
            assert_eq!(scenario.goals[0].placeholders, ["CUP", "JUICE"]);
        }
        other => panic!("getScenario(make-drink) answered {other:?}"),
    }
    match client.ask(&LtmRequest::GetAction("grasp".into())) {
        LtmResponse::Action(action) => {
            assert_eq!(action.params, ["x", "l", "h"]);
            assert!(action.plannable);
            assert!(action.precondition.contains("(K(?l = Sideboard) | K(?l = Stove))"), "{}", action.precondition);
            assert!(action.effect.starts_with("add(Kf, inHand(?x, ?h))"), "{}", action.effect);
        }
        other => panic!("getAction(grasp) answered {other:?}"),
    }
    match client.ask(&LtmRequest::GetAction("look-around".into())) {
        LtmResponse::Action(action) => assert!(!action.plannable),
        other => panic!("getAction(look-around) answered {other:?}"),
    }
    assert!(matches!(client.ask(&LtmRequest::GetAction("fly".into())), LtmResponse::NotFound(_)));
}

#[test]
fn garbage_bytes_get_an_error_response_and_the_service_keeps_serving() {
    let group = unique_group("garbage");
    let _ltm = LtmProcess::serving(&group);
    let client = Client::open(&group);
    match client.ask_bytes(&[0xde, 0xad, 0xbe, 0xef, 0xff]) {
        LtmResponse::Error(message) => assert!(message.contains("not a postcard LtmRequest"), "{message}"),
        other => panic!("garbage answered {other:?}"),
    }
    assert!(matches!(client.ask(&LtmRequest::ListLibrary), LtmResponse::Library { .. }));
}

#[test]
fn get_action_config_runs_the_match_rules_on_the_objects_in_the_request() {
    let group = unique_group("config");
    let _ltm = LtmProcess::serving(&group);
    let client = Client::open(&group);

    let burti =
        client.configure("grasp", &["burti1", "Stove", "rightHand"], &[("burti1", &[("ivt.name", sym("burti"))])]);
    assert_eq!((burti.request_id, burti.status, burti.action.as_str()), (5, ConfigStatus::Matched, "BoxGrasp"));

    let cup = client.configure("grasp", &["cup1", "Stove", "rightHand"], &[("cup1", &[("ivt.name", sym("cup"))])]);
    assert_eq!((cup.status, cup.action.as_str()), (ConfigStatus::Default, "Grasp"));

    let partial = client.configure("open-partial", &["Fridge", "rightHand"], &[]);
    assert_eq!(partial.action.as_str(), "OpenDoor");
    assert_eq!(partial.config_value("mode"), Some(sym("partial")));

    let complete = client.configure("open-complete", &["Fridge", "leftHand"], &[]);
    assert_eq!(complete.action.as_str(), "SuperOAC");
    let subs: Vec<String> = complete.sub_oacs().iter().map(|s| s.to_string()).collect();
    assert_eq!(subs, ["open-complete-not-looking(Fridge, leftHand)#0", "look-around()#0"]);

    let unknown = client.configure("teleport", &["Fridge"], &[]);
    assert_eq!(unknown.status, ConfigStatus::UnknownOac);
    let arity = client.configure("move", &["Fridge"], &[]);
    assert_eq!(arity.status, ConfigStatus::WrongArity);
}

#[test]
fn sigterm_stops_the_service_cleanly() {
    let group = unique_group("sigterm");
    let mut ltm = LtmProcess::serving(&group);
    let pid = ltm.child.id().to_string();
    let kill = Command::new("kill").args(["-TERM", &pid]).status().expect("run kill");
    assert!(kill.success());
    let status = ltm.wait_exit();
    assert!(status.success(), "`spoac ltm` exited with {status:?} on SIGTERM");
}

#[test]
fn a_library_with_problems_is_refused_with_the_report() {
    let dir = std::env::temp_dir().join(format!("spoac-ltm-bad-{}", std::process::id()));
    let oacs: PathBuf = dir.join("oacs");
    std::fs::create_dir_all(&oacs).unwrap();
    std::fs::write(oacs.join("fly.json"), "{\"name\": \"fly\", \"params\": [], \"action\": \"Fly\"}\n").unwrap();
    let group = unique_group("refuse");
    let mut ltm = LtmProcess::spawn(&["--group", &group, "--library", dir.to_str().unwrap()]);
    let status = ltm.wait_exit();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut ltm.child.stderr.take().unwrap(), &mut stderr).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("oacs/fly.json:1:41: unknown action \"Fly\""), "{stderr}");
    assert!(stderr.contains("not starting"), "{stderr}");
}

/// The executive's side of the episodic memory: configuration requests and
/// `cea/events` as the executive sends them.
struct FakeExecutive {
    client: Client,
    events: TopicPublisher<CeaEvent>,
    sequence: u64,
}

impl FakeExecutive {
    fn open(group: &str) -> FakeExecutive {
        let client = Client::open(group);
        let events = client._transport.publisher(&CEA_EVENTS).unwrap();
        FakeExecutive { client, events, sequence: 0 }
    }

    fn emit(&mut self, tick: u64, kind: CeaEventKind, oac: OacInstance, outcome: ActionOutcome, reason: FailureReason) {
        self.sequence += 1;
        let event = CeaEvent {
            sequence: self.sequence,
            tick,
            timestamp_ns: tick * 33_333_333,
            kind,
            outcome,
            reason,
            queue_len: 0,
            action: oac,
            detail: Name::EMPTY,
        };
        self.events.publish(event).unwrap();
    }

    /// One grasp of `cup1` with `hand`: configured, started, ended.
    fn grasp(&mut self, id: u64, hand: &str, slipped: bool) {
        let oac = OacInstance::new(id, "grasp", &["cup1", "Stove", hand]).unwrap();
        self.client.configure_instance(oac, &[("cup1", &[("ivt.name", sym("cup"))])]);
        let tick = id * 100;
        self.emit(tick, CeaEventKind::ActionStarted, oac, ActionOutcome::None, FailureReason::None);
        let (outcome, reason) = if slipped {
            (ActionOutcome::Failed, FailureReason::ObjectSlipped)
        } else {
            (ActionOutcome::Succeeded, FailureReason::None)
        };
        self.emit(tick + 60, CeaEventKind::ActionFinished, oac, outcome, reason);
    }

    fn reliability(&self) -> (bool, Vec<ReliabilityRow>) {
        match self.client.ask(&LtmRequest::GetReliability) {
            LtmResponse::Reliability { recording, rows } => (recording, rows),
            other => panic!("getReliability answered {other:?}"),
        }
    }
}

fn episode_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spoac-ltm-episodes-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Rows in the episode file, read as any SQLite client would (0 while it has no table).
fn stored_episodes(path: &std::path::Path) -> u64 {
    let Ok(store) = EpisodeStore::open_read_only(path) else { return 0 };
    store.count(&Filter::default()).unwrap_or(0)
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + HANG_GUARD;
    while !done() {
        assert!(Instant::now() < deadline, "{what} within {HANG_GUARD:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn grasp_row<'a>(rows: &'a [ReliabilityRow], hand: &str) -> &'a ReliabilityRow {
    rows.iter()
        .find(|r| r.oac == "grasp" && r.hand.as_deref() == Some(hand) && r.object_class.as_deref() == Some("cup"))
        .unwrap_or_else(|| panic!("no grasp/cup/{hand} row in {rows:?}"))
}

#[test]
fn an_ltm_with_episodes_records_what_ends_and_serves_the_counts() {
    let dir = episode_dir("record");
    let path = dir.join("episodes.sqlite");
    let group = unique_group("episodes");
    let (_ltm, ready) = LtmProcess::serving_with(&group, &["--episodes", path.to_str().unwrap(), "--run", "test-run"]);
    assert!(ready.contains("0 stored, schema v1, run test-run"), "{ready}");
    let mut executive = FakeExecutive::open(&group);
    for id in 1..=6 {
        executive.grasp(id, "leftHand", id % 3 != 0);
        executive.grasp(100 + id, "rightHand", false);
    }
    wait_until("12 episodes in the file", || stored_episodes(&path) == 12);
    let (recording, rows) = executive.reliability();
    assert!(recording);
    let left = grasp_row(&rows, "leftHand");
    assert_eq!((left.attempts, left.successes, left.ticks, left.timed), (6, 2, 360, 6));
    assert_eq!(grasp_row(&rows, "rightHand").successes, 6);
    // What a person sees: the stats command over the same file.
    let stats = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["episodes", "--db", path.to_str().unwrap(), "stats"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&stats.stdout);
    assert!(stats.status.success(), "{text}{}", String::from_utf8_lossy(&stats.stderr));
    assert!(text.contains("grasp [default, cup, leftHand]"), "{text}");
    assert!(text.contains("object-slipped ×4"), "{text}");
}

#[test]
fn an_ltm_without_episodes_says_it_records_nothing() {
    let group = unique_group("no-episodes");
    let _ltm = LtmProcess::serving(&group);
    let executive = FakeExecutive::open(&group);
    assert_eq!(executive.reliability(), (false, Vec::new()));
}

#[test]
fn killing_the_ltm_mid_write_loses_no_committed_episode_and_the_next_starts_from_them() {
    let dir = episode_dir("kill");
    let path = dir.join("episodes.sqlite");
    let group = unique_group("episodes-kill");
    let (mut ltm, _) = LtmProcess::serving_with(&group, &["--episodes", path.to_str().unwrap()]);
    let mut executive = FakeExecutive::open(&group);
    let mut id = 0;
    // Keep the writer busy, and kill it while episodes are still coming.
    while stored_episodes(&path) < 40 {
        id += 1;
        executive.grasp(id, if id % 2 == 0 { "leftHand" } else { "rightHand" }, id % 4 == 0);
        assert!(id < 10_000, "the LTM never committed 40 episodes");
    }
    let committed = stored_episodes(&path);
    for _ in 0..20 {
        id += 1;
        executive.grasp(id, "rightHand", false);
    }
    ltm.child.kill().unwrap(); // SIGKILL
    ltm.child.wait().unwrap();
    let plain = rusqlite::Connection::open(&path).unwrap();
    let check: String = plain.query_row("PRAGMA integrity_check", [], |r| r.get(0)).unwrap();
    assert_eq!(check, "ok");
    let after_kill = stored_episodes(&path);
    assert!(after_kill >= committed, "{after_kill} episodes after the kill, {committed} committed before");
    drop(executive);

    // The next LTM starts from everything the file holds.
    let (_ltm, ready) = LtmProcess::serving_with(&group, &["--episodes", path.to_str().unwrap()]);
    assert!(ready.contains(&format!("({after_kill} stored")), "{ready}");
    let executive = FakeExecutive::open(&group);
    let (_, rows) = executive.reliability();
    let attempts: u64 = rows.iter().map(|r| r.attempts).sum();
    assert_eq!(attempts, after_kill);
}

#[test]
fn an_episode_file_the_ltm_cannot_use_never_stops_it() {
    let dir = episode_dir("foreign");
    let path = dir.join("notes.sqlite");
    rusqlite::Connection::open(&path).unwrap().execute_batch("CREATE TABLE notes (text TEXT)").unwrap();
    let group = unique_group("episodes-foreign");
    let (_ltm, ready) = LtmProcess::serving_with(&group, &["--episodes", path.to_str().unwrap()]);
    assert!(ready.contains("episodes NOT WRITTEN YET") && ready.contains("not a SPOAC episode file"), "{ready}");
    // The library is served as always, and episodes are still counted.
    let mut executive = FakeExecutive::open(&group);
    assert!(matches!(executive.client.ask(&LtmRequest::ListLibrary), LtmResponse::Library { .. }));
    executive.grasp(1, "leftHand", true);
    wait_until("the episode counted", || {
        let (_, rows) = executive.reliability();
        rows.iter().any(|r| r.attempts == 1)
    });
    let notes: i64 = rusqlite::Connection::open(&path)
        .unwrap()
        .query_row("SELECT count(*) FROM sqlite_schema WHERE name = 'episodes'", [], |r| r.get(0))
        .unwrap();
    assert_eq!(notes, 0, "the other application's database was left alone");
}

/// The shipped library plus an OAC with two rules that both hold for cups.
fn library_with_two_cup_rules(tag: &str) -> PathBuf {
    let dir = episode_dir(tag).join("library");
    let shipped = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("memory/library");
    for sub in ["oacs", "scenarios"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        for entry in std::fs::read_dir(shipped.join(sub)).unwrap().map(Result::unwrap) {
            std::fs::copy(entry.path(), dir.join(sub).join(entry.file_name())).unwrap();
        }
    }
    std::fs::write(
        dir.join("oacs/pick.json"),
        r#"{"name": "pick", "params": ["x", "l", "h"], "action": "Grasp",
            "match": [{"x": {"ivt.name": "cup"}, "action": "BoxGrasp"}, {"x": {"ivt.name": "cup"}, "action": "Grasp"}]}"#,
    )
    .unwrap();
    dir
}

#[test]
fn where_two_rules_hold_the_ltm_configures_with_the_one_that_has_worked() {
    let library = library_with_two_cup_rules("rules");
    let path = library.parent().unwrap().join("episodes.sqlite");
    let group = unique_group("episodes-rules");
    let (_ltm, _) = LtmProcess::serving_with(
        &group,
        &["--library", library.to_str().unwrap(), "--episodes", path.to_str().unwrap()],
    );
    let mut executive = FakeExecutive::open(&group);
    let cup: &[(&str, &[(&str, Value)])] = &[("cup1", &[("ivt.name", sym("cup"))])];
    // (the rule the LTM should choose, whether that pick then works)
    let steps = [(0, false), (1, true), (1, true)];
    for (id, (rule, works)) in (1..).zip(steps) {
        let oac = OacInstance::new(id, "pick", &["cup1", "Stove", "rightHand"]).unwrap();
        let answer = executive.client.configure_instance(oac, cup);
        assert_eq!(answer.matched_rule, rule, "pick #{id}: untried rules keep their order; one that failed yields");
        let (outcome, reason) = if works {
            (ActionOutcome::Succeeded, FailureReason::None)
        } else {
            (ActionOutcome::Failed, FailureReason::GraspMissed)
        };
        executive.emit(id * 100, CeaEventKind::ActionStarted, oac, ActionOutcome::None, FailureReason::None);
        executive.emit(id * 100 + 50, CeaEventKind::ActionFinished, oac, outcome, reason);
        // The LTM reads the events before it serves the next configuration.
        wait_until("the pick counted", || {
            let (_, rows) = executive.reliability();
            rows.iter().any(|r| r.oac == "pick" && r.attempts == id)
        });
    }
    let store = EpisodeStore::open_read_only(&path);
    let mut rules = Vec::new();
    wait_until("three picks in the file", || stored_episodes(&path) == 3);
    store.unwrap().for_each(&Filter::default(), None, |e| rules.push(e.rule)).unwrap();
    assert_eq!(rules, [Some(0), Some(1), Some(1)]);
}

/// The newest `ltm/about` sample of `group`, waiting up to [`HANG_GUARD`] when `wait`.
fn ltm_about(transport: &Transport, wait: bool) -> Option<LtmAbout> {
    let about = transport.subscriber(&LTM_ABOUT).unwrap();
    let deadline = Instant::now() + if wait { HANG_GUARD } else { Duration::from_millis(300) };
    loop {
        if let Some(sample) = about.latest().unwrap() {
            return Some(*sample.payload());
        }
        if Instant::now() >= deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn an_ltm_says_what_library_it_serves_and_a_replica_leaves_that_to_the_robots() {
    let group = unique_group("about");
    let (_ltm, ready) = LtmProcess::serving_with(&group, &[]);
    let client = Client::open(&group);
    let LtmResponse::Digest(served) = client.ask(&LtmRequest::GetDigest) else { panic!("GetDigest is answered") };
    assert!(served.oacs > 0 && served.scenarios > 0, "{served:?}");
    assert!(ready.contains(&format!("digest {:016x}", served.digest)), "{ready}");
    let transport = Transport::open(&group, Role::Cli).unwrap();
    assert_eq!(ltm_about(&transport, true), Some(served), "ltm/about carries what ltm/query says");

    let replica_group = unique_group("about-replica");
    let (_replica, ready) = LtmProcess::serving_with(&replica_group, &["--replica"]);
    assert!(ready.contains(", a replica"), "{ready}");
    let replica_client = Client::open(&replica_group);
    let LtmResponse::Digest(replica) = replica_client.ask(&LtmRequest::GetDigest) else { panic!("GetDigest") };
    assert_eq!(replica, served, "the same shipped library, the same digest");
    let transport = Transport::open(&replica_group, Role::Cli).unwrap();
    assert_eq!(ltm_about(&transport, false), None, "a replica publishes no ltm/about");

    let other = library_with_two_cup_rules("about-other");
    let other_group = unique_group("about-other");
    let (_other, _) = LtmProcess::serving_with(&other_group, &["--library", other.to_str().unwrap()]);
    let LtmResponse::Digest(changed) = Client::open(&other_group).ask(&LtmRequest::GetDigest) else { panic!() };
    assert_ne!(changed.digest, served.digest, "one OAC's rules changed");
}

/// `spoac planner --ltm-replica` in `group` (whose LTM is a replica), its stdout
/// and stderr lines as they come, and the child.
fn replica_planner(group: &str) -> (Child, Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spoac"))
        .args(["planner", "--group", group, "--ltm-replica", "--ltm-timeout-s", "3"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn `spoac planner`");
    let (sender, lines) = channel();
    for pipe in [
        Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
        Box::new(child.stderr.take().unwrap()),
    ] {
        let sender = sender.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
    }
    (child, lines)
}

/// Lines until one contains `needle` (that one is returned), or panics with all;
/// the robot's `ltm/about` publisher, if there is one, hands its history to new
/// subscribers meanwhile.
fn line_with(lines: &Receiver<String>, needle: &str, about: Option<&TopicPublisher<LtmAbout>>) -> String {
    let deadline = Instant::now() + HANG_GUARD;
    let mut seen = Vec::new();
    while Instant::now() < deadline {
        if let Some(about) = about {
            about.update_connections().unwrap();
        }
        match lines.recv_timeout(Duration::from_millis(20)) {
            Ok(line) if line.contains(needle) => return line,
            Ok(line) => seen.push(line),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(_) => break,
        }
    }
    panic!("no line with {needle:?}; the planner said:\n{}", seen.join("\n"))
}

/// The planner's `GoalSet` events on `plan/events` within `within`.
fn goals_set(events: &TopicSubscriber<PlannerEvent>, within: Duration) -> usize {
    let deadline = Instant::now() + within;
    let mut set = 0;
    while Instant::now() < deadline {
        while let Ok(Some(event)) = events.receive() {
            set += usize::from(event.kind == PlannerEventKind::GoalSet);
        }
        if set > 0 {
            return set;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    set
}

#[test]
fn a_planner_on_a_replica_waits_for_the_robots_library_and_refuses_another() {
    let group = unique_group("replica-planner");
    let (_replica, _) = LtmProcess::serving_with(&group, &["--replica"]);
    let LtmResponse::Digest(served) = Client::open(&group).ask(&LtmRequest::GetDigest) else { panic!() };
    // This test process stands in for the robot's LTM, whose ltm/about a link
    // would mirror onto the planner's host, and for the robot's `spoac goal`.
    let robot = Transport::open(&group, Role::Bench).unwrap();
    let goals: TopicPublisher<PlanCommand> = robot.publisher(&PLAN_COMMANDS).unwrap();
    let events: TopicSubscriber<PlannerEvent> = robot.subscriber(&PLAN_EVENTS).unwrap();

    // No robot LTM yet (its group is not up): the planner starts and waits.
    // A goal sent meanwhile waits with it, and is taken once the robot's LTM
    // says it serves the same library.
    let (mut child, lines) = replica_planner(&group);
    line_with(&lines, "no robot LTM has said yet what library it serves", None);
    line_with(&lines, "planner ready: group", None);
    let goal = PlanCommand::with_text(1, PlanCommandKind::SetGoal, "K(objLocation(cup1, Sideboard))").unwrap();
    goals.publish(goal).unwrap();
    assert_eq!(goals_set(&events, Duration::from_secs(1)), 0, "no goal taken before the library is confirmed");
    let about: TopicPublisher<LtmAbout> = robot.publisher(&LTM_ABOUT).unwrap();
    about.publish(served).unwrap();
    line_with(&lines, "serves the same library", Some(&about));
    assert_eq!(goals_set(&events, HANG_GUARD), 1, "the goal sent while it waited is taken");
    let _ = child.kill();
    let _ = child.wait();
    drop(about);

    // It waits, and the robot's LTM then names another library: it stops.
    let (mut child, lines) = replica_planner(&group);
    line_with(&lines, "planner ready: group", None);
    let about: TopicPublisher<LtmAbout> = robot.publisher(&LTM_ABOUT).unwrap();
    about.publish(LtmAbout { digest: served.digest ^ 1, ..served }).unwrap();
    let line = line_with(&lines, "the robot's LTM", Some(&about));
    assert!(line.contains(&format!("serves library {:016x}", served.digest)), "{line}");
    assert!(!child.wait().unwrap().success());

    // Another library already there: it refuses to start.
    let (mut child, lines) = replica_planner(&group);
    let line = line_with(&lines, "the robot's LTM", Some(&about));
    assert!(line.contains(&format!("serves library {:016x}", served.digest)), "{line}");
    assert!(!child.wait().unwrap().success());

    // The same library already there: it starts without waiting.
    about.publish(served).unwrap();
    let (mut child, lines) = replica_planner(&group);
    let ready = line_with(&lines, "planner", Some(&about));
    assert!(ready.contains("planner ready: group"), "no wait: {ready}");
    let _ = child.kill();
    let _ = child.wait();
}
