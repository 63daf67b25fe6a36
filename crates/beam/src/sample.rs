//! Drawing readings from the beam model: [`BeamModel::sample`], [`BeamModel::sample_scan`].

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use sensor_models_maps::Pose2;
use sensor_models_raycast::{BeamSelection, RangeCaster, RangeScan, ScanGeometry};

use crate::density::BeamModel;

impl BeamModel {
    /// Draws one reading for expected range `z*`, exactly from the model: a component by its
    /// weight, then a hit from the Gaussian truncated to `[0, max_range)` (by rejection, which is
    /// exact), a short reading by inverting the truncated exponential's CDF on `[0, z*]` (0 when
    /// `z* = 0`, the limit of that distribution), `max_range` itself for a max-range failure, or
    /// a uniform reading on `[0, max_range)`.
    pub fn sample<R: Rng + ?Sized>(&self, z_star: f64, rng: &mut R) -> f64 {
        let p = self.params();
        let z_star = z_star.clamp(0.0, p.max_range);
        let u: f64 = rng.random();
        if u < p.z_hit {
            let normal =
                Normal::new(z_star, p.sigma_hit).unwrap_or_else(|_| unreachable!("sigma_hit > 0"));
            // The Gaussian keeps at least half its mass on [0, max_range] for z* inside it, so
            // rejection needs two tries on average at worst.
            loop {
                let z: f64 = normal.sample(rng);
                if (0.0..p.max_range).contains(&z) {
                    return z;
                }
            }
        }
        if u < p.z_hit + p.z_short {
            if z_star <= 0.0 {
                return 0.0;
            }
            let l = p.lambda_short;
            let v: f64 = rng.random();
            // F(z) = (1 - e^(-l z)) / (1 - e^(-l z*)); z = -ln(1 - v (1 - e^(-l z*))) / l.
            let mass = -(-l * z_star).exp_m1();
            let z = -(-v * mass).ln_1p() / l;
            return z.clamp(0.0, z_star);
        }
        if u < p.z_hit + p.z_short + p.z_max {
            return p.max_range;
        }
        rng.random_range(0.0..p.max_range)
    }

    /// A whole simulated scan from robot pose `pose`: the expected ranges from `caster`, then
    /// one draw per beam (people in front of walls are the short readings, failures the
    /// max-range ones, random returns the uniform ones). Readings at max range are written as
    /// the geometry's `range_max` so that they classify as max-range readings.
    pub fn sample_scan<R: Rng + ?Sized>(
        &self,
        caster: &dyn RangeCaster,
        geometry: &ScanGeometry,
        pose: &Pose2,
        rng: &mut R,
    ) -> RangeScan {
        let beams = BeamSelection::All.indices(geometry.beam_count());
        let mut expected = vec![0.0f32; beams.len()];
        caster.expected_scan(pose, geometry, &beams, &mut expected);
        let max = self.params().max_range;
        let ranges = expected
            .iter()
            .map(|&zs| {
                let z = self.sample(f64::from(zs), rng);
                if z >= max {
                    geometry.range_max() as f32
                } else {
                    z as f32
                }
            })
            .collect();
        RangeScan::new(geometry.clone(), ranges)
            .unwrap_or_else(|_| unreachable!("one reading per beam"))
    }
}
