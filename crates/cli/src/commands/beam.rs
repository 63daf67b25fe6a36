//! `sensor-models beam density | score | sample | learn`.

use sensor_models::core::JsonDocument;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use serde_json::json;

use sensor_models::beam::{
    BeamModel, BeamParams, BeamScorer, Evaluation, LearnOptions, learn_from_pairs, pairs_from_scans,
};
use sensor_models::maps::{LoadOptions, Pose2, load_map};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeScan, Reading, UnknownCells, build_caster,
};

use crate::args::{self, JsonOutput};
use crate::commands::shared::{
    BagArgs, LearnPoses, LogRef, ScanSubset, log_scans, print_log_likelihoods,
};
use crate::error::CliError;
use crate::input::{read_json, read_poses};
use crate::render::plot_beam_density;

/// `sensor-models beam ...`.
#[derive(clap::Subcommand, Debug)]
pub enum BeamCommand {
    /// The density p(z | z*) and its weighted components at readings z.
    Density(DensityArgs),
    /// Log-likelihood of a scan at each of a list of poses (z* from a ray caster).
    Score(ScoreArgs),
    /// A scan sampled from the model at a pose (the scan JSON S gives the geometry).
    Sample(SampleArgs),
    /// Learn the parameters by EM: from (z, z*) pairs, or from a map and a log (CARMEN or a bag).
    Learn(Box<LearnArgs>),
}

impl BeamCommand {
    /// Runs the command.
    pub fn run(self) -> Result<(), CliError> {
        match self {
            BeamCommand::Density(a) => {
                density(&a.params, a.z_star, &a.z, a.plot.as_deref(), a.output.json)
            }
            BeamCommand::Score(a) => score(&a),
            BeamCommand::Sample(a) => sample(&a),
            BeamCommand::Learn(a) => learn_cmd(&a),
        }
    }
}

/// `beam density --params B --z-star Z --z ZS`.
#[derive(clap::Args, Debug)]
pub struct DensityArgs {
    /// Parameters JSON {"z_hit", "z_short", "z_max", "z_rand", "sigma_hit", "lambda_short", "max_range"}.
    #[arg(long)]
    params: PathBuf,
    /// The expected range z*, metres (0 to max_range).
    #[arg(long, value_parser = args::finite)]
    z_star: f64,
    /// Readings: comma-separated (1,2.5,3) or start:stop:count (0:10:101).
    #[arg(long, allow_hyphen_values = true)]
    z: String,
    /// Also draw the density and its components (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[command(flatten)]
    output: JsonOutput,
}

/// `beam score MAP --params B --scan S --poses POSES`.
#[derive(clap::Args, Debug)]
pub struct ScoreArgs {
    #[command(flatten)]
    inputs: args::ScoringInputs,
    /// The caster for z*.
    #[arg(long, default_value = "dda", value_parser = args::caster_kind)]
    method: CasterKind,
    /// How each beam's ln p is computed: `direct` (Table 6.1 to 1e-4 nats), `exact` (the f64
    /// reference, slower) or `table` (the (z*, z) table: fastest, approximate).
    #[arg(long, default_value = "direct", value_parser = args::evaluation)]
    evaluation: Evaluation,
    #[command(flatten)]
    output: JsonOutput,
}

/// `beam sample MAP --params B --scan S --pose x,y,theta`: prints a scan JSON.
#[derive(clap::Args, Debug)]
pub struct SampleArgs {
    /// The map.
    map: PathBuf,
    /// Parameters JSON.
    #[arg(long)]
    params: PathBuf,
    /// A scan JSON whose geometry (angles, range limits, sensor pose) to use.
    #[arg(long)]
    scan: PathBuf,
    /// The robot pose x,y,theta.
    #[arg(long, value_parser = args::pose, allow_hyphen_values = true)]
    pose: Pose2,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The caster for z*.
    #[arg(long, default_value = "dda", value_parser = args::caster_kind)]
    method: CasterKind,
}

/// `beam learn`, in one of two modes.
#[derive(clap::Args, Debug)]
#[command(after_help = "Two modes:\n  \
    beam learn --pairs PAIRS.json --max-range R    from (z, z*) pairs [[z, z_star], ...]\n  \
    beam learn --map MAP --carmen LOG [--scans S]  from a log with corrected poses (z* cast on MAP)\n  \
    beam learn --map MAP --bag BAG --truth-topic T  from a bag with its ground truth")]
