//! The JSON API against the library: status codes, and bodies equal to what the crates compute
//! for the same inputs.

mod common;

use common::{Server, http, post_json};
use serde_json::{Value, json};

use sensor_models::beam::{BeamModel, BeamParams};
use sensor_models::core::{Pose2, ScanGeometry, ScanLayout};
use sensor_models::likelihood_field::{
    AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams, UnknownSpace,
};
use sensor_models::localization::FLAGGED_BELOW;
use sensor_models::maps::office;
use sensor_models::raycast::{BeamSelection, CasterKind, CasterOptions, build_caster};
use sensor_models_serve::App;

const BEAM: BeamParams = BeamParams {
    z_hit: 0.7,
    z_short: 0.1,
    z_max: 0.05,
    z_rand: 0.15,
    sigma_hit: 0.2,
    lambda_short: 0.5,
    max_range: 10.0,
};

fn beam_json(p: &BeamParams) -> Value {
    serde_json::to_value(p).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn info_and_the_map_picture() {
    let s = Server::start(App::office());
    let (status, body) = http(s.addr, "GET", "/api/info", None);
    assert_eq!(status, 200);
    let info: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(info["map"]["width"], 400);
    assert_eq!(info["map"]["height"], 300);
    assert_eq!(
        info["landmarks"].as_array().unwrap().len(),
        office().pillars.len()
    );
    let (status, png) = http(s.addr, "GET", "/api/map.png", None);
    assert_eq!(status, 200);
    let image = image::load_from_memory(&png).unwrap().to_luma8();
    assert_eq!((image.width(), image.height()), (400, 300));
    // The image's top row is the map's top: cell (col, row 299) is pixel (col, 0).
    let grid = office().grid;
    for (col, row) in [(0, 0), (10, 150), (200, 299), (399, 42)] {
        let want = match grid.state(col, row) {
            sensor_models::maps::CellState::Free => 254,
            sensor_models::maps::CellState::Occupied => 0,
            sensor_models::maps::CellState::Unknown => 205,
        };
        assert_eq!(image.get_pixel(col as u32, (299 - row) as u32).0[0], want);
    }
    let (status, page) = http(s.addr, "GET", "/", None);
    assert_eq!(status, 200);
    let page = String::from_utf8(page).unwrap();
    assert!(
        page.contains("beam-plot") && !page.contains("https://"),
        "self-contained"
    );
}

#[test]
fn the_density_is_the_library_s() {
    let s = Server::start(App::office());
    let v = post_json(
        s.addr,
        "/api/beam/density",
        &json!({"params": beam_json(&BEAM), "z_star": 6.0, "points": 200}),
        200,
    );
    let model = BeamModel::new(BEAM).unwrap();
    let z = floats(&v["z"]);
    assert_eq!(z.len(), 200);
    for (i, &zi) in z.iter().enumerate() {
        let c = model.components(zi, 6.0);
        assert!((floats(&v["density"])[i] - model.density(zi, 6.0)).abs() < 1e-12);
        assert!((floats(&v["hit"])[i] - c.hit).abs() < 1e-12);
        assert!((floats(&v["short"])[i] - c.short).abs() < 1e-12);
        assert!((floats(&v["rand"])[i] - c.rand).abs() < 1e-12);
    }
    assert_eq!(v["max_probability"].as_f64().unwrap(), 0.05);
    let peak = v["peak"]["density"].as_f64().unwrap();
    assert!(floats(&v["density"]).iter().all(|&d| d <= peak));
}

#[test]
fn bad_requests_get_a_4xx_and_one_line() {
    let s = Server::start(App::office());
    let one_line = |v: &Value, needle: &str| {
        let e = v["error"].as_str().unwrap();
        assert!(
            !e.contains('\n') && e.contains(needle),
            "{needle:?} in {e:?}"
        );
    };
    let (status, body) = http(s.addr, "POST", "/api/beam/density", Some("{oops"));
    assert_eq!(status, 400);
    one_line(&serde_json::from_slice(&body).unwrap(), "request body");
    let nav2 = BeamParams {
        z_rand: 0.25,
        ..BEAM
    };
    let v = post_json(
        s.addr,
        "/api/beam/density",
        &json!({"params": beam_json(&nav2), "z_star": 6.0}),
        400,
    );
    one_line(&v, "sum to 1.1");
    let v = post_json(
        s.addr,
        "/api/beam/density",
        &json!({"params": beam_json(&BEAM), "z_star": 60.0}),
        400,
    );
    one_line(&v, "z_star");
    let v = post_json(
        s.addr,
        "/api/beam/density",
        &json!({"params": beam_json(&BEAM), "z_star": 6.0, "points": 10_000_000}),
        413,
    );
    one_line(&v, "points");
    let v = post_json(
        s.addr,
        "/api/beam/density",
        &json!({"params": beam_json(&BEAM), "z_star": 6.0, "colour": "red"}),
        400,
    );
    one_line(&v, "colour");
    let v = post_json(
        s.addr,
        "/api/scan",
        &json!({"pose": [-50.0, 7.0, 0.0], "params": beam_json(&BEAM)}),
        400,
    );
    one_line(&v, "pose");
    let v = post_json(
        s.addr,
        "/api/scan",
        &json!({"pose": [6.0, 7.0, 0.0], "params": beam_json(&BEAM), "method": "warp"}),
        400,
    );
    one_line(&v, "method");
    // A heat map of every cell at 72 headings and 1440 beams: refused before any work.
    let ranges = vec![5.0; 1440];
    let v = post_json(
        s.addr,
        "/api/heatmap",
        &json!({"model": "likelihood-field", "cell": 0.05, "headings": 72,
                "field_params": {"z_hit": 0.9, "z_rand": 0.1, "sigma_hit": 0.2, "max_range": 10.0},
                "scan": {"angle_min": -3.0, "angle_increment": 0.004, "ranges": ranges, "max_range": 10.0}}),
        413,
    );
    one_line(&v, "positions x headings");
    // One beam, but every cell at 72 headings: refused on the poses alone.
    let v = post_json(
        s.addr,
        "/api/heatmap",
        &json!({"model": "likelihood-field", "cell": 0.05, "headings": 72,
                "field_params": {"z_hit": 0.9, "z_rand": 0.1, "sigma_hit": 0.2, "max_range": 10.0},
                "scan": {"angle_min": 0.0, "angle_increment": 0.1, "ranges": [5.0], "max_range": 10.0}}),
        413,
    );
    one_line(&v, "positions x headings");
    let v = post_json(
        s.addr,
        "/api/localize",
        &json!({"particles": 1_000_000}),
        413,
    );
    one_line(&v, "particles");
    let (status, body) = http(s.addr, "GET", "/api/nothing", None);
    assert_eq!(status, 404);
    one_line(&serde_json::from_slice(&body).unwrap(), "no such route");
}

#[test]
fn the_scan_is_the_caster_s_and_the_sample_is_seeded() {
    let s = Server::start(App::office());
    let pose = Pose2::new(6.5, 7.5, 0.3);
    let body = json!({"pose": [6.5, 7.5, 0.3], "method": "dda", "params": beam_json(&BEAM),
                      "beams": 90, "seed": 4});
    let v = post_json(s.addr, "/api/scan", &body, 200);
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 90.0,
        beam_count: 90,
        range_min: 0.0,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let caster = build_caster(
        CasterKind::Dda,
        &office().grid,
        10.0,
        CasterOptions::default(),
    )
    .unwrap();
    let mut want = vec![0.0f32; 90];
    caster.expected_scan(&pose, &geometry, &BeamSelection::All.indices(90), &mut want);
    let got = floats(&v["expected"]);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - f64::from(*w)).abs() < 1e-6, "{g} vs {w}");
    }
    let sampled = floats(&v["sampled"]);
    assert!(sampled.iter().all(|&z| (0.0..=10.0).contains(&z)));
    // Most readings are hits: within 3 sigma of z* (z_hit 0.7 of them, and hits near z*).
    let near = sampled
        .iter()
        .zip(&got)
        .filter(|(z, e)| (*z - *e).abs() < 0.6)
        .count();
    assert!(near > 45, "{near} of 90 near z*");
    assert_eq!(
        post_json(s.addr, "/api/scan", &body, 200)["sampled"],
        v["sampled"]
    );
    // Endpoints lie at the sampled range along each beam.
    for (k, e) in v["endpoints"].as_array().unwrap().iter().enumerate() {
        if let Some(p) = e.as_array() {
            let d = (p[0].as_f64().unwrap() - pose.x).hypot(p[1].as_f64().unwrap() - pose.y);
            assert!((d - sampled[k]).abs() < 1e-9);
        } else {
            assert!(sampled[k] >= 10.0);
        }
    }
}

