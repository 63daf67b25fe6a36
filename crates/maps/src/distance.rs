//! The exact Euclidean distance transform: [`DistanceField`].
//!
//! Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions" (Theory of Computing,
//! 2012): the squared Euclidean distance transform is separable. A first pass along each column
//! finds the distance to the nearest occupied cell in that column; a second pass along each row
//! takes the lower envelope of the parabolas `(q - p)^2 + g(p)^2`. Both passes are linear, and the
//! result is exact: integer squared distances in cell units, then one square root per cell.
//!
//! The column pass runs row by row (contiguous memory, vectorizable); with the `parallel`
//! feature it splits the columns into strips and the row pass splits the rows, on rayon.

use crate::grid::GridGeometry;
use crate::occupancy::{OCCUPIED_THRESHOLD, OccupancyGrid};

/// Options of the distance transform.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct DistanceOptions {
    /// Distances above this many metres are stored as the cap (Beluga and AMCL cap theirs at a
    /// few metres). `None`: exact everywhere.
    pub cap: Option<f64>,
    /// Treat unknown cells as obstacles. Default false: only cells >= 65 are obstacles.
    pub unknown_is_occupied: bool,
}

/// Euclidean distance in metres (f32) from each cell centre to the nearest occupied cell centre,
/// 0 on occupied cells.
///
/// On a grid with no occupied cell every distance is `+inf` (or the cap, when one is set): there
/// is nothing to be near.
///
/// ```
/// use sensor_models_maps::{DistanceField, GridGeometry, OccupancyGrid, Pose2};
/// let geometry = GridGeometry::new(20, 20, 0.1, Pose2::IDENTITY).unwrap();
/// let mut grid = OccupancyGrid::filled(geometry, 0);
/// grid.set(10, 10, 100);
/// let field = DistanceField::new(&grid);
/// assert_eq!(field.get(10, 10), 0.0);
/// assert!((field.get(13, 14) - 0.5).abs() < 1e-6); // a 3-4-5 triangle of 0.1 m cells
/// assert!((field.at_world(1.05, 1.25).unwrap() - 0.2).abs() < 1e-6);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceField {
    geometry: GridGeometry,
    distances: Vec<f32>,
    cap: Option<f32>,
}

/// A column distance in cells: u16 for grids under 65535 rows (half the memory traffic), else u32.
/// `FAR` ("no obstacle in this column") is the type's maximum.
trait ColumnDistance: Copy + Send + Sync + PartialEq + Ord + 'static {
    const FAR: Self;
    const ZERO: Self;
    fn plus_one(self) -> Self;
    fn to_f64(self) -> f64;
}

