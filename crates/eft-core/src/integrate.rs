//! Fixed-step RK4, its stability check, and the precomputed propagator of linear models.

use nalgebra::SMatrix;
use nalgebra::SVector;

use crate::command::CommandSample;
use crate::math::{ln, sqrt};
use crate::sensors::Rng;
use crate::state::PlantState;

/// Radius of a half-disk `|z| <= r, Re z <= 0` inside the RK4 stability region. The region
/// reaches -2.785 on the real axis and +-2.828i on the imaginary axis, but its boundary comes
/// closest to the origin, at 2.616, near 122 degrees: every eigenvalue with `|lambda h|`
/// below this radius is integrated stably whatever its damping.
pub const RK4_STABLE_RADIUS: f64 = 2.6;

/// The radius the stability check allows for `|lambda| h`: [`RK4_STABLE_RADIUS`] less a
/// 5 % margin for the power-iteration estimate of the fastest eigenvalue.
pub const RK4_CHECK_RADIUS: f64 = RK4_STABLE_RADIUS / 1.05;

/// What drives the plant over one substep: held volts and the command at both ends
/// (linear in between).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInputs<const N: usize> {
    /// Volts held constant over the controller period (ZOH output), per actuator.
    pub held: [f64; N],
    /// Command at the start of the substep.
    pub start: CommandSample<N>,
    /// Command at the end of the substep.
    pub end: CommandSample<N>,
}

/// One classical RK4 step of length `h`; `f(state, held, command, out)` writes the
/// derivative. The command is linear within the step (its midpoint is the mean of the ends).
#[inline]
pub fn rk4_step<const N: usize, F>(s: &mut PlantState<N>, h: f64, inputs: &StepInputs<N>, f: &F)
where
    F: Fn(&PlantState<N>, &[f64; N], &CommandSample<N>, &mut PlantState<N>),
{
    let mid = CommandSample::lerp(&inputs.start, &inputs.end, 0.5);
    let mut k1 = PlantState::ZERO;
    let mut k2 = PlantState::ZERO;
    let mut k3 = PlantState::ZERO;
    let mut k4 = PlantState::ZERO;
    f(s, &inputs.held, &inputs.start, &mut k1);
    let mut tmp = *s;
    tmp.add_scaled(0.5 * h, &k1);
    f(&tmp, &inputs.held, &mid, &mut k2);
    tmp = *s;
    tmp.add_scaled(0.5 * h, &k2);
    f(&tmp, &inputs.held, &mid, &mut k3);
    tmp = *s;
    tmp.add_scaled(h, &k3);
    f(&tmp, &inputs.held, &inputs.end, &mut k4);
    let h6 = h / 6.0;
    s.add_scaled(h6, &k1);
    s.add_scaled(2.0 * h6, &k2);
    s.add_scaled(2.0 * h6, &k3);
    s.add_scaled(h6, &k4);
}

/// Scales that make the state components comparable for the power iteration (m, m/s, Pa, m).
const SCALE: [f64; 4] = [1e-3, 1e-2, 1e5, 1e-3];

fn scaled_norm<const N: usize>(s: &PlantState<N>) -> f64 {
    let mut sum = 0.0;
    for (arr, sc) in [&s.x, &s.v, &s.p, &s.z].into_iter().zip(SCALE) {
        for v in arr.iter() {
            let w = v / sc;
            sum += w * w;
        }
    }
    sqrt(sum)
}

/// Magnitude of the fastest eigenvalue (1/s) of the Jacobian at rest of the derivative `f`
/// (with all inputs zero), by power iteration on central differences.
pub fn fastest_eigenvalue<const N: usize, F>(f: &F) -> f64
where
    F: Fn(&PlantState<N>, &[f64; N], &CommandSample<N>, &mut PlantState<N>),
{
    const ITERATIONS: usize = 600;
    const EPS: f64 = 1e-6;
    let held = [0.0; N];
    let cmd = CommandSample::ZERO;
    let mut rng = Rng::new(0x005E_ED0F_E1F7);
    let mut w = PlantState::<N>::ZERO;
    for (arr, sc) in [&mut w.x, &mut w.v, &mut w.p, &mut w.z]
        .into_iter()
        .zip(SCALE)
    {
        for v in arr.iter_mut() {
            *v = (rng.uniform() - 0.5) * sc;
        }
    }
    let mut log_sum = 0.0;
    let mut counted = 0usize;
    for it in 0..ITERATIONS {
        let nrm = scaled_norm(&w);
        if !(nrm > 0.0 && nrm.is_finite()) {
            return if counted == 0 {
                0.0
            } else {
                libm::exp(log_sum / counted as f64)
            };
        }
        let mut plus = PlantState::ZERO;
        let mut minus = PlantState::ZERO;
        plus.add_scaled(EPS / nrm, &w);
        minus.add_scaled(-EPS / nrm, &w);
        let mut fp = PlantState::ZERO;
        let mut fm = PlantState::ZERO;
        f(&plus, &held, &cmd, &mut fp);
        f(&minus, &held, &cmd, &mut fm);
        // J (w / |w|) = (f(+) - f(-)) / (2 eps)
        let mut jw = fp;
        jw.add_scaled(-1.0, &fm);
        let mut next = PlantState::ZERO;
        next.add_scaled(1.0 / (2.0 * EPS), &jw);
        let growth = scaled_norm(&next);
        if it >= ITERATIONS / 2 && growth > 0.0 {
            log_sum += ln(growth);
            counted += 1;
        }
        if growth == 0.0 {
            return 0.0;
        }
        w = next;
    }
    if counted == 0 {
        0.0
    } else {
        libm::exp(log_sum / counted as f64)
    }
}

