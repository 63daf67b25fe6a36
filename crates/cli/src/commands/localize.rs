//! `localize`: Monte Carlo localization over a CARMEN log with any model, scored against the
//! log's corrected poses.

use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand::rngs::StdRng;

use sensor_models::core::JsonDocument;
use sensor_models::likelihood_field::{AmclLikelihoodField, BeamSkip, LikelihoodFieldParams};
use sensor_models::localization::{
    FilterConfig, FreeSpace, OdometryDelta, OdometryMotionModel, ParticleFilter, Refinement,
    cloud_converged,
};
use sensor_models::maps::{CellState, LoadOptions, Pose2, load_map, wrap_angle};
use sensor_models::raycast::LoggedScan;

use crate::args::{self, JsonOutput};
use crate::commands::filter_model::{LocalizeModel, ModelArgs, build_model, filter_beams};
use crate::commands::laser_mount::{mount_laser, parse_laser_offset};
use crate::commands::localize_output::{RunFacts, Step, report, write_log, write_trajectory};
use crate::commands::nav2_params::Nav2Amcl;
use crate::commands::shared::{ScanSubset, log_records_noted};
use crate::error::CliError;

/// `localize --map MAP --carmen LOG --model M`.
#[derive(clap::Args, Debug)]
pub struct LocalizeArgs {
    /// The map (ROS YAML or map JSON).
    #[arg(long)]
    map: PathBuf,
    /// The CARMEN log (its corrected poses are the ground truth).
    #[arg(long)]
    carmen: PathBuf,
    /// The measurement model and its parameters.
    #[command(flatten)]
    pub model_args: ModelArgs,
    /// nav2's amcl parameters: the `amcl: ros__parameters:` block of a nav2_params.yaml, read
    /// as is (filter, motion and laser model settings; flags given here override it).
    #[arg(long, conflicts_with = "params")]
    nav2_params: Option<PathBuf>,
    /// A fixed number of particles (default: KLD-sampling between nav2's 500 and 2000).
    #[arg(long)]
    particles: Option<NonZeroUsize>,
    /// KLD-sampling's MIN,MAX particles (nav2's min_particles, max_particles).
    #[arg(long, conflicts_with = "particles")]
    kld: Option<String>,
    /// Initial belief: `truth` (a Gaussian around the first logged pose), `x,y,theta` or
    /// `x,y,theta,sxy,stheta` (standard deviations; default 0.5 m and 0.26 rad, nav2's
    /// initial_cov 0.25 and 0.068), or `global` (uniform over the free cells).
    #[arg(long, allow_hyphen_values = true)]
    init: Option<String>,
    /// The exponent on each scan's likelihood, in (0, 1]: 1 is the Bayes filter as written;
    /// smaller tempers a likelihood made too sure by scoring correlated beams as independent.
    /// A number, or the JSON `likelihood-exponent --json` wrote (its `likelihood_exponent`).
    #[arg(long, default_value = "1")]
    likelihood_exponent: String,
    /// Adaptive annealing: each update's likelihood tempered to keep this share of the
    /// particles effective, until an update keeps it untempered (docs/cli.md). `auto` (default):
    /// 0.05 for `--init global`, off for a start from a pose; a share in (0, 1); or `off`.
    #[arg(long, default_value = "auto")]
    anneal: String,
    /// When annealing ends: `untempered` (default: at the first update that needs no
    /// tempering) or `converged` (also once every particle lies within 0.5 m of the cloud's
    /// mean, nav2's test of a converged cloud).
    #[arg(long, value_enum, default_value = "untempered")]
    anneal_end: AnnealEnd,
    /// nav2's beam skipping for `--model amcl-prob` (do_beamskip with beam_skip_distance 0.5,
    /// beam_skip_threshold 0.3, beam_skip_error_threshold 0.9, or the nav2 YAML's): once the
    /// cloud has converged, beams on which fewer than 30% of the particles agree with the map
    /// are left out of every particle's weight.
    #[arg(long)]
    beam_skip: bool,
    /// A second stage of draws in each update around the best particles of the first
    /// (`localization::Refinement`, adaptive importance sampling): `SHARE[,CENTRES[,SPREAD]]`,
    /// SHARE more draws per particle around the CENTRES best (default 16), SPREAD motion-noise
    /// standard deviations wide (default 0.1); `--refine` alone is `1,16,0.1`. Each update then
    /// scores (1 + SHARE) times the particles.
    #[arg(long, num_args = 0..=1, default_missing_value = "1")]
    refine: Option<String>,
    /// The laser's distance ahead of the robot's rotation centre, metres, for the odometry and
    /// the motion model (the laser's pose in the world stays the logged one): a number, or
    /// `auto` to learn it from the corrected poses' sideways motion on turns
    /// (`localization::estimate_rotation_centre`). Default: the log's own
    /// (robot_frontlaser_offset), with a warning when the poses turn about another point.
    #[arg(long, allow_hyphen_values = true)]
    laser_offset: Option<String>,
    /// Random seed (the filter's; the odometry noise uses seed + 1).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Use every K-th scan of the log.
    #[arg(long, default_value = "1")]
    every: NonZeroUsize,
    /// Beams per scan (nav2's max_beams, default 60), evenly spaced.
    #[arg(long)]
    max_beams: Option<NonZeroUsize>,
    /// The filter's odometry noise alpha1..alpha4 (nav2's, default 0.2 each).
    #[arg(long, allow_hyphen_values = true)]
    alphas: Option<String>,
    /// The noise added to the odometry derived from the logged poses (Table 5.6's alpha1..4).
    #[arg(
        long,
        default_value = "0.01,0.005,0.01,0.005",
        allow_hyphen_values = true
    )]
    odometry_noise: String,
    /// Systematic odometry error: translation scale, rotation scale.
    #[arg(long, default_value = "1.02,0.98", allow_hyphen_values = true)]
    odometry_drift: String,
    /// Independent runs (seeds seed, seed + 7919, seed + 2 x 7919, ...), for global
    /// localization's convergence rate.
    #[arg(long, default_value = "1")]
    runs: NonZeroUsize,
    /// Write the estimated path as CSV (update, t, x, y, theta, truth x, y, theta, error m).
    #[arg(long)]
    trajectory: Option<PathBuf>,
    /// Write the log the filter ran on (CARMEN FLASER lines, `.gz` compressed by name): the
    /// corrected poses kept, the odometry fields replaced by the odometry the filter saw, so
    /// that another localizer can run on exactly the same input.
    #[arg(long)]
    write_log: Option<PathBuf>,
    /// Draw the map, the true path (green), the estimated path (red) and five particle clouds
    /// along the way (blue), as a PNG or (named .svg) an SVG with the paths as vectors (the
    /// first run).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[command(flatten)]
    output: JsonOutput,
}

