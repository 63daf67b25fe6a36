//! The landmark model against independent references: hand-computed likelihoods, finite
//! differences for the Jacobians, Table 6.5's samples reproducing their measurement, known
//! chi-square quantiles, brute-force assignment, and association on simulated scenes with
//! known truth (bearings across +-pi included).

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models_features::{
    AssociationMethod, AssociationOptions, FeatureModel, JointTest, LandmarkParams, Measurement,
    associate, chi_square_quantile, mahalanobis_squared,
};
use sensor_models_maps::{Landmark, LandmarkMap, Pose2, wrap_angle};

fn params() -> LandmarkParams {
    LandmarkParams {
        sigma_range: 0.1,
        sigma_bearing: 0.05,
        sigma_signature: 0.2,
    }
}

#[test]
fn likelihood_by_hand() {
    let model = FeatureModel::new(params(), Pose2::IDENTITY).unwrap();
    let m = Landmark {
        id: 3,
        x: 4.0,
        y: 3.0,
        signature: 1.0,
    };
    let pose = Pose2::new(1.0, -1.0, 0.5);
    // r_hat = |(3, 4)| = 5, phi_hat = atan2(4, 3) - 0.5.
    let phi_hat = 4f64.atan2(3.0) - 0.5;
    let z = Measurement {
        range: 5.1,
        bearing: phi_hat - 0.05,
        signature: 1.2,
    };
    let n = |e: f64, s: f64| (-0.5 * (e / s).powi(2)).exp() / (s * (2.0 * PI).sqrt());
    let want = n(0.1, 0.1) * n(-0.05, 0.05) * n(0.2, 0.2);
    let got = model.likelihood(&z, &pose, &m);
    assert!((got / want - 1.0).abs() < 1e-12, "{got} vs {want}");
    assert!((model.log_likelihood(&z, &pose, &m) - want.ln()).abs() < 1e-12);
    // A bearing across +-pi: phi = pi - 0.01 against phi_hat = -pi + 0.01 differs by 0.02.
    let behind = Landmark {
        id: 4,
        x: -3.0,
        y: -0.0001,
        signature: 0.0,
    };
    let e = model.expected(&Pose2::IDENTITY, &behind);
    assert!((e.bearing + PI).abs() < 1e-3);
    let z = Measurement {
        range: e.range,
        bearing: PI - 0.01,
        signature: 0.0,
    };
    let v = model.innovation(&z, &e);
    assert!(v[1].abs() < 0.02, "{v}");
}

#[test]
fn jacobians_match_finite_differences_with_a_sensor_offset() {
    let mount = Pose2::new(0.3, -0.1, 0.4);
    let model = FeatureModel::new(params(), mount).unwrap();
    let mut rng = StdRng::seed_from_u64(1);
    for _ in 0..50 {
        let pose = Pose2::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-PI..PI),
        );
        let m = Landmark {
            id: 0,
            x: rng.random_range(-8.0..8.0),
            y: rng.random_range(-8.0..8.0),
            signature: 0.5,
        };
        let f = |p: &Pose2, l: &Landmark| {
            let e = model.expected(p, l);
            Vector3::new(e.range, e.bearing, e.signature)
        };
        let base = f(&pose, &m);
        if base[0] < 0.5 {
            continue;
        }
        let h = model.jacobian_pose(&pose, &m);
        let eps = 1e-6;
        for c in 0..3 {
            let mut p1 = pose;
            let mut p0 = pose;
            match c {
                0 => {
                    p1.x += eps;
                    p0.x -= eps;
                }
                1 => {
                    p1.y += eps;
                    p0.y -= eps;
                }
                _ => {
                    p1.theta += eps;
                    p0.theta -= eps;
                }
            }
            let mut d = (f(&p1, &m) - f(&p0, &m)) / (2.0 * eps);
            d[1] = wrap_angle(f(&p1, &m)[1] - f(&p0, &m)[1]) / (2.0 * eps);
            for r in 0..3 {
                assert!(
                    (h[(r, c)] - d[r]).abs() < 1e-6,
                    "pose d[{r}]/d[{c}]: {} vs {}",
                    h[(r, c)],
                    d[r]
                );
            }
        }
        let hl = model.jacobian_landmark(&pose, &m);
        for c in 0..2 {
            let mut l1 = m;
            let mut l0 = m;
            if c == 0 {
                l1.x += eps;
                l0.x -= eps;
            } else {
                l1.y += eps;
                l0.y -= eps;
            }
            let mut d = (f(&pose, &l1) - f(&pose, &l0)) / (2.0 * eps);
            d[1] = wrap_angle(f(&pose, &l1)[1] - f(&pose, &l0)[1]) / (2.0 * eps);
            for r in 0..3 {
                assert!((hl[(r, c)] - d[r]).abs() < 1e-6, "landmark d[{r}]/d[{c}]");
            }
        }
    }
}

