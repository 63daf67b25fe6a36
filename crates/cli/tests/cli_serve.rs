//! `sensor-models serve`: it says where it listens, answers, and Ctrl-C (SIGINT) stops it with
//! status 0; a bad map exits 2 with one line.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::Duration;

mod common;
use common::{assert_bad_input, run, tmp};

#[test]
fn serve_answers_and_stops_on_ctrl_c() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sensor-models"))
        .args(["serve", "--port", "0"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"));
    let addr = url.trim_start_matches("http://").trim_end_matches('/');
    assert!(
        addr.starts_with("127.0.0.1:"),
        "loopback by default: {addr}"
    );
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    s.write_all(
        format!("GET /api/info HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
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
