//! `map build` and `evaluate` on a CARMEN log the test writes itself: a simulated robot in the
//! built-in office map.

use sensor_models::maps::{CellState, DistanceField, LoadOptions, load_map, office};

mod common;
use common::{assert_bad_input, json_of, run, simulated_log, tmp};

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