#[test]
fn sampled_poses_reproduce_their_measurement() {
    let mount = Pose2::new(0.2, 0.05, -0.3);
    let mut rng = StdRng::seed_from_u64(2);
    let m = Landmark {
        id: 1,
        x: 2.0,
        y: -1.0,
        signature: 0.4,
    };
    let z = Measurement {
        range: 3.0,
        bearing: 0.7,
        signature: 0.4,
    };
    // With (almost) no noise every sample sees exactly z.
    let exact = FeatureModel::new(
        LandmarkParams {
            sigma_range: 1e-12,
            sigma_bearing: 1e-12,
            sigma_signature: 1e-12,
        },
        mount,
    )
    .unwrap();
    for _ in 0..200 {
        let p = exact.sample_pose(&z, &m, &mut rng);
        let e = exact.expected(&p, &m);
        assert!(
            (e.range - 3.0).abs() < 1e-9 && wrap_angle(e.bearing - 0.7).abs() < 1e-9,
            "{e:?}"
        );
    }
    // With noise the reproduced measurements scatter as the model says.
    let model = FeatureModel::new(params(), mount).unwrap();
    let (mut sr, mut sr2, mut sb) = (0.0, 0.0, 0.0);
    let n = 20_000;
    for _ in 0..n {
        let p = model.sample_pose(&z, &m, &mut rng);
        let e = model.expected(&p, &m);
        sr += e.range;
        sr2 += (e.range - 3.0).powi(2);
        sb += wrap_angle(e.bearing - 0.7);
    }
    let n = n as f64;
    assert!((sr / n - 3.0).abs() < 0.005);
    assert!(((sr2 / n).sqrt() / 0.1 - 1.0).abs() < 0.05);
    assert!((sb / n).abs() < 0.002);
    // A measurement so short that noisy ranges go negative: every sample still has r_hat > 0.
    let near = Measurement {
        range: 0.05,
        bearing: 0.0,
        signature: 0.4,
    };
    for _ in 0..1000 {
        let p = model.sample_pose(&near, &m, &mut rng);
        let s = p * mount;
        assert!((s.x - m.x).hypot(s.y - m.y) > 0.0);
    }
}

#[test]
fn chi_square_quantiles() {
    for (p, dof, want) in [
        (0.95, 1, 3.841_458_820_694_124),
        (0.95, 2, 5.991_464_547_107_979),
        (0.95, 3, 7.814_727_903_251_178),
        (0.99, 3, 11.344_866_730_144_373),
        (0.95, 6, 12.591_587_243_743_977),
        (0.95, 30, 43.772_971_825_742_19),
    ] {
        let got = chi_square_quantile(p, dof);
        assert!(
            (got - want).abs() < 1e-7 * want,
            "{p} {dof}: {got} vs {want}"
        );
    }
}

fn field(spacing: f64, rng: &mut StdRng) -> LandmarkMap {
    let mut ls = Vec::new();
    let mut id = 0;
    for i in 0..8 {
        for j in 0..8 {
            ls.push(Landmark {
                id,
                x: i as f64 * spacing + rng.random_range(-0.5..0.5),
                y: j as f64 * spacing + rng.random_range(-0.5..0.5),
                signature: 0.0,
            });
            id += 1;
        }
    }
    LandmarkMap::new(ls).unwrap()
}

