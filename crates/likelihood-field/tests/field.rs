//! The likelihood field against independent references: brute-force distances and the formula,
//! direct per-beam evaluation, the unknown-space rules, mounted sensors, discrimination on a
//! simulated scan, EM sample-and-recover, and nav2's formulas on hand-computed cases.

use sensor_models_core::JsonDocument;
use std::f64::consts::PI;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models_likelihood_field::{
    AmclAggregation, AmclLikelihoodField, BeamSkip, EndpointLookup, FieldOptions, LearnOptions,
    LikelihoodField, LikelihoodFieldParams, UnknownSpace, learn_from_distances, learn_from_scans,
};
use sensor_models_maps::{GridGeometry, OccupancyGrid, Pose2, office};
use sensor_models_raycast::{
    BeamSelection, CasterOptions, ExactCaster, RangeCaster, RangeScan, Reading, ScanGeometry,
    ScanLayout,
};

fn params(max_range: f64) -> LikelihoodFieldParams {
    LikelihoodFieldParams {
        z_hit: 0.8,
        z_rand: 0.2,
        sigma_hit: 0.15,
        max_range,
        distance_cap: None,
    }
}

fn random_grid(rng: &mut StdRng, w: usize, h: usize, origin: Pose2) -> OccupancyGrid {
    let g = GridGeometry::new(w, h, 0.1, origin).unwrap();
    let mut grid = OccupancyGrid::filled(g, 0);
    for _ in 0..(w * h / 60) {
        let (c, r) = (rng.random_range(0..w), rng.random_range(0..h));
        let v = if rng.random_bool(0.25) { -1 } else { 100 };
        grid.fill_rect(
            c,
            r,
            c + rng.random_range(0..3),
            r + rng.random_range(0..3),
            v,
        );
    }
    grid
}

