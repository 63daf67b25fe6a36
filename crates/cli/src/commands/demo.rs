//! `sensor-models demo`: the main job on the built-in office map.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::json;

use sensor_models::maps::{DistanceField, office, save_map};

use crate::commands::map::{print_summary, summary};
use crate::error::CliError;
use crate::input::write_text;
use crate::render::{save_distance_png, save_map_png};

/// Runs the demo, writing into `out`.
pub fn run(out: &Path, json: bool) -> Result<(), CliError> {
    std::fs::create_dir_all(out).map_err(|e| CliError::io(out, e))?;
    let office = office();
    let started = Instant::now();
    let field = DistanceField::new(&office.grid);
    let edt_time = started.elapsed();
    let files: Vec<PathBuf> = vec![
        out.join("office_map.png"),
        out.join("office_distance.png"),
        out.join("office_pillars.json"),
        out.join("office.json"),
        out.join("office.yaml"),
        out.join("office.pgm"),
    ];
    save_map_png(&office.grid, &files[0])?;
    save_distance_png(&field, &files[1])?;
    write_text(&files[2], &office.pillars.to_json_string())?;
    save_map(&office.grid, &files[3])?;
    save_map(&office.grid, &files[4])?;
    let cells = office.grid.geometry().len();
    let ns_per_cell = edt_time.as_secs_f64() * 1e9 / cells as f64;
    if json {
        let mut s = summary(&office.grid);
        s["pillars"] = json!(office.pillars.len());
        s["max_distance"] = json!(field.max_finite());
        s["edt_ns_per_cell"] = json!(ns_per_cell);
        s["files"] = json!(
            files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
        );
        println!("{s}");
    } else {
        print_summary("built-in office map", &office.grid);
        println!("  pillars     {}", office.pillars.len());
        println!(
            "  distance    exact EDT in {:.2} ms ({ns_per_cell:.1} ns per cell), farthest free cell {:.2} m from a wall",
            edt_time.as_secs_f64() * 1e3,
            field.max_finite()
        );
        println!("files written:");
        for f in &files {
            println!("  {}", f.display());
        }
    }
    Ok(())
}
