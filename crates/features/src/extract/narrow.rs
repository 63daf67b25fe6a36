//! Poles too narrow or too noisy for the circle fit's shape tests: a pole of the radius its
//! silhouettes show ([`narrow_arc_of`]), and the test that tells a pole's silhouette from a
//! wall receding at a grazing angle ([`continues_beyond`]).

use nalgebra::{Matrix2, Matrix3, Vector2};

use super::{
    CircleLandmark, ExtractOptions, Run, ScanPoints, fit_line, is_full_circle, landmark_at,
};

/// Whether the surface at a run's end carries on beyond it: the next two valid readings past
/// the end (within four beams) and the end point lie on one line (the end within 3 sigma + 1 cm
/// of the line through the two), and the end is no farther from the first than the first is
/// from the second (half as far again). A wall seen at a grazing angle recedes so: its end
/// point's neighbours lie behind it by more than any margin, as a pole's background does, but
/// they continue its line at its spacing, where a pole's background lies anywhere.
pub(super) fn continues_beyond(scan: &ScanPoints<'_>, end: usize, step: i64, sigma: f64) -> bool {
    let n = scan.ranges.len() as i64;
    let full_circle = is_full_circle(scan);
    let point = |k: usize| {
        let r = f64::from(scan.ranges[k]);
        let a = scan.angle_min + k as f64 * scan.angle_increment;
        Vector2::new(r * a.cos(), r * a.sin())
    };
    let end_range = f64::from(scan.ranges[end]);
    let mut beyond = Vec::with_capacity(2);
    let mut k = end as i64 + step;
    for _ in 0..4 {
        if !full_circle && !(0..n).contains(&k) {
            return false;
        }
        let i = k.rem_euclid(n) as usize;
        let r = f64::from(scan.ranges[i]);
        // Readings in front of the end (short or random ones) are not the surface beyond.
        if r.is_finite() && r >= scan.range_min && r < scan.range_max && r > end_range {
            beyond.push(point(i));
            if beyond.len() == 2 {
                break;
            }
        }
        k += step;
    }
    let [b1, b2] = beyond[..] else {
        return false;
    };
    let e = point(end);
    let along = b2 - b1;
    let spacing = along.norm();
    if spacing <= 0.0 {
        return false;
    }
    let off_line = ((e - b1).perp(&along) / spacing).abs();
    off_line <= 3.0 * sigma + 0.01 && (e - b1).norm() <= 1.5 * spacing
}

