//! Occupancy grids with nav_msgs/OccupancyGrid cell values: [`OccupancyGrid`].

use serde::Serialize;

use crate::error::{MapError, memory_path};
use crate::grid::GridGeometry;

/// The value of an unknown cell.
pub const UNKNOWN: i8 = -1;
/// The value of a certainly free cell.
pub const FREE: i8 = 0;
/// The value of a certainly occupied cell.
pub const OCCUPIED: i8 = 100;
/// A cell is occupied when its value is at least this (map_server's occupied_thresh 0.65).
pub const OCCUPIED_THRESHOLD: i8 = 65;

/// The class of a cell: what the models see.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CellState {
    /// Value in 0..65.
    Free,
    /// Value in 65..=100.
    Occupied,
    /// Value -1 (or any other negative value).
    Unknown,
}

impl CellState {
    /// The class of a cell value (docs/architecture.md: occupied when >= 65, unknown when negative).
    #[inline]
    pub fn of(value: i8) -> CellState {
        if value >= OCCUPIED_THRESHOLD {
            CellState::Occupied
        } else if value < 0 {
            CellState::Unknown
        } else {
            CellState::Free
        }
    }
}

/// How many cells of each class a grid has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CellCounts {
    /// Cells with value >= 65.
    pub occupied: usize,
    /// Cells with value in 0..65.
    pub free: usize,
    /// Cells with value -1.
    pub unknown: usize,
}

/// A 2-D occupancy grid: a [`GridGeometry`] and one i8 per cell, row-major, row 0 at the bottom.
///
/// Values follow nav_msgs/OccupancyGrid: -1 unknown, 0..=100 the occupancy in percent.
///
/// ```
/// use sensor_models_maps::{CellState, GridGeometry, OccupancyGrid, Pose2};
/// let geometry = GridGeometry::new(10, 5, 0.1, Pose2::IDENTITY).unwrap();
/// let mut grid = OccupancyGrid::filled(geometry, 0);
/// grid.fill_rect(0, 0, 9, 0, 100); // a wall along the bottom row
/// grid.set(5, 3, -1);
/// assert_eq!(grid.state(5, 0), CellState::Occupied);
/// assert_eq!(grid.state_at_world(0.55, 0.35), Some(CellState::Unknown));
/// let counts = grid.counts();
/// assert_eq!((counts.occupied, counts.free, counts.unknown), (10, 39, 1));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    geometry: GridGeometry,
    data: Vec<i8>,
}

impl OccupancyGrid {
    /// A grid with every cell set to `value` (clamped into -1..=100).
    pub fn filled(geometry: GridGeometry, value: i8) -> Self {
        Self {
            geometry,
            data: vec![value.clamp(UNKNOWN, OCCUPIED); geometry.len()],
        }
    }

    /// A grid from row-major cell values; the length must be width x height and every value in
    /// -1..=100.
    ///
    /// # Errors
    /// A data length that is not width x height, or a value outside -1..=100.
    pub fn new(geometry: GridGeometry, data: Vec<i8>) -> Result<Self, MapError> {
        if data.len() != geometry.len() {
            return Err(MapError::DataLength {
                path: memory_path(),
                expected: geometry.len(),
                actual: data.len(),
            });
        }
        if let Some((index, &value)) = data
            .iter()
            .enumerate()
            .find(|&(_, &v)| !(UNKNOWN..=OCCUPIED).contains(&v))
        {
            return Err(MapError::CellValue {
                path: memory_path(),
                index,
                value: value.into(),
            });
        }
        Ok(Self { geometry, data })
    }

    /// The geometry.
    #[inline]
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The cell values, row-major, row 0 at the bottom.
    #[inline]
    pub fn data(&self) -> &[i8] {
        &self.data
    }

    /// Number of columns.
    #[inline]
    pub fn width(&self) -> usize {
        self.geometry.width()
    }

    /// Number of rows.
    #[inline]
    pub fn height(&self) -> usize {
        self.geometry.height()
    }

    /// The value of a cell. Panics if the cell is off the grid (a programming error).
    #[inline]
    pub fn get(&self, col: usize, row: usize) -> i8 {
        self.data[self.geometry.index(col, row)]
    }

    /// The value of a cell, or `None` off the grid.
    #[inline]
    pub fn try_get(&self, col: i64, row: i64) -> Option<i8> {
        self.geometry
            .contains_cell(col, row)
            .then(|| self.data[self.geometry.index(col as usize, row as usize)])
    }

    /// Sets a cell (value clamped into -1..=100). Panics if the cell is off the grid.
    #[inline]
    pub fn set(&mut self, col: usize, row: usize, value: i8) {
        let i = self.geometry.index(col, row);
        self.data[i] = value.clamp(UNKNOWN, OCCUPIED);
    }

    /// Sets every cell of the inclusive rectangle `[col0, col1] x [row0, row1]`, clipped to the grid.
    pub fn fill_rect(&mut self, col0: usize, row0: usize, col1: usize, row1: usize, value: i8) {
        let c1 = col1.min(self.width() - 1);
        let r1 = row1.min(self.height() - 1);
        for row in row0..=r1 {
            for col in col0..=c1 {
                self.set(col, row, value);
            }
        }
    }

    /// The class of a cell. Panics if the cell is off the grid.
    #[inline]
    pub fn state(&self, col: usize, row: usize) -> CellState {
        CellState::of(self.get(col, row))
    }

    /// The class of the cell containing a world point, or `None` off the grid.
    #[inline]
    pub fn state_at_world(&self, x: f64, y: f64) -> Option<CellState> {
        self.geometry
            .world_to_index(x, y)
            .map(|i| CellState::of(self.data[i]))
    }

    /// True when the cell's value is >= 65.
    #[inline]
    pub fn is_occupied(&self, col: usize, row: usize) -> bool {
        self.get(col, row) >= OCCUPIED_THRESHOLD
    }

    /// One flag per cell, row-major: occupied (true) or not. Unknown cells count as occupied when
    /// `unknown_is_occupied` is set (AMCL's choice for ray casting).
    pub fn occupancy_mask(&self, unknown_is_occupied: bool) -> Vec<bool> {
        self.data
            .iter()
            .map(|&v| match CellState::of(v) {
                CellState::Occupied => true,
                CellState::Unknown => unknown_is_occupied,
                CellState::Free => false,
            })
            .collect()
    }

    /// The number of cells of each class.
    pub fn counts(&self) -> CellCounts {
        let mut counts = CellCounts::default();
        for &v in &self.data {
            match CellState::of(v) {
                CellState::Occupied => counts.occupied += 1,
                CellState::Free => counts.free += 1,
                CellState::Unknown => counts.unknown += 1,
            }
        }
        counts
    }

    /// Consumes the grid, returning its geometry and cell values.
    pub fn into_parts(self) -> (GridGeometry, Vec<i8>) {
        (self.geometry, self.data)
    }
}
