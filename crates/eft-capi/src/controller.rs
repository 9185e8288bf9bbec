//! The force controller alone: `eft_controller_*`.

use core::ffi::c_void;

use eft_core::{Controller, ControllerInput, ControllerParams};

use crate::convert;
use crate::types::*;
use crate::{fits, guard, report};

/// A controller in caller memory (opaque to C: `eft_controller_size` bytes, aligned to
/// `eft_controller_align`). It holds no resource, so the memory may simply be reused or
/// freed after the last call: there is no destroy call.
#[derive(Debug)]
pub struct EftController {
    inner: Controller,
    /// Set when a call panicked: every later call refuses the controller.
    poisoned: bool,
}

const _: () = assert!(!core::mem::needs_drop::<EftController>());

/// Bytes an `EftController` needs.
#[unsafe(no_mangle)]
pub extern "C" fn eft_controller_size() -> usize {
    core::mem::size_of::<EftController>()
}

/// Alignment (bytes) an `EftController`'s memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn eft_controller_align() -> usize {
    core::mem::align_of::<EftController>()
}

/// Fill `params` with the default controller: the one `eft_sim_params_default`'s
/// simulation runs (the lab's default configuration: the paper's specimen as its model,
/// the 90 gpm three-stage valve, digital at 4096 Hz, one period of delay, linear
/// correction, no prediction, no feedforward).
///
/// # Safety
/// `params` is NULL or valid for writing one `EftControllerParams`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_params_default(
    params: *mut EftControllerParams,
) -> EftStatus {
    if params.is_null() {
        return EFT_ERR_NULL;
    }
    guard(|| {
        let p = EftControllerParams::default();
        // SAFETY: non-null, and the caller guarantees it is valid for writes.
        unsafe { params.write(p) };
        EFT_OK
    })
}

/// Validate `params` and build the controller in `mem` (`mem_size` bytes, aligned to
/// `eft_controller_align`), setting `*ctrl` to it. Not real-time: call once at start.
/// `error` may be NULL; otherwise it names what was refused.
///
/// # Safety
/// `mem` is NULL or valid for writing `mem_size` bytes and not used for anything else while
/// the controller is; `params` NULL or pointing to an `EftControllerParams`; `ctrl` NULL or
/// valid for writing a pointer; `error` NULL or valid for writing one `EftError`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_init(
    mem: *mut c_void,
    mem_size: usize,
    params: *const EftControllerParams,
    ctrl: *mut *mut EftController,
    error: *mut EftError,
) -> EftStatus {
    let built = guard(|| {
        if params.is_null() || ctrl.is_null() {
            // SAFETY: `error` is NULL or writable (the caller's guarantee).
            return unsafe { report(error, EftError::status(EFT_ERR_NULL)) };
        }
        if let Err(e) = fits::<EftController>(mem, mem_size) {
            // SAFETY: as above.
            return unsafe { report(error, e) };
        }
        // SAFETY: non-null, and the caller guarantees it points to an `EftControllerParams`.
        let p = unsafe { &*params };
        let inner = match ControllerParams::try_from(p)
            .and_then(|c| force_loop(p).map(|()| c))
            .and_then(|c| Controller::new(c, 0).map_err(convert::core_error))
        {
            Ok(c) => c,
            // SAFETY: as above.
            Err(e) => return unsafe { report(error, e) },
        };
        let object = mem.cast::<EftController>();
        // SAFETY: `fits` checked that `mem` is non-null, aligned and large enough, and the
        // caller guarantees it is writable and not otherwise in use.
        unsafe {
            object.write(EftController {
                inner,
                poisoned: false,
            })
        };
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { ctrl.write(object) };
        // SAFETY: as above.
        unsafe { report(error, EftError::status(EFT_OK)) }
    });
    if built == EFT_ERR_PANIC {
        // SAFETY: as above.
        unsafe { report(error, EftError::status(EFT_ERR_PANIC)) };
    }
    built
}

