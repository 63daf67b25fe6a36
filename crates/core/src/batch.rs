//! The one batch loop of the workspace: a per-pose computation over chunks of a particle
//! cloud, on rayon's threads with the `parallel` feature once the work pays for them
//! ([`in_pose_chunks`]). Every caster's batch, the likelihood fields' and the beam model's
//! batch scores run through it, so that the threshold rule and the chunking live in one place.

use crate::pose::Pose2;

/// How a batch is cut: each pose has `per_pose` outputs; the serial path takes `serial_chunk`
/// poses at a time; with the `parallel` feature a batch of at least `parallel_from` units of
/// work (`work_per_pose` each) is cut into chunks of `parallel_chunk` poses for the threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PoseChunks {
    /// Outputs per pose (1 for a score, the beam count for an expected scan).
    pub per_pose: usize,
    /// Poses per call of the serial path.
    pub serial_chunk: usize,
    /// Poses per parallel task.
    pub parallel_chunk: usize,
    /// Units of work per pose (beams, endpoints; 1 to count poses).
    pub work_per_pose: usize,
    /// Units of work from which the threads pay for their hand-off.
    pub parallel_from: usize,
}

impl PoseChunks {
    /// One output per pose, all poses in one serial call, `parallel_chunk` poses a task from
    /// `parallel_from` poses.
    pub fn per_pose(parallel_chunk: usize, parallel_from: usize) -> Self {
        Self {
            per_pose: 1,
            serial_chunk: usize::MAX,
            parallel_chunk,
            work_per_pose: 1,
            parallel_from,
        }
    }

    /// Whether a batch of `poses` poses runs on the threads (false without the `parallel`
    /// feature).
    pub fn runs_in_parallel(&self, poses: usize) -> bool {
        cfg!(feature = "parallel") && poses.saturating_mul(self.work_per_pose) >= self.parallel_from
    }
}

/// Runs `serial(state, poses, out)` over chunks of `poses` and the matching chunks of `out`
/// (`chunks.per_pose` outputs a pose), each chunk's `state` from `init` (one per thread's task
/// in parallel, one for the whole batch serially): in parallel chunks with the `parallel`
/// feature when [`PoseChunks::runs_in_parallel`], else serially. The outputs do not depend on
/// which: each pose's are computed by the same `serial`.
///
/// # Panics
/// If `out.len() != poses.len() * chunks.per_pose`, or a chunk size is 0.
pub fn in_pose_chunks<T: Send, S>(
    poses: &[Pose2],
    out: &mut [T],
    chunks: PoseChunks,
    init: impl Fn() -> S + Sync + Send,
    serial: impl Fn(&mut S, &[Pose2], &mut [T]) + Sync + Send,
) {
    assert_eq!(
        out.len(),
        poses.len() * chunks.per_pose,
        "one output per pose and beam"
    );
    assert!(
        chunks.serial_chunk > 0 && chunks.parallel_chunk > 0,
        "chunks hold at least one pose"
    );
    if poses.is_empty() || chunks.per_pose == 0 {
        return;
    }
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if chunks.runs_in_parallel(poses.len()) {
            out.par_chunks_mut(chunks.parallel_chunk * chunks.per_pose)
                .zip(poses.par_chunks(chunks.parallel_chunk))
                .for_each_init(&init, |state, (o, p)| serial(state, p, o));
            return;
        }
    }
    let mut state = init();
    let step = chunks.serial_chunk.min(poses.len());
    for (o, p) in out
        .chunks_mut(step * chunks.per_pose)
        .zip(poses.chunks(step))
    {
        serial(&mut state, p, o);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pose_gets_its_outputs_whatever_the_cut() {
        let poses: Vec<Pose2> = (0..1000).map(|i| Pose2::new(i as f64, 0.0, 0.0)).collect();
        for (serial_chunk, parallel_chunk, parallel_from) in [
            (usize::MAX, 64, 0),
            (7, 3, 1),
            (1, 1000, usize::MAX),
            (999, 13, 500),
        ] {
            let chunks = PoseChunks {
                per_pose: 3,
                serial_chunk,
                parallel_chunk,
                work_per_pose: 1,
                parallel_from,
            };
            let mut out = vec![0.0; 3000];
            in_pose_chunks(
                &poses,
                &mut out,
                chunks,
                || 0usize,
                |calls, p, o| {
                    *calls += 1;
                    for (k, pose) in p.iter().enumerate() {
                        for b in 0..3 {
                            o[3 * k + b] = pose.x * 10.0 + b as f64;
                        }
                    }
                },
            );
            for (i, v) in out.iter().enumerate() {
                assert_eq!(*v, (i / 3) as f64 * 10.0 + (i % 3) as f64);
            }
        }
    }
}
