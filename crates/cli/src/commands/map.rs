//! `sensor-models map info | convert | distance`.

use std::path::{Path, PathBuf};

use serde_json::json;

use sensor_models::core::{f32_as_f64, same_file};
use sensor_models::maps::{
    DistanceField, DistanceOptions, LoadOptions, OccupancyGrid, load_map, save_map,
};

use crate::args::JsonOutput;
use crate::error::CliError;
use crate::input::read_points;

/// `sensor-models map ...`.
#[derive(clap::Subcommand, Debug)]
pub enum MapCommand {
    /// Size, resolution, origin and cell counts of a map (ROS YAML or map JSON).
    Info(InfoArgs),
    /// Converts between map_server YAML + image and map JSON, by OUT's extension.
    Convert(ConvertArgs),
    /// Distance in metres from points to the nearest occupied cell (the exact EDT).
    Distance(DistanceArgs),
    /// An occupancy grid from a CARMEN log's scans at their corrected poses, as a ROS map.
    Build(crate::commands::evaluate::MapBuildArgs),
}

impl MapCommand {
    /// Runs the command.
    pub fn run(self) -> Result<(), CliError> {
        match self {
            MapCommand::Info(a) => info(&a.map, a.output.json),
            MapCommand::Convert(a) => convert(&a.input, &a.output, a.json.json),
            MapCommand::Distance(a) => {
                distance(&a.map, &a.points, a.unknown_occupied, a.output.json)
            }
            MapCommand::Build(a) => crate::commands::evaluate::map_build(&a),
        }
    }
}

/// `map info MAP`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// The map: a map_server YAML (image relative to it) or a map JSON.
    map: PathBuf,
    #[command(flatten)]
    output: JsonOutput,
}

/// `map convert IN OUT`.
#[derive(clap::Args, Debug)]
pub struct ConvertArgs {
    /// The map to read (.yaml, .yml or .json).
    input: PathBuf,
    /// The map to write: .yaml writes the YAML and a trinary PGM beside it; .json the map JSON.
    output: PathBuf,
    #[command(flatten)]
    json: JsonOutput,
}

/// `map distance MAP --points P`.
#[derive(clap::Args, Debug)]
pub struct DistanceArgs {
    /// The map.
    map: PathBuf,
    /// JSON points [[x, y], ...] in world metres.
    #[arg(long)]
    points: PathBuf,
    /// Count unknown cells as obstacles.
    #[arg(long)]
    unknown_occupied: bool,
    #[command(flatten)]
    output: JsonOutput,
}

/// The summary of `map info`, as JSON.
pub fn summary(grid: &OccupancyGrid) -> serde_json::Value {
    let g = grid.geometry();
    let o = g.origin();
    let c = grid.counts();
    json!({
        "width": g.width(),
        "height": g.height(),
        "resolution": g.resolution(),
        "origin": [o.x, o.y, o.theta],
        "occupied": c.occupied,
        "free": c.free,
        "unknown": c.unknown,
    })
}

/// Prints a map summary for a person.
pub fn print_summary(name: &str, grid: &OccupancyGrid) {
    let g = grid.geometry();
    let o = g.origin();
    let c = grid.counts();
    let [ex, ey] = g.extent();
    outln!("{name}");
    outln!(
        "  size        {} x {} cells at {} m ({ex:.2} m x {ey:.2} m)",
        g.width(),
        g.height(),
        g.resolution()
    );
    outln!("  origin      [{}, {}, {}]", o.x, o.y, o.theta);
    outln!(
        "  cells       {} occupied, {} free, {} unknown",
        c.occupied,
        c.free,
        c.unknown
    );
}

/// `map info MAP`.
pub fn info(map: &Path, json: bool) -> Result<(), CliError> {
    let grid = load_map(map, LoadOptions::default())?;
    if json {
        outln!("{}", summary(&grid));
    } else {
        print_summary(&map.display().to_string(), &grid);
    }
    Ok(())
}

/// `map convert IN OUT`.
pub fn convert(input: &Path, output: &Path, json: bool) -> Result<(), CliError> {
    let grid = load_map(input, LoadOptions::default())?;
    refuse_overwriting_inputs(&[input], output)?;
    save_map(&grid, output)?;
    if json {
        let mut s = summary(&grid);
        s["written"] = json!(output.display().to_string());
        outln!("{s}");
    } else {
        outln!(
            "wrote {} ({} x {} cells)",
            output.display(),
            grid.width(),
            grid.height()
        );
    }
    Ok(())
}

/// The files a map file consists of: the file, and for a map_server YAML the image it names.
fn map_files(path: &Path) -> Vec<PathBuf> {
    let mut files = vec![path.to_path_buf()];
    let is_yaml = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"));
    if is_yaml
        && let Ok(text) = std::fs::read_to_string(path)
        && let Ok(yaml) = sensor_models::maps::parse_map_yaml(&text, path)
    {
        files.push(yaml.image);
    }
    files
}

/// Refuses to write a map at `output` (and, for a YAML, the image beside it) over any file of
/// the maps or logs being read.
pub fn refuse_overwriting_inputs(inputs: &[&Path], output: &Path) -> Result<(), CliError> {
    let mut written = vec![output.to_path_buf()];
    let is_yaml = output
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"));
    if is_yaml {
        written.push(sensor_models::maps::ros_image_path(output));
    }
    for input in inputs {
        for read in map_files(input) {
            if let Some(w) = written.iter().find(|w| same_file(w, &read)) {
                return Err(CliError::Argument {
                    flag: output.display().to_string(),
                    message: format!(
                        "writing {} would overwrite {}, which this command reads; choose another output name",
                        w.display(),
                        read.display()
                    ),
                });
            }
        }
    }
    Ok(())
}

/// `map distance MAP --points P`: metres to the nearest obstacle; `null` off the map, and on a
/// map without obstacles (where the distance is infinite).
pub fn distance(
    map: &Path,
    points: &Path,
    unknown_occupied: bool,
    json: bool,
) -> Result<(), CliError> {
    let grid = load_map(map, LoadOptions::default())?;
    let points = read_points(points)?;
    let field = DistanceField::with_options(
        &grid,
        DistanceOptions::default()
            .with_cap(None)
            .with_unknown_is_occupied(unknown_occupied),
    );
    let distances: Vec<Option<f64>> = points
        .iter()
        .map(|p| {
            field
                .at_world(p[0], p[1])
                .filter(|d| d.is_finite())
                .map(f32_as_f64)
        })
        .collect();
    if json {
        outln!("{}", json!({ "distances": distances }));
    } else {
        for (p, d) in points.iter().zip(&distances) {
            match d {
                Some(d) => outln!("({:.3}, {:.3})  {d:.4} m", p[0], p[1]),
                None => outln!("({:.3}, {:.3})  -", p[0], p[1]),
            }
        }
    }
    Ok(())
}
