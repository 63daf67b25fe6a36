//! Workload loaders shared by the benches and the report binaries (the workloads are defined
//! in `benches/README.md`).
//!
//! The standard workloads live outside the repository: `SENSOR_MODELS_DATA_DIR` names the data
//! folder and `SENSOR_MODELS_BENCH_DIR` the W3 folder (by default the `shared/` folder beside
//! the repository, where this project's machines keep them). A bench whose workload is
//! missing says so and skips it, so that `cargo bench` still runs on a fresh clone.

use std::f64::consts::TAU;
use std::path::PathBuf;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models::maps::{GridGeometry, OccupancyGrid, Pose2};
use sensor_models::raycast::{RangeScan, ScanGeometry, ScanLayout};

fn shared() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared"))
}

/// The folder that holds the standard workloads.
pub fn bench_dir() -> PathBuf {
    std::env::var_os("SENSOR_MODELS_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| shared().join("bench"))
}

/// The folder of the shared real data.
pub fn data_dir() -> PathBuf {
    std::env::var_os("SENSOR_MODELS_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| shared().join("data"))
}

/// W3's map: `cluster-2000x60/map_int8.bin`, 1000 x 1000 cells at 0.05 m, row 0 at the bottom.
pub fn w3_map() -> Option<OccupancyGrid> {
    let bytes = std::fs::read(bench_dir().join("cluster-2000x60/map_int8.bin")).ok()?;
    if bytes.len() != 1_000_000 {
        return None;
    }
    let geometry = GridGeometry::new(1000, 1000, 0.05, Pose2::IDENTITY).ok()?;
    OccupancyGrid::new(geometry, bytes.into_iter().map(|b| b as i8).collect()).ok()
}

/// W1/W2's map: range_libc's basement at 0.05 m, occupied where grey < 128, rows flipped.
/// Also returns the "white" (grey >= 250) cells that W1's random rays start in.
pub fn basement() -> Option<(OccupancyGrid, Vec<(usize, usize)>)> {
    let path = data_dir().join("maps/range_libc/basement_hallways_5cm.png");
    let img = image::open(path).ok()?.to_luma8();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let geometry = GridGeometry::new(w, h, 0.05, Pose2::IDENTITY).ok()?;
    let mut data = vec![0i8; w * h];
    let mut white = Vec::new();
    for (x, y, p) in img.enumerate_pixels() {
        let row = h - 1 - y as usize;
        let col = x as usize;
        data[row * w + col] = if p.0[0] < 128 { 100 } else { 0 };
        if p.0[0] >= 250 {
            white.push((col, row));
        }
    }
    Some((OccupancyGrid::new(geometry, data).ok()?, white))
}

/// W1 `grid`: every 10th cell centre x 40 headings (576,000 rays on the basement).
pub fn w1_grid_rays(grid: &OccupancyGrid) -> Vec<Pose2> {
    let g = grid.geometry();
    let mut rays = Vec::new();
    for row in (0..g.height()).step_by(10) {
        for col in (0..g.width()).step_by(10) {
            let [x, y] = g.cell_center(col, row);
            for i in 0..40 {
                rays.push(Pose2::new(x, y, i as f64 * TAU / 40.0));
            }
        }
    }
    rays
}

/// W1 `random_free`: `n` rays from uniform points in uniformly chosen white cells, uniform
/// headings, seeded.
pub fn w1_random_free_rays(
    grid: &OccupancyGrid,
    white: &[(usize, usize)],
    n: usize,
    seed: u64,
) -> Vec<Pose2> {
    let g = grid.geometry();
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let (col, row) = white[rng.random_range(0..white.len())];
            let u = col as f64 + rng.random_range(0.0..1.0);
            let v = row as f64 + rng.random_range(0.0..1.0);
            let [x, y] = g.grid_to_world(u, v);
            Pose2::new(x, y, rng.random_range(0.0..TAU))
        })
        .collect()
}

/// W2's particles: `n` poses uniform over white cells, uniform heading, seeded.
pub fn w2_particles(
    grid: &OccupancyGrid,
    white: &[(usize, usize)],
    n: usize,
    seed: u64,
) -> Vec<Pose2> {
    w1_random_free_rays(grid, white, n, seed)
}

