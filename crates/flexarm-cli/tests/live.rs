//! `flexarm run --live`: the running simulation served over the Foxglove WebSocket
//! protocol by the Foxglove SDK's server, whose subprotocol is `foxglove.sdk.v1`
//! (the SDK 0.30 name of the protocol once called `foxglove.websocket.v1`, which the
//! server refuses with a 400). A client on 127.0.0.1 reads the server's
//! `serverInfo` and `advertise` messages, subscribes to `/arm/state` and
//! `/arm/scene`, and receives binary message frames of both (opcode 1, the
//! subscription id, the log time, the message). The channels are the log's, in its
//! encoding: JSON with JSON Schemas under `--encoding json`, protobuf with the
//! log's FileDescriptorSets (base64 in the advertisement) by default; the frames
//! decode as such. Bad `--speed` and `--bind` values exit with status 2.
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

/// What a client of a live run received: the server's `serverInfo`, the
/// advertised channels by topic, and per subscribed topic the message frames'
/// (log time, payload).
struct Served {
    server_info: Option<Value>,
    channels: HashMap<String, Value>,
    received: HashMap<&'static str, Vec<(u64, Vec<u8>)>>,
}

/// Runs free vibration live (with `extra` arguments to `flexarm run`), subscribes
/// to `/arm/state` and `/arm/scene` on their advertised channel ids, and gathers
/// frames until it has 5 state and 3 scene messages.
fn serve(name: &str, extra: &[&str]) -> Served {
    let dir = TempDir::new(name);
    // Free vibration at 50 x real time for TIMEOUT of wall time at least: the run
    // outlasts the client's whole bounded wait however loaded the machine (a
    // shorter run could end before a slow client has its messages); it is killed
    // when the client is done.
    let duration = 50.0 * TIMEOUT.as_secs_f64();
    std::fs::write(dir.join("long.toml"), with_duration(&example_with("free-vibration.toml", &[]), duration)).unwrap();
    let mut args = vec!["run", "long.toml", "-o", "long.mcap", "--live", "--port", "0", "--speed", "50"];
    args.extend(extra);
    let child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(&args)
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
    let mut subscribed: HashMap<u32, &'static str> = HashMap::new();
    let mut received: HashMap<&'static str, Vec<(u64, Vec<u8>)>> = HashMap::new();
    let enough = |r: &HashMap<&str, Vec<(u64, Vec<u8>)>>| {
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
                    received.entry(topic).or_default().push((time, data[13..].to_vec()));
                }
            }
            _ => {}
        }
    }

    drop(ws);
    drop(child);
    Served { server_info, channels, received }
}

/// The server's name and the time capability; the channels' topics and schema
/// names (`encoding` their message encoding, `schema_encoding` their schemas');
/// no contact channel without a surface; the messages in time order.
fn check_server_and_channels(served: &Served, encoding: &str, schema_encoding: &str) {
    let info = served.server_info.as_ref().expect("serverInfo before the messages");
    assert!(info["name"].as_str().unwrap().contains("free-vibration"), "{info}");
    assert!(info["capabilities"].as_array().unwrap().iter().any(|c| c == "time"), "{info}");
    let channels = &served.channels;
    for (topic, schema) in [
        ("/arm/state", "flexarm.State"),
        ("/arm/control", "flexarm.Control"),
        ("/arm/scene", "foxglove.SceneUpdate"),
        ("/arm/energy", "flexarm.Energy"),
    ] {
        let c = channels.get(topic).unwrap_or_else(|| panic!("{topic} not advertised: {:?}", channels.keys()));
        assert_eq!((c["encoding"].as_str(), c["schemaName"].as_str()), (Some(encoding), Some(schema)), "{c}");
        assert_eq!(c["schemaEncoding"], schema_encoding, "{c}");
    }
    assert!(!channels.contains_key("/arm/contact"), "no surface, no contact channel");
    for (topic, messages) in &served.received {
        assert!(messages.windows(2).all(|w| w[0].0 < w[1].0), "{topic}: log times increase");
    }
}

