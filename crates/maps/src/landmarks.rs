//! Point landmarks with signatures, and line landmarks (walls): [`LandmarkMap`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{MapError, memory_path};

/// One landmark: an id, a position in the world (metres) and a signature (e.g. a pillar's
/// diameter, a beacon's code).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Landmark {
    /// The landmark's id (unique in its map).
    pub id: u32,
    /// x position in metres.
    pub x: f64,
    /// y position in metres.
    pub y: f64,
    /// The signature the sensor reports for it.
    pub signature: f64,
}

/// A line landmark (a wall): the world-frame line `x cos alpha + y sin alpha = rho`, `rho >= 0`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineLandmark {
    /// The line's id (unique among the map's lines).
    pub id: u32,
    /// Distance of the line from the world origin, metres (not negative).
    pub rho: f64,
    /// Direction of the line's normal, radians.
    pub alpha: f64,
}

impl LineLandmark {
    /// The line through two points (`None` if they coincide), in the `rho >= 0` form.
    pub fn through(id: u32, a: [f64; 2], b: [f64; 2]) -> Option<Self> {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let (nx, ny) = (-dy / len, dx / len);
        let rho = nx * a[0] + ny * a[1];
        let (rho, alpha) = if rho < 0.0 {
            (-rho, (-ny).atan2(-nx))
        } else {
            (rho, ny.atan2(nx))
        };
        Some(Self { id, rho, alpha })
    }
}

