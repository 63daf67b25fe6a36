//! The likelihood exponent learned from data: how much to temper a scan's likelihood whose beams
//! are scored as independent when they are not.
//!
//! Every model of this workspace multiplies per-beam densities (Table 6.1's and Table 6.3's
//! `q = q * p`), as the book does, though the book warns that the beams' independence is an
//! assumption that real scans break (which is why it uses a subset of the beams): neighbouring
//! beams share the map's errors, the pose's error and unmodelled objects. A particle filter then weighs particles as if a scan held 60 independent
//! measurements, the weights collapse onto a few particles, and a second cluster can win a single
//! update. Raising the scan's likelihood to an exponent `k` in (0, 1] is the usual repair (the
//! racecar filter's squash factor); this module chooses `k` from data instead of by hand.
//!
//! The choice is the composite likelihood's magnitude adjustment (Ribatet, Cooley & Davison
//! 2012, "Bayesian inference from composite likelihoods"; Pace, Salvan & Sartori 2011): a
//! product of densities that are not jointly independent has a score `g = sum_k g_k` whose
//! variance `J` exceeds the sensitivity `H` (the curvature the product claims), and
//! `k = p / tr(H^-1 J)` with `p = 3` pose coordinates makes the tempered likelihood's curvature
//! match the score's actual spread on average over the eigen-directions. `H` is estimated by the
//! per-beam information identity, `H = sum over scans and beams of g_k g_k^T` (what `J` would be
//! were the beams independent), and `J = sum over scans of g g^T`; both from centred finite
//! differences of each beam's log-likelihood at logged (corrected) poses, where a correct model's
//! score has mean zero. With independent beams `k` is 1 up to sampling noise; with beams that
//! come in perfectly correlated groups of `m`, `k = 1 / m`.

// 3 x 3 matrix algebra (Cholesky, Jacobi rotations) reads as its formulas with indices.
#![allow(clippy::needless_range_loop)]

use sensor_models_core::{InvalidValue, Pose2, RangeScan, Reading, ScanModel};

/// The finite-difference steps of [`estimate_likelihood_exponent`]: large enough to step over a
/// map cell's discreteness, small enough that the log-likelihood is still about linear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoreSteps {
    /// The step in x and in y, metres (default 0.05).
    pub xy: f64,
    /// The step in heading, radians (default 0.01).
    pub theta: f64,
}

impl Default for ScoreSteps {
    fn default() -> Self {
        Self {
            xy: 0.05,
            theta: 0.01,
        }
    }
}

/// What [`estimate_likelihood_exponent`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExponentEstimate {
    /// The exponent `k = 3 / tr(H^-1 J)`, clamped to at most 1 (a scan is never made surer than
    /// the product of its beams).
    pub exponent: f64,
    /// `3 / tr(H^-1 J)` before the clamp (above 1 when beams disagree more than chance).
    pub unclamped: f64,
    /// The eigenvalues of `H^-1 J` (ascending): how many times more the scan's score varies than
    /// independent beams would allow, along each of the pose's principal directions.
    pub inflation: [f64; 3],
    /// Scans that contributed.
    pub scans: usize,
    /// Beams that contributed (a finite score at every step).
    pub beams: usize,
}

