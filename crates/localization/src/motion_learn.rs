//! The odometry motion model learned from data: [`learn_motion`], Table 5.6's alpha1..alpha4 and
//! a systematic scale (translation, rotation) by maximum likelihood of logged odometry
//! increments against the true (corrected) poses.
//!
//! The model is the sampler's (Table 5.6): the odometry's step `w` is the true step `d`
//! (Table 5.5's decomposition into rot1, trans, rot2) scaled by `s` (`s_trans` on the
//! translation, `s_rot` on both rotations) with zero-mean Gaussian errors whose variances are
//! Table 5.6's of the scaled step: `var(rot1) = alpha1 rot1^2 + alpha2 trans^2`, `var(trans) =
//! alpha3 trans^2 + alpha4 (rot1^2 + rot2^2)`, `var(rot2) = alpha1 rot2^2 + alpha2 trans^2`.
//! Steps shorter than a few centimetres have no direction of travel (rot1 is 0 by convention
//! on one side and arbitrary on the other), so their two rotations are scored as one turn
//! `rot1 + rot2` with the sum of the two variances.
//!
//! The negative log-likelihood is minimised over `ln alpha` and `ln s` (so that every alpha
//! stays positive and every scale positive) by Nelder-Mead from several starts; the best end is
//! kept.
//!
//! ```
//! use sensor_models_core::Pose2;
//! use sensor_models_localization::motion_learn::{MotionLearnOptions, learn_motion};
//! use sensor_models_localization::replay::{OdometryNoise, replay_odometry};
//!
//! // Laps of a circle (0.3 m steps, 0.1 rad turns), and odometry made from them with known
//! // noise and drift (+2% in translation, -2% in rotation).
//! let truth: Vec<Pose2> = (0..3000)
//!     .map(|i| {
//!         let a = 0.1 * i as f64;
//!         Pose2::new(3.0 * a.sin(), 3.0 * (1.0 - a.cos()), a)
//!     })
//!     .collect();
//! let made = OdometryNoise::default();
//! let (odometry, _) = replay_odometry(&truth, None, &made, 7);
//! let fit = learn_motion(&truth, &odometry, &MotionLearnOptions::default()).unwrap();
//! assert!((fit.scale.0 - 1.02).abs() < 0.01);
//! assert!((fit.scale.1 - 0.98).abs() < 0.01);
//! ```

use sensor_models_core::{InvalidValue, Pose2, log_sum_exp, wrap_angle};

use crate::config::MotionTail;
use crate::error::LocalizationError;
use crate::motion::{OdometryDelta, OdometryMotionModel};

/// Steps shorter than this (metres, on either side) are scored by their whole turn, by
/// default.
const SHORT_STEP: f64 = 0.05;

/// Settings of [`learn_motion`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLearnOptions {
    /// Learn the scales (false: both fixed at 1).
    pub learn_scale: bool,
    /// Nelder-Mead iterations per start.
    pub max_iterations: usize,
    /// Stop once the simplex's objective values agree within this (nats).
    pub tolerance: f64,
    /// Steps shorter than this (metres, on either side) are scored by their whole turn: their
    /// direction of travel is not known well enough to split the turn into rot1 and rot2 (5 cm
    /// against true poses; against a filter's estimates, a few times the estimate's error).
    pub short_step: f64,
    /// Fit the alphas of a heavy-tailed motion noise ([`MotionTail`]: the filter's, when it has
    /// one): the rotations' residuals are scored under the tail's scale mixture, so a few steps
    /// the estimate got badly wrong widen the tail's share, not every draw's noise. None: Table
    /// 5.5's Gaussian.
    pub tail: Option<MotionTail>,
}

impl Default for MotionLearnOptions {
    fn default() -> Self {
        Self {
            learn_scale: true,
            max_iterations: 4000,
            tolerance: 1e-9,
            short_step: SHORT_STEP,
            tail: None,
        }
    }
}

/// What [`learn_motion`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionFit {
    /// alpha1..alpha4 (differential; alpha5 nav2's default).
    pub motion: OdometryMotionModel,
    /// Translation scale, rotation scale: odometry = scale x true motion + noise.
    pub scale: (f64, f64),
    /// Steps scored.
    pub steps: usize,
    /// The maximised log-likelihood, nats per step.
    pub log_likelihood_per_step: f64,
}