#[group(id = "source", required = true, multiple = true, args = ["pairs", "carmen", "bag"])]
pub struct LearnArgs {
    /// Mode 1: JSON pairs [[z, z_star], ...] (needs --max-range).
    #[arg(long, conflicts_with_all = ["map", "carmen", "bag"], requires = "max_range")]
    pairs: Option<PathBuf>,
    /// The sensor's maximum range, metres (required with --pairs; default 81.6 with --carmen).
    #[arg(long, value_parser = args::positive)]
    max_range: Option<f64>,
    /// Mode 2: the map the log's poses refer to (with --carmen or --bag).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Mode 2: a CARMEN log with corrected poses (with --map).
    #[arg(long, requires = "map", conflicts_with = "bag")]
    carmen: Option<PathBuf>,
    /// Mode 2: a ROS 2 bag with its ground truth (with --map; docs/cli.md).
    #[arg(long, requires = "map")]
    bag: Option<PathBuf>,
    /// Mode 2: how to read the bag.
    #[command(flatten)]
    bag_args: BagArgs,
    /// Mode 2: which scans of the log.
    #[arg(long, value_enum, default_value = "all")]
    scans: ScanSubset,
    /// Mode 2: the poses the readings are explained from.
    #[command(flatten)]
    poses: LearnPoses,
    /// Mode 2: how unknown cells treat the rays that cast z*: free (pass through) or occupied
    /// (stop, as nav2's ray casting does); learn with the rule the filter will use.
    #[arg(long, value_enum, default_value = "free")]
    unknown: args::UnknownArg,
    /// Draw the learned density over a histogram of the readings near --plot-z-star (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The expected range the plot shows (metres).
    #[arg(long, default_value_t = 3.0, value_parser = args::positive)]
    plot_z_star: f64,
    #[command(flatten)]
    output: JsonOutput,
}

fn learn_cmd(a: &LearnArgs) -> Result<(), CliError> {
    let log = match (&a.carmen, &a.bag) {
        (Some(c), _) => {
            a.bag_args.refuse_without_bag()?;
            Some(LogRef::Carmen(c))
        }
        (None, Some(b)) => Some(LogRef::Bag(b, a.bag_args.options())),
        (None, None) => {
            a.bag_args.refuse_without_bag()?;
            None
        }
    };
    let source = match (&a.pairs, &a.map, log) {
        (Some(p), _, _) => LearnSource::Pairs(p),
        (None, Some(m), Some(log)) => LearnSource::Log {
            map: m,
            log,
            scans: a.scans,
            poses: &a.poses,
            unknown: a.unknown.into(),
        },
        _ => {
            return Err(CliError::Argument {
                flag: "--pairs".into(),
                message:
                    "give --pairs F --max-range R, or --map MAP with --carmen LOG or --bag BAG"
                        .into(),
            });
        }
    };
    let plot = a.plot.as_deref().map(|path| FitPlot {
        path,
        z_star: a.plot_z_star,
    });
    learn_params(source, a.max_range, plot, a.output.json)
}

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
    if !(0.0..=params.max_range).contains(&z_star) {
        return Err(CliError::Argument {
            flag: "--z-star".into(),
            message: format!(
                "{z_star} is not an expected range from 0 to max_range {} m",
                params.max_range
            ),
        });
    }
    let zs = parse_readings(readings)?;
    let c: Vec<_> = zs.iter().map(|&z| model.components(z, z_star)).collect();
    if let Some(path) = plot {
        plot_beam_density(&model, z_star, path)?;
    }
    if json {
        outln!(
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
        outln!("z*  = {z_star} m, max_range = {} m", params.max_range);
        outln!(
            "{:>10} {:>12} {:>12} {:>12} {:>12} {:>12}",
            "z",
            "p",
            "hit",
            "short",
            "max",
            "rand"
        );
        for (z, c) in zs.iter().zip(&c) {
            outln!(
                "{z:>10.4} {:>12.6} {:>12.6} {:>12.6} {:>12.6} {:>12.6}",
                c.total(),
                c.hit,
                c.short,
                c.max,
                c.rand
            );
        }
        if let Some(p) = plot {
            outln!("plot written to {}", p.display());
        }
    }
    Ok(())
}

