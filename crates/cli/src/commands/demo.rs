//! `sensor-models demo`: the main job on the built-in office map.
//!
//! 1. The beam model's density (chapter 6's picture), as SVG.
//! 2. A robot at a true pose: a 360-beam scan sampled from the beam model (short readings from
//!    people in front of walls, max-range failures, random returns) and its pillar observations.
//! 3. A dense grid of poses over the whole map (every 0.1 m, the best of 36 headings), scored with
//!    the beam model, the likelihood field and the landmark model, drawn as heat maps.
//! 4. Per model: the best pose's error, the time per pose, particle-beams per second.
//! 5. The beam parameters learned by EM from scans simulated along a path, beside the truth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use image::{Rgb, RgbImage};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde_json::json;

use sensor_models::beam::{
    BeamModel, BeamParams, BeamScorer, Evaluation, LearnOptions, learn, pairs_from_scans,
};
use sensor_models::features::{FeatureModel, LandmarkParams, Measurement};
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::maps::{
    CellState, DistanceField, OccupancyGrid, OfficeMap, Pose2, office, save_map,
};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeCaster, RangeScan, ScanGeometry, ScanLayout,
    build_caster,
};
use sensor_models::{BeamScanModel, ScanModel};

use crate::commands::map::{print_summary, summary};
use crate::error::CliError;
use crate::input::write_text;
use crate::render::{plot_beam_density, ramp, save_distance_png, save_map_png};

/// The true pose of the demo's robot: in the corridor, facing north-east.
const TRUTH: Pose2 = Pose2::new(6.2, 7.3, 0.6);
/// Grid step of the scored poses, metres.
const STEP: f64 = 0.1;
/// Headings per grid position.
const HEADINGS: usize = 36;

fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg:>24} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// The score of every grid position (best over headings), row-major, `cols` wide.
struct Scores {
    cols: usize,
    rows: usize,
    best: Vec<f64>,
    best_heading: Vec<f64>,
    seconds: f64,
    poses: usize,
}

fn grid_poses(row: usize, cols: usize) -> Vec<Pose2> {
    let y = (row as f64 + 0.5) * STEP;
    (0..cols)
        .flat_map(|c| {
            let x = (c as f64 + 0.5) * STEP;
            (0..HEADINGS).map(move |h| {
                Pose2::new(
                    x,
                    y,
                    -std::f64::consts::PI + h as f64 * std::f64::consts::TAU / HEADINGS as f64,
                )
            })
        })
        .collect()
}

fn score_grid(
    grid: &OccupancyGrid,
    name: &str,
    mut score_row: impl FnMut(&[Pose2], &mut [f64]),
) -> Scores {
    let [w, h] = grid.geometry().extent();
    let (cols, rows) = ((w / STEP).round() as usize, (h / STEP).round() as usize);
    let bar = progress(rows as u64, name);
    let mut best = vec![f64::NEG_INFINITY; cols * rows];
    let mut best_heading = vec![0.0; cols * rows];
    let started = Instant::now();
    let mut out = vec![0.0; cols * HEADINGS];
    for row in 0..rows {
        let poses = grid_poses(row, cols);
        score_row(&poses, &mut out);
        for c in 0..cols {
            for k in 0..HEADINGS {
                let v = out[c * HEADINGS + k];
                if v > best[row * cols + c] {
                    best[row * cols + c] = v;
                    best_heading[row * cols + c] = poses[c * HEADINGS + k].theta;
                }
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Scores {
        cols,
        rows,
        best,
        best_heading,
        seconds: started.elapsed().as_secs_f64(),
        poses: cols * rows * HEADINGS,
    }
}

/// The heat map: the log-likelihood on the colour ramp, linear from its median (dark) to its
/// maximum (bright), obstacles black, the true pose as a red cross with a heading tick; 4 pixels
/// per 0.1 m. (The posterior itself, `exp` of these, is a single bright dot at the truth.)
fn save_heat_map(scores: &Scores, grid: &OccupancyGrid, path: &Path) -> Result<(), CliError> {
    let scale = 4u32;
    let max = scores
        .best
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let mut sorted: Vec<f64> = scores
        .best
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(max);
    let span = (max - median).max(1e-9);
    let (w, h) = (scores.cols as u32 * scale, scores.rows as u32 * scale);
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let (c, r) = ((x / scale) as usize, scores.rows - 1 - (y / scale) as usize);
        let wx = (x as f64 + 0.5) / scale as f64 * STEP;
        let wy = (scores.rows as f64 * STEP) - (y as f64 + 0.5) / scale as f64 * STEP;
        if grid.state_at_world(wx, wy) == Some(CellState::Occupied) {
            return Rgb([0, 0, 0]);
        }
        let v = scores.best[r * scores.cols + c];
        ramp(((v - median) / span).clamp(0.0, 1.0).powi(2))
    });
    let to_pixel = |x: f64, y: f64| -> (i64, i64) {
        (
            (x / STEP * scale as f64) as i64,
            ((scores.rows as f64 * STEP - y) / STEP * scale as f64) as i64,
        )
    };
    let red = Rgb([230, 30, 30]);
    let (px, py) = to_pixel(TRUTH.x, TRUTH.y);
    for d in -6i64..=6 {
        for (x, y) in [(px + d, py), (px, py + d)] {
            if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                img.put_pixel(x as u32, y as u32, red);
            }
        }
    }
    for i in 0..14 {
        let t = i as f64 * 0.03;
        let (x, y) = to_pixel(
            TRUTH.x + t * TRUTH.theta.cos(),
            TRUTH.y + t * TRUTH.theta.sin(),
        );
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            img.put_pixel(x as u32, y as u32, red);
        }
    }
    crate::render::save(&img, path)
}

