//! Fixed-step RK4, its stability check, and the precomputed propagator of linear models.

use crate::command::CommandSample;
use crate::math::{ln, sqrt};
use crate::sensors::Rng;
use crate::state::{PlantState, axpy};

/// Radius of a half-disk `|z| <= r, Re z <= 0` inside the RK4 stability region. The region
/// reaches -2.785 on the real axis and +-2.828i on the imaginary axis, but its boundary comes
/// closest to the origin, at 2.616, near 122 degrees: every eigenvalue with `|lambda h|`
/// below this radius is integrated stably whatever its damping.
pub const RK4_STABLE_RADIUS: f64 = 2.6;

/// The radius the stability check allows for `|lambda| h`: [`RK4_STABLE_RADIUS`] less a
/// 5 % margin for the power-iteration estimate of the fastest eigenvalue.
pub const RK4_CHECK_RADIUS: f64 = RK4_STABLE_RADIUS / 1.05;

/// Tolerance of [`merged_substeps`]: the most the RK4 amplification of the fastest mode in
/// the tracking range may differ from the exact `e^(lambda T)` over one controller period T,
/// relative to the mode (a 1e-9 share of the mode each period; El Centro's response moves
/// by 3e-8 of its peak when the paper's nonlinear test merges its four substeps into one,
/// benches/README.md, "Stop 25").
pub const MERGED_SUBSTEP_TOLERANCE: f64 = 1e-9;

/// Bound on `|e^z - R(z)|` for one RK4 step, `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24` its
/// stability polynomial and `|z| = r`: the exponential's series from `z^5` on, which is at
/// most `r^5 / 120 e^r`.
pub fn rk4_step_error_bound(r: f64) -> f64 {
    let r = r.abs();
    r * r * r * r * r / 120.0 * crate::math::exp(r)
}

/// The fewest RK4 substeps `m`, a divisor of `substeps`, with which a controller period
/// `period` under held volts is integrated both stably and accurately: the fastest
/// eigenvalue anywhere in the model's range (`fastest`, the stability check's) stays within
/// [`RK4_CHECK_RADIUS`], and the fastest eigenvalue of the Jacobian at rest (`tracking`,
/// the power iteration's) is propagated to within [`MERGED_SUBSTEP_TOLERANCE`] over the
/// period (`m` steps of [`rk4_step_error_bound`]). `substeps` when no fewer qualify.
pub fn merged_substeps(substeps: usize, period: f64, fastest: f64, tracking: f64) -> usize {
    for m in 1..substeps {
        if substeps % m != 0 {
            continue;
        }
        let h = period / m as f64;
        if fastest * h <= RK4_CHECK_RADIUS
            && m as f64 * rk4_step_error_bound(tracking * h) <= MERGED_SUBSTEP_TOLERANCE
        {
            return m;
        }
    }
    substeps
}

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

/// A derivative `eval(state, command, out)` for [`rk4_step_with`]; implementors mark
/// `eval` `#[inline(always)]` so the four stages are inlined into one straight-line body
/// and the stage states stay in registers.
pub(crate) trait Derivative<const N: usize> {
    /// Write the derivative at `s` under `cmd` into `out`.
    fn eval(&self, s: &PlantState<N>, cmd: &CommandSample<N>, out: &mut PlantState<N>);
}

