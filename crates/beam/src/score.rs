//! The scan log-likelihood of the beam model: [`BeamScorer`].

use sensor_models_core::{
    PreparedScan, RangeScan, Reading, ScanGeometry, ScanModel, assert_beams_in_scan,
    assert_one_output_per_pose,
};
use sensor_models_maps::Pose2;
use sensor_models_raycast::RangeCaster;

use crate::density::BeamModel;
use crate::table::BeamTable;

/// How a beam's ln p is computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Evaluation {
    /// The exact density (an erfc and two exp per beam).
    Exact,
    /// The precomputed (z*, z) table ([`BeamTable`]), one read per beam.
    #[default]
    Table,
}

/// Scores scans with the beam model against expected ranges from any caster.
///
/// For each selected beam: invalid readings (NaN, below range_min) are skipped; a max-range
/// reading (REP 117's "no return", or a reading at or beyond the model's max_range) adds
/// `ln z_max`; any other reading adds `ln p(z | z*)`, with `z*` from the caster. The sum is in f64.
///
/// ```
/// use sensor_models_beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
/// use sensor_models_maps::{office, Pose2};
/// use sensor_models_raycast::{CasterOptions, ExactCaster, RangeScan, ScanGeometry, ScanLayout};
/// let map = office();
/// let caster = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
/// let scorer = BeamScorer::new(BeamModel::new(BeamParams::default()).unwrap(), Evaluation::Exact);
/// let geometry = ScanGeometry::new(ScanLayout { angle_min: std::f64::consts::FRAC_PI_2, angle_increment: 0.1, beam_count: 1, range_min: 0.05, range_max: 10.0, sensor_pose: Pose2::IDENTITY }).unwrap();
/// let scan = RangeScan::new(geometry, vec![0.825]).unwrap(); // the corridor wall, 0.825 m left
/// let here = scorer.scan_log_likelihood(&caster, &scan, &[0], &Pose2::new(6.5, 7.5, 0.0));
/// let off = scorer.scan_log_likelihood(&caster, &scan, &[0], &Pose2::new(6.5, 7.2, 0.0));
/// assert!(here > off);
/// ```
#[derive(Clone, Debug)]
pub struct BeamScorer {
    model: BeamModel,
    table: Option<BeamTable>,
    log_z_max: f64,
}

impl BeamScorer {
    /// A scorer; [`Evaluation::Table`] builds the table at a quarter of sigma_hit (coarsened for
    /// very long ranges, see [`BeamTable::new`]).
    pub fn new(model: BeamModel, evaluation: Evaluation) -> Self {
        let table = (evaluation == Evaluation::Table)
            .then(|| BeamTable::new(&model, model.params().sigma_hit / 4.0));
        let log_z_max = model.params().z_max.ln();
        Self {
            model,
            table,
            log_z_max,
        }
    }

    /// The model.
    pub fn model(&self) -> &BeamModel {
        &self.model
    }

    /// The table, when scoring by table.
    pub fn table(&self) -> Option<&BeamTable> {
        self.table.as_ref()
    }

    /// ln p of one reading given its expected range (the scorer's evaluation).
    #[inline]
    pub fn log_p(&self, reading: Reading, z_star: f32) -> Option<f64> {
        let max = self.model.params().max_range;
        match reading {
            Reading::Invalid => None,
            Reading::MaxRange => Some(self.log_z_max),
            Reading::Valid(z) if Reading::reaches(z, max) => Some(self.log_z_max),
            Reading::Valid(z) => Some(match &self.table {
                Some(t) => f64::from(t.log_p(z, z_star)),
                None => self.model.log_density(f64::from(z), f64::from(z_star)),
            }),
        }
    }

    /// Prepares beams `beams` of `scan` for scoring at many poses against `caster`: the
    /// readings classified once, invalid ones dropped (Beluga's shape: prepare once per scan,
    /// then a cheap call per pose).
    ///
    /// # Panics
    /// If a beam index is not a beam of the scan.
    pub fn prepare_scan<'a, C: RangeCaster + ?Sized>(
        &'a self,
        caster: &'a C,
        scan: &RangeScan,
        beams: &[usize],
    ) -> BeamScan<'a, C> {
        assert_beams_in_scan(scan, beams);
        let (beams, readings) = beams
            .iter()
            .filter_map(|&k| {
                let r = scan.reading(k);
                (r != Reading::Invalid).then_some((k, r))
            })
            .unzip();
        BeamScan {
            scorer: self,
            caster,
            geometry: scan.geometry().clone(),
            beams,
            readings,
        }
    }

    /// The log-likelihood of the beams `beams` of `scan` from robot pose `pose` (`-inf` for a
    /// non-finite pose). Allocates nothing per beam; to score one scan at many poses, prepare
    /// it once ([`BeamScorer::prepare_scan`]).
    ///
    /// # Panics
    /// If a beam index is not a beam of the scan.
    pub fn scan_log_likelihood(
        &self,
        caster: &dyn RangeCaster,
        scan: &RangeScan,
        beams: &[usize],
        pose: &Pose2,
    ) -> f64 {
        self.prepare_scan(caster, scan, beams).log_likelihood(pose)
    }

    /// The log-likelihood of one scan for each pose of a particle cloud, into `out`; the
    /// expected ranges are cast a block of particles at a time (parallel with the `parallel`
    /// feature), so memory stays bounded whatever the number of poses.
    ///
    /// # Panics
    /// If `out` and `poses` differ in length, or a beam index is not a beam of the scan.
    pub fn scan_log_likelihoods(
        &self,
        caster: &dyn RangeCaster,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        self.prepare_scan(caster, scan, beams)
            .log_likelihoods(poses, out);
    }
}