/// Estimates the exponent on a scan's likelihood from scans at known poses (see the module's
/// documentation); `beams` are the beam indices the filter scores (e.g. nav2's 60, evenly
/// spaced), each scored alone through `model.prepare(scan, &[k])`.
///
/// Use scans other than those the filter will be judged on (the even scans of a log whose whole
/// run is scored, or another log of the same robot), at poses as good as the map's.
///
/// # Errors
/// Steps that are not finite and positive, no beam with a finite score, or a sensitivity `H`
/// that is singular (the scans do not constrain every direction of the pose).
pub fn estimate_likelihood_exponent<'s, M: ScanModel + ?Sized>(
    model: &M,
    scans: impl IntoIterator<Item = (&'s RangeScan, Pose2)>,
    beams: &[usize],
    steps: ScoreSteps,
) -> Result<ExponentEstimate, InvalidValue> {
    for (name, v) in [("steps.xy", steps.xy), ("steps.theta", steps.theta)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(InvalidValue::new(name, v, "must be finite and > 0"));
        }
    }
    let mut h = [[0.0f64; 3]; 3];
    let mut j = [[0.0f64; 3]; 3];
    let (mut used_scans, mut used_beams) = (0usize, 0usize);
    for (scan, pose) in scans {
        let mut scan_score = [0.0f64; 3];
        let mut any = false;
        for &k in beams {
            if k >= scan.geometry().beam_count() || scan.reading(k) == Reading::Invalid {
                continue;
            }
            let Some(g) = beam_score(model, scan, k, &pose, steps) else {
                continue;
            };
            add_outer(&mut h, &g);
            for (s, gi) in scan_score.iter_mut().zip(g) {
                *s += gi;
            }
            used_beams += 1;
            any = true;
        }
        if any {
            add_outer(&mut j, &scan_score);
            used_scans += 1;
        }
    }
    if used_beams == 0 {
        return Err(InvalidValue::new(
            "scans",
            used_scans,
            "no beam had a finite score at the given poses",
        ));
    }
    let inverse = invert_symmetric(&h).ok_or_else(|| {
        InvalidValue::new(
            "sensitivity",
            format!("{h:?}"),
            "is singular: the scans do not constrain x, y and heading",
        )
    })?;
    let m = multiply(&inverse, &j);
    let trace = m[0][0] + m[1][1] + m[2][2];
    let unclamped = 3.0 / trace;
    Ok(ExponentEstimate {
        exponent: unclamped.min(1.0),
        unclamped,
        inflation: eigenvalues_of_similar_symmetric(&h, &j),
        scans: used_scans,
        beams: used_beams,
    })
}

/// One beam's score (gradient of its log-likelihood in x, y, heading) by centred differences, or
/// `None` when any of the six values is not finite.
fn beam_score<M: ScanModel + ?Sized>(
    model: &M,
    scan: &RangeScan,
    beam: usize,
    pose: &Pose2,
    steps: ScoreSteps,
) -> Option<[f64; 3]> {
    let prepared = model.prepare(scan, &[beam]);
    let shifted = |dx: f64, dy: f64, dt: f64| {
        prepared.log_likelihood(&Pose2::new(pose.x + dx, pose.y + dy, pose.theta + dt))
    };
    let (sx, st) = (steps.xy, steps.theta);
    let g = [
        (shifted(sx, 0.0, 0.0) - shifted(-sx, 0.0, 0.0)) / (2.0 * sx),
        (shifted(0.0, sx, 0.0) - shifted(0.0, -sx, 0.0)) / (2.0 * sx),
        (shifted(0.0, 0.0, st) - shifted(0.0, 0.0, -st)) / (2.0 * st),
    ];
    g.iter().all(|v| v.is_finite()).then_some(g)
}

fn add_outer(m: &mut [[f64; 3]; 3], g: &[f64; 3]) {
    for (row, gi) in m.iter_mut().zip(g) {
        for (cell, gj) in row.iter_mut().zip(g) {
            *cell += gi * gj;
        }
    }
}

fn multiply(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (jj, cell) in row.iter_mut().enumerate() {
            *cell = (0..3).map(|k| a[i][k] * b[k][jj]).sum();
        }
    }
    out
}

