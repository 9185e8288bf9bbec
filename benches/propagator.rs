//! The dense propagator's map as eft-core stores it (nested arrays, column by column)
//! against the same map in nalgebra's fixed-size matrices (3 x 3 blocks of
//! `SMatrix<f64, N, N>`, applied with `gemv`): the measurement behind the storage decision
//! in docs/architecture.md.
//!
//! Both sides hold the same numbers: the nalgebra blocks are read off eft-core's maps by
//! applying them to unit vectors, and `main` checks that both give the same state before
//! any timing starts.

use divan::{Bencher, black_box};
use eft_core::integrate::{HeldPropagator, Propagator, StepInputs};
use eft_core::{CommandSample, PlantState};
use nalgebra::{SMatrix, SVector};

fn main() {
    check_agreement::<1>();
    check_agreement::<5>();
    check_agreement::<24>();
    divan::main();
}

/// A linear model of the kind the propagator integrates: a chain of masses whose velocity,
/// displacement and pressure couple to their neighbours, driven by every input kind.
fn derivative<const N: usize>(
    s: &PlantState<N>,
    held: &[f64; N],
    cmd: &CommandSample<N>,
    out: &mut PlantState<N>,
) {
    for i in 0..N {
        let left = if i > 0 { s.x[i] - s.x[i - 1] } else { s.x[i] };
        let right = if i + 1 < N { s.x[i + 1] - s.x[i] } else { 0.0 };
        out.x[i] = s.v[i];
        out.v[i] = -1.5e3 * left + 1.5e3 * right - 2.0 * s.v[i] + 1e-3 * s.p[i];
        out.p[i] = 4e4 * held[i] - 3e5 * s.v[i] - 30.0 * s.p[i]
            + 1e-2 * (cmd.force[i] + cmd.force_rate[i] + cmd.velocity[i] + cmd.acceleration[i]);
        out.z[i] = 0.0;
    }
}

/// Substep used by both maps (s): 4 substeps at 4096 Hz.
const H: f64 = 1.0 / 16384.0;

/// A state and inputs with every entry non-zero.
fn sample<const N: usize>() -> (PlantState<N>, StepInputs<N>) {
    let mut s = PlantState::ZERO;
    let mut cmd = CommandSample::ZERO;
    for i in 0..N {
        let f = 1.0 + i as f64;
        s.x[i] = 1e-3 * f;
        s.v[i] = -2e-2 * f;
        s.p[i] = 3e5 / f;
        cmd.force[i] = 1e4 * f;
        cmd.force_rate[i] = 2e3 / f;
        cmd.velocity[i] = 0.1 * f;
        cmd.acceleration[i] = -f;
    }
    let inputs = StepInputs {
        held: core::array::from_fn(|i| 0.5 - i as f64 * 1e-2),
        start: cmd,
        end: cmd,
    };
    (s, inputs)
}

type Block<const N: usize> = SMatrix<f64, N, N>;
type Vector<const N: usize> = SVector<f64, N>;

/// The substep map in nalgebra blocks: `next_b = sum_c phi[b][c] s_c + sum_k gamma[k][b] u_k`.
struct Blocks<const N: usize> {
    phi: [[Block<N>; 3]; 3],
    gamma: [[Block<N>; 3]; 9],
}

/// The 9 input kinds as vectors, in the order of eft-core's propagator.
fn input_vectors<const N: usize>(u: &StepInputs<N>) -> [Vector<N>; 9] {
    [
        u.held,
        u.start.force,
        u.start.force_rate,
        u.start.velocity,
        u.start.acceleration,
        u.end.force,
        u.end.force_rate,
        u.end.velocity,
        u.end.acceleration,
    ]
    .map(Vector::from)
}

