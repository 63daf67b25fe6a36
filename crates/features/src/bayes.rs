//! The best any association of one time's measurements can do under the model:
//! [`bayes_association`], the Bayes (minimum-error) choice, each measurement paired with the
//! landmark of highest posterior probability, the posterior summed over every joint hypothesis
//! (distinct landmarks, or clutter) with the pose integrated out by Laplace's approximation. No
//! method that sees only one time's measurements, the pose prior and the same model can expect
//! to pair more right: it is the bound an association method is measured against.
//!
//! The enumeration is exponential in the measurements: it is meant for a scene's handful of
//! measurements (a camera's view), not for a laser's hundreds.

use nalgebra::{Matrix2x3, Matrix3, Vector2, Vector3};
use sensor_models_maps::{Landmark, LandmarkMap, Pose2, wrap_angle};

use crate::error::FeatureError;
use crate::model::{FeatureModel, Measurement};

/// The posterior of one time's joint hypotheses.
#[derive(Clone, Debug, PartialEq)]
pub struct Posterior {
    /// Per measurement, the landmark id (or `None`: clutter) of highest marginal posterior.
    pub best: Vec<Option<u32>>,
}

/// What a measurement that is no landmark's looks like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clutter {
    /// The prior share of measurements that are clutter, in (0, 1).
    pub share: f64,
    /// The clutter's density over (range, bearing): for clutter uniform over a sensor's
    /// range and field of view, `1 / (max_range * field_of_view)`.
    pub density: f64,
}

impl Clutter {
    /// Clutter uniform over `max_range` metres and `field_of_view` radians, `share` of the
    /// measurements.
    pub fn uniform(share: f64, max_range: f64, field_of_view: f64) -> Self {
        Self {
            share,
            density: 1.0 / (max_range * field_of_view),
        }
    }
}

/// How far a candidate may lie from a measurement (squared Mahalanobis distance with the pose
/// uncertainty propagated): far wider than any gate, so that the enumeration misses nothing of
/// weight.
const CANDIDATE_D2: f64 = 40.0;

