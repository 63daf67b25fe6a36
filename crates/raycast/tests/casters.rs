//! The casters against independent references: the exact traversal against fine marching
//! (1e-4 m steps), every approximate caster against the exact one with its error bound, and
//! the edge cases (starts in obstacles, leaving the map, corners, grid lines, unknown cells,
//! mounted sensors, non-finite poses).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models_maps::{CellState, GridGeometry, OccupancyGrid, Pose2, office};
use sensor_models_raycast::{
    CasterKind, CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout, UnknownCells,
    build_caster,
};

/// Fine marching in the world: the first step whose point is in an obstacle cell.
fn march(grid: &OccupancyGrid, pose: &Pose2, max_range: f64, unknown_occupied: bool) -> f64 {
    let step = 1e-4;
    let (s, c) = pose.theta.sin_cos();
    let mut t = 0.0;
    while t < max_range {
        match grid.state_at_world(pose.x + t * c, pose.y + t * s) {
            None => return max_range,
            Some(CellState::Occupied) => return t,
            Some(CellState::Unknown) if unknown_occupied => return t,
            _ => {}
        }
        t += step;
    }
    max_range
}

fn random_grid(rng: &mut StdRng, w: usize, h: usize, res: f64, origin: Pose2) -> OccupancyGrid {
    let g = GridGeometry::new(w, h, res, origin).unwrap();
    let mut grid = OccupancyGrid::filled(g, 0);
    for _ in 0..(w * h / 40) {
        let (c, r) = (rng.random_range(0..w), rng.random_range(0..h));
        let v = if rng.random_bool(0.2) { -1 } else { 100 };
        let (cw, rh) = (rng.random_range(1..4), rng.random_range(1..4));
        grid.fill_rect(c, r, c + cw, r + rh, v);
    }
    grid
}

fn random_free_pose(rng: &mut StdRng, grid: &OccupancyGrid) -> Pose2 {
    let g = grid.geometry();
    loop {
        let u = rng.random_range(0.0..g.width() as f64);
        let v = rng.random_range(0.0..g.height() as f64);
        let [x, y] = g.grid_to_world(u, v);
        if grid.state_at_world(x, y) == Some(CellState::Free) {
            return Pose2::new(x, y, rng.random_range(-PI..PI));
        }
    }
}

#[test]
fn exact_traversal_equals_fine_marching() {
    let mut rng = StdRng::seed_from_u64(3);
    for trial in 0..6 {
        let origin = Pose2::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            if trial % 2 == 0 {
                0.0
            } else {
                rng.random_range(-PI..PI)
            },
        );
        let grid = random_grid(&mut rng, 40, 30, 0.1, origin);
        for unknown in [UnknownCells::Free, UnknownCells::Occupied] {
            let caster =
                ExactCaster::new(&grid, 3.0, CasterOptions::default().with_unknown(unknown))
                    .unwrap();
            for _ in 0..40 {
                let pose = random_free_pose(&mut rng, &grid);
                let want = march(&grid, &pose, 3.0, unknown == UnknownCells::Occupied);
                let got = f64::from(caster.cast(&pose));
                assert!(
                    (got - want).abs() <= 1.5e-4,
                    "trial {trial} {unknown:?} {pose:?}: exact {got} vs marching {want}"
                );
            }
        }
    }
}

/// Errors of a caster against the exact one on rays whose exact range is below max range:
/// (median, p90, share above 5 cells), in cells.
fn error_stats(
    caster: &dyn RangeCaster,
    exact: &ExactCaster,
    poses: &[Pose2],
    res: f64,
) -> (f64, f64, f64) {
    let mut errors: Vec<f64> = poses
        .iter()
        .filter_map(|p| {
            let e = exact.cast(p);
            (e < exact.max_range()).then(|| f64::from((caster.cast(p) - e).abs()) / res)
        })
        .collect();
    assert!(errors.len() > poses.len() / 2);
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let big = errors.iter().filter(|&&e| e > 5.0).count() as f64 / n as f64;
    (errors[n / 2], errors[n * 9 / 10], big)
}