fn blocks_of<const N: usize>(map: impl Fn(&mut PlantState<N>, &StepInputs<N>)) -> Blocks<N> {
    let zero = StepInputs {
        held: [0.0; N],
        start: CommandSample::ZERO,
        end: CommandSample::ZERO,
    };
    let mut phi = [[Block::<N>::zeros(); 3]; 3];
    for c in 0..3 {
        for j in 0..N {
            let mut s = PlantState::ZERO;
            [&mut s.x, &mut s.v, &mut s.p][c][j] = 1.0;
            map(&mut s, &zero);
            for (b, rows) in [s.x, s.v, s.p].iter().enumerate() {
                phi[b][c].set_column(j, &Vector::from(*rows));
            }
        }
    }
    let mut gamma = [[Block::<N>::zeros(); 3]; 9];
    for k in 0..9 {
        for j in 0..N {
            let mut u = zero;
            let slots = [
                &mut u.held,
                &mut u.start.force,
                &mut u.start.force_rate,
                &mut u.start.velocity,
                &mut u.start.acceleration,
                &mut u.end.force,
                &mut u.end.force_rate,
                &mut u.end.velocity,
                &mut u.end.acceleration,
            ];
            if let Some(v) = slots.into_iter().nth(k) {
                v[j] = 1.0;
            }
            let mut s = PlantState::ZERO;
            map(&mut s, &u);
            for (b, rows) in [s.x, s.v, s.p].iter().enumerate() {
                gamma[k][b].set_column(j, &Vector::from(*rows));
            }
        }
    }
    Blocks { phi, gamma }
}

impl<const N: usize> Blocks<N> {
    #[inline]
    fn apply(&self, s: &mut [Vector<N>; 3], u: &[Vector<N>; 9], kinds: usize) {
        let mut next = [Vector::<N>::zeros(); 3];
        for (b, out) in next.iter_mut().enumerate() {
            for c in 0..3 {
                out.gemv(1.0, &self.phi[b][c], &s[c], 1.0);
            }
            for k in 0..kinds {
                out.gemv(1.0, &self.gamma[k][b], &u[k], 1.0);
            }
        }
        *s = next;
    }
}

fn substep<const N: usize>() -> Propagator<N> {
    Propagator::build(H, &derivative::<N>)
}

fn check_agreement<const N: usize>() {
    let step = substep::<N>();
    let blocks = blocks_of(|s, u| step.apply(s, u));
    let (s0, u) = sample::<N>();
    let mut ours = s0;
    step.apply(&mut ours, &u);
    let mut theirs = [Vector::from(s0.x), Vector::from(s0.v), Vector::from(s0.p)];
    blocks.apply(&mut theirs, &input_vectors(&u), 9);
    for (a, b) in [ours.x, ours.v, ours.p].iter().zip(theirs.iter()) {
        for (x, y) in a.iter().zip(b.iter()) {
            assert!(
                (x - y).abs() <= 1e-12 * x.abs().max(1.0),
                "N = {N}: {x} vs {y}"
            );
        }
    }
}

/// One substep map with all nine input kinds (analog timing), eft-core's arrays.
#[divan::bench(consts = [1, 2, 5, 10, 24])]
fn substep_arrays<const N: usize>(b: Bencher) {
    let step = substep::<N>();
    let (mut s, u) = sample::<N>();
    let s0 = s;
    b.bench_local(|| {
        step.apply(black_box(&mut s), black_box(&u));
        s = s0;
    });
}

/// The same map in nalgebra blocks.
#[divan::bench(consts = [1, 2, 5, 10, 24])]
fn substep_nalgebra<const N: usize>(b: Bencher) {
    let step = substep::<N>();
    let blocks = blocks_of(|s, u| step.apply(s, u));
    let (s, u) = sample::<N>();
    let s0 = [Vector::from(s.x), Vector::from(s.v), Vector::from(s.p)];
    let mut x = s0;
    let u = input_vectors(&u);
    b.bench_local(|| {
        blocks.apply(black_box(&mut x), black_box(&u), 9);
        x = s0;
    });
}

/// The whole-period map of held volts (digital and mixed timing), eft-core's arrays.
#[divan::bench(consts = [1, 2, 5, 10, 24])]
fn period_arrays<const N: usize>(b: Bencher) {
    let period = HeldPropagator::compose(&substep::<N>(), 4);
    let (mut s, u) = sample::<N>();
    let s0 = s;
    b.bench_local(|| {
        period.apply(black_box(&mut s), black_box(&u.held));
        s = s0;
    });
}

/// The same map in nalgebra blocks (only the held-volts input).
#[divan::bench(consts = [1, 2, 5, 10, 24])]
fn period_nalgebra<const N: usize>(b: Bencher) {
    let period = HeldPropagator::compose(&substep::<N>(), 4);
    let blocks = blocks_of(|s, u| period.apply(s, &u.held));
    let (s, u) = sample::<N>();
    let s0 = [Vector::from(s.x), Vector::from(s.v), Vector::from(s.p)];
    let mut x = s0;
    let u = input_vectors(&u);
    b.bench_local(|| {
        blocks.apply(black_box(&mut x), black_box(&u), 1);
        x = s0;
    });
}
