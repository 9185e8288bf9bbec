//! The Linux calls of the paced loop: the monotonic clock, absolute-deadline sleeps,
//! SCHED_FIFO and mlockall. With eft-lab's `pages` the only `unsafe` in eft outside the
//! C ABI and the FMU; each call is a plain libc function on values owned here.
#![allow(unsafe_code)]

use std::io;

const NS_PER_S: u64 = 1_000_000_000;

/// CLOCK_MONOTONIC now, in nanoseconds.
#[inline]
pub(super) fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

/// Sleep until CLOCK_MONOTONIC reads `deadline_ns` (an absolute time, so a late wake-up
/// never shifts the following deadlines). Returns at once if the deadline has passed.
#[inline]
pub(super) fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / NS_PER_S) as libc::time_t,
        tv_nsec: (deadline_ns % NS_PER_S) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remaining-time pointer may be null with
        // TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        // A signal interrupts the sleep; the deadline is absolute, so sleep again.
        if rc != libc::EINTR {
            break;
        }
    }
}

/// Put the calling thread under SCHED_FIFO at `priority`.
pub(super) fn set_fifo(priority: i32) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Lock every current and future page of the process in memory, so the loop never waits
/// on a page fault.
pub(super) fn lock_memory() -> io::Result<()> {
    // SAFETY: mlockall takes flags only.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Undo [`lock_memory`].
pub(super) fn unlock_memory() {
    // SAFETY: munlockall takes no arguments.
    unsafe {
        libc::munlockall();
    }
}

/// Put the calling thread back under the normal scheduler.
pub(super) fn set_normal() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
    unsafe {
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &param);
    }
}
