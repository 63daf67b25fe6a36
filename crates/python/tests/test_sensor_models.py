"""The Python layer against independent checks: brute-force distances, the exact caster, the
Rust CLI's fixtures, range_libc's frames, and errors for bad arrays."""

import json
import math
import os
import pathlib

import numpy as np
import pytest

import sensor_models as sm
from sensor_models import range_libc

ROOT = pathlib.Path(__file__).resolve().parents[3]


def boxes_map(seed=3, size=120, res=0.05):
    """A walled square with random boxes, row 0 at the bottom."""
    rng = np.random.default_rng(seed)
    g = np.zeros((size, size), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    for _ in range(12):
        r, c = rng.integers(5, size - 15, size=2)
        h, w = rng.integers(2, 10, size=2)
        g[r : r + h, c : c + w] = 100
    return g, res


def test_the_map_round_trips_and_its_distances_are_the_brute_force_ones():
    g, res = boxes_map()
    m = sm.Map.from_array(g, res, (1.0, -2.0, 0.0))
    assert (m.width, m.height, m.resolution, m.origin) == (120, 120, res, (1.0, -2.0, 0.0))
    assert np.array_equal(m.data(), g)
    d = m.distance_field()
    assert d.shape == g.shape and d.dtype == np.float32
    occ = np.argwhere(g >= 65)
    rng = np.random.default_rng(1)
    for r, c in rng.integers(0, 120, size=(200, 2)):
        brute = np.sqrt(((occ - [r, c]) ** 2).sum(axis=1)).min() * res
        assert d[r, c] == pytest.approx(brute, abs=1e-5)


def test_distances_equal_the_cli_fixture_on_the_office():
    points = np.array(json.loads((ROOT / "fixtures/office_points.json").read_text()), dtype=np.float64)
    want = json.loads((ROOT / "fixtures/office_distances.json").read_text())["distances"]
    got = sm.office().distance_at(points)
    for g, w in zip(got, want):
        if w is None:
            assert math.isnan(g)
        else:
            assert g == pytest.approx(w, abs=1e-6)


@pytest.mark.parametrize(
    "method,tolerance",
    [("bresenham", 0.08), ("ray-marching", 0.06), ("cddt", 0.08), ("pcddt", 0.08), ("lut", 0.08)],
)
def test_every_method_agrees_with_the_exact_caster(method, tolerance):
    g, res = boxes_map()
    m = sm.Map.from_array(g, res)
    exact = sm.Caster(m, "dda", 5.0)
    other = sm.Caster(m, method, 5.0, heading_bins=720)
    rng = np.random.default_rng(7)
    poses = np.column_stack([rng.uniform(0.2, 5.8, 2000), rng.uniform(0.2, 5.8, 2000), rng.uniform(-np.pi, np.pi, 2000)])
    a, b = exact.cast(poses), other.cast(poses)
    assert a.shape == (2000,) and a.dtype == np.float32
    # Documented errors (docs/models.md): a cell or two, more at grazing angles; the median is
    # well inside a cell.
    assert np.median(np.abs(a - b)) <= tolerance
    scans = other.expected_scans(poses[:50], np.linspace(-np.pi / 2, np.pi / 2, 61))
    assert scans.shape == (50, 61)
    # Uneven angles take the per-ray path and agree with it.
    uneven = np.array([0.0, 0.3, 0.31, 1.0])
    s = exact.expected_scans(poses[:20], uneven)
    rays = np.repeat(poses[:20], 4, axis=0)
    rays[:, 2] += np.tile(uneven, 20)
    assert np.allclose(s.ravel(), exact.cast(rays), atol=1e-5)


def test_range_libc_frames_pixels_from_the_top():
    # An image: a wall in column 80; rows counted from the top.
    img = np.zeros((100, 100), dtype=np.uint8)
    img[:, 80] = 1
    img[10, :] = 1  # a wall along row 10 from the top
    omap = range_libc.PyOMap(img)
    assert omap.is_occupied(80, 3) and omap.is_occupied(40, 10) and not omap.is_occupied(40, 11)
    for cls, args in [
        (range_libc.PyBresenhamsLine, (500,)),
        (range_libc.PyRayMarching, (500,)),
        (range_libc.PyCDDTCast, (500, 720)),
        (range_libc.PyGiantLUTCast, (500, 720)),
    ]:
        caster = cls(omap, *args)
        # East along row 50: the wall at column 80, 60 pixels away.
        assert caster.calc_range(20.0, 50.0, 0.0) == pytest.approx(60.0, abs=1.5)
        # Heading -pi/2 in the image frame moves up the image (y decreasing): row 10 is hit.
        assert caster.calc_range(40.5, 50.0, -np.pi / 2) == pytest.approx(39.0, abs=1.5)
        q = np.array([[20.0, 50.0, 0.0], [40.5, 50.0, -np.pi / 2]], dtype=np.float32)
        out = np.zeros(2, dtype=np.float32)
        caster.calc_range_many(q, out)
        assert out == pytest.approx([60.0, 39.0], abs=1.5)
        angles = np.array([0.0, -np.pi / 2], dtype=np.float32)
        rep = np.zeros(4, dtype=np.float32)
        caster.calc_range_repeat_angles(q[:1], angles, rep[:2])
        assert rep[:2] == pytest.approx([60.0, 39.0], abs=1.5)


def test_range_libc_sensor_model_is_a_product_of_table_entries():
    img = np.zeros((60, 60), dtype=np.uint8)
    img[:, 50] = 1
    caster = range_libc.PyRayMarching(range_libc.PyOMap(img), 100)
    rng = np.random.default_rng(2)
    table = rng.uniform(0.1, 1.0, size=(101, 101))
    with pytest.raises(ValueError, match="set_sensor_model"):
        caster.eval_sensor_model(np.zeros(3, np.float32), np.zeros(6, np.float32), np.zeros(2), 3, 2)
    caster.set_sensor_model(table)
    obs = np.array([10.7, 200.0, -3.0], dtype=np.float32)
    ranges = np.array([1.2, 5.9, 99.99, 0.0, 100.5, 50.0], dtype=np.float32)
    out = np.zeros(2)
    caster.eval_sensor_model(obs, ranges, out, 3, 2)
    clamp = lambda v: int(min(max(v, 0.0), 100.0))  # noqa: E731
    for i in range(2):
        want = np.prod([table[clamp(obs[j]), clamp(ranges[3 * i + j])] for j in range(3)])
        assert out[i] == pytest.approx(want, rel=1e-12)
    # Cast and weigh in one call equals the two steps.
    particles = np.array([[10.0, 30.0, 0.0], [20.0, 30.0, 0.1]], dtype=np.float32)
    angles = np.array([-0.2, 0.0, 0.2], dtype=np.float32)
    w = np.zeros(2)
    caster.calc_range_repeat_angles_eval_sensor_model(particles, angles, obs, w)
    r = np.zeros(6, dtype=np.float32)
    caster.calc_range_repeat_angles(particles, angles, r)
    two = np.zeros(2)
    caster.eval_sensor_model(obs, r, two, 3, 2)
    assert np.array_equal(w, two)


def test_bad_arrays_raise_errors_that_name_the_argument():
    m = sm.office()
    caster = sm.Caster(m, "pcddt", 10.0)
    with pytest.raises(TypeError):
        caster.cast(np.zeros((4, 3), dtype=np.int32))
    with pytest.raises(ValueError, match="poses"):
        caster.cast(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="C-contiguous"):
        caster.cast(np.zeros((3, 4))[:, :3])
    with pytest.raises(ValueError, match="method"):
        sm.Caster(m, "warp-drive", 10.0)
    with pytest.raises(ValueError, match="unknown"):
        sm.Caster(m, "dda", 10.0, unknown="maybe")
    rl = range_libc.PyBresenhamsLine(range_libc.PyOMap(np.zeros((10, 10), np.uint8)), 20)
    with pytest.raises(ValueError, match="out"):
        rl.calc_range_many(np.zeros((3, 3), np.float32), np.zeros(2, np.float32))
    with pytest.raises(TypeError):
        range_libc.PyBresenhamsLine(range_libc.PyOMap(np.zeros((10, 10), np.uint8)), 20, 180)
    with pytest.raises(OSError):
        sm.Map.load("/nonexistent/map.yaml")
    with pytest.raises(ValueError):
        sm.Map.from_array(np.zeros((3, 3), np.int8), -1.0)


def test_a_large_array_is_not_copied_on_the_way_out():
    caster = sm.Caster(sm.office(), "lut", 10.0)
    poses = np.tile([[6.5, 7.5, 0.0]], (200_000, 1))
    out = caster.cast(poses)
    # The array views the buffer Rust filled (handed over, not copied into a new one).
    assert out.shape == (200_000,) and not out.flags["OWNDATA"] and out.base is not None


@pytest.mark.skipif(not os.environ.get("SENSOR_MODELS_DATA_DIR"), reason="needs ../shared/data")
def test_range_libc_on_the_basement_map():
    data = pathlib.Path(os.environ["SENSOR_MODELS_DATA_DIR"])
    pngs = sorted(data.rglob("basement*.png"))
    if not pngs:
        pytest.skip("no basement map")
    omap = range_libc.PyOMap(str(pngs[0]), 250)
    rng = np.random.default_rng(0)
    q = np.column_stack([rng.uniform(0, omap.width(), 4000), rng.uniform(0, omap.height(), 4000), rng.uniform(-np.pi, np.pi, 4000)]).astype(np.float32)
    exact = np.zeros(4000, np.float32)
    range_libc.PyRayMarching(omap, 500).calc_range_many(q, exact)
    for cls, args in [(range_libc.PyCDDTCast, (500, 108)), (range_libc.PyGiantLUTCast, (500, 108)), (range_libc.PyBresenhamsLine, (500,))]:
        out = np.zeros(4000, np.float32)
        cls(omap, *args).calc_range_many(q, out)
        assert np.median(np.abs(out - exact)) < 2.0


def test_the_beam_density_integrates_to_one_and_scores_sum_its_logs():
    model = sm.BeamModel(0.7, 0.1, 0.05, 0.15, 0.2, 0.5, 10.0)
    for z_star in [0.5, 4.0, 9.9]:
        z = np.linspace(0.0, 10.0, 200_001)[:-1]
        p = model.density(z, np.full_like(z, z_star))
        mass = np.trapezoid(p, z) if hasattr(np, "trapezoid") else np.trapz(p, z)
        at_max = model.density(np.array([10.0]), np.array([z_star]))[0]
        assert mass + at_max == pytest.approx(1.0, abs=2e-4)
    # A scan's score is the sum of its beams' log densities against the exact z*.
    g, res = boxes_map()
    m = sm.Map.from_array(g, res)
    exact = sm.Caster(m, "dda", 10.0)
    angles = np.linspace(-np.pi / 2, np.pi / 2, 31)
    pose = np.array([[3.0, 3.0, 0.4]])
    z_star = exact.expected_scans(pose, angles)[0].astype(np.float64)
    ranges = (z_star + np.random.default_rng(4).normal(0, 0.05, 31)).clip(0, 9.99).astype(np.float32)
    want = np.log(model.density(ranges.astype(np.float64), z_star)).sum()
    got = model.score(exact, ranges, -np.pi / 2, np.pi / 30, pose)
    assert got.shape == (1,) and got[0] == pytest.approx(want, abs=31 * 1e-3)


def test_the_likelihood_field_scores_each_endpoint_by_its_distance():
    g, res = boxes_map()
    m = sm.Map.from_array(g, res)
    z_hit, z_rand, sigma, z_max = 0.8, 0.2, 0.1, 8.0
    field = sm.LikelihoodField(m, z_hit, z_rand, sigma, z_max)
    angles = np.linspace(-np.pi / 2, np.pi / 2, 19)
    ranges = np.full(19, 1.5, dtype=np.float32)
    # Off the cell boundaries (an endpoint exactly on one may fall either side in f32).
    poses = np.array([[3.0123, 3.0071, 0.0], [2.0049, 4.0113, 1.0], [4.1137, 2.2029, -2.0]])
    got = field.score(ranges, -np.pi / 2, np.pi / 18, poses)
    for pose, g_ in zip(poses, got):
        ends = np.column_stack([pose[0] + 1.5 * np.cos(pose[2] + angles), pose[1] + 1.5 * np.sin(pose[2] + angles)])
        d = m.distance_at(ends)
        q = z_hit * np.exp(-0.5 * (d / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)) + z_rand / z_max
        assert g_ == pytest.approx(np.log(q).sum(), abs=19 * 1e-4)
    with pytest.raises(ValueError, match="beams"):
        field.score(ranges, -np.pi / 2, np.pi / 18, poses, beams=[0, 19])


def test_the_heat_map_example_finds_the_true_pose(tmp_path):
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, str(ROOT / "examples/python/heatmap.py"), "--out", str(tmp_path / "h.png")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    words = out.split()
    truth = [float(w.strip("(),;")) for w in words[2:4]]
    best = [float(w.strip("(),;")) for w in words[8:10]]
    assert abs(truth[0] - best[0]) <= 0.1 and abs(truth[1] - best[1]) <= 0.1, out


def test_the_beam_density_equals_the_cli_fixture():
    params = json.loads((ROOT / "fixtures/beam_params.json").read_text())
    want = json.loads((ROOT / "fixtures/beam_density.json").read_text())["density"]
    model = sm.BeamModel(**params)
    z = np.linspace(0.0, 10.0, 21)  # `--z 0:10:21`
    got = model.density(z, np.full(21, 6.0))  # `--z-star 6`
    assert np.allclose(got, want, rtol=1e-12, atol=0.0)


def corridor_drive():
    """East along the office corridor at y = 7 (0.15 m steps), then south into the south-east room."""
    path = [(1.5 + 0.15 * i, 7.0, 0.0) for i in range(107)]
    x, y, _ = path[-1]
    path += [(x, y, -(i / 10) * np.pi / 2) for i in range(1, 11)]
    path += [(x, y - 0.15 * i, -np.pi / 2) for i in range(1, 26)]
    return np.array(path)


def simulated_scans(m, path, seed=5):
    exact = sm.Caster(m, "dda", 30.0)
    angles = np.linspace(-np.pi / 2, np.pi / 2, 180, endpoint=False)
    scans = exact.expected_scans(path, angles)
    rng = np.random.default_rng(seed)
    hit = scans < 30.0
    scans[hit] += rng.normal(0, 0.01, hit.sum()).astype(np.float32)
    return scans


def tracking_errors(pf, path, scans, model, caster=None, sensor_pose=(0.0, 0.0, 0.0)):
    """The filter run along `path` (every 3rd beam): the position error at each update."""
    errors = []
    for pose, ranges in zip(path, scans):
        r = pf.update(
            tuple(pose), ranges, -np.pi / 2, np.pi / 180, model,
            caster=caster, beams=list(range(0, 180, 3)), sensor_pose=sensor_pose,
        )
        if r["updated"]:
            (x, y, _), _cov = pf.estimate()
            errors.append(np.hypot(x - pose[0], y - pose[1]))
    return errors


@pytest.mark.parametrize("kind", ["field", "beam", "beam-refined"])
def test_the_particle_filter_tracks_the_office_drive(kind):
    m = sm.office()
    path = corridor_drive()
    scans = simulated_scans(m, path)
    if kind == "field":
        model, caster = sm.LikelihoodField(m, 0.5, 0.5, 0.2, 30.0, unknown="free"), None
    else:
        model, caster = sm.BeamModel(0.8, 0.05, 0.05, 0.1, 0.2, 0.1, 30.0), sm.Caster(m, "pcddt", 30.0)
    refine = (1.0, 16, 0.1) if kind == "beam-refined" else None
    pf = sm.ParticleFilter.gaussian(
        tuple(path[0]), np.diag([0.01, 0.01, 0.003]), seed=2, particles=500, refine=refine
    )
    errors = tracking_errors(pf, path, scans, model, caster=caster)
    assert len(errors) >= 40 and len(pf) == 500
    assert np.sqrt(np.mean(np.square(errors))) < 0.15, errors
    assert pf.poses().shape == (500, 3) and pf.log_weights().shape == (500,)


@pytest.mark.parametrize("spec", [
    {"model": "likelihood-field", "max_range": 30.0},
    {"model": "amcl-prob", "max_range": 30.0, "beam_skip": {"distance": 0.5, "threshold": 0.3, "error_threshold": 0.9}},
    '{"model": "beam", "max_range": 30.0, "caster": "pcddt"}',
])
def test_a_model_from_a_spec_tracks_the_office_drive(spec):
    m = sm.office()
    path = corridor_drive()
    scans = simulated_scans(m, path)
    model = sm.FilterModel(m, spec)
    assert model.model == (json.loads(spec) if isinstance(spec, str) else spec)["model"]
    # Every default is written out: nav2's field parameters, the pruned CDDT, rays stopped at unknown cells.
    full = json.loads(model.spec)
    assert full["field"] == {"z_hit": 0.5, "z_rand": 0.5, "sigma_hit": 0.2}
    assert full["caster"] == "pcddt" and full["ray_unknown"] == "occupied"
    pf = sm.ParticleFilter.gaussian(tuple(path[0]), np.diag([0.01, 0.01, 0.003]), seed=2, particles=500)
    errors = tracking_errors(pf, path, scans, model)
    assert len(errors) >= 40
    assert np.sqrt(np.mean(np.square(errors))) < 0.15, errors
    scores = model.score(scans[0], -np.pi / 2, np.pi / 180, np.array([path[0], path[0] + [1.0, 0.0, 0.0]]))
    assert scores.shape == (2,) and scores[0] > scores[1]


def test_a_bad_spec_is_refused_with_its_field():
    m = sm.office()
    for bad, word in [
        ({"model": "amcl-cube", "max_range": 10.0}, "amcl-cube"),
        ({"model": "beam"}, "max_range"),
        ({"model": "beam", "max_range": 10.0, "colour": 1}, "colour"),
        ({"model": "likelihood-field", "max_range": 10.0, "beam_skip": {"distance": 0.5, "threshold": 0.3, "error_threshold": 0.9}}, "beam_skip"),
    ]:
        with pytest.raises(ValueError, match=word):
            sm.FilterModel(m, bad)


def test_global_localization_from_python_finds_the_robot():
    m = sm.office()
    path = corridor_drive()
    scans = simulated_scans(m, path)
    field = sm.LikelihoodField(m, 0.5, 0.5, 0.2, 30.0, unknown="free")
    pf = sm.ParticleFilter.uniform(m, seed=0, particles=5000)
    annealed = 0
    for pose, ranges in zip(path, scans):
        r = pf.update(tuple(pose), ranges, -np.pi / 2, np.pi / 180, field, beams=list(range(0, 180, 3)))
        annealed += r["updated"] and r["exponent"] < 1.0
    (x, y, _), _ = pf.estimate()
    assert np.hypot(x - path[-1][0], y - path[-1][1]) < 0.3
    assert annealed >= 1
    with pytest.raises(TypeError, match="caster"):
        pf.update(tuple(path[0]), scans[0], -np.pi / 2, np.pi / 180, sm.BeamModel(0.8, 0.05, 0.05, 0.1, 0.2, 0.1, 30.0))
    with pytest.raises(TypeError, match="model"):
        pf.update(tuple(path[0]), scans[0], -np.pi / 2, np.pi / 180, "field")


def test_range_libc_from_a_map_message_works_in_metres():
    from types import SimpleNamespace as NS

    g, res = boxes_map()
    msg = NS(
        info=NS(
            width=120,
            height=120,
            resolution=res,
            origin=NS(position=NS(x=-1.0, y=2.0, z=0.0), orientation=NS(x=0.0, y=0.0, z=0.0, w=1.0)),
        ),
        data=g.ravel().tolist(),
    )
    omap = range_libc.PyOMap(msg)
    # max range in cells (the racecar filter's MAX_RANGE_PX), ranges back in metres.
    rl = range_libc.PyRayMarching(omap, 100)
    exact = sm.Caster(sm.Map.from_array(g, res, (-1.0, 2.0, 0.0)), "dda", 5.0)
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-0.8, 4.8, 500), rng.uniform(2.2, 7.8, 500), rng.uniform(-np.pi, np.pi, 500)])
    out = np.zeros(500, np.float32)
    rl.calc_range_many(q.astype(np.float32), out)
    assert np.median(np.abs(out - exact.cast(q))) < 0.05


