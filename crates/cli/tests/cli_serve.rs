//! `sensor-models serve`: it says where it listens, answers, and Ctrl-C (SIGINT) stops it with
//! status 0; a bad map exits 2 with one line.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::Duration;

mod common;
use common::{assert_bad_input, run, tmp};

/// The `host:port` of the first stderr line (of the first five) that names an http URL.
fn listening_at(stderr: &mut impl BufRead) -> String {
    for _ in 0..5 {
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        if let Some(u) = line.split_whitespace().find(|w| w.starts_with("http://")) {
            return u
                .trim_start_matches("http://")
                .trim_end_matches('/')
                .to_string();
        }
    }
    panic!("the server did not say where it listens");
}

/// `GET /api/info`'s whole reply, head and body.
fn get_info(addr: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    s.write_all(
        format!("GET /api/info HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    reply
}

#[test]
fn serve_answers_and_stops_on_ctrl_c() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sensor-models"))
        .args(["serve", "--port", "0"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let addr = listening_at(&mut stderr);
    assert!(
        addr.starts_with("127.0.0.1:"),
        "loopback by default: {addr}"
    );
    let reply = get_info(&addr);
    assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
    assert!(reply.contains("\"landmarks\""));
    if Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .is_ok_and(|s| s.success())
    {
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(0));
        let mut rest = String::new();
        stderr.read_to_string(&mut rest).unwrap();
        assert!(rest.contains("stopped"), "{rest}");
    } else {
        child.kill().unwrap();
        child.wait().unwrap();
    }
}

#[test]
fn serve_refuses_a_bad_map_in_one_line() {
    let dir = tmp("serve-bad");
    let map = dir.join("broken.yaml");
    std::fs::write(&map, "image: nothing.pgm\nresolution: -1\n").unwrap();
    assert_bad_input(
        &run(&["serve", "--map", map.to_str().unwrap(), "--port", "0"]),
        "broken.yaml",
    );
}

#[test]
fn serve_plays_a_log_on_its_map_and_refuses_one_it_cannot_read() {
    let dir = tmp("serve-carmen");
    let map = dir.join("office.json");
    sensor_models::maps::save_map(&sensor_models::maps::office().grid, &map).unwrap();
    let log = dir.join("sim.log");
    std::fs::write(&log, common::simulated_log()).unwrap();
    let map = map.to_str().unwrap();
    // A log needs the map it was recorded on.
    let out = run(&["serve", "--carmen", log.to_str().unwrap(), "--port", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--map"));
    let missing = dir.join("missing.log");
    let args = ["serve", "--map", map, "--carmen", missing.to_str().unwrap()];
    assert_bad_input(&run(&[&args[..], &["--port", "0"]].concat()), "missing.log");
    let one = dir.join("one.log");
    let first_line = common::simulated_log().lines().next().unwrap().to_string();
    std::fs::write(&one, first_line + "\n").unwrap();
    let args = ["serve", "--map", map, "--carmen", one.to_str().unwrap()];
    assert_bad_input(
        &run(&[&args[..], &["--port", "0"]].concat()),
        "at least two",
    );
    // A log it can read: the page's info names it.
    let mut child = Command::new(env!("CARGO_BIN_EXE_sensor-models"))
        .args(["serve", "--port", "0", "--map", map, "--carmen"])
        .arg(&log)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let reply = get_info(&listening_at(&mut stderr));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(reply.contains("\"log\":\"sim.log\""), "{reply}");
    assert!(reply.contains("\"scans\":80"), "{reply}");
    // The same log as a bag, with its ground truth; a bag flag without a bag is refused.
    let bag = dir.join("sim_bag");
    let out = run(&[
        "log",
        "to-bag",
        "--carmen",
        log.to_str().unwrap(),
        "--out",
        bag.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let args = [
        "serve",
        "--map",
        map,
        "--carmen",
        log.to_str().unwrap(),
        "--truth-topic",
        "/t",
    ];
    assert_bad_input(
        &run(&[&args[..], &["--port", "0"]].concat()),
        "--truth-topic",
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_sensor-models"))
        .args([
            "serve",
            "--port",
            "0",
            "--map",
            map,
            "--truth-topic",
            "/ground_truth",
            "--bag",
        ])
        .arg(&bag)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let reply = get_info(&listening_at(&mut stderr));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(reply.contains("\"log\":\"sim_bag\""), "{reply}");
    assert!(reply.contains("\"scans\":80"), "{reply}");
}
