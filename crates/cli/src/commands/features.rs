//! `sensor-models features likelihood | associate | sample-pose`.

use sensor_models::core::JsonDocument;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use serde_json::json;

use sensor_models::features::{
    AssociationMethod, AssociationOptions, FeatureModel, JointTest, LandmarkParams, Measurement,
    associate,
};
use sensor_models::maps::{LandmarkMap, Pose2};

use crate::args::{self, JsonOutput};
use crate::error::CliError;

/// `sensor-models features ...`.
#[derive(clap::Subcommand, Debug)]
pub enum FeaturesCommand {
    /// The likelihood of measurements of given landmarks from a pose (Table 6.4).
    Likelihood(LikelihoodArgs),
    /// Which landmark each measurement saw.
    Associate(AssociateArgs),
    /// Round landmarks (with their diameters) and line segments found in a scan.
    Extract(ExtractArgs),
    /// Robot poses consistent with one measurement of a known landmark (Table 6.5); prints
    /// `{"poses": [[x, y, theta], ...]}`.
    SamplePose(SamplePoseArgs),
}

impl FeaturesCommand {
    /// Runs the command.
    pub fn run(self) -> Result<(), CliError> {
        match self {
            FeaturesCommand::Likelihood(a) => {
                likelihood(&a.inputs, &a.correspondences, a.output.json)
            }
            FeaturesCommand::Associate(a) => associate_cmd(
                &a.inputs,
                a.method,
                a.pose_cov.as_deref(),
                a.joint_test,
                (a.gate, a.joint_gate),
                a.output.json,
            ),
            FeaturesCommand::Extract(a) => extract_cmd(&a.scan, a.sigma_range, a.output.json),
            FeaturesCommand::SamplePose(a) => sample_pose(
                &a.landmarks,
                &a.measurement,
                a.landmark,
                &a.params,
                a.count,
                a.seed,
            ),
        }
    }
}

/// `features likelihood`.
#[derive(clap::Args, Debug)]
pub struct LikelihoodArgs {
    #[command(flatten)]
    inputs: args::LandmarkInputs,
    /// The landmark id of each measurement: j1,j2,...
    #[arg(long, allow_hyphen_values = true)]
    correspondences: String,
    #[command(flatten)]
    output: JsonOutput,
}

/// `features associate`.
#[derive(clap::Args, Debug)]
pub struct AssociateArgs {
    #[command(flatten)]
    inputs: args::LandmarkInputs,
    /// ml, nn, gnn or jcbb.
    #[arg(long, default_value = "jcbb")]
    method: AssociationMethod,
    /// The pose covariance, nine numbers row-major (default 0: a known pose).
    #[arg(long, allow_hyphen_values = true)]
    pose_cov: Option<String>,
    /// JCBB's joint test: relinearized (at each hypothesis' own pose estimate) or linear (at
    /// the given pose, Neira & Tardos' original).
    #[arg(long, value_enum, default_value = "relinearized")]
    joint_test: JointTestArg,
    /// The individual gates' probability (chi-square, 3 degrees of freedom).
    #[arg(long, default_value = "0.95", value_parser = args::probability)]
    gate: f64,
    /// JCBB's joint gate probability (default 0.999, or --gate if higher; give --gate's value
    /// for Neira & Tardos' single probability).
    #[arg(long, value_parser = args::probability)]
    joint_gate: Option<f64>,
    #[command(flatten)]
    output: JsonOutput,
}

/// `--joint-test`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum JointTestArg {
    /// At each hypothesis' own pose estimate (Gauss-Newton with the pose prior).
    Relinearized,
    /// Linearised once at the given pose.
    Linear,
}

/// `features extract --scan S`.
#[derive(clap::Args, Debug)]
pub struct ExtractArgs {
    /// The scan JSON.
    #[arg(long)]
    scan: PathBuf,
    /// The sensor's range noise, metres (breakpoints and covariances).
    #[arg(long, default_value_t = 0.01, value_parser = args::positive)]
    sigma_range: f64,
    #[command(flatten)]
    output: JsonOutput,
}

/// `features sample-pose`.
#[derive(clap::Args, Debug)]
pub struct SamplePoseArgs {
    /// Landmarks JSON.
    #[arg(long)]
    landmarks: PathBuf,
    /// The measurement r,phi,s (r > 0).
    #[arg(long, allow_hyphen_values = true)]
    measurement: String,
    /// The id of the landmark measured.
    #[arg(long)]
    landmark: u32,
    /// Parameters JSON.
    #[arg(long)]
    params: PathBuf,
    /// How many poses (at most 10000000).
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}
use crate::input::read_json;

