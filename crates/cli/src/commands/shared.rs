//! Pieces that several command groups use: printing per-pose scores, reading a log's scans.

use std::path::{Path, PathBuf};

use serde_json::json;

use sensor_models::maps::Pose2;
use sensor_models::raycast::{
    CarmenOptions, LoggedScan, RangeScan, find_no_return, read_carmen, with_range_max,
};

use sensor_models::rosbag::{BagOptions, Truth, read_bag};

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

/// Where a command reads its log: `--carmen LOG` or `--bag BAG`, and the bag's topics and
/// frames.
#[derive(clap::Args, Debug, Clone)]
pub struct LogInput {
    /// The log file.
    #[command(flatten)]
    pub file: LogFile,
    /// How to read a bag.
    #[command(flatten)]
    pub bag: BagArgs,
}

/// `--carmen` or `--bag`, one of them.
#[derive(clap::Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct LogFile {
    /// The CARMEN log (its corrected poses are the ground truth).
    #[arg(long)]
    pub carmen: Option<PathBuf>,
    /// A ROS 2 bag: its folder (with metadata.yaml) or one .mcap or .db3 file, recorded with
    /// `ros2 bag record /scan /tf /tf_static` (docs/cli.md: frames, odometry, ground truth).
    #[arg(long)]
    pub bag: Option<PathBuf>,
}

/// How to read a bag: topics and frames by nav2's names, the ground truth when there is one.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct BagArgs {
    /// The bag's LaserScan topic (nav2's scan_topic).
    #[arg(long, value_name = "TOPIC")]
    pub scan_topic: Option<String>,
    /// The odometry frame of /tf (nav2's odom_frame_id).
    #[arg(long, value_name = "FRAME")]
    pub odom_frame: Option<String>,
    /// The robot's base frame (nav2's base_frame_id).
    #[arg(long, value_name = "FRAME")]
    pub base_frame: Option<String>,
    /// Read the odometry from this nav_msgs/Odometry topic instead of /tf.
    #[arg(long, value_name = "TOPIC")]
    pub odom_topic: Option<String>,
    /// The ground truth: a PoseStamped, PoseWithCovarianceStamped or Odometry topic of the bag
    /// (the base frame's pose in the map: motion capture, or a SLAM run).
    #[arg(long, conflicts_with = "truth", value_name = "TOPIC")]
    pub truth_topic: Option<String>,
    /// The ground truth as a TUM trajectory file (`timestamp x y z qx qy qz qw`).
    #[arg(long, value_name = "FILE.tum")]
    pub truth: Option<PathBuf>,
}

