//! `sensor-models features likelihood | associate | sample-pose` against the library.

use rand::SeedableRng;
use sensor_models::features::{FeatureModel, LandmarkParams, Measurement};
use sensor_models::maps::{Pose2, office};

mod common;
use common::{assert_bad_input, json_of, run, tmp};

#[test]
fn likelihood_associate_and_sample_pose() {
    let dir = tmp("features");
    let pillars = office().pillars;
    let lm = dir.join("pillars.json");
    pillars.write(&lm).unwrap();
    let params = LandmarkParams {
        sigma_range: 0.05,
        sigma_bearing: 0.02,
        sigma_signature: 0.02,
    };
    let params_path = dir.join("params.json");
    std::fs::write(&params_path, serde_json::to_string(&params).unwrap()).unwrap();
    let model = FeatureModel::new(params, Pose2::IDENTITY).unwrap();
    let truth = Pose2::new(6.5, 7.5, 0.3);
    let mut rng = rand::rngs::StdRng::seed_from_u64(2);
    let seen = model.sample_measurements(&pillars, &truth, std::f64::consts::TAU, 9.0, &mut rng);
    assert!(seen.len() >= 3);
    let z: Vec<Measurement> = seen.iter().map(|(_, z)| *z).collect();
    let z_path = dir.join("z.json");
    std::fs::write(&z_path, serde_json::to_string(&z).unwrap()).unwrap();
    let ids: Vec<String> = seen.iter().map(|(id, _)| id.to_string()).collect();
    let files = [&lm, &z_path, &params_path].map(|p| p.to_str().unwrap().to_string());
    let v = json_of(&run(&[
        "features",
        "likelihood",
        "--landmarks",
        &files[0],
        "--measurements",
        &files[1],
        "--pose",
        "6.5,7.5,0.3",
        "--params",
        &files[2],
        "--correspondences",
        &ids.join(","),
        "--json",
    ]));
    let want: f64 = seen
        .iter()
        .map(|(id, z)| model.log_likelihood(z, &truth, pillars.get(*id).unwrap()))
        .sum();
    assert!((v["log_likelihood"].as_f64().unwrap() - want).abs() < 1e-9 * want.abs().max(1.0));
    let associate = |extra: &[&str]| {
        let head = [
            "features",
            "associate",
            "--landmarks",
            &files[0],
            "--measurements",
            &files[1],
            "--pose",
            "6.6,7.4,0.32",
            "--params",
            &files[2],
        ];
        run(&[&head[..], extra].concat())
    };
    for method in [
        "ml",
        "nn",
        "gnn",
        "jcbb",
        "jcbb --joint-test linear",
        "jcbb --gate 0.99 --joint-gate 0.99",
    ] {
        let mut words = method.split(' ');
        let method = words.next().unwrap();
        let extra: Vec<&str> = words.collect();
        let head = [
            "--method",
            method,
            "--pose-cov",
            "0.01,0,0,0,0.01,0,0,0,0.001",
            "--json",
        ];
        let v = json_of(&associate(&[&head[..], &extra].concat()));
        let got: Vec<Option<u32>> = serde_json::from_value(v["correspondences"].clone()).unwrap();
        let truth_ids: Vec<Option<u32>> = seen.iter().map(|(id, _)| Some(*id)).collect();
        assert_eq!(got, truth_ids, "{method}");
    }
    for (flag, value) in [("--gate", "1.5"), ("--joint-gate", "0")] {
        assert_bad_input(&associate(&[flag, value]), flag);
    }
    let v = json_of(&run(&[
        "features",
        "sample-pose",
        "--landmarks",
        &files[0],
        "--measurement",
        "2.0,0.5,0.3",
        "--landmark",
        "1",
        "--params",
        &files[2],
        "--count",
        "50",
        "--seed",
        "1",
    ]));
    let poses: Vec<[f64; 3]> = serde_json::from_value(v["poses"].clone()).unwrap();
    assert_eq!(poses.len(), 50);
    let m = pillars.get(1).unwrap();
    for p in poses {
        let r = (p[0] - m.x).hypot(p[1] - m.y);
        assert!((r - 2.0).abs() < 0.3, "{r}");
    }
    assert_bad_input(
        &run(&[
            "features",
            "associate",
            "--landmarks",
            &files[0],
            "--measurements",
            &files[1],
            "--pose",
            "1,2,0",
            "--params",
            &files[2],
            "--pose-cov",
            "1,2,3",
        ]),
        "--pose-cov",
    );
    assert_bad_input(
        &run(&[
            "features",
            "sample-pose",
            "--landmarks",
            &files[0],
            "--measurement",
            "2,0.5,0.3",
            "--landmark",
            "99",
            "--params",
            &files[2],
        ]),
        "landmark 99",
    );
    let bad = dir.join("bad_params.json");
    std::fs::write(
        &bad,
        r#"{"sigma_range": 0, "sigma_bearing": 0.1, "sigma_signature": 0.1}"#,
    )
    .unwrap();
    assert_bad_input(
        &run(&[
            "features",
            "associate",
            "--landmarks",
            &files[0],
            "--measurements",
            &files[1],
            "--pose",
            "1,2,0",
            "--params",
            bad.to_str().unwrap(),
        ]),
        "sigma_range",
    );
}

