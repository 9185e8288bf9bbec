//! eft-fmu: FMI 2.0 co-simulation FMUs of eft, both kinds from one shared library
//! (`libeft_fmu.so`, packed by `eft fmu` as `binaries/linux64/<modelIdentifier>.so`):
//!
//! - the **plant**: the SDOF specimen, servohydraulic actuator, servovalve, sensors and
//!   interlocks ([`eft_core::HeldPlant`]); input the volts held over each step, outputs the
//!   force, displacement, velocity, acceleration, pressure and the sensors' readings;
//! - the **controller**: the force controller with the velocity feedback correction
//!   ([`eft_core::Config::controller`]); inputs the sensors' readings and the ground
//!   acceleration (now and at the window ahead), output the volts its hold applies.
//!
//! The kind and every parameter come from `resources/eft-fmu.txt` ([`params`]), read at
//! `fmi2Instantiate`; the modelDescription.xml is written from the same tables ([`xml`]).
//! One communication step is one controller period. `fmi2DoStep` allocates nothing and
//! no panic crosses the boundary: every exported function runs its body under
//! `catch_unwind` and returns `fmi2Fatal` (logged) if one is caught. `docs/fmi.md`
//! describes the variables and how Simulink and OpenModelica import the FMUs.
//
// The workspace denies `unsafe_code`. The FMI C API passes raw pointers: it is allowed in
// this crate only, each block is one pointer access or C call with a `// SAFETY:` comment,
// and pointers are checked for null first.
#![allow(unsafe_code)]
#![deny(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

mod instance;
pub mod log;
mod model;
pub mod params;
pub mod variables;
pub mod xml;

use core::ffi::{CStr, c_char, c_void};
use std::ffi::CString;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use instance::{CAT_ERROR, DISCARD, ERROR, FATAL, Instance, OK, State};
use log::{CallbackFunctions, Sink};
pub use params::{Flat, Kind, RESOURCE_FILE, parse_resources, resources_text};
pub use xml::{guid, model_description};

/// `fmi2Component`: an instance, as the importer holds it.
pub type Component = *mut c_void;
/// `fmi2Status`.
pub type Status = i32;

/// `fmi2CoSimulation`, the only `fmi2Type` these FMUs implement.
const CO_SIMULATION: i32 = 1;
/// `fmi2StatusKind` values.
const LAST_SUCCESSFUL_TIME: i32 = 2;
const TERMINATED: i32 = 3;

/// The string at `p`, or `None` for NULL or text that is not UTF-8.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string valid during the call.
unsafe fn text<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-null and NUL-terminated (the caller's guarantee).
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

/// The slice at `p` of `n` elements (empty for `n == 0`, whatever `p` is).
///
/// # Safety
/// For `n > 0`, `p` is NULL or points to `n` readable elements valid during the call.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: non-null, `n` readable elements (the caller's guarantee).
    Some(unsafe { core::slice::from_raw_parts(p, n) })
}

/// The mutable slice at `p` of `n` elements.
///
/// # Safety
/// For `n > 0`, `p` is NULL or points to `n` writable elements valid during the call.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if p.is_null() {
        return None;
    }
    // SAFETY: non-null, `n` writable elements not aliased during the call (the caller's
    // guarantee).
    Some(unsafe { core::slice::from_raw_parts_mut(p, n) })
}

/// Run `body` on the instance `c` under `catch_unwind`: a panic makes the instance fatal
/// (only `fmi2FreeInstance` is left) and returns `fmi2Fatal`, logged.
///
/// # Safety
/// `c` is NULL or an instance from `fmi2Instantiate` not yet freed, used by no other call
/// meanwhile (FMI 2.0 calls on one instance are not concurrent).
unsafe fn with(c: Component, call: &str, body: impl FnOnce(&mut Instance) -> Status) -> Status {
    if c.is_null() {
        return ERROR;
    }
    let p = c.cast::<Instance>();
    // SAFETY: non-null and a live instance (the caller's guarantee).
    let inst = unsafe { &mut *p };
    if inst.state == State::Fatal {
        return FATAL;
    }
    match catch_unwind(AssertUnwindSafe(|| body(inst))) {
        Ok(s) => s,
        Err(_) => {
            // SAFETY: as above; the closure's borrow ended with the unwinding.
            let inst = unsafe { &mut *p };
            inst.state = State::Fatal;
            inst.sink().log(
                FATAL,
                CAT_ERROR,
                format_args!(
                    "{call}: internal error (a Rust panic was caught, please report it): the \
                     instance is unusable, free it"
                ),
            );
            FATAL
        }
    }
}

