//! Digital compensation: where the output of a sampled controller acts (its lead), the
//! look-ahead feedforward on the known command, and the velocity predictors that carry
//! the measured velocity across the hold and delay.
//!
//! A sample taken at `t` is held and acts over the window `[t + s1, t + s2]`, with
//! `s1 = d T` and `s2 = (d + 1) T` (`d` periods of computation delay, period `T`). The
//! correction must cancel `kh v` over that window, so every predictor aims at the mean
//! velocity over it, `(x(t + s2) - x(t + s1)) / T`. The derivations are in
//! `docs/compensation.md`.

use crate::math::{exp, powi, sqrt};
use crate::sim::{Clock, Timing};

/// How the controller carries the measured velocity across its lead.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Prediction {
    /// Order 0: the measured velocity as it is.
    #[default]
    None,
    /// Order 1: `v + tau a`, with the accelerometer.
    First,
    /// Order 2: `v + tau a + w j`, the jerk `j = (f' - k v - c a) / m` from the
    /// controller's model of the structure and the known command rate.
    Second,
    /// The controller's model of the structure propagated exactly over the window from the
    /// measured state under the known command.
    Model,
    /// Third-order polynomial extrapolation of the last four velocity samples (after
    /// Horiuchi et al. 1999; no model, no accelerometer).
    Polynomial,
    /// Order 2 with its three coefficients fitted online by recursive least squares to the
    /// velocity the LVDT later shows (after the adaptive time-series compensator of Chae,
    /// Kazemibidokhti and Ricles 2013): tracks an unknown stiffness, mass or delay.
    Adaptive,
}

impl Prediction {
    /// The best measured choice for every timing (docs/compensation.md).
    pub const BEST: Prediction = Prediction::Model;

    /// Whether it needs the controller's model of the structure.
    pub const fn needs_model(self) -> bool {
        matches!(
            self,
            Prediction::Second | Prediction::Model | Prediction::Adaptive
        )
    }
}

/// Where a controller sample acts: set from the clock by [`Lead::of`], the one place every
/// path (simulation, controller alone, analysis) takes it from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lead {
    /// The timing of the loop the controller runs in.
    pub timing: Timing,
    /// Controller period T (s).
    pub period: f64,
    /// Computation delay d (controller periods).
    pub delay: usize,
    /// Force-loop periods per controller period (digital; 1: the force loop is part of the
    /// controller's computation and delayed with it).
    pub force_loop_multiple: usize,
    /// Delay of the velocity channel (s): the measured velocity is this much older.
    pub velocity_delay: f64,
}

impl Lead {
    /// No lead: an analog controller acting at once.
    pub const ANALOG: Lead = Lead {
        timing: Timing::Analog,
        period: 0.0,
        delay: 0,
        force_loop_multiple: 1,
        velocity_delay: 0.0,
    };

    /// The lead of a controller on `clock` whose velocity channel lags by
    /// `velocity_delay_periods` samples.
    pub fn of(clock: &Clock, velocity_delay_periods: usize) -> Lead {
        let period = 1.0 / clock.rate;
        match clock.timing {
            Timing::Analog => Lead::ANALOG,
            timing => Lead {
                timing,
                period,
                delay: clock.delay,
                force_loop_multiple: clock.force_loop_multiple.max(1),
                velocity_delay: velocity_delay_periods as f64 * period,
            },
        }
    }

    /// The window `(s1, s2)` (s after the sample) over which the held output acts:
    /// `(d T, (d + 1) T)`, or `(0, 0)` in analog timing.
    pub fn window(&self) -> (f64, f64) {
        match self.timing {
            Timing::Analog => (0.0, 0.0),
            _ => (
                self.delay as f64 * self.period,
                (self.delay + 1) as f64 * self.period,
            ),
        }
    }

    /// The velocity's window, measured from the instant the velocity reading describes.
    fn velocity_window(&self) -> (f64, f64) {
        let (s1, s2) = self.window();
        match self.timing {
            Timing::Analog => (0.0, 0.0),
            _ => (s1 + self.velocity_delay, s2 + self.velocity_delay),
        }
    }

