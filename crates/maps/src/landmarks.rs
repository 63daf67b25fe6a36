//! Point landmarks with signatures: [`LandmarkMap`].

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

/// A feature map: the landmarks `m` of the book's Table 6.4.
///
/// Stored as JSON `{"landmarks": [{"id", "x", "y", "signature"}, ...]}`.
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
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LandmarkFile {
    landmarks: Vec<Landmark>,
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
        Ok(Self { landmarks })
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
        Self::validated(file.landmarks, path)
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