#[test]
fn the_field_is_the_library_s_at_each_cell_centre() {
    let s = Server::start(App::office());
    let params = LikelihoodFieldParams {
        z_hit: 0.8,
        z_rand: 0.2,
        sigma_hit: 0.15,
        max_range: 10.0,
        distance_cap: None,
    };
    let grid = office().grid;
    for model in ["book", "amcl"] {
        let v = post_json(
            s.addr,
            "/api/field",
            &json!({"params": serde_json::to_value(params).unwrap(), "model": model, "cell": 0.5}),
            200,
        );
        let (cols, rows) = (
            v["cols"].as_u64().unwrap() as usize,
            v["rows"].as_u64().unwrap() as usize,
        );
        assert_eq!((cols, rows), (40, 30));
        let (x0, y0) = (v["x0"].as_f64().unwrap(), v["y0"].as_f64().unwrap());
        let values = floats(&v["values"]);
        let book = LikelihoodField::new(
            &grid,
            params,
            FieldOptions::default().with_unknown(UnknownSpace::Amcl),
        )
        .unwrap();
        let amcl = AmclLikelihoodField::new(&grid, params).unwrap();
        for i in (0..cols * rows).step_by(37) {
            let (x, y) = (x0 + (i % cols) as f64 * 0.5, y0 + (i / cols) as f64 * 0.5);
            let want = if model == "book" {
                book.log_q_at(x, y)
            } else {
                amcl.pz(x, y).0
            };
            assert!((values[i] - want).abs() < 1e-9, "{model} at ({x}, {y})");
        }
    }
}

