//! `localize`: Monte Carlo localization over a CARMEN log with any model, scored against the
//! log's corrected poses.

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressStyle};

use sensor_models::localization::nav2::{Nav2Amcl, nav2_beams, read_nav2_params};
use sensor_models::localization::replay::{
    LaserOffset, LogRun, OdometrySource, UpdateRecord, mount_laser, replay_log_odometry,
    unscale_odometry,
};
use sensor_models::localization::spec::defaults;
use sensor_models::localization::tuning::TunedModel;
use sensor_models::localization::{
    FilterConfig, FilterModel, FreeSpace, MatcherSettings, ModelKind, ModelSpec, ParticleFilter,
    ScanMatcher,
};
use sensor_models::maps::{CellState, LoadOptions, OccupancyGrid, Pose2, load_map};
use sensor_models::raycast::LoggedScan;

use crate::args::JsonOutput;
use crate::commands::filter_model::ModelArgs;
use crate::commands::localize_output::{
    RunFacts, check_outputs, report, write_trajectory, write_tum,
};
use crate::commands::localize_settings::{
    AnnealEnd, Init, MotionNoise, Switch, filter_config, initial_filter, motion_params_of,
    odometry_noise_of, parse_init,
};
use crate::commands::localize_tuning::{SelfTuningRun, model_candidates, note_kept_model};
use crate::commands::shared::{LogInput, ScanSubset, log_records_read, write_carmen_log};
use crate::error::CliError;

