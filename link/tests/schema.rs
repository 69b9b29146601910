//! A link whose other host runs another schema version: a service that host
//! offers with another payload type is refused and named, and nothing of it
//! crosses, while a service both agree on goes on crossing.
//!
//! The robot's host runs the real `spoac-link`. The other host runs
//! [`foreign_peer`] (this test binary, re-run there): iceoryx2's tunnel over
//! Zenoh, as `spoac-link` runs it, exporting `cea/stats` with a payload type
//! of "schema version 99" and `ltm/about` with today's. Needs root (network
//! namespaces), like the two-host test; elsewhere it says it skipped.

mod common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use iceoryx2::node::NodeBuilder;
use iceoryx2::prelude::{NodeName, ServiceName, SignalHandlingMode, ZeroCopySend};
use iceoryx2::service::ipc;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;
use serde_json::Value as Json;
use spoac_ipc_schema::{LtmAbout, Role, Transport, services};
use spoac_link::netns::{self, Host};

/// Set on the other host's run of [`foreign_peer`]: the group.
const FOREIGN_PEER: &str = "SPOAC_LINK_TEST_FOREIGN_PEER";
/// How long anything here may take before the test fails.
const GUARD: Duration = Duration::from_secs(120);

/// `cea/stats` as a build of another schema version would carry it.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("spoac.v99.LoopStats")]
struct ForeignStats {
    ticks: u64,
}

/// The other host: exports a foreign `cea/stats` and a matching `ltm/about`
/// over the tunnel, publishing on both, until it is killed or [`GUARD`] ends.
#[test]
#[ignore = "the other host of another_schema_versions_services_are_refused_and_named, which runs it there"]
fn foreign_peer() {
    let Ok(group) = std::env::var(FOREIGN_PEER) else {
        eprintln!("not on the other host ({FOREIGN_PEER} unset): nothing to do");
        return;
    };
    let transport = Transport::open(&group, Role::Link).expect("the peer's transport");
    let _agreed = transport.hold(&services::LTM_ABOUT).expect("ltm/about with today's types");
    let about = transport.publisher(&services::LTM_ABOUT).expect("an ltm/about publisher");
    let node = NodeBuilder::new().create::<ipc::Service>().expect("a node");
    let name = ServiceName::new(&services::service_name(&group, services::CEA_STATS.path)).unwrap();
    let foreign = node.service_builder(&name).publish_subscribe::<ForeignStats>().open_or_create().unwrap();
    let stats = foreign.publisher_builder().create().expect("a foreign cea/stats publisher");

    let mut config = zenoh::Config::default();
    let connect = format!("[\"tcp/{}:{}\"]", netns::ROBOT_ADDRESS, 7447);
    for (key, value) in
        [("mode", "\"peer\""), ("scouting/multicast/enabled", "false"), ("connect/endpoints", connect.as_str())]
    {
        config.insert_json5(key, value).unwrap();
    }
    let session = zenoh::Wait::wait(zenoh::open(config)).expect("a Zenoh session");
    let carrier = ZenohCarrier::open(session).expect("the carrier");
    let tunnel_node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .name(&NodeName::new("foreign-tunnel").unwrap())
        .create::<ipc::Service>()
        .unwrap();
    let prefix = format!("spoac/{group}/");
    let mut link = Link::new(tunnel_node, Tunnel::new(carrier, iceoryx2::config::Config::global_config()))
        .with_filter(move |name| name.as_str().starts_with(&prefix));
    let started = Instant::now();
    let mut ticks = 0;
    while started.elapsed() < GUARD {
        ticks += 1;
        let _ = stats.send_copy(ForeignStats { ticks });
        let _ = about.publish(LtmAbout { digest: 1, oacs: 0, scenarios: 0 });
        let _ = link.discover();
        let _ = link.propagate();
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The robot's `spoac status` entry for `path` under `"link"`.
fn service<'a>(status: &'a Json, path: &str) -> Option<&'a Json> {
    status["link"]["services"].as_array()?.iter().find(|s| s["service"] == path)
}

#[test]
fn another_schema_versions_services_are_refused_and_named() {
    let (link, spoac) = common::binaries();
    let Some(hosts) = common::hosts(&format!("s{}", std::process::id() % 10_000), "the schema test") else {
        return;
    };
    let group = format!("sv{}", std::process::id());
    let mut robot = hosts
        .command(Host::Robot, &link)
        .args(["--group", &group, "--listen", "tcp/0.0.0.0:7447"])
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn spoac-link");
    let said = spoac_link::split::lines(&mut robot);
    let mut peer = hosts
        .command(Host::Offboard, std::env::current_exe().unwrap())
        .args(["--ignored", "--exact", "foreign_peer", "--nocapture"])
        .env(FOREIGN_PEER, &group)
        .stdout(Stdio::null())
        .spawn()
        .expect("spawn the foreign peer");

    let deadline = Instant::now() + GUARD;
    let status = loop {
        let args = ["status", "--group", &group, "--format", "json", "--timeout-s", "0.2"];
        let output = hosts.command(Host::Robot, &spoac).args(args).output().expect("spoac status");
        let status: Json = serde_json::from_slice(&output.stdout).unwrap_or(Json::Null);
        let refused = service(&status, "cea/stats").is_some_and(|s| s["disputed"] == true);
        let crossing = service(&status, "ltm/about").is_some_and(|s| s["remote_samples"].as_u64() > Some(0));
        if refused && crossing {
            break status;
        }
        assert!(Instant::now() < deadline, "no refusal of cea/stats, or nothing crossed on ltm/about:\n{status:#}");
        std::thread::sleep(Duration::from_millis(500));
    };
    let stats = service(&status, "cea/stats").unwrap();
    assert_eq!(stats["remote_samples"], 0, "nothing of a refused service crosses: {stats:#}");
    assert_eq!(service(&status, "ltm/about").unwrap()["disputed"], false, "{status:#}");
    for agreed in ["cea/snapshot", "cea/events", "plan/commands"] {
        assert_eq!(service(&status, agreed).unwrap()["disputed"], false, "not offered there: not disputed");
    }

    let mut lines = Vec::new();
    while let Ok(line) = said.recv_timeout(Duration::from_secs(5)) {
        let found = line.contains("cea/stats is refused");
        lines.push(line);
        if found {
            break;
        }
    }
    let refusal = lines.iter().find(|l| l.contains("cea/stats is refused")).unwrap_or_else(|| {
        panic!("the link's log does not name cea/stats:\n{}", lines.join("\n"));
    });
    assert!(
        refusal.contains("spoac.v99.LoopStats") && refusal.contains("spoac.v2.LoopStats"),
        "both types are named: {refusal}"
    );
    eprintln!("{}", refusal.find("link: ").map_or(refusal.as_str(), |at| &refusal[at..]));
    let _ = peer.kill();
    let _ = robot.kill();
    let _ = (peer.wait(), robot.wait());
}
