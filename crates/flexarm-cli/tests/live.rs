//! `flexarm run --live`: the running simulation served over the Foxglove WebSocket
//! protocol by the Foxglove SDK's server, whose subprotocol is `foxglove.sdk.v1`
//! (the SDK 0.30 name of the protocol once called `foxglove.websocket.v1`, which the
//! server refuses with a 400). A client on 127.0.0.1 reads the server's
//! `serverInfo` and `advertise` messages, subscribes to `/arm/state` and
//! `/arm/scene`, and receives binary message frames of both (opcode 1, the
//! subscription id, the log time, the JSON message). Bad `--speed` and `--bind`
//! values exit with status 2.
#![cfg(feature = "live")]

mod common;

use common::{example_with, flexarm_in, stderr, with_duration, TempDir};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, ErrorKind};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

/// Every wait of this test is bounded by this.
const TIMEOUT: Duration = Duration::from_secs(30);

/// The child process, killed on every path out of the test.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The address `host:port` in the `live:` line of the run's stderr.
fn address(line: &str) -> Option<String> {
    let rest = &line[line.find("ws://")? + 5..];
    Some(rest.split_whitespace().next()?.trim_end_matches([';', ',']).to_string())
}

#[test]
fn a_websocket_client_receives_state_and_scene_messages() {
    let dir = TempDir::new("live");
    // Free vibration, 100 s simulated at 50 x real time (2 s of wall time at
    // least): the client is done long before the run, which is then killed.
    std::fs::write(dir.join("long.toml"), with_duration(&example_with("free-vibration.toml", &[]), 100.0)).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["run", "long.toml", "-o", "long.mcap", "--live", "--port", "0", "--speed", "50"])
        .current_dir(&dir.0)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = Running(child);

    // The address the server listens on, from stderr (read by a thread, so that the
    // wait is bounded).
    let err = child.0.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let started = Instant::now();
    let addr = loop {
        let left = TIMEOUT.saturating_sub(started.elapsed());
        let line = rx.recv_timeout(left).unwrap_or_else(|e| panic!("no live: line on stderr within {TIMEOUT:?}: {e}"));
        if line.starts_with("live:") {
            break address(&line).unwrap_or_else(|| panic!("no ws:// address in {line:?}"));
        }
    };
    assert!(addr.starts_with("127.0.0.1:"), "default bind 127.0.0.1: {addr}");
    let port: u16 = addr.rsplit(':').next().unwrap().parse().unwrap();
    assert_ne!(port, 0, "the bound port is printed, not the 0 asked for");

    // Connect with the SDK's subprotocol.
    let stream = TcpStream::connect(&addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    let mut request = format!("ws://{addr}/").into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, response) = tungstenite::client(request, stream).expect("WebSocket handshake");
    assert_eq!(response.headers().get("Sec-WebSocket-Protocol").map(|v| v.to_str().unwrap()), Some("foxglove.sdk.v1"));

    let mut server_info: Option<Value> = None;
    let mut channels: HashMap<String, Value> = HashMap::new();
    let mut subscribed: HashMap<u32, &str> = HashMap::new();
    let mut received: HashMap<&str, Vec<(u64, Value)>> = HashMap::new();
    let enough = |r: &HashMap<&str, Vec<(u64, Value)>>| {
        r.get("/arm/state").is_some_and(|v| v.len() >= 5) && r.get("/arm/scene").is_some_and(|v| v.len() >= 3)
    };
    let mut frames = 0usize;
    while !enough(&received) {
        assert!(started.elapsed() < TIMEOUT, "timed out: server info {server_info:?}, channels {:?}, received {:?}", channels.keys(), received.keys());
        assert!(frames < 1_000_000, "too many frames without enough messages");
        let message = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e)) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => continue,
            Err(e) => panic!(
                "reading the WebSocket after {frames} frames: {e} (child: {:?}; received {:?})",
                child.0.try_wait(),
                received.iter().map(|(k, v)| (k, v.len())).collect::<Vec<_>>()
            ),
        };
        frames += 1;
        match message {
            Message::Text(text) => {
                let v: Value = serde_json::from_str(text.as_str()).unwrap();
                match v["op"].as_str() {
                    Some("serverInfo") => server_info = Some(v),
                    Some("advertise") => {
                        for c in v["channels"].as_array().unwrap() {
                            channels.insert(c["topic"].as_str().unwrap().to_string(), c.clone());
                        }
                        // Subscribe once both channels are known.
                        if subscribed.is_empty() && channels.contains_key("/arm/state") && channels.contains_key("/arm/scene") {
                            let subs: Vec<Value> = [(1, "/arm/state"), (2, "/arm/scene")]
                                .iter()
                                .map(|(id, topic)| {
                                    subscribed.insert(*id, topic);
                                    json!({"id": id, "channelId": channels[*topic]["id"]})
                                })
                                .collect();
                            let msg = json!({"op": "subscribe", "subscriptions": subs}).to_string();
                            ws.send(Message::text(msg)).unwrap();
                        }
                    }
                    _ => {}
                }
            }
            Message::Binary(data) => {
                // Opcode 1: message data, [u8 op][u32 subscription][u64 log time][payload].
                if data.first() == Some(&1) {
                    assert!(data.len() > 13, "message frame of {} bytes", data.len());
                    let sub = u32::from_le_bytes(data[1..5].try_into().unwrap());
                    let time = u64::from_le_bytes(data[5..13].try_into().unwrap());
                    let topic = subscribed.get(&sub).unwrap_or_else(|| panic!("a frame for subscription {sub}, not ours"));
                    let payload: Value = serde_json::from_slice(&data[13..]).unwrap();
                    received.entry(topic).or_default().push((time, payload));
                }
            }
            _ => {}
        }
    }

    // The server: its name and the time capability.
    let info = server_info.expect("serverInfo before the messages");
    assert!(info["name"].as_str().unwrap().contains("free-vibration"), "{info}");
    assert!(info["capabilities"].as_array().unwrap().iter().any(|c| c == "time"), "{info}");
    // The channels: the log's topics and schemas, JSON-encoded.
    for (topic, schema) in [
        ("/arm/state", "flexarm.State"),
        ("/arm/control", "flexarm.Control"),
        ("/arm/scene", "foxglove.SceneUpdate"),
        ("/arm/energy", "flexarm.Energy"),
    ] {
        let c = channels.get(topic).unwrap_or_else(|| panic!("{topic} not advertised: {:?}", channels.keys()));
        assert_eq!((c["encoding"].as_str(), c["schemaName"].as_str()), (Some("json"), Some(schema)), "{c}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{c}");
    }
    assert!(!channels.contains_key("/arm/contact"), "no surface, no contact channel");
    // The messages: the log's, in time order, log time = simulation time.
    for (topic, messages) in &received {
        assert!(messages.windows(2).all(|w| w[0].0 < w[1].0), "{topic}: log times increase");
        for (time, m) in messages {
            if *topic == "/arm/state" {
                assert_eq!(m["theta"].as_array().unwrap().len(), 2);
                assert!(m["energy"].as_f64().unwrap() > 0.0);
                assert!((m["t"].as_f64().unwrap() * 1e9 - *time as f64).abs() <= 1.0, "{m} at {time}");
            } else {
                let entity = &m["entities"][0];
                assert_eq!((entity["id"].as_str(), entity["frame_id"].as_str()), (Some("arm"), Some("base")), "{m}");
            }
        }
    }
    drop(ws);
    drop(child);
}

