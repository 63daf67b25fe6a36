//! Which beams of a scan a model uses: [`BeamSelection`].

/// A choice of beams for subsampling a scan.
///
/// ```
/// use sensor_models_core::BeamSelection;
/// assert_eq!(BeamSelection::Every(4).indices(10), vec![0, 4, 8]);
/// // nav2's max_beams: step (n - 1) / (max_beams - 1).
/// assert_eq!(BeamSelection::MaxBeams(3).indices(11), vec![0, 5, 10]);
/// // More beams asked for than the scan has: all of them (nav2 loops forever here).
/// assert_eq!(BeamSelection::MaxBeams(50).indices(4), vec![0, 1, 2, 3]);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BeamSelection {
    /// Every beam.
    #[default]
    All,
    /// Every k-th beam, starting at beam 0 (k = 0 is read as 1).
    Every(usize),
    /// nav2_amcl's `max_beams`: beams 0, step, 2 step, ... with step = (n - 1) / (max_beams - 1),
    /// at least 1. `MaxBeams(1)` takes beam 0 alone (nav2 divides by zero there) and `MaxBeams(0)`
    /// no beam.
    MaxBeams(usize),
}

impl BeamSelection {
    /// The step between selected beams for a scan of `beam_count` beams (0: none selected).
    pub fn step(&self, beam_count: usize) -> usize {
        match *self {
            BeamSelection::All => 1,
            BeamSelection::Every(k) => k.max(1),
            BeamSelection::MaxBeams(0) => 0,
            BeamSelection::MaxBeams(1) => beam_count.max(1),
            BeamSelection::MaxBeams(m) => (beam_count.saturating_sub(1) / (m - 1)).max(1),
        }
    }

    /// The selected beam indices, in order, for a scan of `beam_count` beams.
    pub fn indices(&self, beam_count: usize) -> Vec<usize> {
        match self.step(beam_count) {
            0 => Vec::new(),
            step => (0..beam_count).step_by(step).collect(),
        }
    }
}