/// `localize --map MAP --carmen LOG|--bag BAG --model M`.
#[derive(clap::Args, Debug)]
pub struct LocalizeArgs {
    /// The map (ROS YAML or map JSON).
    #[arg(long)]
    pub(super) map: PathBuf,
    /// The log: CARMEN (its corrected poses are the ground truth) or a ROS 2 bag (with
    /// --truth-topic or --truth for the ground truth).
    #[command(flatten)]
    pub(super) log: LogInput,
    /// The measurement model and its parameters.
    #[command(flatten)]
    pub model_args: ModelArgs,
    /// nav2's amcl parameters: the `amcl: ros__parameters:` block of a nav2_params.yaml, read
    /// as is (filter, motion and laser model settings; flags given here override it).
    #[arg(long, conflicts_with = "params")]
    nav2_params: Option<PathBuf>,
    /// A fixed number of particles (default: KLD-sampling between nav2's 500 and 2000).
    #[arg(long)]
    pub(super) particles: Option<NonZeroUsize>,
    /// KLD-sampling's MIN,MAX particles (nav2's min_particles, max_particles).
    #[arg(long, conflicts_with = "particles")]
    pub(super) kld: Option<String>,
    /// Initial belief: `truth` (a Gaussian around the first logged pose), `x,y,theta` or
    /// `x,y,theta,sxy,stheta` (standard deviations; default 0.5 m and 0.26 rad, nav2's
    /// initial_cov 0.25 and 0.068), or `global` (uniform over the free cells).
    #[arg(long, allow_hyphen_values = true)]
    pub(super) init: Option<String>,
    /// The exponent on each scan's likelihood, in (0, 1]: 1 is the Bayes filter as written;
    /// smaller tempers a likelihood made too sure by scoring correlated beams as independent.
    /// A number, or the JSON `likelihood-exponent --json` wrote (its `likelihood_exponent`).
    #[arg(long, default_value = "1")]
    pub(super) likelihood_exponent: String,
    /// Adaptive annealing: each update's likelihood tempered to keep this share of the
    /// particles effective, until an update keeps it untempered (docs/cli.md). `auto` (default):
    /// 0.05 for `--init global`, off for a start from a pose; a share in (0, 1); or `off`.
    #[arg(long, default_value = "auto")]
    pub(super) anneal: String,
    /// When annealing ends: `untempered` (default: at the first update that needs no
    /// tempering) or `converged` (also once every particle lies within 0.5 m of the cloud's
    /// mean, nav2's test of a converged cloud).
    #[arg(long, value_enum, default_value = "untempered")]
    pub(super) anneal_end: AnnealEnd,
    /// nav2's beam skipping for `--model amcl-prob` (do_beamskip with beam_skip_distance 0.5,
    /// beam_skip_threshold 0.3, beam_skip_error_threshold 0.9, or the nav2 YAML's): once the
    /// cloud has converged, beams on which fewer than 30% of the particles agree with the map
    /// are left out of every particle's weight.
    #[arg(long)]
    pub(super) beam_skip: bool,
    /// Heavy tails on the rotation noise, `SHARE,SCALE` or `off`: that share of the draws with
    /// their rotation noise SCALE times wider (`localization::MotionTail`). Default `0.1,5`;
    /// `off` with `--nav2` or `--nav2-params`, and for `--init global`.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) motion_tail: Option<String>,
    /// When an update's reliability falls below 0.984 (flagged), match the scan against the whole map and
    /// add the matches as the hypothesis that the robot was carried off
    /// (`localization::Relocalization`, kidnap prior 0.01): `on` (the default) or `off` (the
    /// default with `--nav2` or `--nav2-params`, whose recovery is augmented MCL's). Every
    /// update reports its reliability either way.
    #[arg(long, value_enum)]
    pub(super) relocalize: Option<Switch>,
    /// The prior probability, at an update that relocalizes, that the robot was carried off
    /// (`localization::Relocalization::kidnap_prior`; default 0.01).
    #[arg(long)]
    pub(super) kidnap_prior: Option<f64>,
    /// nav2_amcl's filter as nav2 ships it: its odometry noise (alpha1..4 = 0.2, Gaussian,
    /// nothing learned) and the pruned CDDT for the beam model, where the defaults learn the
    /// motion noise from the log, give it heavy tails and choose the caster by the map's size.
    /// (`--nav2-params` implies it: the file's settings are nav2's.)
    #[arg(long, conflicts_with_all = ["motion_noise", "motion_params"])]
    pub(super) nav2: bool,
    /// A second stage of draws in each update around the best particles of the first
    /// (`localization::Refinement`, adaptive importance sampling): `SHARE[,CENTRES[,SPREAD]]`,
    /// SHARE more draws per particle around the CENTRES best (default 16), SPREAD motion-noise
    /// standard deviations wide (default 0.1); `--refine` alone is `1,16,0.1`. Each update then
    /// scores (1 + SHARE) times the particles.
    #[arg(long, num_args = 0..=1, default_missing_value = "1")]
    pub(super) refine: Option<String>,
    /// The laser's distance ahead of the robot's rotation centre, metres, for the odometry and
    /// the motion model (the laser's pose in the world stays the logged one): a number, or
    /// `auto` to learn it from the corrected poses' sideways motion on turns
    /// (`localization::estimate_rotation_centre`). Default: the log's own
    /// (robot_frontlaser_offset), with a warning when the poses turn about another point.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) laser_offset: Option<String>,
    /// Random seed (the filter's; the odometry noise uses seed + 1).
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// Use every K-th scan of the log.
    #[arg(long, default_value = "1")]
    pub(super) every: NonZeroUsize,
    /// Beams per scan (nav2's max_beams, default 60), spaced by nav2's rule: every
    /// `(n - 1) / (max_beams - 1)`-th beam from beam 0 (61 of 361).
    #[arg(long)]
    pub(super) max_beams: Option<NonZeroUsize>,
    /// The filter's odometry noise alpha1..alpha4 (nav2's, default 0.2 each).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "motion_params")]
    pub(super) alphas: Option<String>,
    /// The motion model learned by `motion learn --json`: its `alphas` become the filter's, and
    /// its `scale` (translation, rotation) is taken out of the odometry before the filter sees
    /// it.
    #[arg(long)]
    pub(super) motion_params: Option<PathBuf>,
    /// `learn`: the filter's odometry noise (and the odometry's scale) learned from the log's
    /// scans and odometry alone, the corrected poses unused (`localization::motion_learn::
    /// learn_motion_from_filter`: rounds of filter-then-fit from alphas 0.05); the runs then use
    /// it.
    #[arg(long, value_enum, conflicts_with_all = ["alphas", "motion_params"])]
    pub(super) motion_noise: Option<MotionNoise>,
    /// The noise added to the odometry derived from the logged poses (Table 5.6's alpha1..4).
    #[arg(
        long,
        default_value = "0.01,0.005,0.01,0.005",
        allow_hyphen_values = true
    )]
    pub(super) odometry_noise: String,
    /// Systematic odometry error: translation scale, rotation scale.
    #[arg(long, default_value = "1.02,0.98", allow_hyphen_values = true)]
    pub(super) odometry_drift: String,
    /// Independent runs (seeds seed, seed + 7919, seed + 2 x 7919, ...), for global
    /// localization's convergence rate.
    #[arg(long, default_value = "1")]
    pub(super) runs: NonZeroUsize,
    /// Write the estimated path: named `.tum`, in TUM's format (`t x y z qx qy qz qw`, as
    /// `evo` reads it); else as CSV (update, scan, t, x, y, theta, the truth, error, reliability).
    #[arg(long)]
    pub(super) trajectory: Option<PathBuf>,
    /// Write the true (corrected) poses at the same stamps in TUM's format, for `evo_ape tum`.
    #[arg(long)]
    pub(super) truth_trajectory: Option<PathBuf>,
    /// Write the log the filter ran on (CARMEN FLASER lines, `.gz` compressed by name): the
    /// corrected poses kept, the odometry fields replaced by the odometry the filter saw, so
    /// that another localizer can run on exactly the same input.
    #[arg(long)]
    pub(super) write_log: Option<PathBuf>,
    /// Draw the map, the true path (green), the estimated path (red), five particle clouds
    /// along the way (blue) and the estimates the filter flagged as possibly lost (reliability
    /// below 0.984, orange), as a PNG or (named .svg) an SVG with the paths as vectors (the first run).
    #[arg(long)]
    pub(super) plot: Option<PathBuf>,
    #[command(flatten)]
    pub(super) output: JsonOutput,
}

