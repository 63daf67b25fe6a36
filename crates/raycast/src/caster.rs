//! The one trait over every range caster, [`RangeCaster`], and the grid they share, [`CastGrid`].

use sensor_models_maps::{CellState, GridGeometry, OccupancyGrid, Pose2, wrap_angle};

use crate::batch::{Start, StartFrame};
use crate::error::{RaycastError, invalid};
use sensor_models_core::sin_cos;
use sensor_models_core::{PoseChunks, ScanGeometry, in_pose_chunks};

/// How a caster treats unknown cells (-1). Named `free` and `occupied` (the CLI's `--unknown`,
/// JSON).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UnknownCells {
    /// Rays pass through unknown cells (the project's default, docs/architecture.md).
    #[default]
    Free,
    /// Rays stop at unknown cells (AMCL's choice).
    Occupied,
}

impl UnknownCells {
    /// The name: `free` or `occupied`.
    pub fn name(self) -> &'static str {
        match self {
            UnknownCells::Free => "free",
            UnknownCells::Occupied => "occupied",
        }
    }
}

impl std::str::FromStr for UnknownCells {
    type Err = sensor_models_core::InvalidValue;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [UnknownCells::Free, UnknownCells::Occupied]
            .into_iter()
            .find(|u| u.name() == s)
            .ok_or_else(|| {
                sensor_models_core::InvalidValue::new("unknown", s, "expected free or occupied")
            })
    }
}

/// Rays longer than this many cells are refused (a lookup table stores ranges in u16 steps).
pub const MAX_RANGE_CELLS: f64 = 60_000.0;

/// A ray in the grid's own frame, in cell units: it starts at `(u, v)` (cell `(floor(u),
/// floor(v))`) and heads along `(cos, sin)`, at angle `heading` from the grid's x axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridRay {
    /// Start, x in cells.
    pub u: f64,
    /// Start, y in cells.
    pub v: f64,
    /// Direction cosine.
    pub cos: f64,
    /// Direction sine.
    pub sin: f64,
    /// The direction's angle in radians (any multiple of 2 pi).
    pub heading: f64,
}

/// What every caster needs of the map: the grid's geometry, one obstacle byte per cell (unknown
/// cells resolved by [`UnknownCells`]), and the maximum range.
#[derive(Clone, Debug)]
pub struct CastGrid {
    geometry: GridGeometry,
    /// (width + 2) x (height + 2) bytes, row-major with a one-cell border: [`FREE_CELL`],
    /// [`OBSTACLE_CELL`], or [`OUTSIDE_CELL`] on the border, so that walks stop at the map's
    /// edge without a bounds check per step.
    padded: Vec<u8>,
    stride: usize,
    unknown: UnknownCells,
    max_range: f32,
    max_range_cells: f64,
    frame: StartFrame,
}

/// A cell rays pass through.
pub(crate) const FREE_CELL: u8 = 0;
/// A cell rays stop at.
pub(crate) const OBSTACLE_CELL: u8 = 1;
/// The border just outside the map: a ray that reaches it has left the map.
pub(crate) const OUTSIDE_CELL: u8 = 2;

/// `floor(x)` as an integer without a libm call (plain x86-64 has no rounding instruction).
#[inline(always)]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t - i64::from(x < t as f64)
}

