//! `sensor-models beam density | score | sample | learn`.

use std::path::Path;

use rand::SeedableRng;
use serde_json::json;

use sensor_models::beam::{
    BeamModel, BeamParams, BeamScorer, EmOptions, Evaluation, learn, pairs_from_scans,
};
use sensor_models::maps::{LoadOptions, Pose2, load_map};
use sensor_models::raycast::{BeamSelection, CasterKind, CasterOptions, RangeScan, build_caster};

use crate::commands::shared::{ScanSubset, log_scans, print_log_likelihoods};
use crate::error::CliError;
use crate::input::{read_json, read_poses};
use crate::render::plot_beam_density;

/// Parses `--z`: comma-separated readings, or `start:stop:count` (evenly spaced, inclusive).
pub fn parse_readings(text: &str) -> Result<Vec<f64>, CliError> {
    let bad = |message: String| CliError::Argument {
        flag: "--z".into(),
        message,
    };
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() == 3 {
        let a: f64 = parts[0]
            .trim()
            .parse()
            .map_err(|_| bad(format!("`{}` is not a number", parts[0])))?;
        let b: f64 = parts[1]
            .trim()
            .parse()
            .map_err(|_| bad(format!("`{}` is not a number", parts[1])))?;
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad(format!("`{}` is not a count", parts[2])))?;
        if !(a.is_finite() && b.is_finite()) || n == 0 || n > 1_000_000 {
            return Err(bad(format!(
                "`{text}`: want finite bounds and 1 to 1000000 points"
            )));
        }
        return Ok((0..n)
            .map(|i| {
                if n == 1 {
                    a
                } else {
                    a + (b - a) * i as f64 / (n - 1) as f64
                }
            })
            .collect());
    }
    text.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("`{v}` is not a finite number")))
        })
        .collect()
}

/// Parses `--pose x,y,theta`.
pub fn parse_pose(text: &str) -> Result<Pose2, CliError> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| CliError::Argument {
            flag: "--pose".into(),
            message: format!("`{text}` is not x,y,theta"),
        })?;
    match v[..] {
        [x, y, t] if x.is_finite() && y.is_finite() && t.is_finite() => Ok(Pose2::new(x, y, t)),
        _ => Err(CliError::Argument {
            flag: "--pose".into(),
            message: format!("`{text}` is not three finite numbers x,y,theta"),
        }),
    }
}

/// `beam density`.
pub fn density(
    params: &Path,
    z_star: f64,
    readings: &str,
    plot: Option<&Path>,
    json: bool,
) -> Result<(), CliError> {
    let params = BeamParams::read(params)?;
    let model = BeamModel::new(params)?;
    if !z_star.is_finite() {
        return Err(CliError::Argument {
            flag: "--z-star".into(),
            message: format!("{z_star} is not finite"),
        });
    }
    let zs = parse_readings(readings)?;
    let c: Vec<_> = zs.iter().map(|&z| model.components(z, z_star)).collect();
    if let Some(path) = plot {
        plot_beam_density(&model, z_star, path)?;
    }
    if json {
        println!(
            "{}",
            json!({
                "density": c.iter().map(|c| c.total()).collect::<Vec<_>>(),
                "hit": c.iter().map(|c| c.hit).collect::<Vec<_>>(),
                "short": c.iter().map(|c| c.short).collect::<Vec<_>>(),
                "max": c.iter().map(|c| c.max).collect::<Vec<_>>(),
                "rand": c.iter().map(|c| c.rand).collect::<Vec<_>>(),
            })
        );
    } else {
        println!("z*  = {z_star} m, max_range = {} m", params.max_range);
        println!(
            "{:>10} {:>12} {:>12} {:>12} {:>12} {:>12}",
            "z", "p", "hit", "short", "max", "rand"
        );
        for (z, c) in zs.iter().zip(&c) {
            println!(
                "{z:>10.4} {:>12.6} {:>12.6} {:>12.6} {:>12.6} {:>12.6}",
                c.total(),
                c.hit,
                c.short,
                c.max,
                c.rand
            );
        }
        if let Some(p) = plot {
            println!("plot written to {}", p.display());
        }
    }
    Ok(())
}

/// What `beam score` needs.
pub struct ScoreArgs<'a> {
    /// The map.
    pub map: &'a Path,
    /// The parameters JSON.
    pub params: &'a Path,
    /// The scan JSON.
    pub scan: &'a Path,
    /// The poses JSON.
    pub poses: &'a Path,
    /// The caster.
    pub method: CasterKind,
    /// Every K-th beam.
    pub beam_step: usize,
    /// Exact density instead of the table.
    pub exact: bool,
}

