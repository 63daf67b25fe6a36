//! The page in a real browser: headless Chromium driven by ChromeDriver over WebDriver (plain
//! HTTP and JSON), against the server on loopback. Moves the z_hit slider with the keyboard and
//! checks that the drawn peak changes by the model's own ratio, clicks the map and checks that
//! a scan is drawn, switches the heat-map model, runs localization, plays the log player and
//! kidnaps its robot, and takes a screenshot of each panel (into `SENSOR_MODELS_SCREENSHOTS` when set, e.g. `docs/images`).
//!
//! Without Chromium and ChromeDriver (Debian's `chromium` and `chromium-driver`) the test says
//! it was skipped and why; with `SENSOR_MODELS_BROWSER_TESTS=required` (as `.ci/run` sets) a
//! missing browser fails it.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine;
use common::{Server, post_json};
use sensor_models::localization::FLAGGED_BELOW;
use sensor_models_serve::App;
use serde_json::{Value, json};

fn find(env: &str, names: &[&str]) -> Option<PathBuf> {
    if let Ok(p) = std::env::var(env) {
        return Some(PathBuf::from(p)).filter(|p| p.exists());
    }
    let path = std::env::var_os("PATH")?;
    names.iter().find_map(|n| {
        std::env::split_paths(&path)
            .map(|d| d.join(n))
            .find(|p| p.exists())
    })
}

/// A WebDriver session on a ChromeDriver child process.
struct Driver {
    addr: SocketAddr,
    child: Child,
    session: String,
}

fn webdriver(addr: SocketAddr, method: &str, path: &str, body: Option<&Value>) -> Value {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(120)))
        .unwrap();
    let body = body.map(Value::to_string).unwrap_or_default();
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    stream.write_all(request.as_bytes()).unwrap();
    // ChromeDriver keeps the connection open: read the head, then Content-Length bytes.
    let mut raw = Vec::new();
    let mut buf = [0u8; 65536];
    let (split, length) = loop {
        let n = stream.read(&mut buf).unwrap();
        assert!(n > 0, "WebDriver closed the connection mid-response");
        raw.extend_from_slice(&buf[..n]);
        if let Some(split) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&raw[..split]).to_ascii_lowercase();
            let length = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .and_then(|v| v.trim().parse::<usize>().ok())
                .unwrap_or(0);
            break (split, length);
        }
    };
    while raw.len() < split + 4 + length {
        let n = stream.read(&mut buf).unwrap();
        assert!(n > 0, "WebDriver closed the connection mid-body");
        raw.extend_from_slice(&buf[..n]);
    }
    let v: Value =
        serde_json::from_slice(&raw[split + 4..split + 4 + length]).unwrap_or(Value::Null);
    if let Some(e) = v["value"]["error"].as_str() {
        panic!("WebDriver {method} {path}: {e}: {}", v["value"]["message"]);
    }
    v["value"].clone()
}

