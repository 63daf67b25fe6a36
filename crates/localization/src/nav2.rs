//! nav2_amcl compatibility: its parameter file (the `amcl: ros__parameters:` block of
//! nav2_params.yaml) read into this crate's settings, its `max_beams` rule and its convergence
//! distance. As `beluga_ros` keeps ROS out of Beluga's core, nothing else in the crate knows
//! nav2's names.
//!
//! ```
//! use sensor_models_localization::nav2::{Nav2Amcl, nav2_beams};
//! use sensor_models_localization::ModelKind;
//!
//! let yaml = serde_json::json!({"amcl": {"ros__parameters": {
//!     "laser_model_type": "likelihood_field_prob", "max_beams": 60, "alpha1": 0.05}}});
//! let nav2 = Nav2Amcl::from_value(&yaml, std::path::Path::new("nav2_params.yaml")).unwrap();
//! assert_eq!(nav2.model_kind(), Some(ModelKind::AmclProb));
//! assert_eq!(nav2.filter.motion.alpha1, 0.05);
//! // nav2's rule: every (n - 1) / (max_beams - 1)-th beam; 361 beams give 61.
//! assert_eq!(nav2_beams(361, 60).len(), 61);
//! ```

use std::path::Path;

use serde_json::{Map, Value};

use sensor_models_beam::BeamParams;
use sensor_models_core::{BeamSelection, Pose2};

use crate::error::LocalizationError;
use crate::spec::{BeamSkipSpec, FieldParams, ModelKind, ModelSpec, defaults};
use crate::{FilterConfig, MotionKind, OdometryMotionModel, ResamplePolicy};

/// nav2's distance for a converged cloud (`pf_update_converged`'s `dist_threshold`), metres:
/// every particle within this of the mean in x and in y.
pub const NAV2_CONVERGED_DISTANCE: f64 = 0.5;

/// The beams nav2 scores of a scan of `beam_count` beams with `max_beams` (its
/// `LaserData`'s rule: every `(beam_count - 1) / (max_beams - 1)`-th beam from beam 0, in
/// integer division, at least every beam).
pub fn nav2_beams(beam_count: usize, max_beams: usize) -> Vec<usize> {
    BeamSelection::MaxBeams(max_beams).indices(beam_count)
}

/// The nav2 amcl parameters this project reads; anything else is named in a warning.
const KNOWN: &[&str] = &[
    "alpha1",
    "alpha2",
    "alpha3",
    "alpha4",
    "alpha5",
    "z_hit",
    "z_short",
    "z_max",
    "z_rand",
    "sigma_hit",
    "lambda_short",
    "laser_likelihood_max_dist",
    "laser_model_type",
    "robot_model_type",
    "max_beams",
    "min_particles",
    "max_particles",
    "pf_err",
    "pf_z",
    "recovery_alpha_slow",
    "recovery_alpha_fast",
    "resample_interval",
    "update_min_d",
    "update_min_a",
    "set_initial_pose",
    "initial_pose",
    "laser_max_range",
    "laser_min_range",
    "do_beamskip",
    "beam_skip_distance",
    "beam_skip_threshold",
    "beam_skip_error_threshold",
];

/// Parameters nav2 has that change nothing here (frames, topics, timing, ROS plumbing): read
/// without a warning.
const IGNORED: &[&str] = &[
    "base_frame_id",
    "global_frame_id",
    "odom_frame_id",
    "scan_topic",
    "map_topic",
    "tf_broadcast",
    "transform_tolerance",
    "save_pose_rate",
    "use_sim_time",
    "always_reset_initial_pose",
    "first_map_only",
    "bond_disable_heartbeat_timeout",
    "introspection_mode",
];