    /// Visit the quadrature cells of the window as `(start, width, weight)`, the start
    /// measured from the window's: [`NODES`] cells per force-loop period, each weighted by how much of a velocity error
    /// at that instant still shows in the force at the window's end, for a force loop with
    /// pole `a`. The delayed digital loop does not react within the window (weight 1); an
    /// analog one forgets at `exp(-a (T - s))`; an inner loop at M times the rate by
    /// `(1 - a T / M)` per inner period.
    fn window_nodes(&self, a: f64, mut visit: impl FnMut(f64, f64, f64)) {
        let m = match self.timing {
            Timing::Digital => self.force_loop_multiple.max(1),
            _ => 1,
        };
        let t = self.period;
        let h = t / (NODES * m) as f64;
        for j in 0..NODES * m {
            let s = (j as f64 + 0.5) * h;
            let weight = match self.timing {
                Timing::Analog => 1.0,
                Timing::Mixed => exp(-a * (t - s)),
                Timing::Digital if m > 1 => {
                    powi(1.0 - a * t / m as f64, (m - 1 - j / NODES) as i32)
                }
                Timing::Digital => 1.0,
            };
            visit(s - 0.5 * h, h, weight);
        }
    }

    /// Weighted means of `s` and `s^2` over the window (from its start), see
    /// [`Lead::window_nodes`].
    fn window_moments(&self, a: f64) -> (f64, f64) {
        let (mut w0, mut w1, mut w2) = (0.0, 0.0, 0.0);
        // Each cell's own integrals of s and s^2, so a uniform or stepped weight is exact.
        self.window_nodes(a, |start, h, w| {
            let s = start + 0.5 * h;
            w0 += w * h;
            w1 += w * h * s;
            w2 += w * h * (s * s + h * h / 12.0);
        });
        if w0 > 0.0 {
            (w1 / w0, w2 / w0)
        } else {
            (0.0, 0.0)
        }
    }

    /// Whether the force loop around the held reference is closed outside the delayed
    /// computation (mixed timing, or a faster inner force loop), so the feedforward leads
    /// the whole command and not only its rate.
    fn inner_force_loop(&self) -> bool {
        match self.timing {
            Timing::Analog => false,
            Timing::Mixed => true,
            Timing::Digital => self.force_loop_multiple > 1,
        }
    }

    /// `1 - rho`, where `rho` is the decay of a force error over one controller period of
    /// the loop with pole `a`: `a T` when the force loop is sampled with the command, `1 -
    /// (1 - a T / M)^M` for an inner loop at M times the rate, `1 - exp(-a T)` when analog.
    fn force_loop_gain(&self, a: f64) -> f64 {
        let t = self.period;
        match self.timing {
            Timing::Analog => 1.0,
            Timing::Mixed => 1.0 - exp(-a * t),
            Timing::Digital if self.force_loop_multiple > 1 => {
                let m = self.force_loop_multiple;
                1.0 - powi(1.0 - a * t / m as f64, m as i32)
            }
            Timing::Digital => a * t,
        }
    }
}

/// The hold ripple (kg): the force's window mean above its ends per unit acceleration.
///
/// With `x''` steady over the window the correction holds `v` at the window's weighted
/// centroid `c`, so the force departs from its ends as `d' = kh x'' (c - s) - loop(d)`,
/// where the loop is none (digital), `a d` (analog inner loop) or `a d` held from the
/// last inner sample (an inner loop at M times the rate). Integrated cell by cell.
fn hold_ripple(lead: &Lead, a: f64, kh: f64) -> f64 {
    let (c, _) = lead.window_moments(a);
    let t = lead.period;
    if t <= 0.0 {
        return 0.0;
    }
    let m = match lead.timing {
        Timing::Digital => lead.force_loop_multiple.max(1),
        _ => 1,
    };
    let cells_per_tick = NODES;
    let (mut d, mut tick, mut area) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut j = 0usize;
    lead.window_nodes(a, |start, h, _| {
        if m > 1 && j % cells_per_tick == 0 {
            tick = d;
        }
        j += 1;
        let source = kh * (c - (start + 0.5 * h));
        let next = match lead.timing {
            Timing::Mixed => {
                let decay = exp(-a * h);
                d * decay + source * (1.0 - decay) / a
            }
            Timing::Digital if m > 1 => d + (source - a * tick) * h,
            _ => d + source * h,
        };
        area += 0.5 * (d + next) * h;
        d = next;
    });
    area / t
}

/// Quadrature nodes per force-loop period of the window.
const NODES: usize = 64;

