//! Sampling with the landmark model: poses from one measurement (Table 6.5) and measurements
//! from a pose.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use sensor_models_maps::{Landmark, LandmarkMap, Pose2, wrap_angle};

use crate::model::{FeatureModel, Measurement};

impl FeatureModel {
    /// Table 6.5: a robot pose drawn from those consistent with measurement `z` of the known
    /// `landmark`: a uniform direction gamma from the landmark, a noisy range and bearing, the
    /// sensor at `m + r_hat (cos gamma, sin gamma)` facing `gamma + pi - phi_hat`, then the robot
    /// pose that carries the sensor there (a model's bias is taken off the measurement first).
    /// A noisy range that is not positive is drawn again (the book's listing would place the
    /// sensor on the wrong side), at most 64 times: for a measured range > 0 each draw is kept with probability above one half, so the bound is
    /// never met in practice; for a measured range <= 0 (no sensor reports one; the CLI refuses
    /// it) the work stays bounded and the sensor lands next to the landmark.
    pub fn sample_pose<R: Rng + ?Sized>(
        &self,
        z: &Measurement,
        landmark: &Landmark,
        rng: &mut R,
    ) -> Pose2 {
        let p = self.params();
        let range_noise =
            Normal::new(0.0, p.sigma_range).unwrap_or_else(|_| unreachable!("sigma > 0"));
        let bearing_noise =
            Normal::new(0.0, p.sigma_bearing).unwrap_or_else(|_| unreachable!("sigma > 0"));
        let gamma: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let mut r_hat = -1.0;
        for _ in 0..64 {
            r_hat = z.range - self.bias()[0] + range_noise.sample(rng);
            if r_hat > 0.0 {
                break;
            }
        }
        let r_hat = r_hat.max(f64::MIN_POSITIVE);
        let phi_hat = z.bearing - self.bias()[1] + bearing_noise.sample(rng);
        let sensor = Pose2::new(
            landmark.x + r_hat * gamma.cos(),
            landmark.y + r_hat * gamma.sin(),
            wrap_angle(gamma + std::f64::consts::PI - phi_hat),
        );
        (sensor * self.sensor_pose().inverse()).wrapped()
    }

    /// Measurements of every landmark within `max_range` and within `field_of_view` (radians,
    /// centred on the sensor's heading) of robot pose `pose`, each with Gaussian noise of the
    /// model's sigmas; returned with the landmark ids (the true correspondences). Occlusion is
    /// not checked: see [`FeatureModel::sample_visible_measurements`].
    pub fn sample_measurements<R: Rng + ?Sized>(
        &self,
        map: &LandmarkMap,
        pose: &Pose2,
        field_of_view: f64,
        max_range: f64,
        rng: &mut R,
    ) -> Vec<(u32, Measurement)> {
        self.sample_visible_measurements(map, pose, field_of_view, max_range, |_, _| true, rng)
    }

    /// As [`FeatureModel::sample_measurements`], keeping only the landmarks for which
    /// `visible(sensor_pose_in_world, landmark)` holds (a line-of-sight test against a map, for
    /// instance with a ray caster).
    pub fn sample_visible_measurements<R: Rng + ?Sized>(
        &self,
        map: &LandmarkMap,
        pose: &Pose2,
        field_of_view: f64,
        max_range: f64,
        visible: impl Fn(&Pose2, &Landmark) -> bool,
        rng: &mut R,
    ) -> Vec<(u32, Measurement)> {
        let sensor = pose.compose(&self.sensor_pose());
        let p = self.params();
        let noise = [p.sigma_range, p.sigma_bearing, p.sigma_signature]
            .map(|s| Normal::new(0.0, s).unwrap_or_else(|_| unreachable!("sigma > 0")));
        map.iter()
            .filter_map(|l| {
                let e = self.expected(pose, l);
                let in_view = e.range <= max_range && e.bearing.abs() <= field_of_view / 2.0;
                (in_view && visible(&sensor, l)).then(|| {
                    let z = Measurement {
                        range: (e.range + noise[0].sample(rng)).max(0.0),
                        bearing: wrap_angle(e.bearing + noise[1].sample(rng)),
                        signature: e.signature + noise[2].sample(rng),
                    };
                    (l.id, z)
                })
            })
            .collect()
    }
}
