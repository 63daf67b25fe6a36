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
use crate::occupancy::OccupancyGrid;

/// Options of the distance transform.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// "No obstacle in this column": larger than any real distance, and its square fits in f64 exactly.
const FAR: u32 = u32::MAX;

impl DistanceField {
    /// The exact, uncapped distance field of a grid; unknown cells are not obstacles.
    pub fn new(grid: &OccupancyGrid) -> Self {
        Self::with_options(grid, DistanceOptions::default())
    }

    /// The distance field of a grid with the given options.
    pub fn with_options(grid: &OccupancyGrid, options: DistanceOptions) -> Self {
        let mask = grid.occupancy_mask(options.unknown_is_occupied);
        Self::from_mask(*grid.geometry(), &mask, options.cap)
    }

    /// The distance field of a row-major obstacle mask (true = obstacle) of the geometry's size.
    ///
    /// # Panics
    /// If `obstacles.len()` is not the geometry's cell count (a programming error).
    pub fn from_mask(geometry: GridGeometry, obstacles: &[bool], cap: Option<f64>) -> Self {
        assert_eq!(obstacles.len(), geometry.len(), "mask size != grid size");
        let cap = cap.filter(|c| !c.is_nan()).map(|c| c.max(0.0) as f32);
        let (w, h) = (geometry.width(), geometry.height());
        let strips = column_pass(obstacles, w, h);
        let mut distances = vec![0.0f32; w * h];
        row_pass(
            &strips,
            w,
            geometry.resolution() as f32,
            cap,
            &mut distances,
        );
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

/// Column strips of the first pass: each holds, for a range of columns, the vertical distance
/// (in cells) to the nearest obstacle in the same column, row-major within the strip.
struct Strip {
    col0: usize,
    width: usize,
    g: Vec<u32>,
}

fn strip_count(width: usize) -> usize {
    #[cfg(feature = "parallel")]
    {
        let threads = rayon::current_num_threads();
        if threads > 1 && width >= 256 {
            return (threads * 2).min(width / 64).max(1);
        }
    }
    let _ = width;
    1
}

fn column_pass(obstacles: &[bool], w: usize, h: usize) -> Vec<Strip> {
    let n = strip_count(w);
    let bounds: Vec<(usize, usize)> = (0..n).map(|i| (i * w / n, (i + 1) * w / n)).collect();
    let one = |&(c0, c1): &(usize, usize)| {
        let sw = c1 - c0;
        let mut g = vec![FAR; sw * h];
        // Downward sweep: distance to the nearest obstacle at or below.
        for row in 0..h {
            let src = &obstacles[row * w + c0..row * w + c1];
            let (done, rest) = g.split_at_mut(row * sw);
            let cur = &mut rest[..sw];
            if row == 0 {
                for (c, &o) in cur.iter_mut().zip(src) {
                    *c = if o { 0 } else { FAR };
                }
            } else {
                let prev = &done[(row - 1) * sw..];
                for ((c, &o), &p) in cur.iter_mut().zip(src).zip(prev) {
                    *c = if o { 0 } else { p.saturating_add(1) };
                }
            }
        }
        // Upward sweep: the nearer of below and above.
        for row in (0..h.saturating_sub(1)).rev() {
            let (head, tail) = g.split_at_mut((row + 1) * sw);
            let cur = &mut head[row * sw..];
            let next = &tail[..sw];
            for (c, &nx) in cur.iter_mut().zip(next) {
                *c = (*c).min(nx.saturating_add(1));
            }
        }
        Strip {
            col0: c0,
            width: sw,
            g,
        }
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if n > 1 {
            return bounds.par_iter().map(one).collect();
        }
    }
    bounds.iter().map(one).collect()
}

/// Scratch space of the lower-envelope pass over one row.
struct Envelope {
    row: Vec<u32>,
    sites: Vec<u32>,
    bounds: Vec<f64>,
}

impl Envelope {
    fn new(w: usize) -> Self {
        Self {
            row: vec![0; w],
            sites: vec![0; w],
            bounds: vec![0.0; w + 1],
        }
    }

    /// Fills `out` with the distances (metres) of one row, from the column distances `g`.
    fn run(&mut self, g: &[u32], resolution: f32, cap: Option<f32>, out: &mut [f32]) {
        let w = g.len();
        let sq = |v: u32| {
            let v = f64::from(v);
            v * v
        };
        // Lower envelope of the parabolas y = (q - p)^2 + g(p)^2 over the sites p with finite g.
        let mut k: usize = 0;
        let mut have = false;
        for q in 0..w {
            if g[q] == FAR {
                continue;
            }
            let fq = sq(g[q]) + (q * q) as f64;
            if !have {
                have = true;
                self.sites[0] = q as u32;
                self.bounds[0] = f64::NEG_INFINITY;
                continue;
            }
            loop {
                let p = self.sites[k] as usize;
                let fp = sq(g[p]) + (p * p) as f64;
                let s = (fq - fp) / (2.0 * (q - p) as f64);
                if s <= self.bounds[k] {
                    // bounds[0] is -inf, so k never underflows.
                    k -= 1;
                } else {
                    k += 1;
                    self.sites[k] = q as u32;
                    self.bounds[k] = s;
                    break;
                }
            }
        }
        let cap = cap.unwrap_or(f32::INFINITY);
        if !have {
            out.fill(cap);
            return;
        }
        self.bounds[k + 1] = f64::INFINITY;
        let mut j = 0;
        for (q, o) in out.iter_mut().enumerate() {
            while self.bounds[j + 1] < q as f64 {
                j += 1;
            }
            let p = self.sites[j] as usize;
            let dq = q.abs_diff(p) as f64;
            let d2 = dq * dq + sq(g[p]);
            *o = ((d2.sqrt() as f32) * resolution).min(cap);
        }
    }
}

fn row_pass(strips: &[Strip], w: usize, resolution: f32, cap: Option<f32>, out: &mut [f32]) {
    let run_row = |env: &mut Envelope, row: usize, out_row: &mut [f32]| {
        if let [only] = strips {
            env.run(&only.g[row * w..(row + 1) * w], resolution, cap, out_row);
        } else {
            let mut buf = std::mem::take(&mut env.row);
            for s in strips {
                buf[s.col0..s.col0 + s.width]
                    .copy_from_slice(&s.g[row * s.width..(row + 1) * s.width]);
            }
            env.run(&buf, resolution, cap, out_row);
            env.row = buf;
        }
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if strips.len() > 1 {
            out.par_chunks_mut(w)
                .enumerate()
                .for_each_init(|| Envelope::new(w), |env, (row, o)| run_row(env, row, o));
            return;
        }
    }
    let mut env = Envelope::new(w);
    for (row, o) in out.chunks_mut(w).enumerate() {
        run_row(&mut env, row, o);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::Pose2;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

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
            DistanceOptions {
                cap: Some(2.5),
                unknown_is_occupied: false,
            },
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
        let opts = DistanceOptions {
            cap: None,
            unknown_is_occupied: true,
        };
        assert_eq!(
            DistanceField::with_options(&grid, opts).distances(),
            &[2.0, 1.0, 0.0, 1.0, 0.0]
        );
    }
}
