//! `sensor-models map build` and `sensor-models evaluate`: maps from logs, and every model
//! scored on real scans.

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde_json::json;

use sensor_models::ScanModel;
use sensor_models::beam::{
    BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation, pairs_from_scans,
};
use sensor_models::likelihood_field::{
    AmclAggregation, AmclLikelihoodField, FieldOptions, LearnOptions, LikelihoodField,
    LikelihoodFieldParams, learn_from_scans,
};
use sensor_models::maps::{LoadOptions, OccupancyGrid, Pose2, load_map, save_map};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, MapBuildOptions, RangeCaster, RangeScan, Reading,
    build_caster, build_map,
};

use crate::args::{self, JsonOutput};
use crate::commands::shared::{ScanSubset, log_scans};
use crate::error::CliError;

/// `map build --carmen LOG --resolution R [--scans ...] --out MAP.yaml`.
#[derive(clap::Args, Debug)]
pub struct MapBuildArgs {
    /// The CARMEN log (FLASER / ROBOTLASER1; .gz allowed).
    #[arg(long)]
    carmen: PathBuf,
    /// Cell side, metres.
    #[arg(long, value_parser = args::positive)]
    resolution: f64,
    /// Which scans to use.
    #[arg(long, value_enum, default_value = "all")]
    scans: ScanSubset,
    /// Readings at or beyond this (metres) are max range (default 81.6).
    #[arg(long, value_parser = args::positive)]
    max_range: Option<f64>,
    /// The map to write (.yaml + .pgm, or .json).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    output: JsonOutput,
}

/// Runs `map build`.
pub fn map_build(a: &MapBuildArgs) -> Result<(), CliError> {
    let (json, out) = (a.output.json, a.out.as_path());
    crate::commands::map::refuse_overwriting_inputs(&[a.carmen.as_path()], out)?;
    let (scans, _) = log_scans(&a.carmen, a.max_range, a.scans)?;
    let options = MapBuildOptions::default().with_resolution(a.resolution);
    let grid = build_map(&scans, &options).map_err(crate::error::raycast_flags)?;
    save_map(&grid, out)?;
    if json {
        let mut s = crate::commands::map::summary(&grid);
        s["scans"] = json!(scans.len());
        s["written"] = json!(out.display().to_string());
        outln!("{s}");
    } else {
        crate::commands::map::print_summary(
            &format!("{} (from {} scans)", out.display(), scans.len()),
            &grid,
        );
    }
    Ok(())
}

/// One model under evaluation.
struct Candidate<'a> {
    name: String,
    default: Box<dyn ScanModel + 'a>,
    learned: Box<dyn ScanModel + 'a>,
    /// Whether a max-range reading counts as a beam (the beam model scores it; the likelihood
    /// field skips it).
    counts_max_range: bool,
}

fn beams_counted(
    scan: &RangeScan,
    beams: &[usize],
    max_range: f64,
    counts_max_range: bool,
) -> usize {
    beams
        .iter()
        .filter(|&&k| match scan.reading(k) {
            Reading::Valid(z) => counts_max_range || !Reading::reaches(z, max_range),
            Reading::MaxRange => counts_max_range,
            Reading::Invalid => false,
        })
        .count()
}

/// `evaluate --map MAP --carmen LOG`.
#[derive(clap::Args, Debug)]
pub struct EvaluateArgs {
    /// The map (built from other scans of the same log, e.g. `map build --scans even`).
    #[arg(long)]
    map: PathBuf,
    /// The CARMEN log with corrected poses.
    #[arg(long)]
    carmen: PathBuf,
    /// Which scans to evaluate; the others train the learned parameters.
    #[arg(long = "scans", value_enum, default_value = "odd")]
    subset: ScanSubset,
    /// Evaluate every K-th scan of that half (K >= 1).
    #[arg(long, default_value = "5")]
    every: NonZeroUsize,
    /// Use every K-th beam (K >= 1).
    #[arg(long, default_value = "4")]
    beam_step: NonZeroUsize,
    /// Readings at or beyond this (metres) are max range (default 81.6).
    #[arg(long, value_parser = args::positive)]
    max_range: Option<f64>,
    /// Random seed of the perturbed poses.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    output: JsonOutput,
}

