//! The linearised closed loop as state-space matrices, taken from the simulation itself.
//!
//! Every matrix is the Jacobian of what [`eft_core::Simulation`] computes: its derivative
//! ([`eft_core::Simulation::derivative`]) and its sampled controller output
//! ([`eft_core::Simulation::sampled_volts`]), probed by central differences around rest.
//! So the analysis uses the very parameters and code the time-domain run uses; for linear
//! models the differences are exact to rounding, and for the nonlinear flow law and the
//! nonlinear correction they give the linearisation at p = 0, alpha = 0.

use eft_core::{Command, CommandSample, Integrator, PlantState, StoryLaw, Structure, Timing};
use faer::Mat;

use eft_lab::config::LabConfig;
use eft_lab::error::LabError;

/// Samples of memory the linearisation looks back over (the polynomial predictor's).
pub const HISTORY: usize = 3;

/// The command fields the derivative and the controller read, in this order.
pub const COMMAND_KINDS: [&str; 4] = ["force", "force_rate", "velocity", "acceleration"];

/// Probe sizes per state block (m, m/s, Pa) and per command field (N, N/s, m/s, m/s^2),
/// of comparable effect. Exact for linear laws at any size; small, because eq. 13 and the
/// nonlinear correction have a kink at rest (`sqrt(1 - sgn(alpha) p / ps)` is even in p
/// along the loop), so a probe of pressure `h` errs by `h / (2 ps)`: 3e-8 here.
const STATE_PROBE: [f64; 3] = [1e-8, 1e-7, 1.0];
const COMMAND_PROBE: [f64; 4] = [1e-2, 1.0, 1e-7, 1e-5];
const HELD_PROBE: f64 = 1e-7;

/// The linearised loop of one configuration. State order: x (N), v (N), p (N).
#[derive(Clone, Debug)]
pub struct LinearModel {
    /// Masses N.
    pub masses: usize,
    /// Where the controller runs.
    pub timing: Timing,
    /// Controller period T (s).
    pub period: f64,
    /// RK4 substeps per period.
    pub substeps: usize,
    /// Computation delay in periods.
    pub delay: usize,
    /// Jacobian of the derivative RK4 integrates (3N x 3N): the whole analog loop, the
    /// plant under held volts (digital), or the plant with its analog force loop (mixed).
    pub a: Mat<f64>,
    /// Derivative per held volt (3N x N); zero under analog timing.
    pub b_held: Mat<f64>,
    /// Derivative per command field (3N x N each, [`COMMAND_KINDS`] order); zero under
    /// digital and mixed timing, where the derivative does not read the command.
    pub b_cmd: [Mat<f64>; 4],
    /// Sampled controller volts per state (N x 3N): drive (digital) or reference (mixed).
    pub c_volts: Mat<f64>,
    /// Sampled controller volts per command field (N x N each).
    pub d_volts: [Mat<f64>; 4],
    /// Sampled controller volts per state 1, 2 and 3 samples ago (N x 3N each): the
    /// memory of the polynomial predictor; zero for the others.
    pub c_past: [Mat<f64>; HISTORY],
    /// Sampled controller volts per command field at the window's start and end, the
    /// feedforward's look-ahead (N x N each).
    pub d_window: [[Mat<f64>; 4]; 2],
    /// The window `(s1, s2)` (s after a sample) where a sample's output acts.
    pub window: (f64, f64),
    /// Force-loop periods per controller period (digital; 1 = no inner loop).
    pub force_loop_multiple: usize,
    /// Inner force-loop drive per state (N x 3N): `-CF F` through the load cell's gain.
    pub inner_feedback: Mat<f64>,
    /// Masses the command is built with, `f_cmd = -m ag` (kg): the controller's assumption.
    pub command_masses: Vec<f64>,
    /// Piston areas A (m^2): `F = A p`.
    pub areas: Vec<f64>,
    /// The specimen's `M^-1 K`, `M^-1 C` and `M^-1` (N x N each), initial stiffness.
    pub m_inv_k: Mat<f64>,
    /// See [`Self::m_inv_k`].
    pub m_inv_c: Mat<f64>,
    /// See [`Self::m_inv_k`].
    pub m_inv: Mat<f64>,
    /// Undamped natural frequencies of the specimen (rad/s), ascending.
    pub natural_frequencies: Vec<f64>,
    /// The core's power-iteration estimate of the fastest eigenvalue (1/s).
    pub core_fastest_eigenvalue: f64,
}

/// A command at rest that claims an expected response, so a precorrected controller can be
/// built for probing.
#[derive(Clone, Copy)]
struct Rest;

impl<const N: usize> Command<N> for Rest {
    fn sample(&self, _t: f64) -> CommandSample<N> {
        CommandSample::ZERO
    }
    fn has_expected_response(&self) -> bool {
        true
    }
}