impl LocalizeArgs {
    /// Whether the filter is nav2's as shipped (`--nav2`, or a nav2 parameters file).
    pub(super) fn nav2_preset(&self) -> bool {
        self.nav2 || self.nav2_params.is_some()
    }

    /// Whether the motion noise is learned from the log: asked for, or by default when no
    /// noise is given (`--alphas`, `--motion-params`), the filter is not nav2's and it starts
    /// from a pose (a global start's first updates wander over the map, and a fit to them
    /// would take that for odometry noise).
    fn learns_motion(&self, global: bool) -> bool {
        self.motion_noise == Some(MotionNoise::Learn)
            || !(global
                || self.nav2_preset()
                || self.alphas.is_some()
                || self.motion_params.is_some())
    }
}

/// The log as the filter runs on it: records mounted as asked and thinned, the odometry, the
/// laser offset and its estimate; notes for the user.
pub(super) struct Replay {
    pub(super) records: Vec<LoggedScan>,
    pub(super) odometry: Vec<Pose2>,
    pub(super) max_range: f64,
    pub(super) laser_offset: f64,
    pub(super) offset_estimate: Option<(f64, f64)>,
    /// Whether the records' poses are a ground truth (a bag without one: they are its
    /// odometry, and the run reports no error figures).
    pub(super) has_truth: bool,
}

fn replay_of(args: &LocalizeArgs, notes: &mut Vec<String>) -> Result<Replay, CliError> {
    let noise = odometry_noise_of(args)?;
    let offset = match args.laser_offset.as_deref() {
        None => LaserOffset::Logged,
        Some(text) => text.parse().map_err(|source| CliError::Invalid {
            context: "--laser-offset".into(),
            source,
        })?,
    };
    let read = log_records_read(&args.log.source()?, None, ScanSubset::All, false)?;
    notes.extend(read.notes);
    let (records, max_range) = (read.records, read.max_range);
    let name = args.log.path().display().to_string();
    if !read.has_truth {
        return replay_without_truth(args, records, max_range, offset, notes);
    }
    let mounted = mount_laser(records, offset, &name)?;
    notes.extend(mounted.notes.iter().map(|n| format!("sensor-models: {n}")));
    let records: Vec<LoggedScan> = mounted
        .records
        .into_iter()
        .step_by(args.every.get())
        .collect();
    if records.len() < 2 {
        return Err(CliError::Argument {
            flag: name,
            message: format!("{} scans: localization needs at least two", records.len()),
        });
    }
    let (odometry, source) = replay_log_odometry(&records, &noise, args.seed.wrapping_add(1));
    let odometry = match motion_params_of(args)? {
        Some((_, scale)) => unscale_odometry(&odometry, scale),
        None => odometry,
    };
    notes.push(match source {
        OdometrySource::Logged => format!(
            "sensor-models: {name}: the log's own odometry is used (it differs from the corrected poses)"
        ),
        OdometrySource::Derived => format!(
            "sensor-models: {name}: odometry derived from the corrected poses with noise {} and drift {}",
            args.odometry_noise, args.odometry_drift
        ),
    });
    Ok(Replay {
        records,
        odometry,
        max_range,
        laser_offset: mounted.offset,
        offset_estimate: mounted.estimate.map(|e| (e.offset, e.standard_error)),
        has_truth: true,
    })
}