/// A log to read.
#[derive(Clone, Debug)]
pub enum LogRef<'a> {
    /// A CARMEN log.
    Carmen(&'a Path),
    /// A bag and how to read it.
    Bag(&'a Path, BagOptions),
}

impl BagArgs {
    /// Refuses a bag's flag given without `--bag` (clap's `requires` does not reach across the
    /// flattened groups).
    ///
    /// # Errors
    /// The first bag flag given.
    pub fn refuse_without_bag(&self) -> Result<(), CliError> {
        let given = [
            ("--scan-topic", self.scan_topic.is_some()),
            ("--odom-frame", self.odom_frame.is_some()),
            ("--base-frame", self.base_frame.is_some()),
            ("--odom-topic", self.odom_topic.is_some()),
            ("--truth-topic", self.truth_topic.is_some()),
            ("--truth", self.truth.is_some()),
        ];
        match given.iter().find(|(_, g)| *g) {
            Some((flag, _)) => Err(CliError::Argument {
                flag: (*flag).into(),
                message: "reads a bag: give it with --bag".into(),
            }),
            None => Ok(()),
        }
    }

    /// The reader's options: nav2's names where a flag is not given.
    pub fn options(&self) -> BagOptions {
        let d = BagOptions::default();
        BagOptions::default()
            .with_scan_topic(self.scan_topic.clone().unwrap_or(d.scan_topic))
            .with_odom_frame(self.odom_frame.clone().unwrap_or(d.odom_frame))
            .with_base_frame(self.base_frame.clone().unwrap_or(d.base_frame))
            .with_odom_topic(self.odom_topic.clone())
            .with_truth(match (&self.truth_topic, &self.truth) {
                (Some(t), _) => Truth::Topic(t.clone()),
                (None, Some(f)) => Truth::Tum(f.clone()),
                (None, None) => Truth::None,
            })
    }
}

impl LogInput {
    /// The log the flags name.
    ///
    /// # Errors
    /// A bag's flag (`--scan-topic`, `--truth-topic`, ...) given with `--carmen`.
    pub fn source(&self) -> Result<LogRef<'_>, CliError> {
        match (&self.file.carmen, &self.file.bag) {
            (_, Some(bag)) => Ok(LogRef::Bag(bag, self.bag.options())),
            (Some(carmen), None) => {
                self.bag.refuse_without_bag()?;
                Ok(LogRef::Carmen(carmen))
            }
            (None, None) => unreachable!("clap requires --carmen or --bag"),
        }
    }

    /// The log's path.
    pub fn path(&self) -> &Path {
        match (&self.file.bag, &self.file.carmen) {
            (Some(p), _) | (None, Some(p)) => p,
            (None, None) => unreachable!("clap requires --carmen or --bag"),
        }
    }
}

impl LogRef<'_> {
    /// The file or folder.
    pub fn path(&self) -> &Path {
        match self {
            LogRef::Carmen(p) | LogRef::Bag(p, _) => p,
        }
    }
}

/// The scans of a log at their true poses, the subset asked for, and the max range used: for a
/// CARMEN log `--max-range` when given, else the log's own no-return value found in its
/// readings ([`find_no_return`]), else the reader's default (81.6 m); for a bag `--max-range`
/// or the scans' own `range_max`. Says on stderr what it chose, and warns when a given
/// `--max-range` disagrees with the readings. A bag without ground truth is refused.
pub fn log_scans(
    log: &LogRef<'_>,
    max_range: Option<f64>,
    subset: ScanSubset,
) -> Result<(Vec<(Pose2, RangeScan)>, f64), CliError> {
    let (logged, chosen) = log_records(log, max_range, subset)?;
    Ok((
        logged.into_iter().map(|s| (s.pose, s.scan)).collect(),
        chosen,
    ))
}

/// [`log_scans`] with each scan's whole record (line, timestamp, raw odometry).
pub fn log_records(
    log: &LogRef<'_>,
    max_range: Option<f64>,
    subset: ScanSubset,
) -> Result<(Vec<LoggedScan>, f64), CliError> {
    let (records, chosen, notes) = log_records_noted(log, max_range, subset)?;
    for note in notes {
        eprintln!("{note}");
    }
    Ok((records, chosen))
}

/// [`log_records`], returning what it would say on stderr instead of saying it (for commands
/// that check more before they speak, so that a refusal stays one line).
pub fn log_records_noted(
    log: &LogRef<'_>,
    max_range: Option<f64>,
    subset: ScanSubset,
) -> Result<(Vec<LoggedScan>, f64, Vec<String>), CliError> {
    let read = log_records_read(log, max_range, subset, true)?;
    Ok((read.records, read.max_range, read.notes))
}

/// A log as read: its records, the max range chosen, what to say, whether the poses are a
/// ground truth (a bag without one has its odometry there).
pub struct LogRead {
    /// The records of the subset.
    pub records: Vec<LoggedScan>,
    /// The max range chosen.
    pub max_range: f64,
    /// What to say on stderr.
    pub notes: Vec<String>,
    /// Whether the records' poses are a ground truth.
    pub has_truth: bool,
}

