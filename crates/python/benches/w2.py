"""W2 (shared/bench/README.md) from Python through sensor_models.range_libc: 4000 particles
uniform over the basement map's white pixels, 61 beams over 270 degrees, max range 200 px,
112 heading bins; one update = calc_range_repeat_angles + eval_sensor_model, as the MIT
racecar filter calls them. Prints the minimum over repeats, in ms.

    python crates/python/benches/w2.py ../shared/data/maps/range_libc/basement_hallways_5cm.png
"""

import sys
import time

import numpy as np

from sensor_models import range_libc

path = sys.argv[1]
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 30
omap = range_libc.PyOMap(path, 128)

# White pixels (>= 250), read the way the W1/W2 workloads define them.
try:
    from PIL import Image  # optional

    grey = np.asarray(Image.open(path).convert("L"))
except ImportError:  # pragma: no cover
    grey = None
rng = np.random.default_rng(0)
if grey is not None:
    rows, cols = np.nonzero(grey >= 250)
else:
    rows, cols = np.mgrid[0 : omap.height(), 0 : omap.width()].reshape(2, -1)
pick = rng.integers(0, len(rows), 4000)
particles = np.column_stack(
    [cols[pick] + rng.random(4000), rows[pick] + rng.random(4000), rng.uniform(0, 2 * np.pi, 4000)]
).astype(np.float32)
angles = np.deg2rad(np.linspace(-135, 135, 1081))[::18].astype(np.float32)
assert len(angles) == 61
obs = rng.uniform(0, 200, 61).astype(np.float32)
table = rng.uniform(0.01, 1.0, (201, 201))

for name, cls, args in [
    ("pruned CDDT", range_libc.PyCDDTCast, (200, 112)),
    ("giant LUT", range_libc.PyGiantLUTCast, (200, 112)),
    ("ray marching", range_libc.PyRayMarching, (200,)),
]:
    caster = cls(omap, *args)
    caster.set_sensor_model(table)
    ranges = np.zeros(4000 * 61, dtype=np.float32)
    weights = np.zeros(4000)
    best_cast, best_update = float("inf"), float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        caster.calc_range_repeat_angles(particles, angles, ranges)
        t1 = time.perf_counter()
        caster.eval_sensor_model(obs, ranges, weights, 61, 4000)
        t2 = time.perf_counter()
        best_cast = min(best_cast, t1 - t0)
        best_update = min(best_update, t2 - t0)
    print(f"{name}: casts {best_cast * 1e3:.2f} ms, update (casts + sensor model) {best_update * 1e3:.2f} ms")