/// A bag without ground truth: its odometry as recorded (nothing to derive it from, nothing to
/// learn the laser's offset from), the mount from `/tf_static`.
fn replay_without_truth(
    args: &LocalizeArgs,
    records: Vec<LoggedScan>,
    max_range: f64,
    offset: LaserOffset,
    notes: &mut Vec<String>,
) -> Result<Replay, CliError> {
    let name = args.log.path().display().to_string();
    let refuse = |flag: &str, message: &str| {
        Err(CliError::Argument {
            flag: flag.into(),
            message: format!("{name} has no ground truth: {message}"),
        })
    };
    if !matches!(offset, LaserOffset::Logged) {
        return refuse(
            "--laser-offset",
            "the laser's place comes from its /tf_static (give --truth-topic or --truth to learn it)",
        );
    }
    if args.truth_trajectory.is_some() {
        return refuse(
            "--truth-trajectory",
            "give --truth-topic or --truth to write one",
        );
    }
    if args.write_log.is_some() {
        return refuse(
            "--write-log",
            "a CARMEN log holds corrected poses (give --truth-topic or --truth)",
        );
    }
    let records: Vec<LoggedScan> = records.into_iter().step_by(args.every.get()).collect();
    if records.len() < 2 {
        return Err(CliError::Argument {
            flag: name,
            message: format!("{} scans: localization needs at least two", records.len()),
        });
    }
    let odometry: Vec<Pose2> = records
        .iter()
        .map(|r| r.odometry.unwrap_or(r.pose))
        .collect();
    let odometry = match motion_params_of(args)? {
        Some((_, scale)) => unscale_odometry(&odometry, scale),
        None => odometry,
    };
    notes.push(format!(
        "sensor-models: {name}: no ground truth: the bag's own odometry is used, and the run reports its trajectory and reliability, not its error"
    ));
    Ok(Replay {
        laser_offset: records[0].scan.geometry().sensor_pose().x,
        records,
        odometry,
        max_range,
        offset_estimate: None,
        has_truth: false,
    })
}

/// Warnings about the map: the logged path off it (refused past a tenth), the start not in free
/// space.
fn check_map(
    args: &LocalizeArgs,
    grid: &OccupancyGrid,
    records: &[LoggedScan],
    init: &Init,
    notes: &mut Vec<String>,
) -> Result<(), CliError> {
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
    Ok(())
}

/// The model spec from the flags over the nav2 file: `--beam-skip` (or the file's
/// `do_beamskip`) for amcl-prob.
fn model_spec(
    args: &LocalizeArgs,
    model: ModelKind,
    nav2: Option<&Nav2Amcl>,
    grid: &OccupancyGrid,
    max_range: f64,
    notes: &mut Vec<String>,
) -> Result<ModelSpec, CliError> {
    if args.beam_skip && model != ModelKind::AmclProb {
        return Err(CliError::Argument {
            flag: "--beam-skip".into(),
            message: format!(
                "beam skipping is nav2's likelihood_field_prob's: use --model amcl-prob, not {}",
                model.name()
            ),
        });
    }
    let mut spec = args.model_args.spec(
        model,
        nav2.zip(args.nav2_params.as_deref()),
        grid,
        max_range,
        args.nav2_preset(),
    )?;
    if args.beam_skip {
        spec.beam_skip = Some(nav2.and_then(|n| n.beam_skip).unwrap_or_default());
    }
    if nav2.is_some_and(|n| n.beam_skip.is_some()) && model != ModelKind::AmclProb {
        notes.push(format!(
            "sensor-models: warning: do_beamskip applies to likelihood_field_prob only (as in nav2), not to {}",
            model.name()
        ));
    }
    Ok(spec)
}

/// One run of the filter over the replayed log.
struct Run<'a> {
    replay: &'a Replay,
    model: &'a FilterModel<'a>,
    beams: &'a [usize],
    /// Scan indices after which a cloud is kept for the picture (empty: none).
    snapshots: &'a [usize],
}

