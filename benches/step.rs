//! Cost of one controller period of the closed loop (4 RK4 substeps unless named), of a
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

/// Nonlinear flow (RK4 proper).
#[divan::bench(args = [Correction::None, Correction::Linear, Correction::Nonlinear])]
fn sdof_nonlinear_flow_digital(b: Bencher, corr: Correction) {
    bench_steps(
        b,
        sdof(FlowLaw::Nonlinear, corr, Timing::Digital, Integrator::Auto),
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