/// The force-loop multiple of a controller alone: from 1 to the simulation's maximum.
/// `Lead::of` reads a multiple of 0 as 1; a zero here is more likely a struct left unset,
/// which the simulation (the core, when it builds) refuses too.
fn force_loop(p: &EftControllerParams) -> Result<(), EftError> {
    let m = p.clock.force_loop_multiple;
    if m == 0 || m as usize > eft_core::sim::MAX_FORCE_LOOP_MULTIPLE {
        return Err(EftError::named(
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_FORCE_LOOP,
            0,
            f64::from(m),
        ));
    }
    Ok(())
}

/// The controller behind `ctrl`, or the status that refuses it.
///
/// # Safety
/// `ctrl` is NULL or was set by `eft_controller_init` and its memory is still in place.
unsafe fn live<'a>(ctrl: *mut EftController) -> Result<&'a mut EftController, EftStatus> {
    if ctrl.is_null() {
        return Err(EFT_ERR_NULL);
    }
    // SAFETY: non-null, and the caller guarantees it is an initialised controller that no
    // one else accesses during the call.
    let c = unsafe { &mut *ctrl };
    if c.poisoned {
        return Err(EFT_ERR_PANIC);
    }
    Ok(c)
}

/// Run `body` on the controller, poisoning it if `body` panicked.
///
/// # Safety
/// As [`live`].
unsafe fn with_controller(
    ctrl: *mut EftController,
    body: impl FnOnce(&mut EftController) -> EftStatus,
) -> EftStatus {
    // SAFETY: the caller's guarantee, passed on.
    let c = match unsafe { live(ctrl) } {
        Ok(c) => c,
        Err(status) => return status,
    };
    let status = guard(|| body(c));
    if status == EFT_ERR_PANIC {
        // SAFETY: `ctrl` is non-null and initialised (checked by `live`); the borrow
        // `body` had ended with the unwinding.
        unsafe { (*ctrl).poisoned = true };
    }
    status
}

// `EftControllerInput` and the core's `ControllerInput` (`repr(C)`) have one layout, so
// `core_input` can hand the caller's struct to the core as it is.
const _: () = {
    use core::mem::{align_of, offset_of, size_of};
    assert!(size_of::<EftControllerInput>() == size_of::<ControllerInput>());
    assert!(align_of::<EftControllerInput>() == align_of::<ControllerInput>());
    macro_rules! same_offset {
        ($($field:ident),+) => {
            $(assert!(
                offset_of!(EftControllerInput, $field) == offset_of!(ControllerInput, $field)
            );)+
        };
    }
    same_offset!(
        force_cmd,
        force_cmd_rate,
        expected_velocity,
        expected_acceleration,
        force,
        displacement,
        velocity,
        acceleration,
        window_force_cmd,
        window_expected_velocity
    );
};

/// The caller's input as the core's, without a copy, or the index of its first non-finite
/// value ([`EftControllerInput::first_non_finite`]).
///
/// Not copied, because a copy costs more than its instructions: a C caller writes the
/// fields it changes one by one (8-byte stores) just before the call, and a struct copy
/// reads them with 16-byte loads, each spanning two fields; a load that spans a store
/// still in flight cannot take its value from the store and waits for it to reach the
/// cache. The copy was most of the call's extra cost over the Rust call
/// (`benches/README.md`, "The C ABI").
///
/// # Safety
/// `input` is non-null, aligned and points to an `EftControllerInput` that nothing writes
/// during the call.
#[inline]
unsafe fn core_input<'a>(input: *const EftControllerInput) -> Result<&'a ControllerInput, usize> {
    // SAFETY: the caller's guarantee.
    let i = unsafe { &*input };
    if let Some(bad) = i.first_non_finite() {
        return Err(bad);
    }
    // SAFETY: the same size, alignment and field offsets (asserted above), all fields
    // `f64`, and `i` is a valid, unaliased-for-writes `EftControllerInput`.
    Ok(unsafe { &*input.cast::<ControllerInput>() })
}