/// The inverse of a symmetric positive definite 3 x 3 matrix by its Cholesky factor, or `None`
/// when it is not positive definite (to a relative tolerance).
fn invert_symmetric(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let l = cholesky(a)?;
    // Invert L (lower triangular), then A^-1 = L^-T L^-1.
    let mut li = [[0.0f64; 3]; 3];
    for i in 0..3 {
        li[i][i] = 1.0 / l[i][i];
        for jj in 0..i {
            let s: f64 = (jj..i).map(|k| l[i][k] * li[k][jj]).sum();
            li[i][jj] = -s / l[i][i];
        }
    }
    let mut out = [[0.0f64; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (jj, cell) in row.iter_mut().enumerate() {
            *cell = (0..3).map(|k| li[k][i] * li[k][jj]).sum();
        }
    }
    Some(out)
}

fn cholesky(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let scale = (0..3).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let mut l = [[0.0f64; 3]; 3];
    for i in 0..3 {
        for jj in 0..=i {
            let s: f64 = a[i][jj] - (0..jj).map(|k| l[i][k] * l[jj][k]).sum::<f64>();
            if i == jj {
                if s <= 1e-12 * scale {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][jj] = s / l[jj][jj];
            }
        }
    }
    Some(l)
}

/// The eigenvalues of `H^-1 J` (ascending), computed as those of the symmetric
/// `L^-1 J L^-T` (with `H = L L^T`) by Jacobi rotations. Zeros when `H` is not positive definite.
fn eigenvalues_of_similar_symmetric(h: &[[f64; 3]; 3], j: &[[f64; 3]; 3]) -> [f64; 3] {
    let Some(l) = cholesky(h) else {
        return [0.0; 3];
    };
    // Solve L X = J, then L Y^T = X^T: S = L^-1 J L^-T.
    let forward = |b: &[[f64; 3]; 3]| {
        let mut x = [[0.0f64; 3]; 3];
        for c in 0..3 {
            for i in 0..3 {
                let s: f64 = b[i][c] - (0..i).map(|k| l[i][k] * x[k][c]).sum::<f64>();
                x[i][c] = s / l[i][i];
            }
        }
        x
    };
    let x = forward(j);
    let xt = [
        [x[0][0], x[1][0], x[2][0]],
        [x[0][1], x[1][1], x[2][1]],
        [x[0][2], x[1][2], x[2][2]],
    ];
    let mut s = forward(&xt);
    for _ in 0..50 {
        let (mut p, mut q, mut largest) = (0, 1, 0.0f64);
        for i in 0..3 {
            for jj in (i + 1)..3 {
                if s[i][jj].abs() > largest {
                    (p, q, largest) = (i, jj, s[i][jj].abs());
                }
            }
        }
        if largest < 1e-14 * (s[0][0].abs() + s[1][1].abs() + s[2][2].abs()) {
            break;
        }
        let theta = 0.5 * (2.0 * s[p][q]).atan2(s[q][q] - s[p][p]);
        let (sin, cos) = theta.sin_cos();
        let mut next = s;
        for k in 0..3 {
            next[k][p] = cos * s[k][p] - sin * s[k][q];
            next[k][q] = sin * s[k][p] + cos * s[k][q];
        }
        let rotated = next;
        for k in 0..3 {
            next[p][k] = cos * rotated[p][k] - sin * rotated[q][k];
            next[q][k] = sin * rotated[p][k] + cos * rotated[q][k];
        }
        s = next;
    }
    let mut e = [s[0][0], s[1][1], s[2][2]];
    e.sort_by(f64::total_cmp);
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn inverse_and_eigenvalues_match_closed_forms() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let inv = invert_symmetric(&a).unwrap();
        let id = multiply(&a, &inv);
        for (i, row) in id.iter().enumerate() {
            for (jj, v) in row.iter().enumerate() {
                assert_relative_eq!(*v, f64::from(u8::from(i == jj)), epsilon = 1e-12);
            }
        }
        // J = c H: every eigenvalue of H^-1 J is c.
        let j = a.map(|r| r.map(|v| 2.5 * v));
        for e in eigenvalues_of_similar_symmetric(&a, &j) {
            assert_relative_eq!(e, 2.5, epsilon = 1e-9);
        }
        // Diagonal H, diagonal J: the ratios.
        let h = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 4.0]];
        let j = [[3.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]];
        let e = eigenvalues_of_similar_symmetric(&h, &j);
        assert_relative_eq!(e[0], 0.5, epsilon = 1e-12);
        assert_relative_eq!(e[1], 1.0, epsilon = 1e-12);
        assert_relative_eq!(e[2], 3.0, epsilon = 1e-12);
        assert!(invert_symmetric(&[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_none());
    }
}
