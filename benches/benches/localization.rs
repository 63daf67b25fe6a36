//! One Monte Carlo localization update (motion, sensor, resampling) on the Intel log with 2000
//! particles and 60 beams, per model (and the beam model refined, 1200 + 1200 draws): the map built from the log's even scans at 0.05 m, the
//! update at a scan in the middle of the log, the cloud around its corrected pose (seeded).
//! Skipped when `$SENSOR_MODELS_DATA_DIR/logs/intel-corrected.log.gz` is not there (benches/README.md).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sensor_models::ScanModel;
use sensor_models::beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
use sensor_models::likelihood_field::{
    AmclAggregation, AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams,
    UnknownSpace,
};
use sensor_models::localization::{FilterConfig, ParticleFilter, Refinement};
use sensor_models::maps::Pose2;
use sensor_models::raycast::{
    BeamSelection, CarmenOptions, CasterKind, CasterOptions, MapBuildOptions, RangeScan,
    UnknownCells, build_caster, build_map, find_no_return, read_carmen, with_range_max,
};
use sensor_models_benches::data_dir;

fn update(c: &mut Criterion) {
    let path = data_dir().join("logs/intel-corrected.log.gz");
    let Ok(logged) = read_carmen(&path, CarmenOptions::default().with_range_max(1e6)) else {
        eprintln!("{} not found; skipping", path.display());
        return;
    };
    let max_range = find_no_return(&logged).map_or(81.6, |f| f.max_range());
    let scans: Vec<_> = logged
        .iter()
        .map(|s| (s.pose, with_range_max(&s.scan, max_range).expect("range")))
        .collect();
    let even: Vec<_> = scans.iter().step_by(2).cloned().collect();
    let grid = build_map(&even, &MapBuildOptions::default()).expect("map");
    let (truth, scan) = scans[scans.len() / 2 + 1].clone();
    let beams = BeamSelection::Every(3).indices(scan.geometry().beam_count());
    let field = LikelihoodFieldParams {
        z_hit: 0.5,
        z_rand: 0.5,
        sigma_hit: 0.2,
        max_range,
        distance_cap: None,
    };
    let capped = LikelihoodFieldParams {
        distance_cap: Some(2.0),
        ..field
    };
    let beam = BeamParams::nav2_defaults(max_range).renormalized();
    let models: Vec<(&str, Box<dyn ScanModel>)> = vec![
        (
            "likelihood-field",
            Box::new(
                LikelihoodField::new(
                    &grid,
                    field,
                    FieldOptions::default().with_unknown(UnknownSpace::Amcl),
                )
                .expect("field"),
            ),
        ),
        (
            "amcl",
            Box::new(AmclLikelihoodField::new(&grid, capped).expect("amcl")),
        ),
        (
            "amcl-prob",
            Box::new(
                AmclLikelihoodField::new(&grid, capped)
                    .expect("amcl")
                    .with_aggregation(AmclAggregation::Product),
            ),
        ),
    ];
    // The beam model as `localize` runs it: rays stop at unknown cells (nav2's rule).
    let mut models = models;
    for (name, kind) in [
        ("beam-pcddt", CasterKind::PrunedCddt),
        ("beam-lut", CasterKind::Lut),
    ] {
        models.push((
            name,
            Box::new(BeamScanModel::new(
                BeamScorer::new(BeamModel::new(beam).expect("beam"), Evaluation::Direct),
                build_caster(
                    kind,
                    &grid,
                    max_range,
                    CasterOptions::default().with_unknown(UnknownCells::Occupied),
                )
                .expect("caster"),
            )),
        ));
    }
    let mut group = c.benchmark_group("mcl_update_intel_2000x60");
    group.sample_size(20);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    let every_update = FilterConfig::default()
        .with_update_min_d(0.0)
        .with_update_min_a(0.0);
    for (name, model) in &models {
        let config = every_update.with_particles(2000);
        bench_updates(
            &mut group,
            name,
            config,
            model.as_ref(),
            truth,
            &scan,
            &beams,
        );
    }
    // The beam model as docs/evaluation.md runs it at nav2's time: 1200 particles and 1200
    // refined draws (`localize --method lut --particles 1200 --refine`): 2400 scored draws.
    if let Some((_, lut)) = models.iter().find(|(name, _)| *name == "beam-lut") {
        let config = every_update
            .with_particles(1200)
            .with_refine(Some(Refinement::default()));
        let name = "beam-lut-1200-refined";
        bench_updates(&mut group, name, config, lut.as_ref(), truth, &scan, &beams);
    }
    group.finish();
}

/// Times one full filter update of `config` over `model` (the cloud around `truth`).
fn bench_updates(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    config: FilterConfig,
    model: &dyn ScanModel,
    truth: Pose2,
    scan: &RangeScan,
    beams: &[usize],
) {
    let mut filter = ParticleFilter::gaussian(
        config,
        truth,
        [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.003]],
        1,
    )
    .expect("filter");
    // Odometry that steps 0.3 m forward and back, so that every call is a full update.
    let there = truth.compose(&Pose2::new(0.3, 0.0, 0.0));
    filter.update(&truth, scan, beams, model);
    let mut at_truth = false;
    group.bench_function(name, |b| {
        b.iter(|| {
            at_truth = !at_truth;
            let odometry = if at_truth { truth } else { there };
            filter.update(&odometry, scan, beams, model)
        })
    });
}

criterion_group!(benches, update);
criterion_main!(benches);