def test_beam_em_recovers_the_parameters_that_generated_the_readings():
    truth = dict(z_hit=0.7, z_short=0.1, z_max=0.05, z_rand=0.15, sigma_hit=0.15, lambda_short=0.8)
    model = sm.BeamModel(**truth, max_range=10.0)
    rng = np.random.default_rng(9)
    z_star = rng.uniform(1.0, 9.0, 40_000)
    z = model.sample(z_star, seed=3)
    assert z.shape == z_star.shape and (z >= 0).all() and (z <= 10.0).all()
    learned, report = sm.BeamModel.learn(z, z_star, 10.0)
    got = learned.params()
    for k, v in truth.items():
        assert got[k] == pytest.approx(v, rel=0.08, abs=0.01), (k, got, report)
    assert report["count"] == 40_000 and report["iterations"] >= 1


def test_likelihood_field_em_recovers_sigma_and_the_mixture():
    rng = np.random.default_rng(4)
    hits = np.abs(rng.normal(0, 0.05, 18_000))
    rand = rng.uniform(0, 2.0, 2_000)
    report = sm.LikelihoodField.learn(np.concatenate([hits, rand]), 10.0, d_max=2.0)
    assert report["sigma_hit"] == pytest.approx(0.05, rel=0.03)
    assert report["z_hit"] == pytest.approx(0.9, abs=0.02)
    with pytest.raises(ValueError):
        sm.LikelihoodField.learn(np.array([0.1, 0.2]), 10.0)