impl EftControllerInput {
    /// The index of the first value that is not finite (the order of
    /// `EFT_FIELD_CONTROLLER_INPUT`), or `None`: the check `eft_controller_update` makes
    /// before computing anything, since a NaN measurement would come back as NaN volts on
    /// the valve and stay in the predictor's history.
    ///
    /// One test for all eleven: their sum is finite when they all are, and a value that is
    /// not makes it infinite or NaN. A sum of finite values that overflows only sends the
    /// call to the search, which then finds nothing. A test per value cost about 40 of the
    /// call's 152 instructions (callgrind, `benches/README.md`, "The C ABI").
    #[inline]
    pub fn first_non_finite(&self) -> Option<usize> {
        if sum_is_finite(&self.values()) {
            None
        } else {
            self.search()
        }
    }

    /// The eleven values in the order of `EFT_FIELD_CONTROLLER_INPUT`, one 8-byte load
    /// each: volatile, so they are not paired into 16-byte loads, which wait for the
    /// caller's 8-byte stores to reach the cache (see `core_input`).
    #[inline]
    fn values(&self) -> [f64; 11] {
        // SAFETY: a reference to a double is valid for reads.
        let f = |x: &f64| unsafe { core::ptr::read_volatile(x) };
        [
            f(&self.force_cmd),
            f(&self.force_cmd_rate),
            f(&self.expected_velocity),
            f(&self.expected_acceleration),
            f(&self.force),
            f(&self.displacement),
            f(&self.velocity),
            f(&self.acceleration),
            f(&self.window_force_cmd[0]),
            f(&self.window_force_cmd[1]),
            f(&self.window_expected_velocity),
        ]
    }

    /// The slow half of [`Self::first_non_finite`], out of line so the call's hot path
    /// holds only the sum. It reads the fields again rather than taking the sum's values:
    /// a reference to those would make the hot path store all eleven to the stack.
    #[cold]
    #[inline(never)]
    fn search(&self) -> Option<usize> {
        self.values().iter().position(|x| !x.is_finite())
    }
}

/// Whether the sum of `v` is finite: a tree, so its latency is four additions, not ten.
/// Additions and subtractions alternate between neighbours (either propagates an infinity
/// or a NaN) so the optimiser does not pack the scalars into SSE2 pairs, whose shuffles
/// outnumber the additions saved (18 instructions for the sum against 13; the call 134
/// against 127, callgrind, `benches/README.md`). `x - x` is NaN exactly when `x` is not
/// finite: a subtraction and an unordered compare, against `f64::is_finite`'s move to an
/// integer register, mask and compare.
#[inline(always)]
// `sum - sum` is the test, not a slip.
#[allow(clippy::eq_op)]
fn sum_is_finite(v: &[f64; 11]) -> bool {
    let sum =
        ((v[0] + v[1]) - (v[2] - v[3])) + ((v[4] - v[5]) - (v[6] + v[7])) - ((v[8] + v[9]) - v[10]);
    !(sum - sum).is_nan()
}

/// The C input as the core's, field for field (no check: `eft_controller_update` checks).
impl From<&EftControllerInput> for ControllerInput {
    fn from(i: &EftControllerInput) -> Self {
        ControllerInput {
            force_cmd: i.force_cmd,
            force_cmd_rate: i.force_cmd_rate,
            expected_velocity: i.expected_velocity,
            expected_acceleration: i.expected_acceleration,
            force: i.force,
            displacement: i.displacement,
            velocity: i.velocity,
            acceleration: i.acceleration,
            window_force_cmd: i.window_force_cmd,
            window_expected_velocity: i.window_expected_velocity,
        }
    }
}

