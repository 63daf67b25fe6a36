//! Reading a log: the Freiburg 079 log as CARMEN text (`read_carmen`, gzipped) and as the bag
//! `log to-bag` makes of it (`read_bag`, MCAP with zstd chunks, the truth on `/ground_truth`),
//! the bag written once into a temporary folder. Skipped when
//! `$SENSOR_MODELS_DATA_DIR/logs/freiburg-079-corrected.log.gz` is not there (benches/README.md).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sensor_models::raycast::{CarmenOptions, find_no_return, read_carmen, with_range_max};
use sensor_models::rosbag::{BagOptions, Truth, WriteOptions, read_bag, write_bag};
use sensor_models_benches::data_dir;

fn read_logs(c: &mut Criterion) {
    let path = data_dir().join("logs/freiburg-079-corrected.log.gz");
    let open = CarmenOptions::default().with_range_max(1e6);
    let Ok(logged) = read_carmen(&path, open) else {
        eprintln!("{} not found; skipping", path.display());
        return;
    };
    // The bag as `log to-bag` writes it: the scans at the log's max range.
    let max_range = find_no_return(&logged).map_or(81.6, |f| f.max_range());
    let records: Vec<_> = logged
        .iter()
        .map(|r| sensor_models::raycast::LoggedScan {
            scan: with_range_max(&r.scan, max_range).expect("range"),
            ..r.clone()
        })
        .collect();
    let bag =
        std::env::temp_dir().join(format!("sensor-models-bench-fr079-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&bag);
    write_bag(&bag, &records, &WriteOptions::default()).expect("bag");
    let options = BagOptions::default().with_truth(Truth::Topic("/ground_truth".into()));
    let mut group = c.benchmark_group("read_fr079");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("carmen_gz", |b| {
        b.iter(|| read_carmen(&path, open).expect("log").len())
    });
    group.bench_function("bag_mcap", |b| {
        b.iter(|| read_bag(&bag, &options).expect("bag").scans.len())
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&bag);
}

criterion_group!(benches, read_logs);
criterion_main!(benches);