impl ColumnDistance for u16 {
    const FAR: Self = u16::MAX;
    const ZERO: Self = 0;
    #[inline(always)]
    fn plus_one(self) -> Self {
        self.saturating_add(1)
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl ColumnDistance for u32 {
    const FAR: Self = u32::MAX;
    const ZERO: Self = 0;
    #[inline(always)]
    fn plus_one(self) -> Self {
        self.saturating_add(1)
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl DistanceField {
    /// The exact, uncapped distance field of a grid; unknown cells are not obstacles.
    pub fn new(grid: &OccupancyGrid) -> Self {
        Self::with_options(grid, DistanceOptions::default())
    }

    /// The distance field of a grid with the given options.
    pub fn with_options(grid: &OccupancyGrid, options: DistanceOptions) -> Self {
        let unknown = options.unknown_is_occupied;
        let obstacle = move |v: i8| v >= OCCUPIED_THRESHOLD || (unknown && v < 0);
        Self::compute(*grid.geometry(), grid.data(), obstacle, options.cap)
    }

    /// The distance field of a row-major obstacle mask (true = obstacle) of the geometry's size.
    ///
    /// # Panics
    /// If `obstacles.len()` is not the geometry's cell count (a programming error).
    pub fn from_mask(geometry: GridGeometry, obstacles: &[bool], cap: Option<f64>) -> Self {
        assert_eq!(obstacles.len(), geometry.len(), "mask size != grid size");
        Self::compute(geometry, obstacles, |o| o, cap)
    }

    fn compute<T: Copy + Sync>(
        geometry: GridGeometry,
        cells: &[T],
        obstacle: impl Fn(T) -> bool + Sync,
        cap: Option<f64>,
    ) -> Self {
        let cap = cap.filter(|c| !c.is_nan()).map(|c| c.max(0.0) as f32);
        let (w, h) = (geometry.width(), geometry.height());
        let mut distances = vec![0.0f32; w * h];
        let resolution = geometry.resolution() as f32;
        // A column distance never exceeds the height, so u16 holds it below 65535 rows.
        if h < usize::from(u16::MAX) {
            transform::<T, u16>(cells, &obstacle, w, h, resolution, cap, &mut distances);
        } else {
            transform::<T, u32>(cells, &obstacle, w, h, resolution, cap, &mut distances);
        }
        Self {
            geometry,
            distances,
            cap,
        }
    }

    /// The geometry of the field (that of its grid).
    #[inline]
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The distances in metres, row-major, row 0 at the bottom.
    #[inline]
    pub fn distances(&self) -> &[f32] {
        &self.distances
    }

    /// The cap in metres, if one was set.
    #[inline]
    pub fn cap(&self) -> Option<f32> {
        self.cap
    }

    /// The distance at a cell. Panics if the cell is off the grid.
    #[inline]
    pub fn get(&self, col: usize, row: usize) -> f32 {
        self.distances[self.geometry.index(col, row)]
    }

    /// The distance of the cell that contains a world point, or `None` off the grid.
    #[inline]
    pub fn at_world(&self, x: f64, y: f64) -> Option<f32> {
        self.geometry
            .world_to_index(x, y)
            .map(|i| self.distances[i])
    }

    /// The largest finite distance in the field (0 when there is none).
    pub fn max_finite(&self) -> f32 {
        self.distances
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f32::max)
    }

    /// Heap memory of the field in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.distances.len() * std::mem::size_of::<f32>()
    }
}

/// Column strips of the parallel first pass: each holds, for a range of columns, the vertical
/// distance (in cells) to the nearest obstacle in the same column, row-major within the strip.
#[cfg(feature = "parallel")]
struct Strip<D> {
    col0: usize,
    width: usize,
    g: Vec<D>,
}

/// Maps smaller than this many cells are transformed on one thread even with `parallel`: on the
/// project's 2-vCPU machine the threads' start-up outweighs the work below it (the office map,
/// 0.12 M cells, ran 20% slower in parallel; W3's 1 M cells gained 5%, within noise; 16 M
/// cells gained 16%; docs/benchmarks.md).
#[cfg(feature = "parallel")]
const PARALLEL_MIN_CELLS: usize = 1 << 21;

/// Column strips for the parallel transform of a `width` x `height` map (1: serial).
#[cfg(feature = "parallel")]
fn strip_count(width: usize, height: usize) -> usize {
    // The size first: asking for the thread count starts rayon's pool.
    if width >= 256 && width * height >= PARALLEL_MIN_CELLS {
        let threads = rayon::current_num_threads();
        if threads > 1 {
            return (threads * 2).min(width / 64).max(1);
        }
    }
    1
}

/// Both passes, into `out`: on one thread (the code is the same with or without the `parallel`
/// feature, which matters: parallel branches inside the passes slowed the serial transform by
/// 25%, measured), or, for maps of [`PARALLEL_MIN_CELLS`] and more with `parallel`, over
/// column strips and rows in parallel.
#[allow(clippy::too_many_arguments)]
fn transform<T: Copy + Sync, D: ColumnDistance>(
    cells: &[T],
    obstacle: &(impl Fn(T) -> bool + Sync),
    w: usize,
    h: usize,
    resolution: f32,
    cap: Option<f32>,
    out: &mut [f32],
) {
    #[cfg(feature = "parallel")]
    {
        let n = strip_count(w, h);
        if n > 1 {
            parallel_transform::<T, D>(cells, obstacle, w, h, n, resolution, cap, out);
            return;
        }
    }
    let g = column_strip::<T, D>(cells, obstacle, w, h, (0, w));
    envelope_rows(&g, w, resolution, cap, out);
}

/// The serial second pass: every row's lower envelope from the column distances `g`. Out of
/// line: inlined into [`transform`] it ran 5% slower (measured).
#[inline(never)]
fn envelope_rows<D: ColumnDistance>(
    g: &[D],
    w: usize,
    resolution: f32,
    cap: Option<f32>,
    out: &mut [f32],
) {
    let mut env = Envelope::<D>::new(w);
    for (row, o) in out.chunks_mut(w).enumerate() {
        env.run(&g[row * w..(row + 1) * w], resolution, cap, o);
    }
}

/// [`transform`] over `n` column strips and the rows, in parallel.
#[cfg(feature = "parallel")]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn parallel_transform<T: Copy + Sync, D: ColumnDistance>(
    cells: &[T],
    obstacle: &(impl Fn(T) -> bool + Sync),
    w: usize,
    h: usize,
    n: usize,
    resolution: f32,
    cap: Option<f32>,
    out: &mut [f32],
) {
    use rayon::prelude::*;
    let strips: Vec<Strip<D>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (c0, c1) = (i * w / n, (i + 1) * w / n);
            Strip {
                col0: c0,
                width: c1 - c0,
                g: column_strip(cells, obstacle, w, h, (c0, c1)),
            }
        })
        .collect();
    out.par_chunks_mut(w).enumerate().for_each_init(
        || Envelope::<D>::new(w),
        |env, (row, o)| {
            let mut buf = std::mem::take(&mut env.row);
            for s in &strips {
                buf[s.col0..s.col0 + s.width]
                    .copy_from_slice(&s.g[row * s.width..(row + 1) * s.width]);
            }
            env.run(&buf, resolution, cap, o);
            env.row = buf;
        },
    );
}