/// Number of input kinds a propagator maps: held volts, then the four command fields at the
/// start and at the end of the substep.
const INPUT_KINDS: usize = 9;

type Block<const N: usize> = SMatrix<f64, N, N>;

/// RK4 of a linear model as one precomputed linear map:
/// `[x v p]' = Phi [x v p] + sum_k Gamma_k u_k`, equal to [`rk4_step`] to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Propagator<const N: usize> {
    phi: [[Block<N>; 3]; 3],
    gamma: [[Block<N>; INPUT_KINDS]; 3],
    used: [bool; INPUT_KINDS],
}

fn input<const N: usize>(inputs: &StepInputs<N>, kind: usize) -> &[f64; N] {
    match kind {
        0 => &inputs.held,
        1 => &inputs.start.force,
        2 => &inputs.start.force_rate,
        3 => &inputs.start.velocity,
        4 => &inputs.start.acceleration,
        5 => &inputs.end.force,
        6 => &inputs.end.force_rate,
        7 => &inputs.end.velocity,
        _ => &inputs.end.acceleration,
    }
}

fn input_mut<const N: usize>(inputs: &mut StepInputs<N>, kind: usize) -> &mut [f64; N] {
    match kind {
        0 => &mut inputs.held,
        1 => &mut inputs.start.force,
        2 => &mut inputs.start.force_rate,
        3 => &mut inputs.start.velocity,
        4 => &mut inputs.start.acceleration,
        5 => &mut inputs.end.force,
        6 => &mut inputs.end.force_rate,
        7 => &mut inputs.end.velocity,
        _ => &mut inputs.end.acceleration,
    }
}

fn block_of<const N: usize>(s: &PlantState<N>, b: usize) -> &[f64; N] {
    match b {
        0 => &s.x,
        1 => &s.v,
        _ => &s.p,
    }
}

fn block_of_mut<const N: usize>(s: &mut PlantState<N>, b: usize) -> &mut [f64; N] {
    match b {
        0 => &mut s.x,
        1 => &mut s.v,
        _ => &mut s.p,
    }
}

impl<const N: usize> Propagator<N> {
    /// Build the map of one RK4 substep `h` of the linear derivative `f` by stepping unit
    /// states and unit inputs. `f` must be linear and must not use the hysteretic state.
    pub fn build<F>(h: f64, f: &F) -> Self
    where
        F: Fn(&PlantState<N>, &[f64; N], &CommandSample<N>, &mut PlantState<N>),
    {
        let zero_inputs = StepInputs {
            held: [0.0; N],
            start: CommandSample::ZERO,
            end: CommandSample::ZERO,
        };
        let mut phi = [[Block::<N>::zeros(); 3]; 3];
        let mut gamma = [[Block::<N>::zeros(); INPUT_KINDS]; 3];
        for col_block in 0..3 {
            for j in 0..N {
                let mut s = PlantState::ZERO;
                if let Some(e) = block_of_mut(&mut s, col_block).get_mut(j) {
                    *e = 1.0;
                }
                rk4_step(&mut s, h, &zero_inputs, f);
                for (row_block, row) in phi.iter_mut().enumerate() {
                    for (i, value) in block_of(&s, row_block).iter().enumerate() {
                        if let Some(m) = row.get_mut(col_block).and_then(|b| b.get_mut((i, j))) {
                            *m = *value;
                        }
                    }
                }
            }
        }
        for kind in 0..INPUT_KINDS {
            for j in 0..N {
                let mut u = zero_inputs;
                if let Some(e) = input_mut(&mut u, kind).get_mut(j) {
                    *e = 1.0;
                }
                let mut s = PlantState::ZERO;
                rk4_step(&mut s, h, &u, f);
                for (row_block, row) in gamma.iter_mut().enumerate() {
                    for (i, value) in block_of(&s, row_block).iter().enumerate() {
                        if let Some(m) = row.get_mut(kind).and_then(|b| b.get_mut((i, j))) {
                            *m = *value;
                        }
                    }
                }
            }
        }
        let mut used = [false; INPUT_KINDS];
        for (kind, u) in used.iter_mut().enumerate() {
            *u = gamma
                .iter()
                .any(|row| row.get(kind).is_some_and(|b| b.iter().any(|v| *v != 0.0)));
        }
        Propagator { phi, gamma, used }
    }

    /// Advance `s` by one substep.
    #[inline]
    pub fn apply(&self, s: &mut PlantState<N>, inputs: &StepInputs<N>) {
        let xs = [
            SVector::<f64, N>::from(s.x),
            SVector::<f64, N>::from(s.v),
            SVector::<f64, N>::from(s.p),
        ];
        let mut next = [SVector::<f64, N>::zeros(); 3];
        for ((out, phi_row), gamma_row) in next.iter_mut().zip(&self.phi).zip(&self.gamma) {
            for (m, x) in phi_row.iter().zip(&xs) {
                out.gemv(1.0, m, x, 1.0);
            }
            for (kind, (m, used)) in gamma_row.iter().zip(&self.used).enumerate() {
                if *used {
                    out.gemv(1.0, m, &SVector::from(*input(inputs, kind)), 1.0);
                }
            }
        }
        let [x, v, p] = next;
        s.x = x.into();
        s.v = v.into();
        s.p = p.into();
    }
}
