//! The 3-D transforms against rotation matrices (an independent formula), the static tree and
//! the series against compositions done by hand, and CDR: every message round-trips, a
//! big-endian message reads, and every truncation is an error, never a panic.

use approx::assert_abs_diff_eq;
use sensor_models_core::Pose2;
use sensor_models_rosbag::cdr::CdrReader;
use sensor_models_rosbag::frames::{StaticTree, Transform3, TransformSeries};
use sensor_models_rosbag::messages::{
    Header, LaserScan, StampedPose, TfMessage, Time, TransformStamped,
};

/// A seeded generator of numbers in [-1, 1) (no dependency needed for a test's noise).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn transform(&mut self) -> Transform3 {
        Transform3 {
            translation: [self.next() * 3.0, self.next() * 3.0, self.next()],
            rotation: [self.next(), self.next(), self.next(), self.next()],
        }
        .normalized()
        .unwrap()
    }
}

/// The rotation matrix of a unit quaternion, by the textbook formula.
fn matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn apply(m: &[[f64; 3]; 3], t: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + t[i])
}

fn point_through(t: &Transform3, p: [f64; 3]) -> [f64; 3] {
    let r = t.rotate(p);
    [0, 1, 2].map(|i| r[i] + t.translation[i])
}

#[test]
fn composition_and_inverse_agree_with_rotation_matrices() {
    let mut rng = Lcg(7);
    for _ in 0..200 {
        let (a, b) = (rng.transform(), rng.transform());
        let p = [rng.next() * 5.0, rng.next() * 5.0, rng.next() * 5.0];
        // a.then(b) maps p as a(b(p)).
        let inner = apply(&matrix(b.rotation), b.translation, p);
        let want = apply(&matrix(a.rotation), a.translation, inner);
        let got = point_through(&a.then(&b), p);
        for i in 0..3 {
            assert_abs_diff_eq!(got[i], want[i], epsilon = 1e-12);
        }
        let back = point_through(&a.inverse(), point_through(&a, p));
        for i in 0..3 {
            assert_abs_diff_eq!(back[i], p[i], epsilon = 1e-12);
        }
        // The planar pose: the origin, and the heading of the x axis by the matrix.
        let m = matrix(a.rotation);
        let pose = a.to_pose2();
        assert_abs_diff_eq!(pose.theta, m[1][0].atan2(m[0][0]), epsilon = 1e-12);
        assert_eq!(a.is_upside_down(), m[2][2] < 0.0);
    }
}

#[test]
fn planar_poses_round_trip_and_compose_as_pose2_does() {
    let mut rng = Lcg(11);
    for _ in 0..500 {
        let a = Pose2::new(
            rng.next() * 10.0,
            rng.next() * 10.0,
            rng.next() * std::f64::consts::PI,
        );
        let b = Pose2::new(rng.next(), rng.next(), rng.next() * std::f64::consts::PI);
        let back = Transform3::from_pose2(a).to_pose2();
        assert_abs_diff_eq!(back.x, a.x);
        assert_abs_diff_eq!(back.theta, a.theta, epsilon = 1e-15);
        let composed = Transform3::from_pose2(a)
            .then(&Transform3::from_pose2(b))
            .to_pose2();
        let want = (a * b).wrapped();
        assert_abs_diff_eq!(composed.x, want.x, epsilon = 1e-12);
        assert_abs_diff_eq!(composed.y, want.y, epsilon = 1e-12);
        assert_abs_diff_eq!(
            sensor_models_core::wrap_angle(composed.theta - want.theta),
            0.0,
            epsilon = 1e-12
        );
    }
}

