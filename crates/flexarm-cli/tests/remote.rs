//! `flexarm serve-controller` and `flexarm run --remote-controller` (docs/network.md):
//! the paper case with its law served over loopback equals the in-process run to
//! the bit; a run without answers holds zero torque and says so; both ends stop on
//! the other's end and on Ctrl-C; bad input exits 2. Every server binds an
//! ephemeral port on 127.0.0.1 and has a `--max-idle`, every wait is bounded.

mod common;

use common::{example, flexarm_in, stderr, stdout, TempDir};
use flexarm_net::packet::{decode_into, encode_into, Kind, MAX_PACKET, MAX_VALUES};
use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `flexarm serve-controller SCENARIO --json ARGS` in `dir` (with `--max-idle 60`
/// unless ARGS give one), and the address it announces on stderr.
fn serve(dir: &TempDir, scenario: &std::path::Path, args: &[&str]) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .arg("serve-controller")
        .arg(scenario)
        .arg("--json")
        .args(if args.contains(&"--max-idle") { &[][..] } else { &["--max-idle", "60"][..] })
        .args(args)
        .current_dir(&dir.0)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stderr.as_mut().unwrap()).read_line(&mut line).unwrap();
    let addr = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix("udp://"))
        .unwrap_or_else(|| panic!("no address announced: {line}"))
        .trim_end_matches(';')
        .to_string();
    assert!(addr.starts_with("127.0.0.1:") && !addr.ends_with(":0"), "{addr}");
    (child, addr)
}

