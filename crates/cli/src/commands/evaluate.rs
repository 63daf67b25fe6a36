//! `sensor-models map build` and `sensor-models evaluate`: maps from logs, and every model
//! scored on real scans.

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde_json::json;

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
use sensor_models::{PreparedScan, ScanModel};

use crate::args::{self, JsonOutput};
use crate::commands::cached_caster::CachedCaster;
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
    /// For the beam model: its caster and the default and learned scorers, so that each scan's
    /// expected ranges are cast once for both parameter sets.
    beam: Option<(&'a dyn RangeCaster, BeamScorer, BeamScorer)>,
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

/// The beam model learns from at most this many (z, z*) pairs per caster in `evaluate`.
const MAX_LEARNING_PAIRS: usize = 200_000;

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
    /// Evaluate at most this many scans: K is raised on long logs to stay within it.
    #[arg(long, default_value = "150")]
    max_scans: NonZeroUsize,
    /// Use every K-th beam (K >= 1).
    #[arg(long, default_value = "4")]
    beam_step: NonZeroUsize,
    /// Readings at or beyond this (metres) are max range (default 81.6).
    #[arg(long, value_parser = args::positive)]
    max_range: Option<f64>,
    /// Random seed of the perturbed poses.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The casters to evaluate the beam model over, comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = args::caster_kind,
          default_value = "bresenham,dda,ray-marching,cddt,pcddt,lut")]
    methods: Vec<CasterKind>,
    /// Memory budget of the lookup table, MiB; past it the `lut` caster is left out.
    #[arg(long, default_value_t = 256)]
    lut_budget_mib: u64,
    #[command(flatten)]
    output: JsonOutput,
}

