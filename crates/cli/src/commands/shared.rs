//! Pieces that several command groups use: printing per-pose scores, reading a log's scans.

use std::path::Path;

use serde_json::json;

use sensor_models::maps::Pose2;
use sensor_models::raycast::{CarmenOptions, RangeScan, read_carmen};

use crate::error::CliError;

/// Which scans of a log to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ScanSubset {
    /// Every scan.
    All,
    /// Scans 0, 2, 4, ...
    Even,
    /// Scans 1, 3, 5, ...
    Odd,
}

impl ScanSubset {
    /// Whether scan `i` (0-based, in log order) belongs to the subset.
    pub fn keeps(&self, i: usize) -> bool {
        match self {
            ScanSubset::All => true,
            ScanSubset::Even => i.is_multiple_of(2),
            ScanSubset::Odd => !i.is_multiple_of(2),
        }
    }
}

/// The scans of a CARMEN log at their corrected poses, the subset asked for, with readings at or
/// beyond `max_range` (default: the reader's) as max range. Returns the range used too.
pub fn log_scans(
    carmen: &Path,
    max_range: Option<f64>,
    subset: ScanSubset,
) -> Result<(Vec<(Pose2, RangeScan)>, f64), CliError> {
    let mut options = CarmenOptions::default();
    if let Some(r) = max_range {
        options.range_max = r;
    }
    options.validate().map_err(crate::error::raycast_flags)?;
    let scans = read_carmen(carmen, options)?
        .into_iter()
        .enumerate()
        .filter(|(i, _)| subset.keeps(*i))
        .map(|(_, s)| (s.pose, s.scan))
        .collect();
    Ok((scans, options.range_max))
}

/// Prints one log-likelihood per pose: `{"log_likelihoods": [...]}` (`null` where not finite:
/// JSON has no NaN), or a header line and a line per pose.
pub fn print_log_likelihoods(poses: &[Pose2], values: &[f64], header: &str, json: bool) {
    let values: Vec<Option<f64>> = values.iter().map(|v| v.is_finite().then_some(*v)).collect();
    if json {
        outln!("{}", json!({ "log_likelihoods": values }));
        return;
    }
    outln!("{header}");
    for (p, v) in poses.iter().zip(&values) {
        match v {
            Some(v) => outln!("({:.3}, {:.3}, {:.4})  {v:.4}", p.x, p.y, p.theta),
            None => outln!("({:.3}, {:.3}, {:.4})  -", p.x, p.y, p.theta),
        }
    }
}
