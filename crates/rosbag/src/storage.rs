//! rosbag2's storages, read as a stream of messages ([`for_each_message`]): a bag's directory
//! (its `metadata.yaml` names the storage and the files), or one `.mcap` or `.db3` file.
//!
//! - **MCAP** (the default since ROS 2 Iron): Foxglove's `mcap` reader, chunk by chunk (zstd or
//!   lz4), so that memory holds one chunk, not the file.
//! - **sqlite3** (Humble's default): the `messages` table joined to `topics`, in stamp order,
//!   row by row; behind the `sqlite` feature.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::BagError;

/// One serialized message as a storage holds it.
#[derive(Clone, Copy, Debug)]
pub struct RawMessage<'a> {
    /// The topic, `/scan`.
    pub topic: &'a str,
    /// The ROS 2 type name, `sensor_msgs/msg/LaserScan`.
    pub type_name: &'a str,
    /// When the recorder received it, nanoseconds.
    pub log_time: i64,
    /// The CDR bytes.
    pub data: &'a [u8],
}

/// The parts of `metadata.yaml` a reader needs.
#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: Metadata,
}

#[derive(Debug, Deserialize)]
struct Metadata {
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: String,
    #[serde(default)]
    compression_mode: String,
}

/// The first line of a parser's message (serde-saphyr draws the offending line beneath it).
fn first_line(text: &str) -> &str {
    text.lines().next().unwrap_or(text)
}

/// A storage's kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Storage {
    Mcap,
    Sqlite,
}

/// The files of a bag and their storage: a directory's from its `metadata.yaml`, a file's from
/// its extension.
fn bag_files(path: &Path) -> Result<(Storage, Vec<PathBuf>), BagError> {
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_dir() {
        return match path.extension().and_then(|e| e.to_str()) {
            Some("mcap") => Ok((Storage::Mcap, vec![path.to_path_buf()])),
            Some("db3") => Ok((Storage::Sqlite, vec![path.to_path_buf()])),
            _ => Err(BagError::Storage {
                path: path.to_path_buf(),
                message: "is neither a bag's folder (with metadata.yaml) nor a .mcap or .db3 file"
                    .into(),
            }),
        };
    }
    let yaml = path.join("metadata.yaml");
    let text = std::fs::read_to_string(&yaml).map_err(|source| BagError::Io {
        path: yaml.clone(),
        source,
    })?;
    let bad = |message: String| BagError::Storage {
        path: yaml.clone(),
        message,
    };
    let file: MetadataFile = serde_saphyr::from_str(&text).map_err(|e| {
        bad(format!(
            "not a rosbag2 metadata file: {}",
            first_line(&e.to_string())
        ))
    })?;
    let info = file.rosbag2_bagfile_information;
    let storage = match info.storage_identifier.as_str() {
        "mcap" => Storage::Mcap,
        "sqlite3" => Storage::Sqlite,
        other => {
            return Err(bad(format!(
                "storage_identifier `{other}` is not a storage this reader knows (mcap, sqlite3)"
            )));
        }
    };
    if !(info.compression_mode.is_empty() || info.compression_mode == "NONE") {
        return Err(bad(format!(
            "compression_mode {} ({}): rosbag2's file and message compression are not read; \
             re-record with MCAP's chunk compression (`--storage mcap`) or decompress with \
             `ros2 bag convert`",
            info.compression_mode, info.compression_format
        )));
    }
    if info.relative_file_paths.is_empty() {
        return Err(bad("relative_file_paths lists no file".into()));
    }
    let files = info
        .relative_file_paths
        .iter()
        .map(|f| {
            let f = Path::new(f);
            // Humble wrote the bag's own folder name in front of each file.
            let direct = path.join(f);
            if !direct.exists()
                && let Some(name) = f.file_name()
                && path.join(name).exists()
            {
                return path.join(name);
            }
            direct
        })
        .collect();
    Ok((storage, files))
}