impl CastGrid {
    /// The cast grid of an occupancy grid, for rays of at most `max_range` metres.
    ///
    /// # Errors
    /// A `max_range` that is not finite and > 0, or longer than [`MAX_RANGE_CELLS`] cells of the map.
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f64,
        unknown: UnknownCells,
    ) -> Result<Self, RaycastError> {
        let geometry = *grid.geometry();
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(invalid("max_range", max_range, "must be finite and > 0"));
        }
        let max_range_cells = max_range / geometry.resolution();
        if max_range_cells > MAX_RANGE_CELLS {
            return Err(invalid(
                "max_range",
                max_range,
                &format!("at most {MAX_RANGE_CELLS} cells of the map"),
            ));
        }
        let (w, h) = (geometry.width(), geometry.height());
        let stride = w + 2;
        let mut padded = vec![OUTSIDE_CELL; stride * (h + 2)];
        for (row, cells) in grid.data().chunks(w).enumerate() {
            let start = (row + 1) * stride + 1;
            for (p, &v) in padded[start..start + w].iter_mut().zip(cells) {
                *p = match CellState::of(v) {
                    CellState::Occupied => OBSTACLE_CELL,
                    CellState::Unknown if unknown == UnknownCells::Occupied => OBSTACLE_CELL,
                    _ => FREE_CELL,
                };
            }
        }
        Ok(Self {
            geometry,
            padded,
            stride,
            unknown,
            max_range: max_range as f32,
            max_range_cells,
            frame: StartFrame::new(&geometry),
        })
    }

    /// The pose-to-grid transform of batched casts.
    #[inline(always)]
    pub(crate) fn frame(&self) -> &StartFrame {
        &self.frame
    }

    /// The grid's geometry.
    #[inline]
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// True when cell (col, row) stops rays.
    ///
    /// # Panics
    /// If the cell is off the grid.
    #[inline]
    pub fn is_obstacle(&self, col: usize, row: usize) -> bool {
        assert!(
            col < self.geometry.width() && row < self.geometry.height(),
            "cell ({col}, {row}) is off a {} x {} grid",
            self.geometry.width(),
            self.geometry.height()
        );
        self.padded[self.padded_index(col, row)] == OBSTACLE_CELL
    }

    /// Index of cell (col, row) in the padded byte grid.
    #[inline(always)]
    pub(crate) fn padded_index(&self, col: usize, row: usize) -> usize {
        (row + 1) * self.stride + col + 1
    }

    /// The padded byte grid and its row stride.
    #[inline(always)]
    pub(crate) fn padded(&self) -> (&[u8], usize) {
        (&self.padded, self.stride)
    }

    /// How unknown cells were resolved.
    #[inline]
    pub fn unknown(&self) -> UnknownCells {
        self.unknown
    }

    /// Maximum range in metres.
    #[inline]
    pub fn max_range(&self) -> f32 {
        self.max_range
    }

    /// Maximum range in cells.
    #[inline]
    pub fn max_range_cells(&self) -> f64 {
        self.max_range_cells
    }

    /// True when the cell containing grid point (u, v) stops rays; false off the grid.
    #[inline]
    pub fn is_obstacle_at(&self, u: f64, v: f64) -> bool {
        let (w, h) = (self.geometry.width(), self.geometry.height());
        if u >= 0.0 && v >= 0.0 && u < w as f64 && v < h as f64 {
            // In range: i32 conversions are exact floors (and far cheaper than to usize).
            let (col, row) = ((u as i32) as usize, (v as i32) as usize);
            let i = self.padded_index(col.min(w - 1), row.min(h - 1));
            self.padded[i] == OBSTACLE_CELL
        } else {
            false
        }
    }

    /// True when a batched start (on the fast path) is in an obstacle cell; false otherwise.
    #[inline(always)]
    pub(crate) fn is_obstacle_start(&self, start: &Start) -> bool {
        // (row + 1) * stride + col + 1 with stride = width + 2.
        let i = start.cell + 2 * start.row + self.geometry.width() + 3;
        start.fast && self.padded.get(i) == Some(&OBSTACLE_CELL)
    }

    /// The grid ray of a world pose, or `None` when the pose is not finite or starts off the
    /// grid (every caster then answers max range).
    #[inline]
    pub fn ray(&self, pose: &Pose2) -> Option<GridRay> {
        let (u, v, heading) = self.start(pose)?;
        let (sin, cos) = sin_cos(heading);
        Some(GridRay {
            u,
            v,
            cos,
            sin,
            heading,
        })
    }

    #[inline]
    fn ray_with_direction(
        &self,
        x: f64,
        y: f64,
        cos: f64,
        sin: f64,
        heading: f64,
    ) -> Option<GridRay> {
        let [u, v] = self.geometry.world_to_grid(x, y);
        let inside = u >= 0.0
            && v >= 0.0
            && u < self.geometry.width() as f64
            && v < self.geometry.height() as f64;
        inside.then_some(GridRay {
            u,
            v,
            cos,
            sin,
            heading,
        })
    }

    /// Heap memory in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.padded.len()
    }

    /// The start of a world pose in grid coordinates: (u, v, heading in [-4 pi, 4 pi]), or `None`
    /// when the pose is not finite or starts off the grid.
    #[inline]
    pub fn start(&self, pose: &Pose2) -> Option<(f64, f64, f64)> {
        if !pose.is_finite() {
            return None;
        }
        let [u, v] = self.geometry.world_to_grid(pose.x, pose.y);
        let inside = u >= 0.0
            && v >= 0.0
            && u < self.geometry.width() as f64
            && v < self.geometry.height() as f64;
        let heading = pose.theta - self.geometry.origin().theta;
        // Casters take headings in [-4 pi, 4 pi]; wrapping (an fmod) only when outside.
        let heading = if heading.abs() <= 4.0 * std::f64::consts::PI {
            heading
        } else {
            wrap_angle(heading)
        };
        inside.then_some((u, v, heading))
    }
}

