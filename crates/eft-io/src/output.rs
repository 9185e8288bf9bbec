//! Outputs are written to a temporary file beside the target and renamed onto it at the
//! end, so a failed or interrupted run never leaves a half-written file. A target that is
//! a device or FIFO (such as `/dev/full`) is written in place: renaming onto it would
//! replace the device node.
//!
//! A command with several outputs collects them in one [`Outputs`]: each is checked when
//! it is reserved, before the work (none may be an input or another output, compared by
//! device and inode), and all are committed together at the end, so an error leaves none.
//! Every temporary file alive is listed in a registry that [`remove_temporaries`] clears,
//! for a signal handler.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What can go wrong with an output; each message names the file. `eft-lab` turns it into
/// its `LabError` with the same message.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Writing, syncing or renaming the file failed, or its path names no file.
    #[error("{path}: {source}")]
    Io {
        /// The file, as the caller named it.
        path: String,
        /// The operating system's error.
        source: io::Error,
    },
    /// The file exists and overwriting was not asked for.
    #[error("{path}: already exists")]
    Exists {
        /// The file.
        path: String,
    },
    /// The output is the same file as an input or as another output of the command.
    #[error("{path}: is the same file as the {what} {other}")]
    SameFile {
        /// The output.
        path: String,
        /// "input" or "output".
        what: &'static str,
        /// The file it is the same as.
        other: String,
    },
    /// A bug in the caller: an output used before it was reserved.
    #[error("internal error: {0}")]
    Internal(String),
}

