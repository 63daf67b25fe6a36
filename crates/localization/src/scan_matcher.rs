//! The scan against the map, without the filter: how many beams agree with the map at a pose
//! ([`ScanMatcher::agreement`]), and where on the whole map the scan fits best
//! ([`ScanMatcher::search`]). The first tells the filter when it is lost
//! ([`Reliability`](crate::Reliability)), the second where to look again
//! ([`Relocalization`](crate::Relocalization)).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use sensor_models_core::{InvalidValue, Pose2, RangeScan, Reading, wrap_angle};
use sensor_models_maps::{CellState, DistanceField, DistanceOptions, GridGeometry, OccupancyGrid};

/// How the matcher is built and searches.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct MatcherSettings {
    /// A beam agrees with the map when its endpoint lies within this many metres of an
    /// occupied cell (0.25 m: a little over the fields' `sigma_hit`).
    pub agreement_tolerance: f64,
    /// The search's lattice of positions: one every this many metres over the free cells (0.2).
    pub step: f64,
    /// The search's headings per turn (128: 2.8 degrees apart).
    pub headings: usize,
    /// The search scores a beam `exp(-d^2 / 2 blur^2)` for its endpoint `d` metres from the
    /// nearest obstacle, wide enough for the lattice's half step and half heading (0.3 m).
    pub blur: f64,
    /// Beams longer than this are left out of the search, whose heading step moves their
    /// endpoints too far (12 m).
    pub search_range: f64,
    /// Poses the search returns, each at least `separation` from every better one (40).
    pub candidates: usize,
    /// Metres (0.5) and radians (0.3) within which two candidates are the same place.
    pub separation: (f64, f64),
}

impl Default for MatcherSettings {
    fn default() -> Self {
        Self {
            agreement_tolerance: 0.1,
            step: 0.2,
            headings: 128,
            blur: 0.3,
            search_range: 12.0,
            candidates: 40,
            separation: (0.5, 0.3),
        }
    }
}

sensor_models_core::option_setters!(MatcherSettings {
    with_agreement_tolerance => agreement_tolerance: f64,
    with_step => step: f64,
    with_headings => headings: usize,
    with_blur => blur: f64,
    with_search_range => search_range: f64,
    with_candidates => candidates: usize,
    with_separation => separation: (f64, f64),
});

impl MatcherSettings {
    /// Checks every setting.
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        for (name, v) in [
            ("agreement_tolerance", self.agreement_tolerance),
            ("step", self.step),
            ("blur", self.blur),
            ("search_range", self.search_range),
            ("separation", self.separation.0),
            ("separation", self.separation.1),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidValue::new(name, v, "must be finite and > 0"));
            }
        }
        if !(4..=4096).contains(&self.headings) {
            return Err(InvalidValue::new(
                "headings",
                self.headings,
                "must be in 4..=4096",
            ));
        }
        if !(1..=10_000).contains(&self.candidates) {
            return Err(InvalidValue::new(
                "candidates",
                self.candidates,
                "must be in 1..=10000",
            ));
        }
        Ok(())
    }
}

/// A pose the search found and its score: the sum over the searched beams of
/// `exp(-d^2 / 2 blur^2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The pose (the robot's, the scan's mount applied).
    pub pose: Pose2,
    /// Its score.
    pub score: f64,
}

/// A map prepared for matching scans against it: its exact distance field, a blurred score
/// per cell, and the lattice of free positions the search visits.
///
/// ```
/// use sensor_models_core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
/// use sensor_models_localization::{MatcherSettings, ScanMatcher};
/// use sensor_models_maps::office;
/// use sensor_models_raycast::{CasterOptions, ExactCaster, RangeCaster};
///
/// let office = office();
/// let matcher = ScanMatcher::new(&office.grid, MatcherSettings::default()).unwrap();
/// let caster = ExactCaster::new(&office.grid, 10.0, CasterOptions::default()).unwrap();
/// let geometry = ScanGeometry::new(ScanLayout::full_circle(90, 10.0)).unwrap();
/// let truth = Pose2::new(6.5, 7.5, 0.3);
/// let ranges: Vec<f32> = (0..90).map(|k| caster.cast(&geometry.beam_ray(&truth, k))).collect();
/// let scan = RangeScan::new(geometry, ranges).unwrap();
/// let beams: Vec<usize> = (0..90).collect();
/// assert!(matcher.agreement(&scan, &beams, &truth) > 0.95);
/// let best = matcher.search(&scan, &beams)[0].pose;
/// assert!(best.distance(&truth) < 0.3);
/// ```
#[derive(Clone, Debug)]
pub struct ScanMatcher {
    settings: MatcherSettings,
    geometry: GridGeometry,
    field: DistanceField,
    blurred: Vec<f32>,
    lattice: Vec<[f32; 2]>,
    free_area: f64,
}

