//! `sensor-models beam density | score | sample | learn`: the fixture, agreement with the
//! library, and the bad-input contract.

use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::core::JsonDocument;
use sensor_models::maps::{Pose2, office, save_map};
use sensor_models::raycast::{BeamSelection, CasterKind, CasterOptions, RangeScan, build_caster};
use serde_json::Value;

mod common;
use common::{assert_bad_input, json_of, root, run, tmp};

#[test]
fn density_matches_its_fixture_and_draws_a_plot() {
    let dir = tmp("density");
    let params = root().join("fixtures/beam_params.json");
    let svg = dir.join("beam.svg");
    let got = json_of(&run(&[
        "beam",
        "density",
        "--params",
        params.to_str().unwrap(),
        "--z-star",
        "6",
        "--z",
        "0:10:21",
        "--plot",
        svg.to_str().unwrap(),
        "--json",
    ]));
    let want: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("fixtures/beam_density.json")).unwrap(),
    )
    .unwrap();
    for key in ["density", "hit", "short", "max", "rand"] {
        let (g, w) = (got[key].as_array().unwrap(), want[key].as_array().unwrap());
        assert_eq!(g.len(), 21);
        for (a, b) in g.iter().zip(w) {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                "{key}: {a} vs {b}"
            );
        }
    }
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("mixture"));
}

#[test]
fn score_sample_and_learn_agree_with_the_library() {
    let dir = tmp("score");
    let map = office();
    let map_path = dir.join("office.json");
    save_map(&map.grid, &map_path).unwrap();
    let params_path = root().join("fixtures/beam_params.json");
    let params = BeamParams::read(&params_path).unwrap();
    // A geometry to sample with: 90 beams over the full circle.
    let geometry_scan = dir.join("geometry.json");
    std::fs::write(
        &geometry_scan,
        format!(
            r#"{{"angle_min": -3.14159, "angle_increment": {}, "range_min": 0.05, "range_max": 10.0, "ranges": [{}]}}"#,
            std::f64::consts::TAU / 90.0,
            vec!["1.0"; 90].join(", ")
        ),
    )
    .unwrap();
    let out = run(&[
        "beam",
        "sample",
        map_path.to_str().unwrap(),
        "--params",
        params_path.to_str().unwrap(),
        "--scan",
        geometry_scan.to_str().unwrap(),
        "--pose",
        "6.5,7.5,0.2",
        "--seed",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sampled = RangeScan::from_json_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert_eq!(sampled.geometry().beam_count(), 90);
    let scan_path = dir.join("sampled.json");
    std::fs::write(&scan_path, sampled.to_json_string()).unwrap();
    let poses_path = dir.join("poses.json");
    std::fs::write(&poses_path, "[[6.5, 7.5, 0.2], [6.9, 7.3, 0.3]]").unwrap();
    let v = json_of(&run(&[
        "beam",
        "score",
        map_path.to_str().unwrap(),
        "--params",
        params_path.to_str().unwrap(),
        "--scan",
        scan_path.to_str().unwrap(),
        "--poses",
        poses_path.to_str().unwrap(),
        "--method",
        "pcddt",
        "--json",
    ]));
    let got: Vec<f64> = serde_json::from_value(v["log_likelihoods"].clone()).unwrap();
    let caster = build_caster(
        CasterKind::PrunedCddt,
        &map.grid,
        10.0,
        CasterOptions::default(),
    )
    .unwrap();
    let scorer = BeamScorer::new(BeamModel::new(params).unwrap(), Evaluation::Direct);
    let beams = BeamSelection::All.indices(90);
    for (p, g) in [Pose2::new(6.5, 7.5, 0.2), Pose2::new(6.9, 7.3, 0.3)]
        .iter()
        .zip(&got)
    {
        let want = scorer.scan_log_likelihood(caster.as_ref(), &sampled, &beams, p);
        assert!(
            (want - g).abs() < 1e-9 * want.abs().max(1.0),
            "{want} vs {g}"
        );
    }
    assert!(got[0] > got[1]);
    // Learn from pairs sampled by the library.
    let model = BeamModel::new(params).unwrap();
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(4);
    let pairs: Vec<[f64; 2]> = (0..20_000)
        .map(|i| {
            let zs = 0.5 + 9.0 * (i as f64 / 20_000.0);
            [model.sample(zs, &mut rng), zs]
        })
        .collect();
    let pairs_path = dir.join("pairs.json");
    std::fs::write(&pairs_path, serde_json::to_string(&pairs).unwrap()).unwrap();
    let learned = json_of(&run(&[
        "beam",
        "learn",
        "--pairs",
        pairs_path.to_str().unwrap(),
        "--max-range",
        "10",
        "--json",
    ]));
    assert!(
        (learned["z_hit"].as_f64().unwrap() - params.z_hit).abs() < 0.03,
        "{learned}"
    );
    // Bad input.
    assert_bad_input(
        &run(&["beam", "learn", "--pairs", pairs_path.to_str().unwrap()]),
        "--max-range",
    );
    assert_bad_input(
        &run(&[
            "beam",
            "density",
            "--params",
            params_path.to_str().unwrap(),
            "--z-star",
            "6",
            "--z",
            "1,x",
        ]),
        "--z",
    );
    assert_bad_input(
        &run(&[
            "beam",
            "sample",
            map_path.to_str().unwrap(),
            "--params",
            params_path.to_str().unwrap(),
            "--scan",
            geometry_scan.to_str().unwrap(),
            "--pose",
            "1,2",
        ]),
        "--pose",
    );
    let bad_params = dir.join("bad.json");
    std::fs::write(&bad_params, r#"{"z_hit": 0.5, "z_short": 0.05, "z_max": 0.05, "z_rand": 0.5, "sigma_hit": 0.2, "lambda_short": 0.1, "max_range": 12}"#).unwrap();
    assert_bad_input(
        &run(&[
            "beam",
            "density",
            "--params",
            bad_params.to_str().unwrap(),
            "--z-star",
            "6",
            "--z",
            "1",
        ]),
        "sum to 1.1",
    );
}

#[test]
fn learning_from_a_log_explains_readings_from_perturbed_poses_when_asked() {
    let dir = tmp("beam-learn-log");
    let map = office();
    let map_path = dir.join("office.yaml");
    sensor_models::maps::save_map(&map.grid, &map_path).unwrap();
    let log = dir.join("sim.log");
    std::fs::write(&log, common::simulated_log()).unwrap();
    let learn = |extra: &[&str]| {
        let mut args = vec![
            "beam",
            "learn",
            "--map",
            map_path.to_str().unwrap(),
            "--carmen",
            log.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        json_of(&run(&args))
    };
    // The log's ranges carry 1 cm of noise: at the logged poses EM finds about that.
    let plain = learn(&[]);
    let sigma = plain["sigma_hit"].as_f64().unwrap();
    assert!(sigma < 0.03, "{plain}");
    // From poses 0.1 m off per axis a reading's error is the offset along the wall's normal
    // (a Gaussian of 0.1 m) divided by the cosine of the beam's incidence: EM's sigma_hit
    // widens to 0.1 m or more (80 draws: a wide band).
    let smoothed = learn(&["--pose-noise", "0.1,0", "--pose-seed", "2"]);
    let wide = smoothed["sigma_hit"].as_f64().unwrap();
    assert!((0.07..0.3).contains(&wide), "{smoothed}");
    // Rays that stop at unknown cells give the same answer in a map with none on the paths.
    let occupied = learn(&["--unknown", "occupied"]);
    assert!(
        (occupied["sigma_hit"].as_f64().unwrap() - sigma).abs() < 0.01,
        "{occupied}"
    );
}
