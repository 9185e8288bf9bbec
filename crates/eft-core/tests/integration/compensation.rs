//! Digital compensation (docs/compensation.md) against independent numbers: each velocity
//! predictor against the analytic window mean of a motion known in closed form, the
//! look-ahead feedforward against the closed-form sampled force loop, the controller run
//! alone against the simulated loop's controller, and the El Centro targets against the
//! independently computed ideal response.

use crate::common;

use eft_core::Choice;
use eft_core::{
    Clock, Command, CommandSample, Config, Controller, ControllerInput, ControllerParams,
    Correction, ExpectedResponse, FlowLaw, GroundMotion, Lead, MassModel, Prediction, Record,
    Signal, Simulation, SineForce, Structure, Timing, Valve,
};

const T: f64 = 1.0 / 1024.0;

/// A digital controller at 1024 Hz with `delay` periods, linear correction, whose model
/// is `model`; a nearly rigid-free oil column (C12 = 1e-3) so that the hold ripple,
/// `kh T^2 / 12`, is nil and the prediction is seen alone.
fn controller(prediction: Prediction, delay: usize, model: MassModel) -> Controller {
    let valve = Valve::gpm90(FlowLaw::Linear);
    let mut p = ControllerParams::matched(&eft_core::Actuator::paper(), &valve, Correction::Linear);
    p.compressibility = 1e-3;
    p.prediction = prediction;
    p.model = model;
    p.lead = Lead::of(
        &Clock {
            timing: Timing::Digital,
            rate: 1.0 / T,
            substeps: 4,
            delay,
            force_loop_multiple: 1,
        },
        0,
    );
    Controller::new(p, 0).unwrap()
}

/// The velocity a controller's correction volts stand for: `Vvfc (Kv Kc) / A`.
fn predicted(c: &mut Controller, inp: &ControllerInput) -> f64 {
    let p = *c.params();
    c.update(inp).correction_volts * p.flow_gain * p.kc / p.area
}

/// A damped SDOF under the force `f0 + f1 t`, in closed form: the particular solution
/// `(f0 + f1 t) / k - c f1 / k^2` plus the free vibration that starts it at `(x0, v0)`.
struct ForcedSdof {
    m: f64,
    c: f64,
    k: f64,
    f0: f64,
    f1: f64,
    x0: f64,
    v0: f64,
}

impl ForcedSdof {
    /// `(sigma, wd, A, B)` of the free part `e^(-sigma t) (A cos wd t + B sin wd t)`.
    fn free(&self) -> (f64, f64, f64, f64) {
        let (m, c, k) = (self.m, self.c, self.k);
        let wn = (k / m).sqrt();
        let sigma = c / (2.0 * m);
        let wd = (wn * wn - sigma * sigma).sqrt();
        let a = self.x0 - (self.f0 / k - c * self.f1 / (k * k));
        let b = (self.v0 - self.f1 / k + sigma * a) / wd;
        (sigma, wd, a, b)
    }

    fn displacement(&self, t: f64) -> f64 {
        let k = self.k;
        let (sigma, wd, a, b) = self.free();
        let xp = (self.f0 + self.f1 * t) / k - self.c * self.f1 / (k * k);
        xp + (-sigma * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin())
    }

    /// x, v and a at t, each differentiated in closed form.
    fn state(&self, t: f64) -> (f64, f64, f64) {
        let (sigma, wd, a, b) = self.free();
        // d/dt of e^(-sigma t) (A cos + B sin) is the same form with these coefficients.
        let diff = |(a, b): (f64, f64)| (-sigma * a + wd * b, -sigma * b - wd * a);
        let value =
            |(a, b): (f64, f64)| (-sigma * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin());
        let d1 = diff((a, b));
        let d2 = diff(d1);
        (
            self.displacement(t),
            self.f1 / self.k + value(d1),
            value(d2),
        )
    }

    fn force(&self, t: f64) -> f64 {
        self.f0 + self.f1 * t
    }
}

fn paper_model() -> MassModel {
    MassModel::of(&Structure::paper_specimen(), 0)
}