/// One sample: the command and the measurements in `input`, the volts out (`drive_volts`
/// goes to the valve's DAC). Advances the predictor. Real-time safe: no allocation, no
/// lock, no system call, bounded time. `EFT_ERR_BAD_INPUT` for a non-finite input
/// (nothing written, the predictor not advanced).
///
/// # Safety
/// `ctrl` is NULL or an initialised controller; `input` NULL or pointing to an
/// `EftControllerInput`; `output` NULL or valid for writing one `EftControllerOutput`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_update(
    ctrl: *mut EftController,
    input: *const EftControllerInput,
    output: *mut EftControllerOutput,
) -> EftStatus {
    if input.is_null() || output.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |c: &mut EftController| {
        // SAFETY: non-null, and the caller guarantees it points to an input.
        let Ok(inp) = (unsafe { core_input(input) }) else {
            return EFT_ERR_BAD_INPUT;
        };
        let o = c.inner.update(inp);
        let o = EftControllerOutput {
            command_volts: o.command_volts,
            correction_volts: o.correction_volts,
            feedback_volts: o.feedback_volts,
            drive_volts: o.drive_volts,
        };
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { output.write(o) };
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `ctrl`.
    unsafe { with_controller(ctrl, body) }
}

/// Command and correction volts (Vc, Vvfc) of one sample, for a DAC into an analog force
/// loop (mixed timing); close that loop with `eft_controller_force_loop`. Advances the
/// predictor. Real-time safe.
///
/// # Safety
/// As `eft_controller_update`; `command_volts` and `correction_volts` NULL or valid for
/// writing one double each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_reference(
    ctrl: *mut EftController,
    input: *const EftControllerInput,
    command_volts: *mut f64,
    correction_volts: *mut f64,
) -> EftStatus {
    if input.is_null() || command_volts.is_null() || correction_volts.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |c: &mut EftController| {
        // SAFETY: non-null, and the caller guarantees it points to an input.
        let Ok(inp) = (unsafe { core_input(input) }) else {
            return EFT_ERR_BAD_INPUT;
        };
        let (vc, vvfc) = c.inner.reference(inp);
        // SAFETY: non-null, and the caller guarantees both are writable.
        unsafe {
            command_volts.write(vc);
            correction_volts.write(vvfc);
        }
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `ctrl`.
    unsafe { with_controller(ctrl, body) }
}

/// Close the force loop around `reference` volts: `*drive_volts = reference - CF force`.
/// Real-time safe.
///
/// # Safety
/// `ctrl` is NULL or an initialised controller; `drive_volts` NULL or valid for writing one
/// double.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_force_loop(
    ctrl: *mut EftController,
    reference: f64,
    force: f64,
    drive_volts: *mut f64,
) -> EftStatus {
    if drive_volts.is_null() {
        return EFT_ERR_NULL;
    }
    if !(reference.is_finite() && force.is_finite()) {
        return EFT_ERR_BAD_INPUT;
    }
    let body = |c: &mut EftController| {
        let drive = c.inner.force_loop(reference, force);
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { drive_volts.write(drive) };
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `ctrl`.
    unsafe { with_controller(ctrl, body) }
}

/// Forget the predictor's history (the polynomial's past samples, the adaptive fit), as
/// before the first sample. Real-time safe.
///
/// # Safety
/// `ctrl` is NULL or an initialised controller.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_reset(ctrl: *mut EftController) -> EftStatus {
    let body = |c: &mut EftController| {
        c.inner.reset();
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `ctrl`.
    unsafe { with_controller(ctrl, body) }
}

/// The controller's window (where the command's look-ahead is sampled), whether it reads
/// it, and its assumed force-loop pole. Real-time safe.
///
/// # Safety
/// `ctrl` is NULL or an initialised controller; `info` NULL or valid for writing one
/// `EftControllerInfo`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_controller_info(
    ctrl: *mut EftController,
    info: *mut EftControllerInfo,
) -> EftStatus {
    if info.is_null() {
        return EFT_ERR_NULL;
    }
    let body = |c: &mut EftController| {
        let (s1, s2) = c.inner.window();
        let i = EftControllerInfo {
            window_s1: s1,
            window_s2: s2,
            uses_look_ahead: u32::from(c.inner.uses_look_ahead()),
            loop_pole: c.inner.params().loop_pole(),
        };
        // SAFETY: non-null, and the caller guarantees it is writable.
        unsafe { info.write(i) };
        EFT_OK
    };
    // SAFETY: the caller's guarantee on `ctrl`.
    unsafe { with_controller(ctrl, body) }
}
