//! Signal buffers mapped when they are reserved, not one page fault at a time.
//!
//! A run's signals go into fresh memory (every signal of El Centro at 4096 Hz: 16 MB; the
//! four tracked signals of a 32-minute record: 252 MB), which the kernel maps one 4 KiB
//! page at a time on first touch, a trap each: 65,469 of them for `eft run --single
//! --no-mcap` on a 32-minute record. [`reserve`] asks Linux (5.14 and later) to map a new
//! buffer's pages in one call, `madvise(MADV_POPULATE_WRITE)`, which does the same work
//! without the traps (that run: 1.33-1.36 s -> 1.26-1.27 s, benches/README.md, "Stop 26").
//! Elsewhere, on older kernels (which refuse the advice) and for buffers already mapped,
//! it is a plain reservation; the contents are the same either way.
//!
//! The one `unsafe` outside the C ABI, the FMU and eft-rt's `os_linux`: a libc call on
//! memory this crate owns.
#![allow(unsafe_code)]

/// Reserve room for `n` more values in `v` exactly, and map the pages of a new buffer.
pub(crate) fn reserve(v: &mut Vec<f64>, n: usize) {
    let before = v.capacity();
    v.reserve_exact(n);
    if v.capacity() != before {
        populate(v);
    }
}

/// Map the whole pages inside `v`'s capacity, on Linux.
fn populate(v: &mut Vec<f64>) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let start = v.as_mut_ptr() as usize;
        let end = start + v.capacity() * std::mem::size_of::<f64>();
        let (from, to) = (start.next_multiple_of(PAGE), end - end % PAGE);
        if to > from {
            // SAFETY: [from, to) is whole pages inside `v`'s allocation, which this call
            // neither frees nor moves; MADV_POPULATE_WRITE maps them as a write would,
            // without writing, so what they hold is unchanged. An error (a kernel before
            // 5.14) leaves them to be mapped on first touch as before.
            unsafe {
                libc::madvise(
                    from as *mut libc::c_void,
                    to - from,
                    libc::MADV_POPULATE_WRITE,
                );
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}
