//! A caster that answers from expected ranges cast once: `evaluate` scores each held-out scan
//! at the same poses with default and learned beam parameters, and the ranges do not depend on
//! the parameters.

use std::collections::HashMap;

use sensor_models::maps::Pose2;
use sensor_models::raycast::{CastGrid, GridRay, RangeCaster, ScanGeometry};

/// The expected ranges of `inner` for one scan's geometry and beams at a set of poses, cast once;
/// any other question goes to `inner`.
pub struct CachedCaster<'a> {
    inner: &'a dyn RangeCaster,
    geometry: ScanGeometry,
    /// Position of each beam of the scan in the cached rows (usize::MAX: not cached).
    position: Vec<usize>,
    beams: usize,
    rows: HashMap<[u64; 3], usize>,
    ranges: Vec<f32>,
}

fn key(p: &Pose2) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.theta.to_bits()]
}

impl<'a> CachedCaster<'a> {
    /// Casts `beams` of `geometry` from each of `poses` with `inner`.
    pub fn new(
        inner: &'a dyn RangeCaster,
        geometry: &ScanGeometry,
        beams: &[usize],
        poses: &[Pose2],
    ) -> Self {
        let mut ranges = vec![0.0f32; poses.len() * beams.len()];
        inner.expected_scans(poses, geometry, beams, &mut ranges);
        let mut position = vec![usize::MAX; geometry.beam_count()];
        for (i, &k) in beams.iter().enumerate() {
            position[k] = i;
        }
        let rows = poses.iter().enumerate().map(|(i, p)| (key(p), i)).collect();
        Self {
            inner,
            geometry: geometry.clone(),
            position,
            beams: beams.len(),
            rows,
            ranges,
        }
    }
}

impl RangeCaster for CachedCaster<'_> {
    fn cast_grid(&self) -> &CastGrid {
        self.inner.cast_grid()
    }

    fn cast_ray(&self, ray: &GridRay) -> f32 {
        self.inner.cast_ray(ray)
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes() + self.ranges.len() * 4
    }

    fn expected_scan(&self, robot: &Pose2, scan: &ScanGeometry, beams: &[usize], out: &mut [f32]) {
        let cached = (scan == &self.geometry)
            .then(|| self.rows.get(&key(robot)))
            .flatten()
            .filter(|_| {
                beams
                    .iter()
                    .all(|&k| self.position.get(k).is_some_and(|&p| p != usize::MAX))
            });
        match cached {
            Some(&row) => {
                let base = row * self.beams;
                for (o, &k) in out.iter_mut().zip(beams) {
                    *o = self.ranges[base + self.position[k]];
                }
            }
            None => self.inner.expected_scan(robot, scan, beams, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sensor_models::maps::office;
    use sensor_models::raycast::{CasterKind, CasterOptions, ScanLayout, build_caster};

    #[test]
    fn cached_answers_equal_the_casters_and_others_fall_through() {
        let map = office();
        let inner =
            build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
        let geometry = ScanGeometry::new(ScanLayout::full_circle(36, 10.0)).unwrap();
        let beams: Vec<usize> = (0..36).step_by(2).collect();
        let poses = [Pose2::new(6.5, 7.5, 0.1), Pose2::new(6.9, 7.2, -0.4)];
        let cached = CachedCaster::new(inner.as_ref(), &geometry, &beams, &poses);
        let subset = [2usize, 10, 30];
        let other = Pose2::new(3.0, 7.0, 1.0);
        for pose in poses.iter().chain([&other]) {
            for beams in [&beams[..], &subset[..], &[1usize, 2][..]] {
                let mut a = vec![0.0f32; beams.len()];
                let mut b = vec![0.0f32; beams.len()];
                cached.expected_scan(pose, &geometry, beams, &mut a);
                inner.expected_scan(pose, &geometry, beams, &mut b);
                assert_eq!(a, b, "{pose:?} {beams:?}");
            }
        }
    }
}
