//! `sensor-models likelihood-field score | learn`.

use sensor_models::core::JsonDocument;
use std::path::{Path, PathBuf};

use sensor_models::likelihood_field::{
    AmclLikelihoodField, EndpointLookup, FieldOptions, LearnOptions, LikelihoodField,
    LikelihoodFieldParams, UnknownSpace, learn_from_scans,
};
use sensor_models::maps::{LoadOptions, Pose2, load_map};
use sensor_models::raycast::{BeamSelection, RangeScan, Reading};

use crate::args::{self, JsonOutput};
use crate::commands::shared::{
    LearnPoses, LogInput, LogRef, ScanSubset, log_scans, print_log_likelihoods,
};
use crate::error::CliError;
use crate::input::read_poses;

/// `sensor-models likelihood-field ...`.
#[derive(clap::Subcommand, Debug)]
pub enum LikelihoodFieldCommand {
    /// Log-likelihood of a scan at each of a list of poses.
    Score(ScoreArgs),
    /// Learn z_hit, z_rand, sigma_hit by EM from a log with true poses (CARMEN or a bag).
    Learn(LearnArgs),
}

impl LikelihoodFieldCommand {
    /// Runs the command.
    pub fn run(self) -> Result<(), CliError> {
        match self {
            LikelihoodFieldCommand::Score(a) => score(&a),
            LikelihoodFieldCommand::Learn(a) => learn(
                &a.map,
                &a.log.source()?,
                a.max_range,
                a.scans,
                &a.poses,
                a.output.json,
            ),
        }
    }
}

/// `likelihood-field score MAP --params L --scan S --poses POSES`.
#[derive(clap::Args, Debug)]
pub struct ScoreArgs {
    /// (Parameters JSON: {"z_hit", "z_rand", "sigma_hit", "max_range"[, "distance_cap"]}.)
    #[command(flatten)]
    inputs: args::ScoringInputs,
    /// The scoring rule.
    #[arg(long, value_enum, default_value = "book")]
    mode: ScoreMode,
    /// Interpolate the distance bilinearly between cell centres.
    #[arg(long)]
    bilinear: bool,
    #[command(flatten)]
    output: JsonOutput,
}

/// `likelihood-field learn --map MAP --carmen LOG|--bag BAG`.
#[derive(clap::Args, Debug)]
pub struct LearnArgs {
    /// The map the log's poses refer to.
    #[arg(long)]
    map: PathBuf,
    /// The log (CARMEN FLASER / ROBOTLASER1, .gz allowed; or a bag with its ground truth).
    #[command(flatten)]
    log: LogInput,
    /// Readings at or beyond this (metres) are max range; default 81.6 (the SICK's
    /// no-return sentinel is 81.83).
    #[arg(long, value_parser = args::positive)]
    max_range: Option<f64>,
    /// Which scans to learn from.
    #[arg(long, value_enum, default_value = "all")]
    scans: ScanSubset,
    #[command(flatten)]
    poses: LearnPoses,
    #[command(flatten)]
    output: JsonOutput,
}

/// The scoring rule of `likelihood-field score --mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ScoreMode {
    /// Table 6.3 with the book's unknown-space rule: sum of ln q.
    Book,
    /// Table 6.3 with AMCL's unknown space (unknown is free, off-map at the cap).
    AmclUnknown,
    /// nav2's LikelihoodFieldModel: ln(1 + sum pz^3), unnormalized Gaussian.
    Amcl,
    /// nav2's LikelihoodFieldModelProb: sum of ln pz, unnormalized Gaussian.
    AmclProb,
}

/// `likelihood-field score`.
pub fn score(args: &ScoreArgs) -> Result<(), CliError> {
    let (json, mode, bilinear) = (args.output.json, args.mode, args.bilinear);
    let (map, params, scan, poses) = (
        &args.inputs.map,
        &args.inputs.params,
        &args.inputs.scan,
        &args.inputs.poses,
    );
    let beam_step = args.inputs.beam_step.get();
    let grid = load_map(map, LoadOptions::default())?;
    let params = LikelihoodFieldParams::read(params)?;
    let scan_path = scan;
    let scan = RangeScan::read(scan)?;
    let poses: Vec<Pose2> = read_poses(poses)?;
    let beams = BeamSelection::Every(beam_step).indices(scan.geometry().beam_count());
    let usable = beams
        .iter()
        .filter(
            |&&k| matches!(scan.reading(k), Reading::Valid(z) if !Reading::reaches(z, params.max_range)),
        )
        .count();
    if usable == 0 {
        return Err(CliError::Argument {
            flag: scan_path.display().to_string(),
            message: format!(
                "none of the {} beams used has a valid reading below max_range {} m: every pose would score 0",
                beams.len(),
                params.max_range
            ),
        });
    }
    let lls: Vec<f64> = match mode {
        ScoreMode::Book | ScoreMode::AmclUnknown => {
            let options = FieldOptions::default()
                .with_unknown(if mode == ScoreMode::Book {
                    UnknownSpace::Book
                } else {
                    UnknownSpace::Amcl
                })
                .with_lookup(if bilinear {
                    EndpointLookup::Bilinear
                } else {
                    EndpointLookup::Cell
                });
            let field = LikelihoodField::new(&grid, params, options)?;
            let mut out = vec![0.0; poses.len()];
            field.scan_log_likelihoods(&scan, &beams, &poses, &mut out);
            out
        }
        ScoreMode::Amcl => AmclLikelihoodField::new(&grid, params)?
            .cube_sum_weights(&scan, &beams, &poses)
            .into_iter()
            .map(f64::ln)
            .collect(),
        ScoreMode::AmclProb => AmclLikelihoodField::new(&grid, params)?
            .prob_log_weights(&scan, &beams, &poses, None, false),
    };
    let header = format!(
        "{} beams of {} used, mode {mode:?}",
        beams.len(),
        scan.geometry().beam_count()
    );
    print_log_likelihoods(&poses, &lls, &header, json);
    Ok(())
}

/// `likelihood-field learn --map MAP --carmen LOG|--bag BAG`.
pub fn learn(
    map: &Path,
    log: &LogRef<'_>,
    max_range: Option<f64>,
    scans: ScanSubset,
    poses: &LearnPoses,
    json: bool,
) -> Result<(), CliError> {
    let grid = load_map(map, LoadOptions::default())?;
    let (logged, range_max) = log_scans(log, max_range, scans)?;
    let logged = poses.apply(logged);
    let learned =
        learn_from_scans(&grid, &logged, range_max, LearnOptions::default()).map_err(|e| {
            CliError::Argument {
                flag: log.path().display().to_string(),
                message: e.to_string(),
            }
        })?;
    if json {
        outln!(
            "{}",
            serde_json::to_string(&learned.params).unwrap_or_default()
        );
    } else {
        let p = learned.params;
        outln!(
            "learned from {} endpoints of {} scans in {} EM iterations (mean log-likelihood {:.4})",
            learned.readings,
            logged.len(),
            learned.iterations,
            learned
                .log_likelihood_trace
                .last()
                .copied()
                .unwrap_or(f64::NAN)
        );
        outln!(
            "  z_hit {:.4}  z_rand {:.4}  sigma_hit {:.4} m  max_range {} m",
            p.z_hit,
            p.z_rand,
            p.sigma_hit,
            p.max_range
        );
        outln!("{}", p.to_json_string());
    }
    Ok(())
}