/// A `fmi2Get*`/`fmi2Set*` over arrays: `each(instance, vr, i)` per element.
///
/// # Safety
/// As [`with`]; `vr` NULL or `nvr` readable value references.
unsafe fn each(
    c: Component,
    call: &str,
    vr: *const u32,
    nvr: usize,
    mut body: impl FnMut(&mut Instance, u32, usize) -> Result<(), Status>,
) -> Status {
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        with(c, call, |inst| {
            let Some(vrs) = slice(vr, nvr) else {
                return inst.error(format_args!("{call}: vr is NULL"));
            };
            for (i, &r) in vrs.iter().enumerate() {
                if let Err(s) = body(inst, r, i) {
                    return s;
                }
            }
            OK
        })
    }
}

/// `"default"`: the standard's platform types.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `"2.0"`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// The directory a `file:` URI names (`file:///dir`, `file://localhost/dir`, `file:/dir`),
/// percent-decoded.
fn resource_dir(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = match rest.strip_prefix("//") {
        Some(r) => {
            let slash = r.find('/')?;
            let host = &r[..slash];
            if !(host.is_empty() || host == "localhost") {
                return None;
            }
            &r[slash..]
        }
        None => rest,
    };
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = path.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(PathBuf::from(String::from_utf8(out).ok()?))
}

/// Read, check and build an instance; the error is the message to log.
fn instantiate(
    name: CString,
    callbacks: CallbackFunctions,
    fmu_type: i32,
    guid: Option<&str>,
    location: Option<&str>,
    debug: bool,
) -> Result<Instance, String> {
    if fmu_type != CO_SIMULATION {
        return Err(format!(
            "fmuType {fmu_type}: this FMU implements co-simulation only (fmi2CoSimulation = 1)"
        ));
    }
    let location = location.ok_or("fmuResourceLocation is NULL")?;
    let dir = resource_dir(location)
        .ok_or_else(|| format!("fmuResourceLocation `{location}` is not a local file: URI"))?;
    let path = dir.join(RESOURCE_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "cannot read the parameters {}: {e} (an FMU written by `eft fmu` has it)",
            path.display()
        )
    })?;
    let (kind, flat) = parse_resources(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let inst = Instance::new(name, callbacks, debug, kind, flat)
        .map_err(|e| format!("{}: invalid parameters: {e}", path.display()))?;
    let expected = xml::guid(&text);
    if guid != Some(expected.as_str()) {
        return Err(format!(
            "fmuGUID {} does not match {} (its GUID is {expected}): the file was changed \
             after `eft fmu` wrote the FMU, or the modelDescription.xml is another FMU's; set \
             parameters through the importer, or write the FMU again",
            guid.unwrap_or("(NULL)"),
            path.display()
        ));
    }
    Ok(inst)
}

