//! Cost of one controller period of the closed loop (4 RK4 substeps unless named; the
//! nonlinear-flow SDOF under `Integrator::Auto` takes the one merged substep
//! `Simulation::held_substeps` reports), of a
//! whole El Centro run, and allocations per step (divan's allocation profiler: must read 0).
//!
//! The per-period benchmarks drive the loop with the El Centro record (tiled, so a long
//! benchmark never runs past its end into a decaying, denormal-prone tail) through
//! `GroundMotion`, the command of a real test: `SineForce` would spend most of its time in
//! libm's sin and cos.

use eft_core::Choice;
use std::sync::OnceLock;

use divan::{AllocProfiler, Bencher, black_box};
use eft_core::{
    Actuator, Clock, Config, ControllerParams, Correction, FlowLaw, GroundMotion, Integrator,
    Limits, Plant, Record, SensorSet, Simulation, StoryLaw, Structure, Timing, Valve,
};

#[global_allocator]
static ALLOC: AllocProfiler = AllocProfiler::system();

fn main() {
    divan::main();
}

/// Controller rate of every benchmark (Hz).
const RATE: f64 = 4096.0;

/// `records/elcentro.csv` in m/s^2 (its second column is in g) and its interval (s).
fn elcentro() -> &'static (f64, Vec<f64>) {
    static RECORD: OnceLock<(f64, Vec<f64>)> = OnceLock::new();
    RECORD.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/records/elcentro.csv");
        let text = std::fs::read_to_string(path).expect("records/elcentro.csv");
        let mut t = Vec::new();
        let mut a = Vec::new();
        for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
            let mut cols = line.split(',');
            let mut next = || -> f64 { cols.next().unwrap().trim().parse().unwrap() };
            t.push(next());
            a.push(next() * eft_core::G);
        }
        (t[1] - t[0], a)
    })
}

/// The El Centro record repeated end to end (about 2.2 h of motion, 32 M periods).
fn tiled_elcentro() -> &'static [f64] {
    static TILED: OnceLock<Vec<f64>> = OnceLock::new();
    TILED.get_or_init(|| {
        let (_, a) = elcentro();
        let mut out = Vec::with_capacity(a.len() * 256);
        for _ in 0..256 {
            // Drop the closing sample so the copies join without a repeated point.
            out.extend_from_slice(&a[..a.len() - 1]);
        }
        out
    })
}

fn sdof(law: FlowLaw, corr: Correction, timing: Timing, integrator: Integrator) -> Config<1> {
    let mut c = Config::paper(Valve::gpm90(law), corr);
    c.clock.timing = timing;
    c.integrator = integrator;
    c.controllers[0].prediction = eft_core::Prediction::Model;
    c.controllers[0].feedforward = true;
    c.limits = [Limits::NONE];
    c
}

fn bench_steps<const N: usize>(b: Bencher, cfg: Config<N>) {
    let record = Record {
        dt: elcentro().0,
        samples: tiled_elcentro(),
    };
    let cmd = GroundMotion::new(record, cfg.plant.structure.mass).unwrap();
    let mut sim = Simulation::new(&cfg, cmd).unwrap();
    b.bench_local(|| black_box(sim.step().unwrap().force[0]));
}

/// One controller period (4 substeps) of the paper's SDOF, linear flow.
#[divan::bench(args = [Correction::None, Correction::Linear, Correction::Nonlinear])]
fn sdof_linear_flow_digital(b: Bencher, corr: Correction) {
    bench_steps(
        b,
        sdof(FlowLaw::Linear, corr, Timing::Digital, Integrator::Auto),
    );
}

/// One period with each velocity predictor (linear correction, look-ahead feedforward):
/// what the compensation costs on the step path, `None` the baseline of the same run.
#[divan::bench(args = eft_core::Prediction::ALL)]
fn sdof_predictor_digital(b: Bencher, prediction: eft_core::Prediction) {
    bench_steps(b, with_predictor(prediction));
}

/// The linear SDOF, digital, linear correction and feedforward, with `prediction`.
fn with_predictor(prediction: eft_core::Prediction) -> Config<1> {
    let mut cfg = sdof(
        FlowLaw::Linear,
        Correction::Linear,
        Timing::Digital,
        Integrator::Auto,
    );
    cfg.controllers[0].prediction = prediction;
    cfg
}

