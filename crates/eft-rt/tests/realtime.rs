//! The pieces of the paced loop: the SPSC ring buffer and the percentile function.

use eft_rt::ring::ring;
use eft_rt::stats::{Percentiles, percentile};

#[test]
fn ring_returns_records_in_push_order() {
    let (mut tx, mut rx) = ring(4, 3);
    let mut out = [0.0; 3];
    assert!(!rx.pop(&mut out), "a new ring is empty");
    for k in 0..3 {
        assert!(tx.push(&[k as f64, 10.0 + k as f64, -(k as f64)]));
    }
    for k in 0..3 {
        assert!(rx.pop(&mut out));
        assert_eq!(out, [k as f64, 10.0 + k as f64, -(k as f64)]);
    }
    assert!(!rx.pop(&mut out));
    assert_eq!(tx.dropped(), 0);
}

#[test]
fn ring_wraps_around_its_capacity_many_times() {
    // Capacity 3 and 1,000 records: the slot index wraps 333 times, interleaved pushes
    // and pops at every phase of the wrap.
    let (mut tx, mut rx) = ring(3, 2);
    let mut out = [0.0; 2];
    let mut next = 0_u64;
    for k in 0..1000_u64 {
        assert!(tx.push(&[k as f64, (k * k) as f64]));
        if k % 2 == 1 {
            // Pop two every second push: the ring holds at most two records.
            for _ in 0..2 {
                assert!(rx.pop(&mut out));
                assert_eq!(out, [next as f64, (next * next) as f64]);
                next += 1;
            }
        }
    }
    assert_eq!(next, 1000);
    assert!(!rx.pop(&mut out));
    assert_eq!(rx.dropped(), 0);
}

#[test]
fn ring_drops_and_counts_pushes_into_a_full_ring_and_keeps_the_oldest() {
    let (mut tx, mut rx) = ring(4, 1);
    for k in 0..10 {
        let accepted = tx.push(&[k as f64]);
        assert_eq!(accepted, k < 4, "push {k}");
    }
    assert_eq!(tx.dropped(), 6);
    assert_eq!(rx.dropped(), 6);
    let mut out = [0.0];
    for k in 0..4 {
        assert!(rx.pop(&mut out));
        assert_eq!(out[0], k as f64, "the first four pushed survive");
    }
    assert!(!rx.pop(&mut out));
    // Room again after draining.
    assert!(tx.push(&[42.0]));
    assert!(rx.pop(&mut out));
    assert_eq!(out[0], 42.0);
    assert_eq!(rx.dropped(), 6);
}

#[test]
fn ring_reports_closed_only_after_the_producer_is_dropped() {
    let (mut tx, mut rx) = ring(2, 1);
    assert!(tx.push(&[1.0]));
    assert!(!rx.is_closed());
    drop(tx);
    assert!(rx.is_closed());
    let mut out = [0.0];
    assert!(rx.pop(&mut out), "records queued before the drop remain");
    assert_eq!(out[0], 1.0);
}

#[test]
fn ring_two_thread_stress_loses_nothing_it_accepted_and_counts_the_rest() {
    // A small ring and a million records across two threads: every accepted record
    // arrives once, in order, with all its values from the same push (no torn slots),
    // and accepted + dropped is the number pushed.
    const PUSHES: u64 = 1_000_000;
    let (mut tx, mut rx) = ring(64, 4);
    let producer = std::thread::spawn(move || {
        let mut accepted = Vec::new();
        for k in 0..PUSHES {
            let v = k as f64;
            if tx.push(&[v, v + 0.5, -v, v * 2.0]) {
                accepted.push(k);
            }
        }
        (accepted, tx.dropped())
    });
    let mut received = Vec::new();
    let mut out = [0.0; 4];
    loop {
        let closed = rx.is_closed();
        while rx.pop(&mut out) {
            let v = out[0];
            assert_eq!(out, [v, v + 0.5, -v, v * 2.0], "torn record");
            received.push(v as u64);
        }
        if closed {
            break;
        }
        std::hint::spin_loop();
    }
    let (accepted, dropped) = producer.join().unwrap();
    assert_eq!(received, accepted);
    assert_eq!(accepted.len() as u64 + dropped, PUSHES);
    assert!(received.windows(2).all(|w| w[0] < w[1]));
}

/// A deterministic permutation of 1..=n (multiplication by a unit modulo a prime n + 1).
fn shuffled(n: u64) -> Vec<u64> {
    let p = n + 1;
    (1..=n).map(|i| (i * 7919) % p).collect()
}

#[test]
fn percentile_is_the_nearest_rank_of_the_sorted_samples() {
    // 10,006 + 1 = 10,007 is prime, so the samples are 1..=10,006 in a scrambled order.
    // Nearest rank on 1..=n is ceil(p n / 100) itself.
    let n = 10_006_u64;
    let mut samples = shuffled(n);
    assert_ne!(samples[..5], [1, 2, 3, 4, 5], "really shuffled");
    let reference: Vec<u64> = (1..=n).collect();
    samples.sort_unstable();
    assert_eq!(samples, reference);
    for (p, rank) in [
        (50.0, 5003),
        (99.0, 9906),   // ceil(9905.94)
        (99.99, 10005), // ceil(10004.9994)
        (100.0, 10006),
        (0.01, 2), // ceil(1.0006)
    ] {
        assert_eq!(percentile(&samples, p), Some(reference[rank - 1]), "p{p}");
    }
    assert_eq!(percentile(&[], 50.0), None);
    assert_eq!(percentile(&[7], 99.99), Some(7));
}

#[test]
fn percentiles_of_unsorted_timings_match_the_sorted_reference() {
    let mut samples = shuffled(10_006);
    let p = Percentiles::of(&mut samples);
    assert_eq!((p.p50, p.p99, p.p99_99, p.max), (5003, 9906, 10005, 10006));
}