/// `min_x J(x)` for the pairings and the Laplace log-marginal `ln p(z_paired | hypothesis)`:
/// `-J/2 - ln det(P A)/2 - k ln(2 pi)  - k ln(sigma_r sigma_b)` with `A` the Gauss-Newton
/// information at the minimum.
fn laplace(
    model: &FeatureModel,
    prior: &Pose2,
    p_inv: &Matrix3<f64>,
    p_det: f64,
    pairs: &[(&Measurement, &Landmark)],
) -> f64 {
    let sr = model.params().sigma_range;
    let sb = model.params().sigma_bearing;
    let q_inv = nalgebra::Matrix2::new(1.0 / (sr * sr), 0.0, 0.0, 1.0 / (sb * sb));
    let residual = |x: &Pose2| {
        Vector3::new(
            x.x - prior.x,
            x.y - prior.y,
            wrap_angle(x.theta - prior.theta),
        )
    };
    let cost = |x: &Pose2| -> f64 {
        let e = residual(x);
        let mut j = e.dot(&(p_inv * e));
        for (z, l) in pairs {
            let v = model.innovation(z, &model.expected(x, l));
            let v = Vector2::new(v[0], v[1]);
            j += v.dot(&(q_inv * v));
        }
        j
    };
    let mut x = *prior;
    let mut j = cost(&x);
    let mut a = *p_inv;
    for _ in 0..30 {
        a = *p_inv;
        let mut g = -(p_inv * residual(&x));
        for (z, l) in pairs {
            let h3 = model.jacobian_pose(&x, l);
            let h = Matrix2x3::from_rows(&[h3.row(0), h3.row(1)]);
            let v = model.innovation(z, &model.expected(&x, l));
            let v = Vector2::new(v[0], v[1]);
            let ht_q = h.transpose() * q_inv;
            a += ht_q * h;
            g += ht_q * v;
        }
        let Some(chol) = a.cholesky() else { break };
        let delta = chol.solve(&g);
        let mut step = 1.0;
        let mut moved = false;
        for _ in 0..20 {
            let next = Pose2::new(
                x.x + step * delta[0],
                x.y + step * delta[1],
                wrap_angle(x.theta + step * delta[2]),
            );
            let jn = cost(&next);
            if jn <= j {
                moved = j - jn > 1e-10 * (1.0 + j);
                x = next;
                j = jn;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            break;
        }
    }
    let k = pairs.len() as f64;
    -0.5 * j
        - 0.5 * (p_det * a.determinant()).ln()
        - k * std::f64::consts::TAU.ln()
        - k * (sr * sb).ln()
}

/// The Bayes choice for the measurements `zs` seen from a pose believed `N(prior, cov)`, each
/// measurement a landmark's (distinct landmarks) or `clutter`.
///
/// # Errors
/// A pose covariance that is not positive definite, or a clutter share outside (0, 1) or a
/// density that is not positive.
pub fn bayes_association(
    model: &FeatureModel,
    map: &LandmarkMap,
    prior: &Pose2,
    cov: &Matrix3<f64>,
    zs: &[Measurement],
    clutter: Clutter,
) -> Result<Posterior, FeatureError> {
    let p_det = cov.determinant();
    let p_inv = cov
        .try_inverse()
        .filter(|_| p_det > 0.0 && p_det.is_finite())
        .ok_or(FeatureError::NotPositiveDefinite {
            what: "pose covariance",
        })?;
    if !(clutter.share > 0.0 && clutter.share < 1.0) {
        return Err(FeatureError::Invalid(
            sensor_models_core::InvalidValue::new(
                "clutter.share",
                clutter.share,
                "must be in (0, 1)",
            ),
        ));
    }
    if !(clutter.density > 0.0 && clutter.density.is_finite()) {
        return Err(FeatureError::Invalid(
            sensor_models_core::InvalidValue::new(
                "clutter.density",
                clutter.density,
                "must be positive and finite",
            ),
        ));
    }
    // Candidates per measurement: every landmark within CANDIDATE_D2 (None = clutter).
    let candidates: Vec<Vec<Option<&Landmark>>> = zs
        .iter()
        .map(|z| {
            let mut c: Vec<Option<&Landmark>> = map
                .landmarks()
                .iter()
                .filter(|l| {
                    let s = model.innovation_covariance(prior, l, cov);
                    let v = model.innovation(z, &model.expected(prior, l));
                    let s2 = nalgebra::Matrix2::new(s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]);
                    s2.try_inverse()
                        .map(|si| {
                            let v = Vector2::new(v[0], v[1]);
                            v.dot(&(si * v)) < CANDIDATE_D2
                        })
                        .unwrap_or(false)
                })
                .map(Some)
                .collect();
            c.push(None);
            c
        })
        .collect();
    // Enumerate the joint hypotheses (distinct landmarks), accumulating each measurement's
    // marginal posterior per candidate in log space.
    let mut marginals: Vec<Vec<f64>> = candidates
        .iter()
        .map(|c| vec![f64::NEG_INFINITY; c.len()])
        .collect();
    let mut choice = vec![0usize; zs.len()];
    let clutter_log = clutter.share.ln() + clutter.density.ln();
    let pair_prior = (1.0 - clutter.share).ln();
    #[allow(clippy::too_many_arguments)] // the enumeration's state, passed down
    fn enumerate(
        i: usize,
        choice: &mut Vec<usize>,
        candidates: &[Vec<Option<&Landmark>>],
        zs: &[Measurement],
        score: &dyn Fn(&[usize]) -> f64,
        marginals: &mut [Vec<f64>],
    ) {
        if i == zs.len() {
            let s = score(choice);
            for (m, &c) in marginals.iter_mut().zip(choice.iter()) {
                m[c] = log_add(m[c], s);
            }
            return;
        }
        for c in 0..candidates[i].len() {
            if let Some(l) = candidates[i][c]
                && (0..i).any(|k| candidates[k][choice[k]].is_some_and(|o| o.id == l.id))
            {
                continue;
            }
            choice[i] = c;
            enumerate(i + 1, choice, candidates, zs, score, marginals);
        }
    }
    let score = |choice: &[usize]| -> f64 {
        let mut pairs = Vec::new();
        let mut extra = 0.0;
        for (i, &c) in choice.iter().enumerate() {
            match candidates[i][c] {
                Some(l) => {
                    pairs.push((&zs[i], l));
                    extra += pair_prior;
                }
                None => extra += clutter_log,
            }
        }
        extra + laplace(model, prior, &p_inv, p_det, &pairs)
    };
    enumerate(0, &mut choice, &candidates, zs, &score, &mut marginals);
    let best = marginals
        .iter()
        .zip(&candidates)
        .map(|(m, c)| {
            let k = (0..m.len())
                .max_by(|&a, &b| m[a].total_cmp(&m[b]))
                .unwrap_or(m.len() - 1);
            c[k].map(|l| l.id)
        })
        .collect();
    Ok(Posterior { best })
}