impl OutputError {
    /// An I/O error on `path`.
    fn io(path: &Path, source: io::Error) -> Self {
        OutputError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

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
    pub fn create(path: &Path, overwrite: bool) -> Result<Self, OutputError> {
        let exists = || OutputError::Exists {
            path: path.display().to_string(),
        };
        let dest = match fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(OutputError::io(
                    path,
                    io::Error::new(io::ErrorKind::IsADirectory, "is a directory"),
                ));
            }
            Ok(m) if m.is_file() => {
                if !overwrite {
                    return Err(exists());
                }
                Some(fs::canonicalize(path).map_err(|e| OutputError::io(path, e))?)
            }
            Ok(_) => None,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                // A dangling symlink still occupies the name.
                if fs::symlink_metadata(path).is_ok() && !overwrite {
                    return Err(exists());
                }
                Some(path.to_path_buf())
            }
            Err(e) => return Err(OutputError::io(path, e)),
        };
        let (rename, file) = match dest {
            Some(dest) => {
                let (temp, file) = create_temp(&dest).map_err(|e| OutputError::io(path, e))?;
                register(&temp);
                (Some((dest, temp)), file)
            }
            None => (
                None,
                OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(|e| OutputError::io(path, e))?,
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

    /// Flush and sync the temporary file (a full disk often reports only at the sync).
    fn sync(&self) -> io::Result<()> {
        (&self.file).flush()?;
        if self.rename.is_some() {
            self.file.sync_data()?;
        }
        Ok(())
    }

    /// Flush and rename onto the target.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let path = self.path.clone();
        self.sync().map_err(|e| OutputError::io(&path, e))?;
        if let Some((dest, temp)) = &self.rename {
            if self.overwrite {
                fs::rename(temp, dest).map_err(|e| OutputError::io(&path, e))?;
            } else {
                persist_noclobber(temp, dest).map_err(|e| match e.kind() {
                    // Someone created the target meanwhile.
                    io::ErrorKind::AlreadyExists => OutputError::Exists {
                        path: path.display().to_string(),
                    },
                    _ => OutputError::io(&path, e),
                })?;
            }
            unregister(temp);
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let (false, Some((_, temp))) = (self.committed, &self.rename) {
            let _ = fs::remove_file(temp);
            unregister(temp);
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
pub fn check_target(path: &Path, overwrite: bool) -> Result<(), OutputError> {
    // Creating and dropping the writer does both checks and removes its temporary file.
    AtomicFile::create(path, overwrite).map(drop)
}

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), OutputError> {
    let out = AtomicFile::create(path, overwrite)?;
    let mut f = out.file();
    f.write_all(bytes).map_err(|e| OutputError::io(path, e))?;
    out.commit()
}

/// Temporary files alive in this process, for [`remove_temporaries`].
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn register(temp: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.push(temp.to_path_buf());
    }
}

fn unregister(temp: &Path) {
    if let Ok(mut list) = TEMPORARIES.lock() {
        list.retain(|t| t != temp);
    }
}

/// Remove every temporary output file of this process (for a SIGINT or SIGTERM handler,
/// which then exits: the writers are not told).
pub fn remove_temporaries() {
    let list = match TEMPORARIES.lock() {
        Ok(mut list) => std::mem::take(&mut *list),
        Err(poisoned) => std::mem::take(&mut *poisoned.into_inner()),
    };
    for temp in list {
        let _ = fs::remove_file(temp);
    }
}

/// What makes two paths the same file: device and inode where the file exists, else the
/// canonical directory and the name.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Identity {
    #[cfg(unix)]
    Inode(u64, u64),
    Path(PathBuf),
}

fn identity(path: &Path) -> Result<Identity, OutputError> {
    match fs::metadata(path) {
        #[cfg(unix)]
        Ok(m) => {
            use std::os::unix::fs::MetadataExt;
            Ok(Identity::Inode(m.dev(), m.ino()))
        }
        #[cfg(not(unix))]
        Ok(_) => Ok(Identity::Path(
            fs::canonicalize(path).map_err(|e| OutputError::io(path, e))?,
        )),
        Err(_) => {
            let name = path.file_name().ok_or_else(|| {
                OutputError::io(
                    path,
                    io::Error::new(io::ErrorKind::InvalidInput, "names no file"),
                )
            })?;
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            let dir = fs::canonicalize(dir).map_err(|e| OutputError::io(path, e))?;
            Ok(Identity::Path(dir.join(name)))
        }
    }
}

/// An output waiting for the commit.
enum Pending {
    /// Reserved: checked, nothing written yet.
    Reserved,
    /// Bytes to write at the commit.
    Bytes(Vec<u8>),
    /// A temporary file being written.
    File(AtomicFile),
}

/// All outputs of one command (see the [module documentation](self)).
pub struct Outputs {
    overwrite: bool,
    inputs: Vec<(PathBuf, Identity)>,
    outputs: Vec<(PathBuf, Identity, Pending)>,
}

impl Outputs {
    /// Outputs of a command reading `inputs` (files that do not exist are ignored: their
    /// reader reports them); `overwrite` replaces existing outputs.
    pub fn new(inputs: &[&Path], overwrite: bool) -> Self {
        let inputs = inputs
            .iter()
            .filter(|p| fs::metadata(p).is_ok())
            .filter_map(|p| Some((p.to_path_buf(), identity(p).ok()?)))
            .collect();
        Outputs {
            overwrite,
            inputs,
            outputs: Vec::new(),
        }
    }

    /// Reserve `path` before the work: the checks of [`check_target`], and refusal of a
    /// path that is one of the inputs or of the outputs already reserved.
    pub fn reserve(&mut self, path: &Path) -> Result<(), OutputError> {
        let id = identity(path)?;
        let clash = |what: &'static str, other: &Path| OutputError::SameFile {
            path: path.display().to_string(),
            what,
            other: other.display().to_string(),
        };
        if let Some((p, _)) = self.inputs.iter().find(|(_, i)| *i == id) {
            return Err(clash("input", p));
        }
        if let Some((p, ..)) = self.outputs.iter().find(|(_, i, _)| *i == id) {
            return Err(clash("output", p));
        }
        check_target(path, self.overwrite)?;
        self.outputs
            .push((path.to_path_buf(), id, Pending::Reserved));
        Ok(())
    }

    fn slot(&mut self, path: &Path) -> Result<&mut Pending, OutputError> {
        self.outputs
            .iter_mut()
            .find(|(p, ..)| p == path)
            .map(|(.., pending)| pending)
            .ok_or_else(|| OutputError::Internal(format!("{}: not reserved", path.display())))
    }

    /// Set the contents of reserved output `path`, written at [`Outputs::commit`].
    pub fn set(&mut self, path: &Path, bytes: Vec<u8>) -> Result<(), OutputError> {
        *self.slot(path)? = Pending::Bytes(bytes);
        Ok(())
    }

    /// [`Outputs::reserve`] `path` unless it is reserved, then [`Outputs::set`] it: for
    /// outputs whose names are known only after the work (a report's figures).
    pub fn put(&mut self, path: &Path, bytes: Vec<u8>) -> Result<(), OutputError> {
        if !self.outputs.iter().any(|(p, ..)| p == path) {
            self.reserve(path)?;
        }
        self.set(path, bytes)
    }

    /// The temporary file of reserved output `path`, to write now and commit with the rest.
    pub fn file(&mut self, path: &Path) -> Result<&AtomicFile, OutputError> {
        let overwrite = self.overwrite;
        let slot = self.slot(path)?;
        if !matches!(slot, Pending::File(_)) {
            *slot = Pending::File(AtomicFile::create(path, overwrite)?);
        }
        match slot {
            Pending::File(f) => Ok(f),
            _ => Err(OutputError::Internal("output slot".into())),
        }
    }

    /// Write every pending output to its temporary file and sync it, then rename them all
    /// onto their targets; on an error before the renames nothing is left behind.
    pub fn commit(self) -> Result<(), OutputError> {
        let mut staged = Vec::with_capacity(self.outputs.len());
        for (path, _, pending) in self.outputs {
            let file = match pending {
                Pending::Reserved => continue,
                Pending::File(f) => f,
                Pending::Bytes(bytes) => {
                    let f = AtomicFile::create(&path, self.overwrite)?;
                    f.file()
                        .write_all(&bytes)
                        .map_err(|e| OutputError::io(&path, e))?;
                    f
                }
            };
            file.sync().map_err(|e| OutputError::io(&path, e))?;
            staged.push(file);
        }
        for file in staged {
            file.commit()?;
        }
        Ok(())
    }
}
