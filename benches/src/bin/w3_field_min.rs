//! W3's likelihood-field update (2000 particles x 60 beams; z_hit 0.5, z_rand 0.5, sigma 0.2,
//! max range 30 m) timed as the minimum over repetitions in this process, for the book's field
//! (and its build: exact EDT and ln q table) and AMCL's two aggregations: `cargo run --release -p sensor-models-benches --bin
//! w3_field_min`. Run it several times and take the minimum (docs/benchmarks.md says why).

use std::time::Instant;

use sensor_models::core::ScanModel;
use sensor_models::likelihood_field::{
    AmclAggregation, AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams,
};
use sensor_models::raycast::BeamSelection;
use sensor_models_benches::{w3_cloud, w3_map, w3_scan};

fn main() {
    let (Some(grid), Some((particles, angles, ranges))) = (w3_map(), w3_cloud()) else {
        eprintln!("W3 files not found (shared/bench/cluster-2000x60)");
        std::process::exit(2);
    };
    let n = ranges.len();
    let scan = w3_scan(&angles, ranges);
    let beams = BeamSelection::All.indices(n);
    let params = LikelihoodFieldParams {
        z_hit: 0.5,
        z_rand: 0.5,
        sigma_hit: 0.2,
        max_range: 30.0,
        distance_cap: None,
    };
    let mut edt = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let field = sensor_models::maps::DistanceField::new(&grid);
        edt = edt.min(t.elapsed().as_secs_f64());
        drop(field);
    }
    println!(
        "exact EDT alone: {:.2} ns per cell (min of 5)",
        edt / grid.geometry().len() as f64 * 1e9
    );
    let mut build = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let field = LikelihoodField::new(&grid, params, FieldOptions::default()).expect("builds");
        build = build.min(t.elapsed().as_secs_f64());
        drop(field);
    }
    println!(
        "build: {:.2} ns per cell (min of 5)",
        build / grid.geometry().len() as f64 * 1e9
    );
    let book = LikelihoodField::new(&grid, params, FieldOptions::default()).expect("builds");
    let amcl = AmclLikelihoodField::new(&grid, params).expect("builds");
    let cube = amcl.clone().with_aggregation(AmclAggregation::CubeSum);
    let product = amcl.with_aggregation(AmclAggregation::Product);
    let models: [(&str, &dyn ScanModel); 3] = [
        ("book", &book),
        ("amcl cube sum", &cube),
        ("amcl product", &product),
    ];
    let mut out = vec![0.0; particles.len()];
    for (name, model) in models {
        let prepared = model.prepare(&scan, &beams);
        let mut best = f64::INFINITY;
        for _ in 0..200 {
            let t = Instant::now();
            prepared.log_likelihoods(&particles, &mut out);
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "{name}: {:.2} ns per particle-beam (min of 200)",
            best / (particles.len() * n) as f64 * 1e9
        );
    }
}
