//! Deep enough stacks for simulations of many masses.
//!
//! eft-core keeps every array inline (`no_std`, no allocation), so a `Simulation<20, _>`
//! with its propagator is about 0.23 MB (the largest count the std layer compiles,
//! `crate::dispatch`); building one holds several copies. Measured
//! (docs/numerical-safety.md): release builds set up and run 20 masses in a 2 MiB stack
//! but not in 1 MiB, debug builds need 2 MiB (50 masses, supported until stop 23, needed
//! 4 MiB). That is more than the 512 KiB of a
//! secondary thread on macOS and leaves no margin on a 2 MiB rayon worker, so every entry
//! point that builds a simulation runs on a thread of [`SIMULATION_STACK`] bytes: the pools
//! eft-lab creates get it from [`pool`], any other caller's work moves to the process's
//! pool of such threads ([`on_simulation_stack`]).

use std::cell::Cell;

use crate::error::LabError;

/// Stack size of every thread that builds or steps a simulation (bytes); reserved
/// address space, committed only as far as it is used.
pub const SIMULATION_STACK: usize = 4 << 20;

thread_local! {
    /// Whether this thread was created with [`SIMULATION_STACK`].
    static DEEP: Cell<bool> = const { Cell::new(false) };
}

/// Run `f` on a thread with [`SIMULATION_STACK`]: on this one if it was created with it,
/// else on a scoped thread of that size (the caller waits; a spawn costs tens of
/// microseconds against the milliseconds of any run).
pub fn on_simulation_stack<T: Send>(
    f: impl FnOnce() -> Result<T, LabError> + Send,
) -> Result<T, LabError> {
    if DEEP.get() {
        return f();
    }
    // The same few threads for every call, not a new one each: the buffers a run keeps for
    // the next (its tracked signals, the metrics' FFT buffers) are per thread, and a
    // fresh thread's first touch of them was a sixth of a 1024 Hz El Centro run in page
    // faults (`perf`, benches/README.md).
    simulation_pool()?.install(f)
}

/// Run `f` on a new thread of [`SIMULATION_STACK`] that ends with it: for work that
/// changes its own thread (the paced real-time loop puts it under SCHED_FIFO), which must
/// not leave that on a pooled thread the next run would share.
pub fn on_own_simulation_thread<T: Send>(
    f: impl FnOnce() -> Result<T, LabError> + Send,
) -> Result<T, LabError> {
    std::thread::scope(|scope| {
        spawn_scoped(scope, "eft-simulation", f)?
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

/// The process's pool of simulation threads, one per core, started on first use.
fn simulation_pool() -> Result<&'static rayon::ThreadPool, LabError> {
    static POOL: std::sync::OnceLock<rayon::ThreadPool> = std::sync::OnceLock::new();
    if let Some(p) = POOL.get() {
        return Ok(p);
    }
    let p = pool(0)?;
    // Another thread may have set it meanwhile; its pool is as good, this one is dropped.
    Ok(POOL.get_or_init(|| p))
}

/// Most bytes a simulation thread keeps between runs in buffers it reuses (64 MiB: the
/// tracked signals of about 8 minutes at 4096 Hz): a longer run's are freed, so a session
/// does not hold a long run's memory after it.
pub const REUSE_BYTES: usize = 64 << 20;

/// Whether buffers of `bytes` in all are kept for the next run ([`REUSE_BYTES`]).
pub fn keep_for_reuse(bytes: usize) -> bool {
    bytes <= REUSE_BYTES
}

/// Start `f` on a thread of `scope` named `name` with [`SIMULATION_STACK`] (the
/// simulations it builds then run on it, [`on_simulation_stack`] adds no thread).
pub fn spawn_scoped<'scope, T: Send + 'scope>(
    scope: &'scope std::thread::Scope<'scope, '_>,
    name: &str,
    f: impl FnOnce() -> Result<T, LabError> + Send + 'scope,
) -> Result<std::thread::ScopedJoinHandle<'scope, Result<T, LabError>>, LabError> {
    std::thread::Builder::new()
        .name(name.into())
        .stack_size(SIMULATION_STACK)
        .spawn_scoped(scope, || {
            DEEP.set(true);
            f()
        })
        .map_err(|e| LabError::Internal(format!("cannot start a simulation thread: {e}")))
}

/// Most worker threads a pool may have: far beyond the cores of any workstation; more only
/// costs memory and start-up (each reserves [`SIMULATION_STACK`]).
pub const MAX_THREADS: usize = 256;

/// A rayon pool of `threads` workers (0 = one per core, at most [`MAX_THREADS`]), each
/// with [`SIMULATION_STACK`].
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, LabError> {
    if threads > MAX_THREADS {
        return Err(LabError::field(
            "threads",
            format!("{threads}; at most {MAX_THREADS} (0 = one per core)"),
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .stack_size(SIMULATION_STACK)
        .start_handler(|_| DEEP.set(true))
        .build()
        .map_err(LabError::internal)
}
