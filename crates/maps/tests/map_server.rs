//! The map_server rules on small images that the tests write themselves, the round trips, and
//! every bad input named by the foundation issue.

use std::path::{Path, PathBuf};

use image::{GrayImage, ImageBuffer, Luma, RgbImage, Rgba, RgbaImage};
use sensor_models_maps::{
    CellState, GridGeometry, LoadOptions, MapError, OccupancyGrid, Pose2, load_map, parse_map_json,
    read_ros_map, save_map,
};

/// A fresh temporary folder per test.
fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sm-maps-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn yaml(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

fn map_yaml(image: &str, extra: &str) -> String {
    format!(
        "image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.1\n{extra}"
    )
}

/// 16 x 16 grey image holding each level 0..=255 once (ROS map_server's spectrum.png).
fn spectrum() -> GrayImage {
    GrayImage::from_fn(16, 16, |x, y| Luma([(y * 16 + x) as u8]))
}

fn counts(grid: &OccupancyGrid) -> (usize, usize, usize) {
    let c = grid.counts();
    (c.occupied, c.free, c.unknown)
}

#[test]
fn spectrum_trinary_scale_raw() {
    let dir = tmp("spectrum");
    spectrum().save(dir.join("spectrum.png")).unwrap();
    spectrum().save(dir.join("spectrum.pgm")).unwrap();
    for image in ["spectrum.png", "spectrum.pgm"] {
        let trinary = yaml(&dir, "t.yaml", &map_yaml(image, ""));
        let g = read_ros_map(&trinary, LoadOptions::default()).unwrap();
        assert_eq!(counts(&g), (90, 26, 140), "{image}");
        assert!(g.data().iter().all(|&v| v == 0 || v == 100 || v == -1));
    }
    let scale = yaml(&dir, "s.yaml", &map_yaml("spectrum.png", "mode: scale\n"));
    let g = read_ros_map(&scale, LoadOptions::default()).unwrap();
    let full = g.data().iter().filter(|&&v| v == 100).count();
    let zero = g.data().iter().filter(|&&v| v == 0).count();
    let between = g.data().iter().filter(|&&v| v > 0 && v < 100).count();
    // 90 above occupied_thresh, 26 below free_thresh; of the 140 in between, nav2's
    // rint(100 (p - free) / (occ - free)) gives 0 to the one nearest free_thresh (v = 229,
    // 0.36 -> 0) and 100 to none.
    assert_eq!((full, zero, between), (90, 27, 139));
    // Each in-between value is nav2's formula.
    for v in 90u8..=229 {
        let p = (255.0 - f64::from(v)) / 255.0;
        let expect = ((p - 0.1) / 0.55 * 100.0).round_ties_even() as i8;
        let (x, y) = (u32::from(v) % 16, u32::from(v) / 16);
        assert_eq!(g.get(x as usize, 15 - y as usize), expect, "grey {v}");
    }
    let raw = yaml(&dir, "r.yaml", &map_yaml("spectrum.png", "mode: raw\n"));
    let g = read_ros_map(&raw, LoadOptions::default()).unwrap();
    for v in 0..=255u32 {
        let cell = g.get((v % 16) as usize, 15 - (v / 16) as usize);
        let expect = if v <= 100 { v as i8 } else { -1 };
        assert_eq!(cell, expect, "raw {v}");
    }
}

#[test]
fn rows_flip_and_negate() {
    let dir = tmp("negate");
    // 3 x 2: top row black, bottom row white.
    let img = GrayImage::from_fn(3, 2, |_, y| Luma([if y == 0 { 0 } else { 255 }]));
    img.save(dir.join("m.pgm")).unwrap();
    let y = yaml(&dir, "m.yaml", &map_yaml("m.pgm", ""));
    let g = read_ros_map(&y, LoadOptions::default()).unwrap();
    // Image row 0 (top, black) is grid row 1 (the top row).
    assert_eq!(g.data(), &[0, 0, 0, 100, 100, 100]);
    let y = yaml(
        &dir,
        "n.yaml",
        &map_yaml("m.pgm", "").replace("negate: 0", "negate: 1"),
    );
    let g = read_ros_map(&y, LoadOptions::default()).unwrap();
    assert_eq!(g.data(), &[100, 100, 100, 0, 0, 0]);
}

#[test]
fn rgb_uses_the_mean_of_the_channels() {
    let dir = tmp("rgb");
    // Means: (255+255+0)/3 = 170 -> p = 0.333 unknown; (0,0,90)/3 = 30 -> p = 0.88 occupied;
    // (250, 240, 245) -> 245 -> p = 0.039 free.
    let img = RgbImage::from_vec(3, 1, vec![255, 255, 0, 0, 0, 90, 250, 240, 245]).unwrap();
    img.save(dir.join("c.png")).unwrap();
    img.save(dir.join("c.bmp")).unwrap();
    for name in ["c.png", "c.bmp"] {
        let y = yaml(&dir, "c.yaml", &map_yaml(name, ""));
        let g = read_ros_map(&y, LoadOptions::default()).unwrap();
        assert_eq!(g.data(), &[-1, 100, 0], "{name}");
    }
}

#[test]
fn scale_mode_treats_transparent_pixels_as_unknown() {
    let dir = tmp("alpha");
    // Grey 150 (p = 0.41, between the thresholds), opaque and half transparent; black transparent.
    let img = RgbaImage::from_fn(3, 1, |x, _| match x {
        0 => Rgba([150, 150, 150, 255]),
        1 => Rgba([150, 150, 150, 128]),
        _ => Rgba([0, 0, 0, 0]),
    });
    img.save(dir.join("a.png")).unwrap();
    let y = yaml(&dir, "a.yaml", &map_yaml("a.png", "mode: scale\n"));
    let g = read_ros_map(&y, LoadOptions::default()).unwrap();
    let p = 105.0 / 255.0;
    let expect = ((p - 0.1) / 0.55 * 100.0_f64).round() as i8;
    // Beyond the thresholds alpha is ignored, as in nav2.
    assert_eq!(g.data(), &[expect, -1, 100]);
    // Trinary ignores alpha.
    let y = yaml(&dir, "b.yaml", &map_yaml("a.png", ""));
    assert_eq!(
        read_ros_map(&y, LoadOptions::default()).unwrap().data(),
        &[-1, -1, 100]
    );
}

#[test]
fn sixteen_bit_pgm() {
    let dir = tmp("pgm16");
    let img: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_vec(3, 1, vec![0, 40_000, 65_535]).unwrap();
    img.save(dir.join("w.pgm")).unwrap();
    let y = yaml(&dir, "w.yaml", &map_yaml("w.pgm", ""));
    let g = read_ros_map(&y, LoadOptions::default()).unwrap();
    // p = 1, 0.39 (unknown), 0.
    assert_eq!(g.data(), &[100, -1, 0]);
}

#[test]
fn nonzero_yaw_and_dot_slash_image() {
    let dir = tmp("yaw");
    spectrum().save(dir.join("s.png")).unwrap();
    let body = map_yaml("./s.png", "").replace("[0.0, 0.0, 0.0]", "[2.0, 3.0, 1.0]");
    let y = yaml(&dir, "y.yaml", &body);
    let g = read_ros_map(&y, LoadOptions::default()).unwrap();
    let geo = g.geometry();
    assert_eq!(geo.origin(), Pose2::new(2.0, 3.0, 1.0));
    // Cell (0, 0) sits at origin ⊕ (0.025, 0.025); the world origin corner maps into cell (0, 0).
    let [x, y] = geo.cell_center(0, 0);
    let expect = Pose2::new(2.0, 3.0, 1.0).transform_point([0.025, 0.025]);
    assert!((x - expect[0]).abs() < 1e-12 && (y - expect[1]).abs() < 1e-12);
    assert_eq!(geo.world_to_cell(x, y), Some((0, 0)));
    // Grid (0, 0) is the image's bottom-left pixel: grey 240, free.
    assert_eq!(g.state(0, 0), CellState::Free);
}

#[test]
fn yaml_json_yaml_round_trip() {
    let dir = tmp("round");
    spectrum().save(dir.join("s.png")).unwrap();
    let body = map_yaml("s.png", "").replace("[0.0, 0.0, 0.0]", "[-1.5, 2.25, 0.5]");
    let y = yaml(&dir, "in.yaml", &body);
    let original = load_map(&y, LoadOptions::default()).unwrap();
    save_map(&original, dir.join("mid.json")).unwrap();
    let from_json = load_map(dir.join("mid.json"), LoadOptions::default()).unwrap();
    assert_eq!(from_json, original);
    save_map(&from_json, dir.join("out.yaml")).unwrap();
    assert!(dir.join("out.pgm").is_file());
    let back = load_map(dir.join("out.yaml"), LoadOptions::default()).unwrap();
    assert_eq!(back, original);
}

fn err_of(dir: &Path, name: &str, body: &str) -> String {
    let y = yaml(dir, name, body);
    let e = read_ros_map(&y, LoadOptions::default()).unwrap_err();
    let text = e.to_string();
    assert!(text.contains(name), "the error names the file: {text}");
    text
}

#[test]
fn bad_yaml_inputs() {
    let dir = tmp("bad");
    spectrum().save(dir.join("s.png")).unwrap();
    let e = err_of(&dir, "missing_image.yaml", &map_yaml("nothere.png", ""));
    assert!(
        e.contains("nothere.png") && e.contains("does not exist"),
        "{e}"
    );
    let base = map_yaml("s.png", "");
    let e = err_of(
        &dir,
        "res0.yaml",
        &base.replace("resolution: 0.05", "resolution: 0"),
    );
    assert!(e.contains("`resolution`"), "{e}");
    // serde-saphyr refuses non-finite floats itself, with the line and column.
    let e = err_of(
        &dir,
        "resnan.yaml",
        &base.replace("resolution: 0.05", "resolution: .nan"),
    );
    assert!(e.contains("line 2") && e.contains(".nan"), "{e}");
    let e = err_of(
        &dir,
        "orig.yaml",
        &base.replace("[0.0, 0.0, 0.0]", "[.nan, 0.0, 0.0]"),
    );
    assert!(e.contains("line 3") && e.contains(".nan"), "{e}");
    let e = err_of(
        &dir,
        "orig1.yaml",
        &base.replace("[0.0, 0.0, 0.0]", "[0.0, north, 0.0]"),
    );
    assert!(e.contains("`origin[1]`"), "{e}");
    let e = err_of(
        &dir,
        "orig2.yaml",
        &base.replace("[0.0, 0.0, 0.0]", "[1.0, 2.0]"),
    );
    assert!(e.contains("`origin`"), "{e}");
    let e = err_of(
        &dir,
        "occ.yaml",
        &base.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"),
    );
    assert!(e.contains("`occupied_thresh`"), "{e}");
    let e = err_of(
        &dir,
        "free.yaml",
        &base.replace("free_thresh: 0.1", "free_thresh: 0.7"),
    );
    assert!(
        e.contains("`free_thresh`") && e.contains("below occupied_thresh"),
        "{e}"
    );
    let e = err_of(&dir, "mode.yaml", &map_yaml("s.png", "mode: fancy\n"));
    assert!(e.contains("unknown mode `fancy`"), "{e}");
    let e = err_of(&dir, "key.yaml", &base.replace("negate: 0\n", ""));
    assert!(e.contains("missing key `negate`"), "{e}");
    let e = err_of(&dir, "list.yaml", "- 1\n- 2\n");
    assert!(e.contains("expected a mapping"), "{e}");
    let e = err_of(&dir, "syntax.yaml", "image: [unclosed\n");
    assert!(e.contains("YAML syntax error"), "{e}");
    let e = err_of(&dir, "neg.yaml", &base.replace("negate: 0", "negate: 3"));
    assert!(e.contains("`negate`"), "{e}");
}

#[test]
fn bad_images() {
    let dir = tmp("badimg");
    // Truncated PGM: the header promises 16 x 16 pixels, the body holds 10 bytes.
    let mut bytes = b"P5\n16 16\n255\n".to_vec();
    bytes.extend_from_slice(&[0u8; 10]);
    std::fs::write(dir.join("trunc.pgm"), bytes).unwrap();
    let y = yaml(&dir, "trunc.yaml", &map_yaml("trunc.pgm", ""));
    let e = read_ros_map(&y, LoadOptions::default()).unwrap_err();
    assert!(matches!(e, MapError::ImageDecode { .. }), "{e}");
    assert!(e.to_string().contains("trunc.pgm"), "{e}");
    // Not an image at all.
    std::fs::write(dir.join("junk.png"), b"hello, world").unwrap();
    let y = yaml(&dir, "junk.yaml", &map_yaml("junk.png", ""));
    let e = read_ros_map(&y, LoadOptions::default()).unwrap_err();
    assert!(matches!(e, MapError::ImageDecode { .. }), "{e}");
    // A 0 x 0 PGM.
    std::fs::write(dir.join("empty.pgm"), b"P5\n0 0\n255\n").unwrap();
    let y = yaml(&dir, "empty.yaml", &map_yaml("empty.pgm", ""));
    let e = read_ros_map(&y, LoadOptions::default()).unwrap_err();
    assert!(
        matches!(e, MapError::Empty { .. } | MapError::ImageDecode { .. }),
        "{e}"
    );
    // Over the cell limit: refused from the header, before the pixels are read.
    std::fs::write(dir.join("huge.pgm"), b"P5\n40000 40000\n255\n").unwrap();
    let y = yaml(&dir, "huge.yaml", &map_yaml("huge.pgm", ""));
    let e = read_ros_map(&y, LoadOptions::default()).unwrap_err();
    assert!(matches!(e, MapError::TooLarge { .. }), "{e}");
    // A raised limit lets a small image through that a tiny limit refuses.
    spectrum().save(dir.join("s.png")).unwrap();
    let y = yaml(&dir, "s.yaml", &map_yaml("s.png", ""));
    let tiny = LoadOptions::default().with_max_cells(100);
    assert!(matches!(
        read_ros_map(&y, tiny).unwrap_err(),
        MapError::TooLarge { .. }
    ));
}

#[test]
fn bad_map_json() {
    let p = Path::new("m.json");
    let opts = LoadOptions::default();
    let ok = r#"{"resolution": 0.1, "width": 2, "height": 2, "origin": [0, 0, 0], "data": [0, 100, -1, 50]}"#;
    let g = parse_map_json(ok, p, opts).unwrap();
    assert_eq!(g.data(), &[0, 100, -1, 50]);
    let len = ok.replace("-1, 50]", "-1]");
    let e = parse_map_json(&len, p, opts).unwrap_err();
    assert!(
        matches!(
            e,
            MapError::DataLength {
                expected: 4,
                actual: 3,
                ..
            }
        ),
        "{e}"
    );
    let val = ok.replace("50]", "101]");
    let e = parse_map_json(&val, p, opts).unwrap_err();
    assert!(
        matches!(
            e,
            MapError::CellValue {
                index: 3,
                value: 101,
                ..
            }
        ),
        "{e}"
    );
    let val = ok.replace("-1, 50]", "-2, 50]");
    assert!(matches!(
        parse_map_json(&val, p, opts).unwrap_err(),
        MapError::CellValue {
            index: 2,
            value: -2,
            ..
        }
    ));
    let e = parse_map_json(
        &ok.replace("\"resolution\": 0.1", "\"resolution\": -1"),
        p,
        opts,
    )
    .unwrap_err();
    assert!(e.to_string().contains("`resolution`"), "{e}");
    let e = parse_map_json(&ok.replace(", \"height\": 2", ""), p, opts).unwrap_err();
    assert!(e.to_string().contains("missing key `height`"), "{e}");
    let e = parse_map_json("[1, 2]", p, opts).unwrap_err();
    assert!(matches!(e, MapError::NotAMapping { .. }), "{e}");
    let e = parse_map_json("{", p, opts).unwrap_err();
    assert!(e.to_string().contains("m.json: JSON syntax error"), "{e}");
    // Refused before building: 2^20 x 2^20 cells.
    let huge = r#"{"resolution": 0.1, "width": 1048576, "height": 1048576, "origin": [0, 0, 0], "data": []}"#;
    assert!(matches!(
        parse_map_json(huge, p, opts).unwrap_err(),
        MapError::TooLarge { .. }
    ));
    // Building from code checks the same things.
    let geo = GridGeometry::new(2, 2, 0.1, Pose2::IDENTITY).unwrap();
    assert!(OccupancyGrid::new(geo, vec![0; 3]).is_err());
    assert!(OccupancyGrid::new(geo, vec![0, 0, 0, 120]).is_err());
}

#[test]
fn unknown_extension() {
    let e = load_map("map.png", LoadOptions::default()).unwrap_err();
    assert!(matches!(e, MapError::UnknownFormat { .. }), "{e}");
}

#[test]
fn unknown_yaml_keys_are_refused_and_nav2_keys_accepted() {
    let p = std::path::Path::new("m.yaml");
    let base = "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    assert!(sensor_models_maps::parse_map_yaml(base, p).is_ok());
    assert!(
        sensor_models_maps::parse_map_yaml(
            &format!("{base}map_type: occupancy\nmode: trinary\n"),
            p
        )
        .is_ok()
    );
    let e = sensor_models_maps::parse_map_yaml(&format!("{base}resolutoin: 0.1\n"), p).unwrap_err();
    assert!(
        e.to_string().contains("`resolutoin`") && e.to_string().contains("m.yaml"),
        "{e}"
    );
}