impl Run<'_> {
    fn go(
        &self,
        mut filter: ParticleFilter,
        bar: &ProgressBar,
    ) -> (Vec<UpdateRecord>, Vec<Vec<Pose2>>) {
        let log = LogRun {
            records: &self.replay.records,
            odometry: &self.replay.odometry,
            beams: self.beams,
        };
        let mut clouds: Vec<Vec<Pose2>> = Vec::new();
        let steps = log.run(&mut filter, self.model, &mut |i, filter, report| {
            bar.inc(1);
            if report.updated
                && clouds.len() < self.snapshots.len()
                && i >= self.snapshots[clouds.len()]
            {
                let stride = filter.poses().len().div_ceil(400).max(1);
                clouds.push(filter.poses().iter().step_by(stride).copied().collect());
            }
        });
        (steps, clouds)
    }
}

fn progress_bar(show: bool, len: usize, model: ModelKind, run: usize) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed}") {
        b.set_style(style.progress_chars("=> "));
    }
    b.set_message(format!("localize {} run {}", model.name(), run + 1));
    b
}

/// What every run starts from.
struct RunSetup<'a> {
    init: &'a Init,
    config: FilterConfig,
    free: &'a FreeSpace,
    matcher: &'a Arc<ScanMatcher>,
    model: ModelKind,
    show_bar: bool,
}

/// Each run's update records, and the particle clouds kept for the picture.
type Runs = (Vec<Vec<UpdateRecord>>, Vec<Vec<Pose2>>);

/// `--runs` runs (seeds seed, seed + 7919, ...): each run's records, and the first run's clouds
/// for the picture.
fn run_all(
    args: &LocalizeArgs,
    setup: &RunSetup<'_>,
    replay: &Replay,
    filter_model: &FilterModel<'_>,
    beams: &[usize],
) -> Result<Runs, CliError> {
    let len = replay.records.len();
    // Five clouds along the first run, for the picture.
    let snapshots: Vec<usize> = match args.plot {
        Some(_) => (1..=5).map(|k| k * (len - 1) / 5).collect(),
        None => Vec::new(),
    };
    let mut runs = Vec::new();
    let mut clouds = Vec::new();
    for run in 0..args.runs.get() {
        let seed = args.seed.wrapping_add(run as u64 * 7919);
        let first = replay.records[0].pose;
        let filter = initial_filter(setup.init, setup.config, first, setup.free, seed)?
            .with_scan_matcher(Arc::clone(setup.matcher));
        let bar = progress_bar(setup.show_bar, len, setup.model, run);
        let runner = Run {
            replay,
            model: filter_model,
            beams,
            snapshots: if run == 0 { &snapshots } else { &[] },
        };
        let (steps, kept) = runner.go(filter, &bar);
        bar.finish_and_clear();
        if run == 0 {
            clouds = kept;
        }
        runs.push(steps);
    }
    Ok((runs, clouds))
}

