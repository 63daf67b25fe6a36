//! The most work one request may ask for; a request over a limit gets a 413 naming it.

/// Points of a density curve.
pub const DENSITY_POINTS: usize = 4096;
/// Beams of one scan.
pub const SCAN_BEAMS: usize = 1440;
/// Cells of a field or heat-map grid.
pub const GRID_CELLS: usize = 250_000;
/// Headings tried per heat-map position.
pub const HEADINGS: usize = 72;
/// Poses of one heat map (free positions x headings), checked before any is made.
pub const HEATMAP_POSES: usize = 2_000_000;
/// Beam evaluations of one heat map (positions x headings x beams scored).
pub const HEATMAP_BEAM_EVALUATIONS: usize = 40_000_000;
/// Landmark measurements of one association request.
pub const MEASUREMENTS: usize = 64;
/// Particles of the localization panel.
pub const PARTICLES: usize = 5000;
/// Particles sent back per frame (a uniform subsample of the cloud).
pub const PARTICLES_PER_FRAME: usize = 500;
/// Maximum range, metres.
pub const MAX_RANGE: f64 = 100.0;
/// Updates of one player step.
pub const PLAYER_UPDATES: usize = 100;
/// Particles the player sends back per update.
pub const PLAYER_PARTICLES_PER_FRAME: usize = 300;
/// Player sessions kept at once (the oldest is dropped).
pub const PLAYER_SESSIONS: usize = 4;
