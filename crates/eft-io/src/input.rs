//! Input files read whole, safely: a regular file as it is, anything else (a FIFO such as a
//! shell's `<(...)`, a device) without blocking on open and up to a bound.

use std::path::Path;

/// Most bytes read from an input that is not a regular file (a FIFO such as a shell's
/// `<(...)`, a device): 256 MiB, so `/dev/zero` cannot grow without bound.
pub const MAX_STREAM_INPUT: u64 = 256 << 20;

/// Read an input file (record, configuration, sweep, MCAP) whole. A regular file is read
/// as it is; anything else (a FIFO, a device) is opened without blocking, so a FIFO with
/// no writer reads as empty instead of hanging, and read up to [`MAX_STREAM_INPUT`]. The
/// errors are bad inputs (exit 2).
pub fn read_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory",
        ));
    }
    if meta.is_file() {
        return std::fs::read(path);
    }
    read_stream(path)
}

/// How long a FIFO input waits for its writer before it reads as empty.
const WRITER_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// A non-regular input, read without blocking on open and up to [`MAX_STREAM_INPUT`].
fn read_stream(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let mut file = options.open(path)?;
    let mut out = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    let opened = std::time::Instant::now();
    loop {
        match file.read(&mut buf) {
            // A FIFO reads 0 until its writer opens it: wait for one up to WRITER_WAIT.
            Ok(0) if out.is_empty() && opened.elapsed() < WRITER_WAIT => {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Ok(0) => return Ok(out),
            Ok(n) => {
                out.extend_from_slice(&buf[..n]);
                if out.len() as u64 > MAX_STREAM_INPUT {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        format!(
                            "is a device or FIFO that gave more than {} MiB; eft reads at most \
                             that from anything but a regular file",
                            MAX_STREAM_INPUT >> 20
                        ),
                    ));
                }
            }
            // A writer that has not written yet.
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// [`read_file`] as UTF-8 text.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_file(path)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "is not UTF-8 text (byte {} of the file)",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}
