//! `spoac view` on a group with a simulator: a plain WebSocket client (no SDK
//! code) speaking the Foxglove protocol finds `/scene` among the server's
//! channels, subscribes, and gets a scene of the simulated kitchen that decodes.

use std::time::{Duration, Instant};

use prost::Message as _;
use spoac_group::{Launch, ReadyWhen};
use spoac_view::foxglove::messages::SceneUpdate;
use tungstenite::client::IntoClientRequest as _;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// A test that has not seen its scene by then has failed (never a timing claim).
const DEADLINE: Duration = Duration::from_secs(60);
const SUBSCRIPTION: u32 = 3;

fn poll(socket: &mut WebSocket<std::net::TcpStream>) -> Option<Message> {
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

#[test]
fn a_foxglove_client_of_spoac_view_receives_the_kitchen_scene() {
    let group = format!("t-view-{}", std::process::id());
    let exe = env!("CARGO_BIN_EXE_spoac");
    let mut sim = Launch::role_of(exe, "sim").args(["--group", &group]).spawn().unwrap();
    sim.wait_ready(&ReadyWhen::role("sim"), DEADLINE).unwrap();
    let mut view = Launch::role_of(exe, "view").args(["--group", &group, "--addr", "127.0.0.1:0"]).spawn().unwrap();
    let ready = view.wait_ready(&ReadyWhen::role("view"), DEADLINE).unwrap();
    let url =
        ready.split_whitespace().find(|w| w.starts_with("ws://")).unwrap_or_else(|| panic!("no URL in {ready:?}"));
    let stream = std::net::TcpStream::connect(url.trim_start_matches("ws://")).unwrap();
    let mut request = url.into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", HeaderValue::from_static("foxglove.sdk.v1"));
    let (mut socket, _) = tungstenite::client(request, stream).unwrap();
    socket.get_ref().set_read_timeout(Some(Duration::from_millis(100))).unwrap();

    let start = Instant::now();
    let mut subscribed = false;
    let frame = loop {
        assert!(start.elapsed() < DEADLINE, "no scene from spoac view within {DEADLINE:?}");
        match poll(&mut socket) {
            Some(Message::Text(text)) if !subscribed => {
                let json: serde_json::Value = serde_json::from_str(text.as_str()).unwrap();
                let scene = json["channels"].as_array().and_then(|c| c.iter().find(|c| c["topic"] == "/scene"));
                if let Some(channel) = scene {
                    let subscribe = serde_json::json!({
                        "op": "subscribe",
                        "subscriptions": [{ "id": SUBSCRIPTION, "channelId": channel["id"] }],
                    });
                    socket.send(Message::text(subscribe.to_string())).unwrap();
                    subscribed = true;
                }
            }
            Some(Message::Binary(frame)) if frame.first() == Some(&1) => break frame,
            _ => {}
        }
    };
    assert_eq!(u32::from_le_bytes(frame[1..5].try_into().unwrap()), SUBSCRIPTION);
    let scene = SceneUpdate::decode(&frame[13..]).expect("a SceneUpdate");
    let ids: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
    assert!(ids.contains(&"truth/cup1") && ids.contains(&"kitchen/Fridge/door"), "{ids:?}");
    view.stop(Duration::from_secs(5));
    sim.stop(Duration::from_secs(5));
}