fn sdof() -> ForcedSdof {
    let m = paper_model();
    ForcedSdof {
        m: m.mass,
        c: m.damping,
        k: m.stiffness,
        f0: 2.0e4,
        f1: 3.0e5,
        x0: 1e-3,
        v0: 0.05,
    }
}

fn input(s: &ForcedSdof, t: f64, window: (f64, f64)) -> ControllerInput {
    let (x, v, a) = s.state(t);
    ControllerInput {
        force_cmd: s.force(t),
        force_cmd_rate: s.f1,
        force: s.force(t),
        displacement: x,
        velocity: v,
        acceleration: a,
        window_force_cmd: [s.force(t + window.0), s.force(t + window.1)],
        ..ControllerInput::default()
    }
}

#[test]
fn model_prediction_is_the_exact_window_mean_of_the_structure_it_assumes() {
    let s = sdof();
    for delay in [0, 1, 3] {
        let mut c = controller(Prediction::Model, delay, paper_model());
        let (s1, s2) = c.window();
        let t = 0.3;
        let exact = (s.displacement(t + s2) - s.displacement(t + s1)) / (s2 - s1);
        let got = predicted(&mut c, &input(&s, t, (s1, s2)));
        let (_, v, _) = s.state(t);
        assert!(
            (got - exact).abs() < 1e-6 * (exact - v).abs(),
            "delay {delay}: predicted {got}, exact window mean {exact}, measured {v}"
        );
    }
}

#[test]
fn taylor_predictions_are_the_window_means_of_their_series() {
    // Window [d T, (d + 1) T]: mean s = (d + 1/2) T, mean s^2 / 2 = (3 d^2 + 3 d + 1) T^2 / 6.
    let s = sdof();
    let model = paper_model();
    for delay in [0usize, 1, 2] {
        let d = delay as f64;
        let tau = (d + 0.5) * T;
        let w = (3.0 * d * d + 3.0 * d + 1.0) * T * T / 6.0;
        let t = 0.2;
        let inp = input(&s, t, ((d * T), (d + 1.0) * T));
        let (v, a) = (inp.velocity, inp.acceleration);
        let rate = (inp.window_force_cmd[1] - inp.force_cmd) / ((d + 1.0) * T);
        let jerk = (rate - model.stiffness * v - model.damping * a) / model.mass;
        let first = predicted(&mut controller(Prediction::First, delay, model), &inp);
        let second = predicted(&mut controller(Prediction::Second, delay, model), &inp);
        let none = predicted(&mut controller(Prediction::None, delay, model), &inp);
        assert!((none - v).abs() < 1e-12, "order 0: {none} vs {v}");
        assert!(
            (first - (v + tau * a)).abs() < 1e-12,
            "order 1 delay {delay}"
        );
        let want = v + tau * a + w * jerk;
        assert!(
            (second - want).abs() < 1e-9 * (want - v).abs(),
            "order 2 delay {delay}"
        );
    }
}

#[test]
fn polynomial_prediction_is_exact_for_a_cubic_velocity() {
    // v(t) = 0.1 + 2 t - 30 t^2 + 400 t^3; its window mean in closed form.
    let v = |t: f64| 0.1 + 2.0 * t - 30.0 * t * t + 400.0 * t * t * t;
    let integral = |t: f64| 0.1 * t + t * t - 10.0 * t.powi(3) + 100.0 * t.powi(4);
    let mut c = controller(Prediction::Polynomial, 1, MassModel::default());
    let (s1, s2) = c.window();
    let mut got = 0.0;
    for k in 0..6 {
        let t = k as f64 * T;
        let inp = ControllerInput {
            velocity: v(t),
            ..ControllerInput::default()
        };
        got = predicted(&mut c, &inp);
    }
    let t = 5.0 * T;
    let exact = (integral(t + s2) - integral(t + s1)) / (s2 - s1);
    assert!(
        (got - exact).abs() < 1e-9,
        "polynomial {got} vs exact {exact}"
    );
}

