//! Grid geometry with the ROS map conventions: [`GridGeometry`].

use sensor_models_core::Pose2;

/// Grids larger than this many cells are refused before allocating, unless the caller raises
/// the limit (2^28 cells: 256 Mi cells, 16384 x 16384).
pub const DEFAULT_MAX_CELLS: u64 = 1 << 28;

/// The shape of a grid and where it sits in the world (nav_msgs/MapMetaData).
///
/// `origin` is the world pose of the lower-left corner of cell (0, 0); the grid's own frame (the
/// "map frame") has that corner at (0, 0) and its x axis along the rows. Cell `(col, row)` spans
/// `[col r, (col + 1) r) x [row r, (row + 1) r)` in the map frame, so its centre is at
/// `((col + 0.5) r, (row + 0.5) r)`. Row 0 is the bottom row; `index = row * width + col`.
///
/// ```
/// use sensor_models_maps::{GridGeometry, Pose2};
/// let g = GridGeometry::new(40, 30, 0.5, Pose2::new(-10.0, -5.0, 0.0)).unwrap();
/// assert_eq!(g.world_to_cell(-9.9, -4.6), Some((0, 0)));
/// assert_eq!(g.cell_center(0, 0), [-9.75, -4.75]);
/// assert_eq!(g.index(3, 2), 2 * 40 + 3);
/// assert_eq!(g.world_to_cell(-10.1, 0.0), None);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeometry {
    width: usize,
    height: usize,
    resolution: f64,
    origin: Pose2,
    // Cached rotation of the origin.
    cos_yaw: f64,
    sin_yaw: f64,
}

/// Why a [`GridGeometry`] could not be made.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum GeometryError {
    /// Width or height is zero.
    Empty,
    /// The resolution is not a finite positive number.
    Resolution(f64),
    /// The origin has a non-finite component.
    Origin(Pose2),
    /// width x height overflows or exceeds the limit.
    TooLarge {
        /// width x height, saturated.
        cells: u64,
        /// The limit.
        limit: u64,
    },
}

impl std::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GeometryError::Empty => write!(f, "the grid has no cells"),
            GeometryError::Resolution(r) => {
                write!(f, "resolution {r} is not a finite positive number")
            }
            GeometryError::Origin(o) => write!(
                f,
                "origin [{}, {}, {}] must be finite, within {} m of the world's origin and a yaw within {} rad",
                o.x,
                o.y,
                o.theta,
                sensor_models_core::MAX_DISTANCE,
                sensor_models_core::MAX_ANGLE
            ),
            GeometryError::TooLarge { cells, limit } => {
                write!(f, "{cells} cells exceed the limit of {limit}")
            }
        }
    }
}

impl std::error::Error for GeometryError {}

/// The finest cell side a grid may have, metres (a micrometre).
pub const MIN_RESOLUTION: f64 = 1e-6;
/// The coarsest cell side a grid may have, metres (a kilometre).
pub const MAX_RESOLUTION: f64 = 1e3;

impl GridGeometry {
    /// A geometry of `width` x `height` cells of side `resolution` metres at `origin`, limited to
    /// [`DEFAULT_MAX_CELLS`].
    ///
    /// # Errors
    /// A zero width or height, more cells than the limit, a resolution outside
    /// [`MIN_RESOLUTION`]..=[`MAX_RESOLUTION`], or an origin that is not finite or lies beyond
    /// [`sensor_models_core::MAX_DISTANCE`] (yaw beyond [`sensor_models_core::MAX_ANGLE`]).
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: Pose2,
    ) -> Result<Self, GeometryError> {
        Self::with_limit(width, height, resolution, origin, DEFAULT_MAX_CELLS)
    }

    /// As [`GridGeometry::new`], with a caller-chosen cell limit.
    ///
    /// # Errors
    /// As [`GridGeometry::new`], against `max_cells`.
    pub fn with_limit(
        width: usize,
        height: usize,
        resolution: f64,
        origin: Pose2,
        max_cells: u64,
    ) -> Result<Self, GeometryError> {
        if width == 0 || height == 0 {
            return Err(GeometryError::Empty);
        }
        if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&resolution) {
            return Err(GeometryError::Resolution(resolution));
        }
        let far = sensor_models_core::MAX_DISTANCE;
        if !(origin.x.abs() <= far
            && origin.y.abs() <= far
            && origin.theta.abs() <= sensor_models_core::MAX_ANGLE)
        {
            return Err(GeometryError::Origin(origin));
        }
        check_cell_count(width as u64, height as u64, max_cells)?;
        let (sin_yaw, cos_yaw) = origin.theta.sin_cos();
        Ok(Self {
            width,
            height,
            resolution,
            origin,
            cos_yaw,
            sin_yaw,
        })
    }

    /// Number of columns.
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells, width x height.
    #[inline]
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Always false: a geometry has at least one cell.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Side of a cell in metres.
    #[inline]
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// World pose of the lower-left corner of cell (0, 0).
    #[inline]
    pub fn origin(&self) -> Pose2 {
        self.origin
    }

    /// Row-major index of a cell.
    #[inline]
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.width + col
    }

    /// The cell of a row-major index.
    #[inline]
    pub fn cell_of_index(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// True when `(col, row)` lies on the grid.
    #[inline]
    pub fn contains_cell(&self, col: i64, row: i64) -> bool {
        col >= 0
            && row >= 0
            && (col as u64) < self.width as u64
            && (row as u64) < self.height as u64
    }

    /// A world point in the map frame, in cell units: the returned `(u, v)` has cell
    /// `(floor(u), floor(v))`.
    #[inline]
    pub fn world_to_grid(&self, x: f64, y: f64) -> [f64; 2] {
        let dx = x - self.origin.x;
        let dy = y - self.origin.y;
        let inv = 1.0 / self.resolution;
        [
            (self.cos_yaw * dx + self.sin_yaw * dy) * inv,
            (-self.sin_yaw * dx + self.cos_yaw * dy) * inv,
        ]
    }

    /// A point of the map frame in cell units back to the world.
    #[inline]
    pub fn grid_to_world(&self, u: f64, v: f64) -> [f64; 2] {
        let mx = u * self.resolution;
        let my = v * self.resolution;
        [
            self.origin.x + self.cos_yaw * mx - self.sin_yaw * my,
            self.origin.y + self.sin_yaw * mx + self.cos_yaw * my,
        ]
    }

    /// The cell that contains a world point, or `None` off the grid (or for a non-finite point).
    #[inline]
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let [u, v] = self.world_to_grid(x, y);
        // NaN fails both comparisons.
        if u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64 {
            let col = (u as usize).min(self.width - 1);
            let row = (v as usize).min(self.height - 1);
            Some((col, row))
        } else {
            None
        }
    }

    /// The row-major index of the cell that contains a world point, or `None` off the grid.
    #[inline]
    pub fn world_to_index(&self, x: f64, y: f64) -> Option<usize> {
        self.world_to_cell(x, y).map(|(c, r)| self.index(c, r))
    }

    /// The world position of a cell's centre.
    #[inline]
    pub fn cell_center(&self, col: usize, row: usize) -> [f64; 2] {
        self.grid_to_world(col as f64 + 0.5, row as f64 + 0.5)
    }

    /// Width and height of the grid in metres.
    #[inline]
    pub fn extent(&self) -> [f64; 2] {
        [
            self.width as f64 * self.resolution,
            self.height as f64 * self.resolution,
        ]
    }
}