/// Distance from each cell centre to the nearest occupied cell centre, by brute force.
fn brute_distances(grid: &OccupancyGrid) -> Vec<f64> {
    let g = grid.geometry();
    let occ: Vec<[f64; 2]> = (0..g.len())
        .filter(|&i| grid.data()[i] >= 65)
        .map(|i| {
            let (c, r) = g.cell_of_index(i);
            g.cell_center(c, r)
        })
        .collect();
    (0..g.len())
        .map(|i| {
            let (c, r) = g.cell_of_index(i);
            let p = g.cell_center(c, r);
            occ.iter()
                .map(|o| (o[0] - p[0]).hypot(o[1] - p[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

fn q(p: &LikelihoodFieldParams, d: f64) -> f64 {
    let s = p.sigma_hit;
    p.z_hit * (-(d * d) / (2.0 * s * s)).exp() / (s * (2.0 * PI).sqrt()) + p.z_rand / p.max_range
}

#[test]
fn table_equals_the_formula_cell_by_cell() {
    let mut rng = StdRng::seed_from_u64(4);
    let grid = random_grid(&mut rng, 40, 30, Pose2::new(1.0, 2.0, 0.3));
    let brute = brute_distances(&grid);
    for unknown in [UnknownSpace::Book, UnknownSpace::Amcl] {
        let mut p = params(8.0);
        if unknown == UnknownSpace::Amcl {
            p.distance_cap = Some(0.5);
        }
        let options = FieldOptions::default()
            .with_unknown(unknown)
            .with_lookup(EndpointLookup::Cell);
        let field = LikelihoodField::new(&grid, p, options).unwrap();
        for (i, (&t, &d)) in field.table().iter().zip(&brute).enumerate() {
            let want = if unknown == UnknownSpace::Book && grid.data()[i] == -1 {
                (1.0 / 8.0f64).ln()
            } else {
                q(&p, d.min(p.distance_cap.unwrap_or(f64::INFINITY))).ln()
            };
            assert!(
                (f64::from(t) - want).abs() < 1e-5 * want.abs().max(1.0),
                "{unknown:?} cell {i}: {t} vs {want}"
            );
        }
    }
}

/// Direct evaluation: endpoint in the world, the containing cell, the rules, the formula.
fn direct(
    grid: &OccupancyGrid,
    brute: &[f64],
    p: &LikelihoodFieldParams,
    scan: &RangeScan,
    pose: &Pose2,
) -> f64 {
    let g = scan.geometry();
    let mut total = 0.0;
    for k in 0..g.beam_count() {
        let Reading::Valid(z) = scan.reading(k) else {
            continue;
        };
        if f64::from(z) >= p.max_range {
            continue;
        }
        let [x, y] = g.endpoint(pose, k, f64::from(z));
        total += match grid.geometry().world_to_index(x, y) {
            None => (1.0 / p.max_range).ln(),
            Some(i) if grid.data()[i] == -1 => (1.0 / p.max_range).ln(),
            Some(i) => q(p, brute[i]).ln(),
        };
    }
    total
}

#[test]
fn scan_log_likelihood_equals_direct_evaluation() {
    let mut rng = StdRng::seed_from_u64(9);
    for trial in 0..5 {
        let origin = Pose2::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-PI..PI),
        );
        let grid = random_grid(&mut rng, 50, 40, origin);
        let brute = brute_distances(&grid);
        let p = params(4.0);
        let field = LikelihoodField::new(&grid, p, FieldOptions::default()).unwrap();
        // A mounted sensor, with max-range, NaN and too-short readings among the beams.
        let mount = Pose2::new(0.2, -0.05, 0.4);
        let geometry = ScanGeometry::new(ScanLayout {
            angle_min: -2.5,
            angle_increment: 0.1,
            beam_count: 51,
            range_min: 0.1,
            range_max: 4.0,
            sensor_pose: mount,
        })
        .unwrap();
        let ranges: Vec<f32> = (0..51)
            .map(|k| match k % 10 {
                0 => 4.0,
                1 => f32::NAN,
                2 => 0.05,
                _ => rng.random_range(0.1..4.5),
            })
            .collect();
        let scan = RangeScan::new(geometry, ranges).unwrap();
        let beams: Vec<usize> = (0..51).collect();
        let poses: Vec<Pose2> = (0..30)
            .map(|_| {
                let [x, y] = grid
                    .geometry()
                    .grid_to_world(rng.random_range(-5.0..55.0), rng.random_range(-5.0..45.0));
                Pose2::new(x, y, rng.random_range(-PI..PI))
            })
            .collect();
        let mut batch = vec![0.0; poses.len()];
        field.scan_log_likelihoods(&scan, &beams, &poses, &mut batch);
        for (pose, &b) in poses.iter().zip(&batch) {
            let want = direct(&grid, &brute, &p, &scan, pose);
            let got = field.scan_log_likelihood(&scan, &beams, pose);
            assert!(
                (got - want).abs() < 1e-4 * want.abs().max(1.0),
                "trial {trial} {pose:?}: {got} vs {want}"
            );
            assert_eq!(got, b, "batch equals single");
        }
    }
}

#[test]
fn unknown_space_and_off_map_rules() {
    // 10 x 1 cells of 1 m: obstacle at cell 9, unknown cells 3 and 4.
    let g = GridGeometry::new(10, 1, 1.0, Pose2::IDENTITY).unwrap();
    let grid = OccupancyGrid::new(g, vec![0, 0, 0, -1, -1, 0, 0, 0, 0, 100]).unwrap();
    let mut p = params(20.0);
    p.sigma_hit = 2.0;
    let book = LikelihoodField::new(&grid, p, FieldOptions::default()).unwrap();
    let no_info = (1.0 / 20.0f64).ln();
    assert!((book.log_q_at(3.5, 0.5) - no_info).abs() < 1e-6);
    assert!((book.log_q_at(-2.0, 0.5) - no_info).abs() < 1e-12);
    assert!((book.log_q_at(7.5, 0.5) - q(&p, 2.0).ln()).abs() < 1e-6);
    let amcl = LikelihoodField::new(
        &grid,
        LikelihoodFieldParams {
            distance_cap: Some(3.0),
            ..p
        },
        FieldOptions::default()
            .with_unknown(UnknownSpace::Amcl)
            .with_lookup(EndpointLookup::Cell),
    )
    .unwrap();
    // Unknown is free space: its distance counts (capped at 3).
    assert!((amcl.log_q_at(3.5, 0.5) - q(&p, 3.0).ln()).abs() < 1e-6);
    assert!((amcl.log_q_at(8.5, 0.5) - q(&p, 1.0).ln()).abs() < 1e-6);
    // Off the map: the capped distance.
    assert!((amcl.log_q_at(12.0, 0.5) - q(&p, 3.0).ln()).abs() < 1e-12);
    // Bilinear lookup interpolates between centres: at x = 7.0 (between 6.5 and 7.5) d = 2.5.
    let bilinear = LikelihoodField::new(
        &grid,
        p,
        FieldOptions::default()
            .with_unknown(UnknownSpace::Book)
            .with_lookup(EndpointLookup::Bilinear),
    )
    .unwrap();
    assert!((bilinear.log_q_at(7.0, 0.5) - q(&p, 2.5).ln()).abs() < 1e-9);
    assert!((bilinear.log_q_at(3.5, 0.5) - no_info).abs() < 1e-6);
}

fn simulated_scan(seed: u64, truth: &Pose2) -> RangeScan {
    let map = office();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -PI,
        angle_increment: 2.0 * PI / 180.0,
        beam_count: 180,
        range_min: 0.05,
        range_max: 10.0,
        sensor_pose: Pose2::new(0.15, 0.0, 0.0),
    })
    .unwrap();
    let caster = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
    let beams = BeamSelection::All.indices(180);
    let mut ranges = vec![0.0f32; 180];
    caster.expected_scan(truth, &geometry, &beams, &mut ranges);
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.03).unwrap();
    for r in &mut ranges {
        if *r < 10.0 {
            *r = (*r + noise.sample(&mut rng) as f32).max(0.06);
        }
        if rng.random_bool(0.05) {
            *r = rng.random_range(0.1..10.0); // a random return
        }
    }
    RangeScan::new(geometry, ranges).unwrap()
}

#[test]
fn the_true_pose_scores_highest() {
    let map = office();
    let p = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.1,
        max_range: 10.0,
        distance_cap: None,
    };
    let field = LikelihoodField::new(&map.grid, p, FieldOptions::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(12);
    for truth in [
        Pose2::new(6.5, 7.5, 0.3),
        Pose2::new(2.5, 3.0, -1.2),
        Pose2::new(12.2, 9.8, 2.5),
    ] {
        let scan = simulated_scan(rng.random(), &truth);
        let beams = BeamSelection::All.indices(180);
        let at_truth = field.scan_log_likelihood(&scan, &beams, &truth);
        for _ in 0..50 {
            let off = Pose2::new(
                truth.x + rng.random_range(-0.4..0.4),
                truth.y + rng.random_range(-0.4..0.4),
                truth.theta + rng.random_range(-0.15..0.15),
            );
            if off.distance(&truth) < 0.1 && (off.theta - truth.theta).abs() < 0.03 {
                continue;
            }
            assert!(
                field.scan_log_likelihood(&scan, &beams, &off) < at_truth,
                "{truth:?} vs {off:?}"
            );
        }
    }
}

#[test]
fn em_recovers_the_parameters_that_generated_the_distances() {
    let mut rng = StdRng::seed_from_u64(21);
    let (w_hit, sigma, d_max) = (0.7, 0.12, 3.0);
    let normal = Normal::new(0.0, sigma).unwrap();
    let d: Vec<f64> = (0..200_000)
        .map(|_| {
            if rng.random_bool(w_hit) {
                let x: f64 = normal.sample(&mut rng);
                x.abs()
            } else {
                rng.random_range(0.0..d_max)
            }
        })
        .collect();
    let learned = learn_from_distances(&d, Some(d_max), 12.0, LearnOptions::default()).unwrap();
    let p = learned.params;
    assert!((p.z_hit - w_hit).abs() < 0.01, "z_hit {}", p.z_hit);
    assert!(
        (p.z_rand - (1.0 - w_hit)).abs() < 0.01,
        "z_rand {}",
        p.z_rand
    );
    assert!(
        (p.sigma_hit / sigma - 1.0).abs() < 0.03,
        "sigma {}",
        p.sigma_hit
    );
    // EM never decreases the likelihood.
    for w in learned.log_likelihood_trace.windows(2) {
        assert!(w[1] >= w[0] - 1e-9, "{w:?}");
    }
    assert!(learn_from_distances(&[0.1; 3], None, 12.0, LearnOptions::default()).is_err());
}

#[test]
fn learning_from_scans_finds_the_simulated_noise() {
    let map = office();
    let mut rng = StdRng::seed_from_u64(30);
    let scans: Vec<(Pose2, RangeScan)> = (0..40)
        .map(|i| {
            let truth = Pose2::new(3.0 + 0.35 * i as f64, 7.5, 0.1 * i as f64);
            (truth, simulated_scan(rng.random(), &truth))
        })
        .collect();
    let learned = learn_from_scans(&map.grid, &scans, 10.0, LearnOptions::default()).unwrap();
    // Range noise 0.03 m along the beam shows as about that much distance to the wall; 5% of
    // readings are random.
    assert!(
        learned.params.sigma_hit > 0.015 && learned.params.sigma_hit < 0.06,
        "{:?}",
        learned.params
    );
    assert!(
        learned.params.z_rand > 0.01 && learned.params.z_rand < 0.12,
        "{:?}",
        learned.params
    );
}

#[test]
fn amcl_modes_reproduce_nav2_by_hand() {
    // 6 x 1 cells of 1 m, origin (0, 0): cell 5 is 100 (an obstacle for nav2), cell 0 is 80
    // (occupied by our rule, but not an obstacle for nav2).
    let g = GridGeometry::new(6, 1, 1.0, Pose2::IDENTITY).unwrap();
    let grid = OccupancyGrid::new(g, vec![80, 0, 0, 0, 0, 100]).unwrap();
    let p = LikelihoodFieldParams {
        z_hit: 0.5,
        z_rand: 0.5,
        sigma_hit: 1.0,
        max_range: 10.0,
        distance_cap: Some(2.0),
    };
    let amcl = AmclLikelihoodField::new(&grid, p).unwrap();
    let rand = 0.5 / 10.0;
    // nav2's cell of x = 2.4 is floor(2.4 + 0.5) = 2; its distance to cell 5 is 3, capped at 2.
    let (pz, z) = amcl.pz(2.4, 0.3);
    assert_eq!(z, Some(2.0));
    assert!((pz - (0.5 * (-4.0f64 / 2.0).exp() + rand)).abs() < 1e-12);
    // x = 3.6 rounds to cell 4: distance 1.
    let (pz4, z4) = amcl.pz(3.6, 0.3);
    assert_eq!(z4, Some(1.0));
    assert!((pz4 - (0.5 * (-0.5f64).exp() + rand)).abs() < 1e-12);
    // Off the map (x = 5.6 rounds to cell 6): the cap.
    let (pz_off, z_off) = amcl.pz(5.6, 0.3);
    assert_eq!(z_off, None);
    assert!((pz_off - (0.5 * (-2.0f64).exp() + rand)).abs() < 1e-12);
    // A two-beam scan from (0.4, 0.3) facing +x: 2.0 m lands at x = 2.4, 3.2 m at 3.6.
    // (An increment of a full turn points both beams along +x; a zero increment is refused.)
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: 0.0,
        angle_increment: std::f64::consts::TAU,
        beam_count: 2,
        range_min: 0.0,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let scan = RangeScan::new(geometry, vec![2.0, 3.2]).unwrap();
    let poses = [Pose2::new(0.4, 0.3, 0.0)];
    let cube = amcl.cube_sum_weights(&scan, &[0, 1], &poses);
    assert!((cube[0] - (1.0 + pz.powi(3) + pz4.powi(3))).abs() < 1e-12);
    let prob = amcl.prob_log_weights(&scan, &[0, 1], &poses, None, false);
    assert!((prob[0] - (pz.ln() + pz4.ln())).abs() < 1e-12);
    // Beam skipping: beam 1 (distance 1 < 0.5? no) and beam 0 (2 < 0.5? no) both disagree for
    // every particle, so all are skipped: more than 90% skipped falls back to all beams.
    let skip = BeamSkip::default();
    let all = amcl.prob_log_weights(&scan, &[0, 1], &poses, Some(skip), true);
    assert!((all[0] - prob[0]).abs() < 1e-12);
    // With beam_skip_distance 1.5, beam 1 agrees (distance 1) for the one particle (share 1 >
    // 0.3) and beam 0 does not: half the beams skipped (< 90%), only beam 1 counts.
    let skip = BeamSkip {
        distance: 1.5,
        ..BeamSkip::default()
    };
    let masked = amcl.prob_log_weights(&scan, &[0, 1], &poses, Some(skip), true);
    assert!((masked[0] - pz4.ln()).abs() < 1e-12);
    // Not converged: no skipping.
    let unconverged = amcl.prob_log_weights(&scan, &[0, 1], &poses, Some(skip), false);
    assert!((unconverged[0] - prob[0]).abs() < 1e-12);
}

#[test]
fn amcl_scan_model_equals_nav2s_formula_beam_by_beam() {
    // The trait path reads per-cell tables; the reference evaluates nav2's pz per beam with
    // `pz` (exp in f64). They agree to f32 rounding, on and off the map.
    let map = office();
    let p = LikelihoodFieldParams {
        z_hit: 0.5,
        z_rand: 0.5,
        sigma_hit: 0.2,
        max_range: 10.0,
        distance_cap: Some(2.0),
    };
    let scan = simulated_scan(21, &Pose2::new(6.5, 7.5, 0.4));
    let beams = BeamSelection::Every(3).indices(180);
    let mut rng = StdRng::seed_from_u64(22);
    for aggregation in [AmclAggregation::CubeSum, AmclAggregation::Product] {
        let amcl = AmclLikelihoodField::new(&map.grid, p)
            .unwrap()
            .with_aggregation(aggregation);
        let prepared = amcl.prepare_scan(&scan, &beams);
        for _ in 0..200 {
            // Some poses near the map's edge put endpoints off it.
            let pose = Pose2::new(
                rng.random_range(-1.0..21.0),
                rng.random_range(-1.0..16.0),
                rng.random_range(-PI..PI),
            );
            let pz: Vec<f64> = beams
                .iter()
                .filter_map(|&k| match scan.reading(k) {
                    Reading::Valid(r) if f64::from(r) < 10.0 => {
                        let [x, y] = scan.geometry().endpoint(&pose, k, f64::from(r));
                        Some(amcl.pz(x, y).0)
                    }
                    _ => None,
                })
                .collect();
            let want = match aggregation {
                AmclAggregation::CubeSum => pz.iter().map(|v| v.powi(3)).sum::<f64>().ln_1p(),
                AmclAggregation::Product => pz.iter().map(|v| v.ln()).sum(),
            };
            let got = sensor_models_core::PreparedScan::log_likelihood(&prepared, &pose);
            assert!(
                (got - want).abs() <= 1e-5 * want.abs().max(1.0),
                "{aggregation:?} at {pose:?}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn bad_parameters_name_the_field() {
    for (text, field) in [
        (
            r#"{"z_hit": -0.1, "z_rand": 0.5, "sigma_hit": 0.2, "max_range": 10}"#,
            "z_hit",
        ),
        (
            r#"{"z_hit": 0.9, "z_rand": 0.5, "sigma_hit": 0.2, "max_range": 10}"#,
            "z_rand",
        ),
        (
            r#"{"z_hit": 0.5, "z_rand": 0.5, "sigma_hit": 0, "max_range": 10}"#,
            "sigma_hit",
        ),
        (
            r#"{"z_hit": 0.5, "z_rand": 0.5, "sigma_hit": 0.2, "max_range": -1}"#,
            "max_range",
        ),
        (
            r#"{"z_hit": 0.5, "z_rand": 0.5, "sigma_hit": 0.2, "max_range": 10, "distance_cap": -2}"#,
            "distance_cap",
        ),
        (
            r#"{"z_hit": 0.5, "z_rand": 0.5, "sigma_hit": 0.2}"#,
            "max_range",
        ),
    ] {
        let e = LikelihoodFieldParams::from_json_str(text)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
}

/// The nearest-cell score runs its endpoints in f32 lanes; against the f64 lookup of every
/// world endpoint it may differ only where an endpoint lies within rounding of a cell edge:
/// a cloud of 3000 poses on a 5 cm map (a rotated origin, 8 m beams) agrees on nearly every
/// pose, and each disagreement is one beam's worth.
#[test]
fn lane_score_equals_the_f64_lookup() {
    let mut rng = StdRng::seed_from_u64(31);
    let origin = Pose2::new(-4.0, 2.5, 0.3);
    let grid = {
        let g = GridGeometry::new(300, 200, 0.05, origin).unwrap();
        let mut grid = OccupancyGrid::filled(g, 0);
        for _ in 0..60 {
            let (c, r) = (rng.random_range(0..290), rng.random_range(0..190));
            grid.fill_rect(
                c,
                r,
                c + rng.random_range(0..10),
                r + rng.random_range(0..10),
                100,
            );
        }
        grid
    };
    let p = LikelihoodFieldParams {
        z_hit: 0.7,
        z_rand: 0.3,
        sigma_hit: 0.1,
        max_range: 8.0,
        distance_cap: None,
    };
    let field = LikelihoodField::new(&grid, p, FieldOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -PI,
        angle_increment: 2.0 * PI / 90.0,
        beam_count: 90,
        range_min: 0.0,
        range_max: 8.0,
        sensor_pose: Pose2::new(0.1, 0.02, 0.05),
    })
    .unwrap();
    let ranges: Vec<f32> = (0..90).map(|_| rng.random_range(0.05..7.9)).collect();
    let scan = RangeScan::new(geometry.clone(), ranges.clone()).unwrap();
    let beams: Vec<usize> = (0..90).collect();
    let poses: Vec<Pose2> = (0..3000)
        .map(|_| {
            let [x, y] = grid
                .geometry()
                .grid_to_world(rng.random_range(0.0..300.0), rng.random_range(0.0..200.0));
            Pose2::new(x, y, rng.random_range(-PI..PI))
        })
        .collect();
    let mut got = vec![0.0; poses.len()];
    field.scan_log_likelihoods(&scan, &beams, &poses, &mut got);
    let worst_beam = field
        .table()
        .iter()
        .map(|&q| f64::from(q))
        .chain([field.off_map_log_q()])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
            (lo.min(q), hi.max(q))
        });
    let one_beam = worst_beam.1 - worst_beam.0;
    let mut differ = 0;
    for (pose, &g) in poses.iter().zip(&got) {
        let want: f64 = beams
            .iter()
            .map(|&k| {
                let [x, y] = geometry.endpoint(pose, k, f64::from(ranges[k]));
                field.log_q_at(x, y)
            })
            .sum();
        if (g - want).abs() > 1e-9 * want.abs().max(1.0) {
            differ += 1;
            assert!(
                (g - want).abs() <= one_beam + 1e-9,
                "{pose:?}: {g} vs {want}"
            );
        }
    }
    assert!(
        differ <= poses.len() / 100,
        "{differ} of {} poses differ",
        poses.len()
    );
}