impl MotionFit {
    /// The JSON `sensor-models motion learn --json` writes and `localize --motion-params`
    /// reads: `{"alphas": [a1, a2, a3, a4], "scale": [translation, rotation], "steps",
    /// "log_likelihood_per_step"}`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "alphas": self.alphas(),
            "scale": [self.scale.0, self.scale.1],
            "steps": self.steps,
            "log_likelihood_per_step": self.log_likelihood_per_step,
        })
    }

    /// The alphas and scale of a JSON with `alphas` (four numbers) and optionally `scale` (two,
    /// default 1, 1); other keys are ignored (the report around them).
    ///
    /// # Errors
    /// Not that shape, an alpha that is negative or not finite, or a scale that is not positive.
    pub fn from_json(
        value: &serde_json::Value,
    ) -> Result<(OdometryMotionModel, (f64, f64)), LocalizationError> {
        let numbers = |key: &str, n: usize| -> Option<Vec<f64>> {
            let v = value.get(key)?.as_array()?;
            let out: Vec<f64> = v.iter().filter_map(serde_json::Value::as_f64).collect();
            (out.len() == n && v.len() == n).then_some(out)
        };
        let refuse = |field: &'static str, reason: &str| {
            LocalizationError::invalid(
                "motion params",
                InvalidValue::new(
                    field,
                    value
                        .get(field)
                        .map_or("missing".to_string(), |v| v.to_string()),
                    reason,
                ),
            )
        };
        let a = numbers("alphas", 4).ok_or_else(|| refuse("alphas", "must be four numbers"))?;
        let scale = match value.get("scale") {
            None => vec![1.0, 1.0],
            Some(_) => numbers("scale", 2).ok_or_else(|| refuse("scale", "must be two numbers"))?,
        };
        if !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(refuse("scale", "must be positive"));
        }
        let motion = OdometryMotionModel {
            alpha1: a[0],
            alpha2: a[1],
            alpha3: a[2],
            alpha4: a[3],
            ..OdometryMotionModel::default()
        };
        motion
            .validate()
            .map_err(|source| LocalizationError::invalid("motion params", source))?;
        Ok((motion, (scale[0], scale[1])))
    }

    /// The four alphas.
    pub fn alphas(&self) -> [f64; 4] {
        let m = &self.motion;
        [m.alpha1, m.alpha2, m.alpha3, m.alpha4]
    }
}

/// One step: the true motion and the odometry's.
struct Step {
    truth: OdometryDelta,
    odometry: OdometryDelta,
    short: bool,
}

/// `ln N(residual; 0, variance)`.
fn ln_normal(residual: f64, variance: f64) -> f64 {
    let v = variance.max(1e-18);
    -0.5 * (residual * residual / v + (std::f64::consts::TAU * v).ln())
}

/// `ln` of the rotations' density: the residuals `r` with variances `v` (one turn or rot1 and
/// rot2), jointly under the tail's scale mixture when there is one.
fn ln_rotations(r: &[f64], v: &[f64], tail: Option<&MotionTail>) -> f64 {
    let narrow: f64 = r.iter().zip(v).map(|(r, v)| ln_normal(*r, *v)).sum();
    let Some(t) = tail else {
        return narrow;
    };
    let k2 = t.scale * t.scale;
    let wide: f64 = r.iter().zip(v).map(|(r, v)| ln_normal(*r, k2 * v)).sum();
    log_sum_exp(&[(1.0 - t.share).ln() + narrow, t.share.ln() + wide])
}

/// The negative log-likelihood of `steps` at `theta` = (ln alpha1..4, ln s_trans, ln s_rot).
fn negative_log_likelihood(steps: &[Step], theta: &[f64; 6], tail: Option<&MotionTail>) -> f64 {
    // The sampler's own variances (Table 5.6, nav2's rotation fold), of the scaled step.
    let model = OdometryMotionModel {
        alpha1: theta[0].exp(),
        alpha2: theta[1].exp(),
        alpha3: theta[2].exp(),
        alpha4: theta[3].exp(),
        ..OdometryMotionModel::default()
    };
    let (st, sr) = (theta[4].exp(), theta[5].exp());
    let mut total = 0.0;
    for s in steps {
        let scaled = OdometryDelta {
            rot1: sr * s.truth.rot1,
            trans: st * s.truth.trans,
            rot2: sr * s.truth.rot2,
        };
        let [v1, vt, v2] = model.variances(&scaled);
        total -= ln_normal(s.odometry.trans - scaled.trans, vt);
        total -= if s.short {
            let turn = wrap_angle(s.odometry.rot1 + s.odometry.rot2 - scaled.rot1 - scaled.rot2);
            ln_rotations(&[turn], &[v1 + v2], tail)
        } else {
            ln_rotations(
                &[
                    wrap_angle(s.odometry.rot1 - scaled.rot1),
                    wrap_angle(s.odometry.rot2 - scaled.rot2),
                ],
                &[v1, v2],
                tail,
            )
        };
    }
    total
}

