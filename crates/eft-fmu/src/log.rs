//! Log messages through the environment's `fmi2CallbackLogger`, formatted into a buffer on
//! the stack: reporting an error from `fmi2DoStep` allocates nothing.

use core::ffi::{c_char, c_void};
use core::fmt;

/// `fmi2CallbackLogger`: C-variadic, the message is a printf format.
pub type Logger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: i32,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// `fmi2CallbackFunctions`, copied at `fmi2Instantiate` (the environment need not keep it).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct CallbackFunctions {
    /// The logger (may be NULL: nothing is logged).
    pub logger: Option<Logger>,
    /// Not used: the library allocates with Rust's allocator
    /// (`canNotUseMemoryManagementFunctions="true"`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Not used (see `allocate_memory`).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Not used: steps never run asynchronously.
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, i32)>,
    /// Passed back to the logger.
    pub component_environment: *mut c_void,
}

/// Longest message, in bytes with its NUL; longer ones are cut.
const CAPACITY: usize = 1024;

/// A NUL-terminated message on the stack. `%` is written `%%`: the logger reads the
/// message as a printf format.
pub(crate) struct Message {
    buf: [u8; CAPACITY],
    len: usize,
}

impl Message {
    pub(crate) fn new() -> Self {
        Message {
            buf: [0; CAPACITY],
            len: 0,
        }
    }

    fn push(&mut self, b: u8) -> bool {
        // One byte stays for the NUL.
        if self.len + 1 >= CAPACITY {
            return false;
        }
        self.buf[self.len] = b;
        self.len += 1;
        true
    }

    /// The message as a C string (valid while `self` is).
    pub(crate) fn as_ptr(&mut self) -> *const c_char {
        self.buf[self.len] = 0;
        self.buf.as_ptr().cast()
    }
}

impl fmt::Write for Message {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for ch in s.chars() {
            let mut utf8 = [0u8; 4];
            let bytes: &[u8] = match ch {
                '%' => b"%%",
                // A NUL would end the message early.
                '\0' => b"?",
                _ => ch.encode_utf8(&mut utf8).as_bytes(),
            };
            if self.len + bytes.len() + 1 > CAPACITY {
                // Cut at a character boundary.
                return Ok(());
            }
            for &b in bytes {
                self.push(b);
            }
        }
        Ok(())
    }
}

/// Where messages go: the environment's logger with its instance name.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sink<'a> {
    pub(crate) callbacks: &'a CallbackFunctions,
    pub(crate) name: &'a core::ffi::CStr,
}

impl Sink<'_> {
    /// Log `args` with `status` in `category` (a category of the modelDescription.xml).
    /// Never inlined: its 1 kB buffer stays out of the step path's frame.
    #[inline(never)]
    pub(crate) fn log(&self, status: i32, category: &core::ffi::CStr, args: fmt::Arguments<'_>) {
        let Some(logger) = self.callbacks.logger else {
            return;
        };
        let mut m = Message::new();
        let _ = fmt::write(&mut m, args);
        // SAFETY: the logger is the environment's function of the signature the FMI 2.0
        // standard gives it; every string passed is NUL-terminated and outlives the call;
        // the message has no conversion specification (`%` is doubled), so no variadic
        // argument is read.
        unsafe {
            logger(
                self.callbacks.component_environment,
                self.name.as_ptr(),
                status,
                category.as_ptr(),
                m.as_ptr(),
            );
        }
    }
}
