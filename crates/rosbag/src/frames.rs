//! Frames as tf2 keeps them: rigid transforms in 3-D ([`Transform3`]), the static tree of
//! `/tf_static` ([`StaticTree`]: the laser's mount on the robot through any chain of frames),
//! and one moving transform over time ([`TransformSeries`]: `odom` to the base frame,
//! interpolated between the two nearest stamps as tf2's `lookupTransform` does, and never
//! extrapolated).
//!
//! A 2-D filter sees a 3-D transform through [`Transform3::to_pose2`]: the child's origin on
//! the ground plane and the heading of its x axis. A laser mounted upside down (its z axis
//! pointing down) sweeps the other way round: [`Transform3::is_upside_down`] says so, and the
//! bag reader negates the scan's angles.
//!
//! ```
//! use sensor_models_core::Pose2;
//! use sensor_models_rosbag::frames::Transform3;
//! // A laser 0.2 m ahead, yawed 0.3 rad, rolled over (upside down).
//! let mount = Transform3::from_pose2(Pose2::new(0.2, 0.0, 0.3)).then(&Transform3::roll(std::f64::consts::PI));
//! assert!(mount.is_upside_down());
//! let p = mount.to_pose2();
//! assert!((p.x - 0.2).abs() < 1e-12 && (p.theta - 0.3).abs() < 1e-12);
//! ```

use std::collections::HashMap;

use sensor_models_core::Pose2;

/// A rigid transform: the child frame's origin (`translation`, metres) and orientation
/// (`rotation`, a unit quaternion `x, y, z, w`) in the parent frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform3 {
    /// The child's origin in the parent, metres.
    pub translation: [f64; 3],
    /// The child's orientation in the parent: `x, y, z, w`.
    pub rotation: [f64; 4],
}

impl Transform3 {
    /// No motion.
    pub const IDENTITY: Self = Self {
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };

    /// A planar pose as a transform (a yaw about z).
    pub fn from_pose2(p: Pose2) -> Self {
        let (s, c) = (p.theta / 2.0).sin_cos();
        Self {
            translation: [p.x, p.y, 0.0],
            rotation: [0.0, 0.0, s, c],
        }
    }

    /// A roll of `angle` about x.
    pub fn roll(angle: f64) -> Self {
        let (s, c) = (angle / 2.0).sin_cos();
        Self {
            translation: [0.0; 3],
            rotation: [s, 0.0, 0.0, c],
        }
    }

    /// The same rotation with a quaternion of length 1, or `None` when the quaternion is
    /// zero or a number is not finite.
    pub fn normalized(&self) -> Option<Self> {
        let q = self.rotation;
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let finite = self.translation.iter().chain(&q).all(|v| v.is_finite());
        // A quaternion of length 1 to rounding stays as written (dividing by its length would
        // move it by an ulp).
        let scale = if (n - 1.0).abs() < 1e-12 { 1.0 } else { n };
        (finite && n > 1e-9).then(|| Self {
            translation: self.translation,
            rotation: q.map(|v| v / scale),
        })
    }

    /// The vector `v` (in the child frame) rotated into the parent frame.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = self.rotation;
        // v + 2 q_v x (q_v x v + w v)
        let t = [
            y * v[2] - z * v[1] + w * v[0],
            z * v[0] - x * v[2] + w * v[1],
            x * v[1] - y * v[0] + w * v[2],
        ];
        [
            v[0] + 2.0 * (y * t[2] - z * t[1]),
            v[1] + 2.0 * (z * t[0] - x * t[2]),
            v[2] + 2.0 * (x * t[1] - y * t[0]),
        ]
    }

    /// `self` followed by `next`: `next`'s child in `self`'s parent.
    pub fn then(&self, next: &Transform3) -> Transform3 {
        let r = self.rotate(next.translation);
        let [x1, y1, z1, w1] = self.rotation;
        let [x2, y2, z2, w2] = next.rotation;
        Transform3 {
            translation: [
                self.translation[0] + r[0],
                self.translation[1] + r[1],
                self.translation[2] + r[2],
            ],
            rotation: [
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            ],
        }
    }

    /// The parent's pose in the child.
    pub fn inverse(&self) -> Transform3 {
        let [x, y, z, w] = self.rotation;
        let conj = Transform3 {
            translation: [0.0; 3],
            rotation: [-x, -y, -z, w],
        };
        let t = conj.rotate(self.translation);
        Transform3 {
            translation: [-t[0], -t[1], -t[2]],
            rotation: conj.rotation,
        }
    }

    /// The planar pose a 2-D filter uses: the origin's `x, y`, and the heading of the child's x
    /// axis in the parent's ground plane (for an upside-down child its x axis still points
    /// the way it faces).
    pub fn to_pose2(&self) -> Pose2 {
        let [x, y, z, w] = self.rotation;
        if x == 0.0 && y == 0.0 {
            // A yaw alone: read back as written (2 atan2(z, w) returns the yaw a writer's
            // sin and cos of its half came from, where the general formula is an ulp off).
            let yaw = 2.0 * z.atan2(w);
            return Pose2::new(
                self.translation[0],
                self.translation[1],
                sensor_models_core::wrap_angle(yaw),
            );
        }
        let ax = self.rotate([1.0, 0.0, 0.0]);
        Pose2::new(self.translation[0], self.translation[1], ax[1].atan2(ax[0]))
    }

    /// Whether the child's z axis points down in the parent (a laser mounted upside down).
    pub fn is_upside_down(&self) -> bool {
        self.rotate([0.0, 0.0, 1.0])[2] < 0.0
    }

    /// The transform a fraction `s` of the way from `self` to `other`: translations linearly,
    /// rotations by spherical interpolation (tf2's `lerp` and `slerp`).
    pub fn interpolate(&self, other: &Transform3, s: f64) -> Transform3 {
        let lerp = |a: f64, b: f64| a + (b - a) * s;
        let a = self.rotation;
        let mut b = other.rotation;
        let mut dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        if dot < 0.0 {
            b = b.map(|v| -v);
            dot = -dot;
        }
        let rotation = if dot > 0.9995 {
            let q = [0, 1, 2, 3].map(|i| lerp(a[i], b[i]));
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            q.map(|v| v / n)
        } else {
            let theta = dot.min(1.0).acos();
            let (wa, wb) = (
                ((1.0 - s) * theta).sin() / theta.sin(),
                (s * theta).sin() / theta.sin(),
            );
            [0, 1, 2, 3].map(|i| wa * a[i] + wb * b[i])
        };
        Transform3 {
            translation: [0, 1, 2].map(|i| lerp(self.translation[i], other.translation[i])),
            rotation,
        }
    }
}