/// Waits for `child` at most `limit` (killed and failed past it); its status and
/// stdout.
fn wait(mut child: Child, limit: Duration) -> (std::process::ExitStatus, String) {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut out = String::new();
            std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).unwrap();
            return (status, out);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn the_paper_case_served_over_loopback_equals_the_in_process_run_to_the_bit() {
    let dir = TempDir::new("remote-paper");
    let scenario = example("choi1998.toml");
    let (server, addr) = serve(&dir, &scenario, &[]);
    let remote = flexarm_in(&dir.0, &["run".as_ref(), scenario.as_os_str(), "-o".as_ref(), "remote.mcap".as_ref(), "--json".as_ref(), "--remote-controller".as_ref(), addr.as_ref()]);
    assert!(remote.status.success(), "{}", stderr(&remote));
    let summary = json(&stdout(&remote));
    let r = &summary["remote_controller"];
    assert_eq!(r["address"], addr.as_str());
    // 15 s at 1 kHz; the log's 500 Hz rows each ask their report.
    assert_eq!((r["samples"].as_u64(), r["timeouts"].as_u64()), (Some(15_000), Some(0)), "{r}");
    assert_eq!((r["reports"].as_u64(), r["report_timeouts"].as_u64()), (summary["samples"].as_u64(), Some(0)), "{r}");
    assert_eq!((r["bad"].as_u64(), r["stale"].as_u64()), (Some(0), Some(0)), "{r}");
    let (status, out) = wait(server, Duration::from_secs(30));
    assert!(status.success());
    let served = json(&out);
    assert_eq!((served["status"].as_str(), served["samples"].as_u64()), (Some("peer_ended"), Some(15_000)), "{served}");

    let local = flexarm_in(&dir.0, &["run".as_ref(), scenario.as_os_str(), "-o".as_ref(), "local.mcap".as_ref()]);
    assert!(local.status.success(), "{}", stderr(&local));
    for name in ["local", "remote"] {
        let o = flexarm_in(&dir.0, &["export", &format!("{name}.mcap"), "--csv", &format!("{name}.csv")]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (a, b) = (std::fs::read(dir.join("local.csv")).unwrap(), std::fs::read(dir.join("remote.csv")).unwrap());
    assert!(a.len() > 1_000_000 && a == b, "the exported logs differ");
    // The counts close the log, in its remote_controller metadata record.
    let bytes = std::fs::read(dir.join("remote.mcap")).unwrap();
    let mcap_summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let names: Vec<&str> = mcap_summary.metadata_indexes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["scenario", "remote_controller"]);
    let meta = mcap::read::metadata(&bytes, &mcap_summary.metadata_indexes[1]).unwrap();
    assert_eq!((meta.metadata["samples"].as_str(), meta.metadata["timeouts"].as_str()), ("15000", "0"));
}

/// A controller (this test) that welcomes the run and answers nothing: every
/// period holds zero torque, the summary says so, the log's torques are zero.
#[test]
fn a_run_without_answers_holds_zero_torque_and_says_so() {
    let dir = TempDir::new("remote-timeout");
    let text = common::with_duration(&std::fs::read_to_string(example("choi1998.toml")).unwrap(), 0.05);
    std::fs::write(dir.join("short.toml"), text).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let addr = socket.local_addr().unwrap().to_string();
    let fake = std::thread::spawn(move || {
        let (mut buf, mut v) = ([0u8; MAX_PACKET], [0.0; MAX_VALUES]);
        let mut samples = 0;
        loop {
            let (n, from) = socket.recv_from(&mut buf).expect("the run's packets within 10 s");
            let h = decode_into(&buf[..n], &mut v).unwrap();
            match h.kind {
                Kind::Hello => {
                    let len = encode_into(&mut buf, Kind::Welcome, h.seq, 0.0, &[v[0], v[1]]);
                    socket.send_to(&buf[..len], from).unwrap();
                }
                Kind::Sensors => samples += 1,
                Kind::ReportRequest => {}
                Kind::End => return samples,
                k => panic!("{k:?}"),
            }
        }
    });
    let o = flexarm_in(&dir.0, &["run", "short.toml", "-o", "short.mcap", "--remote-controller", &addr, "--timeout-ms", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("50 SAMPLES UNANSWERED within 2 ms: zero torque held over them"), "{text}");
    assert_eq!(fake.join().unwrap(), 50);
    let e = flexarm_in(&dir.0, &["export", "short.mcap", "--csv", "short.csv"]);
    assert!(e.status.success());
    let (header, rows) = common::parse_csv(&std::fs::read_to_string(dir.join("short.csv")).unwrap());
    let (t1, t2) = (common::column(&header, "tau_1"), common::column(&header, "tau_2"));
    assert!(rows.len() > 20 && rows.iter().all(|r| common::number(&r[t1]) == 0.0 && common::number(&r[t2]) == 0.0));
}

/// The run stops (status 1, its log closed) when the controller stops: Ctrl-C at
/// the controller sends its end packet. The controller exits 130.
#[test]
fn the_run_stops_on_the_controllers_end_and_the_controller_on_sigint() {
    let dir = TempDir::new("remote-sigint");
    let text = common::with_duration(&std::fs::read_to_string(example("choi1998.toml")).unwrap(), 600.0);
    std::fs::write(dir.join("long.toml"), text).unwrap();
    let (server, addr) = serve(&dir, &dir.join("long.toml"), &[]);
    let run = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(["run", "long.toml", "-o", "long.mcap", "--json", "--remote-controller", &addr])
        .current_dir(&dir.0)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Until the run is under way: its log exists once the session is open.
    let t0 = Instant::now();
    while !dir.join("long.mcap.partial").exists() {
        assert!(t0.elapsed() < Duration::from_secs(20), "the run did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: kill(2) on the pid of a child this test spawned and has not waited for.
    assert_eq!(unsafe { libc::kill(server.id() as i32, libc::SIGINT) }, 0);
    let (status, out) = wait(server, Duration::from_secs(20));
    assert_eq!(status.code(), Some(130));
    assert_eq!(json(&out)["status"], "interrupted");
    let output = run.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(1), "{}", String::from_utf8_lossy(&output.stderr));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(err.contains(&format!("the remote controller at {addr} ended the session")), "{err}");
    assert!(dir.join("long.mcap").exists());
    let summary = json(&String::from_utf8_lossy(&output.stdout));
    assert_eq!(summary["status"], "failed");
    assert!(summary["t_end_s"].as_f64().unwrap() < 600.0);
}

/// A controller nobody talks to stops after --max-idle, status 0.
#[test]
fn the_controller_stops_when_idle() {
    let dir = TempDir::new("remote-idle");
    let scenario = example("choi1998.toml");
    let (server, _) = serve(&dir, &scenario, &["--max-idle", "0.3"]);
    let (status, out) = wait(server, Duration::from_secs(20));
    assert!(status.success());
    let s = json(&out);
    assert_eq!((s["status"].as_str(), s["samples"].as_u64()), (Some("idle"), Some(0)), "{s}");
}

#[test]
fn bad_input_to_either_end_exits_2_with_a_clear_message() {
    let dir = TempDir::new("remote-bad");
    let o = flexarm_in(&dir.0, &["serve-controller", example("choi1998.toml").to_str().unwrap(), "--bind", "localhost:x"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("must be IP:PORT or IP"));
    let external = common::example_with("choi1998.toml", &[("kind =", "kind = \"external\"")]);
    std::fs::write(dir.join("external.toml"), external).unwrap();
    let o = flexarm_in(&dir.0, &["serve-controller", "external.toml", "--max-idle", "1"]);
    common::assert_input_error(&o, &["controller.kind", "takes its torques from the caller"]);
    // Nobody at the address: refused at once, nothing written.
    let closed = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().to_string();
    let o = flexarm_in(&dir.0, &["run", example("choi1998.toml").to_str().unwrap(), "-o", "x.mcap", "--remote-controller", &closed]);
    common::assert_input_error(&o, &["--remote-controller", &closed, "no controller answered"]);
    assert!(!dir.join("x.mcap").exists());
    let o = flexarm_in(&dir.0, &["run", example("choi1998.toml").to_str().unwrap(), "--timeout-ms", "5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--remote-controller"), "{}", stderr(&o));
}
