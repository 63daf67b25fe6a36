//! The free cells of a map: [`FreeSpace`].

use rand::RngExt;
use rand::rngs::StdRng;
use sensor_models_core::Pose2;
use sensor_models_maps::{CellState, OccupancyGrid};

/// The free cells of a map, for uniform initialisation and augmented MCL's random particles.
#[derive(Clone, Debug)]
pub struct FreeSpace {
    centres: Vec<[f64; 2]>,
    half_cell: f64,
}

impl FreeSpace {
    /// The free cells of `grid`.
    pub fn new(grid: &OccupancyGrid) -> Self {
        let g = grid.geometry();
        let mut centres = Vec::new();
        for row in 0..g.height() {
            for col in 0..g.width() {
                if grid.state(col, row) == CellState::Free {
                    centres.push(g.cell_center(col, row));
                }
            }
        }
        Self {
            centres,
            half_cell: g.resolution() / 2.0,
        }
    }

    /// No free cell (a filter given it refuses to start uniform).
    pub fn empty() -> Self {
        Self {
            centres: Vec::new(),
            half_cell: 0.0,
        }
    }

    /// How many free cells.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True when the map has no free cell.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// A pose uniform over the free cells and headings.
    pub(crate) fn sample(&self, rng: &mut StdRng) -> Pose2 {
        let [x, y] = self.centres[rng.random_range(0..self.centres.len())];
        Pose2::new(
            x + rng.random_range(-self.half_cell..self.half_cell),
            y + rng.random_range(-self.half_cell..self.half_cell),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        )
    }
}
