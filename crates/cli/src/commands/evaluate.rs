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
    AMCL_DEFAULT_DISTANCE_CAP, AmclAggregation, AmclLikelihoodField, FieldOptions, LearnOptions,
    LikelihoodField, LikelihoodFieldParams, learn_from_scans,
};
use sensor_models::maps::{LoadOptions, OccupancyGrid, Pose2, load_map, save_map};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, MapBuildOptions, RangeCaster, RangeScan, Reading,
    build_caster, build_map,
};
use sensor_models::{PreparedScan, ScanModel};

use crate::args::{self, JsonOutput};
use crate::commands::cached_caster::CachedCaster;
use crate::commands::shared::{LogInput, ScanSubset, log_scans};
use crate::error::CliError;

/// `map build --carmen LOG|--bag BAG --resolution R [--scans ...] --out MAP.yaml`.
#[derive(clap::Args, Debug)]
pub struct MapBuildArgs {
    /// The log (CARMEN FLASER / ROBOTLASER1, .gz allowed; or a bag with its ground truth).
    #[command(flatten)]
    log: LogInput,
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
    crate::commands::map::refuse_overwriting_inputs(&[a.log.path()], out)?;
    let (scans, _) = log_scans(&a.log.source()?, a.max_range, a.scans)?;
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

/// `evaluate --map MAP --carmen LOG|--bag BAG`.
#[derive(clap::Args, Debug)]
pub struct EvaluateArgs {
    /// The map (built from other scans of the same log, e.g. `map build --scans even`).
    #[arg(long)]
    map: PathBuf,
    /// The log with its true poses (a CARMEN log's corrected poses, or a bag's ground truth).
    #[command(flatten)]
    log: LogInput,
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

/// The held-out scans (every `every`-th of the chosen half) and the others, for learning.
struct Split {
    held_out: Vec<(Pose2, RangeScan)>,
    training: Vec<(Pose2, RangeScan)>,
    every: usize,
}

fn split_scans(args: &EvaluateArgs, all: &[(Pose2, RangeScan)]) -> Result<Split, CliError> {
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
    Ok(Split {
        held_out,
        training,
        every,
    })
}

/// Casters by kind.
type Casters = Vec<(CasterKind, Box<dyn RangeCaster>)>;

/// The casters asked for; a lookup table over its budget is left out, and said so.
fn build_casters(
    args: &EvaluateArgs,
    grid: &OccupancyGrid,
    range: f64,
) -> Result<Casters, CliError> {
    let mut casters: Casters = Vec::new();
    let lut_budget = args.lut_budget_mib.saturating_mul(1 << 20);
    for &kind in &args.methods {
        if casters.iter().any(|(k, _)| *k == kind) {
            continue;
        }
        if kind == CasterKind::Lut {
            let bytes = sensor_models::raycast::LookupTableCaster::bytes_needed(
                grid,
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
        casters.push((kind, build_caster(kind, grid, range, options)?));
    }
    Ok(casters)
}

/// Beam parameters learned per caster, through the z* of the caster they will be used with: a
/// binned caster's heading error is absorbed into sigma_hit, as it is when scoring. At most
/// [`MAX_LEARNING_PAIRS`] pairs, evenly spread over the training scans: EM's estimates are
/// settled long before that, and six starts x six casters stay fast on long logs.
fn learn_beam_per_caster(
    casters: &Casters,
    training: &[(Pose2, RangeScan)],
    beam_default: BeamParams,
    max_range: f64,
) -> Result<Vec<(CasterKind, BeamParams)>, CliError> {
    let mut learned = Vec::new();
    for (kind, caster) in casters {
        let params = if training.is_empty() {
            beam_default
        } else {
            let pairs = pairs_from_scans(caster.as_ref(), training, max_range);
            let step = pairs.len().div_ceil(MAX_LEARNING_PAIRS).max(1);
            let pairs: Vec<[f64; 2]> = pairs.into_iter().step_by(step).collect();
            sensor_models::beam::learn_from_pairs(
                &pairs,
                max_range,
                sensor_models::beam::LearnOptions::default(),
            )?
            .params
        };
        learned.push((*kind, params));
    }
    Ok(learned)
}

/// The likelihood field's parameters learned on the training scans, sigma floored at half a
/// cell (on a map drawn from the same kind of scans, sigma collapses).
fn learn_field(
    grid: &OccupancyGrid,
    training: &[(Pose2, RangeScan)],
    lf_default: LikelihoodFieldParams,
    max_range: f64,
) -> Result<LikelihoodFieldParams, CliError> {
    if training.is_empty() {
        return Ok(lf_default);
    }
    let mut p = learn_from_scans(grid, training, max_range, LearnOptions::default())?.params;
    p.sigma_hit = p.sigma_hit.max(grid.geometry().resolution() / 2.0);
    Ok(p)
}

/// The grid search's offsets: +-0.5 m every 0.1 m, +-10 degrees every 2 degrees.
fn search_offsets() -> Vec<(f64, f64, f64)> {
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
    offsets
}

/// The perturbation levels of the discrimination test: metres and degrees.
const LEVELS: [(f64, f64); 3] = [(0.1, 2.0), (0.3, 5.0), (1.0, 15.0)];

/// One candidate's tallies over the held-out scans, `[default, learned]`.
#[derive(Default)]
struct Tally {
    wins: [[usize; 3]; 2],
    trials: [usize; 3],
    pos_errors: [Vec<f64>; 2],
    heading_errors: [Vec<f64>; 2],
    ll: [f64; 2],
    counted: usize,
    score_time: f64,
    scored: usize,
}

/// The logged pose and 20 perturbed ones per level.
fn perturbed(pose: &Pose2, rng: &mut StdRng) -> Vec<Pose2> {
    let mut poses = vec![*pose];
    for &(d, a) in &LEVELS {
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
    poses
}

impl Tally {
    /// Scores one prepared scan (`which`: 0 default, 1 learned) at the perturbed poses and the
    /// grid search's.
    fn score(
        &mut self,
        which: usize,
        prepared: &dyn PreparedScan,
        pose: &Pose2,
        poses: &[Pose2],
        search: &[Pose2],
        timed: bool,
    ) {
        // Discrimination: the logged pose against perturbed ones.
        let mut out = vec![0.0; poses.len()];
        let t = Instant::now();
        prepared.log_likelihoods(poses, &mut out);
        if timed {
            self.score_time += t.elapsed().as_secs_f64();
            self.scored += poses.len();
        }
        for (level, chunk) in out[1..].chunks(20).enumerate() {
            self.wins[which][level] += chunk.iter().filter(|&&v| out[0] > v).count();
            if which == 0 {
                self.trials[level] += chunk.len();
            }
        }
        // Predictive fit at the logged pose.
        self.ll[which] += out[0];
        // Localization by a local grid search.
        let mut scores = vec![0.0; search.len()];
        prepared.log_likelihoods(search, &mut scores);
        let best = scores
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        self.pos_errors[which].push(search[best].distance(pose));
        self.heading_errors[which].push(
            sensor_models::maps::wrap_angle(search[best].theta - pose.theta)
                .abs()
                .to_degrees(),
        );
    }

    fn json(&self, name: &str) -> serde_json::Value {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let median = |v: &[f64]| sensor_models::localization::summary::median(v.to_vec());
        let trials = self.trials;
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
        json!({
            "model": name,
            "discrimination": discrimination(&self.wins[0]),
            "localization": localization(&self.pos_errors[0], &self.heading_errors[0]),
            "discrimination_learned": discrimination(&self.wins[1]),
            "localization_learned": localization(&self.pos_errors[1], &self.heading_errors[1]),
            "log_likelihood_per_beam": {
                "default": self.ll[0] / self.counted.max(1) as f64,
                "learned": self.ll[1] / self.counted.max(1) as f64,
            },
            "us_per_scan": 1e6 * self.score_time / self.scored.max(1) as f64,
        })
    }
}

/// One candidate over every held-out scan: its report.
fn evaluate_candidate(
    c: &Candidate<'_>,
    held_out: &[(Pose2, RangeScan)],
    args: &EvaluateArgs,
    max_range: f64,
    bar: &ProgressBar,
) -> serde_json::Value {
    let offsets = search_offsets();
    let mut rng = StdRng::seed_from_u64(args.seed);
    // [default, learned]: the same perturbed poses and grid for both parameter sets.
    let mut tally = Tally::default();
    for (pose, scan) in held_out {
        let beams =
            BeamSelection::Every(args.beam_step.get()).indices(scan.geometry().beam_count());
        let poses = perturbed(pose, &mut rng);
        let search: Vec<Pose2> = offsets
            .iter()
            .map(|&(dx, dy, dt)| Pose2::new(pose.x + dx, pose.y + dy, pose.theta + dt))
            .collect();
        tally.counted += beams_counted(scan, &beams, max_range, c.counts_max_range);
        // The beam model's expected ranges do not depend on its parameters: cast them once per
        // scan for both sets (the time per scan is measured without this cache).
        let cached = c.beam.as_ref().map(|(caster, default, _)| {
            let mut out = vec![0.0; poses.len()];
            let t = Instant::now();
            default
                .prepare_scan(*caster, scan, &beams)
                .log_likelihoods(&poses, &mut out);
            tally.score_time += t.elapsed().as_secs_f64();
            tally.scored += poses.len();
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
            let timed = which == 0 && c.beam.is_none();
            tally.score(which, prepared.as_ref(), pose, &poses, &search, timed);
        }
        bar.inc(1);
    }
    tally.json(&c.name)
}

/// The report for a person: one table row per model and parameter set.
fn print_report(report: &serde_json::Value, split: &Split, args: &EvaluateArgs, max_range: f64) {
    outln!(
        "{} scans evaluated (every {} of the chosen half), {} scans for learning, every {} beam(s), max range {} m",
        split.held_out.len(),
        split.every,
        split.training.len(),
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
}

/// Runs `evaluate`: every model with the typical parameters (`BeamParams::typical`,
/// `LikelihoodFieldParams::typical`; nav2's for AMCL's cube sum) and with parameters learned by
/// EM on the other half of the scans.
pub fn evaluate(args: &EvaluateArgs) -> Result<(), CliError> {
    let grid: OccupancyGrid = load_map(&args.map, LoadOptions::default())?;
    let (all, max_range) = log_scans(&args.log.source()?, args.max_range, ScanSubset::All)?;
    let split = split_scans(args, &all)?;
    let beam_default = BeamParams::typical(max_range);
    let lf_default = LikelihoodFieldParams::typical(max_range);
    let casters = build_casters(args, &grid, max_range)?;
    let beam_learned = learn_beam_per_caster(&casters, &split.training, beam_default, max_range)?;
    let lf_learned = learn_field(&grid, &split.training, lf_default, max_range)?;
    let default_scorer = BeamScorer::new(BeamModel::new(beam_default)?, Evaluation::Direct);
    let lf_d = LikelihoodField::new(&grid, lf_default, FieldOptions::default())?;
    let lf_l = LikelihoodField::new(&grid, lf_learned, FieldOptions::default())?;
    let nav2 = LikelihoodFieldParams::default();
    let amcl_d = AmclLikelihoodField::new(
        &grid,
        LikelihoodFieldParams {
            z_hit: nav2.z_hit,
            z_rand: nav2.z_rand,
            distance_cap: Some(AMCL_DEFAULT_DISTANCE_CAP),
            ..lf_default
        },
    )?;
    let amcl_l = AmclLikelihoodField::new(
        &grid,
        LikelihoodFieldParams {
            distance_cap: Some(AMCL_DEFAULT_DISTANCE_CAP),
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
    let bar = ProgressBar::new((split.held_out.len() * candidates.len()) as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg:>34} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut results = Vec::new();
    for c in &candidates {
        bar.set_message(c.name.clone());
        results.push(evaluate_candidate(
            c,
            &split.held_out,
            args,
            max_range,
            &bar,
        ));
    }
    bar.finish_and_clear();
    let report = json!({
        "map": args.map.display().to_string(),
        "log": args.log.path().display().to_string(),
        "scans_evaluated": split.held_out.len(),
        "every": split.every,
        "scans_for_learning": split.training.len(),
        "beam_step": args.beam_step,
        "max_range": max_range,
        "learned_beam_by_caster": beam_learned
            .iter()
            .map(|(k, p)| (k.name().to_string(), serde_json::to_value(p).unwrap_or_default()))
            .collect::<serde_json::Map<String, serde_json::Value>>(),
        "learned_likelihood_field": serde_json::to_value(lf_learned).unwrap_or_default(),
        "models": results,
    });
    if args.output.json {
        outln!("{report}");
    } else {
        print_report(&report, &split, args, max_range);
    }
    Ok(())
}
