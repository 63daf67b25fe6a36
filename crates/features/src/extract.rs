//! Landmarks from raw range scans: segmentation at range jumps, circle fits (poles, pillars,
//! tree trunks) and line segments by split-and-merge: [`extract`].
//!
//! The scan is given as plain arrays (the raycast crate owns scan types; this crate depends on
//! maps only): readings in metres, beam k at `angle_min + k angle_increment` in the sensor frame.

use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector2};
use serde::Serialize;

mod narrow;

use narrow::{continues_beyond, narrow_arc_of};

/// A planar scan as arrays, for extraction.
#[derive(Clone, Copy, Debug)]
pub struct ScanPoints<'a> {
    /// Readings in metres; NaN, below `range_min` or at/above `range_max` are not points.
    pub ranges: &'a [f32],
    /// Angle of beam 0 in the sensor frame.
    pub angle_min: f64,
    /// Angle between beams.
    pub angle_increment: f64,
    /// Shortest valid reading.
    pub range_min: f64,
    /// No-return threshold.
    pub range_max: f64,
}

/// Settings of the extractor.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ExtractOptions {
    /// Range noise of the sensor (metres): the breakpoint margin and the fits' covariances.
    pub sigma_range: f64,
    /// Borges & Aldon's breakpoint angle lambda (radians): larger tolerates more oblique surfaces.
    pub breakpoint_lambda: f64,
    /// Circles with radius in this range (metres) are landmarks.
    pub radius_range: (f64, f64),
    /// A circle's RMS residual must stay below this or 1.5 `sigma_range`, whichever is larger
    /// (metres): the floor covers shapes that are not exactly round (a pillar drawn in 5 cm
    /// cells).
    pub circle_rms: f64,
    /// Circles need at least this many points (fewer cannot tell an arc from a corner).
    pub circle_min_points: usize,
    /// Split-and-merge: a segment splits where a point lies farther than this from its line.
    pub line_tolerance: f64,
    /// Lines need at least this many points and this length (metres).
    pub line_min_points: usize,
    /// Minimum line length, metres.
    pub line_min_length: f64,
}

impl Default for ExtractOptions {
    fn default() -> Self {
        Self {
            sigma_range: 0.01,
            breakpoint_lambda: 10f64.to_radians(),
            radius_range: (0.03, 0.6),
            circle_rms: 0.02,
            circle_min_points: 8,
            line_tolerance: 0.05,
            line_min_points: 5,
            line_min_length: 0.3,
        }
    }
}

/// A round landmark found in a scan: its centre as a measurement, diameter as the signature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CircleLandmark {
    /// Range from the sensor to the centre, metres.
    pub range: f64,
    /// Bearing of the centre in the sensor frame, radians.
    pub bearing: f64,
    /// The diameter, metres (the signature).
    pub signature: f64,
    /// Covariance of (range, bearing, signature).
    pub covariance: [[f64; 3]; 3],
    /// Points fitted.
    pub points: usize,
    /// RMS distance of the points from the circle, metres.
    pub rms: f64,
}

/// A line segment found in a scan, in the sensor frame: the line `x cos alpha + y sin alpha =
/// rho` (rho >= 0) and its end points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LineSegment {
    /// Distance of the line from the sensor, metres.
    pub rho: f64,
    /// Direction of the line's normal, radians.
    pub alpha: f64,
    /// Covariance of (rho, alpha).
    pub covariance: [[f64; 2]; 2],
    /// First end point (x, y).
    pub start: [f64; 2],
    /// Last end point (x, y).
    pub end: [f64; 2],
    /// Points fitted.
    pub points: usize,
}

/// What [`extract`] found.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Extracted {
    /// Round landmarks.
    pub landmarks: Vec<CircleLandmark>,
    /// Line segments (walls).
    pub lines: Vec<LineSegment>,
}

/// Splits a scan into segments at range jumps (Borges & Aldon's adaptive breakpoint: consecutive
/// points farther apart than `r sin(dphi) / sin(lambda - dphi) + 3 sigma_r`) and at two or more
/// readings in a row that are not points. A single stray reading (a short or random one, as the
/// beam model's failure modes give) between two points that join across it is dropped rather
/// than cutting the run, and so is a single missing reading. A full-circle scan's last and first
/// runs join when they meet.
pub fn segments(scan: &ScanPoints<'_>, options: &ExtractOptions) -> Vec<Vec<[f64; 2]>> {
    runs(scan, options).into_iter().map(|r| r.points).collect()
}

