//! W2's casts timed in Rust on particles that Python then times too, so that the Python
//! layer's overhead is measured on identical work (crates/python/benches/w2.py):
//! `cargo run --release -p sensor-models-benches --bin w2_same_particles -- OUT.f64 [REPEATS]`
//! writes W2's 4000 particles (seed 2, metres, x y theta as little-endian f64) to `OUT.f64` and
//! prints, per caster (pruned CDDT, giant LUT, ray marching, 112 heading bins, 10 m), the
//! minimum over `REPEATS` (default 30) of one `expected_scans` of the 61 beams, in ms. Threads:
//! one, or rayon's with `--features parallel` (`RAYON_NUM_THREADS=1` for one core).

use std::time::Instant;

use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, UnknownCells, build_caster,
};
use sensor_models_benches::{basement, w2_particles, w2_scan};

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next() else {
        eprintln!("usage: w2_same_particles OUT.f64 [REPEATS]");
        std::process::exit(2);
    };
    let repeats: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(30);
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found: set SENSOR_MODELS_DATA_DIR to shared/data");
        std::process::exit(2);
    };
    let particles = w2_particles(&grid, &white, 4000, 2);
    let bytes: Vec<u8> = particles
        .iter()
        .flat_map(|p| [p.x, p.y, p.theta])
        .flat_map(f64::to_le_bytes)
        .collect();
    if let Err(e) = std::fs::write(&out, bytes) {
        eprintln!("{out}: {e}");
        std::process::exit(2);
    }
    let scan = w2_scan();
    let beams = BeamSelection::Every(18).indices(scan.beam_count());
    let options = CasterOptions::default()
        .with_unknown(UnknownCells::Free)
        .with_heading_bins(112)
        .with_lut_budget(1 << 30);
    for kind in [
        CasterKind::PrunedCddt,
        CasterKind::Lut,
        CasterKind::RayMarching,
    ] {
        let caster = build_caster(kind, &grid, 10.0, options).expect("caster builds");
        let mut expected = vec![0.0f32; particles.len() * beams.len()];
        let best = (0..repeats)
            .map(|_| {
                let t = Instant::now();
                caster.expected_scans(&particles, &scan, &beams, &mut expected);
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        println!("{}: casts {:.3} ms", kind.name(), best * 1e3);
    }
}