/// The controller alone, one `update` per sample, with each predictor: the cost a lab's
/// real-time loop pays per actuator.
#[divan::bench(args = eft_core::Prediction::ALL)]
fn controller_update(b: Bencher, prediction: eft_core::Prediction) {
    let mut ctrl = with_predictor(prediction).controller(0).unwrap();
    let mut k = 0u32;
    b.bench_local(|| {
        k = k.wrapping_add(1);
        let phase = f64::from(k % 4096) * 1e-3;
        let inp = eft_core::ControllerInput {
            force_cmd: 1e4 * phase,
            force_cmd_rate: 1e4,
            force: 1e4 * phase,
            displacement: 1e-3 * phase,
            velocity: 0.1 * phase,
            acceleration: 1.0 - phase,
            window_force_cmd: [1e4 * phase + 2.0, 1e4 * phase + 4.0],
            ..eft_core::ControllerInput::default()
        };
        black_box(ctrl.update(black_box(&inp)).drive_volts)
    });
}

/// The same with plain RK4 instead of the propagator.
#[divan::bench(args = [Correction::None, Correction::Linear])]
fn sdof_linear_flow_digital_rk4(b: Bencher, corr: Correction) {
    bench_steps(
        b,
        sdof(FlowLaw::Linear, corr, Timing::Digital, Integrator::Rk4),
    );
}

/// Nonlinear flow (RK4 proper): `Integrator::Auto` merges the period's four substeps into
/// one (`eft_core::integrate::merged_substeps`).
#[divan::bench(args = [Correction::None, Correction::Linear, Correction::Nonlinear])]
fn sdof_nonlinear_flow_digital(b: Bencher, corr: Correction) {
    bench_steps(
        b,
        sdof(FlowLaw::Nonlinear, corr, Timing::Digital, Integrator::Auto),
    );
}

/// The same with plain RK4 at the configured four substeps (`Integrator::Rk4` never merges
/// them): the step against the same floor without the merge.
#[divan::bench(args = [Correction::Nonlinear])]
fn sdof_nonlinear_flow_digital_rk4(b: Bencher, corr: Correction) {
    bench_steps(
        b,
        sdof(FlowLaw::Nonlinear, corr, Timing::Digital, Integrator::Rk4),
    );
}

/// Analog loop: the controller inside every RK4 stage.
#[divan::bench(args = [Correction::Linear, Correction::Nonlinear])]
fn sdof_nonlinear_flow_analog(b: Bencher, corr: Correction) {
    bench_steps(
        b,
        sdof(FlowLaw::Nonlinear, corr, Timing::Analog, Integrator::Auto),
    );
}

fn building<const N: usize>(integrator: Integrator) -> Config<N> {
    let a = Actuator::paper();
    let v = Valve::gpm90(FlowLaw::Linear);
    let mut ctrl = ControllerParams::matched(&a, &v, Correction::Linear);
    ctrl.prediction = eft_core::Prediction::Model;
    ctrl.feedforward = true;
    let structure = Structure::uniform(7940.0, 11.8e6, 12.2e3);
    Config {
        plant: Plant {
            structure,
            actuators: [a; N],
            valves: [v; N],
        },
        // Each controller's model is its own mass of the building.
        controllers: core::array::from_fn(|i| ControllerParams {
            model: eft_core::MassModel::of(&structure, i),
            ..ctrl
        }),
        sensors: [SensorSet::IDEAL; N],
        limits: [Limits::NONE; N],
        clock: Clock {
            timing: Timing::Digital,
            rate: RATE,
            substeps: 4,
            delay: 1,
            force_loop_multiple: 1,
        },
        integrator,
        seed: 1,
        shutdown: eft_core::Shutdown::Close,
    }
}

/// Shear buildings of N masses, linear stories, RK4 on the tridiagonal structure.
#[divan::bench(consts = [1, 2, 5, 10, 15, 20, 25, 30, 40, 50])]
fn building_rk4<const N: usize>(b: Bencher) {
    bench_steps(b, building::<N>(Integrator::Rk4));
}

/// Shear buildings of N masses with the dense propagator.
#[divan::bench(consts = [1, 2, 5, 10, 15, 20, 25, 30, 40])]
fn building_propagator<const N: usize>(b: Bencher) {
    bench_steps(b, building::<N>(Integrator::Propagator));
}