fn numbers(flag: &str, text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    args::finite_numbers(text, Some(n)).map_err(|message| CliError::Argument {
        flag: flag.into(),
        message,
    })
}

/// The odometry the filter sees: the log's own when it has genuine raw odometry (differing from
/// the corrected poses), else the corrected poses' relative motions corrupted by Table 5.6
/// noise and a drift, integrated from the first pose.
fn odometry_of(
    records: &[LoggedScan],
    noise: OdometryMotionModel,
    drift: (f64, f64),
    seed: u64,
) -> (Vec<Pose2>, bool) {
    let genuine = records.iter().any(|r| {
        r.odometry.is_some_and(|o| {
            o.distance(&r.pose) > 1e-3 || wrap_angle(o.theta - r.pose.theta).abs() > 1e-3
        })
    });
    if genuine && records.iter().all(|r| r.odometry.is_some()) {
        return (records.iter().filter_map(|r| r.odometry).collect(), true);
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(records.len());
    let Some(first) = records.first() else {
        return (out, false);
    };
    out.push(first.pose);
    for w in records.windows(2) {
        let mut u = OdometryDelta::between(&w[0].pose, &w[1].pose);
        u.trans *= drift.0;
        u.rot1 *= drift.1;
        u.rot2 *= drift.1;
        let prev = out[out.len() - 1];
        out.push(noise.sample(&u, &prev, &mut rng));
    }
    (out, false)
}

/// nav2's beam skipping for `amcl-prob`: `--beam-skip` (nav2's thresholds, or the YAML's), or
/// `do_beamskip: true` in the nav2 YAML. Refused with any other model when asked by flag.
fn beam_skip_of(
    args: &LocalizeArgs,
    model: LocalizeModel,
    nav2: Option<&Nav2Amcl>,
) -> Result<Option<BeamSkip>, CliError> {
    let from_yaml = nav2.and_then(|n| n.beam_skip);
    let skip = if args.beam_skip {
        Some(from_yaml.unwrap_or_default())
    } else {
        from_yaml
    };
    match (skip, model) {
        (Some(s), LocalizeModel::AmclProb) => Ok(Some(s)),
        (Some(_), _) if args.beam_skip => Err(CliError::Argument {
            flag: "--beam-skip".into(),
            message: format!(
                "beam skipping is nav2's likelihood_field_prob's: use --model amcl-prob, not {}",
                model.name()
            ),
        }),
        _ => Ok(None),
    }
}

/// nav2's `dist_threshold` for a converged cloud (`pf_update_converged`).
const NAV2_CONVERGED_DISTANCE: f64 = 0.5;

enum Init {
    Gaussian(Pose2, f64, f64),
    Truth,
    Global,
}

/// `--anneal`: `auto` anneals a global start to 5%, `off` never, a share in (0, 1) any start.
fn parse_anneal(text: &str, global: bool) -> Result<Option<f64>, CliError> {
    match text {
        "auto" => Ok(global.then_some(0.05)),
        "off" => Ok(None),
        _ => match text.parse::<f64>() {
            Ok(t) if t > 0.0 && t < 1.0 => Ok(Some(t)),
            _ => Err(CliError::Argument {
                flag: "--anneal".into(),
                message: format!("{text:?}: expected auto, off or a share in (0, 1)"),
            }),
        },
    }
}

/// `--anneal-end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum AnnealEnd {
    /// At the first update that needs no tempering.
    Untempered,
    /// Also once the cloud has converged (nav2's test).
    Converged,
}

