//! A fixed-capacity, wait-free single-producer single-consumer ring of fixed-width f64
//! records, for handing per-period samples out of a real-time loop.
//!
//! Each value is stored as the bits of an `AtomicU64`, so the ring needs no `unsafe`: the
//! producer writes a slot with relaxed stores and publishes it with a release store of the
//! head; the consumer acquires the head, reads the slot and releases it by storing the
//! tail. Neither side ever waits for the other. A push into a full ring is dropped and
//! counted rather than blocking the real-time side.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// The shared storage of one ring.
#[derive(Debug)]
struct Shared {
    /// `capacity * width` values, slot `s` at `[s * width, (s + 1) * width)`.
    slots: Box<[AtomicU64]>,
    width: usize,
    capacity: usize,
    /// Records pushed so far (monotonic; the slot is `head % capacity`).
    head: AtomicUsize,
    /// Records popped so far.
    tail: AtomicUsize,
    /// Pushes refused because the ring was full.
    dropped: AtomicU64,
    /// Set when the producer is dropped, after its last push.
    closed: AtomicBool,
}

/// The producing end (the real-time loop).
#[derive(Debug)]
pub struct Producer {
    shared: Arc<Shared>,
    /// The producer's own copy of the head (only it writes the head).
    head: usize,
}

/// The consuming end (the writer thread).
#[derive(Debug)]
pub struct Consumer {
    shared: Arc<Shared>,
    /// The consumer's own copy of the tail (only it writes the tail).
    tail: usize,
}

/// A ring of `capacity` records of `width` values each, split into its two ends. All
/// memory is allocated here; pushing and popping never allocate.
pub fn ring(capacity: usize, width: usize) -> (Producer, Consumer) {
    let capacity = capacity.max(1);
    let slots = (0..capacity * width).map(|_| AtomicU64::new(0)).collect();
    let shared = Arc::new(Shared {
        slots,
        width,
        capacity,
        head: AtomicUsize::new(0),
        tail: AtomicUsize::new(0),
        dropped: AtomicU64::new(0),
        closed: AtomicBool::new(false),
    });
    (
        Producer {
            shared: Arc::clone(&shared),
            head: 0,
        },
        Consumer { shared, tail: 0 },
    )
}

impl Producer {
    /// Push one record (`values.len()` must equal the width; extra values are ignored,
    /// missing ones read as 0). Returns false, and counts a drop, when the ring is full.
    #[inline]
    pub fn push(&mut self, values: &[f64]) -> bool {
        let s = &*self.shared;
        if self.head - s.tail.load(Ordering::Acquire) >= s.capacity {
            s.dropped.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        let base = (self.head % s.capacity) * s.width;
        for (j, slot) in s.slots[base..base + s.width].iter().enumerate() {
            slot.store(values.get(j).map_or(0, |v| v.to_bits()), Ordering::Relaxed);
        }
        self.head += 1;
        s.head.store(self.head, Ordering::Release);
        true
    }

    /// Pushes refused so far because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }
}

impl Consumer {
    /// Pop the oldest record into `out` (at least the width long). Returns false when the
    /// ring is empty.
    #[inline]
    pub fn pop(&mut self, out: &mut [f64]) -> bool {
        let s = &*self.shared;
        if self.tail == s.head.load(Ordering::Acquire) {
            return false;
        }
        let base = (self.tail % s.capacity) * s.width;
        for (o, slot) in out.iter_mut().zip(&s.slots[base..base + s.width]) {
            *o = f64::from_bits(slot.load(Ordering::Relaxed));
        }
        self.tail += 1;
        s.tail.store(self.tail, Ordering::Release);
        true
    }

    /// Values per record.
    pub fn width(&self) -> usize {
        self.shared.width
    }

    /// Records the ring holds at most.
    pub fn capacity(&self) -> usize {
        self.shared.capacity
    }

    /// Pushes refused so far because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Whether the producer has been dropped: once this reads true, the records still
    /// queued are the last ones (its final head was published before the flag).
    pub fn is_closed(&self) -> bool {
        self.shared.closed.load(Ordering::Acquire)
    }
}

impl Drop for Producer {
    fn drop(&mut self) {
        self.shared.closed.store(true, Ordering::Release);
    }
}
