//! The learned likelihood exponent against closed forms: a toy model whose beams come in groups
//! that share their noise (exponent 1 / group size), and the beam model on scans it sampled
//! itself (independent beams: exponent about 1) or whose beams share one error per scan.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::core::Reading;
use sensor_models::localization::{ScoreSteps, estimate_likelihood_exponent};
use sensor_models::maps::{Pose2, office};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeScan, ScanGeometry, ScanLayout, build_caster,
};
use sensor_models::{BeamScanModel, PreparedScan, ScanModel};

/// Beam `k` measures one pose coordinate, `5 + (x, y or theta)`, with Gaussian noise sigma; the
/// coordinate is `(k / group) % 3`, so that a group of beams measures the same one.
struct Coordinates {
    group: usize,
    sigma: f64,
}

struct PreparedCoordinates<'a> {
    model: &'a Coordinates,
    readings: Vec<(usize, f64)>,
}

impl ScanModel for Coordinates {
    fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a> {
        let readings = beams
            .iter()
            .filter_map(|&k| match scan.reading(k) {
                Reading::Valid(z) => Some((k, f64::from(z))),
                _ => None,
            })
            .collect();
        Box::new(PreparedCoordinates {
            model: self,
            readings,
        })
    }
}

impl PreparedScan for PreparedCoordinates<'_> {
    fn log_likelihood(&self, pose: &Pose2) -> f64 {
        self.readings
            .iter()
            .map(|&(k, z)| {
                let c = [pose.x, pose.y, pose.theta][(k / self.model.group) % 3];
                -0.5 * ((z - 5.0 - c) / self.model.sigma).powi(2)
            })
            .sum()
    }
}

/// Scans of 60 beams from `model` at random poses, the noise drawn once per `shared` beams.
fn coordinate_scans(
    model: &Coordinates,
    shared: usize,
    count: usize,
    seed: u64,
) -> Vec<(RangeScan, Pose2)> {
    let geometry = ScanGeometry::new(ScanLayout::full_circle(60, 20.0)).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, model.sigma).unwrap();
    (0..count)
        .map(|_| {
            let pose = Pose2::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let mut draw = 0.0;
            let ranges = (0..60)
                .map(|k| {
                    if k % shared == 0 {
                        draw = noise.sample(&mut rng);
                    }
                    let c = [pose.x, pose.y, pose.theta][(k / model.group) % 3];
                    (5.0 + c + draw) as f32
                })
                .collect();
            (RangeScan::new(geometry.clone(), ranges).unwrap(), pose)
        })
        .collect()
}

#[test]
fn beams_that_share_their_noise_in_groups_of_m_get_exponent_one_over_m() {
    let beams: Vec<usize> = (0..60).collect();
    for (group, shared, want) in [(4, 1, 1.0), (4, 4, 0.25), (6, 2, 0.5), (6, 6, 1.0 / 6.0)] {
        let model = Coordinates { group, sigma: 0.1 };
        let scans = coordinate_scans(&model, shared, 3000, 7);
        let e = estimate_likelihood_exponent(
            &model,
            scans.iter().map(|(s, p)| (s, *p)),
            &beams,
            ScoreSteps::default(),
        )
        .unwrap();
        assert_eq!(e.scans, 3000);
        assert_eq!(e.beams, 3000 * 60);
        // The estimate's sampling error is a few percent with 3000 scans.
        assert!(
            (e.unclamped - want).abs() < 0.1 * want,
            "group {group}, shared {shared}: {} vs {want}",
            e.unclamped
        );
        for v in e.inflation {
            assert!((v * want - 1.0).abs() < 0.15, "{:?}", e.inflation);
        }
    }
}

fn office_beam_model() -> (BeamModel, Box<dyn sensor_models::raycast::RangeCaster>) {
    let map = office();
    let caster = build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let model = BeamModel::new(BeamParams {
        sigma_hit: 0.05,
        ..BeamParams::default()
    })
    .unwrap();
    (model, caster)
}