#[test]
fn heat_maps_peak_at_the_pose_the_scan_was_taken_from() {
    let s = Server::start(App::office());
    // Off the default grid's centres and headings: the anchor puts it on the grid.
    let truth = [6.62, 7.31, 0.4];
    let scan = post_json(
        s.addr,
        "/api/scan",
        &json!({"pose": truth, "method": "dda", "params": beam_json(&BEAM), "beams": 120, "seed": 1}),
        200,
    );
    let readings = json!({"angle_min": scan["angle_min"], "angle_increment": scan["angle_increment"],
                          "ranges": scan["expected"], "max_range": 10.0});
    let field = json!({"z_hit": 0.8, "z_rand": 0.2, "sigma_hit": 0.2, "max_range": 10.0});
    for model in ["beam", "likelihood-field", "amcl-prob", "amcl"] {
        let v = post_json(
            s.addr,
            "/api/heatmap",
            &json!({"model": model, "scan": readings, "beam_step": 2, "cell": 0.5, "headings": 8,
                    "beam_params": beam_json(&BEAM), "field_params": field, "method": "dda",
                    "anchor": truth}),
            200,
        );
        let best = floats(&v["best"]["pose"]);
        assert!(
            (best[0] - truth[0]).hypot(best[1] - truth[1]) < 1e-9
                && (best[2] - truth[2]).abs() < 1e-9,
            "{model}: best {best:?}"
        );
        assert_eq!(v["model"], model);
    }
    // The landmark model from the pillars the robot sees.
    let seen = post_json(
        s.addr,
        "/api/associate",
        &json!({"pose": truth, "pose_sigma": [0.0, 0.0], "seed": 2,
                "params": {"sigma_range": 0.05, "sigma_bearing": 0.02, "sigma_signature": 0.05}}),
        200,
    );
    let measurements: Vec<Value> = seen["measurements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| json!({"range": m["range"], "bearing": m["bearing"], "signature": m["signature"], "id": m["true_id"]}))
        .collect();
    assert!(measurements.len() >= 2);
    let v = post_json(
        s.addr,
        "/api/heatmap",
        &json!({"model": "landmarks", "measurements": measurements, "cell": 0.5, "headings": 8, "anchor": truth,
                "landmark_params": {"sigma_range": 0.05, "sigma_bearing": 0.02, "sigma_signature": 0.05}}),
        200,
    );
    let best = floats(&v["best"]["pose"]);
    assert!(
        (best[0] - truth[0]).hypot(best[1] - truth[1]) < 0.6,
        "landmarks: {best:?}"
    );
    // Without the anchor the grid misses the pose: the best is only near it.
    let v = post_json(
        s.addr,
        "/api/heatmap",
        &json!({"model": "likelihood-field", "scan": readings, "cell": 0.5, "headings": 8,
                "field_params": field}),
        200,
    );
    let best = floats(&v["best"]["pose"]);
    assert!((best[0] - truth[0]).hypot(best[1] - truth[1]) > 1e-6);
}

#[test]
fn association_from_the_true_pose_is_right_and_from_a_wrong_one_counted() {
    let s = Server::start(App::office());
    let params = json!({"sigma_range": 0.05, "sigma_bearing": 0.02, "sigma_signature": 0.05});
    let v = post_json(
        s.addr,
        "/api/associate",
        &json!({"pose": [6.5, 7.2, 0.0], "pose_sigma": [0.0, 0.0], "params": params, "seed": 5,
                "gate_probability": 0.9999}),
        200,
    );
    let truth: Vec<u64> = v["measurements"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["true_id"].as_u64().unwrap())
        .collect();
    assert!(truth.len() >= 2);
    for m in ["ml", "nn", "gnn", "jcbb"] {
        let pairs: Vec<u64> = v["methods"][m]["pairs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_u64().unwrap())
            .collect();
        assert_eq!(pairs, truth, "{m}");
        assert_eq!(v["methods"][m]["wrong"], 0);
    }
    let wide = post_json(
        s.addr,
        "/api/associate",
        &json!({"pose": [6.5, 7.2, 0.0], "pose_sigma": [1.0, 0.3], "params": params, "seed": 5}),
        200,
    );
    for m in ["ml", "nn", "gnn", "jcbb"] {
        let r = &wide["methods"][m];
        let counted = r["pairs"]
            .as_array()
            .unwrap()
            .iter()
            .zip(&truth)
            .filter(|(p, t)| p.as_u64().is_some_and(|p| p != **t))
            .count();
        assert_eq!(r["wrong"].as_u64().unwrap() as usize, counted, "{m}");
    }
}

#[test]
fn localization_tracks_the_office_drive() {
    let s = Server::start(App::office());
    let v = post_json(
        s.addr,
        "/api/localize",
        &json!({"model": "likelihood-field", "particles": 500, "seed": 3}),
        200,
    );
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), v["path"].as_array().unwrap().len());
    let last = frames.last().unwrap();
    assert!(
        last["error_m"].as_f64().unwrap() < 0.3,
        "{}",
        last["error_m"]
    );
    assert!(last["particles"].as_array().unwrap().len() <= 500);
    // Another map: no drive through it.
    let other = Server::start(App::new(office().grid, Default::default()));
    let e = post_json(other.addr, "/api/localize", &json!({}), 400);
    assert!(e["error"].as_str().unwrap().contains("office"));
}