/// [`rk4_step`] with the command given at the start, midpoint and end of the step, and
/// the derivative `f`. With `SKIP_Z` the hysteretic block is left
/// untouched (a linear structure, whose `z` stays zero and whose derivative leaves `dz`
/// zero); otherwise it is the same arithmetic as [`rk4_step`], in the same order.
#[inline(always)]
pub(crate) fn rk4_step_with<const N: usize, const SKIP_Z: bool, F>(
    s: &mut PlantState<N>,
    h: f64,
    cmd: [&CommandSample<N>; 3],
    f: &F,
) where
    F: Derivative<N>,
{
    let [start, mid, end] = cmd;
    let stage = |base: &PlantState<N>, hk: f64, k: &PlantState<N>| {
        let mut tmp = *base;
        axpy(&mut tmp.x, hk, &k.x);
        axpy(&mut tmp.v, hk, &k.v);
        axpy(&mut tmp.p, hk, &k.p);
        if !SKIP_Z {
            axpy(&mut tmp.z, hk, &k.z);
        }
        tmp
    };
    let mut k1 = PlantState::ZERO;
    let mut k2 = PlantState::ZERO;
    let mut k3 = PlantState::ZERO;
    let mut k4 = PlantState::ZERO;
    f.eval(s, start, &mut k1);
    f.eval(&stage(s, 0.5 * h, &k1), mid, &mut k2);
    f.eval(&stage(s, 0.5 * h, &k2), mid, &mut k3);
    f.eval(&stage(s, h, &k3), end, &mut k4);
    let h6 = h / 6.0;
    for (w, k) in [(h6, &k1), (2.0 * h6, &k2), (2.0 * h6, &k3), (h6, &k4)] {
        axpy(&mut s.x, w, &k.x);
        axpy(&mut s.v, w, &k.v);
        axpy(&mut s.p, w, &k.p);
        if !SKIP_Z {
            axpy(&mut s.z, w, &k.z);
        }
    }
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

/// One column of a linear map onto the linear state `(x, v, p)`.
type Column<const N: usize> = [[f64; N]; 3];

/// `out += col * u`. Column by column, so the rows vectorise and every entry sums its terms
/// in column order (a term with an exactly zero coefficient never changes a sum that starts
/// at +0, which keeps decoupled masses bit-identical to their own smaller model).
#[inline(always)]
fn add_column<const N: usize>(out: &mut Column<N>, col: &Column<N>, u: f64) {
    for (o, c) in out.iter_mut().zip(col.iter()) {
        for (oi, ci) in o.iter_mut().zip(c.iter()) {
            *oi += ci * u;
        }
    }
}

/// `out += sum_j cols[j] * u[j]`.
#[inline(always)]
fn add_columns<const N: usize>(out: &mut Column<N>, cols: &[Column<N>; N], u: &[f64; N]) {
    for (col, uj) in cols.iter().zip(u.iter()) {
        add_column(out, col, *uj);
    }
}

/// The state's linear blocks `(x, v, p)` as one column.
#[inline(always)]
fn linear_part<const N: usize>(s: &PlantState<N>) -> Column<N> {
    [s.x, s.v, s.p]
}

/// Write a column back into the state's linear blocks.
#[inline(always)]
fn set_linear_part<const N: usize>(s: &mut PlantState<N>, c: &Column<N>) {
    let [x, v, p] = *c;
    s.x = x;
    s.v = v;
    s.p = p;
}

/// RK4 of a linear model as one precomputed linear map:
/// `[x v p]' = Phi [x v p] + sum_k Gamma_k u_k`, equal to [`rk4_step`] to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Propagator<const N: usize> {
    /// Columns of Phi, by state block (x, v, p) and index.
    phi: [[Column<N>; N]; 3],
    /// Columns of each Gamma_k.
    gamma: [[Column<N>; N]; INPUT_KINDS],
    used: [bool; INPUT_KINDS],
}

/// The input kinds of `inputs` in the map's order (see [`INPUT_KINDS`]).
#[inline(always)]
fn inputs_of<const N: usize>(u: &StepInputs<N>) -> [&[f64; N]; INPUT_KINDS] {
    let (s, e) = (&u.start, &u.end);
    [
        &u.held,
        &s.force,
        &s.force_rate,
        &s.velocity,
        &s.acceleration,
        &e.force,
        &e.force_rate,
        &e.velocity,
        &e.acceleration,
    ]
}

/// Inputs that are zero except entry `j` of input kind `kind`, which is 1.
fn unit_input<const N: usize>(kind: usize, j: usize) -> StepInputs<N> {
    let mut u = StepInputs {
        held: [0.0; N],
        start: CommandSample::ZERO,
        end: CommandSample::ZERO,
    };
    let (s, e) = (&mut u.start, &mut u.end);
    let kinds = [
        &mut u.held,
        &mut s.force,
        &mut s.force_rate,
        &mut s.velocity,
        &mut s.acceleration,
        &mut e.force,
        &mut e.force_rate,
        &mut e.velocity,
        &mut e.acceleration,
    ];
    if let Some(entry) = kinds.into_iter().nth(kind).and_then(|v| v.get_mut(j)) {
        *entry = 1.0;
    }
    u
}