/// Poses in the office's free space where the scan sees walls on every side.
fn office_poses(count: usize, seed: u64) -> Vec<Pose2> {
    let map = office();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::new();
    while out.len() < count {
        let p = Pose2::new(
            rng.random_range(1.0..19.0),
            rng.random_range(1.0..14.0),
            rng.random_range(-3.1..3.1),
        );
        let clear = (-2..=2).all(|i| {
            (-2..=2).all(|j| {
                map.grid
                    .state_at_world(p.x + 0.1 * f64::from(i), p.y + 0.1 * f64::from(j))
                    == Some(sensor_models::maps::CellState::Free)
            })
        });
        if clear {
            out.push(p);
        }
    }
    out
}

#[test]
fn the_beam_model_on_its_own_samples_is_about_independent_and_a_shared_error_tempers_it() {
    let (model, caster) = office_beam_model();
    let geometry = ScanGeometry::new(ScanLayout::full_circle(360, 10.0)).unwrap();
    let beams = BeamSelection::Every(6).indices(360);
    let poses = office_poses(400, 3);
    let mut rng = StdRng::seed_from_u64(11);
    let own: Vec<(RangeScan, Pose2)> = poses
        .iter()
        .map(|p| {
            (
                model.sample_scan(caster.as_ref(), &geometry, p, &mut rng),
                *p,
            )
        })
        .collect();
    // The same kind of scans seen from a pose that is off by one error shared by every beam of
    // the scan (as a map or pose error is): the readings from the shifted pose, scored at the
    // logged one.
    let shift = Normal::new(0.0, 0.04).unwrap();
    let shared: Vec<(RangeScan, Pose2)> = poses
        .iter()
        .map(|p| {
            let seen_from = Pose2::new(
                p.x + shift.sample(&mut rng),
                p.y + shift.sample(&mut rng),
                p.theta + 0.3 * shift.sample(&mut rng),
            );
            (
                model.sample_scan(caster.as_ref(), &geometry, &seen_from, &mut rng),
                *p,
            )
        })
        .collect();
    let scored = BeamScanModel::new(BeamScorer::new(model, Evaluation::Direct), caster);
    let steps = ScoreSteps {
        xy: 0.01,
        theta: 0.002,
    };
    let independent =
        estimate_likelihood_exponent(&scored, own.iter().map(|(s, p)| (s, *p)), &beams, steps)
            .unwrap();
    let correlated =
        estimate_likelihood_exponent(&scored, shared.iter().map(|(s, p)| (s, *p)), &beams, steps)
            .unwrap();
    assert!(
        independent.unclamped > 0.8 && independent.unclamped < 1.25,
        "{independent:?}"
    );
    assert!(
        correlated.exponent < 0.5 * independent.exponent,
        "{correlated:?} vs {independent:?}"
    );
}

#[test]
fn bad_steps_and_no_usable_beam_are_refused() {
    let model = Coordinates {
        group: 1,
        sigma: 0.1,
    };
    let scans = coordinate_scans(&model, 1, 10, 1);
    let bad = ScoreSteps {
        xy: 0.0,
        theta: 0.01,
    };
    let e = estimate_likelihood_exponent(&model, scans.iter().map(|(s, p)| (s, *p)), &[0], bad)
        .unwrap_err();
    assert!(e.to_string().contains("steps.xy"), "{e}");
    let none = estimate_likelihood_exponent(
        &model,
        scans.iter().map(|(s, p)| (s, *p)),
        &[],
        ScoreSteps::default(),
    )
    .unwrap_err();
    assert!(none.to_string().contains("no beam"), "{none}");
    // Beams that all measure x leave y and heading unconstrained: singular.
    let x_only = estimate_likelihood_exponent(
        &Coordinates {
            group: 100,
            sigma: 0.1,
        },
        scans.iter().map(|(s, p)| (s, *p)),
        &[0, 1, 2],
        ScoreSteps::default(),
    )
    .unwrap_err();
    assert!(x_only.to_string().contains("singular"), "{x_only}");
}