def test_rotation_centre_finds_a_laser_ahead_of_the_axle():
    # Turning on the spot at (2, 3) with the laser 0.12 m ahead, then driving straight.
    turns = [(2 + 0.12 * np.cos(t), 3 + 0.12 * np.sin(t), t) for t in np.linspace(0, 3, 10)]
    e = sm.rotation_centre(np.array(turns))
    assert abs(e["offset"] - 0.12) < 1e-9 and e["steps"] == 9
    assert sm.rotation_centre(np.array([(0.5 * i, 0.0, 0.0) for i in range(5)])) is None
    with pytest.raises(ValueError, match="shape"):
        sm.rotation_centre(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="refine"):
        sm.ParticleFilter.gaussian((0, 0, 0), np.eye(3), refine=(0.0, 16, 0.1))


def test_the_filter_scores_scans_from_the_sensor_mounted_on_the_robot():
    m = sm.office()
    robot = corridor_drive()
    laser = robot.copy()
    laser[:, 0] += 0.2 * np.cos(robot[:, 2])
    laser[:, 1] += 0.2 * np.sin(robot[:, 2])
    scans = simulated_scans(m, laser)
    field = sm.LikelihoodField(m, 0.5, 0.5, 0.2, 30.0, unknown="free")
    rmse = {}
    for mount in [(0.2, 0.0, 0.0), (0.0, 0.0, 0.0)]:
        pf = sm.ParticleFilter.gaussian(tuple(robot[0]), np.diag([0.01, 0.01, 0.003]), seed=2, particles=500)
        errors = tracking_errors(pf, robot, scans, field, sensor_pose=mount)
        rmse[mount[0]] = np.sqrt(np.mean(np.square(errors)))
    # Mounted right, the particles are the robot's poses; mounted wrong, they sit 0.2 m off.
    assert rmse[0.2] < 0.1 and rmse[0.0] > 0.12, rmse


