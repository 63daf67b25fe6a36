"""Typed stubs of the extension module (crates/python/src)."""

from os import PathLike
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import range_libc as range_libc

__version__: str

_Path = _Path

class Map:
    @staticmethod
    def load(path: _Path) -> "Map": ...
    @staticmethod
    def from_array(
        data: npt.NDArray[np.int8], resolution: float, origin: Tuple[float, float, float] = ...
    ) -> "Map": ...
    def save(self, path: _Path) -> None: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> Tuple[float, float, float]: ...
    def data(self) -> npt.NDArray[np.int8]: ...
    def distance_field(self) -> npt.NDArray[np.float32]: ...
    def distance_at(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...

def office() -> Map: ...

class Caster:
    def __init__(
        self,
        map: Map,
        method: str,
        max_range: float,
        heading_bins: Optional[int] = ...,
        unknown: str = ...,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def max_range(self) -> float: ...
    @property
    def memory_bytes(self) -> int: ...
    def cast(self, poses: npt.NDArray[np.float64]) -> npt.NDArray[np.float32]: ...
    def expected_scans(
        self,
        poses: npt.NDArray[np.float64],
        angles: npt.NDArray[np.float64],
        out: Optional[npt.NDArray[np.float32]] = ...,
    ) -> npt.NDArray[np.float32]: ...

class BeamModel:
    def __init__(
        self,
        z_hit: float,
        z_short: float,
        z_max: float,
        z_rand: float,
        sigma_hit: float,
        lambda_short: float,
        max_range: float,
    ) -> None: ...
    def density(
        self, z: npt.NDArray[np.float64], z_star: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...
    def components(
        self, z: npt.NDArray[np.float64], z_star: npt.NDArray[np.float64]
    ) -> Dict[str, npt.NDArray[np.float64]]: ...
    def sample(self, z_star: npt.NDArray[np.float64], seed: int = ...) -> npt.NDArray[np.float64]: ...
    @staticmethod
    def learn(
        z: npt.NDArray[np.float64], z_star: npt.NDArray[np.float64], max_range: float
    ) -> Tuple["BeamModel", dict]: ...
    def params(self) -> dict: ...
    def score(
        self,
        caster: Caster,
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        poses: npt.NDArray[np.float64],
        beams: Optional[Sequence[int]] = ...,
    ) -> npt.NDArray[np.float64]: ...

class LikelihoodField:
    def __init__(
        self,
        map: Map,
        z_hit: float,
        z_rand: float,
        sigma_hit: float,
        max_range: float,
        distance_cap: Optional[float] = ...,
        unknown: str = ...,
    ) -> None: ...
    @staticmethod
    def learn(
        distances: npt.NDArray[np.float64], max_range: float, d_max: Optional[float] = ...
    ) -> dict: ...
    def score(
        self,
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        poses: npt.NDArray[np.float64],
        beams: Optional[Sequence[int]] = ...,
    ) -> npt.NDArray[np.float64]: ...

class AmclLikelihoodField:
    def __init__(
        self,
        map: Map,
        max_range: float,
        z_hit: Optional[float] = ...,
        z_rand: Optional[float] = ...,
        sigma_hit: Optional[float] = ...,
        max_dist: Optional[float] = ...,
        aggregation: str = ...,
    ) -> None: ...
    @property
    def aggregation(self) -> str: ...
    def score(
        self,
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        poses: npt.NDArray[np.float64],
        beams: Optional[Sequence[int]] = ...,
    ) -> npt.NDArray[np.float64]: ...
    def score_beam_skip(
        self,
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        poses: npt.NDArray[np.float64],
        converged: bool,
        beams: Optional[Sequence[int]] = ...,
        skip_distance: float = ...,
        skip_threshold: float = ...,
        error_threshold: float = ...,
    ) -> npt.NDArray[np.float64]: ...

def cloud_converged(poses: npt.NDArray[np.float64], distance: float = ...) -> bool: ...

class LandmarkMap:
    def __init__(
        self, landmarks: npt.NDArray[np.float64], ids: Optional[Sequence[int]] = ...
    ) -> None: ...
    @staticmethod
    def load(path: _Path) -> "LandmarkMap": ...
    @staticmethod
    def office() -> "LandmarkMap": ...
    def save(self, path: _Path) -> None: ...
    def array(self) -> npt.NDArray[np.float64]: ...
    def ids(self) -> npt.NDArray[np.uint32]: ...
    def __len__(self) -> int: ...

class FeatureModel:
    def __init__(
        self,
        sigma_range: float,
        sigma_bearing: float,
        sigma_signature: float,
        sensor_pose: Tuple[float, float, float] = ...,
    ) -> None: ...
    def expected(
        self, map: LandmarkMap, pose: Tuple[float, float, float]
    ) -> npt.NDArray[np.float64]: ...
    def log_likelihood(
        self,
        map: LandmarkMap,
        measurements: npt.NDArray[np.float64],
        correspondences: npt.NDArray[np.int64],
        poses: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]: ...
    def sample_measurements(
        self,
        map: LandmarkMap,
        pose: Tuple[float, float, float],
        field_of_view: float,
        max_range: float,
        seed: int = ...,
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32]]: ...
    def sample_pose(
        self,
        map: LandmarkMap,
        measurement: Tuple[float, float, float],
        landmark_id: int,
        count: int = ...,
        seed: int = ...,
    ) -> npt.NDArray[np.float64]: ...

def associate(
    model: FeatureModel,
    map: LandmarkMap,
    pose: Tuple[float, float, float],
    measurements: npt.NDArray[np.float64],
    method: str = ...,
    pose_covariance: Optional[npt.NDArray[np.float64]] = ...,
    gate_probability: float = ...,
    joint_test: str = ...,
    joint_gate_probability: Optional[float] = ...,
) -> npt.NDArray[np.int64]: ...
def log_sum_exp(log_weights: npt.NDArray[np.float64]) -> float: ...
def normalize_log_weights(log_weights: npt.NDArray[np.float64]) -> float: ...
def effective_sample_size(log_weights: npt.NDArray[np.float64]) -> float: ...
def likelihood_exponent(
    model: Union[LikelihoodField, AmclLikelihoodField, BeamModel],
    ranges: npt.NDArray[np.float32],
    angle_min: float,
    angle_increment: float,
    poses: npt.NDArray[np.float64],
    caster: Optional[Caster] = ...,
    beams: Optional[Sequence[int]] = ...,
    steps: Tuple[float, float] = ...,
) -> Dict[str, Union[float, int, list]]: ...
def rotation_centre(poses: npt.NDArray[np.float64]) -> Optional[dict]: ...
def read_carmen(path: _Path) -> Dict[str, object]: ...
def read_bag(
    path: _Path,
    scan_topic: str = ...,
    odom_frame: str = ...,
    base_frame: str = ...,
    odom_topic: Optional[str] = ...,
    truth_topic: Optional[str] = ...,
    truth: Optional[_Path] = ...,
) -> Dict[str, object]: ...
def low_variance_resample(
    log_weights: npt.NDArray[np.float64], count: Optional[int] = ..., seed: int = ...
) -> npt.NDArray[np.uint64]: ...

class OdometryMotionModel:
    def __init__(
        self,
        alpha1: float = ...,
        alpha2: float = ...,
        alpha3: float = ...,
        alpha4: float = ...,
        alpha5: float = ...,
        kind: str = ...,
    ) -> None: ...
    def sample(
        self,
        poses: npt.NDArray[np.float64],
        odometry_from: Tuple[float, float, float],
        odometry_to: Tuple[float, float, float],
        seed: int = ...,
    ) -> npt.NDArray[np.float64]: ...
    def density(
        self,
        poses_to: npt.NDArray[np.float64],
        poses_from: npt.NDArray[np.float64],
        odometry_from: Tuple[float, float, float],
        odometry_to: Tuple[float, float, float],
    ) -> npt.NDArray[np.float64]: ...

class FilterModel:
    def __init__(self, map: Map, spec: Union[dict, str]) -> None: ...
    @property
    def model(self) -> str: ...
    @property
    def spec(self) -> str: ...
    @property
    def beam_skipping(self) -> bool: ...
    def score(
        self,
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        poses: npt.NDArray[np.float64],
        beams: Optional[Sequence[int]] = ...,
    ) -> npt.NDArray[np.float64]: ...

class ParticleFilter:
    @staticmethod
    def gaussian(
        mean: Tuple[float, float, float],
        covariance: npt.NDArray[np.float64],
        seed: int = ...,
        particles: Optional[int] = ...,
        min_particles: Optional[int] = ...,
        max_particles: Optional[int] = ...,
        alphas: Optional[Tuple[float, float, float, float]] = ...,
        update_min_d: Optional[float] = ...,
        update_min_a: Optional[float] = ...,
        recovery_alphas: Optional[Tuple[float, float]] = ...,
        anneal_ess: Optional[float] = ...,
        likelihood_exponent: Optional[float] = ...,
        refine: Optional[Tuple[float, int, float]] = ...,
    ) -> "ParticleFilter": ...
    @staticmethod
    def uniform(
        map: Map,
        seed: int = ...,
        particles: Optional[int] = ...,
        min_particles: Optional[int] = ...,
        max_particles: Optional[int] = ...,
        alphas: Optional[Tuple[float, float, float, float]] = ...,
        update_min_d: Optional[float] = ...,
        update_min_a: Optional[float] = ...,
        recovery_alphas: Optional[Tuple[float, float]] = ...,
        anneal_ess: Optional[float] = ...,
        likelihood_exponent: Optional[float] = ...,
        refine: Optional[Tuple[float, int, float]] = ...,
    ) -> "ParticleFilter": ...
    def update(
        self,
        odometry: Tuple[float, float, float],
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        model: Union[FilterModel, LikelihoodField, AmclLikelihoodField, BeamModel],
        caster: Optional[Caster] = ...,
        beams: Optional[Sequence[int]] = ...,
        beam_skip: bool = ...,
        sensor_pose: Tuple[float, float, float] = ...,
    ) -> dict: ...
    def poses(self) -> npt.NDArray[np.float64]: ...
    def log_weights(self) -> npt.NDArray[np.float64]: ...
    def estimate(
        self,
    ) -> Tuple[Tuple[float, float, float], Sequence[Sequence[float]]]: ...
    def __len__(self) -> int: ...
