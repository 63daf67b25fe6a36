"""Typed stubs of range_libc's API (crates/python/src/range_libc.rs)."""

from typing import Any, Optional

import numpy as np
import numpy.typing as npt

class PyOMap:
    def __init__(self, arg: Any, threshold: Optional[float] = ...) -> None: ...
    def width(self) -> int: ...
    def height(self) -> int: ...
    def is_occupied(self, x: int, y: int) -> bool: ...

class _Caster:
    def calc_range(self, x: float, y: float, theta: float) -> float: ...
    def calc_range_many(
        self, queries: npt.NDArray[np.float32], out: npt.NDArray[np.float32]
    ) -> None: ...
    def calc_range_repeat_angles(
        self,
        queries: npt.NDArray[np.float32],
        angles: npt.NDArray[np.float32],
        out: npt.NDArray[np.float32],
    ) -> None: ...
    def set_sensor_model(self, table: npt.NDArray[np.float64]) -> None: ...
    def eval_sensor_model(
        self,
        obs: npt.NDArray[np.float32],
        ranges: npt.NDArray[np.float32],
        out: npt.NDArray[np.float64],
        num_rays: int,
        num_particles: int,
    ) -> None: ...
    def calc_range_repeat_angles_eval_sensor_model(
        self,
        particles: npt.NDArray[np.float32],
        angles: npt.NDArray[np.float32],
        obs: npt.NDArray[np.float32],
        weights: npt.NDArray[np.float64],
    ) -> None: ...

class PyBresenhamsLine(_Caster):
    def __init__(self, omap: PyOMap, max_range: float) -> None: ...

class PyRayMarching(_Caster):
    def __init__(self, omap: PyOMap, max_range: float) -> None: ...

class PyCDDTCast(_Caster):
    def __init__(self, omap: PyOMap, max_range: float, theta_disc: int) -> None: ...

class PyGiantLUTCast(_Caster):
    def __init__(self, omap: PyOMap, max_range: float, theta_disc: int) -> None: ...