/// Beams the search's first pass scores every lattice pose by.
const COARSE_BEAMS: usize = 20;
/// Poses of the first pass, per candidate, that the second scores by every beam.
const COARSE_POOL: usize = 200;

/// A scan's endpoints in the robot frame, metres: the valid readings among the beams.
fn endpoints(scan: &RangeScan, beams: &[usize], limit: f64) -> Vec<[f64; 2]> {
    let g = scan.geometry();
    beams
        .iter()
        .filter_map(|&k| match scan.reading(k) {
            Reading::Valid(z) if f64::from(z) <= limit => {
                Some(g.endpoint_in_robot(k, f64::from(z)))
            }
            _ => None,
        })
        .collect()
}

impl ScanMatcher {
    /// Prepares `grid`.
    ///
    /// # Errors
    /// A bad setting, or a map with no free cell.
    pub fn new(grid: &OccupancyGrid, settings: MatcherSettings) -> Result<Self, InvalidValue> {
        settings.validate()?;
        let geometry = *grid.geometry();
        let cap = 4.0 * settings.blur.max(settings.agreement_tolerance);
        let field = DistanceField::with_options(
            grid,
            DistanceOptions::default()
                .with_cap(Some(cap))
                .with_unknown_is_occupied(false),
        );
        let two_s2 = 2.0 * (settings.blur * settings.blur) as f32;
        let blurred = field
            .distances()
            .iter()
            .map(|d| (-d * d / two_s2).exp())
            .collect();
        let every = (settings.step / geometry.resolution()).round().max(1.0) as usize;
        let mut lattice = Vec::new();
        let mut free = 0usize;
        for row in 0..geometry.height() {
            for col in 0..geometry.width() {
                if grid.state(col, row) != CellState::Free {
                    continue;
                }
                free += 1;
                if row % every == 0 && col % every == 0 {
                    lattice.push([col as f32 + 0.5, row as f32 + 0.5]);
                }
            }
        }
        if lattice.is_empty() {
            return Err(InvalidValue::new(
                "map",
                "no free cell",
                "a scan matcher needs free space to search",
            ));
        }
        let r = geometry.resolution();
        Ok(Self {
            settings,
            geometry,
            field,
            blurred,
            lattice,
            free_area: free as f64 * r * r,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MatcherSettings {
        &self.settings
    }

    /// Square metres of free space (the kidnapped robot's prior is uniform over it).
    pub fn free_area(&self) -> f64 {
        self.free_area
    }

    /// Positions the search visits per heading.
    pub fn lattice_len(&self) -> usize {
        self.lattice.len()
    }

    /// The share of the valid readings among `beams` whose endpoint at `pose` lies within
    /// `agreement_tolerance` of an occupied cell (off the map disagrees; no valid reading: 0).
    /// Max-range and invalid readings say nothing about where the robot is and are left out.
    pub fn agreement(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
        let points = endpoints(scan, beams, f64::INFINITY);
        if points.is_empty() {
            return 0.0;
        }
        let tolerance = self.settings.agreement_tolerance as f32;
        let agree = points
            .iter()
            .filter(|p| {
                let [x, y] = pose.transform_point(**p);
                self.field.at_world(x, y).is_some_and(|d| d <= tolerance)
            })
            .count();
        agree as f64 / points.len() as f64
    }

    /// The blurred score of `scan` at `pose` (what the search maximises; off-map endpoints
    /// score 0).
    pub fn score(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
        let points = endpoints(scan, beams, self.settings.search_range);
        self.score_points(&points, pose)
    }

    fn score_points(&self, points: &[[f64; 2]], pose: &Pose2) -> f64 {
        points
            .iter()
            .map(|p| {
                let [x, y] = pose.transform_point(*p);
                self.geometry
                    .world_to_index(x, y)
                    .map_or(0.0, |i| f64::from(self.blurred[i]))
            })
            .sum()
    }

    /// The poses on the whole map where `scan` fits best, best first: every lattice position
    /// at every heading scored by the blurred field, the best `candidates` kept apart by
    /// `separation`, each then climbed to the best pose nearby. Empty when the scan has no
    /// valid reading within `search_range`.
    pub fn search(&self, scan: &RangeScan, beams: &[usize]) -> Vec<Candidate> {
        let points = endpoints(scan, beams, self.settings.search_range);
        if points.is_empty() {
            return Vec::new();
        }
        let pool = self.lattice_scores(&points);
        let kept = self.separate(pool);
        let mut climbed: Vec<Candidate> =
            kept.into_iter().map(|c| self.climb(&points, c)).collect();
        climbed.sort_by(|a, b| b.score.total_cmp(&a.score));
        climbed
    }

    /// The best lattice poses, best first: every lattice pose scored by a subset of at most
    /// `COARSE_BEAMS` of the beams, the best `COARSE_POOL` times the candidates of those scored
    /// again by every beam, and of those a pool fifty times the candidates kept for the
    /// separation to choose from.
    fn lattice_scores(&self, points: &[[f64; 2]]) -> Vec<Candidate> {
        let stride = points.len().div_ceil(COARSE_BEAMS).max(1);
        let subset: Vec<[f64; 2]> = points.iter().step_by(stride).copied().collect();
        let mut coarse = self.best_on_lattice(&subset, self.settings.candidates * COARSE_POOL);
        for c in &mut coarse {
            c.score = self.score_points(points, &c.pose);
        }
        coarse.sort_by(|a, b| b.score.total_cmp(&a.score));
        coarse.truncate(self.settings.candidates * 50);
        coarse
    }

    /// The `pool` best lattice poses by the blurred score of `points`.
    fn best_on_lattice(&self, points: &[[f64; 2]], pool: usize) -> Vec<Candidate> {
        let (w, h) = (self.geometry.width() as f32, self.geometry.height() as f32);
        let width = self.geometry.width();
        let inv = 1.0 / self.geometry.resolution();
        let yaw = self.geometry.origin().theta;
        let mut heap: BinaryHeap<Scored> = BinaryHeap::with_capacity(pool + 1);
        let mut offsets: Vec<[f32; 2]> = Vec::with_capacity(points.len());
        for h_index in 0..self.settings.headings {
            let heading = h_index as f64 * std::f64::consts::TAU / self.settings.headings as f64;
            let (s, c) = heading.sin_cos();
            offsets.clear();
            offsets.extend(points.iter().map(|[x, y]| {
                [
                    ((c * x - s * y) * inv) as f32,
                    ((s * x + c * y) * inv) as f32,
                ]
            }));
            for (l, [u, v]) in self.lattice.iter().enumerate() {
                let mut score = 0.0f32;
                for [du, dv] in &offsets {
                    let (cu, cv) = (u + du, v + dv);
                    if cu >= 0.0 && cv >= 0.0 && cu < w && cv < h {
                        score += self.blurred[cv as usize * width + cu as usize];
                    }
                }
                if heap.len() < pool || heap.peek().is_some_and(|m| score > m.score) {
                    heap.push(Scored {
                        score,
                        lattice: l as u32,
                        heading: h_index as u32,
                    });
                    if heap.len() > pool {
                        heap.pop();
                    }
                }
            }
        }
        heap.into_iter()
            .map(|s| {
                let [u, v] = self.lattice[s.lattice as usize];
                let [x, y] = self.geometry.grid_to_world(f64::from(u), f64::from(v));
                let heading =
                    f64::from(s.heading) * std::f64::consts::TAU / self.settings.headings as f64;
                Candidate {
                    pose: Pose2::new(x, y, wrap_angle(heading + yaw)),
                    score: f64::from(s.score),
                }
            })
            .collect()
    }

    /// The pool's best, each kept only when no better kept one is within `separation`.
    fn separate(&self, pool: Vec<Candidate>) -> Vec<Candidate> {
        let (metres, radians) = self.settings.separation;
        let mut kept: Vec<Candidate> = Vec::with_capacity(self.settings.candidates);
        for c in pool {
            if kept.len() == self.settings.candidates {
                break;
            }
            let near = kept.iter().any(|k| {
                k.pose.distance(&c.pose) < metres
                    && wrap_angle(k.pose.theta - c.pose.theta).abs() < radians
            });
            if !near {
                kept.push(c);
            }
        }
        kept
    }

    /// Coordinate ascent on the blurred score from `start`, with steps from half the lattice's
    /// down to an eighth.
    fn climb(&self, points: &[[f64; 2]], start: Candidate) -> Candidate {
        let mut best = start;
        best.score = self.score_points(points, &best.pose);
        let mut step = (
            self.settings.step / 2.0,
            std::f64::consts::PI / self.settings.headings as f64,
        );
        for _ in 0..3 {
            loop {
                let p = best.pose;
                let moves = [
                    (step.0, 0.0, 0.0),
                    (-step.0, 0.0, 0.0),
                    (0.0, step.0, 0.0),
                    (0.0, -step.0, 0.0),
                    (0.0, 0.0, step.1),
                    (0.0, 0.0, -step.1),
                ];
                let improved = moves
                    .iter()
                    .map(|(dx, dy, dt)| {
                        let pose = Pose2::new(p.x + dx, p.y + dy, wrap_angle(p.theta + dt));
                        Candidate {
                            pose,
                            score: self.score_points(points, &pose),
                        }
                    })
                    .max_by(|a, b| a.score.total_cmp(&b.score))
                    .filter(|c| c.score > best.score);
                match improved {
                    Some(c) => best = c,
                    None => break,
                }
            }
            step = (step.0 / 2.0, step.1 / 2.0);
        }
        best
    }
}

/// A lattice pose in the search's heap, ordered so that the heap's top is the worst kept.
#[derive(Clone, Copy, Debug)]
struct Scored {
    score: f32,
    lattice: u32,
    heading: u32,
}

impl PartialEq for Scored {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Scored {}

impl PartialOrd for Scored {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Scored {
    fn cmp(&self, other: &Self) -> Ordering {
        other.score.total_cmp(&self.score)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sensor_models_core::{ScanGeometry, ScanLayout};
    use sensor_models_maps::office;
    use sensor_models_raycast::{CasterOptions, ExactCaster, RangeCaster};

    fn scan_at(grid: &OccupancyGrid, pose: &Pose2) -> RangeScan {
        let caster = ExactCaster::new(grid, 10.0, CasterOptions::default()).unwrap();
        let geometry = ScanGeometry::new(ScanLayout::full_circle(120, 10.0)).unwrap();
        let ranges = (0..120)
            .map(|k| caster.cast(&geometry.beam_ray(pose, k)))
            .collect();
        RangeScan::new(geometry, ranges).unwrap()
    }

    #[test]
    fn the_lattice_score_is_the_blurred_score_at_the_lattice_pose() {
        let office = office();
        let matcher = ScanMatcher::new(&office.grid, MatcherSettings::default()).unwrap();
        let scan = scan_at(&office.grid, &Pose2::new(6.5, 7.5, 0.3));
        let beams: Vec<usize> = (0..120).collect();
        let points = endpoints(&scan, &beams, matcher.settings.search_range);
        // The search's f32 inner loop against the f64 score of the same pose.
        for c in matcher.best_on_lattice(&points, 50).iter() {
            let direct = matcher.score_points(&points, &c.pose);
            assert!(
                (direct - c.score).abs() < 1e-3 * points.len() as f64,
                "{c:?} {direct}"
            );
        }
    }

    #[test]
    fn the_search_finds_the_pose_a_scan_was_taken_at_all_over_the_office() {
        let office = office();
        let matcher = ScanMatcher::new(&office.grid, MatcherSettings::default()).unwrap();
        let beams: Vec<usize> = (0..120).collect();
        for truth in [
            Pose2::new(6.5, 7.5, 0.3),
            Pose2::new(3.1, 2.2, -2.0),
            Pose2::new(15.3, 4.6, 1.2),
        ] {
            let scan = scan_at(&office.grid, &truth);
            let found = matcher.search(&scan, &beams);
            assert!(!found.is_empty() && found.len() <= 40);
            let near = found.iter().take(5).any(|c| {
                c.pose.distance(&truth) < 0.15
                    && wrap_angle(c.pose.theta - truth.theta).abs() < 0.05
            });
            assert!(near, "{truth:?}: {:?}", &found[..3]);
            for pair in found.windows(2) {
                assert!(pair[0].score >= pair[1].score);
            }
        }
    }

    #[test]
    fn agreement_is_high_at_the_truth_and_low_elsewhere() {
        let office = office();
        let matcher = ScanMatcher::new(&office.grid, MatcherSettings::default()).unwrap();
        let truth = Pose2::new(6.5, 7.5, 0.3);
        let scan = scan_at(&office.grid, &truth);
        let beams: Vec<usize> = (0..120).collect();
        assert!(matcher.agreement(&scan, &beams, &truth) > 0.97);
        let off = Pose2::new(6.5 + 1.0, 7.5, 0.3 + 0.4);
        assert!(matcher.agreement(&scan, &beams, &off) < 0.5);
        let none = RangeScan::new(scan.geometry().clone(), vec![f32::NAN; 120]).unwrap();
        assert_eq!(matcher.agreement(&none, &beams, &truth), 0.0);
        assert!(matcher.search(&none, &beams).is_empty());
    }

    #[test]
    fn bad_settings_are_refused() {
        let office = office();
        for bad in [
            MatcherSettings {
                step: 0.0,
                ..MatcherSettings::default()
            },
            MatcherSettings {
                headings: 2,
                ..MatcherSettings::default()
            },
            MatcherSettings {
                blur: f64::NAN,
                ..MatcherSettings::default()
            },
        ] {
            assert!(ScanMatcher::new(&office.grid, bad).is_err());
        }
    }
}