/// Runs a batched cast `serial` over `poses` and `out`, in parallel chunks of 1024 poses with
/// the `parallel` feature from 4096 poses (core's `in_pose_chunks`).
#[inline]
pub(crate) fn batch_in_chunks(
    poses: &[Pose2],
    out: &mut [f32],
    serial: impl Fn(&[Pose2], &mut [f32]) + Sync + Send,
) {
    assert_eq!(poses.len(), out.len(), "one output per pose");
    in_pose_chunks(
        poses,
        out,
        PoseChunks::per_pose(1024, 4096),
        || (),
        |(), p, o| serial(p, o),
    );
}

/// The three batched methods of a caster with its own `cast_batch_serial(&self, poses, out)`
/// and `scans_serial(&self, robots, scan, beams, out)`: the batch in chunks, one scan as a batch
/// of one, and many scans in chunks of `$poses_per_chunk` poses on the threads once the work
/// reaches `$min_beams` beams (measured per caster: the hand-off costs what it saves below).
macro_rules! batched_caster_methods {
    ($min_beams:expr, $poses_per_chunk:expr) => {
        /// Chunks of the caster's serial batch, in parallel with the `parallel` feature.
        fn cast_batch(&self, poses: &[Pose2], out: &mut [f32]) {
            crate::caster::batch_in_chunks(poses, out, |p, o| self.cast_batch_serial(p, o));
        }

        /// The caster's scan path for one pose: the scan's constants and the start computed
        /// once for every beam.
        fn expected_scan(
            &self,
            robot: &Pose2,
            scan: &ScanGeometry,
            beams: &[usize],
            out: &mut [f32],
        ) {
            assert_eq!(beams.len(), out.len(), "one output per beam");
            self.scans_serial(std::slice::from_ref(robot), scan, beams, out);
        }

        /// As [`RangeCaster::expected_scan`] for each pose, the scan's constants computed once;
        /// in parallel with the `parallel` feature.
        fn expected_scans(
            &self,
            robots: &[Pose2],
            scan: &ScanGeometry,
            beams: &[usize],
            out: &mut [f32],
        ) {
            crate::caster::scans_in_chunks(
                robots,
                beams.len(),
                out,
                $min_beams,
                $poses_per_chunk,
                |r, o| self.scans_serial(r, scan, beams, o),
            );
        }
    };
}
pub(crate) use batched_caster_methods;

/// Runs a batched expected-scan `serial` over `robots` (`beams` ranges each, pose after pose, in
/// `out`), in parallel chunks of `poses_per_chunk` poses with the `parallel` feature once the
/// work reaches `min_beams` beams: casters whose beams cost a few ns need thousands before the
/// threads' hand-off pays.
///
/// # Panics
/// If `out.len() != robots.len() * beams`.
#[inline]
pub(crate) fn scans_in_chunks(
    robots: &[Pose2],
    beams: usize,
    out: &mut [f32],
    min_beams: usize,
    poses_per_chunk: usize,
    serial: impl Fn(&[Pose2], &mut [f32]) + Sync + Send,
) {
    assert_eq!(
        out.len(),
        robots.len() * beams,
        "beams.len() outputs per pose"
    );
    let chunks = PoseChunks {
        per_pose: beams,
        serial_chunk: usize::MAX,
        parallel_chunk: poses_per_chunk,
        work_per_pose: beams,
        parallel_from: min_beams,
    };
    in_pose_chunks(robots, out, chunks, || (), |(), r, o| serial(r, o));
}