/// `--refine SHARE[,CENTRES[,SPREAD]]`; the ranges are the filter's to check.
fn parse_refine(text: &str) -> Result<Refinement, CliError> {
    let v = args::finite_numbers(text, None).map_err(|message| CliError::Argument {
        flag: "--refine".into(),
        message,
    })?;
    let d = Refinement::default();
    let centres = v.get(1).copied().unwrap_or(d.centres as f64);
    if v.is_empty() || v.len() > 3 || !((1.0..=1e6).contains(&centres) && centres.fract() == 0.0) {
        return Err(CliError::Argument {
            flag: "--refine".into(),
            message: format!("`{text}`: SHARE[,CENTRES[,SPREAD]], CENTRES a whole number from 1"),
        });
    }
    Ok(Refinement {
        share: v[0],
        centres: centres as usize,
        spread: v.get(2).copied().unwrap_or(d.spread),
    })
}

fn parse_init(text: &str) -> Result<Init, CliError> {
    match text {
        "truth" => Ok(Init::Truth),
        "global" => Ok(Init::Global),
        _ => {
            let v = args::finite_numbers(text, None).map_err(|message| CliError::Argument {
                flag: "--init".into(),
                message,
            })?;
            match v.as_slice() {
                [x, y, t] => Ok(Init::Gaussian(Pose2::new(*x, *y, *t), 0.5, 0.26)),
                [x, y, t, sxy, st] if *sxy >= 0.0 && *st >= 0.0 => {
                    Ok(Init::Gaussian(Pose2::new(*x, *y, *t), *sxy, *st))
                }
                _ => Err(CliError::Argument {
                    flag: "--init".into(),
                    message: format!(
                        "`{text}` is not truth, global, x,y,theta or x,y,theta,sxy,stheta (standard deviations >= 0)"
                    ),
                }),
            }
        }
    }
}