/// `beam score`.
pub fn score(args: &ScoreArgs) -> Result<(), CliError> {
    let (json, inputs) = (args.output.json, &args.inputs);
    let grid = load_map(&inputs.map, LoadOptions::default())?;
    let params = BeamParams::read(&inputs.params)?;
    let model = BeamModel::new(params)?;
    let scan = RangeScan::read(&inputs.scan)?;
    let poses = read_poses(&inputs.poses)?;
    let caster = build_caster(
        args.method,
        &grid,
        params.max_range,
        CasterOptions::default(),
    )?;
    let evaluation = args.evaluation;
    let scorer = BeamScorer::new(model, evaluation);
    let beams = BeamSelection::Every(inputs.beam_step.get()).indices(scan.geometry().beam_count());
    if beams.iter().all(|&k| scan.reading(k) == Reading::Invalid) {
        return Err(CliError::Argument {
            flag: inputs.scan.display().to_string(),
            message: format!(
                "none of the {} beams used has a reading (all NaN or below range_min): every pose would score 0",
                beams.len()
            ),
        });
    }
    let mut out = vec![0.0; poses.len()];
    scorer.scan_log_likelihoods(caster.as_ref(), &scan, &beams, &poses, &mut out);
    let header = format!(
        "{} of {} beams, caster {}, evaluation {}",
        beams.len(),
        scan.geometry().beam_count(),
        caster.name(),
        evaluation.name()
    );
    print_log_likelihoods(&poses, &out, &header, json);
    Ok(())
}

/// `beam sample`: a scan JSON with the geometry of `scan`.
pub fn sample(a: &SampleArgs) -> Result<(), CliError> {
    let grid = load_map(&a.map, LoadOptions::default())?;
    let params = BeamParams::read(&a.params)?;
    let model = BeamModel::new(params)?;
    let geometry = RangeScan::read(&a.scan)?.geometry().clone();
    let pose = a.pose;
    let caster = build_caster(a.method, &grid, params.max_range, CasterOptions::default())?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(a.seed);
    let sampled = model.sample_scan(caster.as_ref(), &geometry, &pose, &mut rng);
    outln!("{}", sampled.to_json_string());
    Ok(())
}

/// Where `beam learn` gets its pairs.
pub enum LearnSource<'a> {
    /// A JSON file of `[[z, z_star], ...]`.
    Pairs(&'a Path),
    /// A map and a log with true poses (CARMEN, or a bag with its ground truth).
    Log {
        /// The map.
        map: &'a Path,
        /// The log.
        log: LogRef<'a>,
        /// Which scans.
        scans: ScanSubset,
        /// The poses the readings are explained from.
        poses: &'a LearnPoses,
        /// How unknown cells stop the rays that cast z*.
        unknown: UnknownCells,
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
    let source_name = match &source {
        LearnSource::Pairs(path) => path.display().to_string(),
        LearnSource::Log { log, .. } => log.path().display().to_string(),
    };
    let (pairs, max_range) = match source {
        LearnSource::Pairs(path) => {
            let pairs: Vec<[f64; 2]> = read_json(path)?;
            let max_range = max_range.ok_or_else(|| CliError::Argument {
                flag: "--max-range".into(),
                message: "required with --pairs".into(),
            })?;
            (pairs, max_range)
        }
        LearnSource::Log {
            map,
            log,
            scans,
            poses,
            unknown,
        } => {
            let grid = load_map(map, LoadOptions::default())?;
            let (scans, range) = log_scans(&log, max_range, scans)?;
            let scans = poses.apply(scans);
            let r = range;
            let caster = build_caster(
                CasterKind::Dda,
                &grid,
                range,
                CasterOptions::default().with_unknown(unknown),
            )?;
            (pairs_from_scans(caster.as_ref(), &scans, r), r)
        }
    };
    if !(max_range.is_finite() && max_range > 0.0) {
        return Err(CliError::Argument {
            flag: "--max-range".into(),
            message: format!("{max_range} is not a positive range"),
        });
    }
    // The same documented starts as `evaluate`, keeping the best final likelihood.
    let learned = learn_from_pairs(&pairs, max_range, LearnOptions::default()).map_err(|e| {
        CliError::Argument {
            flag: source_name,
            message: e.to_string(),
        }
    })?;
    if let Some(plot) = &plot {
        let model = BeamModel::new(learned.params)?;
        let window = (0.02 * max_range).max(0.05);
        crate::render::plot_beam_fit(&model, &pairs, plot.z_star, window, plot.path)?;
    }
    if json {
        outln!(
            "{}",
            serde_json::to_string(&learned.params).unwrap_or_default()
        );
    } else {
        let p = learned.params;
        outln!(
            "learned from {} pairs in {} EM iterations (mean log-likelihood {:.4})",
            learned.pairs,
            learned.iterations,
            learned
                .log_likelihood_trace
                .last()
                .copied()
                .unwrap_or(f64::NAN)
        );
        outln!(
            "  z_hit {:.4}  z_short {:.4}  z_max {:.4}  z_rand {:.4}  sigma_hit {:.4} m  lambda_short {:.4} /m",
            p.z_hit,
            p.z_short,
            p.z_max,
            p.z_rand,
            p.sigma_hit,
            p.lambda_short
        );
        outln!("{}", p.to_json_string());
    }
    Ok(())
}