fn numbers(flag: &str, text: &str) -> Result<Vec<f64>, CliError> {
    args::finite_numbers(text, None).map_err(|message| CliError::Argument {
        flag: flag.into(),
        message,
    })
}

fn model_of(params: &Path) -> Result<FeatureModel, CliError> {
    Ok(FeatureModel::new(
        LandmarkParams::read(params)?,
        Pose2::IDENTITY,
    )?)
}

fn measurements_of(path: &Path) -> Result<Vec<Measurement>, CliError> {
    let z: Vec<Measurement> = read_json(path)?;
    if let Some(i) = z
        .iter()
        .position(|m| !(m.range.is_finite() && m.bearing.is_finite() && m.signature.is_finite()))
    {
        return Err(CliError::Json {
            path: path.to_path_buf(),
            message: format!("measurement {i} is not finite"),
        });
    }
    Ok(z)
}

/// `features likelihood`.
pub fn likelihood(
    inputs: &args::LandmarkInputs,
    correspondences: &str,
    json: bool,
) -> Result<(), CliError> {
    let (landmarks, measurements, pose, params) = (
        &inputs.landmarks,
        &inputs.measurements,
        inputs.pose,
        &inputs.params,
    );
    let map = LandmarkMap::read(landmarks)?;
    let z = measurements_of(measurements)?;
    let model = model_of(params)?;
    let ids: Vec<u32> = correspondences
        .split(',')
        .map(|v| {
            v.trim().parse::<u32>().map_err(|_| CliError::Argument {
                flag: "--correspondences".into(),
                message: format!("`{v}` is not a landmark id"),
            })
        })
        .collect::<Result<_, _>>()?;
    if ids.len() != z.len() {
        return Err(CliError::Argument {
            flag: "--correspondences".into(),
            message: format!("{} ids for {} measurements", ids.len(), z.len()),
        });
    }
    let mut logs = Vec::with_capacity(z.len());
    for (m, id) in z.iter().zip(&ids) {
        let landmark = map.get(*id).ok_or_else(|| CliError::Argument {
            flag: "--correspondences".into(),
            message: format!("landmark {id} is not in {}", landmarks.display()),
        })?;
        logs.push(model.log_likelihood(m, &pose, landmark));
    }
    let total: f64 = logs.iter().sum();
    let likelihoods: Vec<f64> = logs.iter().map(|l| l.exp()).collect();
    if json {
        outln!(
            "{}",
            json!({ "likelihoods": likelihoods, "log_likelihood": total })
        );
    } else {
        for ((m, id), p) in z.iter().zip(&ids).zip(&likelihoods) {
            outln!(
                "landmark {id:>4}: range {:.3} bearing {:.4}  p = {p:.6e}",
                m.range,
                m.bearing
            );
        }
        outln!("log-likelihood {total:.6}");
    }
    Ok(())
}

/// `features associate`.
pub fn associate_cmd(
    inputs: &args::LandmarkInputs,
    method: AssociationMethod,
    pose_cov: Option<&str>,
    joint_test: JointTestArg,
    (gate, joint_gate): (f64, Option<f64>),
    json: bool,
) -> Result<(), CliError> {
    let pose = inputs.pose;
    let map = LandmarkMap::read(&inputs.landmarks)?;
    let z = measurements_of(&inputs.measurements)?;
    let model = model_of(&inputs.params)?;
    let mut options = AssociationOptions::default()
        .with_method(method)
        .with_gate_probability(gate)
        .with_joint_gate_probability(joint_gate)
        .with_joint_test(match joint_test {
            JointTestArg::Relinearized => JointTest::Relinearized,
            JointTestArg::Linear => JointTest::Linear,
        });
    if let Some(text) = pose_cov {
        let v = numbers("--pose-cov", text)?;
        if v.len() != 9 {
            return Err(CliError::Argument {
                flag: "--pose-cov".into(),
                message: format!("{} numbers, want 9 (row-major 3 x 3)", v.len()),
            });
        }
        let p = nalgebra::Matrix3::from_row_slice(&v);
        if (p - p.transpose()).abs().max() > 1e-9 * p.abs().max().max(1.0)
            || p.symmetric_eigenvalues().iter().any(|&e| e < -1e-12)
        {
            return Err(CliError::Argument {
                flag: "--pose-cov".into(),
                message: "not a symmetric positive semi-definite matrix".into(),
            });
        }
        options.pose_covariance = p;
    }
    let a = associate(&model, &map, &pose, &z, &options);
    if json {
        outln!(
            "{}",
            json!({ "correspondences": a.correspondences, "nodes": a.nodes, "work": a.work, "fell_back": a.fell_back })
        );
    } else {
        for (i, c) in a.correspondences.iter().enumerate() {
            match c {
                Some(id) => outln!("measurement {i:>3} -> landmark {id}"),
                None => outln!("measurement {i:>3} -> none"),
            }
        }
        if a.nodes > 0 {
            outln!(
                "JCBB visited {} nodes, {} units of work{}",
                a.nodes,
                a.work,
                if a.fell_back {
                    " (past its budget: by clusters, some by GNN)"
                } else {
                    ""
                }
            );
        }
    }
    Ok(())
}