/// `localize`.
pub fn localize(args: &LocalizeArgs) -> Result<(), CliError> {
    let nav2 = args
        .nav2_params
        .as_deref()
        .map(read_nav2_params)
        .transpose()?;
    let model = args.model_args.resolve(nav2.as_ref())?;
    let init = match (&args.init, nav2.as_ref().and_then(|n| n.initial_pose)) {
        (Some(text), _) => parse_init(text)?,
        (None, Some(p)) => Init::Gaussian(p, 0.5, 0.26),
        (None, None) => Init::Truth,
    };
    let global = matches!(init, Init::Global);
    let (config, exponent) = filter_config(args, nav2.as_ref(), global)?;
    check_outputs(args)?;

    let grid = load_map(&args.map, LoadOptions::default())?;
    let mut notes = Vec::new();
    let replay = replay_of(args, &mut notes)?;
    if !replay.has_truth && matches!(init, Init::Truth) {
        return Err(CliError::Argument {
            flag: "--init".into(),
            message: format!(
                "{} has no ground truth to start from: give --init x,y,theta or --init global",
                args.log.path().display()
            ),
        });
    }
    if replay.has_truth {
        check_map(args, &grid, &replay.records, &init, &mut notes)?;
    }
    notes.extend(
        nav2.iter()
            .flat_map(|n| &n.warnings)
            .map(|w| format!("sensor-models: warning: {w}")),
    );
    if let Some(out) = &args.write_log {
        write_carmen_log(
            out,
            &replay.records,
            &replay.odometry,
            "localize: corrected poses kept, odometry fields replaced",
            "--write-log",
        )?;
    }
    let spec = model_spec(
        args,
        model,
        nav2.as_ref(),
        &grid,
        replay.max_range,
        &mut notes,
    )?;
    for note in notes {
        eprintln!("{note}");
    }
    let max_beams = args
        .max_beams
        .map(NonZeroUsize::get)
        .or(nav2.as_ref().and_then(|n| n.max_beams))
        .unwrap_or(defaults::MAX_BEAMS);
    let beams = nav2_beams(replay.records[0].scan.geometry().beam_count(), max_beams);
    // Global localization's particles come from the free cells.
    let free = if global {
        FreeSpace::new(&grid)
    } else {
        FreeSpace::empty()
    };

    let matcher = Arc::new(ScanMatcher::new(&grid, MatcherSettings::default()).map_err(
        |source| CliError::Invalid {
            context: args.map.display().to_string(),
            source,
        },
    )?);
    // Learned without the corrected poses: the filter's motion model and the odometry's scale
    // (and the beam model's rule for unknown cells, unless given).
    let candidates = model_candidates(args, model, &spec, &grid);
    let learned = args.learns_motion(global).then(|| {
        SelfTuningRun {
            init: &init,
            config,
            free: &free,
            beams: &beams,
            seed: args.seed,
            matcher: &matcher,
        }
        .learn(&replay, &grid, &candidates)
    });
    let (config, replay, tuned) = match learned {
        Some(Ok((config, odometry, tuned))) => (config, Replay { odometry, ..replay }, Some(tuned)),
        Some(Err(e)) if args.motion_noise.is_some() => return Err(e),
        Some(Err(e)) => {
            eprintln!(
                "sensor-models: the motion noise could not be learned from this log ({}): the filter runs nav2's",
                crate::error::one_line(&e)
            );
            (config, replay, None)
        }
        None => (config, replay, None),
    };
    let (spec, filter_model, tuned) = match tuned {
        Some(t) => {
            note_kept_model(&t.candidates, &t.spec);
            let TunedModel {
                spec,
                model,
                motion,
                candidates: scored,
            } = t;
            (spec, model, Some((motion, scored)))
        }
        None => {
            let built = spec.build(&grid)?;
            (spec, built, None)
        }
    };
    let setup = RunSetup {
        init: &init,
        config,
        free: &free,
        matcher: &matcher,
        model,
        show_bar: !args.output.json && std::io::IsTerminal::is_terminal(&std::io::stdout()),
    };
    let (runs, clouds) = run_all(args, &setup, &replay, &filter_model, &beams)?;
    if let Some(path) = &args.trajectory {
        write_trajectory(path, &runs[0], replay.has_truth)?;
    }
    if let Some(path) = &args.truth_trajectory {
        write_tum(path, runs[0].iter().map(|s| (s.timestamp, s.truth)))?;
    }
    if let Some(path) = &args.plot {
        let truth: Vec<Pose2> = if replay.has_truth {
            replay.records.iter().map(|r| r.pose).collect()
        } else {
            Vec::new()
        };
        let estimate: Vec<Pose2> = runs[0].iter().map(|s| s.estimate).collect();
        let flagged: Vec<Pose2> = runs[0]
            .iter()
            .filter(|s| s.reliability < sensor_models::localization::FLAGGED_BELOW)
            .map(|s| s.estimate)
            .collect();
        crate::render::plot_localization(&grid, &truth, &estimate, &clouds, &flagged, path)?;
    }
    let facts = RunFacts {
        model,
        method: (model == ModelKind::Beam).then(|| spec.caster.name()),
        exponent,
        laser_offset: replay.laser_offset,
        offset_estimate: replay.offset_estimate,
        beams_per_scan: beams.len(),
        alphas: {
            let m = config.motion;
            [m.alpha1, m.alpha2, m.alpha3, m.alpha4]
        },
        motion_scale: match &tuned {
            Some((t, _)) => Some(t.fit().scale),
            None => motion_params_of(args)?.map(|(_, scale)| scale),
        },
        learned: tuned.as_ref().map(|(t, _)| t),
        model_candidates: tuned.as_ref().map_or(&[][..], |(_, c)| c.as_slice()),
        global,
        has_truth: replay.has_truth,
        json: args.output.json,
    };
    report(&facts, &runs);
    Ok(())
}
