//! What the C-ABI tests share: caller memory for one object.

/// Memory for one object, aligned as generously as any object of the library needs.
#[repr(C, align(64))]
pub(crate) struct Memory([u8; 1 << 16]);

impl Memory {
    /// Zeroed memory on the heap (64 KiB: more than a controller or an SDOF simulation).
    pub(crate) fn new() -> Box<Self> {
        Box::new(Memory([0; 1 << 16]))
    }
    /// The memory as the `void *` the init calls take.
    pub(crate) fn ptr(&mut self) -> *mut core::ffi::c_void {
        self.0.as_mut_ptr().cast()
    }
}