#[test]
fn bad_speed_port_and_bind_exit_with_status_2() {
    let dir = TempDir::new("live-bad");
    let scenario = common::example("free-vibration.toml");
    let s = scenario.to_str().unwrap();
    for (args, needles) in [
        (vec!["--live", "--speed", "0"], vec!["--speed", "> 0"]),
        (vec!["--live", "--speed=-2"], vec!["--speed", "> 0"]),
        (vec!["--live", "--speed", "inf"], vec!["--speed", "> 0"]),
        (vec!["--live", "--bind", "not-an-address"], vec!["--bind", "IP address"]),
        (vec!["--live", "--port", "70000"], vec!["--port", "70000"]),
        // Without --live the live options mean nothing.
        (vec!["--speed", "2"], vec!["--live"]),
    ] {
        let mut all = vec!["run", s, "-o", "x.mcap"];
        all.extend(&args);
        let out = flexarm_in(&dir.0, &all);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && !err.contains("panicked"), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
        }
    }
    // An address this host does not have (TEST-NET-1): the server cannot bind.
    let out = flexarm_in(&dir.0, &["run", s, "-o", "x.mcap", "--live", "--bind", "192.0.2.1", "--port", "0"]);
    common::assert_input_error(&out, &["--bind 192.0.2.1", "cannot start"]);
    assert!(dir.entries().is_empty(), "nothing left behind: {:?}", dir.entries());
}