/// The column pass over columns `c0..c1` of cells `cells` (row-major, `w` wide), `obstacle`
/// deciding each cell: for each cell, the vertical distance (in cells) to the nearest obstacle in
/// its column, row-major over the strip's columns.
#[inline(always)]
fn column_strip<T: Copy, D: ColumnDistance>(
    cells: &[T],
    obstacle: &impl Fn(T) -> bool,
    w: usize,
    h: usize,
    (c0, c1): (usize, usize),
) -> Vec<D> {
    let sw = c1 - c0;
    // Zeroed pages come from the allocator for free; every entry is written below.
    let mut g = vec![D::ZERO; sw * h];
    // Upward sweep: distance to the nearest obstacle at or below.
    for row in 0..h {
        let src = &cells[row * w + c0..row * w + c1];
        let (done, rest) = g.split_at_mut(row * sw);
        let cur = &mut rest[..sw];
        if row == 0 {
            for (c, &o) in cur.iter_mut().zip(src) {
                *c = if obstacle(o) { D::ZERO } else { D::FAR };
            }
        } else {
            let prev = &done[(row - 1) * sw..];
            for ((c, &o), &p) in cur.iter_mut().zip(src).zip(prev) {
                *c = if obstacle(o) { D::ZERO } else { p.plus_one() };
            }
        }
    }
    // Downward sweep: the nearer of below and above.
    for row in (0..h.saturating_sub(1)).rev() {
        let (head, tail) = g.split_at_mut((row + 1) * sw);
        let cur = &mut head[row * sw..];
        let next = &tail[..sw];
        for (c, &nx) in cur.iter_mut().zip(next) {
            *c = (*c).min(nx.plus_one());
        }
    }
    g
}

/// Scratch space of the lower-envelope pass over one row.
struct Envelope<D> {
    /// A row gathered from the strips (the parallel transform's).
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    row: Vec<D>,
    /// Sites (columns) of the parabolas in the envelope.
    sites: Vec<u32>,
    /// `g(p)^2 + p^2` of each site.
    heights: Vec<f64>,
    /// Where parabola k starts to win, as the fraction `numer[k] / denom[k]` (denom > 0);
    /// entry 0 stands for -inf and is never read.
    numer: Vec<f64>,
    denom: Vec<f64>,
    /// Squared distances of the row, in cells^2.
    d2: Vec<f32>,
}

impl<D: ColumnDistance> Envelope<D> {
    fn new(w: usize) -> Self {
        Self {
            row: vec![D::ZERO; w],
            sites: vec![0; w],
            heights: vec![0.0; w],
            numer: vec![0.0; w],
            denom: vec![1.0; w],
            d2: vec![0.0; w],
        }
    }