/// `beam score`.
pub fn score(args: &ScoreArgs<'_>, json: bool) -> Result<(), CliError> {
    let grid = load_map(args.map, LoadOptions::default())?;
    let params = BeamParams::read(args.params)?;
    let model = BeamModel::new(params)?;
    let scan = RangeScan::read(args.scan)?;
    let poses = read_poses(args.poses)?;
    let caster = build_caster(
        args.method,
        &grid,
        params.max_range,
        CasterOptions::default(),
    )?;
    let evaluation = if args.exact {
        Evaluation::Exact
    } else {
        Evaluation::Table
    };
    let scorer = BeamScorer::new(model, evaluation);
    let beams = BeamSelection::Every(args.beam_step).indices(scan.geometry().beam_count());
    let mut out = vec![0.0; poses.len()];
    scorer.scan_log_likelihoods(caster.as_ref(), &scan, &beams, &poses, &mut out);
    let header = format!(
        "{} of {} beams, caster {}, {evaluation:?}",
        beams.len(),
        scan.geometry().beam_count(),
        caster.name()
    );
    print_log_likelihoods(&poses, &out, &header, json);
    Ok(())
}

/// `beam sample`: a scan JSON with the geometry of `scan`.
pub fn sample(
    map: &Path,
    params: &Path,
    scan: &Path,
    pose: &str,
    seed: u64,
    method: CasterKind,
) -> Result<(), CliError> {
    let grid = load_map(map, LoadOptions::default())?;
    let params = BeamParams::read(params)?;
    let model = BeamModel::new(params)?;
    let geometry = RangeScan::read(scan)?.geometry().clone();
    let pose = parse_pose(pose)?;
    let caster = build_caster(method, &grid, params.max_range, CasterOptions::default())?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let sampled = model.sample_scan(caster.as_ref(), &geometry, &pose, &mut rng);
    println!("{}", sampled.to_json_string());
    Ok(())
}

/// Where `beam learn` gets its pairs.
pub enum LearnSource<'a> {
    /// A JSON file of `[[z, z_star], ...]`.
    Pairs(&'a Path),
    /// A map and a CARMEN log with corrected poses.
    Log {
        /// The map.
        map: &'a Path,
        /// The log.
        carmen: &'a Path,
        /// Which scans.
        scans: ScanSubset,
    },
}

/// The Fig. 6.4 plot `beam learn --plot` draws: where, and around which z*.
pub struct FitPlot<'a> {
    /// The SVG file.
    pub path: &'a Path,
    /// The expected range to show.
    pub z_star: f64,
}

/// `beam learn`.
pub fn learn_params(
    source: LearnSource<'_>,
    max_range: Option<f64>,
    plot: Option<FitPlot<'_>>,
    json: bool,
) -> Result<(), CliError> {
    let (pairs, max_range) = match source {
        LearnSource::Pairs(path) => {
            let pairs: Vec<[f64; 2]> = read_json(path)?;
            let max_range = max_range.ok_or_else(|| CliError::Argument {
                flag: "--max-range".into(),
                message: "required with --pairs".into(),
            })?;
            (pairs, max_range)
        }
        LearnSource::Log { map, carmen, scans } => {
            let grid = load_map(map, LoadOptions::default())?;
            let (scans, range) = log_scans(carmen, max_range, scans)?;
            let r = range;
            let caster = build_caster(CasterKind::Dda, &grid, range, CasterOptions::default())?;
            (pairs_from_scans(caster.as_ref(), &scans, r), r)
        }
    };
    if !(max_range.is_finite() && max_range > 0.0) {
        return Err(CliError::Argument {
            flag: "--max-range".into(),
            message: format!("{max_range} is not a positive range"),
        });
    }
    let start = BeamParams {
        max_range,
        sigma_hit: (max_range / 100.0).max(0.05),
        lambda_short: 1.0,
        ..BeamParams::default()
    };
    let learned = learn(&pairs, max_range, start, EmOptions::default())?;
    if let Some(plot) = &plot {
        let model = BeamModel::new(learned.params)?;
        let window = (0.02 * max_range).max(0.05);
        crate::render::plot_beam_fit(&model, &pairs, plot.z_star, window, plot.path)?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&learned.params).unwrap_or_default()
        );
    } else {
        let p = learned.params;
        println!(
            "learned from {} pairs in {} EM iterations (mean log-likelihood {:.4})",
            learned.pairs,
            learned.iterations,
            learned
                .log_likelihood_trace
                .last()
                .copied()
                .unwrap_or(f64::NAN)
        );
        println!(
            "  z_hit {:.4}  z_short {:.4}  z_max {:.4}  z_rand {:.4}  sigma_hit {:.4} m  lambda_short {:.4} /m",
            p.z_hit, p.z_short, p.z_max, p.z_rand, p.sigma_hit, p.lambda_short
        );
        println!("{}", p.to_json_string());
    }
    Ok(())
}
