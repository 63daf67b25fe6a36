//! Scoring a cloud allocates a bounded block, not poses x beams ranges: checked with an
//! allocator that records the peak of live heap bytes.
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only counts bytes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use sensor_models_beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models_core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
use sensor_models_maps::office;
use sensor_models_raycast::{CasterOptions, ExactCaster};

struct Peak;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(live, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Peak = Peak;

#[test]
fn a_cloud_is_scored_in_bounded_memory() {
    let map = office();
    let caster = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
    let scorer = BeamScorer::new(
        BeamModel::new(BeamParams::default()).unwrap(),
        Evaluation::Exact,
    );
    let beams_n = 4000;
    let geometry = ScanGeometry::new(ScanLayout::full_circle(beams_n, 10.0)).unwrap();
    let scan = RangeScan::new(geometry, vec![2.0; beams_n]).unwrap();
    let beams: Vec<usize> = (0..beams_n).collect();
    let poses: Vec<Pose2> = (0..2000)
        .map(|i| Pose2::new(6.5, 7.5, i as f64 * 1e-3))
        .collect();
    let mut out = vec![0.0; poses.len()];
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    scorer.scan_log_likelihoods(&caster, &scan, &beams, &poses, &mut out);
    let extra = PEAK.load(Ordering::Relaxed) - before;
    // poses x beams f32 would be 32 MB; the prepared scan plus one block is well under 1 MB.
    assert!(
        extra < 1 << 20,
        "scoring allocated {extra} bytes at its peak"
    );
    assert!(out.iter().all(|v| v.is_finite()));
}