/// Runs `evaluate`.
pub fn evaluate(args: &EvaluateArgs) -> Result<(), CliError> {
    let json = args.output.json;
    let grid: OccupancyGrid = load_map(&args.map, LoadOptions::default())?;
    let (all, range) = log_scans(&args.carmen, args.max_range, ScanSubset::All)?;
    let max_range = range;
    let held_out: Vec<(Pose2, RangeScan)> = all
        .iter()
        .enumerate()
        .filter(|(i, _)| args.subset.keeps(*i))
        .map(|(_, s)| s.clone())
        .collect::<Vec<_>>()
        .into_iter()
        .step_by(args.every.get())
        .collect();
    let training: Vec<(Pose2, RangeScan)> = all
        .iter()
        .enumerate()
        .filter(|(i, _)| !args.subset.keeps(*i))
        .map(|(_, s)| s.clone())
        .collect();
    if held_out.is_empty() {
        return Err(CliError::Argument {
            flag: "--scans".into(),
            message: "no scan to evaluate".into(),
        });
    }
    // Parameters: defaults, and learned by EM on the other scans.
    let beam_default = BeamParams {
        z_hit: 0.8,
        z_short: 0.1,
        z_max: 0.05,
        z_rand: 0.05,
        sigma_hit: 0.2,
        lambda_short: 0.1,
        max_range,
    };
    let lf_default = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.2,
        max_range,
        distance_cap: None,
    };
    let casters: Vec<(CasterKind, Box<dyn sensor_models::raycast::RangeCaster>)> = CasterKind::ALL
        .into_iter()
        .map(|k| Ok((k, build_caster(k, &grid, range, CasterOptions::default())?)))
        .collect::<Result<_, CliError>>()?;
    // The exact traversal gives z* for learning: the one already built for evaluation.
    let exact = casters
        .iter()
        .find(|(k, _)| *k == CasterKind::Dda)
        .map(|(_, c)| c.as_ref())
        .ok_or_else(|| CliError::Argument {
            flag: "--map".into(),
            message: "no exact caster".into(),
        })?;
    let beam_learned = if training.is_empty() {
        beam_default
    } else {
        // The same documented starts as `beam learn`, keeping the best final likelihood.
        sensor_models::beam::learn_from_pairs(
            &pairs_from_scans(exact, &training, max_range),
            max_range,
            sensor_models::beam::LearnOptions::default(),
        )?
        .params
    };
    let lf_learned = if training.is_empty() {
        lf_default
    } else {
        let mut p = learn_from_scans(&grid, &training, max_range, LearnOptions::default())?.params;
        // A floor of half a cell: on a map drawn from the same kind of scans, sigma collapses.
        p.sigma_hit = p.sigma_hit.max(grid.geometry().resolution() / 2.0);
        p
    };
    let default_scorer = BeamScorer::new(BeamModel::new(beam_default)?, Evaluation::Table);
    let learned_scorer = BeamScorer::new(BeamModel::new(beam_learned)?, Evaluation::Table);
    let lf_d = LikelihoodField::new(&grid, lf_default, FieldOptions::default())?;
    let lf_l = LikelihoodField::new(&grid, lf_learned, FieldOptions::default())?;
    let amcl_d = AmclLikelihoodField::new(
        &grid,
        LikelihoodFieldParams {
            z_hit: 0.5,
            z_rand: 0.5,
            distance_cap: Some(2.0),
            ..lf_default
        },
    )?;
    let amcl_l = AmclLikelihoodField::new(
        &grid,
        LikelihoodFieldParams {
            distance_cap: Some(2.0),
            ..lf_learned
        },
    )?;
    let mut candidates: Vec<Candidate<'_>> = Vec::new();
    // One caster serves both scorers (BeamScanModel borrows it).
    for (kind, caster) in &casters {
        let c: &dyn RangeCaster = caster.as_ref();
        candidates.push(Candidate {
            name: format!("beam ({kind})"),
            default: Box::new(BeamScanModel::new(default_scorer.clone(), c)),
            learned: Box::new(BeamScanModel::new(learned_scorer.clone(), c)),
            counts_max_range: true,
        });
    }
    candidates.push(Candidate {
        name: "likelihood field (book)".into(),
        default: Box::new(&lf_d),
        learned: Box::new(&lf_l),
        counts_max_range: false,
    });
    candidates.push(Candidate {
        name: "likelihood field (AMCL cube sum)".into(),
        default: Box::new(amcl_d.with_aggregation(AmclAggregation::CubeSum)),
        learned: Box::new(amcl_l.with_aggregation(AmclAggregation::CubeSum)),
        counts_max_range: false,
    });

    let levels = [(0.1, 2.0f64), (0.3, 5.0), (1.0, 15.0)];
    let mut offsets = Vec::new();
    for dx in -5..=5 {
        for dy in -5..=5 {
            for dt in -5..=5 {
                offsets.push((
                    dx as f64 * 0.1,
                    dy as f64 * 0.1,
                    (dt as f64 * 2.0).to_radians(),
                ));
            }
        }
    }
    let bar = ProgressBar::new((held_out.len() * candidates.len()) as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg:>34} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut results = Vec::new();
    for c in &candidates {
        bar.set_message(c.name.clone());
        let mut rng = StdRng::seed_from_u64(args.seed);
        let mut wins = [0usize; 3];
        let mut trials = [0usize; 3];
        let (mut pos_errors, mut heading_errors) = (Vec::new(), Vec::new());
        let (mut ll_default, mut ll_learned, mut counted) = (0.0, 0.0, 0usize);
        let (mut score_time, mut scored) = (0.0f64, 0usize);
        for (pose, scan) in &held_out {
            let beams =
                BeamSelection::Every(args.beam_step.get()).indices(scan.geometry().beam_count());
            // Discrimination.
            let mut poses = vec![*pose];
            for &(d, a) in &levels {
                for _ in 0..20 {
                    let dir: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    poses.push(Pose2::new(
                        pose.x + d * dir.cos(),
                        pose.y + d * dir.sin(),
                        pose.theta + sign * a.to_radians(),
                    ));
                }
            }
            let mut out = vec![0.0; poses.len()];
            let t = Instant::now();
            c.default
                .scan_log_likelihoods(scan, &beams, &poses, &mut out);
            score_time += t.elapsed().as_secs_f64();
            scored += poses.len();
            for (level, chunk) in out[1..].chunks(20).enumerate() {
                wins[level] += chunk.iter().filter(|&&v| out[0] > v).count();
                trials[level] += chunk.len();
            }
            // Predictive fit at the logged pose.
            let n = beams_counted(scan, &beams, max_range, c.counts_max_range);
            counted += n;
            ll_default += out[0];
            let mut one = [0.0];
            c.learned
                .scan_log_likelihoods(scan, &beams, &[*pose], &mut one);
            ll_learned += one[0];
            // Localization by a local grid search.
            let search: Vec<Pose2> = offsets
                .iter()
                .map(|&(dx, dy, dt)| Pose2::new(pose.x + dx, pose.y + dy, pose.theta + dt))
                .collect();
            let mut scores = vec![0.0; search.len()];
            c.default
                .scan_log_likelihoods(scan, &beams, &search, &mut scores);
            let best = scores
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0, |(i, _)| i);
            pos_errors.push(search[best].distance(pose));
            heading_errors.push(
                sensor_models::maps::wrap_angle(search[best].theta - pose.theta)
                    .abs()
                    .to_degrees(),
            );
            bar.inc(1);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let mut pe = pos_errors.clone();
        let mut he = heading_errors.clone();
        results.push(json!({
            "model": c.name,
            "discrimination": {
                "0.1 m, 2 deg": wins[0] as f64 / trials[0].max(1) as f64,
                "0.3 m, 5 deg": wins[1] as f64 / trials[1].max(1) as f64,
                "1 m, 15 deg": wins[2] as f64 / trials[2].max(1) as f64,
            },
            "localization": {
                "mean_position_error": mean(&pos_errors),
                "median_position_error": median(&mut pe),
                "mean_heading_error_deg": mean(&heading_errors),
                "median_heading_error_deg": median(&mut he),
            },
            "log_likelihood_per_beam": {
                "default": ll_default / counted.max(1) as f64,
                "learned": ll_learned / counted.max(1) as f64,
            },
            "us_per_scan": 1e6 * score_time / scored.max(1) as f64,
        }));
    }
    bar.finish_and_clear();
    let report = json!({
        "map": args.map.display().to_string(),
        "log": args.carmen.display().to_string(),
        "scans_evaluated": held_out.len(),
        "scans_for_learning": training.len(),
        "beam_step": args.beam_step,
        "max_range": max_range,
        "learned_beam": serde_json::to_value(beam_learned).unwrap_or_default(),
        "learned_likelihood_field": serde_json::to_value(lf_learned).unwrap_or_default(),
        "models": results,
    });
    if json {
        outln!("{report}");
        return Ok(());
    }
    outln!(
        "{} scans evaluated (every {} of the chosen half), {} scans for learning, every {} beam(s), max range {} m",
        held_out.len(),
        args.every,
        training.len(),
        args.beam_step,
        max_range
    );
    outln!(
        "| model | beats (0.1 m, 2 deg) | (0.3 m, 5 deg) | (1 m, 15 deg) | grid search error: mean m / median m / mean deg | ll per beam: default / learned | us per scan |"
    );
    outln!("|---|---|---|---|---|---|---|");
    for r in report["models"].as_array().into_iter().flatten() {
        let d = &r["discrimination"];
        let l = &r["localization"];
        let p = &r["log_likelihood_per_beam"];
        outln!(
            "| {} | {:.1}% | {:.1}% | {:.1}% | {:.3} / {:.3} / {:.2} | {:.3} / {:.3} | {:.2} |",
            r["model"].as_str().unwrap_or(""),
            100.0 * d["0.1 m, 2 deg"].as_f64().unwrap_or(f64::NAN),
            100.0 * d["0.3 m, 5 deg"].as_f64().unwrap_or(f64::NAN),
            100.0 * d["1 m, 15 deg"].as_f64().unwrap_or(f64::NAN),
            l["mean_position_error"].as_f64().unwrap_or(f64::NAN),
            l["median_position_error"].as_f64().unwrap_or(f64::NAN),
            l["mean_heading_error_deg"].as_f64().unwrap_or(f64::NAN),
            p["default"].as_f64().unwrap_or(f64::NAN),
            p["learned"].as_f64().unwrap_or(f64::NAN),
            r["us_per_scan"].as_f64().unwrap_or(f64::NAN),
        );
    }
    Ok(())
}