#[test]
fn association_on_simulated_scenes() {
    let mut rng = StdRng::seed_from_u64(3);
    let p = LandmarkParams {
        sigma_range: 0.1,
        sigma_bearing: 0.02,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(p, Pose2::IDENTITY).unwrap();
    let (sxy, st) = (0.3, 3f64.to_radians());
    let cov = Matrix3::from_diagonal(&Vector3::new(sxy * sxy, sxy * sxy, st * st));
    let normal = Normal::new(0.0, 1.0).unwrap();
    // Per method: pairings to the wrong landmark, and true pairings left out.
    let mut wrong = [0usize; 4];
    let mut missed = [0usize; 4];
    let mut total = 0usize;
    let methods = AssociationMethod::ALL;
    for _ in 0..30 {
        let map = field(6.0, &mut rng);
        let truth = Pose2::new(
            rng.random_range(10.0..32.0),
            rng.random_range(10.0..32.0),
            rng.random_range(-PI..PI),
        );
        let seen = model.sample_measurements(&map, &truth, 2.0 * PI, 10.0, &mut rng);
        // The filter's estimate: the truth plus noise drawn from the covariance it reports.
        let estimate = Pose2::new(
            truth.x + sxy * normal.sample(&mut rng),
            truth.y + sxy * normal.sample(&mut rng),
            truth.theta + st * normal.sample(&mut rng),
        );
        let z: Vec<Measurement> = seen.iter().map(|(_, z)| *z).collect();
        total += z.len();
        for (k, &method) in methods.iter().enumerate() {
            let options = AssociationOptions::default()
                .with_method(method)
                .with_pose_covariance(cov);
            let a = associate(&model, &map, &estimate, &z, &options);
            assert_eq!(a.correspondences.len(), z.len());
            for ((id, _), got) in seen.iter().zip(&a.correspondences) {
                match got {
                    Some(g) if g != id => wrong[k] += 1,
                    None => missed[k] += 1,
                    _ => {}
                }
            }
            if method != AssociationMethod::MaximumLikelihood
                && method != AssociationMethod::NearestNeighbor
            {
                // One-to-one.
                let mut used: Vec<u32> = a.correspondences.iter().flatten().copied().collect();
                let before = used.len();
                used.sort_unstable();
                used.dedup();
                assert_eq!(used.len(), before, "{method:?} reused a landmark");
            }
        }
    }
    let rate = |c: usize| c as f64 / total as f64;
    eprintln!(
        "wrong: ml {:.3} nn {:.3} gnn {:.3} jcbb {:.3}; missed: nn {:.3} gnn {:.3} jcbb {:.3} (of {total})",
        rate(wrong[0]),
        rate(wrong[1]),
        rate(wrong[2]),
        rate(wrong[3]),
        rate(missed[1]),
        rate(missed[2]),
        rate(missed[3])
    );
    // 6 m spacing and a 0.3 m / 3 degree pose: pairings are rarely wrong; the 95% gates leave
    // out about 5% (individual tests) to 10% (JCBB's joint tests) of the true pairings.
    for k in 0..4 {
        assert!(
            rate(wrong[k]) < 0.02,
            "{:?} wrong {}",
            methods[k],
            rate(wrong[k])
        );
    }
    assert_eq!(missed[0], 0, "ML never refuses");
    for k in 1..4 {
        assert!(
            rate(missed[k]) < 0.12,
            "{:?} missed {}",
            methods[k],
            rate(missed[k])
        );
    }
}

#[test]
fn jcbb_rejects_what_is_individually_but_not_jointly_compatible() {
    // Two landmarks 1 m apart side by side ahead, observed with a small bearing noise; the pose
    // estimate is 1 m off sideways, with a large lateral uncertainty. Individually each
    // measurement could take either landmark; jointly only the true pairing is consistent.
    let p = LandmarkParams {
        sigma_range: 0.05,
        sigma_bearing: 0.01,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(p, Pose2::IDENTITY).unwrap();
    let map = LandmarkMap::new(vec![
        Landmark {
            id: 10,
            x: 5.0,
            y: 0.5,
            signature: 0.0,
        },
        Landmark {
            id: 11,
            x: 5.0,
            y: -0.5,
            signature: 0.0,
        },
        Landmark {
            id: 12,
            x: 9.0,
            y: 3.0,
            signature: 0.0,
        },
    ])
    .unwrap();
    let truth = Pose2::IDENTITY;
    let z: Vec<Measurement> = map.iter().map(|l| model.expected(&truth, l)).collect();
    let estimate = Pose2::new(0.0, 1.0, 0.0);
    let cov = Matrix3::from_diagonal(&Vector3::new(0.01, 0.3, 0.001));
    let options = AssociationOptions::default()
        .with_method(AssociationMethod::Jcbb)
        .with_pose_covariance(cov);
    let a = associate(&model, &map, &estimate, &z, &options);
    assert_eq!(
        a.correspondences,
        vec![Some(10), Some(11), Some(12)],
        "{a:?}"
    );
    assert!(a.nodes > 0 && !a.fell_back);
    let nn = associate(
        &model,
        &map,
        &estimate,
        &z,
        &options.with_method(AssociationMethod::NearestNeighbor),
    );
    assert_ne!(
        nn.correspondences, a.correspondences,
        "the nearest neighbour is fooled here"
    );
    // A tiny budget falls back to the global nearest neighbour.
    let tiny = associate(&model, &map, &estimate, &z, &options.with_work_budget(1));
    assert!(tiny.fell_back);
}

#[test]
fn global_nearest_neighbour_equals_brute_force() {
    let mut rng = StdRng::seed_from_u64(4);
    let p = LandmarkParams {
        sigma_range: 0.3,
        sigma_bearing: 0.1,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(p, Pose2::IDENTITY).unwrap();
    let gate = chi_square_quantile(0.95, 3);
    for _ in 0..40 {
        let map = LandmarkMap::new(
            (0..5)
                .map(|id| Landmark {
                    id,
                    x: rng.random_range(1.0..5.0),
                    y: rng.random_range(-2.0..2.0),
                    signature: 0.0,
                })
                .collect(),
        )
        .unwrap();
        let z: Vec<Measurement> = (0..4)
            .map(|_| Measurement {
                range: rng.random_range(1.0..5.0),
                bearing: rng.random_range(-0.8..0.8),
                signature: 0.0,
            })
            .collect();
        let pose = Pose2::IDENTITY;
        let d2 = |i: usize, j: usize| {
            let l = &map.landmarks()[j];
            let s = model.innovation_covariance(&pose, l, &Matrix3::zeros());
            mahalanobis_squared(&model.innovation(&z[i], &model.expected(&pose, l)), &s).unwrap()
        };
        // Brute force over every one-to-one assignment (each measurement: a landmark or none).
        fn search(
            i: usize,
            used: &mut Vec<bool>,
            cost: f64,
            best: &mut f64,
            d2: &dyn Fn(usize, usize) -> f64,
            gate: f64,
            n: usize,
        ) {
            if i == n {
                *best = best.min(cost);
                return;
            }
            search(i + 1, used, cost + gate, best, d2, gate, n);
            for j in 0..used.len() {
                let d = d2(i, j);
                if !used[j] && d <= gate {
                    used[j] = true;
                    search(i + 1, used, cost + d, best, d2, gate, n);
                    used[j] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        search(0, &mut vec![false; 5], 0.0, &mut best, &d2, gate, 4);
        let a = associate(
            &model,
            &map,
            &pose,
            &z,
            &AssociationOptions::default().with_method(AssociationMethod::GlobalNearestNeighbor),
        );
        let cost: f64 = a
            .correspondences
            .iter()
            .enumerate()
            .map(|(i, c)| match c {
                Some(id) => d2(i, map.landmarks().iter().position(|l| l.id == *id).unwrap()),
                None => gate,
            })
            .sum();
        assert!(
            (cost - best).abs() < 1e-9,
            "hungarian {cost} vs brute force {best}"
        );
    }
}

/// Each landmark measured once from `truth`, range and bearing noise `(sigma_r, sigma_b)`.
fn noisy_measurements(
    model: &FeatureModel,
    truth: &Pose2,
    landmarks: &[Landmark],
    (sigma_r, sigma_b): (f64, f64),
    rng: &mut StdRng,
) -> Vec<Measurement> {
    let (nr, nb) = (
        Normal::new(0.0, sigma_r).unwrap(),
        Normal::new(0.0, sigma_b).unwrap(),
    );
    landmarks
        .iter()
        .map(|l| {
            let e = model.expected(truth, l);
            Measurement {
                range: e.range + nr.sample(rng),
                bearing: e.bearing + nb.sample(rng),
                signature: 0.0,
            }
        })
        .collect()
}

#[test]
fn large_associations_stay_within_their_work_bound_and_pair_everything() {
    // 400 landmarks on a 2 m grid, each measured once from the centre, the pose known to 0.3 m
    // and 3 degrees: the work is bounded (at most 9 budgets: one for the whole search, eight for
    // the clusters after it) and every measurement is paired, rightly.
    let model = FeatureModel::new(
        LandmarkParams {
            sigma_range: 0.05,
            sigma_bearing: 0.01,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(400);
    let landmarks: Vec<Landmark> = (0..400)
        .map(|i| Landmark {
            id: i,
            x: (i % 20) as f64 * 2.0 + rng.random_range(-0.3..0.3),
            y: (i / 20) as f64 * 2.0 + rng.random_range(-0.3..0.3),
            signature: 0.0,
        })
        .collect();
    let truth = Pose2::new(19.0, 19.0, 0.3);
    let z = noisy_measurements(&model, &truth, &landmarks, (0.05, 0.01), &mut rng);
    let map = LandmarkMap::new(landmarks).unwrap();
    let cov = Matrix3::from_diagonal(&Vector3::new(0.09, 0.09, 3f64.to_radians().powi(2)));
    let estimate = Pose2::new(19.05, 18.95, 0.305);
    for method in AssociationMethod::ALL {
        let options = AssociationOptions::default()
            .with_method(method)
            .with_pose_covariance(cov)
            .with_work_budget(200_000);
        let a = associate(&model, &map, &estimate, &z, &options);
        // The whole search's budget, then eight across the clusters (each overrun by at most the
        // one pairing it stopped on).
        assert!(a.work <= 10 * 200_000, "{method:?}: {} work", a.work);
        let right = a
            .correspondences
            .iter()
            .enumerate()
            .filter(|(i, c)| **c == Some(*i as u32))
            .count();
        assert!(right >= 390, "{method:?}: {right} of 400 paired rightly");
    }
}

/// 1500 landmarks uniform over the plane (one per 9.6 m^2), all measured from the centre by a
/// sharp sensor (0.1 m, 0.01 rad) with a shared pose uncertainty (0.2 m, 0.2 m, 0.03 rad): far
/// landmarks' gates span their neighbours, the whole search runs past its budget and the big
/// cluster past its own. Both joint tests stay within their work bound and keep what the
/// clusters decided jointly compatible: they pair nearly every measurement (a GNN fallback
/// added unchecked once made every later cluster's search fail, 196 of 1500 paired) and
/// nearly all rightly, more than GNN alone.
#[test]
fn a_uniform_field_of_1500_landmarks_is_associated_within_the_work_bound() {
    let model = FeatureModel::new(
        LandmarkParams {
            sigma_range: 0.1,
            sigma_bearing: 0.01,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .unwrap();
    let n = 1500;
    let mut rng = StdRng::seed_from_u64(2500);
    let side = (9.6 * n as f64).sqrt();
    let landmarks: Vec<Landmark> = (0..n)
        .map(|id| Landmark {
            id,
            x: rng.random_range(0.0..side),
            y: rng.random_range(0.0..side),
            signature: 0.0,
        })
        .collect();
    let truth = Pose2::new(side / 2.0, side / 2.0, 0.3);
    let z = noisy_measurements(&model, &truth, &landmarks, (0.1, 0.01), &mut rng);
    let map = LandmarkMap::new(landmarks).unwrap();
    let sigma = Vector3::new(0.2, 0.2, 0.03);
    let cov = Matrix3::from_diagonal(&sigma.component_mul(&sigma));
    let estimate = Pose2::new(truth.x + 0.15, truth.y - 0.1, truth.theta + 0.02);
    let count = |a: &sensor_models_features::Association| {
        let paired = a.correspondences.iter().flatten().count();
        let right = a
            .correspondences
            .iter()
            .enumerate()
            .filter(|(i, c)| **c == Some(*i as u32))
            .count();
        (paired, right)
    };
    let options = AssociationOptions::default().with_pose_covariance(cov);
    let gnn = associate(
        &model,
        &map,
        &estimate,
        &z,
        &options.with_method(AssociationMethod::GlobalNearestNeighbor),
    );
    let (_, gnn_right) = count(&gnn);
    for test in [JointTest::Relinearized, JointTest::Linear] {
        let a = associate(&model, &map, &estimate, &z, &options.with_joint_test(test));
        assert!(
            a.work <= 10 * options.work_budget,
            "{test:?}: {} work",
            a.work
        );
        let (paired, right) = count(&a);
        assert!(paired >= n as usize * 95 / 100, "{test:?}: {paired} paired");
        assert!(
            right * 100 >= paired * 97,
            "{test:?}: {right} of {paired} right"
        );
        assert!(
            right > gnn_right,
            "{test:?}: {right} right, GNN {gnn_right}"
        );
    }
}

/// The sensor much sharper than the pose prior (issue 18): 5 cm and 0.01 rad against 0.7 m and
/// 0.1 rad, a 4 m lattice seen to 9 m, ten scenes. Linearised at the believed pose the joint
/// test fails many true hypotheses and JCBB leaves pairings out (127 of 162 right here);
/// relinearized at each hypothesis' own estimate it keeps at least as many as gated nearest
/// neighbour (153 and 151), none wrong. 95% gates leave out about 5% of true pairings by design
/// (nearest neighbour's individual gate alone), so the share right is asserted at 90%.
#[test]
fn relinearized_jcbb_keeps_the_true_pairings_of_a_sharp_sensor() {
    let model = FeatureModel::new(
        LandmarkParams {
            sigma_range: 0.05,
            sigma_bearing: 0.01,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .unwrap();
    let (sxy, st) = (0.7, 0.1);
    let cov = Matrix3::from_diagonal(&Vector3::new(sxy * sxy, sxy * sxy, st * st));
    let normal = Normal::new(0.0, 1.0).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    let lattice: Vec<Landmark> = (0..100)
        .map(|id| Landmark {
            id,
            x: (id % 10) as f64 * 4.0,
            y: (id / 10) as f64 * 4.0,
            signature: 0.0,
        })
        .collect();
    let map = LandmarkMap::new(lattice).unwrap();
    // Right pairings per joint test, and wrong ones; and nearest neighbour's right ones.
    let (mut right, mut wrong, mut nn_right, mut total) = ([0usize; 2], [0usize; 2], 0, 0);
    for _ in 0..10 {
        let truth = Pose2::new(
            rng.random_range(11.0..25.0),
            rng.random_range(11.0..25.0),
            rng.random_range(-PI..PI),
        );
        let seen = model.sample_measurements(&map, &truth, 2.0 * PI, 9.0, &mut rng);
        let estimate = Pose2::new(
            truth.x + sxy * normal.sample(&mut rng),
            truth.y + sxy * normal.sample(&mut rng),
            wrap_angle(truth.theta + st * normal.sample(&mut rng)),
        );
        let z: Vec<Measurement> = seen.iter().map(|(_, z)| *z).collect();
        total += z.len();
        let count = |a: &sensor_models_features::Association| {
            let r = seen
                .iter()
                .zip(&a.correspondences)
                .filter(|((id, _), got)| **got == Some(*id))
                .count();
            let w = seen
                .iter()
                .zip(&a.correspondences)
                .filter(|((id, _), got)| got.is_some_and(|g| g != *id))
                .count();
            (r, w)
        };
        for (k, test) in [JointTest::Relinearized, JointTest::Linear]
            .into_iter()
            .enumerate()
        {
            let options = AssociationOptions::default()
                .with_method(AssociationMethod::Jcbb)
                .with_pose_covariance(cov)
                .with_joint_test(test);
            let (r, w) = count(&associate(&model, &map, &estimate, &z, &options));
            right[k] += r;
            wrong[k] += w;
        }
        let nn = AssociationOptions::default()
            .with_method(AssociationMethod::NearestNeighbor)
            .with_pose_covariance(cov);
        nn_right += count(&associate(&model, &map, &estimate, &z, &nn)).0;
    }
    eprintln!(
        "of {total}: relinearized {} right {} wrong, linear {} right {} wrong, nn {nn_right} right",
        right[0], wrong[0], right[1], wrong[1]
    );
    assert!(total > 120, "{total} pairings");
    assert_eq!(wrong[0], 0);
    assert!(right[0] as f64 >= 0.9 * total as f64);
    assert!(right[1] + 20 < right[0], "the linear test leaves more out");
    assert!(right[0] >= nn_right);
}

/// A bias moves every expected measurement by itself, leaves the Jacobians alone, and the
/// samplers agree with it: measurements sampled with the bias score best under the biased
/// model, and Table 6.5's poses drawn from a biased measurement sit at the unbiased range.
#[test]
fn a_sensor_bias_shifts_the_expected_measurement_and_the_samplers_follow() {
    let plain = FeatureModel::new(params(), Pose2::IDENTITY).unwrap();
    let biased = plain.with_bias(-0.056, 0.01).unwrap();
    let l = Landmark {
        id: 1,
        x: 3.0,
        y: 4.0,
        signature: 0.2,
    };
    let pose = Pose2::new(0.0, 0.0, 0.3);
    let (a, b) = (plain.expected(&pose, &l), biased.expected(&pose, &l));
    assert!((b.range - a.range + 0.056).abs() < 1e-12);
    assert!((wrap_angle(b.bearing - a.bearing) - 0.01).abs() < 1e-12);
    assert_eq!(
        plain.jacobian_pose(&pose, &l),
        biased.jacobian_pose(&pose, &l)
    );
    let map = LandmarkMap::new(vec![l]).unwrap();
    let mut rng = StdRng::seed_from_u64(8);
    let (mut sum_r, mut ll_biased, mut ll_plain, n) = (0.0, 0.0, 0.0, 4000);
    for _ in 0..n {
        let (_, z) = biased.sample_measurements(&map, &pose, 2.0 * PI, 20.0, &mut rng)[0];
        sum_r += z.range - a.range;
        ll_biased += biased.log_likelihood(&z, &pose, &l);
        ll_plain += plain.log_likelihood(&z, &pose, &l);
    }
    assert!(ll_biased > ll_plain, "{ll_biased} vs {ll_plain}");
    // The mean range error is the bias (standard error 0.1 / sqrt(4000) = 0.0016 m).
    assert!(
        (sum_r / n as f64 + 0.056).abs() < 0.007,
        "{}",
        sum_r / n as f64
    );
    let z = biased.expected(&pose, &l);
    let d: f64 = (0..2000)
        .map(|_| {
            let p = biased.sample_pose(&z, &l, &mut rng);
            (l.x - p.x).hypot(l.y - p.y)
        })
        .sum::<f64>()
        / 2000.0;
    assert!((d - 5.0).abs() < 0.01, "{d}");
    assert!(plain.with_bias(f64::NAN, 0.0).is_err());
}