/// Steps the player's `session` `updates` updates at a time until `stop` says so or the log
/// ends; every frame seen.
fn play(
    addr: std::net::SocketAddr,
    session: &Value,
    first: Value,
    stop: impl Fn(&[Value]) -> bool,
) -> Vec<Value> {
    let mut frames = Vec::new();
    let mut request = first;
    loop {
        let v = post_json(addr, "/api/player/step", &request, 200);
        frames.extend(v["frames"].as_array().unwrap().iter().cloned());
        if v["done"].as_bool().unwrap() || stop(&frames) {
            return frames;
        }
        request = json!({"session": session, "updates": 20});
    }
}

#[test]
fn the_player_tracks_the_laps_loses_the_kidnapped_robot_and_finds_it() {
    let s = Server::start(App::office());
    let started = post_json(s.addr, "/api/player/start", &json!({"seed": 2}), 200);
    let session = started["session"].clone();
    assert_eq!(started["scans"].as_u64().unwrap(), 397);
    // The laps' odometry was derived with alphas 0.01 / 0.005: learned near them.
    let alphas = floats(&started["alphas"]);
    assert!(alphas.iter().all(|a| *a < 0.05), "{alphas:?}");
    let tracked = play(
        s.addr,
        &session,
        json!({"session": session, "updates": 20}),
        |f| f.len() >= 40,
    );
    for f in &tracked[10..] {
        assert!(f["error_m"].as_f64().unwrap() < 0.3, "{f}");
    }
    let before = tracked.last().unwrap()["reliability"].as_f64().unwrap();
    assert!(before >= FLAGGED_BELOW, "{before}");
    // Kidnap: the log cut ahead to a scan at least 6 m from the robot.
    let v = post_json(
        s.addr,
        "/api/player/step",
        &json!({"session": session, "updates": 1, "kidnap": true, "kidnap_m": 6.0}),
        200,
    );
    let jump = &v["kidnapped"];
    assert!(jump["jump_m"].as_f64().unwrap() >= 6.0, "{jump}");
    let to = jump["to"].as_u64().unwrap();
    assert!(to > jump["from"].as_u64().unwrap());
    let mut after: Vec<Value> = v["frames"].as_array().unwrap().clone();
    assert!(after.iter().all(|f| f["scan"].as_u64().unwrap() >= to));
    after.extend(play(
        s.addr,
        &session,
        json!({"session": session, "updates": 20}),
        |f| f.len() >= 30,
    ));
    // Right after the jump the estimate is metres off and the filter flags it; within a few updates the
    // relocalization has swapped the robot's true place in and the reliability is back.
    let off = after[0]["error_m"].as_f64().unwrap();
    assert!(off > 2.0, "{off}");
    let low = after[..5]
        .iter()
        .map(|f| f["reliability"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(low < FLAGGED_BELOW, "{low}");
    let found = after
        .iter()
        .position(|f| f["relocalized"].as_u64().unwrap() > 0)
        .expect("a relocalization");
    // Flagged at once, then a six-update trial.
    assert!(found <= 8, "relocalized at update {found} after the jump");
    for f in &after[found + 1..] {
        assert!(f["error_m"].as_f64().unwrap() < 0.5, "{f}");
    }
    assert!(after.last().unwrap()["reliability"].as_f64().unwrap() >= FLAGGED_BELOW);
}

#[test]
fn the_player_refuses_what_it_cannot_do() {
    let s = Server::start(App::office());
    let e = post_json(s.addr, "/api/player/start", &json!({"model": "beam"}), 400);
    assert!(
        e["error"]
            .as_str()
            .unwrap()
            .contains("likelihood-field or amcl-prob"),
        "{e}"
    );
    let e = post_json(s.addr, "/api/player/step", &json!({"session": 99}), 400);
    assert!(
        e["error"].as_str().unwrap().contains("no such session"),
        "{e}"
    );
    let session = post_json(s.addr, "/api/player/start", &json!({}), 200)["session"].clone();
    let e = post_json(
        s.addr,
        "/api/player/step",
        &json!({"session": session, "kidnap": true}),
        400,
    );
    assert!(
        e["error"]
            .as_str()
            .unwrap()
            .contains("at least one scan first"),
        "{e}"
    );
    let e = post_json(
        s.addr,
        "/api/player/step",
        &json!({"session": session, "updates": 1000}),
        413,
    );
    assert!(e["error"].as_str().unwrap().contains("updates"), "{e}");
    let e = post_json(
        s.addr,
        "/api/player/step",
        &json!({"session": session, "kidnap": true, "kidnap_m": 5000.0}),
        400,
    );
    assert!(e["error"].as_str().unwrap().contains("kidnap_m"), "{e}");
    post_json(
        s.addr,
        "/api/player/step",
        &json!({"session": session, "updates": 1}),
        200,
    );
    let e = post_json(
        s.addr,
        "/api/player/step",
        &json!({"session": session, "kidnap": true, "kidnap_m": 500.0}),
        400,
    );
    assert!(
        e["error"].as_str().unwrap().contains("no scan ahead"),
        "{e}"
    );
    // A map without a log has no player.
    let other = Server::start(App::new(office().grid, Default::default()));
    let e = post_json(other.addr, "/api/player/start", &json!({}), 400);
    assert!(e["error"].as_str().unwrap().contains("--carmen"), "{e}");
    let e = App::office().with_log("one.log", Vec::new()).err().unwrap();
    assert!(e.to_string().contains("at least two"), "{e}");
}
