//! The beam model on W3 (2000 particles x 60 beams, 30 m, every caster) and W2 (4000 x 61,
//! 10 m) of `benches/README.md`: expected ranges plus each beam's ln p (direct by default;
//! exact and the table on the fast casters).

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeScan, UnknownCells, build_caster,
};
use sensor_models_benches::{basement, w2_particles, w2_scan, w3_cloud, w3_map, w3_scan};

fn params(max_range: f64) -> BeamParams {
    BeamParams::typical(max_range)
}

fn options(bins: usize) -> CasterOptions {
    CasterOptions::default()
        .with_unknown(UnknownCells::Free)
        .with_heading_bins(bins)
        .with_lut_budget(1 << 30)
}

fn w3(c: &mut Criterion) {
    let (Some(grid), Some((particles, angles, ranges))) = (w3_map(), w3_cloud()) else {
        eprintln!("W3 files not found; skipping");
        return;
    };
    let n = ranges.len();
    let scan = w3_scan(&angles, ranges);
    let beams = BeamSelection::All.indices(n);
    let model = BeamModel::new(params(30.0)).expect("valid");
    let mut group = c.benchmark_group("w3_beam");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements((particles.len() * n) as u64));
    for kind in CasterKind::ALL {
        let caster = build_caster(kind, &grid, 30.0, options(108)).expect("caster");
        let mut out = vec![0.0; particles.len()];
        // Every caster with the default evaluation; the fast casters with each evaluation.
        let evaluations: &[Evaluation] = if matches!(kind, CasterKind::PrunedCddt | CasterKind::Lut)
        {
            &Evaluation::ALL
        } else {
            &[Evaluation::Direct]
        };
        for &evaluation in evaluations {
            let scorer = BeamScorer::new(model, evaluation);
            group.bench_function(format!("{}/{}", kind.name(), evaluation.name()), |b| {
                b.iter(|| {
                    scorer.scan_log_likelihoods(
                        caster.as_ref(),
                        &scan,
                        &beams,
                        &particles,
                        &mut out,
                    )
                })
            });
        }
    }
    group.finish();
}

fn w2(c: &mut Criterion) {
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found; skipping W2");
        return;
    };
    let particles = w2_particles(&grid, &white, 4000, 2);
    let geometry = w2_scan();
    let beams = BeamSelection::Every(18).indices(geometry.beam_count());
    let exact = build_caster(CasterKind::Dda, &grid, 10.0, options(112)).expect("dda");
    let mut expected = vec![0.0f32; geometry.beam_count()];
    exact.expected_scan(
        &particles[0],
        &geometry,
        &BeamSelection::All.indices(geometry.beam_count()),
        &mut expected,
    );
    let scan = RangeScan::new(geometry, expected).expect("scan");
    let scorer = BeamScorer::new(
        BeamModel::new(params(10.0)).expect("valid"),
        Evaluation::Direct,
    );
    let mut group = c.benchmark_group("w2_beam");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements((particles.len() * beams.len()) as u64));
    for kind in [CasterKind::PrunedCddt, CasterKind::Lut] {
        let caster = build_caster(kind, &grid, 10.0, options(112)).expect("caster");
        let mut out = vec![0.0; particles.len()];
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                scorer.scan_log_likelihoods(caster.as_ref(), &scan, &beams, &particles, &mut out)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, w3, w2);
criterion_main!(benches);
