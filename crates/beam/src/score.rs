//! The scan log-likelihood of the beam model: [`BeamScorer`].

use sensor_models_core::{
    PoseChunks, PreparedScan, RangeScan, Reading, ScanGeometry, ScanModel, assert_beams_in_scan,
    assert_one_output_per_pose, in_pose_chunks,
};
use sensor_models_maps::Pose2;
use sensor_models_raycast::RangeCaster;

use crate::density::BeamModel;
use crate::direct::DirectDensity;
use crate::table::BeamTable;

/// How a beam's ln p is computed.
///
/// | evaluation | error against Table 6.1 | W3 cost over the cast (docs/benchmarks.md) |
/// |---|---|---|
/// | [`Evaluation::Direct`] (default) | under 1e-4 nats a beam | an exp, a ln, an exp_m1 when short |
/// | [`Evaluation::Exact`] | none (f64 reference) | two erfc, three exp, a ln |
/// | [`Evaluation::Table`] | up to about 0.5 nats a beam near the peak | one table read |
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Evaluation {
    /// The density in f64 straight from [`BeamModel::log_density`]: the reference.
    Exact,
    /// The density evaluated per beam in f32 with tabulated normalisers ([`DirectDensity`]):
    /// exact to 1e-4 nats a beam, a few times cheaper than [`Evaluation::Exact`].
    #[default]
    Direct,
    /// The precomputed (z*, z) table ([`BeamTable`]), one read per beam: the fastest, and
    /// approximate (z* and z snapped to a sigma / 4 grid; docs/models.md). Choose it knowingly.
    Table,
}

impl Evaluation {
    /// Every evaluation, the default first.
    pub const ALL: [Evaluation; 3] = [Evaluation::Direct, Evaluation::Exact, Evaluation::Table];

    /// Its name on the command line: `direct`, `exact`, `table`.
    pub fn name(self) -> &'static str {
        match self {
            Evaluation::Exact => "exact",
            Evaluation::Direct => "direct",
            Evaluation::Table => "table",
        }
    }
}

impl std::str::FromStr for Evaluation {
    type Err = sensor_models_core::InvalidValue;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Evaluation::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| {
                sensor_models_core::InvalidValue::new(
                    "evaluation",
                    s,
                    "expected direct, exact or table",
                )
            })
    }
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
    evaluation: Evaluation,
    table: Option<BeamTable>,
    direct: Option<DirectDensity>,
    log_z_max: f64,
}

impl BeamScorer {
    /// A scorer; [`Evaluation::Table`] builds the table at a quarter of sigma_hit (coarsened for
    /// very long ranges, see [`BeamTable::new`]), [`Evaluation::Direct`] its normaliser tables
    /// (a few KiB).
    pub fn new(model: BeamModel, evaluation: Evaluation) -> Self {
        let table = (evaluation == Evaluation::Table)
            .then(|| BeamTable::new(&model, model.params().sigma_hit / 4.0));
        let direct = (evaluation == Evaluation::Direct).then(|| DirectDensity::new(&model));
        let log_z_max = model.params().z_max.ln();
        Self {
            model,
            evaluation,
            table,
            direct,
            log_z_max,
        }
    }

    /// The model.
    pub fn model(&self) -> &BeamModel {
        &self.model
    }

    /// How it evaluates a beam.
    pub fn evaluation(&self) -> Evaluation {
        self.evaluation
    }

    /// The table, when scoring by table.
    pub fn table(&self) -> Option<&BeamTable> {
        self.table.as_ref()
    }

    /// The range a reading is scored as: `None` for an invalid reading, infinity for the
    /// max-range event (REP 117's "no return", or a reading at or beyond the model's max_range).
    #[inline]
    fn scored_range(&self, reading: Reading) -> Option<f32> {
        match reading {
            Reading::Invalid => None,
            Reading::MaxRange => Some(f32::INFINITY),
            Reading::Valid(z) if Reading::reaches(z, self.model.params().max_range) => {
                Some(f32::INFINITY)
            }
            Reading::Valid(z) => Some(z),
        }
    }

    /// The short numerator of [`DirectDensity`] for a scored range (0 when not scoring
    /// directly or for a max-range event).
    #[inline]
    fn short_numerator(&self, z: f32) -> f64 {
        match &self.direct {
            Some(d) if z.is_finite() => d.short_numerator(z),
            _ => 0.0,
        }
    }

    /// ln p of a scored range `z` (infinity: the max-range event) at expected range `z_star`.
    #[inline(always)]
    fn log_p_scored(&self, z: f32, short: f64, z_star: f32) -> f64 {
        if z == f32::INFINITY {
            self.log_z_max
        } else if let Some(d) = &self.direct {
            d.log_p(z, short, z_star)
        } else if let Some(t) = &self.table {
            f64::from(t.log_p(z, z_star))
        } else {
            self.model.log_density(f64::from(z), f64::from(z_star))
        }
    }

