//! The closed-loop SDOF simulation: `eft_sim_*`.

use core::ffi::c_void;

use eft_core::{Config, Dense, Error, Field, STREAM_CAPACITY, Simulation, StreamedGround};

use crate::convert;
use crate::types::*;
use crate::{fits, guard, report};

/// An SDOF simulation in caller memory (opaque to C: `eft_sim_size` bytes, aligned to
/// `eft_sim_align`). It holds no resource: there is no destroy call.
#[derive(Debug)]
pub struct EftSim {
    inner: Simulation<1, StreamedGround<1>, Dense<1>>,
    /// Ground samples each step needs.
    needed: usize,
    /// The details of the last failed step (`EFT_OK` when none failed).
    last_error: EftError,
    /// Set once the run diverged: later steps return the same error without stepping.
    stopped: bool,
    /// Set when a call panicked: every later call refuses the simulation.
    poisoned: bool,
}

const _: () = assert!(!core::mem::needs_drop::<EftSim>());

/// Bytes an `EftSim` needs.
#[unsafe(no_mangle)]
pub extern "C" fn eft_sim_size() -> usize {
    core::mem::size_of::<EftSim>()
}

/// Alignment (bytes) an `EftSim`'s memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn eft_sim_align() -> usize {
    core::mem::align_of::<EftSim>()
}

/// Fill `params` with the default simulation: the paper's specimen (7940 kg, 11.8 MN/m,
/// 12.2 kN s/m), actuator and 90 gpm three-stage valve (linear flow), a digital controller
/// at 4096 Hz with 4 substeps, one period of delay and the linear correction, ideal sensors,
/// physical interlocks: what `eft run --single` runs without a configuration.
///
/// # Safety
/// `params` is NULL or valid for writing one `EftSimParams`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_sim_params_default(params: *mut EftSimParams) -> EftStatus {
    if params.is_null() {
        return EFT_ERR_NULL;
    }
    guard(|| {
        let p = EftSimParams::default();
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { params.write(p) };
        EFT_OK
    })
}

/// Validate `params`, check that RK4 integrates the loop, build the simulation at rest at
/// t = 0 in `mem` (`mem_size` bytes, aligned to `eft_sim_align`) and set `*sim` to it. Not
/// real-time (it computes the loop's eigenvalues and the propagator): call once at start.
/// `error` may be NULL; otherwise it names what was refused.
///
/// # Safety
/// `mem` is NULL or valid for writing `mem_size` bytes and not used for anything else while
/// the simulation is; `params` NULL or pointing to an `EftSimParams`; `sim` NULL or valid
/// for writing a pointer; `error` NULL or valid for writing one `EftError`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_sim_init(
    mem: *mut c_void,
    mem_size: usize,
    params: *const EftSimParams,
    sim: *mut *mut EftSim,
    error: *mut EftError,
) -> EftStatus {
    let built = guard(|| {
        if params.is_null() || sim.is_null() {
            // SAFETY: `error` is NULL or writable (the caller's guarantee).
            return unsafe { report(error, EftError::status(EFT_ERR_NULL)) };
        }
        if let Err(e) = fits::<EftSim>(mem, mem_size) {
            // SAFETY: as above.
            return unsafe { report(error, e) };
        }
        // SAFETY: non-null, and the caller guarantees it points to an `EftSimParams`.
        let p = unsafe { &*params };
        let object = match build(p) {
            Ok(o) => o,
            // SAFETY: as above.
            Err(e) => return unsafe { report(error, e) },
        };
        let target = mem.cast::<EftSim>();
        // SAFETY: `fits` checked that `mem` is non-null, aligned and large enough, and the
        // caller guarantees it is writable and not otherwise in use.
        unsafe { target.write(object) };
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { sim.write(target) };
        // SAFETY: as above.
        unsafe { report(error, EftError::status(EFT_OK)) }
    });
    if built == EFT_ERR_PANIC {
        // SAFETY: as above.
        unsafe { report(error, EftError::status(EFT_ERR_PANIC)) };
    }
    built
}

/// The simulation of `p`, refused as the core refuses it.
fn build(p: &EftSimParams) -> Result<EftSim, EftError> {
    let config = Config::try_from(p)?;
    let command_mass = p.command_mass;
    if !(command_mass.is_finite() && command_mass > 0.0) {
        return Err(convert::core_error(Error::Invalid {
            field: Field::Mass,
            index: 0,
            value: command_mass,
            expected: "a finite value > 0",
        }));
    }
    let period = 1.0 / config.clock.rate;
    let inner = Simulation::with_store(&config, StreamedGround::new([command_mass], period, false))
        .map_err(convert::core_error)?;
    // The window's end is a whole number of periods after the sample: samples 0 to that
    // number, and at least the period's end.
    let periods_ahead = (inner.window().1 * config.clock.rate).round() as usize;
    Ok(EftSim {
        needed: (periods_ahead + 1).clamp(2, STREAM_CAPACITY),
        inner,
        last_error: EftError::status(EFT_OK),
        stopped: false,
        poisoned: false,
    })
}

/// The simulation behind `sim`, or the status that refuses it.
///
/// # Safety
/// `sim` is NULL or was set by `eft_sim_init` and its memory is still in place.
unsafe fn with_sim(sim: *mut EftSim, body: impl FnOnce(&mut EftSim) -> EftStatus) -> EftStatus {
    if sim.is_null() {
        return EFT_ERR_NULL;
    }
    // SAFETY: non-null, and the caller guarantees it is an initialised simulation that no
    // one else accesses during the call.
    let s = unsafe { &mut *sim };
    if s.poisoned {
        return EFT_ERR_PANIC;
    }
    let status = guard(|| body(s));
    if status == EFT_ERR_PANIC {
        // SAFETY: non-null and initialised (above); `body`'s borrow ended with the
        // unwinding.
        unsafe { (*sim).poisoned = true };
    }
    status
}

