//! The CLI contract for `map` and `demo`: JSON on stdout, exit 2 with one line on bad input, and
//! the fixtures of the built-in map.

use std::path::Path;

use serde_json::Value;

mod common;
use common::{assert_bad_input, json_of, root, run, tmp};

fn assert_close(a: &Value, b: &Value, path: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-5 * y.abs().max(1.0),
                "{path}: {x} vs {y}"
            );
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                assert_close(p, q, &format!("{path}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: keys");
            for (k, v) in y {
                assert_close(&x[k], v, &format!("{path}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

#[test]
fn demo_writes_its_files_and_matches_the_fixtures() {
    let dir = tmp("demo");
    let out = run(&["demo", "--out", dir.to_str().unwrap(), "--json"]);
    let demo = json_of(&out);
    for f in demo["files"].as_array().unwrap() {
        let f = f.as_str().unwrap();
        assert!(Path::new(f).is_file(), "{f}");
    }
    // fixtures/office_summary.json: `sensor-models map info DEMO/office.json --json`.
    let map = dir.join("office.json");
    let summary = json_of(&run(&["map", "info", map.to_str().unwrap(), "--json"]));
    let fixture: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("fixtures/office_summary.json")).unwrap(),
    )
    .unwrap();
    assert_close(&summary, &fixture, "summary");
    // The YAML + PGM the demo wrote reads back to the same summary.
    let yaml = dir.join("office.yaml");
    let from_yaml = json_of(&run(&["map", "info", yaml.to_str().unwrap(), "--json"]));
    assert_close(&from_yaml, &fixture, "summary from YAML");
    // fixtures/office_distances.json: `map distance DEMO/office.json --points
    // fixtures/office_points.json --json`.
    let points = root().join("fixtures/office_points.json");
    let distances = json_of(&run(&[
        "map",
        "distance",
        map.to_str().unwrap(),
        "--points",
        points.to_str().unwrap(),
        "--json",
    ]));
    let fixture: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("fixtures/office_distances.json")).unwrap(),
    )
    .unwrap();
    assert_close(&distances, &fixture, "distances");
}

#[test]
fn convert_round_trip_and_distance_by_hand() {
    let dir = tmp("convert");
    let json_map = dir.join("m.json");
    // 4 x 3 at 0.5 m, origin (1, 2); one obstacle at cell (3, 0).
    std::fs::write(
        &json_map,
        r#"{"resolution": 0.5, "width": 4, "height": 3, "origin": [1, 2, 0],
            "data": [0, 0, 0, 100, 0, 0, 0, 0, -1, -1, 0, 0]}"#,
    )
    .unwrap();
    let yaml = dir.join("m.yaml");
    json_of(&run(&[
        "map",
        "convert",
        json_map.to_str().unwrap(),
        yaml.to_str().unwrap(),
        "--json",
    ]));
    let back = dir.join("back.json");
    json_of(&run(&[
        "map",
        "convert",
        yaml.to_str().unwrap(),
        back.to_str().unwrap(),
        "--json",
    ]));
    let a: Value = serde_json::from_str(&std::fs::read_to_string(&json_map).unwrap()).unwrap();
    let b: Value = serde_json::from_str(&std::fs::read_to_string(&back).unwrap()).unwrap();
    assert_close(&b, &a, "round trip");
    let points = dir.join("p.json");
    // Cell (0, 0) centre, cell (3, 2) centre, off the map.
    std::fs::write(&points, "[[1.25, 2.25], [2.75, 3.25], [0.0, 0.0]]").unwrap();
    let d = json_of(&run(&[
        "map",
        "distance",
        json_map.to_str().unwrap(),
        "--points",
        points.to_str().unwrap(),
        "--json",
    ]));
    let d = d["distances"].as_array().unwrap();
    assert!((d[0].as_f64().unwrap() - 1.5).abs() < 1e-6);
    assert!((d[1].as_f64().unwrap() - 1.0).abs() < 1e-6);
    assert!(d[2].is_null());
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tmp("bad");
    assert_bad_input(
        &run(&["map", "info", "/nonexistent/map.yaml"]),
        "/nonexistent/map.yaml",
    );
    let bad = dir.join("bad.json");
    std::fs::write(
        &bad,
        r#"{"resolution": 0.1, "width": 2, "height": 2, "origin": [0,0,0], "data": [0]}"#,
    )
    .unwrap();
    assert_bad_input(
        &run(&["map", "info", bad.to_str().unwrap(), "--json"]),
        "bad.json",
    );
    let yaml = dir.join("noimage.yaml");
    std::fs::write(
        &yaml,
        "image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    assert_bad_input(&run(&["map", "info", yaml.to_str().unwrap()]), "gone.pgm");
    let good = dir.join("good.json");
    std::fs::write(
        &good,
        r#"{"resolution": 0.1, "width": 1, "height": 1, "origin": [0,0,0], "data": [0]}"#,
    )
    .unwrap();
    let points = dir.join("points.json");
    std::fs::write(&points, "[[1, 2, 3]]").unwrap();
    assert_bad_input(
        &run(&[
            "map",
            "distance",
            good.to_str().unwrap(),
            "--points",
            points.to_str().unwrap(),
        ]),
        "points.json",
    );
    assert_bad_input(
        &run(&["map", "convert", good.to_str().unwrap(), "out.png"]),
        "out.png",
    );
}

/// Every map under `shared/data/maps/ros/` with a YAML loads, except the two whose image is
/// missing, which fail cleanly. Skipped when the shared data is not beside the repository.
#[test]
fn real_ros_maps() {
    let base = root().join("../shared/data/maps/ros");
    if !base.is_dir() {
        eprintln!("{} not found: skipping", base.display());
        return;
    }
    let mut yamls = Vec::new();
    let mut stack = vec![base];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "yaml") {
                yamls.push(p);
            }
        }
    }
    assert!(yamls.len() >= 10);
    for y in yamls {
        let out = run(&["map", "info", y.to_str().unwrap(), "--json"]);
        let name = y.file_name().unwrap().to_str().unwrap();
        if name == "invalid_image.yaml" || name == "empty_room.yaml" {
            assert_bad_input(&out, "does not exist");
        } else {
            let s = json_of(&out);
            assert!(s["width"].as_u64().unwrap() > 0, "{name}");
        }
    }
}
