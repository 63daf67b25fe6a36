//! Nothing lost, nothing hangs: failed writes leave every file as it was, no command writes over
//! its own input, stdout failures do not panic, degenerate values are refused with a clear line.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

use common::{assert_bad_input, json_of, run, tmp};
use sensor_models::maps::{office, save_map};

fn office_json(dir: &Path) -> String {
    let path = dir.join("office.json");
    save_map(&office().grid, &path).unwrap();
    path.to_str().unwrap().to_string()
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_failed_convert_leaves_every_file_as_it_was() {
    let dir = tmp("convert-fail");
    let office = office_json(&dir);
    std::fs::write(dir.join("keep.json"), "good").unwrap();
    std::fs::create_dir(dir.join("dirx.yaml")).unwrap();
    let before = names(&dir);
    let out = run(&[
        "map",
        "convert",
        &office,
        dir.join("dirx.yaml").to_str().unwrap(),
    ]);
    assert_bad_input(&out, "dirx.yaml");
    assert_eq!(names(&dir), before, "no dirx.pgm, no temporary file");
    // A JSON output over a folder: the same.
    std::fs::create_dir(dir.join("d.json")).unwrap();
    let before = names(&dir);
    let out = run(&[
        "map",
        "convert",
        &office,
        dir.join("d.json").to_str().unwrap(),
    ]);
    assert_bad_input(&out, "d.json");
    assert_eq!(names(&dir), before);
    assert_eq!(
        std::fs::read_to_string(dir.join("keep.json")).unwrap(),
        "good"
    );
}

#[test]
fn convert_never_writes_over_its_input() {
    let dir = tmp("convert-self");
    let office = office_json(&dir);
    let s_yaml = dir.join("s.yaml");
    json_of(&run(&[
        "map",
        "convert",
        &office,
        s_yaml.to_str().unwrap(),
        "--json",
    ]));
    let pgm = std::fs::read(dir.join("s.pgm")).unwrap();
    // s.yml would write s.pgm, the image s.yaml reads.
    let out = run(&[
        "map",
        "convert",
        s_yaml.to_str().unwrap(),
        dir.join("s.yml").to_str().unwrap(),
    ]);
    assert_bad_input(&out, "would overwrite");
    assert_eq!(std::fs::read(dir.join("s.pgm")).unwrap(), pgm);
    assert!(!dir.join("s.yml").exists());
    let out = run(&["map", "convert", &office, &office]);
    assert_bad_input(&out, "would overwrite");
}

#[test]
fn any_file_name_makes_a_yaml_that_reads_back() {
    let dir = tmp("convert-names");
    let office = office_json(&dir);
    let expected = json_of(&run(&["map", "info", &office, "--json"]));
    for name in [
        "my map #1.yaml",
        "a: b [c] & *d.yaml",
        "it's 100% @home.yaml",
        "ü \"q\".yaml",
    ] {
        let yaml = dir.join(name);
        json_of(&run(&[
            "map",
            "convert",
            &office,
            yaml.to_str().unwrap(),
            "--json",
        ]));
        let back = json_of(&run(&["map", "info", yaml.to_str().unwrap(), "--json"]));
        assert_eq!(back, expected, "{name}");
    }
}

#[test]
fn a_closed_pipe_is_a_quiet_success_and_a_full_disk_one_line() {
    let dir = tmp("stdout");
    let office = office_json(&dir);
    // Many lines of output into a reader that has gone.
    let poses: Vec<[f64; 3]> = (0..50_000).map(|i| [6.5, 7.5, i as f64 * 1e-4]).collect();
    let q = dir.join("q.json");
    std::fs::write(&q, serde_json::to_string(&poses).unwrap()).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sensor-models"))
        .args([
            "raycast",
            &office,
            "--max-range",
            "10",
            "--queries",
            q.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    if Path::new("/dev/full").exists() {
        let full = std::fs::File::options()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_sensor-models"))
            .args(["map", "info", &office, "--json"])
            .stdout(full)
            .output()
            .unwrap();
        assert_bad_input(&out, "stdout");
    }
}

#[test]
fn map_build_refuses_absurd_ranges_without_overflow() {
    let dir = tmp("build-huge");
    let log = dir.join("huge.log");
    std::fs::write(&log, "FLASER 3 1e30 2.0 3.0 0 0 0 0 0 0 1.0 host 1.0\n").unwrap();
    let out_map = dir.join("m.yaml");
    let args = |r: &'static str| {
        vec![
            "map".to_string(),
            "build".into(),
            "--carmen".into(),
            log.to_str().unwrap().into(),
            "--resolution".into(),
            "0.05".into(),
            "--max-range".into(),
            r.into(),
            "--out".into(),
            out_map.to_str().unwrap().into(),
        ]
    };
    let a = args("1e31");
    let out = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_bad_input(&out, "--max-range");
    // With a sane limit the 1e30 reading is "no return" and the map builds.
    let a = args("30");
    let out = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!names(&dir).iter().any(|n| n.ends_with(".tmp")));
}

#[test]
fn degenerate_values_get_clear_errors() {
    let dir = tmp("degenerate");
    let office = office_json(&dir);
    let d = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let map = std::fs::read_to_string(&office).unwrap();
    let tiny = d(
        "tiny.json",
        &map.replacen("\"resolution\":0.05", "\"resolution\":1e-300", 1),
    );
    assert_bad_input(&run(&["map", "info", &tiny]), "resolution");
    let far = d(
        "far.json",
        &map.replacen("\"origin\":[0.0,0.0,0.0]", "\"origin\":[1e308,0.0,0.0]", 1),
    );
    assert_bad_input(&run(&["map", "info", &far]), "origin");
    let beam = d(
        "beam.json",
        r#"{"z_hit": 0.8, "z_short": 0.1, "z_max": 0.05, "z_rand": 0.05, "sigma_hit": 1e-300, "lambda_short": 1, "max_range": 10}"#,
    );
    assert_bad_input(
        &run(&[
            "beam", "density", "--params", &beam, "--z-star", "3", "--z", "1",
        ]),
        "sigma_hit",
    );
    let good = d(
        "good.json",
        r#"{"z_hit": 0.8, "z_short": 0.1, "z_max": 0.05, "z_rand": 0.05, "sigma_hit": 0.1, "lambda_short": 1, "max_range": 10}"#,
    );
    assert_bad_input(
        &run(&[
            "beam", "density", "--params", &good, "--z-star", "-1", "--z", "1",
        ]),
        "--z-star",
    );
    assert_bad_input(
        &run(&[
            "beam", "density", "--params", &good, "--z-star", "11", "--z", "1",
        ]),
        "--z-star",
    );
    assert_bad_input(
        &run(&[
            "beam",
            "learn",
            "--pairs",
            &good,
            "--max-range",
            "10",
            "--plot-z-star",
            "NaN",
        ]),
        "--plot-z-star",
    );
    // The beam params are not likelihood-field params: their extra keys are refused.
    let scan = d(
        "scan.json",
        r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 10, "ranges": [null, null, 0.01]}"#,
    );
    let poses = d("poses.json", "[[6.5, 7.5, 0]]");
    assert_bad_input(
        &run(&[
            "likelihood-field",
            "score",
            &office,
            "--params",
            &good,
            "--scan",
            &scan,
            "--poses",
            &poses,
        ]),
        "unknown field",
    );
    // A scan with no usable reading would score 0 everywhere: refused, naming the scan.
    let lf = d(
        "lf.json",
        r#"{"z_hit": 0.9, "z_rand": 0.1, "sigma_hit": 0.1, "max_range": 10}"#,
    );
    assert_bad_input(
        &run(&[
            "likelihood-field",
            "score",
            &office,
            "--params",
            &lf,
            "--scan",
            &scan,
            "--poses",
            &poses,
        ]),
        "scan.json",
    );
    assert_bad_input(
        &run(&[
            "beam", "score", &office, "--params", &good, "--scan", &scan, "--poses", &poses,
        ]),
        "scan.json",
    );
    for bad in ["0", "-2"] {
        assert_bad_input(
            &run(&[
                "beam",
                "score",
                &office,
                "--params",
                &good,
                "--scan",
                &scan,
                "--poses",
                &poses,
                "--beam-step",
                bad,
            ]),
            "--beam-step",
        );
    }
}