/// W2's scan: 1081 beams over 270 degrees (-135 to +135), 10 m max range.
pub fn w2_scan() -> ScanGeometry {
    let fov = 270.0f64.to_radians();
    ScanGeometry::new(ScanLayout {
        angle_min: -fov / 2.0,
        angle_increment: fov / 1080.0,
        beam_count: 1081,
        range_min: 0.0,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .expect("a valid scan geometry")
}

/// W3's particles (`particles.csv`) and scan (`scan.csv`: angle, range per beam).
pub fn w3_cloud() -> Option<(Vec<Pose2>, Vec<f64>, Vec<f32>)> {
    let read =
        |name: &str| std::fs::read_to_string(bench_dir().join("cluster-2000x60").join(name)).ok();
    let parse = |text: String| -> Vec<Vec<f64>> {
        text.lines()
            .skip(1)
            .map(|l| l.split(',').filter_map(|v| v.trim().parse().ok()).collect())
            .filter(|v: &Vec<f64>| !v.is_empty())
            .collect()
    };
    let particles: Vec<Pose2> = parse(read("particles.csv")?)
        .into_iter()
        .filter(|v| v.len() >= 3)
        .map(|v| Pose2::new(v[0], v[1], v[2]))
        .collect();
    let scan = parse(read("scan.csv")?);
    let angles = scan.iter().map(|v| v[0]).collect();
    let ranges = scan.iter().map(|v| v[1] as f32).collect();
    Some((particles, angles, ranges))
}

/// W3's scan as a [`RangeScan`] from [`w3_cloud`]'s angles and ranges: evenly spaced from the
/// first angle, 30 m range (misses are max-range readings), the sensor at the robot's origin.
pub fn w3_scan(angles: &[f64], ranges: Vec<f32>) -> RangeScan {
    let increment = if angles.len() > 1 {
        angles[1] - angles[0]
    } else {
        0.0
    };
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: angles[0],
        angle_increment: increment,
        beam_count: ranges.len(),
        range_min: 0.0,
        range_max: 30.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .expect("W3's scan geometry");
    RangeScan::new(geometry, ranges).expect("one reading per beam")
}

/// Accuracy of `ranges` against `exact` on the rays whose exact range is below `max_range`:
/// (median, p90, share above 5 cells), errors in cells of `resolution` metres.
pub fn error_stats(
    ranges: &[f32],
    exact: &[f32],
    max_range: f32,
    resolution: f64,
) -> (f64, f64, f64) {
    let mut errors: Vec<f64> = ranges
        .iter()
        .zip(exact)
        .filter(|&(_, &e)| e < max_range)
        .map(|(&r, &e)| f64::from((r - e).abs()) / resolution)
        .collect();
    if errors.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let big = errors.iter().filter(|&&e| e > 5.0).count() as f64 / n as f64;
    (errors[n / 2], errors[(n * 9) / 10], big)
}

/// A stand-in sensor table for W2 until the beam crate's own: ln p(z | z*) of a Gaussian-plus-
/// uniform mixture over whole cells, `[z* cell * n + z cell]`, like range_libc's sensor table.
pub struct SensorTable {
    n: usize,
    inv_res: f32,
    table: Vec<f32>,
}

impl SensorTable {
    /// A table for ranges up to `max_range` metres at `resolution` metres per entry.
    pub fn new(max_range: f32, resolution: f32) -> Self {
        let n = (max_range / resolution).ceil() as usize + 1;
        let sigma = 4.0f32; // cells
        let mut table = vec![0.0; n * n];
        for zs in 0..n {
            for z in 0..n {
                let d = (z as f32 - zs as f32) / sigma;
                let p = 0.9 * (-0.5 * d * d).exp() / (sigma * 2.5066) + 0.1 / n as f32;
                table[zs * n + z] = p.ln();
            }
        }
        Self {
            n,
            inv_res: 1.0 / resolution,
            table,
        }
    }

    /// ln p(z | z*) for ranges in metres.
    #[inline]
    pub fn log_p(&self, z_star: f32, z: f32) -> f32 {
        // i32 conversions: a saturating float-to-usize costs several instructions more.
        let last = self.n as i32 - 1;
        let a = ((z_star * self.inv_res) as i32).clamp(0, last) as usize;
        let b = ((z * self.inv_res) as i32).clamp(0, last) as usize;
        self.table[a * self.n + b]
    }
}

/// An `n` x `n` map at 0.05 m: border walls and random boxes (2 to 100 cells a side, one per
/// 40,000 cells: 400 on 4000 x 4000), seeded.
pub fn random_boxes_map(n: usize, seed: u64) -> OccupancyGrid {
    let geometry = GridGeometry::new(n, n, 0.05, Pose2::IDENTITY).expect("valid geometry");
    let mut grid = OccupancyGrid::filled(geometry, 0);
    grid.fill_rect(0, 0, n - 1, 1, 100);
    grid.fill_rect(0, n - 2, n - 1, n - 1, 100);
    grid.fill_rect(0, 0, 1, n - 1, 100);
    grid.fill_rect(n - 2, 0, n - 1, n - 1, 100);
    let mut rng = StdRng::seed_from_u64(seed);
    let side = 100.min(n / 4);
    for _ in 0..(n * n / 40_000).max(1) {
        let c = rng.random_range(0..n - side);
        let r = rng.random_range(0..n - side);
        let (w, h) = (rng.random_range(2..side), rng.random_range(2..side));
        grid.fill_rect(c, r, c + w, r + h, 100);
    }
    grid
}

/// The numbers of a whitespace-separated text table (MRCLAM's and Plaza's `.dat` / `.txt`
/// files), one row per line, `#` comments and blank lines skipped; exits 2 naming the file if
/// it cannot be read (the report binaries' input).
pub fn number_rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
        eprintln!("{}: {e}", path.display());
        std::process::exit(2)
    });
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .filter_map(|v| v.parse().ok())
                .collect()
        })
        .collect()
}

/// The pose at time `t` interpolated linearly (heading along the shorter arc) in a ground-truth
/// table of rows `[t, x, y, theta, ...]` sorted by time (MRCLAM's Vicon, Plaza's GPS), or `None`
/// outside it.
pub fn pose_at(truth: &[Vec<f64>], t: f64) -> Option<Pose2> {
    let i = truth.partition_point(|r| r[0] < t);
    if i == 0 || i >= truth.len() {
        return None;
    }
    let (a, b) = (&truth[i - 1], &truth[i]);
    let f = (t - a[0]) / (b[0] - a[0]).max(1e-9);
    Some(Pose2::new(
        a[1] + f * (b[1] - a[1]),
        a[2] + f * (b[2] - a[2]),
        sensor_models::maps::wrap_angle(a[3] + f * sensor_models::maps::wrap_angle(b[3] - a[3])),
    ))
}
