//! Typed flags that several commands share: value parsers for poses and casters, the
//! `--unknown` choice, the `--json` switch.

use std::num::NonZeroUsize;
use std::path::PathBuf;

use sensor_models::core::Pose2;
use sensor_models::raycast::{CasterKind, UnknownCells};

/// `--json`: print one JSON object on stdout instead of a summary for a person.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct JsonOutput {
    /// Print one JSON object on stdout instead of a summary for a person.
    #[arg(long)]
    pub json: bool,
}

/// What every `score` command reads: a map, a parameters file, a scan, poses, and which beams.
#[derive(clap::Args, Debug)]
pub struct ScoringInputs {
    /// The map: a map_server YAML or a map JSON.
    pub map: PathBuf,
    /// Parameters JSON (see the group's help for its keys).
    #[arg(long)]
    pub params: PathBuf,
    /// The scan JSON.
    #[arg(long)]
    pub scan: PathBuf,
    /// JSON poses [[x, y, theta], ...].
    #[arg(long)]
    pub poses: PathBuf,
    /// Use every K-th beam (K >= 1).
    #[arg(long, default_value = "1")]
    pub beam_step: NonZeroUsize,
}

/// What the landmark commands that score or associate read: landmarks, measurements, a pose,
/// the sensor's noise.
#[derive(clap::Args, Debug)]
pub struct LandmarkInputs {
    /// Landmarks JSON {"landmarks": [{"id", "x", "y", "signature"}]}.
    #[arg(long)]
    pub landmarks: PathBuf,
    /// Measurements JSON [{"range", "bearing", "signature"}].
    #[arg(long)]
    pub measurements: PathBuf,
    /// The robot pose x,y,theta.
    #[arg(long, value_parser = pose, allow_hyphen_values = true)]
    pub pose: Pose2,
    /// Parameters JSON {"sigma_range", "sigma_bearing", "sigma_signature"}.
    #[arg(long)]
    pub params: PathBuf,
}

/// `--unknown free|occupied`: whether unknown cells stop rays.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnknownArg {
    /// Rays pass through unknown cells.
    Free,
    /// Rays stop at unknown cells (AMCL's choice).
    Occupied,
}

impl From<UnknownArg> for UnknownCells {
    fn from(u: UnknownArg) -> Self {
        match u {
            UnknownArg::Free => UnknownCells::Free,
            UnknownArg::Occupied => UnknownCells::Occupied,
        }
    }
}

/// `n` finite numbers separated by commas (`1,-2.5,3`).
pub fn finite_numbers(text: &str, n: Option<usize>) -> Result<Vec<f64>, String> {
    let values = text
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{}` is not a finite number", v.trim()))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    match n {
        Some(n) if values.len() != n => Err(format!(
            "`{text}` has {} numbers, expected {n}",
            values.len()
        )),
        _ => Ok(values),
    }
}

/// The value parser of `--pose x,y,theta`.
pub fn pose(text: &str) -> Result<Pose2, String> {
    let v = finite_numbers(text, Some(3)).map_err(|e| format!("{e} (x,y,theta)"))?;
    Ok(Pose2::new(v[0], v[1], v[2]))
}

/// The value parser of `--method`.
pub fn caster_kind(text: &str) -> Result<CasterKind, String> {
    text.parse().map_err(|_| {
        format!("`{text}` is not a caster: bresenham, dda, ray-marching, cddt, pcddt or lut")
    })
}

/// The value parser of a beam evaluation (`--evaluation`).
pub fn evaluation(text: &str) -> Result<sensor_models::beam::Evaluation, String> {
    text.parse()
        .map_err(|_| format!("`{text}` is not an evaluation: direct, exact or table"))
}

/// The value parser of a finite number (refuses NaN and infinities, which clap's f64 accepts).
pub fn finite(text: &str) -> Result<f64, String> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("`{text}` is not a finite number"))
}

/// The value parser of a finite number > 0.
pub fn positive(text: &str) -> Result<f64, String> {
    finite(text).and_then(|x| {
        if x > 0.0 {
            Ok(x)
        } else {
            Err(format!("{x} is not > 0"))
        }
    })
}

/// A probability strictly between 0 and 1 (a gate's).
pub fn probability(text: &str) -> Result<f64, String> {
    finite(text).and_then(|x| {
        if x > 0.0 && x < 1.0 {
            Ok(x)
        } else {
            Err(format!("{x} is not a probability in (0, 1)"))
        }
    })
}

/// The value parser of `--pose-noise sigma_xy,sigma_theta`: two finite numbers, neither
/// negative.
pub fn pose_noise(text: &str) -> Result<PoseNoise, String> {
    let v = finite_numbers(text, Some(2)).map_err(|e| format!("{e} (sigma_xy,sigma_theta)"))?;
    if v[0] < 0.0 || v[1] < 0.0 {
        return Err(format!("`{text}`: a standard deviation cannot be negative"));
    }
    Ok(PoseNoise {
        sigma_xy: v[0],
        sigma_theta: v[1],
    })
}

/// Gaussian pose noise: a standard deviation per position axis (metres) and for the heading
/// (radians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseNoise {
    /// Per axis, metres.
    pub sigma_xy: f64,
    /// Radians.
    pub sigma_theta: f64,
}
