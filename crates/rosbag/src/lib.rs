//! ROS 2 bags for sensor-models: a robot's recording read as a localization log, and any log
//! written as a bag.
//!
//! The people this is for record their robots with `ros2 bag record /scan /tf /tf_static` and
//! run nav2. [`read_bag`] turns such a bag into the [`LoggedScan`] records every log command of
//! the project reads (the CARMEN reader gives the same records), resolving frames as nav2
//! does: the laser's mount from `/tf_static` (the base frame to the scan's `frame_id`, through
//! any chain of static frames, an upside-down laser detected), the odometry at each scan's stamp
//! from `/tf` (`odom` to the base frame, interpolated between the two nearest transforms as
//! tf2 does, never extrapolated) or from an Odometry topic, and the ground truth, when there is
//! one, from a pose topic or a TUM file. [`write_bag`] goes the other way, so that every CARMEN
//! log can be replayed into nav2.
//!
//! - Storages: MCAP (ROS 2's default since Iron; [`storage`]), a bag's directory with its
//!   `metadata.yaml` or one `.mcap` file; sqlite3 (`.db3`, Humble's default) behind the
//!   `sqlite` feature. Messages are streamed: memory holds the scans and the transforms, one
//!   MCAP chunk at a time, and a bag over [`BagOptions::max_bytes`] of messages is refused.
//! - Messages ([`messages`], on [`cdr`]): `sensor_msgs/msg/LaserScan`, `tf2_msgs/msg/TFMessage`,
//!   `nav_msgs/msg/Odometry`, `geometry_msgs/msg/PoseStamped` and
//!   `PoseWithCovarianceStamped`.
//! - Frames ([`frames`]): nav2's names by default (`/scan`, `odom`, `base_footprint`).
//!
//! A log on the built-in office, written as a bag and read back:
//!
//! ```
//! use sensor_models_core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
//! use sensor_models_raycast::LoggedScan;
//! use sensor_models_rosbag::{BagOptions, Truth, WriteOptions, read_bag, write_bag};
//!
//! let geometry = ScanGeometry::new(ScanLayout {
//!     sensor_pose: Pose2::new(0.2, 0.0, 0.1), // 0.2 m ahead, yawed
//!     ..ScanLayout::full_circle(8, 10.0)
//! })
//! .unwrap();
//! let records: Vec<LoggedScan> = (0..5)
//!     .map(|i| LoggedScan {
//!         line: i + 1,
//!         pose: Pose2::new(1.0 + 0.1 * i as f64, 2.0, 0.05 * i as f64),
//!         scan: RangeScan::new(geometry.clone(), vec![3.0; 8]).unwrap(),
//!         timestamp: 100.0 + 0.1 * i as f64,
//!         odometry: Some(Pose2::new(0.1 * i as f64, 0.0, 0.05 * i as f64)),
//!     })
//!     .collect();
//! let dir = std::env::temp_dir().join(format!("sensor-models-doc-bag-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! write_bag(&dir, &records, &WriteOptions::default()).unwrap();
//! let options = BagOptions::default().with_truth(Truth::Topic("/ground_truth".into()));
//! let log = read_bag(&dir, &options).unwrap();
//! assert!(log.has_truth);
//! assert_eq!(log.scans.len(), 5);
//! let back = &log.scans[3];
//! assert!(back.pose.distance(&records[3].pose) < 1e-9);
//! assert!(back.odometry.unwrap().distance(&records[3].odometry.unwrap()) < 1e-9);
//! assert!(back.scan.geometry().sensor_pose().distance(&Pose2::new(0.2, 0.0, 0.1)) < 1e-9);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```
#![deny(missing_docs)]

pub mod cdr;
mod error;
pub mod frames;
pub mod messages;
mod read;
pub mod storage;
pub mod tum;
mod write;

pub use error::BagError;
pub use read::{BagLog, BagOptions, Truth, range_scan, read_bag, read_mcap};
pub use sensor_models_raycast::LoggedScan;
pub use write::{WriteOptions, WriteSummary, laser_scan, write_bag};
