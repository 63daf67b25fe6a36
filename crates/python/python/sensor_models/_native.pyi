"""Typed stubs of the extension module (crates/python/src)."""

from os import PathLike
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import range_libc as range_libc

__version__: str

_Path = Union[str, PathLike]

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
        self, poses: npt.NDArray[np.float64], angles: npt.NDArray[np.float64]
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

class ParticleFilter:
    @staticmethod
    def gaussian(
        mean: Tuple[float, float, float],
        covariance: npt.NDArray[np.float64],
        seed: int = ...,
        particles: Optional[int] = ...,
        min_particles: int = ...,
        max_particles: int = ...,
        alphas: Tuple[float, float, float, float] = ...,
        update_min_d: float = ...,
        update_min_a: float = ...,
        recovery_alphas: Tuple[float, float] = ...,
        anneal_ess: Optional[float] = ...,
    ) -> "ParticleFilter": ...
    @staticmethod
    def uniform(
        map: Map,
        seed: int = ...,
        particles: Optional[int] = ...,
        min_particles: int = ...,
        max_particles: int = ...,
        alphas: Tuple[float, float, float, float] = ...,
        update_min_d: float = ...,
        update_min_a: float = ...,
        recovery_alphas: Tuple[float, float] = ...,
        anneal_ess: Optional[float] = ...,
    ) -> "ParticleFilter": ...
    def update(
        self,
        odometry: Tuple[float, float, float],
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        model: Union[LikelihoodField, BeamModel],
        caster: Optional[Caster] = ...,
        beams: Optional[Sequence[int]] = ...,
    ) -> dict: ...
    def poses(self) -> npt.NDArray[np.float64]: ...
    def log_weights(self) -> npt.NDArray[np.float64]: ...
    def estimate(
        self,
    ) -> Tuple[Tuple[float, float, float], Sequence[Sequence[float]]]: ...
    def __len__(self) -> int: ...
