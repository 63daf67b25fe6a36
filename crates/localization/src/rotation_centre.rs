//! Where a logged path turns: the sensor's offset ahead of the robot's rotation centre, learned
//! from the logged poses themselves ([`estimate_rotation_centre`]).
//!
//! Logs with corrected poses give the pose of the **laser**; a differential-drive robot turns
//! about the midpoint of its wheels. When the laser sits a distance `d` ahead of that point,
//! every turn on the spot moves the logged pose sideways by `2 d sin(dtheta / 2)`, and odometry
//! derived from the logged poses then reports a few centimetres of sideways travel on each turn:
//! Table 5.6 reads that as a turn toward the side (rot1 near +-pi/2), a drive, and a turn back,
//! and its translation noise from rotation (`alpha4 (rot1^2 + rot2^2)`) throws particles up to a
//! metre for a turn that moved the wheels nowhere. The offset the log declares can be wrong: the
//! Intel lab log says 0 and turns about a point 8.5 cm behind its laser.
//!
//! The model: the logged point is `p = c + d (cos theta, sin theta)` with `c` the rotation
//! centre. Between two poses the centre of a differential drive moves along a circular arc, whose
//! chord points along the mean heading `m = theta_0 + dtheta / 2`; the logged point's
//! displacement, in the frame of `m`, then has the sideways component exactly
//! `d (h(theta_1) - h(theta_0)) . h_perp(m) = 2 d sin(dtheta / 2)`. The least-squares `d` over
//! all steps is `sum(lateral_i g_i) / sum(g_i^2)` with `g_i = 2 sin(dtheta_i / 2)`: steps without
//! turning carry no information and weigh nothing. What the arc does not explain (a turn, then a
//! straight drive between sparse scans; the SLAM correction's own jitter) is the residual, and
//! gives the estimate's standard error.

use sensor_models_core::{Pose2, wrap_angle};

/// The result of [`estimate_rotation_centre`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationCentreEstimate {
    /// The logged point's distance ahead of the rotation centre, metres (negative: behind it):
    /// CARMEN's `robot_frontlaser_offset` when the logged poses are the laser's.
    pub offset: f64,
    /// The least-squares standard error of `offset`, metres (residuals taken as independent).
    pub standard_error: f64,
    /// Steps (pairs of consecutive poses) used.
    pub steps: usize,
    /// RMS sideways displacement per step before the offset is taken out, metres.
    pub lateral_rms_before: f64,
    /// RMS sideways displacement per step the arc model leaves unexplained, metres.
    pub lateral_rms_after: f64,
}

/// Steps whose turns sum (as `sum g_i^2`) to less than this carry no information on the offset.
const MIN_TURNING: f64 = 1e-6;

/// The logged point's offset ahead of the rotation centre, from the sideways motion of
/// consecutive logged `poses` (module docs: least squares on the arc model). `None` when the
/// path (fewer than two poses, or no turn) says nothing about it.
///
/// ```
/// use sensor_models_core::Pose2;
/// use sensor_models_localization::estimate_rotation_centre;
/// // A laser 0.1 m ahead of the axle while the robot turns on the spot at (1, 2).
/// let poses: Vec<Pose2> = (0..10)
///     .map(|i| {
///         let theta = 0.3 * i as f64;
///         Pose2::new(1.0 + 0.1 * theta.cos(), 2.0 + 0.1 * theta.sin(), theta)
///     })
///     .collect();
/// let e = estimate_rotation_centre(&poses).unwrap();
/// assert!((e.offset - 0.1).abs() < 1e-12);
/// ```
pub fn estimate_rotation_centre(poses: &[Pose2]) -> Option<RotationCentreEstimate> {
    let steps: Vec<(f64, f64)> = poses
        .windows(2)
        .map(|w| {
            let turn = wrap_angle(w[1].theta - w[0].theta);
            let mean_heading = w[0].theta + 0.5 * turn;
            let (dx, dy) = (w[1].x - w[0].x, w[1].y - w[0].y);
            let lateral = -mean_heading.sin() * dx + mean_heading.cos() * dy;
            (lateral, 2.0 * (0.5 * turn).sin())
        })
        .filter(|(lateral, g)| lateral.is_finite() && g.is_finite())
        .collect();
    let turning: f64 = steps.iter().map(|(_, g)| g * g).sum();
    if steps.len() < 2 || turning < MIN_TURNING {
        return None;
    }
    let offset = steps.iter().map(|(l, g)| l * g).sum::<f64>() / turning;
    let n = steps.len() as f64;
    let before = steps.iter().map(|(l, _)| l * l).sum::<f64>();
    let after = steps
        .iter()
        .map(|(l, g)| (l - offset * g).powi(2))
        .sum::<f64>();
    let residual_variance = after / (n - 1.0);
    Some(RotationCentreEstimate {
        offset,
        standard_error: (residual_variance / turning).sqrt(),
        steps: steps.len(),
        lateral_rms_before: (before / n).sqrt(),
        lateral_rms_after: (after / n).sqrt(),
    })
}