/// A segment's points and the beams of its first and last point.
struct Run {
    points: Vec<[f64; 2]>,
    first: usize,
    last: usize,
}

/// [`segments`], with each segment's first and last beam.
fn runs(scan: &ScanPoints<'_>, options: &ExtractOptions) -> Vec<Run> {
    let dphi = scan.angle_increment.abs();
    let valid =
        |r: f32| r.is_finite() && f64::from(r) >= scan.range_min && f64::from(r) < scan.range_max;
    let point = |k: usize| {
        let r = f64::from(scan.ranges[k]);
        let a = scan.angle_min + k as f64 * scan.angle_increment;
        [r * a.cos(), r * a.sin()]
    };
    // Borges & Aldon's limit for two points `steps` beams apart, the nearer at range r.
    let limit = |r: f64, steps: f64| {
        let d = steps * dphi;
        r * d.sin() / (options.breakpoint_lambda - d).sin().max(1e-6) + 3.0 * options.sigma_range
    };
    let joins = |a: [f64; 2], b: [f64; 2], r: f64, steps: f64| {
        (a[0] - b[0]).hypot(a[1] - b[1]) <= limit(r, steps)
    };
    let n = scan.ranges.len();
    let mut out: Vec<Run> = Vec::new();
    let mut current = Run {
        points: Vec::new(),
        first: 0,
        last: 0,
    };
    let mut last_r = 0.0f64;
    // Beams since the last point of `current` (1 for the next beam).
    let mut since = 1usize;
    let mut k = 0;
    let close = |current: &mut Run, out: &mut Vec<Run>| {
        if current.points.len() >= 3 {
            out.push(Run {
                points: std::mem::take(&mut current.points),
                ..*current
            });
        }
        current.points.clear();
    };
    while k < n {
        let r = scan.ranges[k];
        if !valid(r) {
            // One missing reading inside a run (a dropout) does not end it; two do.
            since += 1;
            if since > 2 && !current.points.is_empty() {
                close(&mut current, &mut out);
            }
            k += 1;
            continue;
        }
        let p = point(k);
        if let Some(&prev) = current.points.last()
            && !joins(prev, p, last_r, since as f64)
        {
            // A single stray reading (a short or random one) between two points that join
            // across it: skip it rather than cut the run in two.
            let next = k + 1;
            if since == 1
                && next < n
                && valid(scan.ranges[next])
                && joins(prev, point(next), last_r, 2.0)
                && current.points.len() >= 2
            {
                since += 1;
                k += 1;
                continue;
            }
            close(&mut current, &mut out);
        }
        if current.points.is_empty() {
            current.first = k;
        }
        current.points.push(p);
        current.last = k;
        last_r = f64::from(r);
        since = 1;
        k += 1;
    }
    // A full-circle scan wraps: its last run continues into its first.
    let full_circle = is_full_circle(scan);
    let first_open = scan.ranges.first().is_some_and(|&r| valid(r));
    if full_circle
        && first_open
        && !current.points.is_empty()
        && !out.is_empty()
        && out[0].first == 0
    {
        let (a, b) = (current.points[current.points.len() - 1], out[0].points[0]);
        if joins(a, b, last_r, 1.0) {
            let head = out.remove(0);
            current.points.extend(head.points);
            current.last = head.last;
        }
    }
    close(&mut current, &mut out);
    out
}

/// Whether the beams cover the whole turn (to half a beam), so that the last beam neighbours
/// the first.
fn is_full_circle(scan: &ScanPoints<'_>) -> bool {
    let dphi = scan.angle_increment.abs();
    scan.ranges.len() as f64 * dphi >= std::f64::consts::TAU - 0.5 * dphi
}