#[test]
fn approximate_casters_within_their_documented_error() {
    let map = office();
    let res = map.grid.geometry().resolution();
    let mut rng = StdRng::seed_from_u64(5);
    let poses: Vec<Pose2> = (0..4000)
        .map(|_| random_free_pose(&mut rng, &map.grid))
        .collect();
    let exact = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
    // (kind, median, p90, share > 5 cells) bounds; docs/benchmarks.md reports the measured values.
    let bounds = [
        (CasterKind::Bresenham, 0.3, 1.0, 0.02),
        (CasterKind::RayMarching, 1e-3, 1e-3, 0.0),
        (CasterKind::Cddt, 0.5, 3.0, 0.06),
        (CasterKind::PrunedCddt, 0.5, 3.0, 0.06),
        (CasterKind::Lut, 0.6, 3.0, 0.06),
    ];
    for (kind, median, p90, big) in bounds {
        let caster = build_caster(kind, &map.grid, 10.0, CasterOptions::default()).unwrap();
        let (m, p, b) = error_stats(caster.as_ref(), &exact, &poses, res);
        eprintln!(
            "{kind}: median {m:.3}, p90 {p:.3}, > 5 cells {:.2}%",
            b * 100.0
        );
        assert!(
            m <= median && p <= p90 && b <= big,
            "{kind}: median {m}, p90 {p}, >5 {b}"
        );
    }
}