/// A range caster: given a world pose, the distance along its heading to the first obstacle.
///
/// The semantics are those of docs/architecture.md: from the pose's position along its heading, the distance in
/// metres to where the ray first enters an obstacle cell (0 if it starts in one), at most
/// [`RangeCaster::max_range`]; a ray that leaves the map, finds nothing, starts off the map, or
/// has a non-finite pose gives `max_range`. [`crate::ExactCaster`] computes exactly that; the other
/// casters approximate it, each documenting its error.
///
/// ```
/// use sensor_models_maps::{GridGeometry, OccupancyGrid, Pose2};
/// use sensor_models_raycast::{CasterOptions, ExactCaster, RangeCaster, UnknownCells};
/// let geometry = GridGeometry::new(100, 10, 0.1, Pose2::IDENTITY).unwrap();
/// let mut grid = OccupancyGrid::filled(geometry, 0);
/// grid.fill_rect(80, 0, 80, 9, 100); // a wall at x in [8.0, 8.1)
/// let caster = ExactCaster::new(&grid, 20.0, CasterOptions::default()).unwrap();
/// let r = caster.cast(&Pose2::new(1.05, 0.5, 0.0));
/// assert!((r - 6.95).abs() < 1e-5);
/// assert_eq!(caster.cast(&Pose2::new(1.05, 0.5, std::f64::consts::PI)), 20.0); // leaves the map
/// ```
pub trait RangeCaster: Send + Sync {
    /// The shared grid.
    fn cast_grid(&self) -> &CastGrid;

    /// The range in metres of a ray that starts on the grid (see [`CastGrid::ray`]).
    fn cast_ray(&self, ray: &GridRay) -> f32;

    /// A short name ("dda", "bresenham", ...).
    fn name(&self) -> &'static str;

    /// Heap memory in bytes, the shared grid included.
    fn memory_bytes(&self) -> usize;

    /// The range of a ray from grid point (u, v) (on the grid) at `heading` radians in the
    /// grid's frame, within [-4 pi, 4 pi]. By default it computes the direction and calls
    /// [`RangeCaster::cast_ray`]; casters that need only the heading (CDDT, LUT) skip the
    /// `sin_cos`.
    #[inline]
    fn cast_heading(&self, u: f64, v: f64, heading: f64) -> f32 {
        let (sin, cos) = sin_cos(heading);
        self.cast_ray(&GridRay {
            u,
            v,
            cos,
            sin,
            heading,
        })
    }

    /// The maximum range in metres.
    #[inline]
    fn max_range(&self) -> f32 {
        self.cast_grid().max_range()
    }

    /// The range from a world pose along its heading.
    #[inline]
    fn cast(&self, pose: &Pose2) -> f32 {
        match self.cast_grid().start(pose) {
            Some((u, v, heading)) => self.cast_heading(u, v, heading),
            None => self.max_range(),
        }
    }