/// Columns of a linear map on (x, v, p): `advance` applied to each unit state.
fn state_columns<const N: usize>(
    mut advance: impl FnMut(&mut PlantState<N>),
) -> [[Column<N>; N]; 3] {
    let mut phi = [[[[0.0; N]; 3]; N]; 3];
    for (block, cols) in phi.iter_mut().enumerate() {
        for (j, col) in cols.iter_mut().enumerate() {
            let mut s = PlantState::ZERO;
            if let Some(e) = [&mut s.x, &mut s.v, &mut s.p]
                .into_iter()
                .nth(block)
                .and_then(|b| b.get_mut(j))
            {
                *e = 1.0;
            }
            advance(&mut s);
            *col = linear_part(&s);
        }
    }
    phi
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
        let phi = state_columns(|s| rk4_step(s, h, &zero_inputs, f));
        let mut gamma = [[[[0.0; N]; 3]; N]; INPUT_KINDS];
        for (kind, cols) in gamma.iter_mut().enumerate() {
            for (j, col) in cols.iter_mut().enumerate() {
                let u = unit_input(kind, j);
                let mut s = PlantState::ZERO;
                rk4_step(&mut s, h, &u, f);
                *col = linear_part(&s);
            }
        }
        let mut used = [false; INPUT_KINDS];
        for (u, cols) in used.iter_mut().zip(gamma.iter()) {
            *u = cols.iter().flatten().flatten().any(|v| *v != 0.0);
        }
        Propagator { phi, gamma, used }
    }

    /// Advance `s` by one substep.
    #[inline]
    pub fn apply(&self, s: &mut PlantState<N>, inputs: &StepInputs<N>) {
        let xs = linear_part(s);
        let mut next = [[0.0; N]; 3];
        for (cols, x) in self.phi.iter().zip(xs.iter()) {
            add_columns(&mut next, cols, x);
        }
        let kinds = inputs_of(inputs);
        for ((cols, used), u) in self.gamma.iter().zip(self.used.iter()).zip(kinds) {
            if *used {
                add_columns(&mut next, cols, u);
            }
        }
        set_linear_part(s, &next);
    }
}

/// A linear model advanced over a whole controller period of `n` substeps whose only
/// input is held constant (digital and mixed timing): `[x v p]_(k+1) = Phi^n [x v p]_k +
/// (sum_(j<n) Phi^j Gamma_held) held`. It is built by applying the substep [`Propagator`]
/// `n` times to unit vectors, so it equals `n` plain RK4 substeps to rounding, at the cost
/// of a single map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldPropagator<const N: usize> {
    /// Columns of Phi^n, by state block (x, v, p) and index.
    phi: [[Column<N>; N]; 3],
    /// Columns of the held-input map.
    gamma: [Column<N>; N],
}

impl<const N: usize> HeldPropagator<N> {
    /// Compose `substeps` applications of `step` with the held volts as the only input (the
    /// command inputs of `step` are taken as zero).
    pub fn compose(step: &Propagator<N>, substeps: usize) -> Self {
        let zero_inputs = StepInputs {
            held: [0.0; N],
            start: CommandSample::ZERO,
            end: CommandSample::ZERO,
        };
        let phi = state_columns(|s| {
            for _ in 0..substeps {
                step.apply(s, &zero_inputs);
            }
        });
        let mut gamma = [[[0.0; N]; 3]; N];
        for (j, col) in gamma.iter_mut().enumerate() {
            let u = unit_input(0, j);
            let mut s = PlantState::ZERO;
            for _ in 0..substeps {
                step.apply(&mut s, &u);
            }
            *col = linear_part(&s);
        }
        HeldPropagator { phi, gamma }
    }

    /// Advance `s` by the whole period under `held` volts.
    #[inline]
    pub fn apply(&self, s: &mut PlantState<N>, held: &[f64; N]) {
        let xs = linear_part(s);
        let mut next = [[0.0; N]; 3];
        for (cols, x) in self.phi.iter().zip(xs.iter()) {
            add_columns(&mut next, cols, x);
        }
        add_columns(&mut next, &self.gamma, held);
        set_linear_part(s, &next);
    }
}