/// A one-landmark map at (-2, 3) and landmark sensor parameters, in a fresh folder.
fn landmark_files(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = tmp(name);
    let lm = dir.join("lm.json");
    std::fs::write(
        &lm,
        r#"{"landmarks": [{"id": 1, "x": -2, "y": 3, "signature": 0.5}]}"#,
    )
    .unwrap();
    let p = dir.join("p.json");
    std::fs::write(
        &p,
        r#"{"sigma_range": 0.1, "sigma_bearing": 0.05, "sigma_signature": 0.1}"#,
    )
    .unwrap();
    (lm, p)
}

#[test]
fn landmark_sampling_refuses_a_range_that_cannot_be_measured() {
    let (lm, p) = landmark_files("sample-pose");
    for r in ["0", "-1.5"] {
        let m = format!("{r},0.1,0.5");
        let out = run(&[
            "features",
            "sample-pose",
            "--landmarks",
            lm.to_str().unwrap(),
            "--measurement",
            &m,
            "--landmark",
            "1",
            "--params",
            p.to_str().unwrap(),
            "--count",
            "5",
        ]);
        assert_bad_input(&out, "--measurement");
    }
}

#[test]
fn negative_numbers_are_values_of_every_flag() {
    let (lm, p) = landmark_files("negatives");
    let dir = lm.parent().unwrap().to_path_buf();
    let z = dir.join("z.json");
    std::fs::write(&z, r#"[{"range": 3.0, "bearing": -0.5, "signature": 0.5}]"#).unwrap();
    // The inputs both landmark commands share, with a negative pose.
    let inputs = [
        "--landmarks",
        lm.to_str().unwrap(),
        "--measurements",
        z.to_str().unwrap(),
        "--pose",
        "-2.5,0.2,-0.1",
        "--params",
        p.to_str().unwrap(),
        "--json",
    ];
    for (command, extra) in [
        ("likelihood", ["--correspondences", "1"]),
        ("associate", ["--pose-cov", "0.01,0,0,0,0.01,0,0,0,0.001"]),
    ] {
        let mut args = vec!["features", command];
        args.extend(inputs);
        args.extend(extra);
        json_of(&run(&args));
    }
}

#[test]
fn messages_name_their_input() {
    let dir = tmp("messages");
    let empty = dir.join("empty_pairs.json");
    std::fs::write(&empty, "[]").unwrap();
    assert_bad_input(
        &run(&[
            "beam",
            "learn",
            "--pairs",
            empty.to_str().unwrap(),
            "--max-range",
            "10",
        ]),
        "empty_pairs.json: learning needs at least 20",
    );
    let afile = dir.join("afile");
    std::fs::write(&afile, "x").unwrap();
    assert_bad_input(
        &run(&["demo", "--out", afile.to_str().unwrap()]),
        "is a file",
    );
    // A YAML whose image is a folder.
    std::fs::create_dir(dir.join("img.pgm")).unwrap();
    let yaml = dir.join("m.yaml");
    std::fs::write(&yaml, "image: img.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    assert_bad_input(
        &run(&["map", "info", yaml.to_str().unwrap()]),
        "is a folder",
    );
}

#[test]
fn a_reading_equal_to_max_range_is_the_max_range_event_however_given() {
    let dir = tmp("max-equal");
    let params = dir.join("b.json");
    std::fs::write(
        &params,
        r#"{"z_hit": 0.8, "z_short": 0.1, "z_max": 0.05, "z_rand": 0.05, "sigma_hit": 0.1, "lambda_short": 1, "max_range": 10.708043330233867}"#,
    )
    .unwrap();
    let v = json_of(&run(&[
        "beam",
        "density",
        "--params",
        params.to_str().unwrap(),
        "--z-star",
        "5",
        "--z",
        "10.708043330233867",
        "--json",
    ]));
    assert_eq!(v["max"][0].as_f64(), Some(0.05), "{v}");
    assert_eq!(v["rand"][0].as_f64(), Some(0.0), "{v}");
}