    /// The range of every pose in `poses`, into `out` (same length); in parallel with the
    /// `parallel` feature.
    ///
    /// # Panics
    /// If the lengths differ (a programming error).
    fn cast_batch(&self, poses: &[Pose2], out: &mut [f32]) {
        assert_eq!(poses.len(), out.len(), "one output per pose");
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            if poses.len() >= 4096 {
                out.par_chunks_mut(1024)
                    .zip(poses.par_chunks(1024))
                    .for_each(|(o, p)| {
                        for (o, p) in o.iter_mut().zip(p) {
                            *o = self.cast(p);
                        }
                    });
                return;
            }
        }
        for (o, p) in out.iter_mut().zip(poses) {
            *o = self.cast(p);
        }
    }

    /// The expected ranges of the beams `beams` of a scan taken from `robot` (the sensor sits at
    /// the geometry's `sensor_pose`), into `out` (one per selected beam). Sines and cosines come
    /// from the geometry's table, rotated once by the robot's heading.
    ///
    /// # Panics
    /// If `out` and `beams` differ in length or a beam index is out of range.
    fn expected_scan(&self, robot: &Pose2, scan: &ScanGeometry, beams: &[usize], out: &mut [f32]) {
        assert_eq!(beams.len(), out.len(), "one output per beam");
        let grid = self.cast_grid();
        let sensor = scan.sensor_in_world(robot);
        if !sensor.is_finite() {
            out.fill(self.max_range());
            return;
        }
        let Some(start) = grid.ray_with_direction(sensor.x, sensor.y, 1.0, 0.0, 0.0) else {
            out.fill(self.max_range());
            return;
        };
        // Robot-frame directions rotate by the robot's heading, then into the grid's frame.
        let turn = wrap_angle(robot.theta - grid.geometry().origin().theta);
        let (st, ct) = sin_cos(turn);
        // Within [-4 pi, 4 pi] for any scan of at most a turn (cast_ray's bin range).
        let base = turn + wrap_angle(scan.sensor_pose().theta + scan.angle_min());
        let directions = scan.directions();
        for (o, &k) in out.iter_mut().zip(beams) {
            let [c, s] = directions[k];
            let ray = GridRay {
                u: start.u,
                v: start.v,
                cos: ct * c - st * s,
                sin: st * c + ct * s,
                heading: base + k as f64 * scan.angle_increment(),
            };
            *o = self.cast_ray(&ray);
        }
    }

    /// The expected scans of many robot poses (a particle cloud): `out` holds `beams.len()`
    /// ranges per pose, pose after pose; in parallel with the `parallel` feature.
    ///
    /// # Panics
    /// If `out.len() != robots.len() * beams.len()`.
    fn expected_scans(
        &self,
        robots: &[Pose2],
        scan: &ScanGeometry,
        beams: &[usize],
        out: &mut [f32],
    ) {
        let n = beams.len();
        // In parallel from 64 poses, 32 to a chunk.
        scans_in_chunks(robots, n, out, 64 * n, 32, |r, o| {
            for (o, r) in o.chunks_mut(n).zip(r) {
                self.expected_scan(r, scan, beams, o);
            }
        });
    }
}

/// Forwarding impls, so that a caster can be borrowed or shared: `&ExactCaster`,
/// `Box<dyn RangeCaster>` and `Arc<CddtCaster>` are casters too, and one caster serves two
/// scorers. Every method forwards, so a caster's own fast paths are kept.
macro_rules! forward_range_caster {
    ($($wrapper:ty),*) => {$(
        impl<T: RangeCaster + ?Sized> RangeCaster for $wrapper {
            #[inline]
            fn cast_grid(&self) -> &CastGrid {
                (**self).cast_grid()
            }
            #[inline]
            fn cast_ray(&self, ray: &GridRay) -> f32 {
                (**self).cast_ray(ray)
            }
            #[inline]
            fn name(&self) -> &'static str {
                (**self).name()
            }
            #[inline]
            fn memory_bytes(&self) -> usize {
                (**self).memory_bytes()
            }
            #[inline]
            fn cast_heading(&self, u: f64, v: f64, heading: f64) -> f32 {
                (**self).cast_heading(u, v, heading)
            }
            #[inline]
            fn max_range(&self) -> f32 {
                (**self).max_range()
            }
            #[inline]
            fn cast(&self, pose: &Pose2) -> f32 {
                (**self).cast(pose)
            }
            #[inline]
            fn cast_batch(&self, poses: &[Pose2], out: &mut [f32]) {
                (**self).cast_batch(poses, out)
            }
            #[inline]
            fn expected_scan(&self, robot: &Pose2, scan: &ScanGeometry, beams: &[usize], out: &mut [f32]) {
                (**self).expected_scan(robot, scan, beams, out)
            }
            #[inline]
            fn expected_scans(&self, robots: &[Pose2], scan: &ScanGeometry, beams: &[usize], out: &mut [f32]) {
                (**self).expected_scans(robots, scan, beams, out)
            }
        }
    )*};
}

forward_range_caster!(&T, Box<T>, std::sync::Arc<T>);