/// Whether the readings just outside a run lie behind its ends (or return nothing): what a
/// free-standing object shows at both silhouettes, and a wall's end or a recess does not. At
/// each end, of the first `looked_at` valid readings outside (within `looked_at + 2` beams;
/// beyond that nothing was seen), at least `needed` must lie behind.
fn stands_free(
    scan: &ScanPoints<'_>,
    run: &Run,
    margin: f64,
    needed: usize,
    looked_at: usize,
) -> bool {
    let n = scan.ranges.len() as i64;
    let full_circle = is_full_circle(scan);
    let behind = |end: usize, step: i64| {
        let end_range = f64::from(scan.ranges[end]);
        let mut k = end as i64 + step;
        let (mut seen, mut behind) = (0, 0);
        for _ in 0..looked_at + 2 {
            if !full_circle && !(0..n).contains(&k) {
                break;
            }
            let r = scan.ranges[k.rem_euclid(n) as usize];
            if r.is_finite() && f64::from(r) >= scan.range_min {
                seen += 1;
                if f64::from(r) >= scan.range_max || f64::from(r) > end_range + margin {
                    behind += 1;
                }
                if seen == looked_at {
                    break;
                }
            }
            k += step;
        }
        // Readings never seen (the scan's edge, dropouts) count as behind.
        behind + (looked_at - seen) >= needed
    };
    behind(run.first, -1) && behind(run.last, 1)
}

/// A circle fit: centre, radius, RMS residual and the covariance of (cx, cy, R).
struct CircleFit {
    centre: Vector2<f64>,
    radius: f64,
    rms: f64,
    covariance: Matrix3<f64>,
}