/// Story laws of the hysteretic building benchmarks: yield at 2 mm drift (El Centro drives
/// the paper's stories to about 7 mm), 10 % post-yield stiffness.
#[derive(Clone, Copy, Debug)]
enum Hysteresis {
    Bilinear,
    BoucWen,
}

impl Hysteresis {
    fn law(self) -> StoryLaw {
        match self {
            Hysteresis::Bilinear => StoryLaw::Bilinear {
                post_yield_ratio: 0.1,
                yield_drift: 2e-3,
            },
            Hysteresis::BoucWen => StoryLaw::BoucWen {
                post_yield_ratio: 0.1,
                yield_drift: 2e-3,
                exponent: 2.0,
                beta_share: 0.5,
            },
        }
    }
}

/// Shear buildings of N masses with hysteretic stories (RK4; the story states z are
/// integrated with the plant).
#[divan::bench(consts = [1, 2, 5, 10, 20, 50], args = [Hysteresis::Bilinear, Hysteresis::BoucWen])]
fn building_hysteretic<const N: usize>(b: Bencher, h: Hysteresis) {
    let mut cfg = building::<N>(Integrator::Rk4);
    for story in cfg.plant.structure.stories.iter_mut() {
        story.law = h.law();
    }
    bench_steps(b, cfg);
}

/// The paper's default test, `Config::paper` with prediction and feedforward, for the
/// named flow law and correction.
fn elcentro_config(law: FlowLaw, corr: Correction) -> Config<1> {
    let mut c = Config::paper(Valve::gpm90(law), corr);
    c.controllers[0].prediction = eft_core::Prediction::Model;
    c.controllers[0].feedforward = true;
    c
}

/// Periods in the whole El Centro record (31.2 s at 4096 Hz).
fn elcentro_periods() -> usize {
    let (dt, a) = elcentro();
    ((a.len() - 1) as f64 * dt * RATE).round() as usize
}

fn bench_elcentro(b: Bencher, cfg: Config<1>) {
    let (dt, a) = elcentro();
    let record = Record {
        dt: *dt,
        samples: a,
    };
    let periods = elcentro_periods();
    b.with_inputs(|| Simulation::new(&cfg, GroundMotion::new(record, [7940.0]).unwrap()).unwrap())
        .bench_local_values(|mut sim| {
            let mut peak = 0.0_f64;
            for _ in 0..periods {
                peak = peak.max(sim.step().unwrap().force[0].abs());
            }
            black_box(peak)
        });
}

/// A whole El Centro run (127,795 periods of 4 substeps), simulation only: the record is
/// parsed and the `Simulation` built outside the timed region.
#[divan::bench(sample_count = 20)]
fn elcentro_run_linear_flow_linear_correction(b: Bencher) {
    bench_elcentro(b, elcentro_config(FlowLaw::Linear, Correction::Linear));
}

/// The same with nonlinear flow and the nonlinear correction.
#[divan::bench(sample_count = 20)]
fn elcentro_run_nonlinear_flow_nonlinear_correction(b: Bencher) {
    bench_elcentro(
        b,
        elcentro_config(FlowLaw::Nonlinear, Correction::Nonlinear),
    );
}

/// Building the simulation of the default test (validation, stability check, propagator).
#[divan::bench]
fn elcentro_setup(b: Bencher) {
    let (dt, a) = elcentro();
    let record = Record {
        dt: *dt,
        samples: a,
    };
    let cfg = elcentro_config(FlowLaw::Linear, Correction::Linear);
    b.bench_local(|| {
        black_box(Simulation::new(&cfg, GroundMotion::new(record, [7940.0]).unwrap()).is_ok())
    });
}

// Floors: the least arithmetic each step must do, measured in the same run so every step
// reads as a ratio to its floor on any machine (issue #14). Each floor is named after the
// benchmark it bounds plus `_floor`, so the two sort side by side. Inputs go in through
// `black_box` each period and the state comes out through it, so nothing is folded away.

/// What a floor of the SDOF linear-flow step integrates per period.
#[derive(Clone, Copy, Debug)]
enum LinearFloor {
    /// One 3 x 3 map of (x, v, p) plus the held-volts column per period: the composed map
    /// of `sdof_linear_flow_digital` (`Integrator::Auto`).
    Map,
    /// Four bare RK4 substeps of the linear ODE: the floor of `sdof_linear_flow_digital_rk4`.
    Rk4,
}