#[test]
fn extract_finds_the_corridor_pillars() {
    use sensor_models::raycast::{
        BeamSelection, CasterOptions, ExactCaster, RangeCaster, RangeScan, ScanGeometry, ScanLayout,
    };
    let dir = tmp("extract");
    let map = office();
    let caster = ExactCaster::new(&map.grid, 12.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 1440.0,
        beam_count: 1440,
        range_min: 0.05,
        range_max: 12.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let mut ranges = vec![0.0f32; 1440];
    let pose = Pose2::new(6.5, 7.5, 0.0);
    caster.expected_scan(
        &pose,
        &geometry,
        &BeamSelection::All.indices(1440),
        &mut ranges,
    );
    let scan_path = dir.join("scan.json");
    std::fs::write(
        &scan_path,
        RangeScan::new(geometry, ranges).unwrap().to_json_string(),
    )
    .unwrap();
    let v = json_of(&run(&[
        "features",
        "extract",
        "--scan",
        scan_path.to_str().unwrap(),
        "--json",
    ]));
    let found = v["landmarks"].as_array().unwrap();
    for (px, py) in [(4.0, 7.5), (9.0, 7.5)] {
        assert!(
            found.iter().any(|c| {
                let (r, b) = (c["range"].as_f64().unwrap(), c["bearing"].as_f64().unwrap());
                let [x, y] = pose.transform_point([r * b.cos(), r * b.sin()]);
                (x - px).hypot(y - py) < 0.08
            }),
            "({px}, {py}) in {v}"
        );
    }
    assert!(!v["lines"].as_array().unwrap().is_empty());
}

/// The demo's own scan (360 beams, 10 cm of noise, 20% failed readings): both corridor pillars
/// in view, 2.2 and 2.8 m away, are found, and nothing else is reported.
#[test]
fn extract_finds_the_pillars_in_the_demo_scan() {
    let dir = tmp("extract-demo");
    let demo = dir.join("demo");
    run(&["demo", "--out", demo.to_str().unwrap()]);
    let v = json_of(&run(&[
        "features",
        "extract",
        "--scan",
        demo.join("scan.json").to_str().unwrap(),
        "--sigma-range",
        "0.1",
        "--json",
    ]));
    // The demo's true pose.
    let pose = Pose2::new(6.2, 7.3, 0.6);
    let found: Vec<[f64; 2]> = v["landmarks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let (r, b) = (c["range"].as_f64().unwrap(), c["bearing"].as_f64().unwrap());
            pose.transform_point([r * b.cos(), r * b.sin()])
        })
        .collect();
    assert_eq!(found.len(), 2, "{v}");
    for (px, py) in [(4.0, 7.5), (9.0, 7.5)] {
        assert!(
            found.iter().any(|[x, y]| (x - px).hypot(y - py) < 0.15),
            "({px}, {py}) in {found:?}"
        );
    }
}