/// Expected ranges cast per block: a pose's beams in blocks of this many on the stack, a
/// cloud's in blocks of about this many f32 on the heap (64 KiB a block for 16384).
const STACK_BEAMS: usize = 128;
const BLOCK_RANGES: usize = 16_384;

/// A scan prepared by [`BeamScorer::prepare_scan`] against one caster.
pub struct BeamScan<'a, C: RangeCaster + ?Sized> {
    scorer: &'a BeamScorer,
    caster: &'a C,
    geometry: ScanGeometry,
    /// The beams whose reading is not invalid, and their readings.
    beams: Vec<usize>,
    readings: Vec<Reading>,
}

impl<C: RangeCaster + ?Sized> BeamScan<'_, C> {
    /// How many beams count (readings that are not invalid).
    pub fn beams_used(&self) -> usize {
        self.beams.len()
    }

    #[inline]
    fn score_row(&self, readings: &[Reading], expected: &[f32]) -> f64 {
        readings
            .iter()
            .zip(expected)
            .filter_map(|(&r, &zs)| self.scorer.log_p(r, zs))
            .sum()
    }

    /// Scores poses into `out` with `buffer` (`beams_used` ranges per pose) as scratch.
    fn score_block(&self, poses: &[Pose2], out: &mut [f64], buffer: &mut Vec<f32>) {
        let n = self.beams.len();
        buffer.resize(poses.len() * n, 0.0);
        self.caster
            .expected_scans(poses, &self.geometry, &self.beams, buffer);
        for ((o, row), pose) in out.iter_mut().zip(buffer.chunks(n)).zip(poses) {
            *o = if pose.is_finite() {
                self.score_row(&self.readings, row)
            } else {
                f64::NEG_INFINITY
            };
        }
    }
}

impl<C: RangeCaster + ?Sized> PreparedScan for BeamScan<'_, C> {
    fn log_likelihood(&self, pose: &Pose2) -> f64 {
        if !pose.is_finite() {
            return f64::NEG_INFINITY;
        }
        let mut expected = [0.0f32; STACK_BEAMS];
        let mut total = 0.0;
        for (beams, readings) in self
            .beams
            .chunks(STACK_BEAMS)
            .zip(self.readings.chunks(STACK_BEAMS))
        {
            let expected = &mut expected[..beams.len()];
            self.caster
                .expected_scan(pose, &self.geometry, beams, expected);
            total += self.score_row(readings, expected);
        }
        total
    }

    fn log_likelihoods(&self, poses: &[Pose2], out: &mut [f64]) {
        assert_one_output_per_pose(poses, out);
        let n = self.beams.len();
        if n == 0 {
            for (o, p) in out.iter_mut().zip(poses) {
                *o = if p.is_finite() {
                    0.0
                } else {
                    f64::NEG_INFINITY
                };
            }
            return;
        }
        if n > BLOCK_RANGES {
            // Very long scans: one pose at a time, on the stack.
            for (o, p) in out.iter_mut().zip(poses) {
                *o = self.log_likelihood(p);
            }
            return;
        }
        let per_block = (BLOCK_RANGES / n).max(1);
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            if poses.len() >= 256 {
                let per_task =
                    per_block.min(poses.len().div_ceil(2 * rayon::current_num_threads()));
                out.par_chunks_mut(per_task.max(1))
                    .zip(poses.par_chunks(per_task.max(1)))
                    .for_each_init(Vec::new, |buffer, (o, p)| self.score_block(p, o, buffer));
                return;
            }
        }
        let mut buffer = Vec::with_capacity(per_block * n);
        for (o, p) in out.chunks_mut(per_block).zip(poses.chunks(per_block)) {
            self.score_block(p, o, &mut buffer);
        }
    }
}

/// The beam model over a ray caster of the map, as one [`ScanModel`]: `C` is any caster, owned
/// (`ExactCaster`), boxed (`Box<dyn RangeCaster>`), shared (`Arc<CddtCaster>`) or borrowed
/// (`&LookupTableCaster`), so that one caster can serve several scorers.
///
/// Off the map: a ray that leaves the map (or starts off it) has `z* = max_range`, and the
/// reading is scored against that.
///
/// ```
/// use sensor_models_beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
/// use sensor_models_core::{Pose2, ScanModel};
/// use sensor_models_maps::office;
/// use sensor_models_raycast::{CasterOptions, ExactCaster};
/// let map = office();
/// let caster = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
/// let model = BeamModel::new(BeamParams::default()).unwrap();
/// // Two scorers share one caster by reference.
/// let exact = BeamScanModel::new(BeamScorer::new(model, Evaluation::Exact), &caster);
/// let tabled = BeamScanModel::new(BeamScorer::new(model, Evaluation::Table), &caster);
/// # let _ = (&exact, &tabled);
/// ```
#[derive(Clone, Debug)]
pub struct BeamScanModel<C = Box<dyn RangeCaster>> {
    /// The beam model and its evaluation.
    pub scorer: BeamScorer,
    /// The caster that gives z*.
    pub caster: C,
}

impl<C: RangeCaster> BeamScanModel<C> {
    /// The beam model `scorer` over `caster`.
    pub fn new(scorer: BeamScorer, caster: C) -> Self {
        Self { scorer, caster }
    }
}

impl<C: RangeCaster> ScanModel for BeamScanModel<C> {
    fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a> {
        Box::new(self.scorer.prepare_scan(&self.caster, scan, beams))
    }
}
