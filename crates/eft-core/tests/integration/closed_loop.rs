//! The linear closed loop of the paper's SDOF against the analytic F/f_cmd of docs/model.md
//! section 2, by steady-state sine runs with the analog controller.

use crate::common;

use eft_core::hydraulics::force_loop_pole;
use eft_core::{Config, Correction, FlowLaw, Integrator, SineForce, Timing, Valve};

#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// Measured F/f_cmd at `hz` for `correction` and `feedforward`, from a 1 kN sine with the
/// interlocks off (at resonance the corrected specimen moves far).
fn measured(hz: f64, correction: Correction, feedforward: bool, integrator: Integrator) -> C {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), correction);
    cfg.clock.timing = Timing::Analog;
    cfg.controllers[0].feedforward = feedforward;
    cfg.integrator = integrator;
    cfg.limits = [eft_core::Limits::NONE];
    let w = 2.0 * std::f64::consts::PI * hz;
    let cmd = SineForce {
        amplitude: [1e3],
        omega: w,
    };
    // 3 s settles the slowest closed-loop pole (-11.9 /s); fit whole periods after it.
    let rate = cfg.clock.rate;
    let settle = 3.0;
    let periods = (hz * 1.0).ceil().max(2.0);
    let steps = ((settle + periods / hz) * rate) as usize;
    let samples = common::run(&cfg, cmd, steps);
    let from = (settle * rate) as usize;
    let t: Vec<f64> = samples[from..].iter().map(|s| s.time).collect();
    let f: Vec<f64> = samples[from..].iter().map(|s| s.force[0]).collect();
    let fc: Vec<f64> = samples[from..].iter().map(|s| s.force_cmd[0]).collect();
    let (fa, fb) = common::sine_fit(&t, &f, w);
    let (ca, cb) = common::sine_fit(&t, &fc, w);
    C(fa, fb).div(C(ca, cb))
}

/// The analytic F/f_cmd at `hz` (docs/model.md); `corrected` gives a / (s + a).
/// With y = a sin + b cos = Im{(a + ib) e^{iwt}}, the fitted ratio compares to H(iw).
fn analytic(hz: f64, corrected: bool) -> C {
    let (m, k, c) = (7940.0, 11.8e6, 12.2e3);
    let actuator = eft_core::Actuator::paper();
    let a = force_loop_pole(&actuator, &Valve::gpm90(FlowLaw::Linear), 2.8e-5);
    let kh = actuator.hydraulic_stiffness();
    let s = C(0.0, 2.0 * std::f64::consts::PI * hz);
    let z = C(m, 0.0).mul(s).mul(s).add(C(c, 0.0).mul(s)).add(C(k, 0.0));
    let sa = s.add(C(a, 0.0));
    if corrected {
        C(a, 0.0).div(sa)
    } else {
        C(a, 0.0).mul(z).div(sa.mul(z).add(C(kh, 0.0).mul(s)))
    }
}

const FREQUENCIES: [f64; 8] = [0.5, 2.0, 5.0, 6.0, 6.1336, 10.0, 20.0, 30.0];

fn check(got: C, want: C, hz: f64, what: &str) {
    let err = got.add(C(-want.0, -want.1)).abs() / want.abs();
    assert!(
        err < 0.01,
        "{what} at {hz} Hz: |F/f| {} vs {} (error {:.3}%)",
        got.abs(),
        want.abs(),
        err * 100.0
    );
}

#[test]
fn uncorrected_loop_has_a_zero_at_the_natural_frequency() {
    for hz in FREQUENCIES {
        check(
            measured(hz, Correction::None, false, Integrator::Rk4),
            analytic(hz, false),
            hz,
            "uncorrected",
        );
    }
    // The deep dip of Fig. 6: at fn the actuator delivers about a c / kh of the command.
    let at_fn = measured(6.1336, Correction::None, false, Integrator::Auto).abs();
    assert!(at_fn < 0.02, "|F/f| at fn = {at_fn}");
}

#[test]
fn linear_correction_leaves_a_pure_lag() {
    for hz in FREQUENCIES {
        check(
            measured(hz, Correction::Linear, false, Integrator::Auto),
            analytic(hz, true),
            hz,
            "corrected",
        );
    }
}

#[test]
fn correction_with_feedforward_tracks_the_command() {
    for hz in FREQUENCIES {
        check(
            measured(hz, Correction::Linear, true, Integrator::Auto),
            C(1.0, 0.0),
            hz,
            "feedforward",
        );
    }
}
