//! Writing files so that nothing is lost: [`write_atomically`], [`write_all_atomically`],
//! [`AtomicFile`].
//!
//! Every file the project writes goes to a temporary file in the target's own folder, is
//! flushed and synced, and is renamed over the target only once it is complete. A failure at any
//! point (a full disk, a target that is a folder, an encoder error) removes the temporary file and
//! leaves the target, and every other file, as it was.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written beside its target; [`AtomicFile::commit`] renames it into place, and
/// dropping it uncommitted removes it.
///
/// ```
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("sm-atomic-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let target = dir.join("out.txt");
/// std::fs::write(&target, "old").unwrap();
/// {
///     let mut f = sensor_models_core::AtomicFile::create(&target).unwrap();
///     f.write_all(b"half").unwrap();
///     // Dropped without commit: the target keeps its old contents.
/// }
/// assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
/// let mut f = sensor_models_core::AtomicFile::create(&target).unwrap();
/// f.write_all(b"new").unwrap();
/// f.commit().unwrap();
/// assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
/// assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1); // no temporary file left
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    temporary: PathBuf,
    file: Option<io::BufWriter<File>>,
}

fn temporary_beside(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    target.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id()))
}

fn refuse_directory(target: &Path) -> io::Result<()> {
    if target.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "is a folder, not a file",
        ));
    }
    Ok(())
}

impl AtomicFile {
    /// Starts writing `target`: creates a new temporary file in its folder.
    ///
    /// # Errors
    /// The target is a folder, or the temporary file cannot be created (a missing folder, no
    /// permission).
    pub fn create(target: impl AsRef<Path>) -> io::Result<Self> {
        let target = target.as_ref().to_path_buf();
        refuse_directory(&target)?;
        let temporary = temporary_beside(&target);
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&temporary)?;
        Ok(Self {
            target,
            temporary,
            file: Some(io::BufWriter::new(file)),
        })
    }

    /// The file this will replace.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs and closes the temporary file, without renaming it yet.
    fn finish(&mut self) -> io::Result<()> {
        if let Some(w) = self.file.take() {
            let file = w.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
        }
        Ok(())
    }

    /// Finishes the file and renames it over the target.
    ///
    /// # Errors
    /// Flushing, syncing or renaming failed; the temporary file is removed and the target is
    /// unchanged.
    pub fn commit(mut self) -> io::Result<()> {
        self.finish()?;
        refuse_directory(&self.target)?;
        std::fs::rename(&self.temporary, &self.target)?;
        // Renamed: nothing for Drop to remove.
        self.temporary = PathBuf::new();
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(io::Error::other("the file is already finished")),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match &mut self.file {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        self.file.take();
        if !self.temporary.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

/// Writes `bytes` to `path` atomically (see the module docs).
///
/// # Errors
/// As [`AtomicFile::create`] and [`AtomicFile::commit`]; the target is then unchanged.
pub fn write_atomically(path: impl AsRef<Path>, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// Writes several files that belong together (a map's YAML and its image): every one is written
/// to its temporary file first, and only when all are complete are they renamed into place, in
/// the order given (put the file that refers to the others last).
///
/// # Errors
/// The path of the first file that failed, with the error; when the failure is in writing, no
/// target has changed.
pub fn write_all_atomically(files: &[(&Path, &[u8])]) -> Result<(), (PathBuf, io::Error)> {
    let mut pending = Vec::with_capacity(files.len());
    for (path, bytes) in files {
        let mut f = AtomicFile::create(path).map_err(|e| (path.to_path_buf(), e))?;
        f.write_all(bytes)
            .and_then(|()| f.finish())
            .map_err(|e| (path.to_path_buf(), e))?;
        pending.push(f);
    }
    for f in pending {
        let target = f.target.clone();
        f.commit().map_err(|e| (target, e))?;
    }
    Ok(())
}

/// Whether two paths name the same existing file (through links and `..`), so that a command
/// can refuse to write over a file it is reading.
pub fn same_file(a: impl AsRef<Path>, b: impl AsRef<Path>) -> bool {
    match (
        std::fs::canonicalize(a.as_ref()),
        std::fs::canonicalize(b.as_ref()),
    ) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sm-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_writer_that_fails_midway_leaves_the_target_and_no_temporary() {
        let d = dir("fail");
        let target = d.join("keep.json");
        std::fs::write(&target, "good").unwrap();
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(b"partial").unwrap();
        // The writer fails after some bytes: the caller returns without commit.
        drop(f);
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "good");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_folder_in_the_way_fails_before_any_file_changes() {
        let d = dir("folder");
        std::fs::create_dir(d.join("map.yaml")).unwrap();
        let pgm = d.join("map.pgm");
        let yaml = d.join("map.yaml");
        let e = write_all_atomically(&[(&pgm, b"P5"), (&yaml, b"image: map.pgm")]).unwrap_err();
        assert_eq!(e.0, yaml);
        assert!(!pgm.exists(), "no stray image");
        let names: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(names.len(), 1, "only the folder that was there");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn same_file_sees_through_dot_dot() {
        let d = dir("same");
        let a = d.join("a.txt");
        std::fs::write(&a, "x").unwrap();
        let via = d.join("sub").join("..").join("a.txt");
        std::fs::create_dir(d.join("sub")).unwrap();
        assert!(same_file(&a, &via));
        assert!(!same_file(&a, d.join("b.txt")));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