/// Refuses `width x height` above `limit` (or overflowing u64) before anything is allocated.
pub(crate) fn check_cell_count(width: u64, height: u64, limit: u64) -> Result<u64, GeometryError> {
    let cells = width.saturating_mul(height);
    if cells > limit || cells > usize::MAX as u64 {
        return Err(GeometryError::TooLarge { cells, limit });
    }
    Ok(cells)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn world_cell_round_trip_with_yaw() {
        let origin = Pose2::new(2.0, 3.0, 1.0);
        let g = GridGeometry::new(17, 11, 0.25, origin).unwrap();
        for row in 0..g.height() {
            for col in 0..g.width() {
                let [x, y] = g.cell_center(col, row);
                assert_eq!(g.world_to_cell(x, y), Some((col, row)));
                // The centre is at origin ⊕ ((col + 0.5) r, (row + 0.5) r).
                let expect =
                    origin.transform_point([(col as f64 + 0.5) * 0.25, (row as f64 + 0.5) * 0.25]);
                assert_relative_eq!(x, expect[0], epsilon = 1e-12);
                assert_relative_eq!(y, expect[1], epsilon = 1e-12);
                // Points just inside each corner of the cell stay in the cell.
                for (du, dv) in [(0.01, 0.01), (0.99, 0.01), (0.01, 0.99), (0.99, 0.99)] {
                    let [px, py] = g.grid_to_world(col as f64 + du, row as f64 + dv);
                    assert_eq!(g.world_to_cell(px, py), Some((col, row)));
                }
            }
        }
        // The world origin corner maps to grid (0, 0), and points outside map to None.
        let [u, v] = g.world_to_grid(2.0, 3.0);
        assert_relative_eq!(u, 0.0, epsilon = 1e-12);
        assert_relative_eq!(v, 0.0, epsilon = 1e-12);
        let [x, y] = g.grid_to_world(-0.5, 3.0);
        assert_eq!(g.world_to_cell(x, y), None);
        assert_eq!(g.world_to_cell(f64::NAN, 0.0), None);
        assert_eq!(g.world_to_cell(f64::INFINITY, 0.0), None);
    }

    #[test]
    fn rejects_bad_geometry() {
        let o = Pose2::IDENTITY;
        assert_eq!(GridGeometry::new(0, 3, 1.0, o), Err(GeometryError::Empty));
        assert!(matches!(
            GridGeometry::new(3, 3, -1.0, o),
            Err(GeometryError::Resolution(_))
        ));
        assert!(matches!(
            GridGeometry::new(3, 3, f64::NAN, o),
            Err(GeometryError::Resolution(_))
        ));
        assert!(matches!(
            GridGeometry::new(3, 3, 1.0, Pose2::new(f64::NAN, 0.0, 0.0)),
            Err(GeometryError::Origin(_))
        ));
        assert!(matches!(
            GridGeometry::new(1 << 15, 1 << 15, 1.0, o),
            Err(GeometryError::TooLarge { .. })
        ));
        assert!(GridGeometry::with_limit(1 << 15, 1 << 15, 1.0, o, 1 << 30).is_ok());
    }
}
