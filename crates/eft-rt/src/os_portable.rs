//! The paced loop's clock and sleeps on systems other than Linux, through std: relative
//! sleeps (coarser than an absolute deadline), and no real-time scheduling or memory lock,
//! which report `Unsupported` so `eft rt` says what it could not do.

use std::io;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn origin() -> Instant {
    static ORIGIN: OnceLock<Instant> = OnceLock::new();
    *ORIGIN.get_or_init(Instant::now)
}

/// A monotonic clock now, in nanoseconds since its first reading.
#[inline]
pub(super) fn now_ns() -> u64 {
    u64::try_from(origin().elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// Sleep until `deadline_ns` on [`now_ns`]'s clock.
pub(super) fn sleep_until(deadline_ns: u64) {
    let now = now_ns();
    if deadline_ns > now {
        std::thread::sleep(Duration::from_nanos(deadline_ns - now));
    }
}

fn unsupported(what: &str) -> io::Error {
    io::Error::new(io::ErrorKind::Unsupported, format!("{what} needs Linux"))
}

/// SCHED_FIFO is Linux's: unsupported here.
pub(super) fn set_fifo(_priority: i32) -> io::Result<()> {
    Err(unsupported("SCHED_FIFO"))
}

/// mlockall is Linux's here: unsupported.
pub(super) fn lock_memory() -> io::Result<()> {
    Err(unsupported("mlockall"))
}

/// Nothing was locked.
pub(super) fn unlock_memory() {}

/// Nothing was raised.
pub(super) fn set_normal() {}