impl LinearModel {
    /// Linearise `cfg` around rest.
    pub fn build(cfg: &LabConfig) -> Result<Self, LabError> {
        Self::build_with(cfg, &|_| {})
    }

    /// Linearise `cfg` around rest with each controller changed by `adjust` first (to put
    /// the adaptive predictor anywhere in its box).
    pub fn build_with(
        cfg: &LabConfig,
        adjust: &(dyn Fn(&mut eft_core::Controller) + Sync),
    ) -> Result<Self, LabError> {
        eft_lab::with_masses!(cfg.masses(), build_n(cfg, adjust))
    }

    /// State size 3N.
    pub fn states(&self) -> usize {
        3 * self.masses
    }

    /// Index of the pressure of actuator `i` in the state.
    pub fn pressure_index(&self, i: usize) -> usize {
        2 * self.masses + i
    }
}

fn block<const N: usize>(s: &mut PlantState<N>, b: usize) -> &mut [f64; N] {
    match b {
        0 => &mut s.x,
        1 => &mut s.v,
        _ => &mut s.p,
    }
}

fn cmd_field<const N: usize>(c: &mut CommandSample<N>, k: usize) -> &mut [f64; N] {
    match k {
        0 => &mut c.force,
        1 => &mut c.force_rate,
        2 => &mut c.velocity,
        _ => &mut c.acceleration,
    }
}

fn flatten<const N: usize>(s: &PlantState<N>) -> impl Iterator<Item = f64> + '_ {
    s.x.iter().chain(s.v.iter()).chain(s.p.iter()).copied()
}

/// Central difference of a vector function into column `col` of `out`.
fn difference_into(out: &mut Mat<f64>, col: usize, plus: &[f64], minus: &[f64], h: f64) {
    for (r, (p, m)) in plus.iter().zip(minus).enumerate() {
        out[(r, col)] = (p - m) / (2.0 * h);
    }
}