/// What a nav2 amcl YAML sets.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Nav2Amcl {
    /// The filter's settings.
    pub filter: FilterConfig,
    /// The beam model's intrinsic parameters (max range filled in by the caller), weights as
    /// given (nav2's defaults sum to 1.1).
    pub beam: BeamParams,
    /// The likelihood fields' z_hit, z_rand, sigma_hit.
    pub field: FieldParams,
    /// `laser_likelihood_max_dist`.
    pub max_dist: f64,
    /// `laser_model_type`: "beam", "likelihood_field" or "likelihood_field_prob".
    pub laser_model: Option<String>,
    /// `max_beams`.
    pub max_beams: Option<usize>,
    /// `do_beamskip` with `beam_skip_distance`, `beam_skip_threshold` and
    /// `beam_skip_error_threshold` (nav2's defaults 0.5, 0.3, 0.9), when `do_beamskip` is true.
    pub beam_skip: Option<BeamSkipSpec>,
    /// `initial_pose` when `set_initial_pose` is true.
    pub initial_pose: Option<Pose2>,
    /// Warnings: parameters this project does not know, and ones it reads but does not use.
    pub warnings: Vec<String>,
}

/// The `amcl.ros__parameters` mapping of a file, read a parameter at a time; every error names
/// the file and the parameter.
struct Params<'a> {
    path: &'a Path,
    map: &'a Map<String, Value>,
}