#[test]
fn the_static_tree_chains_and_the_series_interpolates_without_extrapolating() {
    let (a, b, c) = (
        Transform3::from_pose2(Pose2::new(0.1, 0.0, 0.0)),
        Transform3::from_pose2(Pose2::new(0.2, 0.05, 0.3)).then(&Transform3::roll(0.2)),
        Transform3::from_pose2(Pose2::new(-0.3, 0.1, 1.0)),
    );
    let mut tree = StaticTree::default();
    tree.insert("base_footprint", "base_link", a);
    tree.insert("base_link", "laser", b);
    tree.insert("base_link", "camera", c);
    let p = [1.0, 2.0, 0.5];
    let laser = tree.lookup("base_footprint", "laser").unwrap();
    let want = point_through(&a, point_through(&b, p));
    let got = point_through(&laser, p);
    for i in 0..3 {
        assert_abs_diff_eq!(got[i], want[i], epsilon = 1e-12);
    }
    // Siblings: the camera seen from the laser.
    let seen = tree.lookup("laser", "camera").unwrap();
    let want = point_through(&b.inverse(), point_through(&c, p));
    let got = point_through(&seen, p);
    for i in 0..3 {
        assert_abs_diff_eq!(got[i], want[i], epsilon = 1e-12);
    }
    assert!(tree.lookup("base_footprint", "gps").is_none());
    // A cycle ends the walk rather than looping.
    tree.insert("laser", "base_footprint", a);
    let _ = tree.lookup("camera", "laser");

    let mut series = TransformSeries::default();
    series.push(2_000, Transform3::from_pose2(Pose2::new(2.0, 0.0, 0.4)));
    series.push(1_000, Transform3::from_pose2(Pose2::new(1.0, 0.0, 0.0)));
    series.finish();
    assert!(series.at(999).is_none() && series.at(2_001).is_none());
    let mid = series.at(1_500).unwrap().to_pose2();
    assert_abs_diff_eq!(mid.x, 1.5, epsilon = 1e-12);
    assert_abs_diff_eq!(mid.theta, 0.2, epsilon = 1e-12);
    assert_eq!(series.at(2_000).unwrap().to_pose2().theta, 0.4);
}

fn messages() -> Vec<(&'static str, Vec<u8>)> {
    let header = Header {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        frame_id: "laser".into(),
    };
    let scan = LaserScan {
        header: header.clone(),
        angle_min: -2.0,
        angle_max: 2.0,
        angle_increment: 0.01,
        time_increment: 1e-5,
        scan_time: 0.1,
        range_min: 0.05,
        range_max: 30.0,
        ranges: (0..401).map(|i| i as f32 * 0.1).collect(),
        intensities: vec![7.0; 401],
    };
    assert_eq!(LaserScan::from_cdr(&scan.to_cdr()).unwrap(), scan);
    let tf = TfMessage {
        transforms: vec![
            TransformStamped {
                header: header.clone(),
                child_frame_id: "base_footprint".into(),
                transform: Transform3::from_pose2(Pose2::new(1.0, 2.0, 0.5)),
            };
            3
        ],
    };
    assert_eq!(TfMessage::from_cdr(&tf.to_cdr()).unwrap(), tf);
    let pose = StampedPose {
        header,
        child_frame_id: String::new(),
        pose: Transform3::from_pose2(Pose2::new(-1.0, 0.5, 2.0)),
    };
    let type_name = "geometry_msgs/msg/PoseStamped";
    assert_eq!(
        StampedPose::from_cdr(type_name, &pose.to_cdr()).unwrap(),
        pose
    );
    vec![
        ("scan", scan.to_cdr()),
        ("tf", tf.to_cdr()),
        ("pose", pose.to_cdr()),
    ]
}

#[test]
fn every_message_round_trips_and_every_truncation_is_an_error() {
    for (what, bytes) in messages() {
        for cut in 0..bytes.len() {
            let short = &bytes[..cut];
            let ok = match what {
                "scan" => LaserScan::from_cdr(short).is_ok(),
                "tf" => TfMessage::from_cdr(short).is_ok(),
                _ => StampedPose::from_cdr("geometry_msgs/msg/PoseStamped", short).is_ok(),
            };
            assert!(!ok, "{what} cut to {cut} of {} bytes reads", bytes.len());
        }
    }
    // An Odometry is a pose after a child frame, with a covariance and a twist after it.
    assert!(StampedPose::from_cdr("nav_msgs/msg/Odometry", &[0, 1, 0, 0]).is_err());
    assert!(StampedPose::from_cdr("std_msgs/msg/String", &[0, 1, 0, 0]).is_err());
}

#[test]
fn a_big_endian_message_reads_as_its_little_endian_twin() {
    // builtin_interfaces/Time then a string, by hand: 00 00 = big-endian CDR.
    let mut be = vec![0u8, 0, 0, 0];
    be.extend_from_slice(&7i32.to_be_bytes());
    be.extend_from_slice(&9u32.to_be_bytes());
    be.extend_from_slice(&3u32.to_be_bytes());
    be.extend_from_slice(b"ab\0");
    let mut r = CdrReader::new(&be).unwrap();
    assert_eq!(r.i32().unwrap(), 7);
    assert_eq!(r.u32().unwrap(), 9);
    assert_eq!(r.string().unwrap(), "ab");
    assert!(
        CdrReader::new(&[0, 3, 0, 0]).is_err(),
        "parameter-list CDR is refused"
    );
    // A sequence count larger than the message is refused before allocating.
    let mut huge = vec![0u8, 1, 0, 0];
    huge.extend_from_slice(&u32::MAX.to_le_bytes());
    assert!(CdrReader::new(&huge).unwrap().f32_sequence().is_err());
}