/// The distance of a circle of `radius` whose near side best explains readings `(a, r)` (the
/// beam's angle from the centre's bearing, the range), and the RMS of the range residuals. The
/// ray at angle a meets the near side at `d cos a - sqrt(R^2 - d^2 sin^2 a)` (the tangent's
/// foot where it misses); d is refined from `mean_range` plus a semicircle's mean depth.
fn near_side_fit(offsets: &[(f64, f64)], radius: f64, mean_range: f64) -> (f64, f64) {
    let near_side =
        |d: f64, a: f64| d * a.cos() - (radius * radius - (d * a.sin()).powi(2)).max(0.0).sqrt();
    let n = offsets.len() as f64;
    let mut distance = mean_range + std::f64::consts::FRAC_PI_4 * radius;
    for _ in 0..3 {
        distance += offsets
            .iter()
            .map(|&(a, r)| r - near_side(distance, a))
            .sum::<f64>()
            / n;
    }
    let rms = (offsets
        .iter()
        .map(|&(a, r)| (r - near_side(distance, a)).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    (distance, rms)
}

/// The fewest points a narrow arc needs.
const NARROW_MIN_POINTS: usize = 3;

/// From this many points on, a narrow arc must fit better than a line.
const NARROW_SHAPE_POINTS: usize = 10;

/// The RMS distance of points from their total-least-squares line.
fn line_rms(points: &[[f64; 2]], sigma: f64) -> f64 {
    let (rho, alpha, _, _) = fit_line(points, sigma);
    (points
        .iter()
        .map(|&[x, y]| (x * alpha.cos() + y * alpha.sin() - rho).powi(2))
        .sum::<f64>()
        / points.len() as f64)
        .sqrt()
}

/// A free-standing run too short or too noisy for `circle_of`'s shape tests (a pillar a few
/// beams wide, or an arc whose bulge is within the noise): a pole of the radius its silhouettes
/// show. The run's beams, from its first to its last, span the pole's width to within a beam
/// at each side, so the radius is about `beams dphi d / 2` at the centre's distance d, and the
/// centre's bearing lies midway between the silhouettes to within half a beam (range noise
/// moves neither). Of five bearings across half a beam and three radii across half a beam's
/// width, the pair whose circle's near side best explains the ranges is kept (the radius must
/// lie in `radius_range`; the distance is the ranges' plus the near side's depth). The range
/// residuals must stay within `hypot(1.5 sigma, circle_rms)` RMS (noise and the shape's own
/// departure from a circle in quadrature), and from [`NARROW_SHAPE_POINTS`] points on the arc
/// must fit better than a line. Covariance: `sigma^2 / n` along the beam, the silhouettes'
/// quantization across it (`dphi^2 / 24` in bearing) and in the diameter (`(dphi d)^2 / 6`).
pub(super) fn narrow_arc_of(
    scan: &ScanPoints<'_>,
    run: &Run,
    options: &ExtractOptions,
) -> Option<CircleLandmark> {
    let points = run.points.as_slice();
    if points.len() < NARROW_MIN_POINTS {
        return None;
    }
    let dphi = scan.angle_increment.abs();
    let n_beams = scan.ranges.len();
    let beams = (run.last + n_beams - run.first) % n_beams + 1;
    let mean_range = points.iter().map(|p| p[0].hypot(p[1])).sum::<f64>() / points.len() as f64;
    // The silhouette's width at the front face's distance, then at the centre's.
    let width_at = |d: f64| beams as f64 * dphi * d;
    let mut radius = 0.5 * width_at(mean_range);
    radius = 0.5 * width_at(mean_range + std::f64::consts::FRAC_PI_4 * radius);
    let beam_width = dphi * (mean_range + radius);
    let (lo, hi) = options.radius_range;
    if radius + 0.5 * beam_width < lo || radius - 0.5 * beam_width > hi {
        return None;
    }
    let sigma = options.sigma_range;
    // Where the shape tests can decide (enough points, a bulge above the noise), their verdict
    // stands.
    if points.len() >= 2 * options.circle_min_points && radius >= 3.0 * sigma {
        return None;
    }
    // The centre's bearing: midway between the silhouettes (the first and last beams), to
    // within half a beam; its radius, from their span, to within half a beam's width. Of five
    // bearings and three radii across those intervals (a wider search of the radius trades it
    // against the distance: a smaller circle nearer explains a few points as well), the pair
    // whose circle's near side best explains the ranges.
    let first_angle = scan.angle_min + run.first as f64 * scan.angle_increment;
    let middle = first_angle + 0.5 * (beams - 1) as f64 * scan.angle_increment;
    let ranges: Vec<(f64, f64)> = points
        .iter()
        .map(|&[x, y]| (y.atan2(x), x.hypot(y)))
        .collect();
    let mut best: Option<(f64, f64, f64, f64)> = None;
    for j in -2..=2 {
        let bearing = sensor_models_maps::wrap_angle(middle + f64::from(j) * 0.25 * dphi);
        let offsets: Vec<(f64, f64)> = ranges
            .iter()
            .map(|&(a, r)| (sensor_models_maps::wrap_angle(a - bearing), r))
            .collect();
        for k in -1..=1 {
            let r = radius + f64::from(k) * 0.25 * beam_width;
            if r <= 0.0 {
                continue;
            }
            let (d, rms) = near_side_fit(&offsets, r, mean_range);
            if best.is_none_or(|b| rms < b.3) {
                best = Some((bearing, r, d, rms));
            }
        }
    }
    let (bearing, radius, distance, rms) = best?;
    // The noise and the shape's own departure from a circle (`circle_rms`: a pillar drawn in
    // cells) add in quadrature.
    if rms > (1.5 * sigma).hypot(options.circle_rms) || !(lo..=hi).contains(&radius) {
        return None;
    }
    let centre = Vector2::new(distance * bearing.cos(), distance * bearing.sin());
    // Range noise sigma / sqrt(n) along the beam; across it, each silhouette uniform within a
    // beam: the bearing's variance dphi^2 / 24.
    let (along, across) = (
        sigma * sigma / points.len() as f64,
        distance * distance * dphi * dphi / 24.0,
    );
    let (c, s_) = (bearing.cos(), bearing.sin());
    let centre_cov = Matrix2::new(
        along * c * c + across * s_ * s_,
        (along - across) * c * s_,
        (along - across) * c * s_,
        along * s_ * s_ + across * c * c,
    );
    // With enough points, the arc must fit better than a straight line does (a wall's piece
    // or a desk's slice seen free between gaps is flat; at high noise only many points can
    // tell, and a pole a few beams wide keeps the benefit of the doubt).
    if points.len() >= NARROW_SHAPE_POINTS && line_rms(points, sigma) <= rms {
        return None;
    }
    let mut covariance = Matrix3::<f64>::zeros();
    covariance
        .fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&centre_cov);
    // Var(R) = Var(diameter) / 4.
    covariance[(2, 2)] = beam_width * beam_width / 24.0;
    Some(landmark_at(centre, radius, &covariance, points.len(), rms))
}