/// The feedforward on the command, from its known values: how the command volts of one
/// sample are formed (see `docs/compensation.md`, "Feedforward").
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Feedforward {
    /// Off (`u = f`); analog: `u = f + f' / a`; sampled: `u = f_ref + (f2 - f1) / g`.
    kind: FeedforwardKind,
    /// `1 / a` (analog) or `1 / g` on the window increment (sampled).
    gain: f64,
    /// Hold ripple (kg): a held correction cannot follow `kh v` within the window, which
    /// adds `ripple x''` to the force's window mean; the command is lowered by it.
    ripple: f64,
    /// The window `(s1, s2)`.
    window: (f64, f64),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FeedforwardKind {
    Off,
    Analog,
    /// The force loop is delayed with the command: reference at the sample.
    RateOnly,
    /// An undelayed force loop around the held reference: reference at the window start.
    WholeCommand,
}

impl Feedforward {
    pub(crate) fn new(on: bool, lead: &Lead, loop_pole: f64, kh: f64) -> Self {
        let kind = match (on, lead.timing) {
            (false, _) => FeedforwardKind::Off,
            (true, Timing::Analog) => FeedforwardKind::Analog,
            (true, _) if lead.inner_force_loop() => FeedforwardKind::WholeCommand,
            (true, _) => FeedforwardKind::RateOnly,
        };
        let gain = match kind {
            FeedforwardKind::Off => 0.0,
            FeedforwardKind::Analog => 1.0 / loop_pole,
            _ => 1.0 / lead.force_loop_gain(loop_pole),
        };
        let ripple = match kind {
            FeedforwardKind::Off | FeedforwardKind::Analog => 0.0,
            _ => {
                // The correction holds the weighted window mean of v; with v linear over
                // the window the force runs `kh x'' (c s - s^2 / 2)` above its ends, whose
                // plain mean the structure feels.
                hold_ripple(lead, loop_pole, kh)
            }
        };
        Feedforward {
            kind,
            gain,
            ripple,
            window: lead.window(),
        }
    }

    /// The force the command volts stand for: `f` itself or `f` led through the loop's
    /// inverse, from the command now (`f`, `rate`) and at the window ends (`window`).
    /// `acc` and `jerk`: the measured acceleration and the model's jerk, which carry the
    /// acceleration of the hold ripple to the window's ends. `slow`: how much slower the
    /// loop is than its linear pole (`1 / sqrt(1 - sgn(alpha) p / ps)` for nonlinear
    /// flow), on the terms that move the force.
    #[inline]
    pub(crate) fn force(
        &self,
        f: f64,
        rate: f64,
        window: [f64; 2],
        acc: f64,
        jerk: f64,
        slow: f64,
    ) -> f64 {
        let gain = self.gain * slow;
        let r = self.ripple;
        let (s1, s2) = self.window;
        let f1 = window[0] - r * (acc + s1 * jerk);
        let f2 = window[1] - r * (acc + s2 * jerk);
        match self.kind {
            FeedforwardKind::Off => f,
            FeedforwardKind::Analog => f + gain * rate,
            FeedforwardKind::RateOnly => f - r * acc + gain * (f2 - f1),
            FeedforwardKind::WholeCommand => f1 + gain * (f2 - f1),
        }
    }
}

/// The controller's model of the structure as seen from one mass: `m x'' + c x' + k x` with
/// the diagonal terms of the assumed structure (exact for one mass; for several, the
/// neighbours' forces are held at their measured values over the lead).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MassModel {
    /// Mass (kg); 0 = no model.
    pub mass: f64,
    /// Stiffness (N/m).
    pub stiffness: f64,
    /// Damping (N s/m).
    pub damping: f64,
}

impl MassModel {
    /// The model of mass `i` of `structure`: its own mass and the diagonal entries of the
    /// stiffness and damping matrices (stories below and above, Rayleigh included).
    pub fn of<const N: usize>(structure: &crate::structure::Structure<N>, i: usize) -> Self {
        let (Some(&mass), Some(below)) = (structure.mass.get(i), structure.stories.get(i)) else {
            return MassModel::default();
        };
        let above = structure.stories.get(i + 1);
        let stiffness = below.stiffness + above.map_or(0.0, |s| s.stiffness);
        let dashpots = below.damping + above.map_or(0.0, |s| s.damping);
        let r = &structure.rayleigh;
        MassModel {
            mass,
            stiffness,
            damping: dashpots + r.mass_coeff * mass + r.stiffness_coeff * stiffness,
        }
    }
}

