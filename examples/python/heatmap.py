"""Score one scan at a grid of poses and plot the likelihood as a heat map.

    pip install matplotlib            # optional: without it the script prints the peak only
    python examples/python/heatmap.py [MAP.yaml] [--out heatmap.png]

MAP defaults to the built-in office; for the Intel lab, build its map first:

    sensor-models map build --carmen ../shared/data/logs/intel-corrected.log.gz --scans even \\
        --resolution 0.05 --out intel.yaml

The scan is simulated at a free pose near the map's centre (ray cast with the exact caster, plus
2 cm noise); the likelihood field (Table 6.3) scores it at every position of a 6 m x 6 m grid
around that pose with the true heading, and the log-likelihood is drawn over the map.
"""

import argparse

import numpy as np

import sensor_models as sm

parser = argparse.ArgumentParser()
parser.add_argument("map", nargs="?")
parser.add_argument("--out", default="heatmap.png")
args = parser.parse_args()

m = sm.Map.load(args.map) if args.map else sm.office()
ox, oy, _ = m.origin
res = m.resolution
data = m.data()

# A free pose near the centre, with room around it.
dist = m.distance_field()
free = np.argwhere((data == 0) & (dist > 0.5))
centre = np.array([m.height / 2, m.width / 2])
row, col = free[np.argmin(((free - centre) ** 2).sum(axis=1))]
truth = np.array([ox + (col + 0.5) * res, oy + (row + 0.5) * res, 0.3])

max_range = 15.0
angles = np.linspace(-np.pi / 2, np.pi / 2, 181)
exact = sm.Caster(m, "dda", max_range)
ranges = exact.expected_scans(truth[None, :], angles)[0]
rng = np.random.default_rng(1)
hit = ranges < max_range
ranges[hit] += rng.normal(0.0, 0.02, hit.sum()).astype(np.float32)

field = sm.LikelihoodField(m, 0.9, 0.1, 0.1, max_range, unknown="free")
xs = truth[0] + np.linspace(-3, 3, 121)
ys = truth[1] + np.linspace(-3, 3, 121)
gx, gy = np.meshgrid(xs, ys)
poses = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, truth[2])])
ll = field.score(ranges, -np.pi / 2, np.pi / 180, poses, beams=list(range(0, 181, 3))).reshape(gx.shape)
best = np.unravel_index(np.argmax(ll), ll.shape)
print(f"true pose ({truth[0]:.2f}, {truth[1]:.2f}); best of the grid ({xs[best[1]]:.2f}, {ys[best[0]]:.2f}), ln p = {ll[best]:.1f}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no picture")
else:
    fig, ax = plt.subplots(figsize=(7, 6))
    extent = (ox, ox + m.width * res, oy, oy + m.height * res)
    ax.imshow(np.where(data >= 65, 0.0, np.where(data < 0, 0.6, 1.0)), origin="lower", cmap="gray", extent=extent)
    mesh = ax.pcolormesh(gx, gy, np.maximum(ll, ll.max() - 60), alpha=0.7, cmap="inferno", shading="auto")
    ax.plot(truth[0], truth[1], "c+", markersize=12)
    ax.set_xlim(xs[0] - 1, xs[-1] + 1)
    ax.set_ylim(ys[0] - 1, ys[-1] + 1)
    fig.colorbar(mesh, label="ln p(z | x, m), 60 beams")
    ax.set_title("likelihood field: one scan scored on a 5 cm grid of positions")
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