/// `features sample-pose`.
pub fn sample_pose(
    landmarks: &Path,
    measurement: &str,
    landmark: u32,
    params: &Path,
    count: usize,
    seed: u64,
) -> Result<(), CliError> {
    let map = LandmarkMap::read(landmarks)?;
    let v = numbers("--measurement", measurement)?;
    let [range, bearing, signature] = v[..] else {
        return Err(CliError::Argument {
            flag: "--measurement".into(),
            message: format!("`{measurement}` is not r,phi,s"),
        });
    };
    if range <= 0.0 {
        return Err(CliError::Argument {
            flag: "--measurement".into(),
            message: format!(
                "the range {range} is not > 0 (a landmark is measured from outside it)"
            ),
        });
    }
    let m = map.get(landmark).ok_or_else(|| CliError::Argument {
        flag: "--landmark".into(),
        message: format!("landmark {landmark} is not in {}", landmarks.display()),
    })?;
    if count > 10_000_000 {
        return Err(CliError::Argument {
            flag: "--count".into(),
            message: format!("{count} is more than 10000000 poses"),
        });
    }
    let model = model_of(params)?;
    let z = Measurement {
        range,
        bearing,
        signature,
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let poses: Vec<[f64; 3]> = (0..count)
        .map(|_| model.sample_pose(&z, m, &mut rng).into())
        .collect();
    outln!("{}", json!({ "poses": poses }));
    Ok(())
}

/// Runs `features extract --scan S`.
pub fn extract_cmd(scan: &Path, sigma_range: f64, json: bool) -> Result<(), CliError> {
    let scan = sensor_models::raycast::RangeScan::read(scan)?;
    let g = scan.geometry();
    if !(sigma_range.is_finite() && sigma_range > 0.0) {
        return Err(CliError::Argument {
            flag: "--sigma-range".into(),
            message: format!("{sigma_range} is not a positive number"),
        });
    }
    let points = sensor_models::features::ScanPoints {
        ranges: scan.ranges(),
        angle_min: g.angle_min(),
        angle_increment: g.angle_increment(),
        range_min: g.range_min(),
        range_max: g.range_max(),
    };
    let options = sensor_models::features::ExtractOptions::default().with_sigma_range(sigma_range);
    let found = sensor_models::features::extract(&points, &options);
    // Sensor frame -> robot frame: the scan's mounting pose.
    let mount = g.sensor_pose();
    if json {
        outln!(
            "{}",
            json!({ "landmarks": found.landmarks, "lines": found.lines, "sensor_pose": [mount.x, mount.y, mount.theta] })
        );
    } else {
        outln!(
            "{} round landmarks, {} line segments (sensor frame)",
            found.landmarks.len(),
            found.lines.len()
        );
        for c in &found.landmarks {
            outln!(
                "  landmark: range {:.3} m, bearing {:.4} rad, diameter {:.3} m ({} points, rms {:.4} m)",
                c.range,
                c.bearing,
                c.signature,
                c.points,
                c.rms
            );
        }
        for l in &found.lines {
            outln!(
                "  line: rho {:.3} m, alpha {:.4} rad, from ({:.3}, {:.3}) to ({:.3}, {:.3}), {} points",
                l.rho,
                l.alpha,
                l.start[0],
                l.start[1],
                l.end[0],
                l.end[1],
                l.points
            );
        }
    }
    Ok(())
}