/// Create an instance: reads `resources/eft-fmu.txt` under `fmuResourceLocation`, checks
/// it against `fmuGUID` and builds the model (validating every parameter). NULL, with the
/// reason logged, if anything is refused. Not real-time (it allocates and reads a file).
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` NULL or a valid
/// `fmi2CallbackFunctions` (copied here).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: i32,
    fmu_guid: *const c_char,
    fmu_resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: i32,
    logging_on: i32,
) -> Component {
    if functions.is_null() {
        return core::ptr::null_mut();
    }
    // SAFETY: non-null, and the caller guarantees a valid struct; it is copied.
    let callbacks = unsafe { *functions };
    let name = if instance_name.is_null() {
        CString::default()
    } else {
        // SAFETY: non-null and NUL-terminated (the caller's guarantee).
        CString::from(unsafe { CStr::from_ptr(instance_name) })
    };
    // SAFETY: NULL or NUL-terminated (the caller's guarantee).
    let (guid, location) = unsafe { (text(fmu_guid), text(fmu_resource_location)) };
    let built = catch_unwind(AssertUnwindSafe(|| {
        instantiate(
            name.clone(),
            callbacks,
            fmu_type,
            guid,
            location,
            logging_on != 0,
        )
    }));
    let sink = Sink {
        callbacks: &callbacks,
        name: &name,
    };
    match built {
        Ok(Ok(inst)) => {
            inst.event(format_args!("instantiated from {}", location.unwrap_or("")));
            Box::into_raw(Box::new(inst)).cast()
        }
        Ok(Err(message)) => {
            sink.log(ERROR, CAT_ERROR, format_args!("fmi2Instantiate: {message}"));
            core::ptr::null_mut()
        }
        Err(_) => {
            sink.log(
                FATAL,
                CAT_ERROR,
                format_args!("fmi2Instantiate: internal error (a Rust panic was caught)"),
            );
            core::ptr::null_mut()
        }
    }
}

/// Free an instance (NULL is ignored).
///
/// # Safety
/// `c` is NULL or an instance from `fmi2Instantiate` not yet freed; it is not used again.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: created by `Box::into_raw` in `fmi2Instantiate` and not yet freed (the
    // caller's guarantee); a panic in a drop is caught, not unwound into C.
    let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c.cast::<Instance>()) }));
}

/// Switch debug logging (the `logEvents` category) on or off; errors and warnings are
/// always logged.
///
/// # Safety
/// As every call on an instance: `c` is NULL or a live instance; `categories` NULL or
/// `n_categories` NUL-terminated strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: i32,
    n_categories: usize,
    categories: *const *const c_char,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(c, "fmi2SetDebugLogging", |inst| {
            let Some(list) = slice(categories, n_categories) else {
                return inst.error(format_args!("fmi2SetDebugLogging: categories is NULL"));
            };
            let mut events = list.is_empty();
            for &cat in list {
                // SAFETY: NULL or NUL-terminated (the caller's guarantee).
                match text(cat) {
                    Some("logEvents") => events = true,
                    Some("logStatusError" | "logStatusWarning") => {}
                    other => {
                        return inst.error(format_args!(
                            "fmi2SetDebugLogging: unknown category {}",
                            other.unwrap_or("(NULL or not UTF-8)")
                        ));
                    }
                }
            }
            inst.debug = logging_on != 0 && events;
            OK
        })
    }
}

/// Record the start time (the tolerance and stop time are not used: the step is fixed).
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: i32,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: i32,
    _stop_time: f64,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { with(c, "fmi2SetupExperiment", |i| i.setup_experiment(start_time)) }
}

/// Enter initialization mode.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(
            c,
            "fmi2EnterInitializationMode",
            Instance::enter_initialization,
        )
    }
}

/// Exit initialization mode: the model is built from the parameters as set (not real-time:
/// the plant's stability check and propagator are computed here when a parameter changed).
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(
            c,
            "fmi2ExitInitializationMode",
            Instance::exit_initialization,
        )
    }
}

/// End the simulation run.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { with(c, "fmi2Terminate", Instance::terminate) }
}

/// Back to the state after `fmi2Instantiate`, with the resources file's parameters.
///
/// # Safety
/// `c` is NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { with(c, "fmi2Reset", Instance::reset) }
}

/// Read Real variables. Real-time safe for inputs and outputs (no allocation).
///
/// # Safety
/// `c` NULL or a live instance; `vr` and `value` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: Component,
    vr: *const u32,
    nvr: usize,
    value: *mut f64,
) -> Status {
    // SAFETY: the caller's guarantee on `value`.
    let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
        return ERROR;
    };
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, "fmi2GetReal", vr, nvr, |inst, r, i| {
            out[i] = inst.get_real(r)?;
            Ok(())
        })
    }
}

/// Read Integer and Enumeration variables (the Integer and choice parameters).
///
/// # Safety
/// `c` NULL or a live instance; `vr` and `value` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Component,
    vr: *const u32,
    nvr: usize,
    value: *mut i32,
) -> Status {
    // SAFETY: the caller's guarantee on `value`.
    let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
        return ERROR;
    };
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, "fmi2GetInteger", vr, nvr, |inst, r, i| {
            out[i] = inst.get_integer(r)?;
            Ok(())
        })
    }
}

/// Read Boolean variables.
///
/// # Safety
/// `c` NULL or a live instance; `vr` and `value` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Component,
    vr: *const u32,
    nvr: usize,
    value: *mut i32,
) -> Status {
    // SAFETY: the caller's guarantee on `value`.
    let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
        return ERROR;
    };
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, "fmi2GetBoolean", vr, nvr, |inst, r, i| {
            out[i] = i32::from(inst.get_boolean(r)?);
            Ok(())
        })
    }
}

/// Refuse every value reference of a String call: these FMUs have no String variable.
///
/// # Safety
/// `c` NULL or a live instance; `vr` NULL or `nvr` elements.
unsafe fn no_string(c: Component, call: &str, vr: *const u32, nvr: usize) -> Status {
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, call, vr, nvr, |inst, r, _| {
            Err(inst.error(format_args!(
                "no String variable of this FMU has value reference {r}"
            )))
        })
    }
}

/// Read String variables: these FMUs have none, so any value reference is an error.
///
/// # Safety
/// `c` NULL or a live instance; `vr` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const u32,
    nvr: usize,
    _value: *mut *const c_char,
) -> Status {
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe { no_string(c, "fmi2GetString", vr, nvr) }
}

/// Set Real inputs and parameters.
///
/// # Safety
/// `c` NULL or a live instance; `vr` and `value` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const u32,
    nvr: usize,
    value: *const f64,
) -> Status {
    // SAFETY: the caller's guarantee on `value`.
    let Some(values) = (unsafe { slice(value, nvr) }) else {
        return ERROR;
    };
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, "fmi2SetReal", vr, nvr, |inst, r, i| {
            inst.set_real(r, values[i])
        })
    }
}

/// Set Integer and Enumeration parameters.
///
/// # Safety
/// `c` NULL or a live instance; `vr` and `value` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Component,
    vr: *const u32,
    nvr: usize,
    value: *const i32,
) -> Status {
    // SAFETY: the caller's guarantee on `value`.
    let Some(values) = (unsafe { slice(value, nvr) }) else {
        return ERROR;
    };
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, "fmi2SetInteger", vr, nvr, |inst, r, i| {
            inst.set_integer(r, values[i])
        })
    }
}

/// Set Boolean parameters.
///
/// # Safety
/// `c` NULL or a live instance; `vr` and `value` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Component,
    vr: *const u32,
    nvr: usize,
    value: *const i32,
) -> Status {
    // SAFETY: the caller's guarantee on `value`.
    let Some(values) = (unsafe { slice(value, nvr) }) else {
        return ERROR;
    };
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe {
        each(c, "fmi2SetBoolean", vr, nvr, |inst, r, i| {
            inst.set_boolean(r, values[i] != 0)
        })
    }
}

/// Set String variables: these FMUs have none.
///
/// # Safety
/// `c` NULL or a live instance; `vr` NULL or `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const u32,
    nvr: usize,
    _value: *const *const c_char,
) -> Status {
    // SAFETY: the caller's guarantees on `c` and `vr`.
    unsafe { no_string(c, "fmi2SetString", vr, nvr) }
}

