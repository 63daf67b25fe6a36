//! The range-only model on real data: CMU's Plaza 2 (UWB beacons, RTK-GPS ground truth;
//! `shared/data/landmarks/plaza2/`). Residuals `range - |beacon - pose|` at the interpolated
//! true pose; the robust fit (`learn_range_only`: a Gaussian with a bias plus uniform outliers)
//! learned on the first half in time and scored on the second, against a plain Gaussian (mean
//! and standard deviation) learned on the same half:
//! `cargo run --release -p sensor-models-reports --bin plaza_report [DIR]`.

use std::collections::HashMap;
use std::path::PathBuf;

use sensor_models::features::{RangeOnlyModel, RangeOnlyParams, learn_range_only};
use sensor_models::maps::{Landmark, Pose2};

fn rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    sensor_models_benches::number_rows(path)
}

/// The normal quantile `z` with `P(|N(0, 1)| < z) = p`, by bisection on erf-free series:
/// the shares below are 0.5, 0.9, 0.95, 0.99 and their quantiles are tabulated.
const CENTRAL: [(f64, f64); 4] = [
    (0.5, 0.674_49),
    (0.9, 1.644_85),
    (0.95, 1.959_96),
    (0.99, 2.575_83),
];

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| sensor_models_benches::data_dir().join("landmarks/plaza2"));
    let beacons: HashMap<u32, Landmark> = rows(&dir.join("Plaza2_TL.txt"))
        .into_iter()
        .map(|r| {
            let id = r[0] as u32;
            (
                id,
                Landmark {
                    id,
                    x: r[1],
                    y: r[2],
                    signature: 0.0,
                },
            )
        })
        .collect();
    let truth = rows(&dir.join("Plaza2_GT.txt"));
    let pose_at = |t: f64| sensor_models_benches::pose_at(&truth, t);
    let unit = RangeOnlyModel::new(
        RangeOnlyParams {
            sigma_range: 1.0,
            bias: 0.0,
            outlier: 0.0,
            max_range: 1e6,
        },
        Pose2::IDENTITY,
    )
    .expect("valid");
    // (time, beacon, residual), and (time, beacon, range, pose) for association.
    let mut data: Vec<(f64, u32, f64)> = Vec::new();
    let mut readings: Vec<(f64, u32, f64, Pose2)> = Vec::new();
    for r in rows(&dir.join("Plaza2_TD.txt")) {
        let (t, beacon, range) = (r[0], r[2] as u32, r[3]);
        let (Some(pose), Some(l)) = (pose_at(t), beacons.get(&beacon)) else {
            continue;
        };
        data.push((t, beacon, range - unit.expected(&pose, l)));
        readings.push((t, beacon, range, pose));
    }
    readings.sort_by(|a, b| a.0.total_cmp(&b.0));
    data.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (train, test) = data.split_at(data.len() / 2);
    println!(
        "Plaza 2: {} ranges to {} beacons at the interpolated RTK-GPS pose; learned on the first {} (to t = {:.0} s), scored on the {} after",
        data.len(),
        beacons.len(),
        train.len(),
        train.last().map_or(0.0, |d| d.0),
        test.len()
    );
    let mut ids: Vec<u32> = beacons.keys().copied().collect();
    ids.sort_unstable();
    println!(
        "| beacon | ranges (train / test) | robust fit: bias | sigma | outliers | plain Gaussian: mean | sd | test mean ln p: robust | plain | median residual (test) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut all_rows = Vec::new();
    for who in ids.iter().map(|&i| Some(i)).chain([None]) {
        let pick = |set: &[(f64, u32, f64)]| -> Vec<f64> {
            set.iter()
                .filter(|d| who.is_none_or(|w| d.1 == w))
                .map(|d| d.2)
                .collect()
        };
        let (tr, te) = (pick(train), pick(test));
        if tr.len() < 10 || te.is_empty() {
            continue;
        }
        let fit = learn_range_only(&tr).expect("enough residuals");
        let n = tr.len() as f64;
        let mean = tr.iter().sum::<f64>() / n;
        let sd = (tr.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let (lo, hi) = tr
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        // The mixture's outlier uniform spans the training residuals' range.
        let span = hi - lo;
        let ln_robust = |v: f64| -> f64 {
            let g = (1.0 - fit.outlier) * (-0.5 * ((v - fit.bias) / fit.sigma_range).powi(2)).exp()
                / (fit.sigma_range * (2.0 * std::f64::consts::PI).sqrt());
            let u = if (lo..=hi).contains(&v) {
                fit.outlier / span
            } else {
                0.0
            };
            (g + u).max(1e-300).ln()
        };
        let ln_plain = |v: f64| -> f64 {
            -0.5 * ((v - mean) / sd).powi(2) - (sd * (2.0 * std::f64::consts::PI).sqrt()).ln()
        };
        let m = te.len() as f64;
        let mut sorted = te.clone();
        sorted.sort_by(f64::total_cmp);
        println!(
            "| {} | {} / {} | {:+.3} m | {:.3} m | {:.1}% | {:+.3} m | {:.3} m | {:.3} | {:.3} | {:+.3} m |",
            who.map_or("all".to_string(), |w| w.to_string()),
            tr.len(),
            te.len(),
            fit.bias,
            fit.sigma_range,
            100.0 * fit.outlier,
            mean,
            sd,
            te.iter().map(|&v| ln_robust(v)).sum::<f64>() / m,
            te.iter().map(|&v| ln_plain(v)).sum::<f64>() / m,
            sorted[sorted.len() / 2]
        );
        all_rows.push((who, fit, te, mean, sd, lo, hi));
    }
    // Association on the test half: which beacon answered, from the true pose (P = 0) and
    // from it perturbed by 1 m (P known), gated nearest neighbour at 99%.
    if let Some((_, fit, ..)) = all_rows.iter().find(|r| r.0.is_none()) {
        let landmarks: Vec<Landmark> = ids.iter().map(|i| beacons[i]).collect();
        let test_readings = &readings[readings.len() / 2..];
        println!();
        println!(
            "| association (test half, gated NN at 99%) | no bias (sigma: the training sd) | robust fit (bias, sigma) |"
        );
        println!("|---|---|---|");
        let n = readings.len() as f64;
        let train_res: Vec<f64> = data[..data.len() / 2].iter().map(|d| d.2).collect();
        let mean = train_res.iter().sum::<f64>() / (n / 2.0);
        let sd = (train_res.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n / 2.0)).sqrt();
        let model = |bias: f64, sigma: f64| {
            RangeOnlyModel::new(
                RangeOnlyParams {
                    sigma_range: sigma,
                    bias,
                    outlier: 0.0,
                    max_range: 1e6,
                },
                Pose2::IDENTITY,
            )
            .expect("valid")
        };
        let (plain, robust) = (model(0.0, sd), model(fit.bias, fit.sigma_range));
        for (name, sxy) in [
            ("true pose, P = 0", 0.0f64),
            ("1 m position error, P known", 1.0),
        ] {
            let cov = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
                sxy * sxy,
                sxy * sxy,
                0.01,
            ));
            let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(3);
            let mut shares = Vec::new();
            for m in [&plain, &robust] {
                let mut right = 0;
                for (_, beacon, range, pose) in test_readings {
                    let off = if sxy > 0.0 {
                        use rand::RngExt;
                        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                        Pose2::new(pose.x + sxy * a.cos(), pose.y + sxy * a.sin(), pose.theta)
                    } else {
                        *pose
                    };
                    let got = m.associate(&landmarks, &off, &cov, &[*range], 0.99);
                    right += usize::from(got[0] == Some(*beacon));
                }
                shares.push(100.0 * right as f64 / test_readings.len() as f64);
            }
            println!("| {name} | {:.1}% | {:.1}% |", shares[0], shares[1]);
        }
    }
    // Calibration on the test half (all beacons): the share of test residuals inside the
    // central intervals of each model, against what each model predicts for that interval.
    if let Some((_, fit, te, mean, sd, lo, hi)) = all_rows.iter().find(|r| r.0.is_none()) {
        println!();
        println!(
            "| interval (all beacons, test half) | robust: observed | robust: predicted | plain: observed | plain: predicted |"
        );
        println!("|---|---|---|---|---|");
        let share = |c: f64, half: f64| {
            te.iter().filter(|&&v| (v - c).abs() <= half).count() as f64 / te.len() as f64
        };
        for (p, z) in CENTRAL {
            let hw = z * fit.sigma_range;
            // The mixture's mass inside bias +- hw: the Gaussian's p, and the uniform's overlap.
            let overlap =
                ((fit.bias + hw).min(*hi) - (fit.bias - hw).max(*lo)).max(0.0) / (hi - lo);
            let predicted = (1.0 - fit.outlier) * p + fit.outlier * overlap;
            println!(
                "| central {:.0}% of the Gaussian | {:.1}% | {:.1}% | {:.1}% | {:.0}% |",
                100.0 * p,
                100.0 * share(fit.bias, hw),
                100.0 * predicted,
                100.0 * share(*mean, z * sd),
                100.0 * p
            );
        }
    }
}
