"""range_libc's Python API (PyOMap, PyBresenhamsLine, PyRayMarching, PyCDDTCast,
PyGiantLUTCast) over sensor-models' casters: `import sensor_models.range_libc as range_libc`
in place of `import range_libc`.

An image map works in pixels (x the column, y the row from the top, rays advancing by
(cos theta, sin theta)); a nav_msgs/OccupancyGrid map in its world frame, in metres.
"""

from ._native import range_libc as _r

PyOMap = _r.PyOMap
PyBresenhamsLine = _r.PyBresenhamsLine
PyRayMarching = _r.PyRayMarching
PyCDDTCast = _r.PyCDDTCast
PyGiantLUTCast = _r.PyGiantLUTCast

__all__ = ["PyOMap", "PyBresenhamsLine", "PyRayMarching", "PyCDDTCast", "PyGiantLUTCast"]
