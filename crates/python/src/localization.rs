//! `sensor_models.ParticleFilter`: the umbrella crate's Monte Carlo localization (Table 5.6
//! odometry, KLD-sampling, augmented MCL, nav2's estimate, adaptive annealing) on arrays, one
//! `update` per odometry reading and scan, scored by a `LikelihoodField` or a `BeamModel` over a
//! `Caster`.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sm::beam::{BeamScanModel, BeamScorer, Evaluation};
use sm::core::{Pose2, RangeScan, ScanModel};
use sm::localization::{
    FilterConfig, FreeSpace, OdometryMotionModel, ParticleFilter as Filter, Refinement,
    estimate_rotation_centre,
};

use sm::likelihood_field::{AmclAggregation, BeamSkip};
use sm::localization::GLOBAL_ANNEAL_ESS;
use sm::localization::spec::score_with_beam_skipping;

use crate::amcl::AmclLikelihoodField;
use crate::arrays::value_error;
use crate::casters::Caster;
use crate::maps::Map;
use crate::models::{BeamModel, LikelihoodField, beams_of, scan_of};
use crate::spec::FilterModel;

/// The filter's settings from keyword arguments: each one not given is the library's default
/// (`FilterConfig::default()`, nav2's values).
#[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
fn config(
    particles: Option<usize>,
    min_particles: Option<usize>,
    max_particles: Option<usize>,
    alphas: Option<(f64, f64, f64, f64)>,
    update_min_d: Option<f64>,
    update_min_a: Option<f64>,
    recovery_alphas: Option<(f64, f64)>,
    anneal_ess: Option<f64>,
    likelihood_exponent: Option<f64>,
    refine: Option<(f64, usize, f64)>,
) -> PyResult<FilterConfig> {
    let d = FilterConfig::default();
    let motion = match alphas {
        Some((alpha1, alpha2, alpha3, alpha4)) => OdometryMotionModel {
            alpha1,
            alpha2,
            alpha3,
            alpha4,
            ..d.motion
        },
        None => d.motion,
    };
    let (slow, fast) = recovery_alphas.unwrap_or((d.recovery_alpha_slow, d.recovery_alpha_fast));
    let mut c = d
        .with_min_particles(min_particles.unwrap_or(d.min_particles))
        .with_max_particles(max_particles.unwrap_or(d.max_particles))
        .with_motion(motion)
        .with_update_min_d(update_min_d.unwrap_or(d.update_min_d))
        .with_update_min_a(update_min_a.unwrap_or(d.update_min_a))
        .with_recovery_alpha_slow(slow)
        .with_recovery_alpha_fast(fast)
        .with_anneal_ess(anneal_ess)
        .with_likelihood_exponent(likelihood_exponent.unwrap_or(d.likelihood_exponent))
        .with_refine(refine.map(|(share, centres, spread)| Refinement {
            share,
            centres,
            spread,
        }));
    if let Some(n) = particles {
        c = c.with_particles(n);
    }
    c.validate().map_err(value_error)?;
    Ok(c)
}

/// `scan` with its sensor mounted at `mount` on the robot.
fn mounted(scan: RangeScan, mount: Pose2) -> PyResult<RangeScan> {
    scan.remounted(mount).map_err(value_error)
}

/// Calls `f` with the Rust measurement model behind a Python `LikelihoodField`,
/// `AmclLikelihoodField`, or `BeamModel` over its `caster`, and the model's max range; `call`
/// names the Python function for the error when a `BeamModel` comes without its caster.
pub(crate) fn with_scan_model<'py, R>(
    model: &Bound<'py, PyAny>,
    caster: Option<PyRef<'py, Caster>>,
    call: &str,
    f: impl FnOnce(&dyn ScanModel, f64) -> PyResult<R>,
) -> PyResult<R> {
    if let Ok(spec_model) = model.extract::<PyRef<'py, FilterModel>>() {
        f(spec_model.inner().scan_model(), spec_model.max_range())
    } else if let Ok(field) = model.extract::<PyRef<'py, LikelihoodField>>() {
        f(field.inner(), field.max_range())
    } else if let Ok(field) = model.extract::<PyRef<'py, AmclLikelihoodField>>() {
        f(field.inner(), field.max_range())
    } else if let Ok(beam) = model.extract::<PyRef<'py, BeamModel>>() {
        let caster = caster.ok_or_else(|| {
            PyTypeError::new_err(format!(
                "a BeamModel needs its caster: {call}(..., model, caster=...)"
            ))
        })?;
        let scorer = BeamScanModel::new(
            BeamScorer::new(*beam.inner(), Evaluation::Direct),
            caster.inner(),
        );
        f(&scorer, beam.inner().params().max_range)
    } else {
        Err(PyTypeError::new_err(
            "model must be a sensor_models.FilterModel, LikelihoodField, AmclLikelihoodField or BeamModel",
        ))
    }
}

