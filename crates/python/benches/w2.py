"""W2 (shared/bench/README.md) from Python: 4000 particles over the basement map's white
pixels, 61 beams over 270 degrees, max range 10 m (200 px), 112 heading bins.

    python crates/python/benches/w2.py ../shared/data/maps/range_libc/basement_hallways_5cm.png \
        [PARTICLES.f64] [REPEATS]

Without PARTICLES: numpy's own particles (seed 0), through range_libc's calls as the MIT
racecar filter makes them (calc_range_repeat_angles + eval_sensor_model). With PARTICLES (the
file `cargo run --release -p sensor-models-benches --bin w2_same_particles -- PARTICLES.f64`
writes, and whose Rust times it prints): the Rust bench's own particles, timed through both
sensor_models.Caster.expected_scans (metres) and range_libc's calls (pixels), so that the
Python layer's overhead is measured on identical work. Prints minima over REPEATS, in ms.
"""

import sys
import time

import numpy as np

import sensor_models as sm
from sensor_models import range_libc

path = sys.argv[1]
particles_file = sys.argv[2] if len(sys.argv) > 2 else None
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 30

from PIL import Image  # the bench reads the grey levels the W1/W2 workloads define

grey = np.asarray(Image.open(path).convert("L"))
height, width = grey.shape
RES = 0.05
omap = range_libc.PyOMap(path, 128)
fov = np.deg2rad(270.0)
angles_world = (-fov / 2 + np.arange(61) * 18 * fov / 1080).astype(np.float64)


def best(f):
    t_best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        t_best = min(t_best, time.perf_counter() - t0)
    return t_best * 1e3


if particles_file:
    metres = np.fromfile(particles_file, dtype="<f8").reshape(-1, 3)
    # The Rust bench's frame: rows flipped, metres. range_libc's: pixels, y down, headings negated.
    grid = np.where(np.flipud(grey) < 128, 100, 0).astype(np.int8)
    world = sm.Map.from_array(grid, RES)
    pixels = np.column_stack(
        [metres[:, 0] / RES, height - metres[:, 1] / RES, -metres[:, 2]]
    ).astype(np.float32)
    angles_px = (-angles_world).astype(np.float32)
else:
    rows, cols = np.nonzero(grey >= 250)
    rng = np.random.default_rng(0)
    pick = rng.integers(0, len(rows), 4000)
    pixels = np.column_stack(
        [cols[pick] + rng.random(4000), rows[pick] + rng.random(4000), rng.uniform(0, 2 * np.pi, 4000)]
    ).astype(np.float32)
    angles_px = np.deg2rad(np.linspace(-135, 135, 1081))[::18].astype(np.float32)
    metres = None
n = len(pixels)
obs = np.random.default_rng(1).uniform(0, 200, 61).astype(np.float32)
table = np.random.default_rng(2).uniform(0.01, 1.0, (201, 201))

for name, method, cls, args in [
    ("pruned CDDT", "pcddt", range_libc.PyCDDTCast, (200, 112)),
    ("giant LUT", "lut", range_libc.PyGiantLUTCast, (200, 112)),
    ("ray marching", "ray-marching", range_libc.PyRayMarching, (200,)),
]:
    line = f"{name}:"
    if metres is not None:
        caster = sm.Caster(world, method, 10.0, heading_bins=112 if method != "ray-marching" else None)
        scans = np.zeros((len(metres), 61), dtype=np.float32)
        line += f" Caster.expected_scans {best(lambda: caster.expected_scans(metres, angles_world, out=scans)):.3f} ms,"
        del caster
    rl = cls(omap, *args)
    rl.set_sensor_model(table)
    ranges = np.zeros(n * 61, dtype=np.float32)
    weights = np.zeros(n)
    cast = best(lambda: rl.calc_range_repeat_angles(pixels, angles_px, ranges))
    update = best(
        lambda: (
            rl.calc_range_repeat_angles(pixels, angles_px, ranges),
            rl.eval_sensor_model(obs, ranges, weights, 61, n),
        )
    )
    fused = best(lambda: rl.calc_range_repeat_angles_eval_sensor_model(pixels, angles_px, obs, weights))
    line += f" range_libc casts {cast:.3f} ms, update {update:.3f} ms, fused update {fused:.3f} ms"
    print(line)
