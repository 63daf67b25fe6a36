//! W3's beam-model update (2000 particles x 60 beams, 30 m, 108 heading bins; sigma 0.2,
//! lambda 0.1) timed as the minimum over repetitions in this process, for each evaluation:
//! `cargo run --release -p sensor-models-benches --bin w3_beam_min -- pcddt lut` (casters by
//! name; default pcddt and lut). Run it several times and take the minimum: on a shared VM the
//! pruned CDDT's figure varies up to 2x from one process to the next (docs/benchmarks.md).

use std::time::Instant;

use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, UnknownCells, build_caster,
};
use sensor_models_benches::{w3_cloud, w3_map, w3_scan};

fn main() {
    let (Some(grid), Some((particles, angles, ranges))) = (w3_map(), w3_cloud()) else {
        eprintln!("W3 files not found (shared/bench/cluster-2000x60)");
        std::process::exit(2);
    };
    let n = ranges.len();
    let scan = w3_scan(&angles, ranges);
    let beams = BeamSelection::All.indices(n);
    let model = BeamModel::new(BeamParams::typical(30.0)).expect("valid");
    let options = CasterOptions::default()
        .with_unknown(UnknownCells::Free)
        .with_heading_bins(108)
        .with_lut_budget(1 << 30);
    let mut kinds: Vec<CasterKind> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a caster name"))
        .collect();
    if kinds.is_empty() {
        kinds = vec![CasterKind::PrunedCddt, CasterKind::Lut];
    }
    for kind in kinds {
        let caster = build_caster(kind, &grid, 30.0, options).expect("caster");
        for evaluation in Evaluation::ALL {
            let scorer = BeamScorer::new(model, evaluation);
            let mut out = vec![0.0; particles.len()];
            let mut best = f64::INFINITY;
            for _ in 0..40 {
                let t = Instant::now();
                scorer.scan_log_likelihoods(caster.as_ref(), &scan, &beams, &particles, &mut out);
                best = best.min(t.elapsed().as_secs_f64());
            }
            println!(
                "{} {}: {:.2} ns per particle-beam (min of 40)",
                kind.name(),
                evaluation.name(),
                best / (particles.len() * n) as f64 * 1e9
            );
        }
    }
}