/// The best pose of a score grid and its error from the truth.
fn best_pose(scores: &Scores) -> (Pose2, f64, f64) {
    let (i, _) = scores
        .best
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap_or((0, &0.0));
    let (c, r) = (i % scores.cols, i / scores.cols);
    let pose = Pose2::new(
        (c as f64 + 0.5) * STEP,
        (r as f64 + 0.5) * STEP,
        scores.best_heading[i],
    );
    let heading_error = sensor_models::maps::wrap_angle(pose.theta - TRUTH.theta).abs();
    (pose, pose.distance(&TRUTH), heading_error)
}

/// `demo [--out DIR]`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Folder to write into (created if missing).
    #[arg(long, default_value = "sensor-models-demo")]
    out: std::path::PathBuf,
    #[command(flatten)]
    output: crate::args::JsonOutput,
}

/// The simulated sensor: the beam model's true parameters (typical laser weights, people in
/// front of walls), and the pillars' range-bearing sensor.
const TRUTH_PARAMS: BeamParams = BeamParams {
    z_hit: 0.75,
    z_short: 0.12,
    z_max: 0.05,
    z_rand: 0.08,
    sigma_hit: 0.1,
    lambda_short: 0.6,
    max_range: 10.0,
};

/// What the robot sensed at [`TRUTH`]: a 360-beam scan sampled from the beam model and the
/// pillars in line of sight.
struct Sensed {
    scan: RangeScan,
    seen: Vec<(u32, Measurement)>,
    features: FeatureModel,
}

fn scan_geometry() -> Result<ScanGeometry, CliError> {
    ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 360.0,
        beam_count: 360,
        range_min: 0.05,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .map_err(crate::error::invalid_in("the demo scan"))
}

fn sense(
    office: &OfficeMap,
    model: &BeamModel,
    exact: &dyn RangeCaster,
    geometry: &ScanGeometry,
    rng: &mut StdRng,
) -> Result<Sensed, CliError> {
    let scan = model.sample_scan(exact, geometry, &TRUTH, rng);
    let landmark_params = LandmarkParams {
        sigma_range: 0.05,
        sigma_bearing: 0.02,
        sigma_signature: 0.02,
    };
    let features = FeatureModel::new(landmark_params, Pose2::IDENTITY)?;
    // Pillars in line of sight: the exact caster toward each centre must reach its near face.
    let seen = features.sample_visible_measurements(
        &office.pillars,
        &TRUTH,
        std::f64::consts::TAU,
        8.0,
        |sensor, l| {
            let d = (l.x - sensor.x).hypot(l.y - sensor.y);
            let toward = Pose2::new(sensor.x, sensor.y, (l.y - sensor.y).atan2(l.x - sensor.x));
            f64::from(exact.cast(&toward)) >= d - l.signature / 2.0 - 0.1
        },
        rng,
    );
    Ok(Sensed {
        scan,
        seen,
        features,
    })
}