/// Runs `evaluate`.
pub fn evaluate(args: &EvaluateArgs) -> Result<(), CliError> {
    let json = args.output.json;
    let grid: OccupancyGrid = load_map(&args.map, LoadOptions::default())?;
    let (all, range) = log_scans(&args.carmen, args.max_range, ScanSubset::All)?;
    let max_range = range;
    let chosen_half = (0..all.len()).filter(|&i| args.subset.keeps(i)).count();
    // Every K-th scan of the half, K raised when needed so that at most --max-scans are scored
    // (the run's time grows with them).
    let every = args
        .every
        .get()
        .max(chosen_half.div_ceil(args.max_scans.get()));
    let held_out: Vec<(Pose2, RangeScan)> = all
        .iter()
        .enumerate()
        .filter(|(i, _)| args.subset.keeps(*i))
        .map(|(_, s)| s.clone())
        .collect::<Vec<_>>()
        .into_iter()
        .step_by(every)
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
    // The casters asked for; a lookup table over its budget is left out, and said so.
    let mut casters: Vec<(CasterKind, Box<dyn RangeCaster>)> = Vec::new();
    let lut_budget = args.lut_budget_mib.saturating_mul(1 << 20);
    for &kind in &args.methods {
        if casters.iter().any(|(k, _)| *k == kind) {
            continue;
        }
        if kind == CasterKind::Lut {
            let bytes = sensor_models::raycast::LookupTableCaster::bytes_needed(
                &grid,
                sensor_models::raycast::DEFAULT_HEADING_BINS,
            );
            if bytes > lut_budget {
                eprintln!(
                    "sensor-models: lut left out: its table needs {} MiB, over --lut-budget-mib {}",
                    bytes >> 20,
                    args.lut_budget_mib
                );
                continue;
            }
        }
        let options = CasterOptions::default().with_lut_budget(lut_budget);
        casters.push((kind, build_caster(kind, &grid, range, options)?));
    }
    // The exact traversal gives z* for learning: the one built for evaluation, or its own.
    // Beam parameters learned per caster, through the z* of the caster they will be used with:
    // a binned caster's heading error is absorbed into sigma_hit, as it is when scoring.
    let mut beam_learned: Vec<(CasterKind, BeamParams)> = Vec::new();
    for (kind, caster) in &casters {
        let learned = if training.is_empty() {
            beam_default
        } else {
            // The same documented starts as `beam learn`, keeping the best final likelihood.
            // At most 200,000 pairs, evenly spread over the training scans: EM's estimates are
            // settled long before that, and six starts x six casters stay fast on long logs.
            let pairs = pairs_from_scans(caster.as_ref(), &training, max_range);
            let step = pairs.len().div_ceil(MAX_LEARNING_PAIRS).max(1);
            let pairs: Vec<[f64; 2]> = pairs.into_iter().step_by(step).collect();
            sensor_models::beam::learn_from_pairs(
                &pairs,
                max_range,
                sensor_models::beam::LearnOptions::default(),
            )?
            .params
        };
        beam_learned.push((*kind, learned));
    }
    let lf_learned = if training.is_empty() {
        lf_default
    } else {
        let mut p = learn_from_scans(&grid, &training, max_range, LearnOptions::default())?.params;
        // A floor of half a cell: on a map drawn from the same kind of scans, sigma collapses.
        p.sigma_hit = p.sigma_hit.max(grid.geometry().resolution() / 2.0);
        p
    };
    let default_scorer = BeamScorer::new(BeamModel::new(beam_default)?, Evaluation::Direct);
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
    for ((kind, caster), (_, learned)) in casters.iter().zip(&beam_learned) {
        let c: &dyn RangeCaster = caster.as_ref();
        let learned_scorer = BeamScorer::new(BeamModel::new(*learned)?, Evaluation::Direct);
        candidates.push(Candidate {
            name: format!("beam ({kind})"),
            default: Box::new(BeamScanModel::new(default_scorer.clone(), c)),
            learned: Box::new(BeamScanModel::new(learned_scorer.clone(), c)),
            counts_max_range: true,
            beam: Some((c, default_scorer.clone(), learned_scorer)),
        });
    }
    candidates.push(Candidate {
        name: "likelihood field (book)".into(),
        default: Box::new(&lf_d),
        learned: Box::new(&lf_l),
        counts_max_range: false,
        beam: None,
    });
    candidates.push(Candidate {
        name: "likelihood field (AMCL cube sum)".into(),
        default: Box::new(amcl_d.with_aggregation(AmclAggregation::CubeSum)),
        learned: Box::new(amcl_l.with_aggregation(AmclAggregation::CubeSum)),
        counts_max_range: false,
        beam: None,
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
        // [default, learned]: the same perturbed poses and grid for both parameter sets.
        let mut wins = [[0usize; 3]; 2];
        let mut trials = [0usize; 3];
        let mut pos_errors: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        let mut heading_errors: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        let (mut ll, mut counted) = ([0.0f64; 2], 0usize);
        let (mut score_time, mut scored) = (0.0f64, 0usize);
        for (pose, scan) in &held_out {
            let beams =
                BeamSelection::Every(args.beam_step.get()).indices(scan.geometry().beam_count());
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
            let search: Vec<Pose2> = offsets
                .iter()
                .map(|&(dx, dy, dt)| Pose2::new(pose.x + dx, pose.y + dy, pose.theta + dt))
                .collect();
            counted += beams_counted(scan, &beams, max_range, c.counts_max_range);
            // The beam model's expected ranges do not depend on its parameters: cast them once
            // per scan for both sets (the time per scan is measured without this cache).
            let cached = c.beam.as_ref().map(|(caster, default, _)| {
                let mut out = vec![0.0; poses.len()];
                let t = Instant::now();
                default
                    .prepare_scan(*caster, scan, &beams)
                    .log_likelihoods(&poses, &mut out);
                score_time += t.elapsed().as_secs_f64();
                scored += poses.len();
                let all: Vec<Pose2> = poses.iter().chain(&search).copied().collect();
                CachedCaster::new(*caster, scan.geometry(), &beams, &all)
            });
            for (which, model) in [&c.default, &c.learned].into_iter().enumerate() {
                let prepared: Box<dyn PreparedScan + '_> = match (&c.beam, &cached) {
                    (Some((_, default, learned)), Some(cached)) => {
                        let scorer = if which == 0 { default } else { learned };
                        Box::new(scorer.prepare_scan(cached, scan, &beams))
                    }
                    _ => model.prepare(scan, &beams),
                };
                // Discrimination: the logged pose against perturbed ones.
                let mut out = vec![0.0; poses.len()];
                let t = Instant::now();
                prepared.log_likelihoods(&poses, &mut out);
                if which == 0 && c.beam.is_none() {
                    score_time += t.elapsed().as_secs_f64();
                    scored += poses.len();
                }
                for (level, chunk) in out[1..].chunks(20).enumerate() {
                    wins[which][level] += chunk.iter().filter(|&&v| out[0] > v).count();
                    if which == 0 {
                        trials[level] += chunk.len();
                    }
                }
                // Predictive fit at the logged pose.
                ll[which] += out[0];
                // Localization by a local grid search.
                let mut scores = vec![0.0; search.len()];
                prepared.log_likelihoods(&search, &mut scores);
                let best = scores
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(0, |(i, _)| i);
                pos_errors[which].push(search[best].distance(pose));
                heading_errors[which].push(
                    sensor_models::maps::wrap_angle(search[best].theta - pose.theta)
                        .abs()
                        .to_degrees(),
                );
            }
            bar.inc(1);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let median = |v: &[f64]| {
            let mut v = v.to_vec();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let discrimination = |w: &[usize; 3]| {
            json!({
                "0.1 m, 2 deg": w[0] as f64 / trials[0].max(1) as f64,
                "0.3 m, 5 deg": w[1] as f64 / trials[1].max(1) as f64,
                "1 m, 15 deg": w[2] as f64 / trials[2].max(1) as f64,
            })
        };
        let localization = |p: &[f64], h: &[f64]| {
            json!({
                "mean_position_error": mean(p),
                "median_position_error": median(p),
                "mean_heading_error_deg": mean(h),
                "median_heading_error_deg": median(h),
            })
        };
        results.push(json!({
            "model": c.name,
            "discrimination": discrimination(&wins[0]),
            "localization": localization(&pos_errors[0], &heading_errors[0]),
            "discrimination_learned": discrimination(&wins[1]),
            "localization_learned": localization(&pos_errors[1], &heading_errors[1]),
            "log_likelihood_per_beam": {
                "default": ll[0] / counted.max(1) as f64,
                "learned": ll[1] / counted.max(1) as f64,
            },
            "us_per_scan": 1e6 * score_time / scored.max(1) as f64,
        }));
    }
    bar.finish_and_clear();
    let report = json!({
        "map": args.map.display().to_string(),
        "log": args.carmen.display().to_string(),
        "scans_evaluated": held_out.len(),
        "every": every,
        "scans_for_learning": training.len(),
        "beam_step": args.beam_step,
        "max_range": max_range,
        "learned_beam_by_caster": beam_learned
            .iter()
            .map(|(k, p)| (k.name().to_string(), serde_json::to_value(p).unwrap_or_default()))
            .collect::<serde_json::Map<String, serde_json::Value>>(),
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
        every,
        training.len(),
        args.beam_step,
        max_range
    );
    outln!(
        "| model | params | beats (0.1 m, 2 deg) | (0.3 m, 5 deg) | (1 m, 15 deg) | grid search error: mean m / median m / mean deg | ll per beam | us per scan |"
    );
    outln!("|---|---|---|---|---|---|---|---|");
    for r in report["models"].as_array().into_iter().flatten() {
        let p = &r["log_likelihood_per_beam"];
        for (label, d, l, ll) in [
            (
                "default",
                &r["discrimination"],
                &r["localization"],
                &p["default"],
            ),
            (
                "learned",
                &r["discrimination_learned"],
                &r["localization_learned"],
                &p["learned"],
            ),
        ] {
            outln!(
                "| {} | {label} | {:.1}% | {:.1}% | {:.1}% | {:.3} / {:.3} / {:.2} | {:.3} | {:.2} |",
                r["model"].as_str().unwrap_or(""),
                100.0 * d["0.1 m, 2 deg"].as_f64().unwrap_or(f64::NAN),
                100.0 * d["0.3 m, 5 deg"].as_f64().unwrap_or(f64::NAN),
                100.0 * d["1 m, 15 deg"].as_f64().unwrap_or(f64::NAN),
                l["mean_position_error"].as_f64().unwrap_or(f64::NAN),
                l["median_position_error"].as_f64().unwrap_or(f64::NAN),
                l["mean_heading_error_deg"].as_f64().unwrap_or(f64::NAN),
                ll.as_f64().unwrap_or(f64::NAN),
                r["us_per_scan"].as_f64().unwrap_or(f64::NAN),
            );
        }
    }
    Ok(())
}
