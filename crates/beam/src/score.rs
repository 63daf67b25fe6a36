//! The scan log-likelihood of the beam model: [`BeamScorer`].

use sensor_models_maps::Pose2;
use sensor_models_raycast::{RangeCaster, RangeScan, Reading};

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
/// use sensor_models_raycast::{CastGrid, ExactCaster, RangeScan, ScanGeometry, UnknownCells};
/// let map = office();
/// let caster = ExactCaster::new(CastGrid::new(&map.grid, 10.0, UnknownCells::Free).unwrap());
/// let scorer = BeamScorer::new(BeamModel::new(BeamParams::default()).unwrap(), Evaluation::Exact);
/// let geometry = ScanGeometry::new(std::f64::consts::FRAC_PI_2, 0.1, 1, 0.05, 10.0, Pose2::IDENTITY).unwrap();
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
            Reading::Valid(z) if f64::from(z) >= max => Some(self.log_z_max),
            Reading::Valid(z) => Some(match &self.table {
                Some(t) => f64::from(t.log_p(z, z_star)),
                None => self.model.log_density(f64::from(z), f64::from(z_star)),
            }),
        }
    }

    fn score_with(&self, scan: &RangeScan, beams: &[usize], expected: &[f32]) -> f64 {
        beams
            .iter()
            .zip(expected)
            .filter_map(|(&k, &zs)| self.log_p(scan.reading(k), zs))
            .sum()
    }

    /// The log-likelihood of the beams `beams` of `scan` from robot pose `pose`.
    pub fn scan_log_likelihood(
        &self,
        caster: &dyn RangeCaster,
        scan: &RangeScan,
        beams: &[usize],
        pose: &Pose2,
    ) -> f64 {
        let mut expected = vec![0.0f32; beams.len()];
        caster.expected_scan(pose, scan.geometry(), beams, &mut expected);
        self.score_with(scan, beams, &expected)
    }

    /// The log-likelihood of one scan for each pose of a particle cloud, into `out`; the
    /// expected ranges of all particles are cast in one batch (parallel with the `parallel`
    /// feature).
    ///
    /// # Panics
    /// If `out` and `poses` differ in length.
    pub fn scan_log_likelihoods(
        &self,
        caster: &dyn RangeCaster,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        assert_eq!(poses.len(), out.len(), "one output per pose");
        let n = beams.len();
        let mut expected = vec![0.0f32; poses.len() * n];
        caster.expected_scans(poses, scan.geometry(), beams, &mut expected);
        if n == 0 {
            out.fill(0.0);
            return;
        }
        // Readings classified once for the whole cloud.
        let readings: Vec<Reading> = beams.iter().map(|&k| scan.reading(k)).collect();
        let score = |row: &[f32]| -> f64 {
            readings
                .iter()
                .zip(row)
                .filter_map(|(&r, &zs)| self.log_p(r, zs))
                .sum()
        };
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            if poses.len() >= 256 {
                out.par_iter_mut()
                    .zip(expected.par_chunks(n))
                    .for_each(|(o, row)| *o = score(row));
                return;
            }
        }
        for (o, row) in out.iter_mut().zip(expected.chunks(n)) {
            *o = score(row);
        }
    }
}
