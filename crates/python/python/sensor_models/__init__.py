"""sensor-models from Python: probabilistic robot measurement models (Probabilistic Robotics,
chapter 6) in Rust, with numpy arrays in and out.

>>> import numpy as np, sensor_models as sm
>>> grid = np.zeros((100, 100), dtype=np.int8); grid[:, 80] = 100   # a wall at x = 4.0 m
>>> m = sm.Map.from_array(grid, 0.05)
>>> caster = sm.Caster(m, "dda", 10.0)
>>> float(caster.cast(np.array([[1.0, 2.5, 0.0]]))[0])  # doctest: +ELLIPSIS
3.0...

`sensor_models.range_libc` is range_libc's Python API over these casters.
"""

from ._native import (
    AmclLikelihoodField,
    BeamModel,
    Caster,
    FeatureModel,
    LandmarkMap,
    LikelihoodField,
    Map,
    OdometryMotionModel,
    FilterModel,
    ParticleFilter,
    __version__,
    associate,
    cloud_converged,
    effective_sample_size,
    likelihood_exponent,
    log_sum_exp,
    low_variance_resample,
    normalize_log_weights,
    office,
    read_bag,
    read_carmen,
    rotation_centre,
)
from . import range_libc

__all__ = [
    "AmclLikelihoodField",
    "BeamModel",
    "Caster",
    "FeatureModel",
    "LandmarkMap",
    "LikelihoodField",
    "Map",
    "OdometryMotionModel",
    "FilterModel",
    "ParticleFilter",
    "associate",
    "cloud_converged",
    "effective_sample_size",
    "likelihood_exponent",
    "log_sum_exp",
    "low_variance_resample",
    "normalize_log_weights",
    "office",
    "range_libc",
    "read_bag",
    "read_carmen",
    "rotation_centre",
    "__version__",
]