#[test]
fn pruning_keeps_answers_and_saves_memory() {
    let map = office();
    let plain = build_caster(CasterKind::Cddt, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let pruned = build_caster(
        CasterKind::PrunedCddt,
        &map.grid,
        10.0,
        CasterOptions::default(),
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(8);
    for _ in 0..2000 {
        let p = random_free_pose(&mut rng, &map.grid);
        assert_eq!(plain.cast(&p), pruned.cast(&p), "{p:?}");
    }
    assert!(pruned.memory_bytes() < plain.memory_bytes());
}

fn corridor() -> OccupancyGrid {
    // 20 x 10 cells of 1 m: a wall column at x = 15 (cells 15), a block at (5..7, 6..8).
    let g = GridGeometry::new(20, 10, 1.0, Pose2::IDENTITY).unwrap();
    let mut grid = OccupancyGrid::filled(g, 0);
    grid.fill_rect(15, 0, 15, 9, 100);
    grid.fill_rect(5, 6, 6, 7, 100);
    grid.set(10, 2, -1);
    grid
}

fn all_casters(
    grid: &OccupancyGrid,
    max_range: f64,
    unknown: UnknownCells,
) -> Vec<Box<dyn RangeCaster>> {
    let opts = CasterOptions::default()
        .with_unknown(unknown)
        .with_heading_bins(360);
    CasterKind::ALL
        .into_iter()
        .map(|k| build_caster(k, grid, max_range, opts).unwrap())
        .collect()
}

#[test]
fn edge_cases_for_every_caster() {
    let grid = corridor();
    for c in all_casters(&grid, 30.0, UnknownCells::Free) {
        let n = c.name();
        // Starting inside an obstacle: 0.
        assert_eq!(c.cast(&Pose2::new(15.5, 4.5, 0.3)), 0.0, "{n}");
        // Leaving the map: max range.
        assert_eq!(c.cast(&Pose2::new(3.5, 4.5, PI)), 30.0, "{n}");
        // Starting off the map, or a non-finite pose: max range.
        assert_eq!(c.cast(&Pose2::new(-1.0, 4.5, 0.0)), 30.0, "{n}");
        assert_eq!(c.cast(&Pose2::new(f64::NAN, 4.5, 0.0)), 30.0, "{n}");
        assert_eq!(c.cast(&Pose2::new(3.5, 4.5, f64::INFINITY)), 30.0, "{n}");
        // Straight at the wall from a cell centre: 15 - 3.5.
        let r = c.cast(&Pose2::new(3.5, 4.5, 0.0));
        assert!((r - 11.5).abs() <= 0.51, "{n}: {r}");
        // Unknown cells are free by default.
        let r = c.cast(&Pose2::new(8.5, 2.5, 0.0));
        assert!((r - 6.5).abs() <= 0.51, "{n}: {r}");
        // Every answer is clamped to max range.
        let short = c.cast(&Pose2::new(0.5, 0.5, 0.0));
        assert!(short <= 30.0, "{n}");
    }
    for c in all_casters(&grid, 30.0, UnknownCells::Occupied) {
        let r = c.cast(&Pose2::new(8.5, 2.5, 0.0));
        assert!(
            (r - 1.5).abs() <= 0.51,
            "{}: unknown as occupied {r}",
            c.name()
        );
    }
    // A short max range caps every caster.
    for c in all_casters(&grid, 4.0, UnknownCells::Free) {
        let r = c.cast(&Pose2::new(3.5, 4.5, 0.0));
        assert!((3.99..=4.0).contains(&r), "{}: {r}", c.name());
    }
}

#[test]
fn exact_traversal_on_corners_and_grid_lines() {
    let grid = corridor();
    let exact = ExactCaster::new(&grid, 30.0, CasterOptions::default()).unwrap();
    // Along a grid line (y = 6 is the lower edge of the block's row 6): the point belongs to
    // row 6, so the ray runs inside row 6 and enters the block at x = 5.
    assert!((exact.cast(&Pose2::new(1.0, 6.0, 0.0)) - 4.0).abs() < 1e-6);
    // Just below the grid line it passes under the block and reaches the wall.
    assert!((exact.cast(&Pose2::new(1.0, 5.999, 0.0)) - 14.0).abs() < 1e-6);
    // Through the block's lower-left corner (5, 6) exactly, at 45 degrees from (3, 4): the ray
    // enters cell (5, 6) through the corner at distance 2 sqrt(2).
    let r = exact.cast(&Pose2::new(3.0, 4.0, FRAC_PI_4));
    assert!((f64::from(r) - 2.0 * 2f64.sqrt()).abs() < 1e-5, "{r}");
    // Grazing the block's lower-right corner (7, 6) at 45 degrees from (4, 3): the ray touches
    // the corner of cell (6, 6) without entering it, passes between the block and cell (7, 5),
    // and goes on; fine marching agrees.
    let pose = Pose2::new(4.0, 3.0, FRAC_PI_4);
    let r = exact.cast(&pose);
    let want = march(&grid, &pose, 30.0, false);
    assert!((f64::from(r) - want).abs() < 2e-4, "{r} vs {want}");
    // On the wall's left face x = 15 (which belongs to the wall's cells): inside, 0.
    assert_eq!(exact.cast(&Pose2::new(15.0, 4.5, FRAC_PI_2)), 0.0);
    // Just left of the face, straight up: along the wall to the top of the map.
    assert_eq!(exact.cast(&Pose2::new(14.999, 0.5, FRAC_PI_2)), 30.0);
}

#[test]
fn expected_scan_with_a_mounted_sensor() {
    let map = office();
    let mount = Pose2::new(0.25, -0.1, 0.3);
    let scan = ScanGeometry::new(ScanLayout {
        angle_min: -2.0,
        angle_increment: 0.05,
        beam_count: 81,
        range_min: 0.05,
        range_max: 12.0,
        sensor_pose: mount,
    })
    .unwrap();
    let beams: Vec<usize> = (0..81).step_by(3).collect();
    let robot = Pose2::new(6.3, 7.2, 2.1);
    let mut rng = StdRng::seed_from_u64(1);
    let mut poses = vec![robot];
    poses.extend((0..40).map(|_| random_free_pose(&mut rng, &map.grid)));
    // Headings many turns out, a start off the map, non-finite poses: the batched paths take
    // each the way `cast` does.
    poses.extend([
        Pose2::new(6.3, 7.2, 2.1 + 6.0 * PI),
        Pose2::new(6.3, 7.2, -9.0),
        Pose2::new(6.3, 7.2, 1e6),
        Pose2::new(-5.0, 3.0, 0.0),
        Pose2::new(f64::NAN, 3.0, 0.0),
        Pose2::new(6.3, 7.2, f64::NAN),
    ]);
    for kind in CasterKind::ALL {
        let caster = build_caster(kind, &map.grid, 12.0, CasterOptions::default()).unwrap();
        let mut batch = vec![0.0; poses.len() * beams.len()];
        caster.expected_scans(&poses, &scan, &beams, &mut batch);
        for (p, row) in poses.iter().zip(batch.chunks(beams.len())) {
            for (&k, &got) in beams.iter().zip(row) {
                // The beam's world ray: the sensor's pose in the world, turned by the beam angle.
                let ray = scan.beam_ray(p, k);
                let want = caster.cast(&ray);
                assert!(
                    (got - want).abs() < 1e-4,
                    "{kind} beam {k}: {got} vs {want}"
                );
            }
        }
        // cast_batch agrees with cast.
        let mut rays: Vec<Pose2> = beams.iter().map(|&k| scan.beam_ray(&robot, k)).collect();
        rays.extend(poses.iter().skip(41));
        let mut out = vec![0.0; rays.len()];
        caster.cast_batch(&rays, &mut out);
        for (r, o) in rays.iter().zip(&out) {
            assert_eq!(caster.cast(r), *o, "{kind} {r:?}");
        }
    }
    // With the exact caster the endpoints of the expected ranges lie on obstacle boundaries.
    let exact = ExactCaster::new(&map.grid, 12.0, CasterOptions::default()).unwrap();
    let mut out = vec![0.0; beams.len()];
    exact.expected_scan(&robot, &scan, &beams, &mut out);
    for (&k, &r) in beams.iter().zip(&out) {
        if r < 12.0 {
            let [x, y] = scan.endpoint(&robot, k, f64::from(r) + 1e-3);
            assert_eq!(
                map.grid.state_at_world(x, y),
                Some(CellState::Occupied),
                "beam {k}"
            );
        }
    }
}

#[test]
fn lookup_table_refuses_past_its_budget() {
    let map = office();
    let opts = CasterOptions::default().with_lut_budget(1 << 20);
    let err = build_caster(CasterKind::Lut, &map.grid, 10.0, opts)
        .err()
        .unwrap();
    assert!(err.to_string().contains("over the budget"), "{err}");
}

#[test]
fn ray_marching_equals_the_exact_traversal_ray_by_ray() {
    let mut rng = StdRng::seed_from_u64(12);
    for trial in 0..6 {
        let grid = random_grid(&mut rng, 80, 60, 0.05, Pose2::new(-1.0, 2.0, 0.0));
        let exact = ExactCaster::new(&grid, 3.0, CasterOptions::default()).unwrap();
        let marching = build_caster(
            CasterKind::RayMarching,
            &grid,
            3.0,
            CasterOptions::default(),
        )
        .unwrap();
        let g = grid.geometry();
        // Random starts, and starts exactly on cell edges and corners (where the start's cell
        // is the one above and to the right, as for the exact traversal), beside obstacles too.
        let mut rays: Vec<Pose2> = (0..3000)
            .map(|k| {
                let (mut u, mut v) = (
                    rng.random_range(0.0..g.width() as f64),
                    rng.random_range(0.0..g.height() as f64),
                );
                if k % 3 == 0 {
                    u = u.floor();
                }
                if k % 4 == 0 {
                    v = v.floor();
                }
                let [x, y] = g.grid_to_world(u, v);
                Pose2::new(x, y, rng.random_range(-PI..PI))
            })
            .collect();
        rays.push(Pose2::new(f64::NAN, 0.0, 0.0));
        let mut got = vec![0.0; rays.len()];
        marching.cast_batch(&rays, &mut got);
        for (ray, &range) in rays.iter().zip(&got) {
            let want = exact.cast(ray);
            assert!(
                (range - want).abs() < 1e-4,
                "trial {trial} {ray:?}: marching {range} vs exact {want}"
            );
            assert_eq!(
                marching.cast(ray),
                range,
                "{ray:?}: one ray against the batch"
            );
        }
    }
}
