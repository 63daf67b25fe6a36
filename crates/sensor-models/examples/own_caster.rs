//! Implement your own range caster and hand it to the beam model.
//!
//! A caster needs two things: the shared [`CastGrid`] (obstacle bytes, geometry, max range) and
//! `cast_ray`, the range of one ray given in grid cells. Everything else (world poses, whole
//! scans, particle clouds, parallel batches) the `RangeCaster` trait provides. This one marches
//! in fixed steps of a quarter cell: simple, and within a quarter cell of the exact traversal
//! except where a ray clips a corner.
//!
//! `cargo run --release -p sensor-models --example own_caster`

use sensor_models::beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
use sensor_models::core::{BeamSelection, Pose2, ScanLayout, ScanModel};
use sensor_models::maps::office;
use sensor_models::raycast::{
    CastGrid, CasterOptions, ExactCaster, GridRay, RangeCaster, ScanGeometry, UnknownCells,
};

/// Marches along the ray in steps of a quarter cell until it enters an obstacle.
pub struct FixedStepCaster {
    grid: CastGrid,
}

impl FixedStepCaster {
    /// The caster over a map, for rays of at most `max_range` metres.
    ///
    /// # Errors
    /// A `max_range` out of range.
    pub fn new(
        map: &sensor_models::maps::OccupancyGrid,
        max_range: f64,
    ) -> Result<Self, sensor_models::raycast::RaycastError> {
        Ok(Self {
            grid: CastGrid::new(map, max_range, UnknownCells::Free)?,
        })
    }
}

impl RangeCaster for FixedStepCaster {
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    fn cast_ray(&self, ray: &GridRay) -> f32 {
        let limit = self.grid.max_range_cells();
        let step = 0.25;
        let mut t = 0.0;
        while t < limit {
            if self
                .grid
                .is_obstacle_at(ray.u + t * ray.cos, ray.v + t * ray.sin)
            {
                return (t * self.grid.geometry().resolution()) as f32;
            }
            t += step;
        }
        self.grid.max_range()
    }

    fn name(&self) -> &'static str {
        "fixed-step"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.geometry().len()
    }
}

/// The largest difference (metres) between this caster and the exact one over a full scan at
/// `pose`, and the beam model's log-likelihood of a scan under each.
pub fn compare(pose: Pose2) -> (f32, f64, f64) {
    let map = office();
    let ours = FixedStepCaster::new(&map.grid, 10.0).expect("valid range");
    let exact = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).expect("valid range");
    let geometry = ScanGeometry::new(ScanLayout::full_circle(360, 10.0)).expect("valid");
    let beams = BeamSelection::All.indices(360);
    let (mut a, mut b) = (vec![0.0; 360], vec![0.0; 360]);
    ours.expected_scan(&pose, &geometry, &beams, &mut a);
    exact.expected_scan(&pose, &geometry, &beams, &mut b);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    // The scan the exact caster predicts, scored by the beam model over each caster.
    let scan = sensor_models::core::RangeScan::new(geometry, b).expect("one reading per beam");
    let model = BeamModel::new(BeamParams::default()).expect("valid");
    let over_ours = BeamScanModel::new(BeamScorer::new(model, Evaluation::Exact), &ours);
    let over_exact = BeamScanModel::new(BeamScorer::new(model, Evaluation::Exact), &exact);
    (
        worst,
        over_ours.scan_log_likelihood(&scan, &beams, &pose),
        over_exact.scan_log_likelihood(&scan, &beams, &pose),
    )
}

#[allow(dead_code)]
fn main() {
    let pose = Pose2::new(6.5, 7.5, 0.3);
    let (worst, ours, exact) = compare(pose);
    println!("largest difference from the exact traversal: {worst:.3} m");
    println!("beam model log-likelihood: {ours:.1} over ours, {exact:.1} over the exact caster");
}