/// Refuse a capability the modelDescription.xml declares absent.
///
/// # Safety
/// `c` NULL or a live instance.
unsafe fn unsupported(c: Component, call: &str, capability: &str) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(c, call, |inst| {
            inst.error(format_args!(
                "{call}: not supported ({capability} is false in the modelDescription.xml)"
            ))
        })
    }
}

/// Not supported (`canGetAndSetFMUstate="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, _state: *mut *mut c_void) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2GetFMUstate", "canGetAndSetFMUstate") }
}

/// Not supported (`canGetAndSetFMUstate="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, _state: *mut c_void) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2SetFMUstate", "canGetAndSetFMUstate") }
}

/// Not supported (`canGetAndSetFMUstate="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, _state: *mut *mut c_void) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2FreeFMUstate", "canGetAndSetFMUstate") }
}

/// Not supported (`canSerializeFMUstate="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    _state: *mut c_void,
    _size: *mut usize,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2SerializedFMUstateSize", "canSerializeFMUstate") }
}

/// Not supported (`canSerializeFMUstate="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    _state: *mut c_void,
    _bytes: *mut c_char,
    _size: usize,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2SerializeFMUstate", "canSerializeFMUstate") }
}

/// Not supported (`canSerializeFMUstate="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    _bytes: *const c_char,
    _size: usize,
    _state: *mut *mut c_void,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2DeSerializeFMUstate", "canSerializeFMUstate") }
}