#[test]
fn a_websocket_client_receives_state_and_scene_messages() {
    // The JSON log's channels: JSON messages with JSON Schemas.
    let served = serve("live", &["--encoding", "json"]);
    let (server_info, channels) = (served.server_info.clone(), served.channels.clone());
    let received: HashMap<&str, Vec<(u64, Value)>> = served
        .received
        .iter()
        .map(|(topic, messages)| {
            let decoded = messages.iter().map(|(time, data)| (*time, serde_json::from_slice(data).unwrap())).collect();
            (*topic, decoded)
        })
        .collect();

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
}

/// Decodes standard base64 (with padding), as the protocol sends binary schemas.
fn base64(text: &str) -> Vec<u8> {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes().filter(|&c| c != b'=') {
        let v = ALPHABET.iter().position(|&a| a == c).unwrap_or_else(|| panic!("{c:?} is not base64")) as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

#[test]
fn the_live_channels_are_the_logs_protobuf_ones_by_default() {
    use flexarm_log::proto;
    use foxglove::Encode as _;
    use prost::Message as _;

    // The default log: protobuf messages with protobuf schemas, on the live view too.
    let served = serve("live-protobuf", &[]);
    check_server_and_channels(&served, "protobuf", "protobuf");
    // Each schema is the log's FileDescriptorSet, base64-encoded.
    for (topic, c) in &served.channels {
        let name = c["schemaName"].as_str().unwrap();
        let want = match name {
            "foxglove.SceneUpdate" => foxglove::messages::SceneUpdate::get_schema().unwrap().data.into_owned(),
            _ => proto::file_descriptor_set(name).unwrap_or_else(|| panic!("{topic}: schema {name}")),
        };
        assert_eq!(base64(c["schema"].as_str().unwrap()), want, "{topic}: {name}");
    }
    // The frames are protobuf messages of those schemas.
    for (topic, messages) in &served.received {
        for (time, data) in messages {
            if *topic == "/arm/state" {
                let m = proto::State::decode(&data[..]).unwrap_or_else(|e| panic!("{topic} at {time}: {e}"));
                assert_eq!((m.theta.len(), m.q.len()), (2, m.q_dot.len()));
                assert!(m.energy > 0.0, "{m:?}");
                assert!((m.t * 1e9 - *time as f64).abs() <= 1.0, "{m:?} at {time}");
            } else {
                let m = foxglove::messages::SceneUpdate::decode(&data[..]).unwrap_or_else(|e| panic!("{topic} at {time}: {e}"));
                let entity = &m.entities[0];
                assert_eq!((entity.id.as_str(), entity.frame_id.as_str()), ("arm", "base"), "{m:?}");
                assert_eq!(entity.lines[0].points.len(), 21, "{m:?}");
                let stamp = entity.timestamp.as_ref().unwrap();
                assert_eq!(u64::from(stamp.sec()) * 1_000_000_000 + u64::from(stamp.nsec()), *time, "{m:?}");
            }
        }
    }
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

#[test]
fn the_pacing_wait_is_booked_as_pacing_not_as_the_log() {
    // 1 s of free vibration at 2 x real time: the run cannot end before 0.5 s of
    // wall time, and the loop waits most of that (the simulation takes a few ms).
    // The summary books the wait as `paced_time_s`, not as handing rows to the
    // log writer (issue 29: "5.89 s handing rows to the log writer").
    let dir = TempDir::new("live-paced");
    std::fs::write(dir.join("one.toml"), with_duration(&example_with("free-vibration.toml", &[]), 1.0)).unwrap();
    let out = flexarm_in(&dir.0, &["run", "one.toml", "-o", "one.mcap", "--live", "--port", "0", "--speed", "2", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let s: Value = serde_json::from_str(&common::stdout(&out)).unwrap();
    let f = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k} in {s}"));
    // The loop's parts cover the paced 0.5 s (whatever the machine's load: a slower
    // simulation waits less).
    assert!(f("wall_time_s") >= 0.5, "{s}");
    assert!(f("paced_time_s") + f("simulation_time_s") + f("logging_time_s") >= 0.48, "{s}");
    assert!(f("paced_time_s") > 0.0, "{s}");
    // Handing rows over is not waiting for the clock.
    assert!(f("logging_time_s") < 0.25, "{s}");
    // The text summary says so too.
    let out = flexarm_in(&dir.0, &["run", "one.toml", "-o", "one.mcap", "--force", "--live", "--port", "0", "--speed", "2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = common::stdout(&out);
    assert!(text.contains("waiting to hold the live view's pace"), "{text}");
}