/// [`log_records_noted`], a bag without ground truth accepted unless `require_truth`.
pub fn log_records_read(
    log: &LogRef<'_>,
    max_range: Option<f64>,
    subset: ScanSubset,
    require_truth: bool,
) -> Result<LogRead, CliError> {
    if let Some(r) = max_range {
        CarmenOptions::default()
            .with_range_max(r)
            .validate()
            .map_err(crate::error::raycast_flags)?;
    }
    let (logged, chosen, notes, has_truth) = match log {
        LogRef::Carmen(path) => {
            let (records, chosen, notes) = carmen_records(path, max_range)?;
            (records, chosen, notes, true)
        }
        LogRef::Bag(path, options) => bag_records(path, options, max_range, require_truth)?,
    };
    let name = log.path().display();
    let mut scans = Vec::new();
    for (i, s) in logged.into_iter().enumerate() {
        if subset.keeps(i) {
            let scan = with_range_max(&s.scan, chosen).map_err(|source| CliError::Invalid {
                context: format!("{name}:{}", s.line),
                source,
            })?;
            scans.push(LoggedScan { scan, ..s });
        }
    }
    Ok(LogRead {
        records: scans,
        max_range: chosen,
        notes,
        has_truth,
    })
}

/// A bag's records (refused without ground truth when `require_truth`), its max range
/// (`--max-range`, else the smallest `range_max` of its scans), notes, and whether it has a
/// ground truth.
fn bag_records(
    path: &Path,
    options: &BagOptions,
    max_range: Option<f64>,
    require_truth: bool,
) -> Result<(Vec<LoggedScan>, f64, Vec<String>, bool), CliError> {
    let log = read_bag(path, options)?;
    if require_truth && !log.has_truth {
        return Err(CliError::Argument {
            flag: path.display().to_string(),
            message: "the bag has no ground truth: give --truth-topic TOPIC (a pose topic of the bag) or --truth FILE.tum".into(),
        });
    }
    let mut notes: Vec<String> = log
        .notes
        .iter()
        .map(|n| format!("sensor-models: {n}"))
        .collect();
    let own = log
        .scans
        .iter()
        .map(|s| s.scan.geometry().range_max())
        .fold(f64::INFINITY, f64::min);
    let chosen = match max_range {
        Some(r) => r,
        None => {
            notes.push(format!(
                "sensor-models: {}: max range {own} m, the scans' range_max (--max-range overrides)",
                path.display()
            ));
            own
        }
    };
    Ok((log.scans, chosen, notes, log.has_truth))
}