/// A feature map: the landmarks `m` of the book's Table 6.4, and line landmarks.
///
/// Stored as JSON `{"landmarks": [{"id", "x", "y", "signature"}, ...], "lines": [{"id", "rho",
/// "alpha"}, ...]}` (`lines` optional).
///
/// ```
/// use sensor_models_maps::{Landmark, LandmarkMap};
/// let map = LandmarkMap::from_json_str(
///     r#"{"landmarks": [{"id": 4, "x": 1.0, "y": 2.0, "signature": 0.3}]}"#,
/// ).unwrap();
/// assert_eq!(map.get(4).unwrap().y, 2.0);
/// assert!(map.get(5).is_none());
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LandmarkMap {
    landmarks: Vec<Landmark>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    lines: Vec<LineLandmark>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LandmarkFile {
    landmarks: Vec<Landmark>,
    #[serde(default)]
    lines: Vec<LineLandmark>,
}

impl LandmarkMap {
    /// A map from landmarks; ids must be unique and positions and signatures finite.
    ///
    /// # Errors
    /// A duplicate id, or a non-finite position or signature.
    pub fn new(landmarks: Vec<Landmark>) -> Result<Self, MapError> {
        Self::validated(landmarks, &memory_path())
    }

    fn validated(landmarks: Vec<Landmark>, path: &Path) -> Result<Self, MapError> {
        let mut ids = std::collections::HashSet::new();
        for (i, l) in landmarks.iter().enumerate() {
            for (name, v) in [("x", l.x), ("y", l.y), ("signature", l.signature)] {
                if !v.is_finite() {
                    return Err(MapError::InvalidField {
                        path: path.to_path_buf(),
                        field: format!("landmarks[{i}].{name}"),
                        value: v.to_string(),
                        reason: "must be a finite number".into(),
                    });
                }
            }
            if !ids.insert(l.id) {
                return Err(MapError::InvalidField {
                    path: path.to_path_buf(),
                    field: format!("landmarks[{i}].id"),
                    value: l.id.to_string(),
                    reason: "ids must be unique".into(),
                });
            }
        }
        Ok(Self {
            landmarks,
            lines: Vec::new(),
        })
    }

    /// The same map with line landmarks; ids must be unique among the lines, `rho` finite and
    /// not negative, `alpha` finite.
    ///
    /// # Errors
    /// A duplicate id or a bad value, named.
    pub fn with_lines(self, lines: Vec<LineLandmark>) -> Result<Self, MapError> {
        self.with_lines_from(lines, &memory_path())
    }

    fn with_lines_from(mut self, lines: Vec<LineLandmark>, path: &Path) -> Result<Self, MapError> {
        let mut ids = std::collections::HashSet::new();
        for (i, l) in lines.iter().enumerate() {
            let bad = |field: &str, value: String, reason: &str| MapError::InvalidField {
                path: path.to_path_buf(),
                field: format!("lines[{i}].{field}"),
                value,
                reason: reason.into(),
            };
            if !(l.rho.is_finite() && l.rho >= 0.0) {
                return Err(bad(
                    "rho",
                    l.rho.to_string(),
                    "must be finite and not negative",
                ));
            }
            if !l.alpha.is_finite() {
                return Err(bad("alpha", l.alpha.to_string(), "must be a finite number"));
            }
            if !ids.insert(l.id) {
                return Err(bad(
                    "id",
                    l.id.to_string(),
                    "ids must be unique among the lines",
                ));
            }
        }
        self.lines = lines;
        Ok(self)
    }

    /// The line landmarks, in file order.
    #[inline]
    pub fn lines(&self) -> &[LineLandmark] {
        &self.lines
    }

    /// The line with an id.
    pub fn line(&self, id: u32) -> Option<&LineLandmark> {
        self.lines.iter().find(|l| l.id == id)
    }

    /// The landmarks, in file order.
    #[inline]
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }

    /// Number of landmarks.
    #[inline]
    pub fn len(&self) -> usize {
        self.landmarks.len()
    }

    /// True when the map has no landmark.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.landmarks.is_empty()
    }

    /// The landmark with an id.
    pub fn get(&self, id: u32) -> Option<&Landmark> {
        self.landmarks.iter().find(|l| l.id == id)
    }

    /// Iterates over the landmarks.
    pub fn iter(&self) -> std::slice::Iter<'_, Landmark> {
        self.landmarks.iter()
    }

    /// Parses the landmarks JSON.
    ///
    /// # Errors
    /// Text that is not a landmarks JSON, a duplicate id, or a non-finite position or signature.
    pub fn from_json_str(text: &str) -> Result<Self, MapError> {
        Self::parse(text, &memory_path())
    }

    fn parse(text: &str, path: &Path) -> Result<Self, MapError> {
        let file: LandmarkFile = serde_json::from_str(text).map_err(|e| MapError::Syntax {
            path: path.to_path_buf(),
            format: "JSON",
            message: e.to_string(),
        })?;
        Self::validated(file.landmarks, path)?.with_lines_from(file.lines, path)
    }

    /// Reads a landmarks JSON file.
    ///
    /// # Errors
    /// As [`LandmarkMap::from_json_str`], or the file cannot be read; the path is named.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, MapError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// The landmarks JSON text.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Writes the landmarks JSON file (atomically: a temporary file renamed into place).
    ///
    /// # Errors
    /// The file cannot be written; the path is named.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), MapError> {
        let path = path.as_ref();
        sensor_models_core::write_atomically(path, self.to_json_string().as_bytes()).map_err(
            |source| MapError::Io {
                path: path.to_path_buf(),
                source,
            },
        )
    }
}

impl<'a> IntoIterator for &'a LandmarkMap {
    type Item = &'a Landmark;
    type IntoIter = std::slice::Iter<'a, Landmark>;
    fn into_iter(self) -> Self::IntoIter {
        self.landmarks.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_errors() {
        let map = LandmarkMap::new(vec![
            Landmark {
                id: 1,
                x: 1.0,
                y: -2.0,
                signature: 0.4,
            },
            Landmark {
                id: 7,
                x: 3.5,
                y: 0.0,
                signature: 0.2,
            },
        ])
        .unwrap();
        let back = LandmarkMap::from_json_str(&map.to_json_string()).unwrap();
        assert_eq!(back, map);
        let dup = r#"{"landmarks": [{"id": 1, "x": 0, "y": 0, "signature": 0},
                                    {"id": 1, "x": 1, "y": 0, "signature": 0}]}"#;
        let err = LandmarkMap::from_json_str(dup).unwrap_err().to_string();
        assert!(err.contains("landmarks[1].id"), "{err}");
        let missing = r#"{"landmarks": [{"id": 1, "x": 0, "signature": 0}]}"#;
        let err = LandmarkMap::from_json_str(missing).unwrap_err().to_string();
        assert!(err.contains("missing field `y`"), "{err}");
    }
}
