"""AMCL's fields, the landmark model and association, and the log-space weights against
independent computations: brute-force distances with numpy, Gaussian formulas, the Rust CLI's
output on the same inputs, counting."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import sensor_models as sm

ROOT = pathlib.Path(__file__).resolve().parents[3]


def walled_boxes(seed=5, size=100, res=0.05):
    rng = np.random.default_rng(seed)
    g = np.zeros((size, size), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    for _ in range(8):
        r, c = rng.integers(5, size - 15, size=2)
        g[r : r + 6, c : c + 4] = 100
    return g, res


@pytest.mark.parametrize("aggregation", ["cube", "product"])
def test_amcl_fields_score_by_nav2s_formula_over_brute_force_distances(aggregation):
    g, res = walled_boxes()
    m = sm.Map.from_array(g, res)
    z_hit, z_rand, sigma, z_max, max_dist = 0.6, 0.4, 0.15, 8.0, 1.0
    field = sm.AmclLikelihoodField(m, z_max, z_hit, z_rand, sigma, max_dist, aggregation)
    assert field.aggregation == aggregation
    occ = np.argwhere(g == 100)
    angles = np.linspace(-1.2, 1.2, 13)
    ranges = np.full(13, 1.3, dtype=np.float32)
    poses = np.array([[2.0123, 2.5071, 0.3], [3.1049, 1.9113, 2.0], [1.4137, 3.2029, -1.0]])
    got = field.score(ranges, -1.2, 0.2, poses)
    for pose, score in zip(poses, got):
        x = pose[0] + 1.3 * np.cos(pose[2] + angles)
        y = pose[1] + 1.3 * np.sin(pose[2] + angles)
        # nav2's cell of an endpoint: floor(x / resolution + 0.5), half a cell off the book's.
        cells = np.column_stack([np.floor(y / res + 0.5), np.floor(x / res + 0.5)]).astype(int)
        d = np.array([np.sqrt(((occ - c) ** 2).sum(axis=1)).min() * res for c in cells])
        pz = z_hit * np.exp(-(np.minimum(d, max_dist) ** 2) / (2 * sigma**2)) + z_rand / z_max
        want = np.log(pz).sum() if aggregation == "product" else np.log1p((pz**3).sum())
        assert score == pytest.approx(want, abs=1e-4 * 13)
    with pytest.raises(ValueError, match="aggregation"):
        sm.AmclLikelihoodField(m, z_max, aggregation="square")


def test_beam_skipping_leaves_out_the_beams_the_cloud_disagrees_on():
    g, res = walled_boxes()
    m = sm.Map.from_array(g, res)
    field = sm.AmclLikelihoodField(m, 8.0, aggregation="product")
    poses = np.array([[2.0 + 0.01 * i, 2.5, 0.3] for i in range(20)])
    assert sm.cloud_converged(poses) and not sm.cloud_converged(poses, 0.05)
    caster = sm.Caster(m, "dda", 8.0)
    angles = np.linspace(-1.2, 1.2, 13)
    ranges = caster.expected_scans(poses[:1], angles)[0].astype(np.float32)
    ranges[4] += 0.9  # a person in front of a wall: no particle agrees with the map there
    step = 2.4 / 12
    plain = field.score(ranges, -1.2, step, poses)
    skipped = field.score_beam_skip(ranges, -1.2, step, poses, converged=True)
    unconverged = field.score_beam_skip(ranges, -1.2, step, poses, converged=False)
    assert np.allclose(unconverged, plain, atol=1e-6)
    # Leaving beam 4 out equals scoring the other beams only.
    others = [k for k in range(13) if k != 4]
    assert np.allclose(skipped, field.score(ranges, -1.2, step, poses, beams=others), atol=1e-6)


def test_the_landmark_model_is_a_product_of_gaussians():
    lm = sm.LandmarkMap(np.array([[2.0, 1.0, 0.3], [-1.0, 4.0, 0.7]]), ids=[7, 9])
    assert len(lm) == 2 and list(lm.ids()) == [7, 9]
    model = sm.FeatureModel(0.1, 0.05, 0.02)
    pose = (0.5, 0.5, 0.2)
    e = model.expected(lm, pose)
    assert e[0, 0] == pytest.approx(np.hypot(1.5, 0.5))
    assert e[0, 1] == pytest.approx(np.arctan2(0.5, 1.5) - 0.2)
    z = e + np.array([[0.05, -0.02, 0.01], [-0.1, 0.04, 0.0]])
    got = model.log_likelihood(lm, z, np.array([7, 9], dtype=np.int64), np.array([pose]))
    sig = np.array([0.1, 0.05, 0.02])
    r = (z - e) / sig
    want = (-0.5 * r**2 - np.log(np.sqrt(2 * np.pi) * sig)).sum()
    assert got[0] == pytest.approx(want, abs=1e-9)
    left_out = model.log_likelihood(lm, z, np.array([7, -1], dtype=np.int64), np.array([pose]))
    assert left_out[0] == pytest.approx((-0.5 * r[0] ** 2 - np.log(np.sqrt(2 * np.pi) * sig)).sum())
    with pytest.raises(ValueError, match="id 8"):
        model.log_likelihood(lm, z, np.array([7, 8], dtype=np.int64), np.array([pose]))


def test_pose_samples_are_consistent_with_their_measurement():
    lm = sm.LandmarkMap.office()
    model = sm.FeatureModel(0.05, 0.02, 0.01)
    landmark = int(lm.ids()[0])
    poses = model.sample_pose(lm, (2.0, 0.3, 0.0), landmark, count=2000, seed=3)
    assert poses.shape == (2000, 3)
    x, y = lm.array()[0, :2]
    d = np.hypot(poses[:, 0] - x, poses[:, 1] - y)
    # Range noise 0.05 m: the sampled distances are 2 m with that spread (Monte Carlo).
    assert d.mean() == pytest.approx(2.0, abs=0.01) and d.std() == pytest.approx(0.05, rel=0.1)
    bearing = np.arctan2(y - poses[:, 1], x - poses[:, 0]) - poses[:, 2]
    err = (bearing - 0.3 + np.pi) % (2 * np.pi) - np.pi
    assert abs(err.mean()) < 0.003 and err.std() == pytest.approx(0.02, rel=0.1)


@pytest.mark.parametrize("method", ["ml", "nn", "gnn", "jcbb"])
def test_every_association_method_recovers_the_true_pairings(method):
    lm = sm.LandmarkMap.office()
    model = sm.FeatureModel(0.05, 0.02, 0.05)
    pose = (6.5, 7.5, 0.3)
    z, truth = model.sample_measurements(lm, pose, 2 * np.pi, 30.0, seed=4)
    assert len(truth) >= 3
    # The noise is the model's own, so a 95% gate would turn away one true pairing in twenty:
    # a wide gate keeps the test about the pairing, not the gate.
    found = sm.associate(model, lm, pose, z, method=method, gate_probability=0.99999)
    assert found.dtype == np.int64 and list(found) == [int(t) for t in truth]
    cov = np.diag([0.01, 0.01, 0.001])
    found = sm.associate(model, lm, pose, z, method=method, pose_covariance=cov, gate_probability=0.99999)
    assert list(found) == [int(t) for t in truth]
    found = sm.associate(model, lm, pose, z, method=method, pose_covariance=cov, gate_probability=0.99999, joint_test="linear")
    assert list(found) == [int(t) for t in truth]
    found = sm.associate(model, lm, pose, z, method=method, pose_covariance=cov, gate_probability=0.99999, joint_gate_probability=0.99999)
    assert list(found) == [int(t) for t in truth]
    with pytest.raises(ValueError, match="joint_gate_probability"):
        sm.associate(model, lm, pose, z, joint_gate_probability=1.0)
    with pytest.raises(ValueError, match="joint_test"):
        sm.associate(model, lm, pose, z, joint_test="psychic")
    with pytest.raises(ValueError, match="method"):
        sm.associate(model, lm, pose, z, method="psychic")
    with pytest.raises(ValueError, match="pose_covariance"):
        sm.associate(model, lm, pose, z, pose_covariance=np.eye(2))


def cli():
    for build in ("release", "debug"):
        exe = ROOT / "target" / build / "sensor-models"
        if exe.exists():
            return exe
    return None


@pytest.mark.skipif(cli() is None, reason="the Rust CLI is not built (cargo build)")
def test_association_equals_the_cli_on_the_same_inputs(tmp_path):
    lm = sm.LandmarkMap.office()
    lm_path = tmp_path / "pillars.json"
    lm.save(str(lm_path))
    model = sm.FeatureModel(0.05, 0.02, 0.05)
    pose = (6.5, 7.5, 0.3)
    z, _ = model.sample_measurements(lm, pose, 2 * np.pi, 30.0, seed=9)
    z = z + np.random.default_rng(2).normal(0, [0.3, 0.1, 0.2], z.shape)
    (tmp_path / "z.json").write_text(
        json.dumps([{"range": r, "bearing": b, "signature": s} for r, b, s in z.tolist()])
    )
    (tmp_path / "p.json").write_text(json.dumps({"sigma_range": 0.05, "sigma_bearing": 0.02, "sigma_signature": 0.05}))
    for method in ["ml", "nn", "gnn", "jcbb"]:
        out = subprocess.run(
            [str(cli()), "features", "associate", "--landmarks", str(lm_path), "--measurements",
             str(tmp_path / "z.json"), "--pose", "6.5,7.5,0.3", "--params", str(tmp_path / "p.json"),
             "--method", method, "--pose-cov", "0.01,0,0,0,0.01,0,0,0,0.001", "--json"],
            capture_output=True, text=True, check=True,
        )
        want = [-1 if c is None else c for c in json.loads(out.stdout)["correspondences"]]
        got = sm.associate(model, lm, pose, z, method=method, pose_covariance=np.diag([0.01, 0.01, 0.001]))
        assert list(got) == want, method


def test_log_space_weights():
    rng = np.random.default_rng(1)
    w = rng.normal(-800, 30, 1000)
    assert sm.log_sum_exp(w) == pytest.approx(np.logaddexp.reduce(w), abs=1e-9)
    before = w.copy()
    total = sm.normalize_log_weights(w)
    assert total == pytest.approx(np.logaddexp.reduce(before), abs=1e-9)
    assert np.allclose(w, before - total) and np.logaddexp.reduce(w) == pytest.approx(0.0, abs=1e-9)
    p = np.exp(w)
    assert sm.effective_sample_size(before) == pytest.approx(1 / (p**2).sum(), rel=1e-9)
    with_nan = np.array([0.0, np.nan, 0.0])
    sm.normalize_log_weights(with_nan)
    assert with_nan[1] == -np.inf and with_nan[0] == pytest.approx(np.log(0.5))
    # Low-variance resampling: each index floor or ceil of count * w times.
    lw = np.log(rng.dirichlet(np.ones(50)))
    picks = sm.low_variance_resample(lw, count=1000, seed=3)
    counts = np.bincount(picks.astype(np.int64), minlength=50)
    expected = 1000 * np.exp(lw)
    assert np.all(counts >= np.floor(expected) - 1e-9) and np.all(counts <= np.ceil(expected) + 1e-9)
    with pytest.raises(ValueError, match="count"):
        sm.low_variance_resample(lw, count=0)
    with pytest.raises(ValueError, match="C-contiguous"):
        sm.normalize_log_weights(np.zeros((4, 2))[:, 0])


def test_beam_components_sum_to_the_density():
    model = sm.BeamModel(0.7, 0.1, 0.05, 0.15, 0.2, 0.5, 10.0)
    z = np.linspace(0, 10, 101)
    zs = np.full(101, 4.0)
    c = model.components(z, zs)
    assert np.allclose(c["hit"] + c["short"] + c["max"] + c["rand"], model.density(z, zs))
    assert c["max"][-1] == pytest.approx(0.05) and c["max"][:-1].max() == 0.0
    assert c["short"][z > 4.0].max() == 0.0


def test_the_filter_tracks_the_office_with_amcls_product_and_beam_skipping():
    m = sm.office()
    caster = sm.Caster(m, "dda", 10.0)
    field = sm.AmclLikelihoodField(m, 10.0, aggregation="product")
    angles = np.linspace(-np.pi / 2, np.pi / 2, 31)
    path = [(3.0 + 0.3 * i, 7.5, 0.0) for i in range(25)]
    pf = sm.ParticleFilter.gaussian(path[0], np.diag([0.04, 0.04, 0.01]), seed=2, particles=400)
    for pose in path:
        ranges = caster.expected_scans(np.array([pose]), angles)[0].astype(np.float32)
        pf.update(pose, ranges, -np.pi / 2, np.pi / 30, field, beam_skip=True)
    (x, y, t), _ = pf.estimate()
    assert np.hypot(x - path[-1][0], y - path[-1][1]) < 0.15
    with pytest.raises(ValueError, match="beam_skip"):
        lf = sm.LikelihoodField(m, 0.9, 0.1, 0.1, 10.0)
        pf.update(path[-1], ranges, -np.pi / 2, np.pi / 30, lf, beam_skip=True)


def test_expected_scans_write_into_out_when_given():
    caster = sm.Caster(sm.office(), "pcddt", 10.0)
    poses = np.array([[6.5, 7.5, 0.0], [10.0, 10.0, 1.57]])
    angles = np.linspace(-np.pi / 2, np.pi / 2, 61)
    out = np.zeros((2, 61), dtype=np.float32)
    got = caster.expected_scans(poses, angles, out=out)
    assert got is out and np.array_equal(out, caster.expected_scans(poses, angles))
    with pytest.raises(ValueError, match="out"):
        caster.expected_scans(poses, angles, out=np.zeros((2, 60), dtype=np.float32))
    with pytest.raises(ValueError, match="out"):
        caster.expected_scans(poses, angles, out=np.zeros((61, 2), dtype=np.float32).T)
    with pytest.raises(TypeError):
        caster.expected_scans(poses, angles, out=np.zeros((2, 61)))


def test_fortran_ordered_arrays_are_refused_not_read_transposed():
    # numpy calls a Fortran-ordered array contiguous too; read as rows it would be transposed.
    caster = sm.Caster(sm.office(), "dda", 10.0)
    poses = np.array([[6.5, 7.5, 0.0], [10.0, 10.0, 1.57], [3.0, 3.0, 0.0]])
    with pytest.raises(ValueError, match="poses must be C-contiguous"):
        caster.cast(np.asfortranarray(poses))
    assert np.array_equal(caster.cast(np.ascontiguousarray(np.asfortranarray(poses))), caster.cast(poses))
    grid = np.zeros((20, 30), dtype=np.int8)
    with pytest.raises(ValueError, match="data must be C-contiguous"):
        sm.Map.from_array(np.asfortranarray(grid), 0.05)
    from sensor_models import range_libc

    rl = range_libc.PyBresenhamsLine(range_libc.PyOMap(np.zeros((10, 10), np.uint8)), 20)
    with pytest.raises(ValueError, match="table must be C-contiguous"):
        rl.set_sensor_model(np.asfortranarray(np.ones((21, 21))))


def test_the_motion_sampler_has_table_5_6s_variances_and_its_density_peaks_at_the_motion():
    # Translation noise small enough that no draw turns round (trans < 0 would flip rot1 by pi).
    a = (0.05, 0.02, 0.05, 0.03)
    model = sm.OdometryMotionModel(*a)
    u_from, u_to = (0.0, 0.0, 0.0), (1.0, 0.5, 0.8)
    rot1 = np.arctan2(0.5, 1.0)
    trans = np.hypot(1.0, 0.5)
    rot2 = 0.8 - rot1
    n = 100_000
    start = np.zeros((n, 3))
    moved = model.sample(start, u_from, u_to, seed=7)
    # Recover (rot1, trans, rot2) of each draw from its pose, independently of the sampler.
    r1 = np.arctan2(moved[:, 1], moved[:, 0])
    t = np.hypot(moved[:, 0], moved[:, 1])
    r2 = (moved[:, 2] - r1 + np.pi) % (2 * np.pi) - np.pi
    var = [a[0] * rot1**2 + a[1] * trans**2, a[2] * trans**2 + a[3] * (rot1**2 + rot2**2), a[0] * rot2**2 + a[1] * trans**2]
    for got, mean, v in [(r1, rot1, var[0]), (t, trans, var[1]), (r2, rot2, var[2])]:
        assert got.mean() == pytest.approx(mean, abs=4 * np.sqrt(v / n))
        assert got.var() == pytest.approx(v, rel=0.02)
    exact = np.array([[1.0, 0.5, 0.8]])
    off = np.array([[1.2, 0.4, 0.9]])
    d = model.density(np.vstack([exact, off]), np.zeros((2, 3)), u_from, u_to)
    assert d[0] > d[1] > 0
    with pytest.raises(ValueError, match="kind"):
        sm.OdometryMotionModel(kind="hovercraft")
    with pytest.raises(ValueError, match="density"):
        sm.OdometryMotionModel(kind="omni").density(exact, np.zeros((1, 3)), u_from, u_to)


def _office_scans(shift, seed):
    """Scans of 120 beams (3 degrees apart) sampled by a sharp beam model at free poses of the
    office, seen from the pose plus a Gaussian error of `shift` (m; a tenth of it in radians)
    shared by every beam of the scan, and the poses they are scored at."""
    m = sm.office()
    caster = sm.Caster(m, "dda", 10.0)
    beam = sm.BeamModel(0.8, 0.1, 0.05, 0.05, 0.05, 0.5, 10.0)
    rng = np.random.default_rng(seed)
    angles = -np.pi + np.arange(120) * (2 * np.pi / 120)
    poses = []
    while len(poses) < 300:
        p = np.array([rng.uniform(1, 19), rng.uniform(1, 14), rng.uniform(-3.1, 3.1)])
        near = caster.cast(np.array([[p[0], p[1], a] for a in np.linspace(-np.pi, np.pi, 16)]))
        if near.min() > 0.3:
            poses.append(p)
    poses = np.array(poses)
    seen = poses + rng.normal(0, shift, poses.shape) * np.array([1, 1, 0.1])
    z_star = caster.expected_scans(seen, angles)
    ranges = np.stack(
        [beam.sample(row.astype(np.float64), seed=int(seed * 1000 + k)) for k, row in enumerate(z_star)]
    ).astype(np.float32)
    return m, caster, beam, ranges, poses


def test_the_likelihood_exponent_is_about_one_for_independent_beams_and_falls_with_a_shared_error():
    _, caster, beam, ranges, poses = _office_scans(0.0, 3)
    steps = (0.01, 0.002)
    own = sm.likelihood_exponent(beam, ranges, -np.pi, 2 * np.pi / 120, poses, caster=caster, steps=steps)
    assert own["scans"] == 300 and own["beams"] <= 300 * 120
    assert 0.8 < own["unclamped"] < 1.25, own
    _, _, _, ranges_shifted, _ = _office_scans(0.04, 3)
    shared = sm.likelihood_exponent(
        beam, ranges_shifted, -np.pi, 2 * np.pi / 120, poses, caster=caster, steps=steps
    )
    assert shared["exponent"] < 0.5 * own["exponent"], (shared, own)
    assert len(shared["inflation"]) == 3 and sorted(shared["inflation"]) == shared["inflation"]
    # The same beams through the fields: an exponent in (0, 1].
    field = sm.LikelihoodField(sm.office(), 0.9, 0.1, 0.1, 10.0)
    e = sm.likelihood_exponent(field, ranges_shifted, -np.pi, 2 * np.pi / 120, poses)
    assert 0 < e["exponent"] <= 1
    with pytest.raises(ValueError, match="one pose per scan"):
        sm.likelihood_exponent(field, ranges[:10], -np.pi, 2 * np.pi / 120, poses)
    with pytest.raises(ValueError, match="C-contiguous"):
        sm.likelihood_exponent(field, np.asfortranarray(ranges), -np.pi, 2 * np.pi / 120, poses)
    with pytest.raises(TypeError, match="caster"):
        sm.likelihood_exponent(beam, ranges, -np.pi, 2 * np.pi / 120, poses)
    with pytest.raises(ValueError, match="steps.xy"):
        sm.likelihood_exponent(field, ranges, -np.pi, 2 * np.pi / 120, poses, steps=(0.0, 0.01))


def test_the_filter_raises_each_scan_likelihood_to_the_exponent_it_is_given():
    m, caster, beam, ranges, poses = _office_scans(0.0, 4)
    angles = (-np.pi, 2 * np.pi / 120)
    cov = np.diag([0.01, 0.01, 0.001])
    start = tuple(poses[0])
    tempered = sm.ParticleFilter.gaussian(start, cov, seed=2, particles=200, likelihood_exponent=0.25)
    plain = sm.ParticleFilter.gaussian(start, cov, seed=2, particles=200)
    moved = (start[0], start[1], start[2] + 0.3)   # a turn past update_min_a
    for f in (tempered, plain):
        f.update(start, ranges[0], *angles, beam, caster=caster)
    rt = tempered.update(moved, ranges[0], *angles, beam, caster=caster)
    rp = plain.update(moved, ranges[0], *angles, beam, caster=caster)
    assert rt["updated"] and rp["updated"]
    assert rt["exponent"] == 0.25 and rp["exponent"] == 1.0
    with pytest.raises(ValueError, match="likelihood_exponent"):
        sm.ParticleFilter.gaussian(start, cov, likelihood_exponent=0.0)