#[test]
fn adaptive_prediction_learns_a_stiffness_the_model_has_wrong() {
    // The true structure is 20 % stiffer than the controller's model; feed the controller
    // the true free vibration plus forcing, sample by sample, and compare with the exact
    // window mean after two seconds of learning.
    let s = sdof();
    let s = ForcedSdof {
        k: 1.2 * s.k,
        f1: 0.0,
        v0: 0.2,
        ..s
    };
    let wrong = paper_model();
    let mut adaptive = controller(Prediction::Adaptive, 1, wrong);
    let mut second = controller(Prediction::Second, 1, wrong);
    let (s1, s2) = adaptive.window();
    let (mut err_a, mut err_2, mut norm) = (0.0, 0.0, 0.0);
    for k in 0..4096 {
        let t = k as f64 * T;
        let inp = input(&s, t, (s1, s2));
        let exact = (s.displacement(t + s2) - s.displacement(t + s1)) / (s2 - s1);
        let (a, b) = (predicted(&mut adaptive, &inp), predicted(&mut second, &inp));
        if k >= 2048 {
            err_a += (a - exact).powi(2);
            err_2 += (b - exact).powi(2);
            norm += (exact - inp.velocity).powi(2);
        }
    }
    let (err_a, err_2) = ((err_a / norm).sqrt(), (err_2 / norm).sqrt());
    assert!(
        err_a < 0.2 * err_2,
        "adaptive {err_a} vs fixed order 2 {err_2} (relative to the lead's change of v)"
    );
}

/// A specimen too heavy and stiff to move (v ~ 1e-9 m/s, so `kh v` is below 1e-5 of the
/// force), so the loop is the force loop alone.
fn blocked(timing: Timing, delay: usize, feedforward: bool, inner: usize) -> Config<1> {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::None);
    cfg.plant.structure = Structure::uniform(1e15, 1e15, 0.0);
    cfg.controllers[0].model = MassModel::of(&cfg.plant.structure, 0);
    cfg.controllers[0].feedforward = feedforward;
    cfg.clock = Clock {
        timing,
        rate: 1.0 / T,
        substeps: 8,
        delay,
        force_loop_multiple: inner,
    };
    cfg
}

fn sampled_force(cfg: &Config<1>, f: &SineForce<1>, steps: usize) -> (Vec<f64>, Vec<f64>) {
    let samples = common::run(cfg, *f, steps);
    (
        samples.iter().map(|s| s.force[0]).collect(),
        samples.iter().map(|s| f.sample(s.time).force[0]).collect(),
    )
}

#[test]
fn sampled_force_loop_without_feedforward_is_the_closed_form_recursion() {
    // F[k+1] = F[k] + a T (f[k-d] - F[k-d]) for the digital loop with the force feedback
    // sampled and delayed with the command (linear flow, no leakage, no motion).
    let f = SineForce {
        amplitude: [5e4],
        omega: 2.0 * std::f64::consts::PI * 7.0,
    };
    for delay in [0usize, 1, 2] {
        let cfg = blocked(Timing::Digital, delay, false, 1);
        let a = cfg.controllers[0].loop_pole();
        let (force, cmd) = sampled_force(&cfg, &f, 600);
        let mut want = vec![0.0; force.len()];
        for k in 0..force.len() - 1 {
            let held = if k >= delay {
                cmd[k - delay] - want[k - delay]
            } else {
                0.0
            };
            want[k + 1] = want[k] + a * T * held;
        }
        let err = common::peak_error(&force, &want);
        assert!(err < 1e-4, "delay {delay}: {err} % from the recursion");
    }
}

#[test]
fn look_ahead_feedforward_makes_the_sampled_force_the_command() {
    // With the exact look-ahead the sampled loop is deadbeat: F equals f_cmd at every
    // sample once the first window has passed, for the delayed digital loop, the mixed
    // loop and an inner force loop.
    let f = SineForce {
        amplitude: [5e4],
        omega: 2.0 * std::f64::consts::PI * 7.0,
    };
    for (timing, delay, inner) in [
        (Timing::Digital, 0, 1),
        (Timing::Digital, 1, 1),
        (Timing::Digital, 2, 1),
        (Timing::Mixed, 1, 1),
        (Timing::Digital, 1, 4),
    ] {
        let cfg = blocked(timing, delay, true, inner);
        let (force, cmd) = sampled_force(&cfg, &f, 2000);
        // The loop starts at rest under a command that starts with a slope: let the first
        // error die out (pole 1 - a T per period), then compare.
        let skip = 1500;
        let err = common::peak_error(&force[skip..], &cmd[skip..]);
        let (nf, nc) = (&force[skip..], &cmd[skip..]);
        let lag = common::normalised_error(nf, nc);
        assert!(
            err < 0.01 && lag < 0.01,
            "{timing:?} d={delay} x{inner}: peak {err} %, normalised {lag} %"
        );
        // Without it the loop lags (a check that the feedforward is what closes the gap).
        let (force, cmd) = sampled_force(&blocked(timing, delay, false, inner), &f, 2000);
        assert!(common::normalised_error(&force[skip..], &cmd[skip..]) > 10.0);
    }
}