    /// Fills `out` with the distances (metres) of one row, from the column distances `g`.
    ///
    /// The intersections of parabolas are compared as cross-multiplied fractions, with no
    /// division; every product is a whole number below 2^53 (and so exact in f64) while the
    /// grid's sides stay below 2^17 cells.
    fn run(&mut self, g: &[D], resolution: f32, cap: Option<f32>, out: &mut [f32]) {
        let w = g.len();
        let sq = |v: D| {
            let v = v.to_f64();
            v * v
        };
        // Lower envelope of the parabolas y = (q - p)^2 + g(p)^2 over the sites p with finite g.
        let mut k: usize = 0;
        let mut have = false;
        for (q, &gq) in g.iter().enumerate() {
            if gq == D::FAR {
                continue;
            }
            let qf = q as f64;
            let fq = sq(gq) + qf * qf;
            if !have {
                have = true;
                self.sites[0] = q as u32;
                self.heights[0] = fq;
                continue;
            }
            loop {
                let p = f64::from(self.sites[k]);
                let num = fq - self.heights[k];
                let den = 2.0 * (qf - p);
                // s = num / den <= numer[k] / denom[k]: parabola k never wins; drop it.
                if k > 0 && num * self.denom[k] <= self.numer[k] * den {
                    k -= 1;
                } else {
                    k += 1;
                    self.sites[k] = q as u32;
                    self.heights[k] = fq;
                    self.numer[k] = num;
                    self.denom[k] = den;
                    break;
                }
            }
        }
        let cap = cap.unwrap_or(f32::INFINITY);
        if !have {
            out.fill(cap);
            return;
        }
        let mut j = 0;
        for (q, d2) in self.d2[..w].iter_mut().enumerate() {
            let qf = q as f64;
            while j < k && self.numer[j + 1] < qf * self.denom[j + 1] {
                j += 1;
            }
            let p = f64::from(self.sites[j]);
            *d2 = ((qf - p) * (qf - p) + self.heights[j] - p * p) as f32;
        }
        for (o, &d2) in out.iter_mut().zip(&self.d2[..w]) {
            *o = (d2.sqrt() * resolution).min(cap);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use sensor_models_core::Pose2;

    /// All-pairs reference: the distance from each cell centre to every obstacle centre.
    fn brute_force(mask: &[bool], w: usize, h: usize, res: f64, cap: Option<f64>) -> Vec<f64> {
        let obstacles: Vec<(f64, f64)> = (0..w * h)
            .filter(|&i| mask[i])
            .map(|i| ((i % w) as f64, (i / w) as f64))
            .collect();
        (0..w * h)
            .map(|i| {
                let (c, r) = ((i % w) as f64, (i / w) as f64);
                let d = obstacles
                    .iter()
                    .map(|&(oc, or)| (oc - c).hypot(or - r) * res)
                    .fold(f64::INFINITY, f64::min);
                cap.map_or(d, |cap| d.min(cap))
            })
            .collect()
    }

    #[test]
    fn equals_brute_force_on_random_grids() {
        let mut rng = StdRng::seed_from_u64(7);
        for trial in 0..60 {
            let w = rng.random_range(1..40);
            let h = rng.random_range(1..40);
            let density = [0.0, 0.002, 0.02, 0.1, 0.5, 1.0][trial % 6];
            let mask: Vec<bool> = (0..w * h).map(|_| rng.random_bool(density)).collect();
            let res = 0.05 + trial as f64 * 0.01;
            let cap = if trial % 2 == 0 { None } else { Some(0.3) };
            let geometry = GridGeometry::new(w, h, res, Pose2::new(1.0, -2.0, 0.4)).unwrap();
            let field = DistanceField::from_mask(geometry, &mask, cap);
            let expect = brute_force(&mask, w, h, res, cap);
            for (i, (&got, &want)) in field.distances().iter().zip(&expect).enumerate() {
                if want.is_infinite() {
                    assert!(got.is_infinite(), "trial {trial} cell {i}: {got} vs inf");
                } else {
                    let tol = 1e-6 * want.max(1.0);
                    assert!(
                        (f64::from(got) - want).abs() <= tol,
                        "trial {trial} ({w}x{h}) cell {i}: {got} vs {want}"
                    );
                }
            }
        }
    }

    /// The parallel transform (maps of PARALLEL_MIN_CELLS and more) against brute force over
    /// a sparse set of obstacles: 2048 x 1024 cells, 40 obstacles.
    #[cfg(feature = "parallel")]
    #[test]
    fn parallel_transform_equals_brute_force() {
        let (w, h) = (2048usize, 1024usize);
        assert!(w * h >= PARALLEL_MIN_CELLS);
        let mut rng = StdRng::seed_from_u64(77);
        let mut mask = vec![false; w * h];
        let sites: Vec<(usize, usize)> = (0..40)
            .map(|_| (rng.random_range(0..w), rng.random_range(0..h)))
            .collect();
        for &(c, r) in &sites {
            mask[r * w + c] = true;
        }
        let g = GridGeometry::new(w, h, 0.05, Pose2::IDENTITY).unwrap();
        let field = DistanceField::from_mask(g, &mask, None);
        for (i, &d) in field.distances().iter().enumerate().step_by(7) {
            let (c, r) = ((i % w) as f64, (i / w) as f64);
            let want = sites
                .iter()
                .map(|&(sc, sr)| (c - sc as f64).hypot(r - sr as f64))
                .fold(f64::INFINITY, f64::min)
                * 0.05;
            assert!(
                (f64::from(d) - want).abs() < 1e-4,
                "cell {i}: {d} vs {want}"
            );
        }
    }

    #[test]
    fn wide_grid_equals_brute_force() {
        // Wide enough for the parallel path's column strips (with the `parallel` feature).
        let mut rng = StdRng::seed_from_u64(11);
        let (w, h) = (700, 23);
        let mask: Vec<bool> = (0..w * h).map(|_| rng.random_bool(0.002)).collect();
        let geometry = GridGeometry::new(w, h, 0.05, Pose2::IDENTITY).unwrap();
        let field = DistanceField::from_mask(geometry, &mask, None);
        let expect = brute_force(&mask, w, h, 0.05, None);
        for (i, (&got, &want)) in field.distances().iter().zip(&expect).enumerate() {
            assert!(
                (f64::from(got) - want).abs() <= 1e-6 * want.max(1.0),
                "cell {i}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn tall_grid_uses_wide_column_distances() {
        // 70,000 rows: column distances beyond u16, in a 2 x 70000 grid with two obstacles.
        let (w, h) = (2, 70_000);
        let mut mask = vec![false; w * h];
        mask[0] = true; // (0, 0)
        mask[(h - 1) * w + 1] = true; // (1, h - 1)
        let geometry = GridGeometry::new(w, h, 1.0, Pose2::IDENTITY).unwrap();
        let field = DistanceField::from_mask(geometry, &mask, None);
        for row in [0usize, 1, 40_000, 69_998, 69_999] {
            for col in 0..2usize {
                let a = (col as f64).hypot(row as f64);
                let b = ((1 - col) as f64).hypot((h - 1 - row) as f64);
                let want = a.min(b);
                let got = f64::from(field.get(col, row));
                assert!(
                    (got - want).abs() <= 1e-6 * want.max(1.0),
                    "({col}, {row}): {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn empty_map_is_infinite_or_capped() {
        let g = GridGeometry::new(5, 4, 1.0, Pose2::IDENTITY).unwrap();
        let grid = OccupancyGrid::filled(g, 0);
        assert!(
            DistanceField::new(&grid)
                .distances()
                .iter()
                .all(|d| d.is_infinite())
        );
        let capped = DistanceField::with_options(
            &grid,
            DistanceOptions::default()
                .with_cap(Some(2.5))
                .with_unknown_is_occupied(false),
        );
        assert!(capped.distances().iter().all(|&d| d == 2.5));
    }

    #[test]
    fn unknown_as_obstacle() {
        let g = GridGeometry::new(5, 1, 1.0, Pose2::IDENTITY).unwrap();
        let grid = OccupancyGrid::new(g, vec![0, 0, -1, 0, 100]).unwrap();
        assert_eq!(
            DistanceField::new(&grid).distances(),
            &[4.0, 3.0, 2.0, 1.0, 0.0]
        );
        let opts = DistanceOptions::default()
            .with_cap(None)
            .with_unknown_is_occupied(true);
        assert_eq!(
            DistanceField::with_options(&grid, opts).distances(),
            &[2.0, 1.0, 0.0, 1.0, 0.0]
        );
    }
}

sensor_models_core::option_setters!(DistanceOptions {
    with_cap => cap: Option<f64>,
    with_unknown_is_occupied => unknown_is_occupied: bool,
});