def test_a_bag_reads_into_the_arrays_of_its_carmen_log(tmp_path):
    """A bag rosbags writes (scans, /tf odometry) and the CARMEN log of the same numbers read
    into the same arrays: scans, poses, stamps, geometry; the bag without truth says so."""
    rosbags = pytest.importorskip("rosbags")
    del rosbags
    from rosbags.rosbag2 import Writer, StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    n, beams = 30, 90
    rng = np.random.default_rng(5)
    ranges = rng.uniform(0.5, 8.0, size=(n, beams)).astype(np.float32)
    poses = np.column_stack([0.1 * np.arange(n), 0.02 * np.arange(n), 0.01 * np.arange(n)])
    amin, inc = np.float32(-1.5), np.float32(3.0 / (beams - 1))
    log = tmp_path / "drive.log"
    lines = []
    for i in range(n):
        x, y, t = (float(v) for v in poses[i])
        r = " ".join(repr(float(v)) for v in ranges[i])
        # ROBOTLASER1: the laser at the robot's pose, its geometry the bag's float32 numbers.
        lines.append(
            f"ROBOTLASER1 0 {float(amin)!r} 3.0 {float(inc)!r} 20.0 0.01 0 {beams} {r} 0 "
            f"{x!r} {y!r} {t!r} {x!r} {y!r} {t!r} 0 0 0 0 0 {i + 1.5} host {i + 1.5}"
        )
    log.write_text("\n".join(lines) + "\n")

    def header(i, frame):
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=i + 1, nanosec=500_000_000), frame_id=frame
        )

    def tf(i, parent, child, x, y, yaw):
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        v = T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0)
        return T["geometry_msgs/msg/TransformStamped"](
            header=header(i, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](translation=v, rotation=q),
        )

    bag = tmp_path / "drive_bag"
    tf_type, scan_type = "tf2_msgs/msg/TFMessage", "sensor_msgs/msg/LaserScan"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_tf = w.add_connection("/tf", tf_type, typestore=ts)
        c_scan = w.add_connection("/scan", scan_type, typestore=ts)
        for i in range(n):
            t = (i + 1) * 1_000_000_000 + 500_000_000
            msg = T[tf_type](transforms=[tf(i, "odom", "base_footprint", *(float(v) for v in poses[i]))])
            w.write(c_tf, t, ts.serialize_cdr(msg, tf_type))
            scan = T[scan_type](
                header=header(i, "base_footprint"), angle_min=amin, angle_max=amin + (beams - 1) * inc,
                angle_increment=inc, time_increment=0.0, scan_time=0.0, range_min=0.0,
                range_max=20.0, ranges=ranges[i], intensities=np.array([], dtype=np.float32),
            )
            w.write(c_scan, t, ts.serialize_cdr(scan, scan_type))
    got = sm.read_bag(bag)
    want = sm.read_carmen(log)
    assert not got["has_truth"] and want["has_truth"]
    np.testing.assert_array_equal(got["ranges"], want["ranges"])
    np.testing.assert_allclose(got["poses"], want["poses"], atol=1e-12)
    np.testing.assert_allclose(got["odometry"], poses, atol=1e-12)
    np.testing.assert_allclose(got["timestamps"], want["timestamps"], atol=1e-9)
    assert got["angle_min"] == want["angle_min"] == float(amin)
    assert got["angle_increment"] == want["angle_increment"]
    assert got["sensor_pose"] == (0.0, 0.0, 0.0)
    # A bad bag is a ValueError naming it; a missing one an OSError.
    with pytest.raises(ValueError, match="no topic /base_scan"):
        sm.read_bag(bag, scan_topic="/base_scan")
    with pytest.raises(OSError, match="nowhere"):
        sm.read_bag(tmp_path / "nowhere")
