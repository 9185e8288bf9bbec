//! Outputs are written to a temporary file beside the target and renamed onto it at the
//! end, so a failed or interrupted run never leaves a half-written file. A target that is
//! a device or FIFO (such as `/dev/full`) is written in place: renaming onto it would
//! replace the device node.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::LabError;

/// A file being written: a temporary file that becomes the target on
/// [`AtomicFile::commit`], removed if dropped before.
#[derive(Debug)]
pub struct AtomicFile {
    /// The path as the caller named it (for messages).
    path: PathBuf,
    /// The file renamed onto (symlinks resolved), and the temporary; None when in place.
    rename: Option<(PathBuf, PathBuf)>,
    file: File,
    overwrite: bool,
    committed: bool,
}

impl AtomicFile {
    /// Start writing `path`; refuses an existing target unless `overwrite`.
    pub fn create(path: &Path, overwrite: bool) -> Result<Self, LabError> {
        let exists = || LabError::OutputExists {
            path: path.display().to_string(),
        };
        let dest = match fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(LabError::io(
                    path,
                    io::Error::new(io::ErrorKind::IsADirectory, "is a directory"),
                ));
            }
            Ok(m) if m.is_file() => {
                if !overwrite {
                    return Err(exists());
                }
                Some(fs::canonicalize(path).map_err(|e| LabError::io(path, e))?)
            }
            Ok(_) => None,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                // A dangling symlink still occupies the name.
                if fs::symlink_metadata(path).is_ok() && !overwrite {
                    return Err(exists());
                }
                Some(path.to_path_buf())
            }
            Err(e) => return Err(LabError::io(path, e)),
        };
        let (rename, file) = match dest {
            Some(dest) => {
                let (temp, file) = create_temp(&dest).map_err(|e| LabError::io(path, e))?;
                (Some((dest, temp)), file)
            }
            None => (
                None,
                OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(|e| LabError::io(path, e))?,
            ),
        };
        Ok(AtomicFile {
            path: path.to_path_buf(),
            rename,
            file,
            overwrite,
            committed: false,
        })
    }

    /// The open file to write.
    pub fn file(&self) -> &File {
        &self.file
    }

    /// The target path as given.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush and rename onto the target.
    pub fn commit(mut self) -> Result<(), LabError> {
        let path = self.path.clone();
        self.file.flush().map_err(|e| LabError::io(&path, e))?;
        if let Some((dest, temp)) = &self.rename {
            // A full disk often reports only at the sync.
            self.file.sync_data().map_err(|e| LabError::io(&path, e))?;
            if self.overwrite {
                fs::rename(temp, dest).map_err(|e| LabError::io(&path, e))?;
            } else {
                persist_noclobber(temp, dest).map_err(|e| match e.kind() {
                    // Someone created the target meanwhile.
                    io::ErrorKind::AlreadyExists => LabError::OutputExists {
                        path: path.display().to_string(),
                    },
                    _ => LabError::io(&path, e),
                })?;
            }
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let (false, Some((_, temp))) = (self.committed, &self.rename) {
            let _ = fs::remove_file(temp);
        }
    }
}

/// Move `temp` onto `dest` only if `dest` does not exist, atomically: a hard link fails
/// with `AlreadyExists` if another process created `dest` since the checks, where a check
/// followed by a rename would replace its file. On a file system without hard links it
/// falls back to that check and rename.
fn persist_noclobber(temp: &Path, dest: &Path) -> io::Result<()> {
    match fs::hard_link(temp, dest) {
        Ok(()) => fs::remove_file(temp),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Err(e),
        Err(_) => {
            if fs::symlink_metadata(dest).is_ok() {
                return Err(io::ErrorKind::AlreadyExists.into());
            }
            fs::rename(temp, dest)
        }
    }
}

/// Create `.{name}.tmp-{pid}-{n}` next to `dest`, never reusing an existing name.
fn create_temp(dest: &Path) -> io::Result<(PathBuf, File)> {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let name = dest
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"))?;
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let pid = std::process::id();
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp = dir.join(format!(".{}.tmp-{pid}-{n}", name.to_string_lossy()));
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(f) => return Ok((temp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Check, before any work, that [`AtomicFile::create`] will accept `path`: the same
/// refusals (a directory; an existing file without `overwrite`), and a probe temporary file
/// in the target's directory, so that a missing or unwritable directory fails before a
/// long run rather than after it.
pub fn check_target(path: &Path, overwrite: bool) -> Result<(), LabError> {
    // Creating and dropping the writer does both checks and removes its temporary file.
    AtomicFile::create(path, overwrite).map(drop)
}

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), LabError> {
    let out = AtomicFile::create(path, overwrite)?;
    let mut f = out.file();
    f.write_all(bytes).map_err(|e| LabError::io(path, e))?;
    out.commit()
}
