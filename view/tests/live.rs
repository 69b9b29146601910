//! The live view speaks the Foxglove WebSocket protocol: a plain WebSocket client
//! (no SDK code) connects with the `foxglove.sdk.v1` subprotocol, finds `/scene`
//! in the server's `advertise`, subscribes, and decodes a published SceneUpdate
//! from the binary message-data frame (opcode 1, subscription id u32 LE, log time
//! u64 LE, payload).

use std::collections::HashMap;
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

use foxglove::messages::SceneUpdate;
use prost::Message as _;
use spoac_sim::{Layout, World, WorldConfig};
use spoac_view::{LiveView, ViewError, scene, topics};
use tungstenite::client::IntoClientRequest as _;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// A test that has not seen its message by then has failed (never a timing claim).
const DEADLINE: Duration = Duration::from_secs(20);
const READ_POLL: Duration = Duration::from_millis(50);
const SUBSCRIPTION_ID: u32 = 7;
const LOG_TIME_NS: u64 = 42_000_000_000;

fn localhost(port: u16) -> SocketAddr {
    SocketAddr::new(Ipv4Addr::LOCALHOST.into(), port)
}

fn connect(view: &LiveView) -> WebSocket<TcpStream> {
    let stream = TcpStream::connect(view.local_addr()).unwrap();
    let mut request = view.url().into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", HeaderValue::from_static("foxglove.sdk.v1"));
    let (socket, response) = tungstenite::client(request, stream).unwrap();
    assert_eq!(response.headers()["sec-websocket-protocol"], "foxglove.sdk.v1");
    socket.get_ref().set_read_timeout(Some(READ_POLL)).unwrap();
    socket
}

/// The next message, or `None` when nothing came within one poll.
fn poll(socket: &mut WebSocket<TcpStream>) -> Option<Message> {
    match socket.read() {
        Ok(message) => Some(message),
        Err(tungstenite::Error::Io(e))
            if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) =>
        {
            None
        }
        Err(e) => panic!("websocket read failed: {e}"),
    }
}

/// Reads the server's `advertise` messages until every topic of `topics` is in
/// them; returns each topic's channel id and schema name, in that order.
fn advertised(socket: &mut WebSocket<TcpStream>, topics: &[&str]) -> Vec<(u64, String)> {
    let mut seen: HashMap<String, (u64, String)> = HashMap::new();
    let start = Instant::now();
    while !topics.iter().all(|t| seen.contains_key(*t)) {
        assert!(start.elapsed() < DEADLINE, "{topics:?} not all advertised within {DEADLINE:?}: {seen:?}");
        let Some(Message::Text(text)) = poll(socket) else { continue };
        let json: serde_json::Value = serde_json::from_str(text.as_str()).unwrap();
        if json["op"] != "advertise" {
            continue;
        }
        for channel in json["channels"].as_array().unwrap() {
            let entry = (channel["id"].as_u64().unwrap(), channel["schemaName"].as_str().unwrap().to_owned());
            seen.insert(channel["topic"].as_str().unwrap().to_owned(), entry);
        }
    }
    topics.iter().map(|t| seen[*t].clone()).collect()
}

#[test]
fn a_websocket_client_subscribed_to_the_scene_receives_a_scene_that_decodes() {
    let view = LiveView::start(localhost(0), "spoac-view-test").unwrap();
    assert_ne!(view.local_addr().port(), 0, "the bound port is reported");
    let mut socket = connect(&view);
    let (channel_id, schema_name) = advertised(&mut socket, &[topics::SCENE]).remove(0);
    assert_eq!(schema_name, "foxglove.SceneUpdate");
    let subscribe = serde_json::json!({
        "op": "subscribe",
        "subscriptions": [{ "id": SUBSCRIPTION_ID, "channelId": channel_id }],
    });
    socket.send(Message::text(subscribe.to_string())).unwrap();

    let truth = World::new(WorldConfig::with_layout(Layout::make_drink())).unwrap().truth();
    let update = scene(&truth, None, LOG_TIME_NS);
    // The subscription reaches the server asynchronously and a scene published
    // before it is dropped, so publish on every empty poll until one arrives.
    let start = Instant::now();
    let received = loop {
        assert!(start.elapsed() < DEADLINE, "no scene within {DEADLINE:?}");
        view.publish_scene(&update, LOG_TIME_NS);
        match poll(&mut socket) {
            Some(Message::Binary(frame)) if frame.first() == Some(&1) => break frame,
            _ => continue,
        }
    };
    assert!(received.len() > 13, "a message-data frame has a 13-byte header");
    assert_eq!(u32::from_le_bytes(received[1..5].try_into().unwrap()), SUBSCRIPTION_ID);
    assert_eq!(u64::from_le_bytes(received[5..13].try_into().unwrap()), LOG_TIME_NS);
    let decoded = SceneUpdate::decode(&received[13..]).unwrap();
    assert_eq!(decoded, update);
    assert!(decoded.entities.iter().any(|e| e.id == "truth/cup1"));
    assert!(view.scene_has_subscribers());
    view.stop();
}

#[test]
fn all_four_topics_are_advertised_with_their_schemas() {
    let view = LiveView::start(localhost(0), "spoac-view-test").unwrap();
    let mut socket = connect(&view);
    let expected = [
        (topics::SCENE, "foxglove.SceneUpdate"),
        (topics::FRAMES, "foxglove.FrameTransforms"),
        (topics::LOG, "foxglove.Log"),
        (topics::PLAN, "spoac.v1.PlanText"),
    ];
    let channels = advertised(&mut socket, &topics::ALL);
    for ((topic, schema), (_, advertised_schema)) in expected.iter().zip(&channels) {
        assert_eq!(advertised_schema, schema, "{topic}");
    }
    assert_eq!(expected.map(|(t, _)| t), topics::ALL);
}

#[test]
fn a_taken_port_is_a_start_error_naming_the_address() {
    let taken = TcpListener::bind(localhost(0)).unwrap();
    let addr = taken.local_addr().unwrap();
    let err = LiveView::start(addr, "spoac-view-test").unwrap_err();
    assert!(matches!(err, ViewError::Start { addr: a, .. } if a == addr), "{err:?}");
    assert!(err.to_string().contains(&addr.to_string()), "{err}");
}

#[test]
fn a_client_without_the_foxglove_subprotocol_is_refused() {
    let view = LiveView::start(localhost(0), "spoac-view-test").unwrap();
    let stream = TcpStream::connect(view.local_addr()).unwrap();
    stream.set_read_timeout(Some(DEADLINE)).unwrap();
    let err = tungstenite::client(view.url(), stream).unwrap_err();
    assert!(matches!(err, tungstenite::HandshakeError::Failure(tungstenite::Error::Http(ref r)) if r.status() == 400));
}