/// The grid scored with the beam model (over the pruned CDDT), the likelihood field (typical
/// parameters) and the landmark model.
fn score_models(
    office: &OfficeMap,
    sensed: &Sensed,
    beams: &[usize],
) -> Result<[Scores; 3], CliError> {
    let grid = &office.grid;
    let beam_model = BeamScanModel {
        scorer: BeamScorer::new(
            BeamModel::new(BeamParams {
                sigma_hit: 0.2,
                ..TRUTH_PARAMS
            })?,
            Evaluation::Direct,
        ),
        caster: build_caster(CasterKind::PrunedCddt, grid, 10.0, CasterOptions::default())?,
    };
    let lf = LikelihoodField::new(
        grid,
        LikelihoodFieldParams::typical(10.0),
        FieldOptions::default(),
    )?;
    let scan = &sensed.scan;
    let beam_scores = score_grid(grid, "beam model", |poses, out| {
        beam_model.scan_log_likelihoods(scan, beams, poses, out)
    });
    let lf_scores = score_grid(grid, "likelihood field", |poses, out| {
        lf.scan_log_likelihoods(scan, beams, poses, out)
    });
    let landmark_scores = score_grid(grid, "landmark model", |poses, out| {
        for (o, p) in out.iter_mut().zip(poses) {
            *o = sensed
                .seen
                .iter()
                .map(|(id, z)| {
                    office
                        .pillars
                        .get(*id)
                        .map_or(0.0, |l| sensed.features.log_likelihood(z, p, l))
                })
                .sum();
        }
    });
    Ok([beam_scores, lf_scores, landmark_scores])
}

/// EM (Table 6.2) from 60 scans simulated along a path, from a deliberately poor start.
struct Learned {
    scans: usize,
    result: sensor_models::beam::Learned,
    seconds: f64,
}