fn build_n<const N: usize>(
    cfg: &LabConfig,
    adjust: &(dyn Fn(&mut eft_core::Controller) + Sync),
) -> Result<LinearModel, LabError> {
    let mut setup = eft_lab::setup::Setup::<N>::without_record(cfg)?;
    let command_masses = setup.command_masses;
    let config = &mut setup.config;
    // The initial-stiffness structure: hysteretic stories linearised at rest.
    for story in config.plant.structure.stories.iter_mut() {
        story.law = StoryLaw::Linear;
    }
    // RK4 and a fine substep only so that set-up accepts every configuration: the
    // derivative and the controller do not depend on either, and the analysis reports
    // the real substep's stability itself.
    config.integrator = Integrator::Rk4;
    let clock = config.clock;
    config.clock.substeps = clock.substeps.max(1).saturating_mul(1 << 16);
    // RK4 only (set above), so no propagator storage.
    let mut sim = setup.simulation_with::<eft_core::RungeKuttaOnly, _>(Rest)?;
    let config = &setup.config;
    for i in 0..N {
        if let Some(c) = sim.controller_mut(i) {
            adjust(c);
        }
    }
    let n = 3 * N;
    let zero_cmd = CommandSample::<N>::ZERO;
    let zero_held = [0.0; N];
    let zero_window = [zero_cmd; 2];
    let rest = PlantState::<N>::ZERO;
    let mut a = Mat::zeros(n, n);
    let mut c_volts = Mat::zeros(N, n);
    let mut c_past: [Mat<f64>; HISTORY] = std::array::from_fn(|_| Mat::zeros(N, n));
    let mut inner_feedback = Mat::zeros(N, n);
    for b in 0..3 {
        let h = STATE_PROBE[b];
        for j in 0..N {
            let (mut sp, mut sm) = (PlantState::<N>::ZERO, PlantState::<N>::ZERO);
            block(&mut sp, b)[j] = h;
            block(&mut sm, b)[j] = -h;
            let (dp, dm) = (
                sim.derivative(&sp, &zero_held, &zero_cmd),
                sim.derivative(&sm, &zero_held, &zero_cmd),
            );
            let col = b * N + j;
            let (fp, fm): (Vec<f64>, Vec<f64>) = (flatten(&dp).collect(), flatten(&dm).collect());
            difference_into(&mut a, col, &fp, &fm, h);
            let (vp, vm) = (
                sim.sampled_volts(&[], &sp, &zero_cmd, &zero_window),
                sim.sampled_volts(&[], &sm, &zero_cmd, &zero_window),
            );
            difference_into(&mut c_volts, col, &vp, &vm, h);
            // The same probe `lag` samples before a sample at rest.
            for (lag, c) in c_past.iter_mut().enumerate() {
                let history = |probe: PlantState<N>| {
                    let mut past = [PlantState::<N>::ZERO; HISTORY];
                    past[HISTORY - 1 - lag] = probe;
                    past
                };
                let (vp, vm) = (
                    sim.sampled_volts(&history(sp), &rest, &zero_cmd, &zero_window),
                    sim.sampled_volts(&history(sm), &rest, &zero_cmd, &zero_window),
                );
                difference_into(c, col, &vp, &vm, h);
            }
            let zero_ref = [0.0; N];
            let (ip, im) = (
                sim.inner_loop_volts(&sp, &zero_ref),
                sim.inner_loop_volts(&sm, &zero_ref),
            );
            difference_into(&mut inner_feedback, col, &ip, &im, h);
        }
    }
    let mut b_held = Mat::zeros(n, N);
    for j in 0..N {
        let (mut hp, mut hm) = (zero_held, zero_held);
        hp[j] = HELD_PROBE;
        hm[j] = -HELD_PROBE;
        let rest = PlantState::<N>::ZERO;
        let (fp, fm): (Vec<f64>, Vec<f64>) = (
            flatten(&sim.derivative(&rest, &hp, &zero_cmd)).collect(),
            flatten(&sim.derivative(&rest, &hm, &zero_cmd)).collect(),
        );
        difference_into(&mut b_held, j, &fp, &fm, HELD_PROBE);
    }
    let mut b_cmd: [Mat<f64>; 4] = std::array::from_fn(|_| Mat::zeros(n, N));
    let mut d_volts: [Mat<f64>; 4] = std::array::from_fn(|_| Mat::zeros(N, N));
    let mut d_window: [[Mat<f64>; 4]; 2] =
        std::array::from_fn(|_| std::array::from_fn(|_| Mat::zeros(N, N)));
    for k in 0..4 {
        let h = COMMAND_PROBE[k];
        for j in 0..N {
            let (mut cp, mut cm) = (zero_cmd, zero_cmd);
            cmd_field(&mut cp, k)[j] = h;
            cmd_field(&mut cm, k)[j] = -h;
            let (fp, fm): (Vec<f64>, Vec<f64>) = (
                flatten(&sim.derivative(&rest, &zero_held, &cp)).collect(),
                flatten(&sim.derivative(&rest, &zero_held, &cm)).collect(),
            );
            difference_into(&mut b_cmd[k], j, &fp, &fm, h);
            let (vp, vm) = (
                sim.sampled_volts(&[], &rest, &cp, &zero_window),
                sim.sampled_volts(&[], &rest, &cm, &zero_window),
            );
            difference_into(&mut d_volts[k], j, &vp, &vm, h);
            for (end, d) in d_window.iter_mut().enumerate() {
                let (mut wp, mut wm) = (zero_window, zero_window);
                wp[end] = cp;
                wm[end] = cm;
                let (vp, vm) = (
                    sim.sampled_volts(&[], &rest, &zero_cmd, &wp),
                    sim.sampled_volts(&[], &rest, &zero_cmd, &wm),
                );
                difference_into(&mut d[k], j, &vp, &vm, h);
            }
        }
    }
    let (m_inv_k, m_inv_c, m_inv) = structure_matrices(&config.plant.structure);
    let mut natural_frequencies = config.plant.structure.natural_frequencies().to_vec();
    natural_frequencies.sort_by(f64::total_cmp);
    Ok(LinearModel {
        masses: N,
        timing: clock.timing,
        period: 1.0 / clock.rate,
        substeps: clock.substeps,
        delay: clock.delay,
        a,
        b_held,
        b_cmd,
        c_volts,
        d_volts,
        c_past,
        d_window,
        window: sim.window(),
        force_loop_multiple: sim.force_loop_multiple(),
        inner_feedback,
        command_masses: command_masses.to_vec(),
        areas: config.plant.actuators.iter().map(|a| a.area).collect(),
        m_inv_k,
        m_inv_c,
        m_inv,
        natural_frequencies,
        core_fastest_eigenvalue: sim.fastest_eigenvalue(),
    })
}

/// `M^-1 K`, `M^-1 C`, `M^-1` of a linear structure, from its own acceleration law
/// (`a = M^-1 (f - K x - C v)`) probed with unit vectors: exact, as the law is linear.
fn structure_matrices<const N: usize>(s: &Structure<N>) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let (mut k, mut c, mut m) = (Mat::zeros(N, N), Mat::zeros(N, N), Mat::zeros(N, N));
    let zero = [0.0; N];
    for j in 0..N {
        let mut unit = zero;
        unit[j] = 1.0;
        let (mut acc, mut dz) = (zero, zero);
        s.accelerations(&unit, &zero, &zero, &zero, &mut acc, &mut dz);
        for i in 0..N {
            k[(i, j)] = -acc[i];
        }
        s.accelerations(&zero, &unit, &zero, &zero, &mut acc, &mut dz);
        for i in 0..N {
            c[(i, j)] = -acc[i];
        }
        s.accelerations(&zero, &zero, &zero, &unit, &mut acc, &mut dz);
        for i in 0..N {
            m[(i, j)] = acc[i];
        }
    }
    (k, c, m)
}