/// The paper's SDOF and actuator constants as the step path caches them (no division in
/// the derivative): x' = v, v' = (A p - k x - c v) / m, C12 p' = q - A v with
/// q = Kv alpha (linear) or q_max alpha sqrt(1 - sgn(alpha) p / ps) (nonlinear).
#[derive(Clone, Copy)]
struct SdofOde {
    k_m: f64,
    c_m: f64,
    a_m: f64,
    q_c12: f64,
    a_c12: f64,
    inv_ps: f64,
    kc: f64,
    cf: f64,
    mass: f64,
}

impl SdofOde {
    fn paper() -> Self {
        let a = Actuator::paper();
        let v = Valve::gpm90(FlowLaw::Linear);
        let s = Structure::paper_specimen();
        let (m, k, c) = (s.mass[0], s.stories[0].stiffness, s.stories[0].damping);
        SdofOde {
            k_m: k / m,
            c_m: c / m,
            a_m: a.area / m,
            q_c12: v.q_max / a.compressibility,
            a_c12: a.area / a.compressibility,
            inv_ps: 1.0 / a.supply_pressure,
            kc: v.drive.kc(),
            cf: ControllerParams::matched(&a, &v, Correction::Linear).cf,
            mass: m,
        }
    }

    /// d(x, v, p)/dt at opening `alpha`, with eq. 13's root when `NONLINEAR`.
    #[inline(always)]
    fn deriv<const NONLINEAR: bool>(&self, y: [f64; 3], alpha: f64) -> [f64; 3] {
        let [x, v, p] = y;
        let q = if NONLINEAR {
            let d = 1.0 - p * (eft_core::math::sgn(alpha) * self.inv_ps);
            self.q_c12 * alpha * eft_core::hydraulics::signed_root(d)
        } else {
            self.q_c12 * alpha
        };
        [
            v,
            self.a_m * p - self.k_m * x - self.c_m * v,
            q - self.a_c12 * v,
        ]
    }

