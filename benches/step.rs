//! Cost of one controller period of the closed loop (4 RK4 substeps unless named), and
//! allocations per step (divan's allocation profiler: must read 0).

use divan::{AllocProfiler, Bencher, black_box};
use eft_core::{
    Actuator, Clock, Config, ControllerParams, Correction, FlowLaw, Integrator, Limits, Plant,
    SensorSet, Simulation, SineForce, Structure, Timing, Valve,
};

#[global_allocator]
static ALLOC: AllocProfiler = AllocProfiler::system();

fn main() {
    divan::main();
}

fn sdof(law: FlowLaw, corr: Correction, timing: Timing, integrator: Integrator) -> Config<1> {
    let mut c = Config::paper(Valve::gpm90(law), corr);
    c.clock.timing = timing;
    c.integrator = integrator;
    c.controllers[0].prediction = true;
    c.controllers[0].feedforward = true;
    c.limits = [Limits::NONE];
    c
}

fn bench_steps<const N: usize>(b: Bencher, cfg: Config<N>) {
    let cmd = SineForce {
        amplitude: [1e3; N],
        omega: 20.0,
    };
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
    ctrl.prediction = true;
    ctrl.feedforward = true;
    Config {
        plant: Plant {
            structure: Structure::uniform(7940.0, 11.8e6, 12.2e3),
            actuators: [a; N],
            valves: [v; N],
        },
        controllers: [ctrl; N],
        sensors: [SensorSet::IDEAL; N],
        limits: [Limits::NONE; N],
        clock: Clock {
            timing: Timing::Digital,
            rate: 4096.0,
            substeps: 4,
            delay: 1,
        },
        integrator,
        seed: 1,
    }
}

/// Shear buildings of N masses, linear stories, RK4 on the tridiagonal structure.
#[divan::bench(consts = [1, 2, 5, 10, 20, 50])]
fn building_rk4<const N: usize>(b: Bencher) {
    bench_steps(b, building::<N>(Integrator::Rk4));
}

/// Shear buildings of N masses with the dense propagator.
#[divan::bench(consts = [1, 2, 5, 10, 20])]
fn building_propagator<const N: usize>(b: Bencher) {
    bench_steps(b, building::<N>(Integrator::Propagator));
}