/// The paper specimen's base-excited response to `accel` (interval `dt`) at `rate`, by
/// offline RK4 with `substeps` per period: x, v and a for `steps` periods.
fn ideal(dt: f64, accel: &[f64], rate: f64, substeps: usize, steps: usize) -> Trajectory {
    let (mut x, mut v, mut a) = (
        vec![[0.0; 1]; steps],
        vec![[0.0; 1]; steps],
        vec![[0.0; 1]; steps],
    );
    eft_core::offline::expected_response(
        &Structure::paper_specimen(),
        &Record { dt, samples: accel },
        1.0 / rate,
        substeps,
        &mut x,
        &mut v,
        &mut a,
    )
    .unwrap();
    (x, v, a)
}

type Trajectory = (Vec<[f64; 1]>, Vec<[f64; 1]>, Vec<[f64; 1]>);

/// El Centro on the paper's specimen and 90 gpm valve, with the expected response of the
/// controller's structure attached, at 1024 Hz.
struct Loop {
    dt: f64,
    accel: Vec<f64>,
    v_exp: Vec<[f64; 1]>,
    a_exp: Vec<[f64; 1]>,
}

impl Loop {
    fn new(seconds: f64, rate: f64) -> Self {
        let (dt, mut accel) = common::elcentro();
        accel.truncate((seconds / dt) as usize + 1);
        let steps = (seconds * rate) as usize + 4;
        let (_, v, a) = ideal(dt, &accel, rate, 4, steps);
        Loop {
            dt,
            accel,
            v_exp: v,
            a_exp: a,
        }
    }

    fn command(&self, rate: f64) -> GroundMotion<'_, 1> {
        let dt = 1.0 / rate;
        GroundMotion::new(
            Record {
                dt: self.dt,
                samples: &self.accel,
            },
            [7940.0],
        )
        .and_then(|c| {
            c.with_expected(ExpectedResponse {
                velocity: Signal {
                    dt,
                    samples: &self.v_exp,
                },
                acceleration: Signal {
                    dt,
                    samples: &self.a_exp,
                },
            })
        })
        .unwrap()
    }
}

#[test]
fn the_controller_alone_is_the_simulated_loops_controller_sample_for_sample() {
    let lp = Loop::new(3.0, 1024.0);
    for &prediction in Prediction::ALL {
        for (timing, inner) in [
            (Timing::Digital, 1),
            (Timing::Mixed, 1),
            (Timing::Digital, 4),
        ] {
            let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
            cfg.clock.rate = 1024.0;
            cfg.clock.timing = timing;
            cfg.clock.force_loop_multiple = inner;
            cfg.controllers[0].prediction = prediction;
            cfg.controllers[0].feedforward = true;
            let command = lp.command(1024.0);
            let mut sim = Simulation::new(&cfg, command).unwrap();
            let mut alone = cfg.controller(0).unwrap();
            let (s1, s2) = alone.window();
            for _ in 0..3 * 1024 {
                let s = sim.step().unwrap();
                let window: [CommandSample<1>; 2] =
                    [command.sample(s.time + s1), command.sample(s.time + s2)];
                let now = command.sample(s.time);
                let inp = ControllerInput {
                    force_cmd: now.force[0],
                    force_cmd_rate: now.force_rate[0],
                    expected_velocity: now.velocity[0],
                    expected_acceleration: now.acceleration[0],
                    force: s.force[0],
                    displacement: s.x[0],
                    velocity: s.v[0],
                    acceleration: s.a[0],
                    ..ControllerInput::default()
                }
                .looking_ahead(&window, 0);
                let (vc, vvfc) = alone.reference(&inp);
                assert_eq!(
                    (vc, vvfc),
                    (s.command_volts[0], s.correction_volts[0]),
                    "{prediction:?} {timing:?} x{inner} at t = {}",
                    s.time
                );
            }
        }
    }
}