fn log_add(a: f64, b: f64) -> f64 {
    if a == f64::NEG_INFINITY {
        return b;
    }
    if b == f64::NEG_INFINITY {
        return a;
    }
    let m = a.max(b);
    m + ((a - m).exp() + (b - m).exp()).ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, Normal};

    use crate::model::LandmarkParams;

    fn model() -> FeatureModel {
        FeatureModel::new(
            LandmarkParams {
                sigma_range: 0.1,
                sigma_bearing: 0.05,
                sigma_signature: 1.0,
            },
            Pose2::IDENTITY,
        )
        .unwrap()
    }

    /// Laplace's marginal against Monte Carlo integration over the pose prior.
    #[test]
    fn the_laplace_marginal_matches_monte_carlo() {
        let m = model();
        let l = Landmark {
            id: 1,
            x: 3.0,
            y: 1.0,
            signature: 0.0,
        };
        let prior = Pose2::new(0.1, -0.1, 0.05);
        let (sxy, st) = (0.1, 0.03);
        let cov = Matrix3::from_diagonal(&Vector3::new(sxy * sxy, sxy * sxy, st * st));
        let z = Measurement {
            range: 3.1,
            bearing: 0.28,
            signature: 0.0,
        };
        let got = laplace(
            &m,
            &prior,
            &cov.try_inverse().unwrap(),
            cov.determinant(),
            &[(&z, &l)],
        );
        let normal = Normal::new(0.0, 1.0).unwrap();
        let mut rng = StdRng::seed_from_u64(3);
        let n = 400_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let x = Pose2::new(
                prior.x + sxy * normal.sample(&mut rng),
                prior.y + sxy * normal.sample(&mut rng),
                prior.theta + st * normal.sample(&mut rng),
            );
            let v = m.innovation(&z, &m.expected(&x, &l));
            sum += (-0.5 * ((v[0] / 0.1).powi(2) + (v[1] / 0.05).powi(2))).exp()
                / (std::f64::consts::TAU * 0.1 * 0.05);
        }
        let want = (sum / n as f64).ln();
        assert!(
            (got - want).abs() < 0.02,
            "laplace {got} vs monte carlo {want}"
        );
    }

    /// With a sharp prior the Bayes choice is the nearest landmark; a measurement far from every
    /// landmark is clutter.
    #[test]
    fn the_bayes_choice_is_the_likely_landmark_or_clutter() {
        let m = model();
        let map = LandmarkMap::new(vec![
            Landmark {
                id: 1,
                x: 3.0,
                y: 0.0,
                signature: 0.0,
            },
            Landmark {
                id: 2,
                x: 3.0,
                y: 0.6,
                signature: 0.0,
            },
        ])
        .unwrap();
        let cov = Matrix3::from_diagonal(&Vector3::new(1e-4, 1e-4, 1e-5));
        let zs = [
            Measurement {
                range: 3.06,
                bearing: 0.195,
                signature: 0.0,
            },
            Measurement {
                range: 1.0,
                bearing: -0.4,
                signature: 0.0,
            },
        ];
        let clutter = Clutter::uniform(0.01, 6.0, 60f64.to_radians());
        let post = bayes_association(&m, &map, &Pose2::IDENTITY, &cov, &zs, clutter).unwrap();
        assert_eq!(post.best, vec![Some(2), None]);
        let singular = Matrix3::zeros();
        assert!(bayes_association(&m, &map, &Pose2::IDENTITY, &singular, &zs, clutter).is_err());
    }
}
