//! The upstream map_server tests' expected grids, on the real files in `shared/data/maps/ros/`
//! (skipped when the shared data is not beside the repository).

use std::path::PathBuf;

use sensor_models_maps::{LoadOptions, grid_from_image, parse_map_yaml, read_ros_map};

fn ros_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/maps/ros");
    d.is_dir().then_some(d)
}

fn rows(spec: &[(usize, Vec<i8>)]) -> Vec<i8> {
    spec.iter()
        .flat_map(|(n, row)| std::iter::repeat_n(row.clone(), *n).flatten())
        .collect()
}

#[test]
fn testmap_png_pgm_bmp() {
    let Some(dir) = ros_dir() else { return };
    let mut zero_row = vec![0i8; 10];
    zero_row[0] = 100;
    let expect = rows(&[
        (1, vec![0; 10]),
        (2, vec![100, 100, 100, 100, 0, 0, 100, 100, 100, 0]),
        (2, zero_row.clone()),
        (4, vec![100, 0, 0, 0, 0, 0, 100, 100, 0, 0]),
        (1, zero_row),
    ]);
    let yaml_dir = dir.join("nav2_map_server_test");
    for image in ["testmap.png", "testmap.pgm", "testmap.bmp"] {
        // The same YAML with the image swapped: parse it as if it sat beside the images.
        let text = std::fs::read_to_string(yaml_dir.join("testmap.yaml"))
            .unwrap()
            .replace("testmap.png", image);
        let meta = parse_map_yaml(&text, &yaml_dir.join("testmap.yaml")).unwrap();
        let img = image::open(&meta.image).unwrap();
        let grid = grid_from_image(&img, &meta, &meta.image, LoadOptions::default()).unwrap();
        assert_eq!(grid.data(), expect.as_slice(), "{image}");
    }
    let grid = read_ros_map(yaml_dir.join("testmap.yaml"), LoadOptions::default()).unwrap();
    assert_eq!(grid.geometry().origin().theta, 1.0);
}

#[test]
fn testmap2_negate() {
    let Some(dir) = ros_dir() else { return };
    let full = vec![100i8; 12];
    let mut side = vec![0i8; 12];
    side[0] = 100;
    side[11] = 100;
    let mut ring = vec![100i8; 12];
    ring[1] = 0;
    ring[10] = 0;
    let mut inner = side.clone();
    inner[2] = 100;
    inner[9] = 100;
    let expect = rows(&[
        (1, full.clone()),
        (1, side.clone()),
        (1, ring),
        (1, inner.clone()),
        (5, side.clone()),
        (1, inner),
        (1, side),
        (1, full),
    ]);
    let grid = read_ros_map(
        dir.join("ros1_map_server_test/testmap2.yaml"),
        LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(grid.data(), expect.as_slice());
}