fn learn_along_path(
    model: &BeamModel,
    exact: &dyn RangeCaster,
    geometry: &ScanGeometry,
    rng: &mut StdRng,
) -> Result<Learned, CliError> {
    let path: Vec<Pose2> = (0..60)
        .map(|i| {
            Pose2::new(
                2.0 + 0.25 * i as f64,
                7.5 + 0.3 * (i as f64 * 0.3).sin(),
                0.1 * i as f64,
            )
        })
        .collect();
    let started = Instant::now();
    let scans: Vec<(Pose2, RangeScan)> = path
        .iter()
        .map(|p| (*p, model.sample_scan(exact, geometry, p, rng)))
        .collect();
    let pairs = pairs_from_scans(exact, &scans, 10.0);
    let start = BeamParams {
        z_hit: 0.4,
        z_short: 0.2,
        z_max: 0.2,
        z_rand: 0.2,
        sigma_hit: 0.5,
        lambda_short: 2.0,
        max_range: 10.0,
    };
    let result = learn(&pairs, 10.0, start, LearnOptions::default())?;
    Ok(Learned {
        scans: scans.len(),
        result,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Everything the demo reports.
struct Outcome<'a> {
    grid: &'a OccupancyGrid,
    pillars: usize,
    edt_seconds: f64,
    max_distance: f32,
    seen: usize,
    beams: usize,
    rows: Vec<(&'static str, &'a Scores, usize)>,
    learned: Learned,
    seconds: f64,
    files: Vec<PathBuf>,
}

fn report_json(o: &Outcome<'_>) {
    let mut s = summary(o.grid);
    s["truth"] = json!([TRUTH.x, TRUTH.y, TRUTH.theta]);
    s["models"] = json!(
        o.rows
            .iter()
            .map(|(name, sc, n)| {
                let (p, e, he) = best_pose(sc);
                json!({
                    "model": name, "best_pose": [p.x, p.y, p.theta], "position_error": e,
                    "heading_error": he, "ns_per_pose": sc.seconds * 1e9 / sc.poses as f64,
                    "measurements_per_second": (sc.poses * n) as f64 / sc.seconds,
                })
            })
            .collect::<Vec<_>>()
    );
    s["learned"] = serde_json::to_value(o.learned.result.params).unwrap_or_default();
    s["truth_params"] = serde_json::to_value(TRUTH_PARAMS).unwrap_or_default();
    s["seconds"] = json!(o.seconds);
    s["files"] = json!(
        o.files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
    );
    outln!("{s}");
}

fn report_text(o: &Outcome<'_>) {
    print_summary("built-in office map", o.grid);
    outln!("  pillars     {}", o.pillars);
    outln!(
        "  distance    exact EDT in {:.2} ms, farthest free cell {:.2} m from a wall",
        o.edt_seconds * 1e3,
        o.max_distance
    );
    outln!();
    outln!(
        "true pose ({:.2}, {:.2}, {:.2}); a 360-beam scan sampled from the beam model, {} pillars seen",
        TRUTH.x,
        TRUTH.y,
        TRUTH.theta,
        o.seen
    );
    let first = o.rows[0].1;
    outln!(
        "{} x {} positions every {STEP} m x {HEADINGS} headings = {} poses, {} of the beams:",
        first.cols,
        first.rows,
        first.poses,
        o.beams
    );
    outln!(
        "{:<26} {:>22} {:>10} {:>10} {:>12} {:>16}",
        "model",
        "best pose",
        "error m",
        "error deg",
        "ns per pose",
        "per second"
    );
    for (name, sc, n) in &o.rows {
        let (p, e, he) = best_pose(sc);
        outln!(
            "{name:<26} {:>22} {e:>10.3} {:>10.1} {:>12.1} {:>16}",
            format!("({:.2}, {:.2}, {:.2})", p.x, p.y, p.theta),
            he.to_degrees(),
            sc.seconds * 1e9 / sc.poses as f64,
            format!(
                "{:.3e} {}",
                (sc.poses * n) as f64 / sc.seconds,
                if *n == o.beams { "beams" } else { "landmarks" }
            )
        );
    }
    outln!();
    let l = &o.learned;
    outln!(
        "beam parameters learned by EM from {} scans along a path ({} pairs, {} iterations, {:.2} s):",
        l.scans,
        l.result.pairs,
        l.result.iterations,
        l.seconds
    );
    outln!(
        "{:<10} {:>8} {:>8} {:>8} {:>8} {:>10} {:>13}",
        "",
        "z_hit",
        "z_short",
        "z_max",
        "z_rand",
        "sigma_hit",
        "lambda_short"
    );
    for (name, p) in [("truth", TRUTH_PARAMS), ("learned", l.result.params)] {
        outln!(
            "{name:<10} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>10.4} {:>13.4}",
            p.z_hit,
            p.z_short,
            p.z_max,
            p.z_rand,
            p.sigma_hit,
            p.lambda_short
        );
    }
    outln!();
    outln!("finished in {:.1} s; files written:", o.seconds);
    for f in &o.files {
        outln!("  {}", f.display());
    }
}

/// Runs the demo, writing into `--out`: the map's files, the beam density, the scan, the three
/// heat maps; then the report.
pub fn run(args: &DemoArgs) -> Result<(), CliError> {
    let out = args.out.as_path();
    if out.is_file() {
        return Err(CliError::Argument {
            flag: "--out".into(),
            message: format!("{} is a file, not a folder", out.display()),
        });
    }
    let total = Instant::now();
    std::fs::create_dir_all(out).map_err(|e| CliError::io(out, e))?;
    let office = office();
    let grid = &office.grid;
    let started = Instant::now();
    let field = DistanceField::new(grid);
    let edt_seconds = started.elapsed().as_secs_f64();
    let mut files: Vec<PathBuf> = Vec::new();
    let mut file = |name: &str| {
        let p = out.join(name);
        files.push(p.clone());
        p
    };
    save_map_png(grid, &file("office_map.png"))?;
    save_distance_png(&field, &file("office_distance.png"))?;
    write_text(
        &file("office_pillars.json"),
        &office.pillars.to_json_string(),
    )?;
    save_map(grid, file("office.json"))?;
    save_map(grid, file("office.yaml"))?;
    let _ = file("office.pgm"); // written beside office.yaml

    // 1. The beam model's density at typical laser weights.
    let model = BeamModel::new(TRUTH_PARAMS)?;
    let wide = BeamParams {
        sigma_hit: 0.3,
        ..TRUTH_PARAMS
    };
    plot_beam_density(&BeamModel::new(wide)?, 6.0, &file("beam_density.svg"))?;

    // 2. The robot's scan and pillar observations.
    let mut rng = StdRng::seed_from_u64(2026);
    let geometry = scan_geometry()?;
    let exact = build_caster(CasterKind::Dda, grid, 10.0, CasterOptions::default())?;
    let sensed = sense(&office, &model, exact.as_ref(), &geometry, &mut rng)?;
    write_text(&file("scan.json"), &sensed.scan.to_json_string())?;
    let beams = BeamSelection::Every(6).indices(360);

    // 3. Score the grid with each model.
    let scores = score_models(&office, &sensed, &beams)?;
    save_heat_map(&scores[0], grid, &file("heat_beam.png"))?;
    save_heat_map(&scores[1], grid, &file("heat_likelihood_field.png"))?;
    save_heat_map(&scores[2], grid, &file("heat_landmarks.png"))?;

    // 5. EM from scans along a path.
    let learned = learn_along_path(&model, exact.as_ref(), &geometry, &mut rng)?;
    let outcome = Outcome {
        grid,
        pillars: office.pillars.len(),
        edt_seconds,
        max_distance: field.max_finite(),
        seen: sensed.seen.len(),
        beams: beams.len(),
        rows: vec![
            ("beam model (pruned CDDT)", &scores[0], beams.len()),
            ("likelihood field", &scores[1], beams.len()),
            ("landmark model", &scores[2], sensed.seen.len()),
        ],
        learned,
        seconds: total.elapsed().as_secs_f64(),
        files,
    };
    if args.output.json {
        report_json(&outcome);
    } else {
        report_text(&outcome);
    }
    Ok(())
}