/// Monte Carlo localization. Build it with `ParticleFilter.gaussian(mean, covariance, ...)` or
/// `ParticleFilter.uniform(map, ...)` (global localization, annealed by default), then call
/// `update(odometry, ranges, angle_min, angle_increment, model)` for every scan with the
/// odometry pose it was taken at; the filter moves and weighs the particles only after the
/// odometry has moved `update_min_d` or turned `update_min_a` (nav2's rule).
#[pyclass(module = "sensor_models")]
pub struct ParticleFilter {
    filter: Filter,
}

#[pymethods]
impl ParticleFilter {
    /// Particles from a Gaussian around `mean` (x, y, theta) with `covariance` (3, 3).
    /// `refine=(share, centres, spread)` adds the second stage of draws around each update's
    /// best particles (`localize --refine`; `(1.0, 16, 0.1)` is the CLI's default).
    #[staticmethod]
    #[pyo3(signature = (mean, covariance, seed = 0, particles = None, min_particles = None,
        max_particles = None, alphas = None, update_min_d = None, update_min_a = None,
        recovery_alphas = None, anneal_ess = None, likelihood_exponent = None, refine = None))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn gaussian(
        mean: (f64, f64, f64),
        covariance: PyReadonlyArray2<'_, f64>,
        seed: u64,
        particles: Option<usize>,
        min_particles: Option<usize>,
        max_particles: Option<usize>,
        alphas: Option<(f64, f64, f64, f64)>,
        update_min_d: Option<f64>,
        update_min_a: Option<f64>,
        recovery_alphas: Option<(f64, f64)>,
        anneal_ess: Option<f64>,
        likelihood_exponent: Option<f64>,
        refine: Option<(f64, usize, f64)>,
    ) -> PyResult<Self> {
        let cov = covariance.as_array();
        if cov.shape() != [3, 3] {
            return Err(PyValueError::new_err(format!(
                "covariance must have shape (3, 3), got {:?}",
                cov.shape()
            )));
        }
        let c: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| cov[[i, j]]));
        let config = config(
            particles,
            min_particles,
            max_particles,
            alphas,
            update_min_d,
            update_min_a,
            recovery_alphas,
            anneal_ess,
            likelihood_exponent,
            refine,
        )?;
        let filter = Filter::gaussian(config, Pose2::new(mean.0, mean.1, mean.2), c, seed)
            .map_err(value_error)?;
        Ok(Self { filter })
    }

    /// Particles uniform over the map's free cells and all headings (global localization;
    /// `anneal_ess` 0.05 by default, as `sensor-models localize --init global`).
    #[staticmethod]
    #[pyo3(signature = (map, seed = 0, particles = None, min_particles = None,
        max_particles = None, alphas = None, update_min_d = None, update_min_a = None,
        recovery_alphas = None, anneal_ess = Some(GLOBAL_ANNEAL_ESS), likelihood_exponent = None,
        refine = None))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn uniform(
        py: Python<'_>,
        map: &Map,
        seed: u64,
        particles: Option<usize>,
        min_particles: Option<usize>,
        max_particles: Option<usize>,
        alphas: Option<(f64, f64, f64, f64)>,
        update_min_d: Option<f64>,
        update_min_a: Option<f64>,
        recovery_alphas: Option<(f64, f64)>,
        anneal_ess: Option<f64>,
        likelihood_exponent: Option<f64>,
        refine: Option<(f64, usize, f64)>,
    ) -> PyResult<Self> {
        let config = config(
            particles,
            min_particles,
            max_particles,
            alphas,
            update_min_d,
            update_min_a,
            recovery_alphas,
            anneal_ess,
            likelihood_exponent,
            refine,
        )?;
        let filter = py
            .detach(|| Filter::uniform(config, FreeSpace::new(&map.grid), seed))
            .map_err(value_error)?;
        Ok(Self { filter })
    }

    /// One step: the odometry pose (x, y, theta) and the scan taken there (`ranges` (B,)
    /// float32 at `angle_min + k * angle_increment`), scored by `model` (a `FilterModel` built from a spec, a `LikelihoodField`,
    /// an `AmclLikelihoodField`, or a `BeamModel` with its `caster`) on `beams` (default all).
    /// `beam_skip`: nav2's beam skipping, for an `AmclLikelihoodField` with
    /// `aggregation="product"` (nav2's thresholds). `sensor_pose`: where the sensor sits on the
    /// robot (x, y, theta; the particles are the robot's poses). Returns a dict: `updated`,
    /// `resampled`, `particles`, `injected`, `exponent`.
    #[pyo3(signature = (odometry, ranges, angle_min, angle_increment, model, caster = None, beams = None, beam_skip = false, sensor_pose = (0.0, 0.0, 0.0)))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        odometry: (f64, f64, f64),
        ranges: PyReadonlyArray1<'py, f32>,
        angle_min: f64,
        angle_increment: f64,
        model: &Bound<'py, PyAny>,
        caster: Option<PyRef<'py, Caster>>,
        beams: Option<Vec<usize>>,
        beam_skip: bool,
        sensor_pose: (f64, f64, f64),
    ) -> PyResult<Bound<'py, PyDict>> {
        let odom = Pose2::new(odometry.0, odometry.1, odometry.2);
        let mount = Pose2::new(sensor_pose.0, sensor_pose.1, sensor_pose.2);
        if beam_skip && model.extract::<PyRef<'py, AmclLikelihoodField>>().is_err() {
            return Err(PyValueError::new_err(
                "beam_skip is nav2's likelihood_field_prob's: pass an AmclLikelihoodField",
            ));
        }
        let filter = &mut self.filter;
        let report = if let Ok(spec_model) = model.extract::<PyRef<'py, FilterModel>>() {
            if beam_skip {
                return Err(PyValueError::new_err(
                    "a FilterModel's beam skipping is its spec's: {\"model\": \"amcl-prob\", \"beam_skip\": {...}}",
                ));
            }
            let scan = mounted(
                scan_of(
                    &ranges,
                    angle_min,
                    angle_increment,
                    spec_model.max_range(),
                    0.0,
                )?,
                mount,
            )?;
            let beams = beams_of(beams, scan.geometry().beam_count())?;
            let built = spec_model.inner();
            py.detach(|| filter.update_with(&odom, &scan, &beams, built))
        } else if beam_skip {
            let field = model.extract::<PyRef<'py, AmclLikelihoodField>>()?;
            let amcl = field.inner();
            if amcl.aggregation() != AmclAggregation::Product {
                return Err(PyValueError::new_err(
                    "beam_skip is nav2's likelihood_field_prob's: use aggregation=\"product\"",
                ));
            }
            let scan = mounted(
                scan_of(&ranges, angle_min, angle_increment, field.max_range(), 0.0)?,
                mount,
            )?;
            let beams = beams_of(beams, scan.geometry().beam_count())?;
            py.detach(|| {
                filter.update_cloud(&odom, &mut |poses, out| {
                    score_with_beam_skipping(amcl, BeamSkip::default(), &scan, &beams, poses, out);
                })
            })
        } else {
            with_scan_model(model, caster, "update", |scorer, max_range| {
                let scan = mounted(
                    scan_of(&ranges, angle_min, angle_increment, max_range, 0.0)?,
                    mount,
                )?;
                let beams = beams_of(beams, scan.geometry().beam_count())?;
                Ok(py.detach(|| filter.update(&odom, &scan, &beams, scorer)))
            })?
        };
        let d = PyDict::new(py);
        d.set_item("updated", report.updated)?;
        d.set_item("resampled", report.resampled)?;
        d.set_item("particles", report.particles)?;
        d.set_item("injected", report.injected)?;
        d.set_item("exponent", report.exponent)?;
        Ok(d)
    }

    /// The particles, (N, 3) float64 (x, y, theta).
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = self
            .filter
            .poses()
            .iter()
            .flat_map(|p| [p.x, p.y, p.theta])
            .collect();
        let n = self.filter.poses().len();
        PyArray1::from_vec(py, flat).reshape([n, 3])
    }

    /// ln of the normalised weights, (N,) float64.
    fn log_weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.filter.log_weights())
    }

    /// The estimate: ((x, y, theta), covariance (3, 3) as nested lists), the mean of the
    /// heaviest cluster (nav2's).
    fn estimate(&self) -> ((f64, f64, f64), [[f64; 3]; 3]) {
        let e = self.filter.estimate();
        ((e.pose.x, e.pose.y, e.pose.theta), e.covariance)
    }

    fn __len__(&self) -> usize {
        self.filter.poses().len()
    }
}

/// Where a logged path turns: the sensor's offset ahead of the rotation centre, from consecutive
/// `poses` (N, 3) of the sensor (the umbrella crate's `estimate_rotation_centre`). A dict with
/// `offset`, `standard_error`, `steps`, `lateral_rms_before`, `lateral_rms_after`, or None when
/// the path never turns.
#[pyfunction]
pub fn rotation_centre<'py>(
    py: Python<'py>,
    poses: PyReadonlyArray2<'py, f64>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let a = poses.as_array();
    if a.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "poses must have shape (N, 3), got {:?}",
            a.shape()
        )));
    }
    let poses: Vec<Pose2> = a
        .rows()
        .into_iter()
        .map(|r| Pose2::new(r[0], r[1], r[2]))
        .collect();
    let Some(e) = estimate_rotation_centre(&poses) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("offset", e.offset)?;
    d.set_item("standard_error", e.standard_error)?;
    d.set_item("steps", e.steps)?;
    d.set_item("lateral_rms_before", e.lateral_rms_before)?;
    d.set_item("lateral_rms_after", e.lateral_rms_after)?;
    Ok(Some(d))
}