    /// ln p of one reading given its expected range (the scorer's evaluation); `None` for an
    /// invalid reading.
    #[inline]
    pub fn log_p(&self, reading: Reading, z_star: f32) -> Option<f64> {
        let z = self.scored_range(reading)?;
        Some(self.log_p_scored(z, self.short_numerator(z), z_star))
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
        let (beams, ranges): (Vec<usize>, Vec<f32>) = beams
            .iter()
            .filter_map(|&k| Some((k, self.scored_range(scan.reading(k))?)))
            .unzip();
        let short = ranges.iter().map(|&z| self.short_numerator(z)).collect();
        BeamScan {
            scorer: self,
            caster,
            geometry: scan.geometry().clone(),
            beams,
            ranges,
            short,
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
    /// The beams whose reading is not invalid, their scored ranges (infinity for the max-range
    /// event) and their short numerators (direct evaluation).
    beams: Vec<usize>,
    ranges: Vec<f32>,
    short: Vec<f64>,
}

impl<C: RangeCaster + ?Sized> BeamScan<'_, C> {
    /// How many beams count (readings that are not invalid).
    pub fn beams_used(&self) -> usize {
        self.beams.len()
    }

    #[inline]
    fn score_row(&self, ranges: &[f32], short: &[f64], expected: &[f32]) -> f64 {
        if let Some(direct) = &self.scorer.direct {
            return self.score_row_direct(direct, ranges, short, expected);
        }
        ranges
            .iter()
            .zip(short)
            .zip(expected)
            .map(|((&z, &s), &zs)| self.scorer.log_p_scored(z, s, zs))
            .sum()
    }

    /// The direct evaluation: densities multiplied in f64 eight beams at a time and one ln per
    /// eight (a density lies within about 1e-300..1e19 for any valid parameters, so eight
    /// never leave f64's range); a product that does (a zero density, say) is redone beam by
    /// beam in logs.
    #[inline]
    fn score_row_direct(
        &self,
        direct: &DirectDensity,
        ranges: &[f32],
        short: &[f64],
        expected: &[f32],
    ) -> f64 {
        const CHUNK: usize = 8;
        let z_max = self.scorer.model.params().z_max;
        let mut total = 0.0;
        for ((r, s), e) in ranges
            .chunks(CHUNK)
            .zip(short.chunks(CHUNK))
            .zip(expected.chunks(CHUNK))
        {
            let mut product = 1.0;
            for ((&z, &s), &zs) in r.iter().zip(s).zip(e) {
                product *= if z == f32::INFINITY {
                    z_max
                } else {
                    direct.density(z, s, zs)
                };
            }
            total += if product.is_normal() {
                product.ln()
            } else {
                r.iter()
                    .zip(s)
                    .zip(e)
                    .map(|((&z, &s), &zs)| self.scorer.log_p_scored(z, s, zs))
                    .sum()
            };
        }
        total
    }

    /// Scores poses into `out` with `buffer` (`beams_used` ranges per pose) as scratch.
    fn score_block(&self, poses: &[Pose2], out: &mut [f64], buffer: &mut Vec<f32>) {
        let n = self.beams.len();
        buffer.resize(poses.len() * n, 0.0);
        self.caster
            .expected_scans(poses, &self.geometry, &self.beams, buffer);
        for ((o, row), pose) in out.iter_mut().zip(buffer.chunks(n)).zip(poses) {
            *o = if pose.is_finite() {
                self.score_row(&self.ranges, &self.short, row)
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
        for ((beams, ranges), short) in self
            .beams
            .chunks(STACK_BEAMS)
            .zip(self.ranges.chunks(STACK_BEAMS))
            .zip(self.short.chunks(STACK_BEAMS))
        {
            let expected = &mut expected[..beams.len()];
            self.caster
                .expected_scan(pose, &self.geometry, beams, expected);
            total += self.score_row(ranges, short, expected);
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
        // Two tasks a thread at most, each no larger than a block; threads from 256 poses.
        #[cfg(feature = "parallel")]
        let per_task = per_block.min(poses.len().div_ceil(2 * rayon::current_num_threads()));
        #[cfg(not(feature = "parallel"))]
        let per_task = per_block;
        let chunks = PoseChunks {
            serial_chunk: per_block,
            ..PoseChunks::per_pose(per_task.max(1), 256)
        };
        in_pose_chunks(
            poses,
            out,
            chunks,
            || Vec::with_capacity(per_block * n),
            |buffer, p, o| self.score_block(p, o, buffer),
        );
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
