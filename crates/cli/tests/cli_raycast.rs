//! `sensor-models raycast`: the CLI's ranges equal the library's, for every method; bad input
//! exits 2 with one line.

use sensor_models::maps::{Pose2, office, save_map};
use sensor_models::raycast::{CasterKind, CasterOptions, build_caster};

mod common;
use common::{assert_bad_input, json_of, run, tmp};

#[test]
fn ranges_equal_the_library() {
    let dir = tmp("ranges");
    let map = office();
    let map_path = dir.join("office.json");
    save_map(&map.grid, &map_path).unwrap();
    let poses = [
        Pose2::new(6.5, 7.5, 0.0),
        Pose2::new(6.5, 7.5, 1.9),
        Pose2::new(2.0, 3.0, -2.5),
        Pose2::new(17.0, 12.0, 0.7),
        Pose2::new(-3.0, 1.0, 0.0),
    ];
    let q = dir.join("q.json");
    let text = serde_json::to_string(
        &poses
            .iter()
            .map(|p| [p.x, p.y, p.theta])
            .collect::<Vec<_>>(),
    )
    .unwrap();
    std::fs::write(&q, text).unwrap();
    for kind in CasterKind::ALL {
        for unknown in ["free", "occupied"] {
            let out = run(&[
                "raycast",
                map_path.to_str().unwrap(),
                "--method",
                kind.name(),
                "--max-range",
                "12",
                "--queries",
                q.to_str().unwrap(),
                "--unknown",
                unknown,
                "--json",
            ]);
            let v = json_of(&out);
            let got: Vec<f32> = serde_json::from_value(v["ranges"].clone()).unwrap();
            let options = CasterOptions::default().with_unknown(if unknown == "free" {
                sensor_models::raycast::UnknownCells::Free
            } else {
                sensor_models::raycast::UnknownCells::Occupied
            });
            let caster = build_caster(kind, &map.grid, 12.0, options).unwrap();
            for (p, g) in poses.iter().zip(&got) {
                assert_eq!(caster.cast(p), *g, "{kind} {unknown} {p:?}");
            }
            assert_eq!(got[4], 12.0, "off the map");
        }
    }
}

#[test]
fn bad_raycast_input() {
    let dir = tmp("bad");
    let map_path = dir.join("office.json");
    save_map(&office().grid, &map_path).unwrap();
    let q = dir.join("q.json");
    std::fs::write(&q, "[[1, 2, 0]]").unwrap();
    let m = map_path.to_str().unwrap();
    let qs = q.to_str().unwrap();
    for (args, needle) in [
        (
            vec![
                "raycast",
                m,
                "--method",
                "dda",
                "--max-range",
                "-1",
                "--queries",
                qs,
            ],
            "--max-range",
        ),
        (
            vec![
                "raycast",
                m,
                "--method",
                "dda",
                "--max-range",
                "5000",
                "--queries",
                qs,
            ],
            "--max-range",
        ),
        (
            vec![
                "raycast",
                m,
                "--method",
                "dda",
                "--max-range",
                "1e30",
                "--queries",
                qs,
            ],
            "--max-range: `max_range` = 1000000000000000000000000000000",
        ),
        (
            vec![
                "raycast",
                m,
                "--method",
                "lut",
                "--max-range",
                "10",
                "--queries",
                qs,
                "--lut-budget-mib",
                "1",
            ],
            "budget",
        ),
        (
            vec![
                "raycast",
                m,
                "--method",
                "cddt",
                "--max-range",
                "10",
                "--queries",
                qs,
                "--heading-bins",
                "7",
            ],
            "--heading-bins",
        ),
        (
            vec![
                "raycast",
                m,
                "--method",
                "dda",
                "--max-range",
                "10",
                "--queries",
                "/nonexistent.json",
            ],
            "/nonexistent.json",
        ),
    ] {
        assert_bad_input(&run(&args), needle);
    }
    let out = run(&[
        "raycast",
        m,
        "--method",
        "warp",
        "--max-range",
        "10",
        "--queries",
        qs,
    ]);
    assert_eq!(out.status.code(), Some(2));
}