/// Kasa's algebraic fit (least squares on `x^2 + y^2 + D x + E y + F = 0`), then Gauss-Newton on
/// the geometric distances `|p - c| - R`.
fn fit_circle(points: &[[f64; 2]], sigma: f64) -> Option<CircleFit> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    // Algebraic: solve [x y 1] [D E F]^T = -(x^2 + y^2) in least squares.
    let mut ata = Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for &[x, y] in points {
        let row = nalgebra::Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atb += row * (-(x * x + y * y));
    }
    let sol = ata.cholesky()?.solve(&atb);
    let mut c = Vector2::new(-sol[0] / 2.0, -sol[1] / 2.0);
    let mut r = (c.norm_squared() - sol[2]).max(0.0).sqrt();
    if !(r.is_finite() && r > 0.0) {
        return None;
    }
    // Geometric refinement.
    let mut jtj = Matrix3::<f64>::zeros();
    for _ in 0..20 {
        jtj = Matrix3::zeros();
        let mut jtr = nalgebra::Vector3::<f64>::zeros();
        for &[x, y] in points {
            let d = Vector2::new(x, y) - c;
            let dist = d.norm().max(1e-12);
            let res = dist - r;
            let j = nalgebra::Vector3::new(-d[0] / dist, -d[1] / dist, -1.0);
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let step = jtj.cholesky()?.solve(&(-jtr));
        c += Vector2::new(step[0], step[1]);
        r += step[2];
        if step.norm() < 1e-10 {
            break;
        }
    }
    let rms = (points
        .iter()
        .map(|&[x, y]| ((Vector2::new(x, y) - c).norm() - r).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    let covariance = jtj.try_inverse()? * sigma * sigma;
    Some(CircleFit {
        centre: c,
        radius: r,
        rms,
        covariance,
    })
}

/// Total least squares line through points: (rho >= 0, alpha), its covariance for isotropic
/// point noise sigma, and the largest point distance.
fn fit_line(points: &[[f64; 2]], sigma: f64) -> (f64, f64, Matrix2<f64>, f64) {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for &[x, y] in points {
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
        sxy += (x - mx) * (y - my);
    }
    let mut alpha = 0.5 * (-2.0 * sxy).atan2(syy - sxx);
    let mut rho = mx * alpha.cos() + my * alpha.sin();
    if rho < 0.0 {
        rho = -rho;
        alpha += std::f64::consts::PI;
    }
    let alpha = sensor_models_maps::wrap_angle(alpha);
    // Positions along the line, relative to the foot of the perpendicular from the sensor.
    let t = Vector2::new(-alpha.sin(), alpha.cos());
    let s: Vec<f64> = points.iter().map(|&[x, y]| x * t[0] + y * t[1]).collect();
    let s_mean = s.iter().sum::<f64>() / n;
    let spread: f64 = s
        .iter()
        .map(|v| (v - s_mean).powi(2))
        .sum::<f64>()
        .max(1e-12);
    let var_alpha = sigma * sigma / spread;
    let covariance = Matrix2::new(
        sigma * sigma / n + s_mean * s_mean * var_alpha,
        -s_mean * var_alpha,
        -s_mean * var_alpha,
        var_alpha,
    );
    let worst = points
        .iter()
        .map(|&[x, y]| (x * alpha.cos() + y * alpha.sin() - rho).abs())
        .fold(0.0, f64::max);
    (rho, alpha, covariance, worst)
}

/// The index of the point farthest from the chord between the first and last points.
fn farthest_from_chord(points: &[[f64; 2]]) -> usize {
    let n = points.len();
    let (a, b) = (points[0], points[n - 1]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy).max(1e-12);
    let mut best = (0.0, 0);
    for (i, p) in points.iter().enumerate() {
        let d = ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len;
        if d > best.0 {
            best = (d, i);
        }
    }
    best.1
}

/// Split-and-merge on one segment's points.
fn split(points: &[[f64; 2]], tolerance: f64, out: &mut Vec<(usize, usize)>, offset: usize) {
    let n = points.len();
    if n < 2 {
        return;
    }
    let at = farthest_from_chord(points);
    let (a, b) = (points[0], points[n - 1]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let worst =
        ((points[at][0] - a[0]) * dy - (points[at][1] - a[1]) * dx).abs() / dx.hypot(dy).max(1e-12);
    if worst > tolerance && at > 0 && at < n - 1 {
        split(&points[..=at], tolerance, out, offset);
        split(&points[at..], tolerance, out, offset + at);
    } else {
        out.push((offset, offset + n));
    }
}

/// Finds round landmarks and line segments in a scan.
///
/// Each segment is tried as a circle first, and kept as one only when all of these hold:
///
/// - it stands free: the reading just outside each of its ends, or two of the three there,
///   lie at least `0.3 m + 3 sigma` behind it (or return nothing), as at the two silhouettes of
///   a pole; a wall's end, a door jamb or a recess continues on one side;
/// - at least `circle_min_points` points;
/// - a radius within `radius_range` and at least 3 sigma (a smaller arc bulges less than the
///   noise and cannot be told from a corner);
/// - an RMS residual within `circle_rms` or 1.5 sigma, whichever is larger;
/// - visibly curved: a line strays more than 2 sigma and fits at least 1.5 times as badly;
/// - not a corner: two lines meeting at the farthest point from the chord fit no better than
///   `1 - 1 / sqrt(n)` times the circle's RMS (stricter the more points there are);
/// - a convex arc facing the sensor.
///
/// A segment those shape tests cannot judge (fewer than `2 circle_min_points` points, or a
/// radius under 3 sigma, the bulge within the noise) may still be a narrow pole: two of the three
/// readings beyond each end behind it, neither end continuing a surface that recedes at a
/// grazing angle, a radius from its silhouettes within `radius_range`, the ranges on the near
/// side of that circle within `hypot(1.5 sigma, circle_rms)` RMS, and from 10 points on a better
/// fit than a line's (`narrow.rs`). Otherwise the segment is split into lines
/// (split-and-merge) and the lines that are long enough are kept. A circle's measurement is the
/// range and bearing of its centre and its diameter, with the covariance of the fit (Gauss-Newton,
/// point noise `sigma_range`) carried through to (range, bearing, diameter).
pub fn extract(scan: &ScanPoints<'_>, options: &ExtractOptions) -> Extracted {
    let mut found = Extracted::default();
    for run in runs(scan, options) {
        let seg = run.points.as_slice();
        let margin = 0.3 + 3.0 * options.sigma_range;
        // The shape tests confirm a pole, so one reading behind each end suffices; a narrow arc
        // has only its silhouettes to show, so two of the three readings beyond each end must
        // lie behind (a wall's fragment between two stray readings has one).
        let circle = (stands_free(scan, &run, margin, 1, 1)
            || stands_free(scan, &run, margin, 2, 3))
        .then(|| circle_of(seg, options))
        .flatten()
        .or_else(|| {
            let sigma = options.sigma_range;
            (stands_free(scan, &run, margin, 2, 3)
                && !continues_beyond(scan, run.first, -1, sigma)
                && !continues_beyond(scan, run.last, 1, sigma))
            .then(|| narrow_arc_of(scan, &run, options))
            .flatten()
        });
        if let Some(c) = circle {
            found.landmarks.push(c);
            continue;
        }
        let mut pieces = Vec::new();
        split(seg, options.line_tolerance, &mut pieces, 0);
        // Merge neighbours that fit one line.
        let mut merged: Vec<(usize, usize)> = Vec::new();
        for piece in pieces {
            if let Some(last) = merged.last_mut() {
                let joined = &seg[last.0..piece.1];
                if fit_line(joined, options.sigma_range).3 <= options.line_tolerance {
                    last.1 = piece.1;
                    continue;
                }
            }
            merged.push(piece);
        }
        for (a, b) in merged {
            let pts = &seg[a..b];
            if pts.len() < options.line_min_points {
                continue;
            }
            let (s, e) = (pts[0], pts[pts.len() - 1]);
            if (e[0] - s[0]).hypot(e[1] - s[1]) < options.line_min_length {
                continue;
            }
            let (rho, alpha, cov, _) = fit_line(pts, options.sigma_range);
            found.lines.push(LineSegment {
                rho,
                alpha,
                covariance: [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]],
                start: s,
                end: e,
                points: pts.len(),
            });
        }
    }
    found
}

fn circle_of(points: &[[f64; 2]], options: &ExtractOptions) -> Option<CircleLandmark> {
    if points.len() < options.circle_min_points {
        return None;
    }
    let fit = fit_circle(points, options.sigma_range)?;
    let (lo, hi) = options.radius_range;
    // A radius under 3 sigma bulges less than the noise: such an arc cannot be told from a
    // corner's or a wall end's.
    let lo = lo.max(3.0 * options.sigma_range);
    if !(fit.radius >= lo
        && fit.radius <= hi
        && fit.rms <= options.circle_rms.max(1.5 * options.sigma_range))
    {
        return None;
    }
    // Visibly curved: a line must fit clearly worse than the circle (short straight pieces, such
    // as a wall's end seen at a grazing angle, fit small circles too).
    let (rho, alpha, _, worst) = fit_line(points, options.sigma_range);
    let line_rms = (points
        .iter()
        .map(|&[x, y]| (x * alpha.cos() + y * alpha.sin() - rho).powi(2))
        .sum::<f64>()
        / points.len() as f64)
        .sqrt();
    if worst <= 2.0 * options.sigma_range || line_rms < 1.5 * fit.rms {
        return None;
    }
    // Not a corner: two lines meeting at the farthest point must not fit better than the circle.
    let cut = farthest_from_chord(points) + 1;
    if cut >= 3 && points.len() + 1 >= cut + 3 {
        let rms_of = |pts: &[[f64; 2]]| {
            let (rho, alpha, _, _) = fit_line(pts, options.sigma_range);
            pts.iter()
                .map(|&[x, y]| (x * alpha.cos() + y * alpha.sin() - rho).powi(2))
                .sum::<f64>()
        };
        let two =
            ((rms_of(&points[..cut]) + rms_of(&points[cut - 1..])) / points.len() as f64).sqrt();
        if two < (1.0 - 1.0 / (points.len() as f64).sqrt()) * fit.rms {
            return None;
        }
    }
    // A pole shows its near side: the centre lies beyond the arc, seen from the sensor.
    let mid = points[points.len() / 2];
    if fit.centre.norm() <= Vector2::new(mid[0], mid[1]).norm() {
        return None;
    }
    Some(landmark_at(
        fit.centre,
        fit.radius,
        &fit.covariance,
        points.len(),
        fit.rms,
    ))
}

/// A circle's measurement: its centre's range and bearing and its diameter, the covariance of
/// (cx, cy, R) carried through to (range, bearing, diameter).
fn landmark_at(
    centre: Vector2<f64>,
    radius: f64,
    covariance: &Matrix3<f64>,
    points: usize,
    rms: f64,
) -> CircleLandmark {
    let (x, y) = (centre[0], centre[1]);
    let q = x * x + y * y;
    let r = q.sqrt();
    let j = Matrix3x2::new(x / r, y / r, -y / q, x / q, 0.0, 0.0);
    let mut full = Matrix3::<f64>::zeros();
    full.fixed_view_mut::<3, 2>(0, 0).copy_from(&j);
    full[(2, 2)] = 2.0;
    let cov = full * covariance * full.transpose();
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = cov[(i, k)];
        }
    }
    CircleLandmark {
        range: r,
        bearing: y.atan2(x),
        signature: 2.0 * radius,
        covariance: out,
        points,
        rms,
    }
}

sensor_models_core::option_setters!(ExtractOptions {
    with_sigma_range => sigma_range: f64,
    with_breakpoint_lambda => breakpoint_lambda: f64,
    with_radius_range => radius_range: (f64, f64),
    with_circle_rms => circle_rms: f64,
    with_circle_min_points => circle_min_points: usize,
    with_line_tolerance => line_tolerance: f64,
    with_line_min_points => line_min_points: usize,
    with_line_min_length => line_min_length: f64,
});