/// The static transforms of `/tf_static`: each child frame's parent and its pose in it.
#[derive(Clone, Debug, Default)]
pub struct StaticTree {
    parents: HashMap<String, (String, Transform3)>,
}

impl StaticTree {
    /// Adds (or replaces, as tf2 does with a newer static transform) `child`'s pose in `parent`.
    pub fn insert(&mut self, parent: &str, child: &str, transform: Transform3) {
        self.parents
            .insert(child.to_string(), (parent.to_string(), transform));
    }

    /// How many frames have a parent.
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    /// Whether no transform was given.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// Each `parent -> child` edge, sorted (for messages that say what a bag has).
    pub fn edges(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .parents
            .iter()
            .map(|(c, (p, _))| format!("{p} -> {c}"))
            .collect();
        out.sort();
        out
    }

    /// `frame`'s pose in the root of its tree, and the root's name (a cycle stops the walk).
    fn to_root(&self, frame: &str) -> (String, Transform3) {
        let mut pose = Transform3::IDENTITY;
        let mut at = frame.to_string();
        for _ in 0..=self.parents.len() {
            match self.parents.get(&at) {
                Some((parent, t)) => {
                    pose = t.then(&pose);
                    at = parent.clone();
                }
                None => break,
            }
        }
        (at, pose)
    }

    /// `child`'s pose in `parent` through the tree, or `None` when they are not connected.
    pub fn lookup(&self, parent: &str, child: &str) -> Option<Transform3> {
        let (root_p, p) = self.to_root(parent);
        let (root_c, c) = self.to_root(child);
        (root_p == root_c).then(|| p.inverse().then(&c))
    }
}

/// One transform over time (`odom` to the base frame from `/tf`, or a pose topic), looked up
/// at any stamp between its first and last.
#[derive(Clone, Debug, Default)]
pub struct TransformSeries {
    samples: Vec<(i64, Transform3)>,
    sorted: bool,
}

impl TransformSeries {
    /// Adds the transform at `stamp` (nanoseconds).
    pub fn push(&mut self, stamp: i64, transform: Transform3) {
        if self.samples.last().is_some_and(|(t, _)| *t > stamp) {
            self.sorted = false;
        }
        self.samples.push((stamp, transform));
    }

    /// How many samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Sorts the samples by stamp (stable: of samples at one stamp the last pushed wins).
    pub fn finish(&mut self) {
        if !self.sorted {
            self.samples.sort_by_key(|(t, _)| *t);
            self.sorted = true;
        }
    }

    /// The first and last stamps.
    pub fn span(&self) -> Option<(i64, i64)> {
        Some((self.samples.first()?.0, self.samples.last()?.0))
    }

    /// The transform at `stamp`: a sample's own at its stamp, else interpolated between the
    /// samples either side; `None` before the first or after the last (no extrapolation).
    ///
    /// # Panics
    /// Samples pushed out of order and not [`finish`](Self::finish)ed.
    pub fn at(&self, stamp: i64) -> Option<Transform3> {
        assert!(
            self.sorted || self.samples.is_sorted_by_key(|s| s.0),
            "TransformSeries::finish before at"
        );
        let after = self.samples.partition_point(|(t, _)| *t <= stamp);
        // The last sample at or before the stamp.
        let (t0, a) = *self.samples.get(after.checked_sub(1)?)?;
        if t0 == stamp {
            return Some(a);
        }
        let (t1, b) = *self.samples.get(after)?;
        let s = (stamp - t0) as f64 / (t1 - t0) as f64;
        Some(a.interpolate(&b, s))
    }
}
