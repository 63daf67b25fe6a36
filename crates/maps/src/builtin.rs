//! The built-in map: a deterministic office floor made by code, the default of the demo and of
//! the examples.

use crate::grid::GridGeometry;
use crate::landmarks::{Landmark, LandmarkMap};
use crate::occupancy::{FREE, OCCUPIED, OccupancyGrid, UNKNOWN};
use sensor_models_core::Pose2;

/// Width of the office floor in metres.
pub const OFFICE_WIDTH_M: f64 = 20.0;
/// Height of the office floor in metres.
pub const OFFICE_HEIGHT_M: f64 = 15.0;
/// Resolution of the office floor in metres per cell.
pub const OFFICE_RESOLUTION: f64 = 0.05;

/// The built-in office: its occupancy grid and the round pillars as landmarks.
#[derive(Clone, Debug)]
pub struct OfficeMap {
    /// 400 x 300 cells at 0.05 m, origin (0, 0, 0).
    pub grid: OccupancyGrid,
    /// The pillars' centres; each signature is the pillar's diameter in metres.
    pub pillars: LandmarkMap,
}

/// Axis-aligned boxes in world metres, [x0, y0, x1, y1].
type Rect = [f64; 4];

const WALL: f64 = 0.15;

/// Outer walls, corridor walls, room partitions; doors are cut afterwards.
const WALLS: &[Rect] = &[
    // Outer walls.
    [0.0, 0.0, OFFICE_WIDTH_M, WALL],
    [0.0, OFFICE_HEIGHT_M - WALL, OFFICE_WIDTH_M, OFFICE_HEIGHT_M],
    [0.0, 0.0, WALL, OFFICE_HEIGHT_M],
    [OFFICE_WIDTH_M - WALL, 0.0, OFFICE_WIDTH_M, OFFICE_HEIGHT_M],
    // The corridor runs along y in [6.5, 8.5].
    [0.0, 6.4, OFFICE_WIDTH_M, 6.55],
    [0.0, 8.45, OFFICE_WIDTH_M, 8.6],
    // Rooms south of the corridor, 5 m wide.
    [5.0, 0.0, 5.15, 6.5],
    [10.0, 0.0, 10.15, 6.5],
    [15.0, 0.0, 15.15, 6.5],
    // North: an open-plan room (x < 7), a meeting room, a storage room (x > 13).
    [7.0, 8.5, 7.15, OFFICE_HEIGHT_M],
    [13.0, 8.5, 13.15, OFFICE_HEIGHT_M],
];

/// Doors: 0.9-1.2 m gaps, cut through the walls.
const DOORS: &[Rect] = &[
    [1.8, 6.3, 2.8, 6.7],
    [7.0, 6.3, 8.0, 6.7],
    [11.5, 6.3, 12.5, 6.7],
    [17.0, 6.3, 18.0, 6.7],
    [2.5, 8.3, 3.7, 8.7],
    [9.5, 8.3, 10.5, 8.7],
    [15.5, 8.3, 16.4, 8.7],
    // Between the south-west rooms.
    [4.9, 2.0, 5.3, 2.9],
];

/// Desks, tables, shelves, cabinets.
const FURNITURE: &[Rect] = &[
    // South-west room: two desks.
    [0.8, 0.9, 2.2, 1.6],
    [2.9, 0.9, 4.3, 1.6],
    // Second room: a desk and a shelf along the wall.
    [6.0, 4.6, 7.4, 5.3],
    [9.4, 0.5, 9.85, 3.5],
    // Third room: an L of desks.
    [11.0, 0.6, 13.5, 1.3],
    [13.0, 1.3, 13.7, 3.0],
    // South-east room: a cabinet.
    [18.6, 2.0, 19.6, 2.6],
    // Open-plan room: a row of desks.
    [1.0, 13.2, 2.4, 13.9],
    [3.0, 13.2, 4.4, 13.9],
    [5.0, 13.2, 6.4, 13.9],
    // Meeting room: the table.
    [8.8, 10.8, 11.3, 12.3],
    // Storage room: shelves.
    [13.6, 14.0, 19.5, 14.5],
];

/// The unknown region: the back of the storage room, never seen by the mapping robot.
const UNKNOWN_REGION: Rect = [16.0, 10.5, 19.85, 13.8];

/// Round pillars: centre x, centre y, diameter (m).
const PILLARS: &[[f64; 3]] = &[
    [4.0, 7.5, 0.30],
    [9.0, 7.5, 0.30],
    [14.0, 7.5, 0.30],
    [2.0, 11.0, 0.40],
    [5.0, 11.0, 0.25],
    [3.5, 4.0, 0.35],
    [12.5, 4.5, 0.20],
];

fn fill(grid: &mut OccupancyGrid, rect: Rect, value: i8) {
    let g = *grid.geometry();
    for row in 0..g.height() {
        for col in 0..g.width() {
            let [x, y] = g.cell_center(col, row);
            if x >= rect[0] && x < rect[2] && y >= rect[1] && y < rect[3] {
                grid.set(col, row, value);
            }
        }
    }
}

fn disc(grid: &mut OccupancyGrid, cx: f64, cy: f64, radius: f64) {
    let g = *grid.geometry();
    for row in 0..g.height() {
        for col in 0..g.width() {
            let [x, y] = g.cell_center(col, row);
            if (x - cx).hypot(y - cy) <= radius {
                grid.set(col, row, OCCUPIED);
            }
        }
    }
}

/// The built-in office floor: 20 m x 15 m at 0.05 m (400 x 300 cells), origin (0, 0, 0).
///
/// Seven rooms off a 2 m corridor, doors, desks and shelves, seven round pillars (0.2-0.4 m)
/// and an unknown region at the back of the storage room (north-east). Made by code, the same
/// on every call.
///
/// ```
/// let office = sensor_models_maps::office();
/// assert_eq!((office.grid.width(), office.grid.height()), (400, 300));
/// assert_eq!(office.pillars.len(), 7);
/// ```
pub fn office() -> OfficeMap {
    let geometry = GridGeometry::new(
        (OFFICE_WIDTH_M / OFFICE_RESOLUTION).round() as usize,
        (OFFICE_HEIGHT_M / OFFICE_RESOLUTION).round() as usize,
        OFFICE_RESOLUTION,
        Pose2::IDENTITY,
    )
    .unwrap_or_else(|_| unreachable!("the office geometry is valid"));
    let mut grid = OccupancyGrid::filled(geometry, FREE);
    for &r in WALLS {
        fill(&mut grid, r, OCCUPIED);
    }
    for &r in DOORS {
        fill(&mut grid, r, FREE);
    }
    for &r in FURNITURE {
        fill(&mut grid, r, OCCUPIED);
    }
    fill(&mut grid, UNKNOWN_REGION, UNKNOWN);
    let mut landmarks = Vec::with_capacity(PILLARS.len());
    for (i, &[x, y, d]) in PILLARS.iter().enumerate() {
        disc(&mut grid, x, y, d / 2.0);
        landmarks.push(Landmark {
            id: i as u32 + 1,
            x,
            y,
            signature: d,
        });
    }
    let pillars =
        LandmarkMap::new(landmarks).unwrap_or_else(|_| unreachable!("the pillar ids are unique"));
    OfficeMap { grid, pillars }
}

/// A free pose in the office's corridor, facing east: a good start for demos.
pub const OFFICE_START_POSE: Pose2 = Pose2::new(6.5, 7.5, 0.0);
