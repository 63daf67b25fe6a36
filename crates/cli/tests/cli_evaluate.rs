//! `map build` and `evaluate` on a CARMEN log the test writes itself: a simulated robot in the
//! built-in office map.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use sensor_models::maps::{CellState, DistanceField, LoadOptions, Pose2, load_map, office};
use sensor_models::raycast::{
    BeamSelection, CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout,
};

mod common;
use common::{assert_bad_input, json_of, run, tmp};

/// FLASER lines of 180 beams (CARMEN's -pi/2 + i pi/180) along a path through the corridor and
/// two rooms, ranges from the exact caster plus 1 cm noise, no-returns as 81.83.
fn simulated_log() -> String {
    let map = office();
    let caster = ExactCaster::new(&map.grid, 30.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: std::f64::consts::PI / 180.0,
        beam_count: 180,
        range_min: 0.0,
        range_max: 30.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(6);
    let noise = Normal::new(0.0, 0.01).unwrap();
    let mut path = Vec::new();
    for i in 0..60 {
        path.push(Pose2::new(1.0 + 0.3 * i as f64, 7.5, 0.1 * i as f64));
    }
    for i in 0..20 {
        path.push(Pose2::new(
            10.0 + 0.05 * i as f64,
            9.0 + 0.2 * i as f64,
            1.0 + 0.3 * i as f64,
        ));
    }
    let mut log = String::from("# simulated\nPARAM robot_frontlaser_offset 0.0 nohost 0\n");
    for (i, p) in path.iter().enumerate() {
        let mut ranges = vec![0.0f32; 180];
        caster.expected_scan(p, &geometry, &BeamSelection::All.indices(180), &mut ranges);
        let text: Vec<String> = ranges
            .iter()
            .map(|&r| {
                if r >= 30.0 {
                    "81.83".to_string()
                } else {
                    format!("{:.3}", f64::from(r) + noise.sample(&mut rng))
                }
            })
            .collect();
        log.push_str(&format!(
            "FLASER 180 {} {} {} {} {} {} {} {} host {}\n",
            text.join(" "),
            p.x,
            p.y,
            p.theta,
            p.x,
            p.y,
            p.theta,
            i,
            i
        ));
    }
    log
}

#[test]
fn map_build_reproduces_the_walls_and_evaluate_discriminates() {
    let dir = tmp("evaluate");
    let log = dir.join("sim.log");
    std::fs::write(&log, simulated_log()).unwrap();
    let built = dir.join("built.yaml");
    json_of(&run(&[
        "map",
        "build",
        "--carmen",
        log.to_str().unwrap(),
        "--resolution",
        "0.05",
        "--scans",
        "even",
        "--max-range",
        "30",
        "--out",
        built.to_str().unwrap(),
        "--json",
    ]));
    let grid = load_map(&built, LoadOptions::default()).unwrap();
    let truth = office();
    let field = DistanceField::new(&truth.grid);
    let g = grid.geometry();
    let (mut occupied, mut near_wall) = (0, 0);
    for row in 0..g.height() {
        for col in 0..g.width() {
            if grid.state(col, row) == CellState::Occupied {
                occupied += 1;
                let [x, y] = g.cell_center(col, row);
                if field.at_world(x, y).is_some_and(|d| d <= 0.08) {
                    near_wall += 1;
                }
            }
        }
    }
    assert!(occupied > 500, "{occupied} occupied cells");
    let precision = near_wall as f64 / occupied as f64;
    assert!(
        precision > 0.95,
        "{near_wall} of {occupied} occupied cells are within 8 cm of a true obstacle"
    );
    let v = json_of(&run(&[
        "evaluate",
        "--map",
        built.to_str().unwrap(),
        "--carmen",
        log.to_str().unwrap(),
        "--scans",
        "odd",
        "--every",
        "2",
        "--max-range",
        "30",
        "--json",
    ]));
    for m in v["models"].as_array().unwrap() {
        let name = m["model"].as_str().unwrap();
        let d = &m["discrimination"];
        // The beam model: near 100%. The likelihood field under the book's rule scores an
        // endpoint in unknown space at 1 / max_range, above a missed wall, so a pose pushed into
        // the half-built map's unknown space sometimes wins: a lower bar.
        let bar = match name {
            "beam (dda)" => 0.98,
            "likelihood field (book)" => 0.9,
            _ => continue,
        };
        assert!(d["1 m, 15 deg"].as_f64().unwrap() > bar, "{name}: {d}");
        assert!(
            d["0.3 m, 5 deg"].as_f64().unwrap() > bar - 0.02,
            "{name}: {d}"
        );
        assert!(
            m["localization"]["median_position_error"].as_f64().unwrap() <= 0.15,
            "{name}: {m}"
        );
        // The learned parameters are judged the same way, side by side.
        let dl = &m["discrimination_learned"];
        assert!(
            dl["1 m, 15 deg"].as_f64().unwrap() > bar - 0.05,
            "{name}: {dl}"
        );
        assert!(
            m["localization_learned"]["median_position_error"]
                .as_f64()
                .unwrap()
                <= 0.2
        );
    }
    // --methods picks the casters; a lookup table over its budget is left out, not an error.
    let v = json_of(&run(&[
        "evaluate",
        "--map",
        built.to_str().unwrap(),
        "--carmen",
        log.to_str().unwrap(),
        "--every",
        "4",
        "--max-range",
        "30",
        "--methods",
        "pcddt,lut",
        "--lut-budget-mib",
        "0",
        "--json",
    ]));
    let names: Vec<&str> = v["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["model"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"beam (pcddt)") && !names.iter().any(|n| n.contains("lut")),
        "{names:?}"
    );
    assert!(!names.contains(&"beam (dda)"), "{names:?}");
    // A bad line names its number.
    let bad = dir.join("bad.log");
    std::fs::write(&bad, "PARAM a b\nFLASER 2 1.0\n").unwrap();
    assert_bad_input(
        &run(&[
            "map",
            "build",
            "--carmen",
            bad.to_str().unwrap(),
            "--resolution",
            "0.05",
            "--out",
            dir.join("x.yaml").to_str().unwrap(),
        ]),
        "bad.log:2:",
    );
}