/// Coefficients of a velocity prediction linear in the measured velocity, acceleration
/// and command rate: `v_hat = cv v + ca a + cf f'`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Linear3 {
    pub(crate) cv: f64,
    pub(crate) ca: f64,
    pub(crate) cf: f64,
}

impl Linear3 {
    const IDENTITY: Linear3 = Linear3 {
        cv: 1.0,
        ca: 0.0,
        cf: 0.0,
    };

    #[inline]
    fn apply(&self, v: f64, a: f64, rate: f64) -> f64 {
        self.cv * v + self.ca * a + self.cf * rate
    }

    /// This prediction applied to the velocity `first` gives (a and the rate unchanged).
    fn after(&self, first: &Linear3) -> Linear3 {
        Linear3 {
            cv: self.cv * first.cv,
            ca: self.cv * first.ca + self.ca,
            cf: self.cv * first.cf + self.cf,
        }
    }
}

/// The velocity now from a reading `delay` old and the accelerometer now:
/// `v + delay a - delay^2 / 2 j` (the jerk term from the model, for order 2 and the model).
fn catch_up(kind: Prediction, delay: f64, model: &MassModel) -> Linear3 {
    if delay <= 0.0 {
        return Linear3::IDENTITY;
    }
    let half = 0.5 * delay * delay;
    match kind {
        Prediction::Second | Prediction::Model | Prediction::Adaptive if model.mass > 0.0 => {
            let (m, k, c) = (model.mass, model.stiffness, model.damping);
            Linear3 {
                cv: 1.0 + half * k / m,
                ca: delay + half * c / m,
                cf: -half / m,
            }
        }
        _ => Linear3 {
            cv: 1.0,
            ca: delay,
            cf: 0.0,
        },
    }
}

/// Order 0, 1, 2 or the exact model over the velocity window of `lead`.
fn linear_coefficients(kind: Prediction, lead: &Lead, model: &MassModel, a: f64) -> Linear3 {
    let (_, s2) = lead.velocity_window();
    if s2 <= 0.0 {
        return Linear3::IDENTITY;
    }
    let (tau, w) = taylor_weights(lead, a);
    match kind {
        Prediction::None | Prediction::Polynomial => Linear3::IDENTITY,
        Prediction::First => Linear3 {
            cv: 1.0,
            ca: tau,
            cf: 0.0,
        },
        Prediction::Second | Prediction::Adaptive => {
            let (m, k, c) = (model.mass, model.stiffness, model.damping);
            Linear3 {
                cv: 1.0 - w * k / m,
                ca: tau - w * c / m,
                cf: w / m,
            }
        }
        Prediction::Model => model_coefficients(model, lead, a),
    }
}

/// The weighted window means of `s` and `s^2 / 2` from the velocity's instant: the Taylor
/// weights `tau` and `w` of the acceleration and the jerk.
fn taylor_weights(lead: &Lead, a: f64) -> (f64, f64) {
    let (s1, _) = lead.velocity_window();
    let (m1, m2) = lead.window_moments(a);
    (s1 + m1, 0.5 * (s1 * s1 + 2.0 * s1 * m1 + m2))
}