/// Displacement normalised error (%) of the paper's loop on El Centro 0-10 s against the
/// ideal (base-excited) response of the true specimen, with the controller's model of the
/// stiffness scaled by `model_scale`.
fn displacement_error(
    timing: Timing,
    rate: f64,
    delay: usize,
    inner: usize,
    prediction: Prediction,
    model_scale: f64,
) -> f64 {
    let lp = Loop::new(10.0, rate);
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.clock.timing = timing;
    cfg.clock.rate = rate;
    cfg.clock.delay = delay;
    cfg.clock.force_loop_multiple = inner;
    cfg.clock.substeps = 4 * inner;
    cfg.controllers[0].prediction = prediction;
    cfg.controllers[0].feedforward = true;
    cfg.controllers[0].model.stiffness *= model_scale;
    let steps = (10.0 * rate) as usize;
    let samples = common::run(&cfg, lp.command(rate), steps);
    // The ideal response by the closed-form SDOF route of sdof_exact.rs is the
    // reference there; here the offline RK4 at 64 substeps per period, an independent
    // integration of the base-excited specimen (no actuator, no controller).
    let (x, _, _) = ideal(lp.dt, &lp.accel, rate, 64, steps);
    let got: Vec<f64> = samples.iter().map(|s| s.x[0]).collect();
    let want: Vec<f64> = x.iter().map(|x| x[0]).collect();
    common::normalised_error(&got, &want)
}

#[test]
fn model_prediction_with_look_ahead_feedforward_meets_the_sampled_data_targets() {
    // The targets of the digital-compensation issue (docs/compensation.md): El Centro
    // 0-10 s, 90 gpm, linear flow and correction.
    for (rate, delay, target) in [
        (1024.0, 1, 1.6),
        (2048.0, 1, 0.45),
        (4096.0, 1, 0.12),
        (1024.0, 0, 1.8),
    ] {
        let e = displacement_error(Timing::Digital, rate, delay, 1, Prediction::Model, 1.0);
        assert!(
            e < target,
            "{rate} Hz d = {delay}: {e} % (target {target} %)"
        );
    }
    let mixed = displacement_error(Timing::Mixed, 1024.0, 1, 1, Prediction::Model, 1.0);
    assert!(mixed < 0.35, "mixed 1024 Hz: {mixed} %");
    let inner = displacement_error(Timing::Digital, 1024.0, 1, 4, Prediction::Model, 1.0);
    assert!(inner < 0.5, "1024 Hz with a 4096 Hz force loop: {inner} %");
    for scale in [0.8, 1.25] {
        let e1 = displacement_error(Timing::Digital, 1024.0, 1, 1, Prediction::Model, scale);
        let e4 = displacement_error(Timing::Digital, 4096.0, 1, 1, Prediction::Model, scale);
        assert!(e1 < 3.0 && e4 < 0.2, "model k x{scale}: {e1} %, {e4} %");
    }
}

#[test]
fn an_inner_force_loop_needs_digital_timing_a_bounded_multiple_and_whole_substeps() {
    let lp = Loop::new(0.1, 1024.0);
    for (timing, inner, substeps, expected) in [
        (Timing::Mixed, 2, 4, "unless the timing is digital"),
        (Timing::Digital, 0, 4, "from 1 to 64"),
        (Timing::Digital, 65, 65, "from 1 to 64"),
        (
            Timing::Digital,
            3,
            4,
            "a multiple of the force-loop multiple",
        ),
    ] {
        let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
        cfg.clock.timing = timing;
        cfg.clock.force_loop_multiple = inner;
        cfg.clock.substeps = substeps;
        let e = Simulation::new(&cfg, lp.command(1024.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains(expected), "{timing:?} x{inner}: {e}");
    }
}
