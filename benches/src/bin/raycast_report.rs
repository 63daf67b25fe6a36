//! Build time, memory and accuracy of every caster on W1 (`shared/bench/README.md`), as the
//! markdown table of docs/benchmarks.md:
//! `cargo run --release -p sensor-models-benches --bin raycast_report`.

use std::time::Instant;

use sensor_models::raycast::{CasterKind, CasterOptions, UnknownCells, build_caster};
use sensor_models_benches::{basement, error_stats, w1_random_free_rays};

fn main() {
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found: set SENSOR_MODELS_DATA_DIR to shared/data");
        std::process::exit(2);
    };
    let rays = w1_random_free_rays(&grid, &white, 200_000, 1);
    let options = CasterOptions::default()
        .with_unknown(UnknownCells::Free)
        .with_heading_bins(108)
        .with_lut_budget(1 << 30);
    let exact = build_caster(CasterKind::Dda, &grid, 25.0, options).expect("dda builds");
    let mut truth = vec![0.0f32; rays.len()];
    exact.cast_batch(&rays, &mut truth);
    println!("| method | build | memory | error median / p90 (px) | share > 5 px |");
    println!("|---|---|---|---|---|");
    for kind in CasterKind::ALL {
        let started = Instant::now();
        let caster = build_caster(kind, &grid, 25.0, options).expect("caster builds");
        let build = started.elapsed().as_secs_f64();
        let mut out = vec![0.0f32; rays.len()];
        caster.cast_batch(&rays, &mut out);
        let (median, p90, big) = error_stats(&out, &truth, 25.0, 0.05);
        println!(
            "| {} | {:.3} s | {:.2} MiB | {:.2} / {:.2} | {:.2}% |",
            kind.name(),
            build,
            caster.memory_bytes() as f64 / (1 << 20) as f64,
            median,
            p90,
            big * 100.0
        );
    }
}
