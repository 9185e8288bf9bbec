//! eft-capi: the C ABI of eft (`libeft.a`, `libeft.so`, header `include/eft.h`).
//!
//! Two objects, each in memory the caller provides once at start (`eft_*_size`,
//! `eft_*_align`), so nothing is allocated, ever:
//!
//! - the force controller alone (`eft_controller_*`): one sample of the command and the
//!   measurements in, servovalve volts out, for a lab's own real-time loop between its ADC
//!   read and its DAC write;
//! - the closed-loop SDOF simulation (`eft_sim_*`): specimen, actuator, valve, sensors,
//!   interlocks and that same controller, one controller period per `eft_sim_step`.
//!
//! Every call returns an [`EftStatus`]; no Rust panic crosses the boundary (each body runs
//! under `catch_unwind`). Plain C types only: `#[repr(C)]` structs of `double` and
//! `uint32_t`, choices as `uint32_t` codes (a C caller can store any integer in a C enum,
//! which a Rust enum must never receive). The layer only converts and checks: every
//! equation is eft-core's. `docs/c-abi.md` describes how a lab wires the loop.
//
// The workspace denies `unsafe_code`. An ABI that takes raw pointers from C cannot avoid it:
// it is allowed in this crate only, each block is a single pointer access with a
// `// SAFETY:` comment, and the pointers are checked for null and alignment first.
#![allow(unsafe_code)]
#![deny(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

// The C functions, and the objects only they reach, exist with the `c-abi` feature (on by
// default): a Rust crate that wants the structs and their conversions alone (eft-fmu)
// turns it off, so its own shared library does not export this library's `eft_*`
// symbols (a `#[no_mangle]` item of any crate linked into a cdylib is exported by it).
#[cfg(feature = "c-abi")]
mod controller;
mod convert;
#[cfg(feature = "c-abi")]
mod sim;
mod types;

#[cfg(feature = "c-abi")]
pub use controller::*;
pub use convert::Code;
#[cfg(feature = "c-abi")]
pub use sim::*;
pub use types::*;

#[cfg(feature = "c-abi")]
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Whether this build has the `eft_*` C functions (the `c-abi` feature): a crate that turns
/// it off, as eft-fmu does, can check that cargo did not unify it back on.
pub const EXPORTS_C_FUNCTIONS: bool = cfg!(feature = "c-abi");

/// Run an ABI body, turning a panic into [`EFT_ERR_PANIC`] instead of letting it reach the
/// `extern "C"` boundary (where Rust aborts the process). The core's step path is written
/// not to panic; this is the guarantee that holds even if it did.
#[cfg(feature = "c-abi")]
pub(crate) fn guard(body: impl FnOnce() -> EftStatus) -> EftStatus {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(EFT_ERR_PANIC)
}

/// Write `error` through `out` when the caller passed one (every error out-param may be
/// NULL).
///
/// # Safety
/// `out` is NULL or valid for writing one `EftError`.
#[cfg(feature = "c-abi")]
pub(crate) unsafe fn report(out: *mut EftError, error: EftError) -> EftStatus {
    if !out.is_null() {
        // SAFETY: non-null, and the caller guarantees it is valid for writes.
        unsafe { out.write(error) };
    }
    error.status
}

/// Whether `mem` can hold a `T`: not NULL, aligned for `T`, and `size` bytes at least.
#[cfg(feature = "c-abi")]
pub(crate) fn fits<T>(mem: *mut core::ffi::c_void, size: usize) -> Result<(), EftError> {
    if mem.is_null() {
        return Err(EftError::status(EFT_ERR_NULL));
    }
    if (mem as usize) % core::mem::align_of::<T>() != 0 {
        return Err(EftError::memory(core::mem::align_of::<T>() as f64));
    }
    if size < core::mem::size_of::<T>() {
        return Err(EftError::memory(core::mem::size_of::<T>() as f64));
    }
    Ok(())
}

/// The ABI version this library implements: [`EFT_ABI_VERSION`]. A C program compares it
/// with the header's `EFT_ABI_VERSION` at start, to catch a header and library that differ.
#[cfg(feature = "c-abi")]
#[unsafe(no_mangle)]
pub extern "C" fn eft_abi_version() -> u32 {
    EFT_ABI_VERSION
}

/// The name of a status code, as a static NUL-terminated string ("unknown status" for a
/// code this library does not define). Never NULL; real-time safe.
#[cfg(feature = "c-abi")]
#[unsafe(no_mangle)]
pub extern "C" fn eft_status_name(status: EftStatus) -> *const core::ffi::c_char {
    types::status_name(status).as_ptr()
}

/// The name of an `EFT_FIELD_*` code (as in `EftError.field`), as a static NUL-terminated
/// string ("unknown field" for a code this library does not define). Never NULL.
#[cfg(feature = "c-abi")]
#[unsafe(no_mangle)]
pub extern "C" fn eft_field_name(field: u32) -> *const core::ffi::c_char {
    types::field_name(field).as_ptr()
}

/// Ground acceleration of a record at time `t` (s), linear between samples, zero before
/// the start and ramping to zero over one interval after the last sample: the core's own
/// interpolation, so a C loop feeds `eft_sim_step` exactly what a Rust run samples.
///
/// # Safety
/// `record` is NULL or points to an `EftRecord` whose `samples` holds `len` doubles;
/// `ag` is NULL or valid for writing one double.
#[cfg(feature = "c-abi")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn eft_record_at(
    record: *const EftRecord,
    t: f64,
    ag: *mut f64,
) -> EftStatus {
    if record.is_null() || ag.is_null() {
        return EFT_ERR_NULL;
    }
    guard(|| {
        // SAFETY: non-null, and the caller guarantees it points to an `EftRecord`.
        let r = unsafe { &*record };
        // SAFETY: the caller guarantees `samples` holds `len` doubles, unchanged meanwhile.
        let Some(core_record) = (unsafe { convert::record(r) }) else {
            return EFT_ERR_BAD_PARAM;
        };
        // SAFETY: non-null, and the caller guarantees it is valid for writes.
        unsafe { ag.write(core_record.at(t)) };
        EFT_OK
    })
}
