//! Typed flags that several commands share: value parsers for poses and casters, the
//! `--unknown` choice, the `--json` switch.

use sensor_models::core::Pose2;
use sensor_models::raycast::{CasterKind, UnknownCells};

/// `--json`: print one JSON object on stdout instead of a summary for a person.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct JsonOutput {
    /// Print one JSON object on stdout instead of a summary for a person.
    #[arg(long)]
    pub json: bool,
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