/// Step one controller period: `ground_accel[j]` is the ground acceleration (m/s^2) at
/// `t + j T` for `j = 0 .. count - 1`, t the current time (`EftSimInfo.time`), T the
/// period; `count` at least `EftSimInfo.ground_samples`. Writes what was observed and
/// applied at t to `*sample` and returns `EFT_OK`, or `EFT_TRIPPED` once an interlock has
/// tripped (the sample is valid; the valves are shutting down). Real-time safe: no
/// allocation, no lock, no system call, bounded time.
///
/// Errors: `EFT_ERR_BAD_INPUT` (too few samples, or one not finite; nothing stepped),
/// `EFT_ERR_DIVERGED` (latched); details from `eft_sim_error`.
///
/// # Safety
/// `sim` is NULL or an initialised simulation; `ground_accel` NULL or pointing to `count`
/// doubles; `sample` NULL or valid for writing one `EftSample`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_sim_step(
    sim: *mut EftSim,
    ground_accel: *const f64,
    count: u32,
    sample: *mut EftSample,
) -> EftStatus {
    if ground_accel.is_null() || sample.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |s: &mut EftSim| {
        if s.stopped {
            return s.last_error.status;
        }
        let count = count as usize;
        if count < s.needed {
            s.last_error =
                EftError::named(EFT_ERR_BAD_INPUT, EFT_FIELD_GROUND_COUNT, 0, count as f64);
            return EFT_ERR_BAD_INPUT;
        }
        let used = count.min(STREAM_CAPACITY);
        // SAFETY: non-null, and the caller guarantees `count >= used` readable doubles.
        let ground = unsafe { core::slice::from_raw_parts(ground_accel, used) };
        if let Some(j) = ground.iter().position(|a| !a.is_finite()) {
            s.last_error = EftError::named(EFT_ERR_BAD_INPUT, EFT_FIELD_RECORD, j, ground[j]);
            return EFT_ERR_BAD_INPUT;
        }
        let t0 = s.inner.time();
        s.inner.command().hand(t0, ground.iter().map(|&a| [a]));
        match s.inner.step() {
            Ok(o) => {
                let out = EftSample {
                    time: o.time,
                    force_cmd: o.force_cmd[0],
                    command_volts: o.command_volts[0],
                    correction_volts: o.correction_volts[0],
                    feedback_volts: o.feedback_volts[0],
                    drive_volts: o.drive_volts[0],
                    spool: o.spool[0],
                    flow: o.flow[0],
                    pressure: o.pressure[0],
                    force: o.force[0],
                    displacement: o.x[0],
                    velocity: o.v[0],
                    acceleration: o.a[0],
                    tripped: u32::from(o.tripped),
                };
                // SAFETY: non-null, and the caller guarantees it is writable.
                unsafe { sample.write(out) };
                if o.tripped { EFT_TRIPPED } else { EFT_OK }
            }
            Err(e) => {
                s.last_error = convert::core_error(e);
                s.stopped = true;
                s.last_error.status
            }
        }
    };
    // SAFETY: the caller's guarantee on `sim`.
    unsafe { with_sim(sim, body) }
}

/// Time, steps, period, the ground samples a step needs, and the integrator's facts.
/// Real-time safe.
///
/// # Safety
/// `sim` is NULL or an initialised simulation; `info` NULL or valid for writing one
/// `EftSimInfo`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_sim_info(sim: *mut EftSim, info: *mut EftSimInfo) -> EftStatus {
    if info.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |s: &mut EftSim| {
        let i = EftSimInfo {
            time: s.inner.time(),
            steps: s.inner.steps(),
            period: s.inner.period(),
            ground_samples: s.needed as u32,
            uses_propagator: u32::from(s.inner.uses_propagator()),
            fastest_eigenvalue: s.inner.fastest_eigenvalue(),
        };
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { info.write(i) };
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `sim`.
    unsafe { with_sim(sim, body) }
}

/// The interlock trip: `EFT_TRIPPED` with `*trip` filled once one happened, `EFT_OK` with
/// `*trip` zeroed before. Real-time safe.
///
/// # Safety
/// `sim` is NULL or an initialised simulation; `trip` NULL or valid for writing one
/// `EftTrip`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_sim_trip(sim: *mut EftSim, trip: *mut EftTrip) -> EftStatus {
    if trip.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |s: &mut EftSim| {
        let (t, status) = match s.inner.trip() {
            Some(t) => (
                EftTrip {
                    limit: convert::limit_code(t.limit),
                    actuator: t.actuator as u32,
                    time: t.time,
                    value: t.value,
                    threshold: t.threshold,
                },
                EFT_TRIPPED,
            ),
            None => (EftTrip::default(), EFT_OK),
        };
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { trip.write(t) };
        status
    };
    // SAFETY: the caller's guarantee on `sim`.
    unsafe { with_sim(sim, body) }
}

/// The details of the last failed `eft_sim_step` (status `EFT_OK` if none failed); the
/// call itself returns `EFT_OK`. Real-time safe.
///
/// # Safety
/// `sim` is NULL or an initialised simulation; `error` NULL or valid for writing one
/// `EftError`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_sim_error(sim: *mut EftSim, error: *mut EftError) -> EftStatus {
    if error.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |s: &mut EftSim| {
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { error.write(s.last_error) };
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `sim`.
    unsafe { with_sim(sim, body) }
}