    /// One RK4 substep of length `h`.
    #[inline(always)]
    fn rk4<const NONLINEAR: bool>(&self, y: [f64; 3], alpha: f64, h: f64) -> [f64; 3] {
        let add = |y: [f64; 3], s: f64, k: [f64; 3]| core::array::from_fn(|i| y[i] + s * k[i]);
        let k1 = self.deriv::<NONLINEAR>(y, alpha);
        let k2 = self.deriv::<NONLINEAR>(add(y, 0.5 * h, k1), alpha);
        let k3 = self.deriv::<NONLINEAR>(add(y, 0.5 * h, k2), alpha);
        let k4 = self.deriv::<NONLINEAR>(add(y, h, k3), alpha);
        let h6 = h / 6.0;
        core::array::from_fn(|i| y[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// The drive volts of a bare force loop, `CF (f_cmd - A p)`, and the opening they give
    /// (saturated for the nonlinear law): the least a step must do to stay on a real
    /// trajectory (without it the pressure runs to the supply and the root's branch changes).
    #[inline(always)]
    fn opening<const NONLINEAR: bool>(&self, f_cmd: f64, p: f64) -> f64 {
        let alpha = self.kc * self.cf * (f_cmd - self.a_m * self.mass * p);
        if NONLINEAR {
            alpha.clamp(-1.0, 1.0)
        } else {
            alpha
        }
    }
}

/// The effective force -m ag of period `k`, read from the tiled record without
/// interpolation (the floor keeps the command off its cost).
#[inline(always)]
fn floor_command(k: usize, mass: f64) -> f64 {
    let a = tiled_elcentro();
    -mass * a[(k / 82) % a.len()]
}

fn bench_rk4_floor<const NONLINEAR: bool>(b: Bencher) {
    let ode = SdofOde::paper();
    let h = 1.0 / (RATE * 4.0);
    let mut y = [0.0; 3];
    let mut k = 0usize;
    b.bench_local(|| {
        k += 1;
        let f_cmd = black_box(floor_command(k, ode.mass));
        let alpha = ode.opening::<NONLINEAR>(f_cmd, y[2]);
        for _ in 0..4 {
            y = ode.rk4::<NONLINEAR>(y, alpha, h);
        }
        y = black_box(y);
        y[2]
    });
}

/// Floors of `sdof_linear_flow_digital` (`map`) and `sdof_linear_flow_digital_rk4` (`rk4`):
/// one period of the bare linear ODE, no controller, sensors, command interpolation or
/// checks.
#[divan::bench(args = [LinearFloor::Map, LinearFloor::Rk4])]
fn sdof_linear_flow_floor(b: Bencher, floor: LinearFloor) {
    match floor {
        LinearFloor::Rk4 => bench_rk4_floor::<false>(b),
        LinearFloor::Map => {
            // The period's map built the way the core builds it: four RK4 substeps applied
            // to unit states (columns of Phi^4) and to a unit opening (the held column).
            let ode = SdofOde::paper();
            let h = 1.0 / (RATE * 4.0);
            let period =
                |y: [f64; 3], alpha: f64| (0..4).fold(y, |y, _| ode.rk4::<false>(y, alpha, h));
            let phi: [[f64; 3]; 3] = core::array::from_fn(|j| {
                let mut e = [0.0; 3];
                e[j] = 1.0;
                period(e, 0.0)
            });
            let gamma = period([0.0; 3], 1.0);
            let mut y = [0.0; 3];
            let mut k = 0usize;
            b.bench_local(|| {
                k += 1;
                let f_cmd = black_box(floor_command(k, ode.mass));
                let alpha = ode.opening::<false>(f_cmd, y[2]);
                y = core::array::from_fn(|i| {
                    phi[0][i] * y[0] + phi[1][i] * y[1] + phi[2][i] * y[2] + gamma[i] * alpha
                });
                y = black_box(y);
                y[2]
            });
        }
    }
}

/// Floor of `sdof_nonlinear_flow_digital`: four bare RK4 substeps of the nonlinear-flow
/// ODE (eq. 13's root in every stage), no controller, sensors, command interpolation or
/// checks. Kept at four although `Integrator::Auto` now takes one merged substep there: it
/// is the floor of the step as configured, and of `sdof_nonlinear_flow_digital_rk4`.
#[divan::bench]
fn sdof_nonlinear_flow_floor(b: Bencher) {
    bench_rk4_floor::<true>(b);
}

/// Floor of `building_propagator`: one bare 3N x 3N matrix-vector product and the held
/// volts' N columns per period, in the propagator's own column layout
/// (`[[[[f64; N]; 3]; N]; 3]`: by state block, then index, each column a (x, v, p) triple
/// of N). With digital timing the core composes the period's four substeps into that one
/// map (`HeldPropagator`), so one product per period, not four, is the least it can do (an
/// earlier draft with four read 1.1-4.2x slower than the step itself at N >= 10).
#[divan::bench(consts = [1, 2, 5, 10, 15, 20, 25, 30, 40])]
fn building_propagator_floor<const N: usize>(b: Bencher) {
    type Column<const N: usize> = [[f64; N]; 3];
    // A contracting map (entries of 0.9 / 3N), so the state neither grows nor underflows.
    let entry = 0.9 / (3 * N) as f64;
    let phi: Box<[[Column<N>; N]; 3]> = Box::new([[[[entry; N]; 3]; N]; 3]);
    let gamma: Box<[Column<N>; N]> = Box::new([[[1e-3; N]; 3]; N]);
    let mut y: Column<N> = [[1.0; N]; 3];
    let mut k = 0usize;
    b.bench_local(|| {
        k += 1;
        // One new input per period per actuator (the held volts), as the real step has.
        let held: [f64; N] = black_box([floor_command(k, 1e-3); N]);
        let add = |next: &mut Column<N>, col: &Column<N>, u: f64| {
            for (out, c) in next.iter_mut().zip(col.iter()) {
                for (o, &ci) in out.iter_mut().zip(c.iter()) {
                    *o += ci * u;
                }
            }
        };
        let mut next = [[0.0; N]; 3];
        for (cols, block) in phi.iter().zip(y.iter()) {
            for (col, &u) in cols.iter().zip(block.iter()) {
                add(&mut next, col, u);
            }
        }
        for (col, &u) in gamma.iter().zip(held.iter()) {
            add(&mut next, col, u);
        }
        y = black_box(next);
        y[0][0]
    });
}