fn carmen_records(
    carmen: &Path,
    max_range: Option<f64>,
) -> Result<(Vec<LoggedScan>, f64, Vec<String>), CliError> {
    let mut notes = Vec::new();
    // Read with no limit first: the no-return readings must be seen as they are.
    let open = CarmenOptions::default().with_range_max(sensor_models::core::MAX_DISTANCE);
    let logged = read_carmen(carmen, open)?;
    let found = find_no_return(&logged);
    let name = carmen.display();
    let chosen = match (max_range, found) {
        (Some(r), Some(f)) => {
            if r > f.value || r < f.value - 1.0 {
                notes.push(format!(
                    "sensor-models: warning: {name}: {:.1}% of the readings are at {:.3}-{:.3} m, the log's no-return value, but --max-range is {r} m",
                    100.0 * f.share,
                    f.value,
                    f.top
                ));
            }
            r
        }
        (Some(r), None) => r,
        (None, Some(f)) => {
            notes.push(format!(
                "sensor-models: {name}: no-return readings at {:.3}-{:.3} m ({:.1}% of readings): max range {:.3} m (--max-range overrides)",
                f.value,
                f.top,
                100.0 * f.share,
                f.max_range()
            ));
            f.max_range()
        }
        (None, None) => {
            let r = CarmenOptions::default().range_max;
            notes.push(format!(
                "sensor-models: {name}: no no-return value found in the readings: max range {r} m (--max-range overrides)"
            ));
            r
        }
    };
    Ok((logged, chosen, notes))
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

/// The options of learning from a log that choose the poses the readings are explained from.
#[derive(clap::Args, Debug, Clone)]
pub struct LearnPoses {
    /// Learn from poses perturbed by Gaussian noise `sigma_xy,sigma_theta` (metres, radians):
    /// the parameters then explain the readings as seen from a particle near, not at, the
    /// truth (Pfaff, Burgard & Fox 2006), which is what a particle filter needs; see
    /// docs/models.md. Default: the logged poses as they are.
    #[arg(long, value_parser = crate::args::pose_noise, allow_hyphen_values = true)]
    pub pose_noise: Option<crate::args::PoseNoise>,
    /// The seed of --pose-noise.
    #[arg(long, default_value_t = 0, requires = "pose_noise")]
    pub pose_seed: u64,
}

impl LearnPoses {
    /// The scans with their poses perturbed as asked (one draw per scan, from a seeded
    /// generator), or as they are.
    pub fn apply(&self, scans: Vec<(Pose2, RangeScan)>) -> Vec<(Pose2, RangeScan)> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let Some(noise) = self.pose_noise else {
            return scans;
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.pose_seed);
        let unit = Normal::new(0.0, 1.0).expect("unit normal");
        scans
            .into_iter()
            .map(|(p, s)| {
                let (dx, dy, dt) = (
                    unit.sample(&mut rng) * noise.sigma_xy,
                    unit.sample(&mut rng) * noise.sigma_xy,
                    unit.sample(&mut rng) * noise.sigma_theta,
                );
                (
                    Pose2::new(
                        p.x + dx,
                        p.y + dy,
                        sensor_models::core::wrap_angle(p.theta + dt),
                    ),
                    s,
                )
            })
            .collect()
    }
}

/// The records as CARMEN FLASER lines with `odometry` in the odometry fields (both poses the
/// laser's, the robot's taken forward by the mounting offset, as the reader expects).
pub fn write_carmen_log(
    path: &Path,
    records: &[LoggedScan],
    odometry: &[Pose2],
    written_by: &str,
    flag: &str,
) -> Result<(), CliError> {
    use std::fmt::Write as _;
    let offset = records[0].scan.geometry().sensor_pose().x;
    let mut text = format!("# written by sensor-models {written_by}\n");
    let _ = writeln!(
        text,
        "PARAM robot_frontlaser_offset {offset} sensor-models 0"
    );
    for (r, odom) in records.iter().zip(odometry) {
        let g = r.scan.geometry();
        let n = g.beam_count();
        let span = if n % 2 == 1 && n > 1 { n - 1 } else { n };
        let flaser = (g.angle_min() + std::f64::consts::FRAC_PI_2).abs() < 1e-9
            && (g.angle_increment() - std::f64::consts::PI / span as f64).abs() < 1e-9
            && g.sensor_pose() == Pose2::new(offset, 0.0, 0.0);
        if !flaser {
            return Err(CliError::Argument {
                flag: flag.into(),
                message: format!(
                    "the scan of line {} is not a FLASER scan (180 degrees from -90, the laser {offset} m ahead): only FLASER logs can be written",
                    r.line
                ),
            });
        }
        let laser = r.pose * Pose2::new(offset, 0.0, 0.0);
        let odom = *odom * Pose2::new(offset, 0.0, 0.0);
        let _ = write!(text, "FLASER {n}");
        for z in r.scan.ranges() {
            let _ = write!(text, " {z}");
        }
        let _ = writeln!(
            text,
            " {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {} sensor-models {}",
            laser.x, laser.y, laser.theta, odom.x, odom.y, odom.theta, r.timestamp, r.timestamp
        );
    }
    let bytes = if path.extension().is_some_and(|e| e == "gz") {
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut enc, text.as_bytes()).map_err(|e| CliError::io(path, e))?;
        enc.finish().map_err(|e| CliError::io(path, e))?
    } else {
        text.into_bytes()
    };
    sensor_models::core::write_atomically(path, &bytes).map_err(|e| CliError::io(path, e))
}