/// The exact weighted window-mean velocity of `m y'' + c y' + k y = F0 + F1 s` from
/// `y(0) = 0`, `y'(0) = v`, `y''(0) = a` (so `F0 = m a + c v`), by fine RK4 of the three
/// basis solutions, one step per window node: a set-up cost, not a step cost.
fn model_coefficients(model: &MassModel, lead: &Lead, a: f64) -> Linear3 {
    let (m, k, c) = (model.mass, model.stiffness, model.damping);
    let (s1, _) = lead.velocity_window();
    // Steps up to the window fine enough that RK4's error is far below rounding.
    let rate = sqrt(k / m) + c / m;
    let h_max = (0.002 / rate.max(1e-9)).min(lead.period / NODES as f64);
    let n1 = {
        let n = s1 / h_max;
        if n.is_finite() {
            (n as usize).min(1 << 20) + 1
        } else {
            1
        }
    };
    // Basis: (v, a, F1) = e1, e2, e3.
    let basis = [(1.0, c, 0.0), (0.0, m, 0.0), (0.0, 0.0, 1.0)];
    let mut out = [0.0; 3];
    for (o, &(v0, f0, f1)) in out.iter_mut().zip(basis.iter()) {
        let accel = |s: f64, y: f64, v: f64| (f0 + f1 * s - k * y - c * v) / m;
        let rk4 = |state: (f64, f64), s: f64, h: f64| {
            let (y, v) = state;
            let (k1y, k1v) = (v, accel(s, y, v));
            let (k2y, k2v) = (
                v + 0.5 * h * k1v,
                accel(s + 0.5 * h, y + 0.5 * h * k1y, v + 0.5 * h * k1v),
            );
            let (k3y, k3v) = (
                v + 0.5 * h * k2v,
                accel(s + 0.5 * h, y + 0.5 * h * k2y, v + 0.5 * h * k2v),
            );
            let (k4y, k4v) = (v + h * k3v, accel(s + h, y + h * k3y, v + h * k3v));
            (
                y + h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y),
                v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
            )
        };
        let mut state = (0.0_f64, v0);
        let h = s1 / n1 as f64;
        for j in 0..n1 {
            state = rk4(state, j as f64 * h, h);
        }
        // Across the window cell by cell: each cell's displacement step, weighted.
        let (mut num, mut den) = (0.0, 0.0);
        lead.window_nodes(a, |start, width, w| {
            let next = rk4(state, s1 + start, width);
            num += w * (next.0 - state.0);
            den += w * width;
            state = next;
        });
        *o = if den > 0.0 { num / den } else { v0 };
    }
    Linear3 {
        cv: out[0],
        ca: out[1],
        cf: out[2],
    }
}

/// Weights on `v_k, v_{k-1}, v_{k-2}, v_{k-3}` of the weighted window mean of the cubic
/// through them (Lagrange; two-point Gauss quadrature in each cell, exact for the cubic).
fn polynomial_weights(lead: &Lead, a: f64) -> [f64; 4] {
    let (s1, s2) = lead.velocity_window();
    if s2 <= 0.0 || lead.period <= 0.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let t = lead.period;
    let nodes = [0.0, -1.0, -2.0, -3.0];
    let lagrange = |j: usize, u: f64| {
        let mut p = 1.0;
        for (m, &um) in nodes.iter().enumerate() {
            if m != j {
                p *= (u - um) / (nodes[j] - um);
            }
        }
        p
    };
    let mut w = [0.0; 4];
    let mut total = 0.0;
    lead.window_nodes(a, |start, h, weight| {
        let mid = (s1 + start + 0.5 * h) / t;
        let g = 0.5 * h / t / sqrt(3.0);
        for (j, wj) in w.iter_mut().enumerate() {
            *wj += weight * 0.5 * (lagrange(j, mid - g) + lagrange(j, mid + g));
        }
        total += weight;
    });
    if total > 0.0 {
        for wj in w.iter_mut() {
            *wj /= total;
        }
    }
    w
}

/// Longest history the adaptive predictor keeps: the delay buffer plus the window.
const HISTORY: usize = crate::sensors::DELAY_CAPACITY + 2;

/// Forgetting factor of the adaptive fit: a memory of about 1 / (1 - lambda) = 2000
/// samples, half a second at 4096 Hz.
const FORGET: f64 = 0.9995;

/// The state of a stateful predictor: past velocities (polynomial) and the recursive
/// least-squares fit (adaptive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Predictor {
    kind: Prediction,
    /// `v_hat = cv v + ca a + cf f'` (orders 0-2, model; the adaptive fit's start).
    linear: Linear3,
    /// Polynomial weights on the last four velocities.
    poly: [f64; 4],
    /// Last four velocities, newest first.
    past: [f64; 4],
    /// Adaptive: coefficients on the scaled regressors `(v, tau a, w f' / m)`.
    theta: [f64; 3],
    /// Its start, and the box `[lo, hi]` it stays within, so a fit fed bad data cannot
    /// move the loop far from the model's prediction nor over-correct it.
    theta0: [f64; 3],
    theta_box: ([f64; 3], [f64; 3]),
    /// Inverse-information matrix of the fit.
    cov: [[f64; 3]; 3],
    /// Regressor scales `(1, tau, w / m)`.
    scale: [f64; 3],
    /// Regressors of the last samples, indexed by sample count modulo `HISTORY`.
    regressors: [[f64; 3]; HISTORY],
    /// Samples taken, the LVDT reading of the last one, and the samples from a
    /// prediction to the end of its window (`d + 1`).
    samples: u64,
    last_x: f64,
    last_v: f64,
    /// How far the window's weighted centroid lies past its middle, in periods: the
    /// weighted mean velocity is the plain one plus this times the velocity's change.
    centroid_shift: f64,
    horizon: u64,
    /// `1 / T`.
    inv_period: f64,
}

