//! The landmark model on real data: UTIAS MRCLAM data set 7, robot 3, first 300 s
//! (`shared/data/landmarks/mrclam/`). Learns sigma_range and sigma_bearing from the residuals
//! against Vicon ground truth, measures how often each association method pairs correctly, and
//! how well the model's likelihood is calibrated:
//! `cargo run --release -p sensor-models-reports --bin mrclam_report [DIR]`.

use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use sensor_models::features::{
    AssociationMethod, AssociationOptions, Clutter, FeatureModel, LandmarkParams, Measurement,
    associate, bayes_association, chi_square_quantile, mahalanobis_squared,
};
use sensor_models::maps::{Landmark, LandmarkMap, Pose2, wrap_angle};

/// The camera's clutter: uniform over 0-6 m and its 60 degrees, `share` of the measurements.
fn camera_clutter(share: f64) -> Clutter {
    Clutter::uniform(share, 6.0, 60f64.to_radians())
}

/// The measurements taken at one time: the robot's true pose, and (subject or clutter, z).
type Group = (Pose2, Vec<(Option<u32>, Measurement)>);

fn rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    sensor_models_benches::number_rows(path)
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            sensor_models_benches::data_dir()
                .join("landmarks/mrclam/MRCLAM_Dataset7_Robot3_first300s")
        });
    let barcodes: HashMap<i64, i64> = rows(&dir.join("Barcodes.dat"))
        .into_iter()
        .map(|r| (r[1] as i64, r[0] as i64))
        .collect();
    let map = LandmarkMap::new(
        rows(&dir.join("Landmark_Groundtruth.dat"))
            .into_iter()
            .map(|r| Landmark {
                id: r[0] as u32,
                x: r[1],
                y: r[2],
                signature: 0.0,
            })
            .collect(),
    )
    .expect("unique landmark ids");
    let truth: Vec<Vec<f64>> = rows(&dir.join("Robot3_Groundtruth.dat"));
    let pose_at = |t: f64| sensor_models_benches::pose_at(&truth, t);
    // Measurements grouped by time: (pose, [(subject or None, measurement)]).
    let mut groups: Vec<Group> = Vec::new();
    let mut last_t = f64::NAN;
    let (mut robots, mut unknown) = (0, 0);
    for r in rows(&dir.join("Robot3_Measurement.dat")) {
        let (t, code, range, bearing) = (r[0], r[1] as i64, r[2], r[3]);
        let subject = barcodes.get(&code).copied();
        let id = match subject {
            Some(s) if (6..=20).contains(&s) => Some(s as u32),
            Some(_) => {
                robots += 1;
                continue; // other robots are not landmarks
            }
            None => {
                unknown += 1;
                None // unknown barcode: clutter
            }
        };
        let Some(pose) = pose_at(t) else { continue };
        let z = Measurement {
            range,
            bearing,
            signature: 0.0,
        };
        if t == last_t {
            if let Some(g) = groups.last_mut() {
                g.1.push((id, z));
            }
        } else {
            groups.push((pose, vec![(id, z)]));
            last_t = t;
        }
    }
    // Residuals against ground truth.
    let unit = FeatureModel::new(
        LandmarkParams {
            sigma_range: 1.0,
            sigma_bearing: 1.0,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .expect("valid");
    let mut dr = Vec::new();
    let mut db = Vec::new();
    for (pose, zs) in &groups {
        for (id, z) in zs {
            if let Some(l) = id.and_then(|i| map.get(i)) {
                let v = unit.innovation(z, &unit.expected(pose, l));
                if v[0].abs() < 0.5 && v[1].abs() < 0.3 {
                    dr.push(v[0]);
                    db.push(v[1]);
                }
            }
        }
    }
    let known: usize = groups
        .iter()
        .map(|(_, z)| z.iter().filter(|(i, _)| i.is_some()).count())
        .sum();
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        (
            mean,
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt(),
        )
    };
    let (bias_r, sigma_r) = stats(&dr);
    let (bias_b, sigma_b) = stats(&db);
    println!(
        "MRCLAM 7 / robot 3, first 300 s: {} measurement times, {known} of known landmarks, {unknown} of unknown barcodes (clutter), {robots} of other robots (dropped)",
        groups.len()
    );
    println!(
        "inliers (|dr| < 0.5 m, |db| < 0.3 rad): {} of {known}",
        dr.len()
    );
    let with = |k: usize| groups.iter().filter(|(_, z)| z.len() == k).count();
    println!(
        "measurements per time: one {}, two {}, three or more {} (of {})",
        with(1),
        with(2),
        groups.len() - with(1) - with(2),
        groups.len()
    );
    println!(
        "learned: sigma_range {sigma_r:.4} m (bias {bias_r:+.4}), sigma_bearing {sigma_b:.4} rad (bias {bias_b:+.4})"
    );
    let params = LandmarkParams {
        sigma_range: sigma_r,
        sigma_bearing: sigma_b,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(params, Pose2::IDENTITY).expect("valid");
    // Calibration: the share of true pairings inside the 2-D chi-square regions.
    let q = Matrix3::from_diagonal(&Vector3::new(sigma_r * sigma_r, sigma_b * sigma_b, 1.0));
    let mut d2s = Vec::new();
    for (pose, zs) in &groups {
        for (id, z) in zs {
            if let Some(l) = id.and_then(|i| map.get(i)) {
                let v = model.innovation(z, &model.expected(pose, l));
                let v2 = Vector3::new(v[0], v[1], 0.0);
                d2s.push(mahalanobis_squared(&v2, &q).unwrap_or(f64::INFINITY));
            }
        }
    }
    for p in [0.5, 0.9, 0.95, 0.99] {
        let g = chi_square_quantile(p, 2);
        let share = d2s.iter().filter(|&&d| d <= g).count() as f64 / d2s.len() as f64;
        println!(
            "calibration: {:.1}% of true pairings inside the {:.0}% region (ideal {:.0}%)",
            100.0 * share,
            100.0 * p,
            100.0 * p
        );
    }
    // Association.
    println!("| pose | ml | nn | gnn | jcbb |");
    println!("|---|---|---|---|---|");
    for (name, sxy, deg) in POSES {
        let shares = association_shares(&model, &map, &groups, sxy, deg, 0.95);
        println!(
            "| {name} | {:.1}% | {:.1}% | {:.1}% | {:.1}% |",
            shares[0], shares[1], shares[2], shares[3]
        );
    }
    split_in_time(&map, &groups, &unit);
}

/// The two pose settings of the association tables.
const POSES: [(&str, f64, f64); 2] = [
    ("ground truth, P = 0", 0.0, 0.0),
    ("truth + noise, 0.3 m / 5 deg, P known", 0.3, 5.0),
];

/// The share of measurements each method pairs right (ml, nn, gnn, jcbb; clutter is right when
/// left out), from the truth perturbed by `sxy` metres and `deg` degrees (seeded), gates at
/// `gate`.
fn association_shares(
    model: &FeatureModel,
    map: &LandmarkMap,
    groups: &[Group],
    sxy: f64,
    deg: f64,
    gate: f64,
) -> Vec<f64> {
    let st = f64::to_radians(deg);
    let cov = Matrix3::from_diagonal(&Vector3::new(sxy * sxy, sxy * sxy, st * st));
    association_shares_with(model, map, groups, (sxy, st), &cov, gate)
}

/// How many of the groups' measurements `pair` pairs right (clutter is right when left out), and
/// how many there are, each group's pose perturbed by `(sxy, stheta)` (metres, radians) drawn
/// from `rng` before `pair` sees it.
fn count_right(
    groups: &[Group],
    (sxy, st): (f64, f64),
    rng: &mut StdRng,
    mut pair: impl FnMut(&Pose2, &[Measurement]) -> Vec<Option<u32>>,
) -> (usize, usize) {
    let normal = Normal::new(0.0, 1.0).expect("valid");
    let (mut right, mut total) = (0usize, 0usize);
    for (pose, zs) in groups {
        let estimate = Pose2::new(
            pose.x + sxy * normal.sample(rng),
            pose.y + sxy * normal.sample(rng),
            pose.theta + st * normal.sample(rng),
        );
        let z: Vec<Measurement> = zs.iter().map(|(_, z)| *z).collect();
        for ((id, _), got) in zs.iter().zip(pair(&estimate, &z)) {
            total += 1;
            right += usize::from(*id == got);
        }
    }
    (right, total)
}

/// [`association_shares`] with the pose perturbed by `(sxy, stheta)` (metres, radians) and
/// `cov` as the association's pose covariance.
fn association_shares_with(
    model: &FeatureModel,
    map: &LandmarkMap,
    groups: &[Group],
    (sxy, st): (f64, f64),
    cov: &Matrix3<f64>,
    gate: f64,
) -> Vec<f64> {
    let cov = *cov;
    let mut rng = StdRng::seed_from_u64(5);
    let mut shares = Vec::new();
    for method in AssociationMethod::ALL {
        let options = AssociationOptions::default()
            .with_method(method)
            .with_pose_covariance(cov)
            .with_gate_probability(gate);
        let (right, total) = count_right(groups, (sxy, st), &mut rng, |estimate, z| {
            associate(model, map, estimate, z, &options).correspondences
        });
        shares.push(100.0 * right as f64 / total.max(1) as f64);
    }
    shares
}

/// Learned on the first half of the measurement times, scored on the second: the plain model,
/// then with the learned bias, then with sigmas scaled so that the training pairings fill the
/// gate's region as the model says they should (a calibrated gate), at 95% and 99.9% gates.
fn split_in_time(map: &LandmarkMap, groups: &[Group], unit: &FeatureModel) {
    let (train, test) = groups.split_at(groups.len() / 2);
    let residuals = |bias: [f64; 2]| -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        for (pose, zs) in train {
            for (id, z) in zs {
                if let Some(l) = id.and_then(|i| map.get(i)) {
                    let v = unit.innovation(z, &unit.expected(pose, l));
                    out.push([v[0] - bias[0], wrap_angle(v[1] - bias[1])]);
                }
            }
        }
        out
    };
    // Bias and spread from the training inliers (the tails would swamp a mean).
    let inliers: Vec<[f64; 2]> = residuals([0.0, 0.0])
        .into_iter()
        .filter(|v| v[0].abs() < 0.5 && v[1].abs() < 0.3)
        .collect();
    let n = inliers.len() as f64;
    let bias = [
        inliers.iter().map(|v| v[0]).sum::<f64>() / n,
        inliers.iter().map(|v| v[1]).sum::<f64>() / n,
    ];
    let sigma = [0, 1].map(|k| {
        (inliers
            .iter()
            .map(|v| (v[k] - bias[k]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    });
    // The calibration scale for gate probability p: the factor on both sigmas that puts a
    // share p of every training pairing (tails included) inside the chi-square region of p.
    let scale_for = |p: f64| -> f64 {
        let mut d2: Vec<f64> = residuals(bias)
            .iter()
            .map(|v| (v[0] / sigma[0]).powi(2) + (v[1] / sigma[1]).powi(2))
            .collect();
        d2.sort_by(f64::total_cmp);
        let q = d2[((p * d2.len() as f64) as usize).min(d2.len() - 1)];
        (q / chi_square_quantile(p, 2)).sqrt().max(1.0)
    };
    println!();
    println!(
        "time split: learned on {} measurement times, scored on the {} after them; bias {:+.4} m, {:+.4} rad; sigma {:.4} m, {:.4} rad",
        train.len(),
        test.len(),
        bias[0],
        bias[1],
        sigma[0],
        sigma[1]
    );
    // The ground truth's own error, learned from the training half: Vicon interpolated to a
    // measurement's time is off by a pose error that every measurement of that time shares (a
    // heading error turns every bearing alike). Per time with two or more inlier measurements,
    // the mean bearing (range) residual's variance beyond what the sensor's own noise gives it
    // (sigma^2 / n) is the heading (position) error's variance.
    let common = |k: usize| -> f64 {
        let (mut sum, mut noise, mut times) = (0.0, 0.0, 0usize);
        for (pose, zs) in train {
            let v: Vec<f64> = zs
                .iter()
                .filter_map(|(id, z)| {
                    let l = id.and_then(|i| map.get(i))?;
                    let v = unit.innovation(z, &unit.expected(pose, l));
                    let v = [v[0] - bias[0], wrap_angle(v[1] - bias[1])];
                    (v[0].abs() < 0.5 && v[1].abs() < 0.3).then_some(v[k])
                })
                .collect();
            if v.len() >= 2 {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                sum += m * m;
                noise += sigma[k] * sigma[k] / v.len() as f64;
                times += 1;
            }
        }
        ((sum - noise) / times.max(1) as f64).max(1e-8).sqrt()
    };
    let (truth_xy, truth_theta) = (common(0), common(1));
    println!(
        "the ground truth's own error (learned from the training half's common-mode residuals): {truth_xy:.4} m, {truth_theta:.4} rad"
    );
    let truth_cov = Matrix3::from_diagonal(&Vector3::new(
        truth_xy * truth_xy,
        truth_xy * truth_xy,
        truth_theta * truth_theta,
    ));
    println!("| model (learned on the first half) | gate | pose | ml | nn | gnn | jcbb |");
    println!("|---|---|---|---|---|---|---|");
    let params = |scale: f64| LandmarkParams {
        sigma_range: scale * sigma[0],
        sigma_bearing: scale * sigma[1],
        sigma_signature: 1.0,
    };
    let plain = FeatureModel::new(params(1.0), Pose2::IDENTITY).expect("valid");
    let biased = plain.with_bias(bias[0], bias[1]).expect("finite");
    for gate in [0.95, 0.999] {
        let scale = scale_for(gate);
        let calibrated = FeatureModel::new(params(scale), Pose2::IDENTITY)
            .expect("valid")
            .with_bias(bias[0], bias[1])
            .expect("finite");
        for (name, model) in [
            ("Gaussian".to_string(), &plain),
            ("+ bias".to_string(), &biased),
            (
                format!("+ bias, sigmas x {scale:.2} (calibrated)"),
                &calibrated,
            ),
        ] {
            for (pose, sxy, deg) in POSES {
                let s = association_shares(model, map, test, sxy, deg, gate);
                println!(
                    "| {name} | {:.1}% | {pose} | {:.1}% | {:.1}% | {:.1}% | {:.1}% |",
                    100.0 * gate,
                    s[0],
                    s[1],
                    s[2],
                    s[3]
                );
                if sxy == 0.0 {
                    let s = association_shares_with(model, map, test, (0.0, 0.0), &truth_cov, gate);
                    println!(
                        "| {name} | {:.1}% | ground truth, P = its learned error | {:.1}% | {:.1}% | {:.1}% | {:.1}% |",
                        100.0 * gate,
                        s[0],
                        s[1],
                        s[2],
                        s[3]
                    );
                }
            }
        }
    }
    // The Bayes bound for one time's measurements with the 0.3 m / 5 degree pose error: the
    // most any single-time association can expect to pair right under the model.
    let clutter_share = {
        let (c, n) = train.iter().fold((0usize, 0usize), |(c, n), (_, zs)| {
            (
                c + zs.iter().filter(|(id, _)| id.is_none()).count(),
                n + zs.len(),
            )
        });
        (c as f64 / n.max(1) as f64).max(1e-3)
    };
    let (sxy, st) = (0.3, 5f64.to_radians());
    let cov = Matrix3::from_diagonal(&Vector3::new(sxy * sxy, sxy * sxy, st * st));
    let calibrated = FeatureModel::new(params(scale_for(0.95)), Pose2::IDENTITY)
        .expect("valid")
        .with_bias(bias[0], bias[1])
        .expect("finite");
    println!();
    println!(
        "Bayes bound, truth + noise 0.3 m / 5 deg, P known (clutter share {:.2}%):",
        100.0 * clutter_share
    );
    for (name, model) in [("+ bias", &biased), ("+ bias, sigmas x 1.10", &calibrated)] {
        let mut rng = StdRng::seed_from_u64(5);
        let (right, total) = count_right(test, (sxy, st), &mut rng, |estimate, z| {
            bayes_association(model, map, estimate, &cov, z, camera_clutter(clutter_share))
                .map(|p| p.best)
                .unwrap_or_else(|e| panic!("the report's pose covariance: {e}"))
        });
        println!(
            "- {name}: {:.1}% of {total} measurements right at best",
            100.0 * right as f64 / total.max(1) as f64
        );
    }
}