impl Params<'_> {
    fn bad(&self, key: &str, value: &Value, reason: &str) -> LocalizationError {
        LocalizationError::Nav2Parameter {
            path: self.path.into(),
            key: key.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// A finite number, when given.
    fn number(&self, key: &str) -> Result<Option<f64>, LocalizationError> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => match v.as_f64() {
                Some(x) if x.is_finite() => Ok(Some(x)),
                _ => Err(self.bad(key, v, "is not a finite number")),
            },
        }
    }

    /// A finite number, or `default` when not given.
    fn number_or(&self, key: &str, default: f64) -> Result<f64, LocalizationError> {
        Ok(self.number(key)?.unwrap_or(default))
    }

    /// A whole number from 1 to 1e7, when given.
    fn count(&self, key: &str) -> Result<Option<usize>, LocalizationError> {
        match self.map.get(key) {
            None => Ok(None),
            Some(v) => match v.as_u64() {
                Some(n) if (1..=10_000_000).contains(&n) => Ok(Some(n as usize)),
                _ => Err(self.bad(key, v, "is not a whole number from 1 to 1e7")),
            },
        }
    }

    /// The parameters this crate does not know, in a warning.
    fn unknown_warning(&self) -> Option<String> {
        let unknown: Vec<&str> = self
            .map
            .keys()
            .map(String::as_str)
            .filter(|k| !KNOWN.contains(k) && !IGNORED.contains(k))
            .collect();
        (!unknown.is_empty()).then(|| {
            format!(
                "{}: unknown amcl parameters ignored: {}",
                self.path.display(),
                unknown.join(", ")
            )
        })
    }

    /// `robot_model_type` and alpha1..5.
    fn motion(&self) -> Result<OdometryMotionModel, LocalizationError> {
        let m = OdometryMotionModel::default();
        let kind = match self.map.get("robot_model_type").map(|v| (v, v.as_str())) {
            None => MotionKind::Differential,
            Some((_, Some(s))) if s.ends_with("DifferentialMotionModel") || s == "differential" => {
                MotionKind::Differential
            }
            Some((_, Some(s))) if s.ends_with("OmniMotionModel") || s == "omnidirectional" => {
                MotionKind::Omni
            }
            Some((v, _)) => {
                return Err(self.bad(
                    "robot_model_type",
                    v,
                    "is not nav2_amcl::DifferentialMotionModel or nav2_amcl::OmniMotionModel",
                ));
            }
        };
        Ok(OdometryMotionModel {
            alpha1: self.number_or("alpha1", m.alpha1)?,
            alpha2: self.number_or("alpha2", m.alpha2)?,
            alpha3: self.number_or("alpha3", m.alpha3)?,
            alpha4: self.number_or("alpha4", m.alpha4)?,
            alpha5: self.number_or("alpha5", m.alpha5)?,
            kind,
        })
    }

    /// The filter's settings: particles, KLD, recovery, resampling, update gates, motion.
    fn filter(&self) -> Result<FilterConfig, LocalizationError> {
        let d = FilterConfig::default();
        let count_or = |key: &str, default: usize| -> Result<usize, LocalizationError> {
            Ok(self.count(key)?.unwrap_or(default))
        };
        let filter = d
            .with_motion(self.motion()?)
            .with_min_particles(count_or("min_particles", d.min_particles)?)
            .with_max_particles(count_or("max_particles", d.max_particles)?)
            .with_kld_err(self.number_or("pf_err", d.kld_err)?)
            .with_kld_z(self.number_or("pf_z", d.kld_z)?)
            .with_recovery_alpha_slow(self.number_or("recovery_alpha_slow", d.recovery_alpha_slow)?)
            .with_recovery_alpha_fast(self.number_or("recovery_alpha_fast", d.recovery_alpha_fast)?)
            .with_resample(ResamplePolicy::Every(count_or("resample_interval", 1)?))
            .with_update_min_d(self.number_or("update_min_d", d.update_min_d)?)
            .with_update_min_a(self.number_or("update_min_a", d.update_min_a)?);
        filter.validate().map_err(|source| {
            LocalizationError::invalid(
                format!("{}: amcl.ros__parameters", self.path.display()),
                source,
            )
        })?;
        Ok(filter)
    }

    /// The laser model's weights and scales (nav2's defaults where not given).
    fn beam(&self) -> Result<BeamParams, LocalizationError> {
        let nav2 = BeamParams::nav2_defaults(1.0);
        Ok(BeamParams {
            z_hit: self.number_or("z_hit", nav2.z_hit)?,
            z_short: self.number_or("z_short", nav2.z_short)?,
            z_max: self.number_or("z_max", nav2.z_max)?,
            z_rand: self.number_or("z_rand", nav2.z_rand)?,
            sigma_hit: self.number_or("sigma_hit", nav2.sigma_hit)?,
            lambda_short: self.number_or("lambda_short", nav2.lambda_short)?,
            ..nav2
        })
    }

    /// `laser_model_type`, when given.
    fn laser_model(&self) -> Result<Option<String>, LocalizationError> {
        match self.map.get("laser_model_type") {
            None => Ok(None),
            Some(Value::String(s)) if ModelKind::from_nav2(s).is_some() => Ok(Some(s.clone())),
            Some(v) => Err(self.bad(
                "laser_model_type",
                v,
                "is not beam, likelihood_field or likelihood_field_prob",
            )),
        }
    }

    /// `initial_pose` when `set_initial_pose` is true.
    fn initial_pose(&self) -> Option<Pose2> {
        if self.map.get("set_initial_pose").and_then(Value::as_bool) != Some(true) {
            return None;
        }
        let p = self.map.get("initial_pose").and_then(Value::as_object);
        let f = |k: &str| {
            p.and_then(|p| p.get(k))
                .and_then(Value::as_f64)
                .unwrap_or(0.0)
        };
        Some(Pose2::new(f("x"), f("y"), f("yaw")))
    }

    /// `do_beamskip` and its three thresholds.
    fn beam_skip(&self) -> Result<Option<BeamSkipSpec>, LocalizationError> {
        match self.map.get("do_beamskip") {
            None | Some(Value::Bool(false)) => Ok(None),
            Some(Value::Bool(true)) => {
                let d = BeamSkipSpec::default();
                let skip = BeamSkipSpec {
                    distance: self.number_or("beam_skip_distance", d.distance)?,
                    threshold: self.number_or("beam_skip_threshold", d.threshold)?,
                    error_threshold: self
                        .number_or("beam_skip_error_threshold", d.error_threshold)?,
                };
                if skip.distance <= 0.0 {
                    let v = Value::from(skip.distance);
                    return Err(self.bad("beam_skip_distance", &v, "must be positive"));
                }
                for (key, v) in [
                    ("beam_skip_threshold", skip.threshold),
                    ("beam_skip_error_threshold", skip.error_threshold),
                ] {
                    if !(0.0..=1.0).contains(&v) {
                        return Err(self.bad(key, &Value::from(v), "must be in [0, 1]"));
                    }
                }
                Ok(Some(skip))
            }
            Some(v) => Err(self.bad("do_beamskip", v, "is not true or false")),
        }
    }
}