impl Predictor {
    /// `a`: the controller's force-loop pole, which weighs the window.
    pub(crate) fn new(kind: Prediction, lead: &Lead, model: &MassModel, a: f64, kh: f64) -> Self {
        let mut linear = match kind {
            // A delayed velocity channel: bring the reading up to the sample with the
            // (undelayed) accelerometer, then predict across the window from there.
            Prediction::First | Prediction::Second | Prediction::Model | Prediction::Adaptive => {
                let fresh = Lead {
                    velocity_delay: 0.0,
                    ..*lead
                };
                linear_coefficients(kind, &fresh, model, a).after(&catch_up(
                    kind,
                    lead.velocity_delay,
                    model,
                ))
            }
            _ => linear_coefficients(kind, lead, model, a),
        };
        if model.mass > 0.0 {
            // The accelerometer is read where the hold ripple is zero, at the window's
            // ends; the structure moves with the window mean, higher by ripple / m.
            linear.ca *= 1.0 + hold_ripple(lead, a, kh) / model.mass;
        }
        let (tau, w) = taylor_weights(lead, a);
        let scale = if model.mass > 0.0 {
            [1.0, tau, w / model.mass]
        } else {
            [1.0, tau, 0.0]
        };
        let unscale = |c: f64, s: f64| if s != 0.0 { c / s } else { 0.0 };
        let theta0 = [
            linear.cv,
            unscale(linear.ca, scale[1]),
            unscale(linear.cf, scale[2]),
        ];
        Predictor {
            kind,
            linear,
            poly: polynomial_weights(lead, a),
            past: [0.0; 4],
            theta: theta0,
            theta0,
            theta_box: adaptive_box(theta0, model, a, kh),
            cov: diagonal(COV_START),
            scale,
            regressors: [[0.0; 3]; HISTORY],
            samples: 0,
            last_x: 0.0,
            last_v: 0.0,
            centroid_shift: if lead.period > 0.0 {
                lead.window_moments(a).0 / lead.period - 0.5
            } else {
                0.0
            },
            horizon: lead.delay as u64 + 1,
            inv_period: if lead.period > 0.0 {
                1.0 / lead.period
            } else {
                0.0
            },
        }
    }

    /// The velocity the correction acts on, from one sample of measurements; advances the
    /// state of the stateful predictors.
    #[inline]
    pub(crate) fn predict(&mut self, v: f64, a: f64, x: f64, rate: f64) -> f64 {
        match self.kind {
            Prediction::None | Prediction::First | Prediction::Second | Prediction::Model => {
                self.linear.apply(v, a, rate)
            }
            Prediction::Polynomial => {
                // Before the start the samples are at rest (zero).
                self.past = [v, self.past[0], self.past[1], self.past[2]];
                let p = &self.poly;
                p[0] * self.past[0]
                    + p[1] * self.past[1]
                    + p[2] * self.past[2]
                    + p[3] * self.past[3]
            }
            Prediction::Adaptive => self.adapt(v, a, x, rate),
        }
    }

    /// Recursive least squares: the prediction made `d + 1` samples ago is compared with
    /// the mean velocity the LVDT shows over its window, then the fit predicts this one.
    fn adapt(&mut self, v: f64, a: f64, x: f64, rate: f64) -> f64 {
        let k = self.samples;
        if k >= self.horizon {
            let old = self.regressors[((k - self.horizon) % HISTORY as u64) as usize];
            let target =
                (x - self.last_x) * self.inv_period + self.centroid_shift * (v - self.last_v);
            self.update_fit(&old, target);
        }
        let phi = [v * self.scale[0], a * self.scale[1], rate * self.scale[2]];
        self.regressors[(k % HISTORY as u64) as usize] = phi;
        self.samples = k + 1;
        self.last_x = x;
        self.last_v = v;
        self.theta[0] * phi[0] + self.theta[1] * phi[1] + self.theta[2] * phi[2]
    }