/// Calls `visit` on every message of the bag at `path` in the storage's order (MCAP: file order,
/// which rosbag2 writes in receive order; sqlite3: by timestamp), counting the bytes of message
/// data against `max_bytes`.
///
/// # Errors
/// The files cannot be read, the metadata is not rosbag2's, a chunk is truncated or does not
/// decompress, the data exceed `max_bytes`, a `.db3` bag without the `sqlite` feature, or
/// whatever `visit` returns.
pub fn for_each_message(
    path: &Path,
    max_bytes: u64,
    visit: &mut dyn FnMut(RawMessage<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    let (storage, files) = bag_files(path)?;
    let mut total = 0u64;
    let mut counted = |file: &Path, len: usize| {
        total = total.saturating_add(len as u64);
        if total > max_bytes {
            Err(BagError::TooLarge {
                path: file.to_path_buf(),
                limit: max_bytes,
            })
        } else {
            Ok(())
        }
    };
    for file in &files {
        match storage {
            Storage::Mcap => read_mcap(file, max_bytes, &mut counted, visit)?,
            Storage::Sqlite => read_sqlite(file, &mut counted, visit)?,
        }
    }
    Ok(())
}

type Counter<'a> = dyn FnMut(&Path, usize) -> Result<(), BagError> + 'a;

fn read_mcap(
    file: &Path,
    max_bytes: u64,
    counted: &mut Counter<'_>,
    visit: &mut dyn FnMut(RawMessage<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    let f = std::fs::File::open(file).map_err(|source| BagError::Io {
        path: file.to_path_buf(),
        source,
    })?;
    read_mcap_from(BufReader::new(f), file, max_bytes, counted, visit)
}

/// Calls `visit` on every message of the MCAP stream `source` (`name` names it in errors), with
/// the limits of [`for_each_message`].
///
/// # Errors
/// As [`for_each_message`].
pub fn for_each_mcap_message(
    source: impl std::io::Read,
    name: &Path,
    max_bytes: u64,
    visit: &mut dyn FnMut(RawMessage<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    let mut total = 0u64;
    let mut counted = |file: &Path, len: usize| {
        total = total.saturating_add(len as u64);
        if total > max_bytes {
            Err(BagError::TooLarge {
                path: file.to_path_buf(),
                limit: max_bytes,
            })
        } else {
            Ok(())
        }
    };
    read_mcap_from(source, name, max_bytes, &mut counted, visit)
}

fn read_mcap_from(
    source: impl std::io::Read,
    file: &Path,
    max_bytes: u64,
    counted: &mut Counter<'_>,
    visit: &mut dyn FnMut(RawMessage<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    // No record (a chunk, decompressed) larger than the limit is allocated.
    let limit = usize::try_from(max_bytes).unwrap_or(usize::MAX);
    let options = mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(limit);
    let reader = mcap::io::MessageReader::new_with_options(source, options);
    for message in reader {
        let message = message.map_err(|e| match e {
            mcap::McapError::RecordTooLarge { .. } | mcap::McapError::ChunkTooLarge(_) => {
                BagError::TooLarge {
                    path: file.to_path_buf(),
                    limit: max_bytes,
                }
            }
            e => BagError::Storage {
                path: file.to_path_buf(),
                message: format!("not a readable MCAP file: {e}"),
            },
        })?;
        counted(file, message.data.len())?;
        let type_name = message
            .channel
            .schema
            .as_ref()
            .map_or("", |s| s.name.as_str());
        if message.channel.message_encoding != "cdr" {
            return Err(BagError::Storage {
                path: file.to_path_buf(),
                message: format!(
                    "topic {} is encoded as `{}`, not ROS 2's cdr",
                    message.channel.topic, message.channel.message_encoding
                ),
            });
        }
        visit(RawMessage {
            topic: &message.channel.topic,
            type_name,
            log_time: i64::try_from(message.log_time).unwrap_or(i64::MAX),
            data: &message.data,
        })?;
    }
    Ok(())
}

#[cfg(feature = "sqlite")]
fn read_sqlite(
    file: &Path,
    counted: &mut Counter<'_>,
    visit: &mut dyn FnMut(RawMessage<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    use rusqlite::{Connection, OpenFlags};
    let bad = |e: rusqlite::Error| BagError::Storage {
        path: file.to_path_buf(),
        message: format!("not a readable rosbag2 sqlite3 file: {e}"),
    };
    if !file.is_file() {
        return Err(BagError::Io {
            path: file.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let db = Connection::open_with_flags(file, OpenFlags::SQLITE_OPEN_READ_ONLY).map_err(bad)?;
    let mut query = db
        .prepare(
            "SELECT t.name, t.type, t.serialization_format, m.timestamp, m.data \
             FROM messages m JOIN topics t ON m.topic_id = t.id ORDER BY m.timestamp, m.id",
        )
        .map_err(bad)?;
    let mut rows = query.query([]).map_err(bad)?;
    while let Some(row) = rows.next().map_err(bad)? {
        let topic: String = row.get(0).map_err(bad)?;
        let type_name: String = row.get(1).map_err(bad)?;
        let format: String = row.get(2).map_err(bad)?;
        let log_time: i64 = row.get(3).map_err(bad)?;
        let data = row
            .get_ref(4)
            .map_err(bad)?
            .as_blob()
            .map_err(|e| bad(e.into()))?;
        if format != "cdr" {
            return Err(BagError::Storage {
                path: file.to_path_buf(),
                message: format!("topic {topic} is serialized as `{format}`, not ROS 2's cdr"),
            });
        }
        counted(file, data.len())?;
        visit(RawMessage {
            topic: &topic,
            type_name: &type_name,
            log_time,
            data,
        })?;
    }
    Ok(())
}

#[cfg(not(feature = "sqlite"))]
fn read_sqlite(
    file: &Path,
    _counted: &mut Counter<'_>,
    _visit: &mut dyn FnMut(RawMessage<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    Err(BagError::FeatureDisabled {
        path: file.to_path_buf(),
        feature: "sqlite",
    })
}
