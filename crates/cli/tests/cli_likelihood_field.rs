//! `sensor-models likelihood-field score | learn`: equal to the library, learn from a CARMEN log
//! the test writes, bad input exits 2 with one line.

use sensor_models::core::JsonDocument;
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::maps::{Pose2, office, save_map};
use sensor_models::raycast::{
    BeamSelection, CasterOptions, ExactCaster, RangeCaster, RangeScan, ScanGeometry, ScanLayout,
};

mod common;
use common::{assert_bad_input, json_of, run, tmp};

fn simulated(truth: &Pose2) -> RangeScan {
    let map = office();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -1.5,
        angle_increment: 0.05,
        beam_count: 61,
        range_min: 0.05,
        range_max: 8.0,
        sensor_pose: Pose2::new(0.1, 0.0, 0.0),
    })
    .unwrap();
    let caster = ExactCaster::new(&map.grid, 8.0, CasterOptions::default()).unwrap();
    let beams = BeamSelection::All.indices(61);
    let mut ranges = vec![0.0; 61];
    caster.expected_scan(truth, &geometry, &beams, &mut ranges);
    RangeScan::new(geometry, ranges).unwrap()
}

#[test]
fn score_equals_the_library_and_learn_reads_a_log() {
    let dir = tmp("score");
    let map = office();
    let map_path = dir.join("office.yaml");
    save_map(&map.grid, &map_path).unwrap();
    let truth = Pose2::new(6.5, 7.5, 0.2);
    let scan = simulated(&truth);
    let scan_path = dir.join("scan.json");
    std::fs::write(&scan_path, scan.to_json_string()).unwrap();
    let params = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.1,
        max_range: 8.0,
        distance_cap: None,
    };
    let params_path = dir.join("params.json");
    std::fs::write(&params_path, params.to_json_string()).unwrap();
    let poses_path = dir.join("poses.json");
    std::fs::write(&poses_path, "[[6.5, 7.5, 0.2], [6.7, 7.4, 0.25]]").unwrap();
    let files = [&map_path, &params_path, &scan_path, &poses_path].map(|p| p.to_str().unwrap());
    let score = |extra: &[&str]| {
        let [m, params, scan, poses] = files;
        let mut args = vec![
            "likelihood-field",
            "score",
            m,
            "--params",
            params,
            "--scan",
            scan,
            "--poses",
            poses,
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let v = json_of(&score(&["--beam-step", "2", "--json"]));
    let got: Vec<f64> = serde_json::from_value(v["log_likelihoods"].clone()).unwrap();
    let field = LikelihoodField::new(&map.grid, params, FieldOptions::default()).unwrap();
    let reread = RangeScan::from_json_str(&scan.to_json_string()).unwrap();
    let beams = BeamSelection::Every(2).indices(61);
    for (p, g) in [truth, Pose2::new(6.7, 7.4, 0.25)].iter().zip(&got) {
        let want = field.scan_log_likelihood(&reread, &beams, p);
        assert!(
            (want - g).abs() < 1e-9 * want.abs().max(1.0),
            "{want} vs {g}"
        );
    }
    assert!(got[0] > got[1]);
    for mode in ["amcl-unknown", "amcl", "amcl-prob"] {
        json_of(&score(&["--mode", mode, "--json"]));
    }
    // A CARMEN log of simulated scans along the corridor.
    let mut log = String::from("PARAM robot_frontlaser_offset 0.0 nohost 0\n");
    for i in 0..20 {
        let pose = Pose2::new(3.0 + 0.5 * i as f64, 7.5, 0.05 * i as f64);
        let geometry = ScanGeometry::new(ScanLayout {
            angle_min: -std::f64::consts::FRAC_PI_2,
            angle_increment: std::f64::consts::PI / 180.0,
            beam_count: 180,
            range_min: 0.0,
            range_max: 30.0,
            sensor_pose: Pose2::IDENTITY,
        })
        .unwrap();
        let caster = ExactCaster::new(&map.grid, 30.0, CasterOptions::default()).unwrap();
        let mut ranges = vec![0.0; 180];
        caster.expected_scan(
            &pose,
            &geometry,
            &BeamSelection::All.indices(180),
            &mut ranges,
        );
        let rs: Vec<String> = ranges.iter().map(|r| format!("{r:.3}")).collect();
        log.push_str(&format!(
            "FLASER 180 {} {} {} {} {} {} {} {} host {}\n",
            rs.join(" "),
            pose.x,
            pose.y,
            pose.theta,
            pose.x,
            pose.y,
            pose.theta,
            i,
            i
        ));
    }
    let log_path = dir.join("sim.log");
    std::fs::write(&log_path, log).unwrap();
    let learn = |log: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "likelihood-field",
            "learn",
            "--map",
            files[0],
            "--carmen",
            log.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let out = learn(&log_path, &["--max-range", "30", "--json"]);
    json_of(&out);
    let learned =
        LikelihoodFieldParams::from_json_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    // Perfect scans: nearly every endpoint is a hit, within a cell of a wall.
    assert!(
        learned.z_hit > 0.95 && learned.sigma_hit < 0.05,
        "{learned:?}"
    );
    // Learned from poses off by 0.1 m per axis (Pfaff et al.'s smoothed model): an endpoint's
    // distance to its wall is then the pose's offset along the wall's normal, a Gaussian of
    // 0.1 m, so sigma_hit comes out near 0.1 (20 draws of the offset: a wide band).
    let out = learn(
        &log_path,
        &["--max-range", "30", "--pose-noise", "0.1,0", "--json"],
    );
    let smoothed =
        LikelihoodFieldParams::from_json_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert!(
        (0.06..0.14).contains(&smoothed.sigma_hit),
        "{smoothed:?} (without pose noise {learned:?})"
    );
    let out = learn(&log_path, &["--pose-noise", "-0.1,0"]);
    assert_bad_input(&out, "--pose-noise");
    // A bad log line: exit 2 with the line number.
    let bad_log = dir.join("bad.log");
    std::fs::write(&bad_log, "ODOM 0 0 0\nFLASER 3 1 2\n").unwrap();
    assert_bad_input(&learn(&bad_log, &[]), "bad.log:2:");
    // Bad parameters: exit 2 naming the field.
    std::fs::write(
        &params_path,
        r#"{"z_hit": 0.9, "z_rand": 0.1, "sigma_hit": -1, "max_range": 8}"#,
    )
    .unwrap();
    let out = score(&[]);
    assert_bad_input(&out, "params.json");
    assert!(String::from_utf8_lossy(&out.stderr).contains("sigma_hit"));
}