impl Driver {
    fn start(chromium: &Path, chromedriver: &Path, profile: &Path) -> Self {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        while TcpStream::connect(addr).is_err() {
            assert!(Instant::now() < deadline, "chromedriver did not listen");
            std::thread::sleep(Duration::from_millis(100));
        }
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": chromium.to_str().unwrap(),
                "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                         "--disable-component-update", "--disable-sync", "--no-first-run",
                         "--window-size=1280,1400",
                         format!("--user-data-dir={}", profile.display())],
            }
        }}});
        let v = webdriver(addr, "POST", "/session", Some(&caps));
        let session = v["sessionId"].as_str().unwrap().to_string();
        Self {
            addr,
            child,
            session,
        }
    }

    fn call(&self, method: &str, path: &str, body: Option<&Value>) -> Value {
        webdriver(
            self.addr,
            method,
            &format!("/session/{}{path}", self.session),
            body,
        )
    }

    fn script(&self, script: &str) -> Value {
        self.call(
            "POST",
            "/execute/sync",
            Some(&json!({"script": script, "args": []})),
        )
    }

    fn wait_for(&self, what: &str, script: &str) -> Value {
        let deadline = Instant::now() + Duration::from_secs(90);
        loop {
            let v = self.script(script);
            if !(v.is_null() || v == json!(false)) {
                return v;
            }
            if Instant::now() >= deadline {
                // What the page said went wrong, if anything.
                let errors = self.script(
                    "return [...document.querySelectorAll('.error')].map((e) => e.textContent).filter((t) => t).join(' | ')",
                );
                panic!("timed out waiting for {what} (the page's errors: {errors})");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn element(&self, css: &str) -> String {
        let v = self.call(
            "POST",
            "/element",
            Some(&json!({"using": "css selector", "value": css})),
        );
        v.as_object()
            .and_then(|o| o.values().next())
            .and_then(Value::as_str)
            .unwrap()
            .to_string()
    }

    fn click(&self, css: &str) {
        let id = self.element(css);
        self.call("POST", &format!("/element/{id}/click"), Some(&json!({})));
    }

    fn keys(&self, css: &str, text: &str) {
        let id = self.element(css);
        self.call(
            "POST",
            &format!("/element/{id}/value"),
            Some(&json!({"text": text})),
        );
    }

    /// A mouse press at (x, y) from the element's centre, a drag to (x2, y2), a release (in
    /// the viewport's frame, after scrolling the element into view).
    fn drag(&self, css: &str, from: (i64, i64), to: (i64, i64)) {
        let rect = self.script(&format!(
            "const e = document.querySelector({css:?}); e.scrollIntoView({{block: 'center'}}); \
             const r = e.getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2];"
        ));
        let (cx, cy) = (
            rect[0].as_f64().unwrap().round() as i64,
            rect[1].as_f64().unwrap().round() as i64,
        );
        let actions = json!({"actions": [{"type": "pointer", "id": "mouse",
            "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "duration": 0, "origin": "viewport", "x": cx + from.0, "y": cy + from.1},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerMove", "duration": 100, "origin": "viewport", "x": cx + to.0, "y": cy + to.1},
                {"type": "pointerUp", "button": 0}]}]});
        self.call("POST", "/actions", Some(&actions));
        self.call("DELETE", "/actions", None);
    }

    fn screenshot(&self, css: &str, out: &Path) {
        let id = self.element(css);
        let v = self.call("GET", &format!("/element/{id}/screenshot"), None);
        let png = base64::engine::general_purpose::STANDARD
            .decode(v.as_str().unwrap())
            .unwrap();
        assert!(png.starts_with(b"\x89PNG"), "a PNG");
        std::fs::write(out, png).unwrap();
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = TcpStream::connect(self.addr).map(|mut s| {
            let _ = s.set_read_timeout(Some(Duration::from_secs(10)));
            let request = format!(
                "DELETE /session/{} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\r\n",
                self.session, self.addr
            );
            let _ = s.write_all(request.as_bytes());
            // The reply's head is enough: the browser is closed by then.
            let mut sink = [0u8; 4096];
            let _ = s.read(&mut sink);
        });
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn the_page_draws_what_the_models_say() {
    let required = std::env::var("SENSOR_MODELS_BROWSER_TESTS").is_ok_and(|v| v == "required");
    let (Some(chromium), Some(chromedriver)) = (
        find(
            "SENSOR_MODELS_CHROMIUM",
            &["chromium", "chromium-browser", "google-chrome"],
        ),
        find("SENSOR_MODELS_CHROMEDRIVER", &["chromedriver"]),
    ) else {
        assert!(
            !required,
            "SENSOR_MODELS_BROWSER_TESTS=required but chromium or chromedriver is not on PATH"
        );
        eprintln!(
            "skipped: the browser test needs chromium and chromedriver on PATH (Debian: apt-get install chromium chromium-driver); .ci/run installs them"
        );
        return;
    };
    let server = Server::start(App::office());
    let shots = std::env::var_os("SENSOR_MODELS_SCREENSHOTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("sensor-models-screenshots"));
    std::fs::create_dir_all(&shots).unwrap();
    let profile =
        std::env::temp_dir().join(format!("sensor-models-chromium-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    let d = Driver::start(&chromium, &chromedriver, &profile);
    d.call("POST", "/url", Some(&json!({"url": server.url("/")})));
    d.wait_for(
        "the page to be ready",
        "return document.body.dataset.ready === '1'",
    );

    // 1. The z_hit slider, moved by the keyboard: the drawn peak follows the model's peak.
    let read = |d: &Driver| -> (f64, f64, f64, Value, u64) {
        let v = d.script(
            "const c = document.getElementById('beam-plot'); return [Number(c.dataset.peakPx), \
             Number(c.dataset.yMax), Number(c.dataset.peakDensity), beamParams(), Number(c.dataset.draws)];",
        );
        (
            v[0].as_f64().unwrap(),
            v[1].as_f64().unwrap(),
            v[2].as_f64().unwrap(),
            v[3].clone(),
            v[4].as_u64().unwrap(),
        )
    };
    let (px0, ymax0, _, params0, draws0) = read(&d);
    // Ten steps of 0.01 to the right: z_hit 0.70 -> 0.80, the other weights rescaled.
    d.keys("#z_hit", &"\u{E014}".repeat(10));
    d.wait_for(
        "the plot to be redrawn",
        &format!(
            "const c = document.getElementById('beam-plot'); return Number(c.dataset.draws) > {draws0} \
             && Math.abs(beamParams().z_hit - 0.8) < 1e-6 && c.dataset.zHit == beamParams().z_hit;"
        ),
    );
    std::thread::sleep(Duration::from_millis(500));
    let (px1, ymax1, _, params1, _) = read(&d);
    assert!(
        (params1["z_hit"].as_f64().unwrap() - 0.8).abs() < 1e-6,
        "{params1}"
    );
    let peak = |params: &Value| {
        post_json(
            server.addr,
            "/api/beam/density",
            &json!({"params": params, "z_star": 6.0, "points": 680}),
            200,
        )["peak"]["density"]
            .as_f64()
            .unwrap()
    };
    let (p0, p1) = (peak(&params0), peak(&params1));
    assert!(
        (ymax0 - ymax1).abs() < 1e-9,
        "the y-axis stays: {ymax0} vs {ymax1}"
    );
    assert!(
        ((px1 / px0) - (p1 / p0)).abs() < 0.01 * (p1 / p0),
        "drawn peak {px0} -> {px1} px, the model's {p0} -> {p1}"
    );
    assert!(p1 > p0);
    d.screenshot("#panel-beam", &shots.join("serve_beam.png"));

    // 2. Click the map: the robot moves there and a scan is drawn.
    let before = d.script("return document.getElementById('map-readout').textContent");
    d.drag("#map-canvas", (-200, 0), (-150, -40));
    let drawn = d.wait_for(
        "a scan at the clicked pose",
        &format!(
            "const t = document.getElementById('map-readout').textContent; \
             return t !== {before} && Number(document.getElementById('map-canvas').dataset.scanPoints) > 0 && t;"
        ),
    );
    // The canvas is 800 x 600 px over 20 m x 15 m: 200 px left of the centre is x = 5 m.
    let text = drawn.as_str().unwrap();
    assert!(text.starts_with("robot (5.0"), "{text}");
    // 3. Switch the heat-map model.
    for model in ["likelihood-field", "beam"] {
        d.click(&format!("#heat-model option[value='{model}']"));
        d.wait_for(
            &format!("the {model} heat map"),
            &format!(
                "return document.getElementById('map-canvas').dataset.heatmapModel === '{model}'"
            ),
        );
    }
    d.screenshot("#panel-map", &shots.join("serve_map.png"));
    // 4. Correspondences, with a wider ellipse.
    d.keys("#pose_sxy", &"\u{E014}".repeat(10));
    d.wait_for(
        "the association table",
        "return document.querySelectorAll('#assoc-table tbody tr').length === 4",
    );
    std::thread::sleep(Duration::from_millis(800));
    d.screenshot("#panel-assoc", &shots.join("serve_associate.png"));
    // 5. Localization from anywhere: run, then step.
    d.click("#loc-init option[value='global']");
    d.click("#loc-run");
    d.wait_for(
        "a localization run",
        "return document.getElementById('loc-canvas').dataset.frame === '0'",
    );
    for _ in 0..3 {
        d.click("#loc-step");
    }
    let frame = d.wait_for(
        "three steps",
        "return Number(document.getElementById('loc-canvas').dataset.frame) >= 3 && document.getElementById('loc-canvas').dataset.frame",
    );
    assert_eq!(frame, json!("3"));
    d.screenshot("#panel-localize", &shots.join("serve_localize.png"));
    // 6. The log player (the office's simulated laps): play, kidnap, see the reliability
    // fall below the flag and come back once the relocalization has found the robot.
    d.click("#play-play");
    d.wait_for(
        "the player to play 30 updates",
        "return Number(document.getElementById('play-canvas').dataset.updates) >= 30",
    );
    let flagged = FLAGGED_BELOW;
    let before =
        d.script("return Number(document.getElementById('play-canvas').dataset.reliability)");
    assert!(before.as_f64().unwrap() >= flagged, "tracking: {before}");
    // The corridor is 12 m long: a 6 m jump is always somewhere ahead in the laps.
    d.keys("#play-jump", &"\u{E012}".repeat(4));
    d.click("#play-kidnap");
    let seen = d.wait_for(
        "the kidnapped robot found again",
        "const t = document.getElementById('play-trace').dataset, c = document.getElementById('play-canvas').dataset; \
         return t.kidnaps === '1' && Number(t.relocalizedSinceKidnap) >= 1 && Number(t.errorNow) < 0.5 \
         && [t.lowSinceKidnap, c.reliability, t.errorNow];",
    );
    d.click("#play-play");
    let low: f64 = seen[0].as_str().unwrap().parse().unwrap();
    let now: f64 = seen[1].as_str().unwrap().parse().unwrap();
    assert!(low < flagged, "the reliability fell: lowest {low}");
    assert!(now >= flagged, "and came back: {now}");
    d.screenshot("#panel-player", &shots.join("serve_player.png"));
    eprintln!("screenshots in {}", shots.display());
    drop(d);
    let _ = std::fs::remove_dir_all(&profile);
}