    fn update_fit(&mut self, phi: &[f64; 3], target: f64) {
        let p = &self.cov;
        let mut pphi = [0.0; 3];
        for (r, row) in pphi.iter_mut().zip(p.iter()) {
            *r = row[0] * phi[0] + row[1] * phi[1] + row[2] * phi[2];
        }
        let denom = FORGET + phi[0] * pphi[0] + phi[1] * pphi[1] + phi[2] * pphi[2];
        let err =
            target - (self.theta[0] * phi[0] + self.theta[1] * phi[1] + self.theta[2] * phi[2]);
        if !(denom.is_finite() && denom > 0.0 && err.is_finite()) {
            return;
        }
        let (lo, hi) = self.theta_box;
        for j in 0..3 {
            let g = pphi[j] / denom;
            self.theta[j] = (self.theta[j] + g * err).clamp(lo[j], hi[j]);
        }
        let mut next = [[0.0; 3]; 3];
        for (i, row) in next.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = (p[i][j] - pphi[i] * pphi[j] / denom) / FORGET;
            }
        }
        // Forgetting without excitation inflates the covariance without bound (wind-up):
        // cap its trace, which caps the gain of the next burst of data.
        let trace = next[0][0] + next[1][1] + next[2][2];
        if trace > COV_CAP {
            let s = COV_CAP / trace;
            for row in next.iter_mut() {
                for cell in row.iter_mut() {
                    *cell *= s;
                }
            }
        }
        if next.iter().flatten().all(|c| c.is_finite()) {
            self.cov = next;
        }
    }

    /// Start again from the model's prediction, with no history.
    pub(crate) fn reset(&mut self) {
        self.past = [0.0; 4];
        self.theta = self.theta0;
        self.cov = diagonal(COV_START);
        self.regressors = [[0.0; 3]; HISTORY];
        self.samples = 0;
        self.last_x = 0.0;
        self.last_v = 0.0;
    }

    /// The adaptive fit's coefficients on `(v, tau a, w f' / m)` (1, 1, 1 = the order-2
    /// model with no mismatch).
    pub(crate) fn coefficients(&self) -> [f64; 3] {
        self.theta
    }

    /// The box the adaptive fit stays in.
    pub(crate) fn coefficient_box(&self) -> ([f64; 3], [f64; 3]) {
        self.theta_box
    }

    /// Set the adaptive fit's coefficients (clamped to its box); for analysis.
    pub(crate) fn set_coefficients(&mut self, theta: [f64; 3]) {
        let (lo, hi) = self.theta_box;
        for j in 0..3 {
            self.theta[j] = theta[j].clamp(lo[j], hi[j]);
        }
    }
}

/// Starting covariance of the fit, in (m/s)^-2: the regressors are velocities.
const COV_START: f64 = 1.0;
/// Cap on the covariance's trace.
const COV_CAP: f64 = 1e3;
/// How far the adaptive coefficients on the acceleration and the command rate may move
/// from their start, relative to it.
const THETA_BOUND: f64 = 0.25;

/// The box of the adaptive fit. The coefficient on the velocity is the correction's own
/// gain: over-correcting by `(g - 1)` leaves a negative damping of about `(g - 1) kh / a`
/// (the force loop integrates the flow left over), so it may rise by at most half the
/// model's damping margin `c a / kh` and fall by half (under-correction stays stable).
/// The other two move the prediction's timing and the command's share by at most 50 %.
fn adaptive_box(theta0: [f64; 3], model: &MassModel, a: f64, kh: f64) -> ([f64; 3], [f64; 3]) {
    let margin = if kh > 0.0 && a > 0.0 {
        0.5 * model.damping * a / kh
    } else {
        0.0
    };
    let width = |t: f64| THETA_BOUND * t.abs().max(1.0);
    (
        [
            theta0[0] - 0.5 * theta0[0].abs(),
            theta0[1] - width(theta0[1]),
            theta0[2] - width(theta0[2]),
        ],
        [
            theta0[0] + margin,
            theta0[1] + width(theta0[1]),
            theta0[2] + width(theta0[2]),
        ],
    )
}

fn diagonal(d: f64) -> [[f64; 3]; 3] {
    [[d, 0.0, 0.0], [0.0, d, 0.0], [0.0, 0.0, d]]
}
