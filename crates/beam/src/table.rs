//! A precomputed (z*, z) table of ln p, like range_libc's sensor table: [`BeamTable`].

use crate::density::BeamModel;

/// `ln p(z | z*)` on a grid of `resolution` metres: row `i` is `z* = i r`, column `j` the
/// reading bin `[j r, (j + 1) r)` (valued at its centre), and a last column for the max-range
/// event. A lookup is two float-to-integer conversions and one read.
///
/// Discretization error, against the exact density: z* snaps to the nearest row (at most r / 2)
/// and z to its bin's centre (at most r / 2), so `|ln p_table - ln p|` is about
/// `r / 2 |d ln p / dz| + r / 2 |d ln p / dz*|`; near the hit peak that is `r |z - z*| / sigma^2`,
/// well under 0.5 for `r <= sigma / 4` within two sigma of z*. The tests measure it.
#[derive(Clone, Debug)]
pub struct BeamTable {
    resolution: f64,
    inv_resolution: f64,
    /// Rows (z* values).
    rows: usize,
    /// Reading bins per row, plus one for the max-range event.
    columns: usize,
    max_range: f64,
    log_p: Vec<f32>,
}

/// Tables with more entries than this are refused (and the resolution coarsened by the caller).
pub const MAX_TABLE_ENTRIES: usize = 1 << 26;

impl BeamTable {
    /// The table of a model at `resolution` metres per step; the resolution is coarsened if the
    /// table would exceed [`MAX_TABLE_ENTRIES`].
    pub fn new(model: &BeamModel, resolution: f64) -> Self {
        let z_max = model.params().max_range;
        let mut r = if resolution.is_finite() && resolution > 0.0 {
            resolution
        } else {
            model.params().sigma_hit / 4.0
        };
        while ((z_max / r).ceil() + 2.0).powi(2) > MAX_TABLE_ENTRIES as f64 {
            r *= 2.0;
        }
        let bins = (z_max / r).ceil() as usize;
        let rows = (z_max / r).round() as usize + 1;
        let columns = bins + 1;
        let mut log_p = Vec::with_capacity(rows * columns);
        for i in 0..rows {
            let zs = (i as f64 * r).min(z_max);
            for j in 0..bins {
                let z = ((j as f64 + 0.5) * r).min(z_max * (1.0 - 1e-12));
                log_p.push(model.log_density(z, zs) as f32);
            }
            log_p.push(model.log_density(z_max, zs) as f32);
        }
        Self {
            resolution: r,
            inv_resolution: 1.0 / r,
            rows,
            columns,
            max_range: z_max,
            log_p,
        }
    }

    /// Metres per row and per reading bin.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Heap memory in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.log_p.len() * 4
    }

    /// `ln p(z | z*)` from the table; `z >= max_range` reads the max-range column. `z` must not
    /// be NaN or negative (the scoring functions skip such readings).
    #[inline(always)]
    pub fn log_p(&self, z: f32, z_star: f32) -> f32 {
        // Through i32 (saturating, NaN to 0; the inputs are not negative): a float-to-usize
        // costs several instructions more.
        let row =
            ((f64::from(z_star) * self.inv_resolution + 0.5) as i32 as usize).min(self.rows - 1);
        let column = if f64::from(z) >= self.max_range {
            self.columns - 1
        } else {
            ((f64::from(z) * self.inv_resolution) as i32 as usize).min(self.columns - 2)
        };
        self.log_p[row * self.columns + column]
    }
}