/// Not supported (`providesDirectionalDerivative="false"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _unknown: *const u32,
    _n_unknown: usize,
    _known: *const u32,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        unsupported(
            c,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative",
        )
    }
}

/// Not supported (`canInterpolateInputs="false"`: inputs are held over the step).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const u32,
    _nvr: usize,
    _order: *const i32,
    _value: *const f64,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs") }
}

/// Not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const u32,
    _nvr: usize,
    _order: *const i32,
    _value: *mut f64,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        unsupported(
            c,
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder > 0",
        )
    }
}

/// One controller period from `current_communication_point`, which must be the instance's
/// time (start + steps T), with `communication_step_size` = T. Inputs are held over the
/// step. Real-time safe: no allocation, no lock, no system call (an error is formatted on
/// the stack and passed to the logger).
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: i32,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(c, "fmi2DoStep", |i| {
            i.do_step(current_communication_point, communication_step_size)
        })
    }
}

/// No step is ever pending (`canRunAsynchronuously="false"`): an error.
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(c, "fmi2CancelStep", |inst| {
            inst.error(format_args!(
                "fmi2CancelStep: no step is pending (fmi2DoStep never returns fmi2Pending)"
            ))
        })
    }
}

/// `fmi2Discard`: no asynchronous step, so no pending status.
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, _kind: i32, _value: *mut i32) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { with(c, "fmi2GetStatus", |_| DISCARD) }
}

/// `fmi2LastSuccessfulTime`: the end of the last successful step; other kinds discard.
///
/// # Safety
/// `c` NULL or a live instance; `value` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: i32, value: *mut f64) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(c, "fmi2GetRealStatus", |inst| {
            if kind != LAST_SUCCESSFUL_TIME {
                return DISCARD;
            }
            if value.is_null() {
                return inst.error(format_args!("fmi2GetRealStatus: value is NULL"));
            }
            // SAFETY: non-null and writable (the caller's guarantee).
            value.write(inst.last_successful_time());
            OK
        })
    }
}

/// `fmi2Discard`: no Integer status.
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    _kind: i32,
    _value: *mut i32,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { with(c, "fmi2GetIntegerStatus", |_| DISCARD) }
}

/// `fmi2Terminated`: true once a step failed (the instance cannot go on); other kinds
/// discard.
///
/// # Safety
/// `c` NULL or a live instance; `value` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: i32, value: *mut i32) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe {
        with(c, "fmi2GetBooleanStatus", |inst| {
            if kind != TERMINATED {
                return DISCARD;
            }
            if value.is_null() {
                return inst.error(format_args!("fmi2GetBooleanStatus: value is NULL"));
            }
            // SAFETY: non-null and writable (the caller's guarantee).
            value.write(i32::from(inst.state == State::Error));
            OK
        })
    }
}

/// `fmi2Discard`: no pending step, so no String status.
///
/// # Safety
/// `c` NULL or a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Component,
    _kind: i32,
    _value: *mut *const c_char,
) -> Status {
    // SAFETY: the caller's guarantee on `c`.
    unsafe { with(c, "fmi2GetStringStatus", |_| DISCARD) }
}