/// `--likelihood-exponent`: a number, or a file with `{"likelihood_exponent": E, ...}` (what
/// `likelihood-exponent --json` prints). Its range is the filter's to check.
fn likelihood_exponent_of(text: &str) -> Result<f64, CliError> {
    if let Ok(v) = args::finite(text) {
        return Ok(v);
    }
    let path = Path::new(text);
    let body = std::fs::read_to_string(path).map_err(|source| CliError::Io {
        path: path.into(),
        source,
    })?;
    let value: serde_json::Value = serde_json::from_str(&body).map_err(|e| CliError::Json {
        path: path.into(),
        message: e.to_string(),
    })?;
    value["likelihood_exponent"]
        .as_f64()
        .ok_or_else(|| CliError::Json {
            path: path.into(),
            message: "no number `likelihood_exponent` (write it with `sensor-models likelihood-exponent --json`)".into(),
        })
}

/// `localize`.
pub fn localize(args: &LocalizeArgs) -> Result<(), CliError> {
    let nav2 = args
        .nav2_params
        .as_deref()
        .map(crate::commands::nav2_params::read_nav2_params)
        .transpose()?;
    let model = args.model_args.resolve(nav2.as_ref())?;
    let nav2_motion = nav2.as_ref().map(|n| n.filter.motion);
    let a = match (&args.alphas, nav2_motion) {
        (Some(text), _) => numbers("--alphas", text, 4)?,
        (None, Some(m)) => vec![m.alpha1, m.alpha2, m.alpha3, m.alpha4],
        (None, None) => vec![0.2; 4],
    };
    let n = numbers("--odometry-noise", &args.odometry_noise, 4)?;
    let d = numbers("--odometry-drift", &args.odometry_drift, 2)?;
    let alphas = OdometryMotionModel {
        alpha1: a[0],
        alpha2: a[1],
        alpha3: a[2],
        alpha4: a[3],
        ..nav2_motion.unwrap_or_default()
    };
    alphas.validate().map_err(|source| CliError::Invalid {
        context: "--alphas".into(),
        source,
    })?;
    let noise = OdometryMotionModel {
        alpha1: n[0],
        alpha2: n[1],
        alpha3: n[2],
        alpha4: n[3],
        ..OdometryMotionModel::default()
    };
    noise.validate().map_err(|source| CliError::Invalid {
        context: "--odometry-noise".into(),
        source,
    })?;
    if !(d[0] > 0.0 && d[1] > 0.0) {
        return Err(CliError::Argument {
            flag: "--odometry-drift".into(),
            message: format!("scales must be positive, got {},{}", d[0], d[1]),
        });
    }
    let init = match (&args.init, nav2.as_ref().and_then(|n| n.initial_pose)) {
        (Some(text), _) => parse_init(text)?,
        (None, Some(p)) => Init::Gaussian(p, 0.5, 0.26),
        (None, None) => Init::Truth,
    };
    for out in [&args.trajectory, &args.plot, &args.write_log]
        .into_iter()
        .flatten()
    {
        crate::commands::map::refuse_overwriting_inputs(&[&args.map, &args.carmen], out)?;
    }
    if let Some(p) = &args.plot
        && !p
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("svg"))
    {
        return Err(CliError::Argument {
            flag: "--plot".into(),
            message: format!(
                "{}: the picture is a PNG or an SVG (name it .png or .svg)",
                p.display()
            ),
        });
    }
    let exponent = likelihood_exponent_of(&args.likelihood_exponent)?;
    let mut config = nav2
        .as_ref()
        .map_or_else(FilterConfig::default, |n| n.filter)
        .with_motion(alphas)
        .with_refine(args.refine.as_deref().map(parse_refine).transpose()?)
        .with_likelihood_exponent(exponent)
        .with_anneal_ess(parse_anneal(&args.anneal, matches!(init, Init::Global))?)
        .with_anneal_until_converged(args.anneal_end == AnnealEnd::Converged);
    if let Some(p) = args.particles {
        config = config.with_particles(p.get());
    }
    if let Some(k) = &args.kld {
        let v = numbers("--kld", k, 2)?;
        if !(v[0] >= 1.0
            && v[1] >= v[0]
            && v[1] <= 1e7
            && v[0].fract() == 0.0
            && v[1].fract() == 0.0)
        {
            return Err(CliError::Argument {
                flag: "--kld".into(),
                message: format!(
                    "`{k}` is not MIN,MAX with 1 <= MIN <= MAX <= 1e7 (whole numbers)"
                ),
            });
        }
        config = config
            .with_min_particles(v[0] as usize)
            .with_max_particles(v[1] as usize);
    }
    config.validate().map_err(|source| CliError::Invalid {
        context: "filter".into(),
        source,
    })?;

    let grid = load_map(&args.map, LoadOptions::default())?;
    let (records, max_range, mut notes) = log_records_noted(&args.carmen, None, ScanSubset::All)?;
    let (records, laser_offset, offset_estimate) = mount_laser(
        records,
        parse_laser_offset(args.laser_offset.as_deref())?,
        &args.carmen.display().to_string(),
        &mut notes,
    )?;
    let records: Vec<LoggedScan> = records.into_iter().step_by(args.every.get()).collect();
    if records.len() < 2 {
        return Err(CliError::Argument {
            flag: args.carmen.display().to_string(),
            message: format!("{} scans: localization needs at least two", records.len()),
        });
    }
    let (odometry, genuine) = odometry_of(&records, noise, (d[0], d[1]), args.seed.wrapping_add(1));
    let name = args.carmen.display();
    notes.push(if genuine {
        format!("sensor-models: {name}: the log's own odometry is used (it differs from the corrected poses)")
    } else {
        format!(
            "sensor-models: {name}: odometry derived from the corrected poses with noise {} and drift {}",
            args.odometry_noise, args.odometry_drift
        )
    });
    // The logged path on the map.
    let off = records
        .iter()
        .filter(|r| grid.state_at_world(r.pose.x, r.pose.y).is_none())
        .count();
    if off * 10 > records.len() {
        return Err(CliError::Argument {
            flag: args.map.display().to_string(),
            message: format!(
                "{off} of the {} logged poses lie off the map: is it the map of this log?",
                records.len()
            ),
        });
    } else if off > 0 {
        notes.push(format!(
            "sensor-models: warning: {off} logged poses lie off the map"
        ));
    }
    if let Init::Gaussian(p, _, _) = init
        && grid.state_at_world(p.x, p.y) != Some(CellState::Free)
    {
        notes.push(format!(
            "sensor-models: warning: --init ({}, {}) is not in a free cell of the map",
            p.x, p.y
        ));
    }
    if let Some(n) = &nav2 {
        notes.extend(
            n.warnings
                .iter()
                .map(|w| format!("sensor-models: warning: {w}")),
        );
    }
    if let Some(out) = &args.write_log {
        write_log(out, &records, &odometry)?;
    }
    let scan_model = build_model(
        &args.model_args,
        model,
        nav2.as_ref().zip(args.nav2_params.as_deref()),
        &grid,
        max_range,
    )?;
    // nav2's beam skipping scores the cloud as a whole: the product field, unwrapped.
    let beam_skip = beam_skip_of(args, model, nav2.as_ref())?;
    if nav2.as_ref().is_some_and(|n| n.beam_skip.is_some()) && beam_skip.is_none() {
        notes.push(format!(
            "sensor-models: warning: do_beamskip applies to likelihood_field_prob only (as in nav2), not to {}",
            model.name()
        ));
    }
    let skipping = match beam_skip {
        Some(skip) => {
            let cap = nav2.as_ref().map_or(2.0, |n| n.max_dist);
            let params = match &args.model_args.params {
                Some(p) => LikelihoodFieldParams {
                    max_range,
                    distance_cap: Some(cap),
                    ..LikelihoodFieldParams::read(p)?
                },
                None => {
                    let (z_hit, z_rand, sigma_hit) =
                        nav2.as_ref().map_or((0.5, 0.5, 0.2), |n| n.field);
                    LikelihoodFieldParams {
                        z_hit,
                        z_rand,
                        sigma_hit,
                        max_range,
                        distance_cap: Some(cap),
                    }
                }
            };
            Some((AmclLikelihoodField::new(&grid, params)?, skip))
        }
        None => None,
    };
    for note in notes {
        eprintln!("{note}");
    }
    let beam_count = records[0].scan.geometry().beam_count();
    let max_beams = args
        .max_beams
        .map(NonZeroUsize::get)
        .or(nav2.as_ref().and_then(|n| n.max_beams))
        .unwrap_or(60);
    let beams = filter_beams(beam_count, max_beams);
    let free = matches!(init, Init::Global).then(|| FreeSpace::new(&grid));

    let show_bar = !args.output.json && std::io::IsTerminal::is_terminal(&std::io::stdout());
    let mut runs = Vec::new();
    // Five clouds along the first run, for the picture.
    let snapshots: Vec<usize> = (1..=5).map(|k| k * (records.len() - 1) / 5).collect();
    let mut clouds: Vec<Vec<Pose2>> = Vec::new();
    for run in 0..args.runs.get() {
        let seed = args.seed.wrapping_add(run as u64 * 7919);
        let mut filter = match &init {
            Init::Truth => ParticleFilter::gaussian(
                config,
                records[0].pose,
                [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.068]],
                seed,
            ),
            Init::Gaussian(p, sxy, st) => ParticleFilter::gaussian(
                config,
                *p,
                [
                    [sxy * sxy, 0.0, 0.0],
                    [0.0, sxy * sxy, 0.0],
                    [0.0, 0.0, st * st],
                ],
                seed,
            ),
            Init::Global => ParticleFilter::uniform(
                config,
                free.clone().unwrap_or_else(|| FreeSpace::new(&grid)),
                seed,
            ),
        }
        .map_err(|source| CliError::Invalid {
            context: "--init".into(),
            source,
        })?;
        let bar = if show_bar {
            let b = ProgressBar::new(records.len() as u64);
            if let Ok(style) =
                ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed}")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_message(format!("localize {} run {}", model.name(), run + 1));
            b
        } else {
            ProgressBar::hidden()
        };
        let mut steps = Vec::new();
        let mut travelled = 0.0;
        for (i, (r, odom)) in records.iter().zip(&odometry).enumerate() {
            if i > 0 {
                travelled += r.pose.distance(&records[i - 1].pose);
            }
            let report = match &skipping {
                Some((field, skip)) => filter.update_cloud(odom, &mut |poses, out| {
                    let converged = cloud_converged(poses, NAV2_CONVERGED_DISTANCE);
                    let w = field.prob_log_weights(&r.scan, &beams, poses, Some(*skip), converged);
                    out.copy_from_slice(&w);
                }),
                None => filter.update(odom, &r.scan, &beams, scan_model.as_ref()),
            };
            bar.inc(1);
            if !report.updated {
                continue;
            }
            if run == 0
                && args.plot.is_some()
                && clouds.len() < snapshots.len()
                && i >= snapshots[clouds.len()]
            {
                let stride = filter.poses().len().div_ceil(400).max(1);
                clouds.push(filter.poses().iter().step_by(stride).copied().collect());
            }
            let e = filter.estimate().pose;
            steps.push(Step {
                index: i,
                timestamp: r.timestamp,
                estimate: e,
                truth: r.pose,
                error: e.distance(&r.pose),
                heading_error: wrap_angle(e.theta - r.pose.theta),
                particles: report.particles,
                seconds: report.seconds,
                travelled,
                exponent: report.exponent,
            });
        }
        bar.finish_and_clear();
        runs.push(steps);
    }
    if let Some(path) = &args.trajectory {
        write_trajectory(path, &runs[0])?;
    }
    if let Some(path) = &args.plot {
        let truth: Vec<Pose2> = records.iter().map(|r| r.pose).collect();
        let estimate: Vec<Pose2> = runs[0].iter().map(|s| s.estimate).collect();
        crate::render::plot_localization(&grid, &truth, &estimate, &clouds, path)?;
    }
    let facts = RunFacts {
        model,
        method: (model == LocalizeModel::Beam).then(|| args.model_args.method.name()),
        exponent,
        laser_offset,
        offset_estimate: offset_estimate.map(|e| (e.offset, e.standard_error)),
        global: matches!(init, Init::Global),
        json: args.output.json,
    };
    report(&facts, &runs);
    Ok(())
}