/// Nelder-Mead on `f` from `start` with initial steps `step`; the coordinates in `fixed` do
/// not move.
fn nelder_mead(
    f: &dyn Fn(&[f64; 6]) -> f64,
    start: [f64; 6],
    step: f64,
    fixed: &[bool; 6],
    options: &MotionLearnOptions,
) -> ([f64; 6], f64) {
    let free: Vec<usize> = (0..6).filter(|&k| !fixed[k]).collect();
    let mut simplex: Vec<([f64; 6], f64)> = vec![(start, f(&start))];
    for &k in &free {
        let mut p = start;
        p[k] += step;
        simplex.push((p, f(&p)));
    }
    for _ in 0..options.max_iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let n = simplex.len();
        if (simplex[n - 1].1 - simplex[0].1).abs() <= options.tolerance {
            break;
        }
        let mut centroid = [0.0; 6];
        for (p, _) in &simplex[..n - 1] {
            for k in 0..6 {
                centroid[k] += p[k] / (n - 1) as f64;
            }
        }
        let worst = simplex[n - 1];
        let along = |t: f64| -> [f64; 6] {
            std::array::from_fn(|k| centroid[k] + t * (worst.0[k] - centroid[k]))
        };
        let reflected = along(-1.0);
        let fr = f(&reflected);
        if fr < simplex[0].1 {
            let expanded = along(-2.0);
            let fe = f(&expanded);
            simplex[n - 1] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[n - 2].1 {
            simplex[n - 1] = (reflected, fr);
        } else {
            let contracted = if fr < worst.1 {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = f(&contracted);
            if fc < worst.1.min(fr) {
                simplex[n - 1] = (contracted, fc);
            } else {
                let best = simplex[0].0;
                for entry in simplex.iter_mut().skip(1) {
                    let p: [f64; 6] =
                        std::array::from_fn(|k| best[k] + 0.5 * (entry.0[k] - best[k]));
                    *entry = (p, f(&p));
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

/// The odometry's step as the sampler drew it: Table 5.5's decomposition always has a
/// translation >= 0, so a step whose noisy translation came out negative (a short step with a
/// large turn, whose translation noise `alpha4 rot^2` is wide) reads as the opposite direction
/// of travel, rot1 off by pi. Undone when rot1 is nearer the true rot1 + pi than the true rot1.
fn unfolded(odometry: OdometryDelta, truth: &OdometryDelta) -> OdometryDelta {
    if wrap_angle(odometry.rot1 - truth.rot1).abs() <= std::f64::consts::FRAC_PI_2 {
        return odometry;
    }
    OdometryDelta {
        rot1: wrap_angle(odometry.rot1 - std::f64::consts::PI),
        trans: -odometry.trans,
        rot2: wrap_angle(odometry.rot2 + std::f64::consts::PI),
    }
}

/// Table 5.6's alphas and the odometry's scale, by maximum likelihood of the odometry's steps
/// (`odometry[i-1] -> odometry[i]`) against the true steps (`truth[i-1] -> truth[i]`). Steps
/// where neither moved are left out.
///
/// # Errors
/// Different lengths, a pose that is not finite, or fewer than 20 steps that moved.
pub fn learn_motion(
    truth: &[Pose2],
    odometry: &[Pose2],
    options: &MotionLearnOptions,
) -> Result<MotionFit, LocalizationError> {
    learn_motion_trusted(truth, odometry, &vec![true; truth.len()], options)
}

/// [`learn_motion`] over the steps whose two ends are both `trusted`: with a filter's
/// estimates for the truth, the updates it judged reliable and did not relocalize at (a
/// kidnapped robot's jump is no step of the odometry's noise).
///
/// # Errors
/// As [`learn_motion`], or `trusted` of another length.
pub fn learn_motion_trusted(
    truth: &[Pose2],
    odometry: &[Pose2],
    trusted: &[bool],
    options: &MotionLearnOptions,
) -> Result<MotionFit, LocalizationError> {
    let refuse = |field: &'static str, value: String, reason: &str| {
        LocalizationError::invalid("motion learn", InvalidValue::new(field, value, reason))
    };
    if truth.len() != odometry.len() {
        return Err(refuse(
            "odometry",
            format!("{} poses", odometry.len()),
            &format!("must match the {} true poses", truth.len()),
        ));
    }
    if trusted.len() != truth.len() {
        return Err(refuse(
            "trusted",
            format!("{} flags", trusted.len()),
            &format!("must match the {} true poses", truth.len()),
        ));
    }
    if let Some(i) = truth
        .iter()
        .chain(odometry)
        .position(|p| !(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()))
    {
        return Err(refuse("poses", format!("pose {i}"), "is not finite"));
    }
    let steps: Vec<Step> = truth
        .windows(2)
        .zip(odometry.windows(2))
        .zip(trusted.windows(2))
        .filter(|(_, k)| k[0] && k[1])
        .map(|((t, o), _)| {
            let truth = OdometryDelta::between(&t[0], &t[1]);
            let odometry = unfolded(OdometryDelta::between(&o[0], &o[1]), &truth);
            let short =
                truth.trans < options.short_step || odometry.trans.abs() < options.short_step;
            Step {
                truth,
                odometry,
                short,
            }
        })
        .filter(|s| {
            let moved = |d: &OdometryDelta| d.trans > 1e-4 || (d.rot1 + d.rot2).abs() > 1e-4;
            moved(&s.truth) || moved(&s.odometry)
        })
        .collect();
    if steps.len() < 20 {
        return Err(refuse(
            "steps",
            steps.len().to_string(),
            "at least 20 steps that move are needed",
        ));
    }
    let f = |theta: &[f64; 6]| negative_log_likelihood(&steps, theta, options.tail.as_ref());
    let fixed = [
        false,
        false,
        false,
        false,
        !options.learn_scale,
        !options.learn_scale,
    ];
    let mut best: Option<([f64; 6], f64)> = None;
    for a0 in [1e-4f64, 1e-2, 0.2] {
        let start = [a0.ln(), a0.ln(), a0.ln(), a0.ln(), 0.0, 0.0];
        let (mut p, mut v) = nelder_mead(&f, start, 1.0, &fixed, options);
        // Restart at the end with a smaller simplex: Nelder-Mead can stall on a ridge.
        for step in [0.3, 0.05] {
            (p, v) = nelder_mead(&f, p, step, &fixed, options);
        }
        if best.is_none_or(|(_, b)| v < b) {
            best = Some((p, v));
        }
    }
    let (theta, value) = best.unwrap_or(([0.0; 6], f64::INFINITY));
    let motion = OdometryMotionModel {
        alpha1: theta[0].exp(),
        alpha2: theta[1].exp(),
        alpha3: theta[2].exp(),
        alpha4: theta[3].exp(),
        ..OdometryMotionModel::default()
    };
    Ok(MotionFit {
        motion,
        scale: (theta[4].exp(), theta[5].exp()),
        steps: steps.len(),
        log_likelihood_per_step: -value / steps.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::{OdometryNoise, replay_odometry};

    /// A path that drives, turns while driving and turns on the spot, as indoor robots do.
    fn path(n: usize) -> Vec<Pose2> {
        let mut poses = vec![Pose2::new(0.0, 0.0, 0.0)];
        for i in 1..n {
            let prev = poses[i - 1];
            let phase = (i / 40) % 4;
            let (trans, turn) = match phase {
                0 => (0.3, 0.02),
                1 => (0.25, -0.15),
                2 => (0.0, 0.35),
                _ => (0.4, 0.0),
            };
            let u = OdometryDelta {
                rot1: turn / 2.0,
                trans,
                rot2: turn / 2.0,
            };
            poses.push(u.apply(&prev));
        }
        poses
    }

    #[test]
    fn recovers_the_noise_and_drift_that_made_the_odometry() {
        let truth = path(6000);
        for made in [
            OdometryNoise::default(),
            OdometryNoise {
                noise: OdometryMotionModel {
                    alpha1: 0.05,
                    alpha2: 0.01,
                    alpha3: 0.02,
                    alpha4: 0.01,
                    ..OdometryMotionModel::default()
                },
                drift: (0.97, 1.05),
            },
        ] {
            let (odometry, _) = replay_odometry(&truth, None, &made, 11);
            let fit = learn_motion(&truth, &odometry, &MotionLearnOptions::default()).unwrap();
            let want = [
                made.noise.alpha1,
                made.noise.alpha2,
                made.noise.alpha3,
                made.noise.alpha4,
            ];
            for (k, (got, want)) in fit.alphas().iter().zip(want).enumerate() {
                assert!(
                    (got / want - 1.0).abs() < 0.1,
                    "alpha{}: {got} vs {want} ({fit:?})",
                    k + 1
                );
            }
            // The scales to a quarter of a 2% drift.
            assert!((fit.scale.0 - made.drift.0).abs() < 0.005, "{fit:?}");
            assert!((fit.scale.1 - made.drift.1).abs() < 0.005, "{fit:?}");
        }
    }

    #[test]
    fn the_json_reads_back_and_bad_shapes_are_refused() {
        let truth = path(400);
        let (odometry, _) = replay_odometry(&truth, None, &OdometryNoise::default(), 2);
        let fit = learn_motion(&truth, &odometry, &MotionLearnOptions::default()).unwrap();
        let (motion, scale) = MotionFit::from_json(&fit.to_json()).unwrap();
        assert_eq!(motion.alpha3, fit.motion.alpha3);
        assert_eq!(scale, fit.scale);
        for bad in [
            serde_json::json!({"alphas": [0.1, 0.1, 0.1]}),
            serde_json::json!({"alphas": [0.1, 0.1, 0.1, -1.0]}),
            serde_json::json!({"alphas": [0.1, 0.1, 0.1, 0.1], "scale": [1.0, 0.0]}),
            serde_json::json!({"alphas": "x"}),
        ] {
            assert!(MotionFit::from_json(&bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn refuses_what_it_cannot_learn_from() {
        let truth = path(10);
        assert!(learn_motion(&truth, &truth, &MotionLearnOptions::default()).is_err());
        let truth = path(100);
        assert!(learn_motion(&truth, &truth[1..], &MotionLearnOptions::default()).is_err());
        let mut bad = truth.clone();
        bad[5].x = f64::NAN;
        assert!(learn_motion(&truth, &bad, &MotionLearnOptions::default()).is_err());
    }

    /// The estimates a filter gives: the truth, with a few updates' headings badly wrong (as
    /// after a turn the filter misjudged, until the scans pull it back).
    fn with_gross_errors(truth: &[Pose2]) -> Vec<Pose2> {
        truth
            .iter()
            .enumerate()
            .map(|(i, p)| match i % 97 {
                40..=42 => Pose2::new(p.x, p.y, wrap_angle(p.theta + 0.6)),
                _ => *p,
            })
            .collect()
    }

    #[test]
    fn the_tail_keeps_a_few_gross_errors_from_widening_every_draw() {
        let truth = path(3000);
        let made = OdometryNoise::default();
        let (odometry, _) = replay_odometry(&truth, None, &made, 4);
        let estimates = with_gross_errors(&truth);
        let gaussian = learn_motion(&estimates, &odometry, &MotionLearnOptions::default()).unwrap();
        let robust = MotionLearnOptions {
            tail: Some(MotionTail::default()),
            ..MotionLearnOptions::default()
        };
        let tailed = learn_motion(&estimates, &odometry, &robust).unwrap();
        // The Gaussian fit widens alpha1 over three times to explain 3% of steps 0.6 rad off;
        // the tailed fit leaves them to the tail and stays within half of the noise that made
        // the odometry (alpha1 +50%: the wrong headings still bend the turns' fit).
        assert!(
            gaussian.motion.alpha1 > 3.0 * made.noise.alpha1,
            "{gaussian:?}"
        );
        let want = [0.01, 0.005, 0.01, 0.005];
        for (k, (got, want)) in tailed.alphas().iter().zip(want).enumerate() {
            assert!(
                (got / want - 1.0).abs() < 0.5,
                "alpha{}: {got} ({tailed:?})",
                k + 1
            );
        }
        assert!(tailed.motion.alpha1 < 0.5 * gaussian.motion.alpha1);
    }

    #[test]
    fn the_tailed_fit_recovers_noise_drawn_with_the_tail() {
        use rand::SeedableRng;
        let truth = path(3000);
        let tail = MotionTail::default();
        let noise = OdometryMotionModel {
            alpha1: 0.01,
            alpha2: 0.005,
            alpha3: 0.01,
            alpha4: 0.005,
            ..OdometryMotionModel::default()
        };
        // Odometry drawn from the filter's own sampler with the tail (no drift).
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut odometry = vec![truth[0]];
        for w in truth.windows(2) {
            let u = OdometryDelta::between(&w[0], &w[1]);
            let e = crate::steps::motion_normals(Some(&tail), &mut rng);
            let prev = odometry[odometry.len() - 1];
            odometry.push(noise.sample_with_normals(&u, &prev, e));
        }
        let options = MotionLearnOptions {
            tail: Some(tail),
            learn_scale: false,
            ..MotionLearnOptions::default()
        };
        let fit = learn_motion(&truth, &odometry, &options).unwrap();
        let want = [0.01, 0.005, 0.01, 0.005];
        for (k, (got, want)) in fit.alphas().iter().zip(want).enumerate() {
            assert!(
                (got / want - 1.0).abs() < 0.1,
                "alpha{}: {got} ({fit:?})",
                k + 1
            );
        }
    }
}