/// Reads the `amcl: ros__parameters:` block of a nav2 parameters YAML (the whole
/// nav2_params.yaml, or a file with only that block).
///
/// # Errors
/// The file cannot be read, is not YAML, has no `amcl.ros__parameters` mapping, or a parameter
/// has the wrong type or range (named with its path in the file).
#[cfg(feature = "nav2")]
pub fn read_nav2_params(path: &Path) -> Result<Nav2Amcl, LocalizationError> {
    let text = std::fs::read_to_string(path).map_err(|source| LocalizationError::Io {
        path: path.into(),
        source,
    })?;
    let doc: Value = serde_saphyr::from_str(&text).map_err(|e| LocalizationError::Nav2File {
        path: path.into(),
        message: format!(
            "not YAML: {}",
            e.to_string().lines().next().unwrap_or_default()
        ),
    })?;
    Nav2Amcl::from_value(&doc, path)
}

impl Nav2Amcl {
    /// The parameters from a document already parsed (YAML or JSON) into a tree; `path` names
    /// it in errors and warnings.
    ///
    /// # Errors
    /// No `amcl.ros__parameters` mapping, or a parameter of the wrong type or range.
    pub fn from_value(doc: &Value, path: &Path) -> Result<Self, LocalizationError> {
        parse(doc, path)
    }

    /// The model nav2 would run (`laser_model_type`), when the file says.
    pub fn model_kind(&self) -> Option<ModelKind> {
        self.laser_model.as_deref().and_then(ModelKind::from_nav2)
    }

    /// The spec of `model` with the file's laser parameters at `max_range`: the beam model's
    /// weights as given (renormalised when `renormalize`), the fields' z_hit, z_rand, sigma_hit
    /// and distance cap, and beam skipping for `amcl-prob` when `do_beamskip` is on.
    pub fn model_spec(&self, model: ModelKind, max_range: f64, renormalize: bool) -> ModelSpec {
        ModelSpec {
            beam: Some(BeamParams {
                max_range,
                ..self.beam
            }),
            renormalize,
            field: self.field,
            max_dist: self.max_dist,
            beam_skip: self.beam_skip.filter(|_| model == ModelKind::AmclProb),
            ..ModelSpec::new(model, max_range)
        }
    }

    /// The beams to score of a scan of `beam_count` beams: nav2's rule with the file's
    /// `max_beams` (60 when it does not say).
    pub fn beams(&self, beam_count: usize) -> Vec<usize> {
        nav2_beams(beam_count, self.max_beams.unwrap_or(defaults::MAX_BEAMS))
    }
}

fn parse(doc: &Value, path: &Path) -> Result<Nav2Amcl, LocalizationError> {
    let Some(map) = doc
        .get("amcl")
        .and_then(|a| a.get("ros__parameters"))
        .and_then(Value::as_object)
    else {
        return Err(LocalizationError::Nav2File {
            path: path.into(),
            message: "has no `amcl: ros__parameters:` mapping (nav2_params.yaml's amcl block)"
                .into(),
        });
    };
    let params = Params { path, map };
    // In the order the errors are reported: the filter, the laser model, beam skipping.
    let filter = params.filter()?;
    let beam = params.beam()?;
    let laser_model = params.laser_model()?;
    let beam_skip = params.beam_skip()?;
    Ok(Nav2Amcl {
        filter,
        beam_skip,
        beam,
        field: FieldParams {
            z_hit: beam.z_hit,
            z_rand: beam.z_rand,
            sigma_hit: beam.sigma_hit,
        },
        max_dist: params.number_or("laser_likelihood_max_dist", defaults::MAX_DIST)?,
        laser_model,
        max_beams: params.count("max_beams")?,
        initial_pose: params.initial_pose(),
        warnings: params.unknown_warning().into_iter().collect(),
    })
}
