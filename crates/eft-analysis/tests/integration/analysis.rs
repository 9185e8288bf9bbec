//! Linear analysis against independent numbers: the closed forms of docs/model.md,
//! Vieta's relations of the SDOF characteristic cubic, the uniform-building frequencies,
//! the RK4 region's known crossings, and the time-domain simulation's sine steady state.

use eft_analysis::{
    LinearModel, Method, ModeKind, actuator_response, c64, force_zeros, modes, rk4::ray_radius,
};
use eft_core::hydraulics::{Actuator, force_loop_pole};
use eft_core::structure::uniform_building_frequency;
use eft_core::{Command, FlowLaw, SineForce, Valve};
use eft_lab::config::{LabConfig, PredictionChoice};
use eft_lab::setup::Setup;

const M: f64 = 7940.0;
const K: f64 = 11.8e6;
const C: f64 = 12.2e3;
const CF: f64 = 2.8e-5;

/// The choice called `name`.
fn named<T: eft_core::Choice>(name: &str) -> T {
    T::from_name(name).unwrap_or_else(|| panic!("no choice {name:?}"))
}

fn analog(correction: &str, feedforward: bool) -> LabConfig {
    let mut cfg = LabConfig::default();
    cfg.controller.timing = eft_core::Timing::Analog;
    cfg.controller.correction = named(correction);
    cfg.controller.feedforward = feedforward;
    // The sines below run at resonance for seconds; the analysis has no limits.
    cfg.interlocks.enabled = false;
    cfg
}

/// The 90 gpm valve's force-loop pole and the oil column's stiffness, from eft-core's
/// own closed forms.
fn loop_constants() -> (f64, f64) {
    let act = Actuator::paper();
    let a = force_loop_pole(&act, &Valve::gpm90(FlowLaw::Linear), CF);
    (a, act.hydraulic_stiffness())
}

fn jw(f: f64) -> c64 {
    c64::new(0.0, 2.0 * std::f64::consts::PI * f)
}

fn rel(a: c64, b: c64) -> f64 {
    (a - b).norm() / b.norm()
}

const FREQS: [f64; 7] = [0.3, 2.0, 5.0, 6.136, 6.5, 20.0, 100.0];

#[test]
fn uncorrected_force_response_is_the_closed_form_with_its_zero_at_fn() {
    let (a, kh) = loop_constants();
    let model = LinearModel::build(&analog("none", false)).unwrap();
    for f in FREQS {
        let s = jw(f);
        let st = s * s * M + s * C + K;
        let expected = st * a / ((s + a) * st + s * kh);
        let (force, _) = actuator_response(&model, f, Method::Sampled)[0];
        assert!(rel(force, expected) < 1e-9, "{f} Hz: {force} vs {expected}");
    }
    // The zeros are the specimen's poles, -zeta wn +- i wd.
    let zeros = force_zeros(&model, 0).unwrap().unwrap();
    let (wn, zeta) = ((K / M).sqrt(), C / (2.0 * (K * M).sqrt()));
    let pole = c64::new(-zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    assert_eq!(zeros.len(), 2, "{zeros:?}");
    for z in zeros {
        let target = if z.im > 0.0 { pole } else { pole.conj() };
        assert!(rel(z, target) < 1e-9, "{z} vs {target}");
    }
}

#[test]
fn correction_leaves_the_force_loop_lag_and_feedforward_removes_it() {
    let (a, _) = loop_constants();
    let corrected = LinearModel::build(&analog("linear", false)).unwrap();
    let forward = LinearModel::build(&analog("linear", true)).unwrap();
    // Linearised at p = 0 the nonlinear correction is the linear one.
    let nonlinear = LinearModel::build(&{
        let mut c = analog("nonlinear", false);
        c.valve.flow = eft_core::FlowLaw::Nonlinear;
        c
    })
    .unwrap();
    for f in FREQS {
        let lag = c64::new(a, 0.0) / (jw(f) + a);
        let (fc, _) = actuator_response(&corrected, f, Method::Sampled)[0];
        let (fn_, _) = actuator_response(&nonlinear, f, Method::Sampled)[0];
        let (ff, _) = actuator_response(&forward, f, Method::Sampled)[0];
        assert!(rel(fc, lag) < 1e-9, "{f} Hz: {fc} vs {lag}");
        assert!(rel(fn_, lag) < 1e-7, "{f} Hz nonlinear: {fn_} vs {lag}");
        assert!(rel(ff, c64::new(1.0, 0.0)) < 1e-9, "{f} Hz: {ff}");
    }
    // With the correction the specimen no longer reaches the force: its poles are still
    // zeros of the realisation, cancelled by identical closed-loop poles.
    let zeros = force_zeros(&corrected, 0).unwrap().unwrap();
    let (wn, zeta) = ((K / M).sqrt(), C / (2.0 * (K * M).sqrt()));
    let pole = c64::new(-zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    assert_eq!(zeros.len(), 2, "{zeros:?}");
    for z in zeros {
        let target = if z.im > 0.0 { pole } else { pole.conj() };
        assert!(rel(z, target) < 1e-9, "{z} vs {target}");
    }
}

#[test]
fn uncorrected_poles_are_the_roots_of_the_characteristic_cubic() {
    let (a, kh) = loop_constants();
    let m = modes(&LinearModel::build(&analog("none", false)).unwrap()).unwrap();
    // m s^3 + (c + a m) s^2 + (k + a c + kh) s + a k = 0.
    let coeffs = [M, C + a * M, K + a * C + kh, a * K];
    let all: Vec<c64> = m.rk4_eigenvalues.clone();
    assert_eq!(all.len(), 3);
    let sum: c64 = all.iter().sum();
    let product: c64 = all.iter().product();
    assert!(rel(sum, c64::new(-coeffs[1] / M, 0.0)) < 1e-10, "{sum}");
    assert!(
        rel(product, c64::new(-coeffs[3] / M, 0.0)) < 1e-10,
        "{product}"
    );
    let pairs = all[0] * all[1] + all[0] * all[2] + all[1] * all[2];
    assert!(rel(pairs, c64::new(coeffs[2] / M, 0.0)) < 1e-10, "{pairs}");
    assert!(m.stable);
    // One real pole and the oil-column pair near sqrt((k + kh) / m).
    let oil = m
        .poles
        .iter()
        .find(|p| p.kind == ModeKind::OilColumn)
        .unwrap();
    let w_oil = ((K + kh) / M).sqrt();
    assert!((oil.s.norm() - w_oil).abs() < 0.05 * w_oil, "{oil:?}");
    assert!(m.poles.iter().any(|p| p.kind == ModeKind::ForceLoop));
}

#[test]
fn corrected_poles_are_the_force_loop_pole_and_the_specimen() {
    let (a, _) = loop_constants();
    let m = modes(&LinearModel::build(&analog("linear", false)).unwrap()).unwrap();
    let lp = m
        .poles
        .iter()
        .find(|p| p.kind == ModeKind::ForceLoop)
        .unwrap();
    assert!((lp.s.re + a).abs() < 1e-9 * a, "{lp:?} vs -{a}");
    let st = m
        .poles
        .iter()
        .find(|p| p.kind == ModeKind::Structure(1))
        .unwrap();
    let (wn, zeta) = ((K / M).sqrt(), C / (2.0 * (K * M).sqrt()));
    assert!((st.s.norm() - wn).abs() < 1e-9 * wn);
    assert!((st.damping - zeta).abs() < 1e-9);
}

#[test]
fn building_modes_under_correction_are_the_uniform_building_closed_form() {
    let (n, m, k, c) = (5, 2000.0, 4.0e6, 2.0e3);
    let mut cfg = analog("linear", false);
    cfg.specimen.preset = "custom".into();
    cfg.specimen.masses_kg = vec![m; n];
    cfg.specimen.story_stiffness_n_per_m = vec![k; n];
    cfg.specimen.story_damping_n_s_per_m = vec![c; n];
    let model = LinearModel::build(&cfg).unwrap();
    let res = modes(&model).unwrap();
    let mut structural: Vec<f64> = res
        .poles
        .iter()
        .filter(|p| p.s.im.abs() > 0.0)
        .map(|p| p.s.norm())
        .collect();
    structural.sort_by(f64::total_cmp);
    assert_eq!(structural.len(), n);
    // Story dashpots proportional to the stiffness keep |s| = the undamped frequency.
    for (i, w) in structural.iter().enumerate() {
        let exact = uniform_building_frequency(n, i + 1, m, k);
        assert!(
            (w - exact).abs() < 1e-9 * exact,
            "mode {}: {w} vs {exact}",
            i + 1
        );
    }
    let a = force_loop_pole(&Actuator::paper(), &Valve::gpm90(FlowLaw::Linear), CF);
    let loops = res.poles.iter().filter(|p| p.kind == ModeKind::ForceLoop);
    assert_eq!(loops.clone().count(), n);
    for p in loops {
        assert!((p.s.re + a).abs() < 1e-8 * a);
    }
}

#[test]
fn rk4_region_boundary_matches_its_known_crossings() {
    use std::f64::consts::PI;
    // Real axis: the real root of 1 + z + z^2/2 + z^3/6 + z^4/24 = -1... as |R| = 1,
    // -2.785293563405282; imaginary axis: 2 sqrt 2.
    assert!((ray_radius(PI).unwrap() - 2.785_293_563_405_282).abs() < 1e-12);
    assert!((ray_radius(PI / 2.0).unwrap() - 2.0 * 2f64.sqrt()).abs() < 1e-9);
    assert!(ray_radius(0.3).is_none());
    // The closest approach, about 2.616 near 122 degrees, as eft-core's integrate.rs states.
    let (mut best, mut at) = (f64::INFINITY, 0.0);
    for k in 0..=9000 {
        let th = PI / 2.0 + 1e-4 + k as f64 * (PI / 2.0 - 1e-4) / 9000.0;
        let r = ray_radius(th).unwrap();
        if r < best {
            (best, at) = (r, th.to_degrees());
        }
    }
    assert!((best - 2.616).abs() < 1e-3, "{best}");
    assert!((at - 122.0).abs() < 2.0, "{at}");
}

#[test]
fn fastest_eigenvalue_agrees_with_the_core_power_iteration() {
    for timing in ["analog", "digital", "mixed"] {
        let mut cfg = analog("linear", false);
        cfg.controller.timing = named(timing);
        let model = LinearModel::build(&cfg).unwrap();
        let m = modes(&model).unwrap();
        let ratio = model.core_fastest_eigenvalue / m.fastest;
        assert!((ratio - 1.0).abs() < 0.05, "{timing}: {ratio}");
        // The exact ray limit is never tighter than the half-disk rule of eft-core.
        assert!(m.max_stable_substep.unwrap() >= m.core_rule_substep);
    }
}

/// Amplitude and phase of the sine at `omega` in `y` (samples at `t`), by least squares on
/// `alpha sin + beta cos + gamma`: the response to `sin(omega t)` is `alpha + i beta`.
fn sine_fit(t: &[f64], y: &[f64], omega: f64) -> c64 {
    let mut ata = [[0.0; 3]; 3];
    let mut aty = [0.0; 3];
    for (ti, yi) in t.iter().zip(y) {
        let row = [(omega * ti).sin(), (omega * ti).cos(), 1.0];
        for r in 0..3 {
            aty[r] += row[r] * yi;
            for c in 0..3 {
                ata[r][c] += row[r] * row[c];
            }
        }
    }
    // Gaussian elimination on the 3 x 3 normal equations.
    for p in 0..3 {
        for r in p + 1..3 {
            let f = ata[r][p] / ata[p][p];
            for c in p..3 {
                ata[r][c] -= f * ata[p][c];
            }
            aty[r] -= f * aty[p];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let mut v = aty[r];
        for c in r + 1..3 {
            v -= ata[r][c] * x[c];
        }
        x[r] = v / ata[r][r];
    }
    c64::new(x[0], x[1])
}

/// The simulated steady state of F / f_cmd and x / f_cmd at `freq` Hz (SDOF).
fn simulated(cfg: &LabConfig, freq: f64, settle_s: f64) -> (c64, c64) {
    let config = Setup::<1>::without_record(cfg).unwrap().config;
    let amp = 1.0e4;
    let omega = 2.0 * std::f64::consts::PI * freq;
    let cmd = SineForce {
        amplitude: [amp],
        omega,
    };
    assert!(!Command::<1>::has_expected_response(&cmd));
    let mut sim = eft_core::Simulation::new(&config, cmd).unwrap();
    let period = sim.period();
    // Fit over whole cycles, at least one second's worth.
    let cycles = (freq * 1.0).ceil().max(2.0);
    let fit_steps = (cycles / freq / period).round() as usize;
    let settle = (settle_s / period).ceil() as usize;
    let (mut t, mut f, mut x) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..settle + fit_steps {
        let s = sim.step().unwrap();
        if k >= settle {
            t.push(s.time);
            f.push(s.force[0]);
            x.push(s.x[0]);
        }
    }
    (sine_fit(&t, &f, omega) / amp, sine_fit(&t, &x, omega) / amp)
}

/// The time for the slowest closed-loop pole to decay by e^-16.
fn settle_time(model: &LinearModel) -> f64 {
    let m = modes(model).unwrap();
    let slowest = m
        .poles
        .iter()
        .filter(|p| p.kind != ModeKind::Delay)
        .map(|p| -p.s.re)
        .fold(f64::INFINITY, f64::min);
    16.0 / slowest
}

#[test]
fn analog_sine_steady_state_matches_the_frequency_response_within_1_percent() {
    for (correction, ff) in [("none", false), ("linear", false), ("linear", true)] {
        let cfg = analog(correction, ff);
        let model = LinearModel::build(&cfg).unwrap();
        let settle = settle_time(&model).min(25.0);
        for f in [1.0, 6.136, 15.0, 40.0] {
            let (sf, sx) = simulated(&cfg, f, settle);
            let (lf, lx) = actuator_response(&model, f, Method::Sampled)[0];
            assert!(
                rel(sf, lf) < 0.01,
                "{correction} ff={ff} {f} Hz F: sim {sf} vs {lf}"
            );
            assert!(
                rel(sx, lx) < 0.01,
                "{correction} ff={ff} {f} Hz x: sim {sx} vs {lx}"
            );
        }
    }
}

#[test]
fn digital_sine_samples_match_the_exact_sampled_response() {
    // The paper config: digital at 4096 Hz, one period of delay; slower controllers and
    // two periods of delay, where the hold and delay matter more; every fixed predictor
    // with the look-ahead feedforward (the adaptive one changes as it runs, so it has no
    // one transfer function), and an inner force loop at 4 times the rate.
    use PredictionChoice as P;
    for (rate, delay, correction, pred, ff, inner) in [
        (4096.0, 1, "linear", P::None, false, 1),
        (4096.0, 1, "linear", P::First, true, 1),
        (2048.0, 2, "linear", P::First, false, 1),
        (1024.0, 1, "none", P::None, false, 1),
        (1024.0, 1, "linear", P::Second, true, 1),
        (1024.0, 1, "linear", P::Model, true, 1),
        (1024.0, 1, "linear", P::Polynomial, true, 1),
        (1024.0, 1, "linear", P::Model, true, 4),
    ] {
        for timing in ["digital", "mixed"] {
            if inner > 1 && timing == "mixed" {
                continue;
            }
            let mut cfg = analog(correction, ff);
            cfg.controller.timing = named(timing);
            cfg.controller.rate_hz = rate;
            cfg.controller.delay_periods = delay;
            cfg.controller.prediction = pred;
            cfg.controller.force_loop_multiple = inner;
            cfg.controller.substeps = 4 * inner;
            let model = LinearModel::build(&cfg).unwrap();
            let m = modes(&model).unwrap();
            assert!(m.stable, "{timing} {rate} Hz delay {delay}");
            let settle = settle_time(&model).min(25.0);
            for f in [2.0, 6.136, 30.0] {
                let (sf, sx) = simulated(&cfg, f, settle);
                let (lf, lx) = actuator_response(&model, f, Method::Sampled)[0];
                let (af, _) = actuator_response(&model, f, Method::HoldDelay)[0];
                eprintln!(
                    "{timing} {rate} Hz d={delay} x{inner} {correction} {pred:?} ff={ff} {f} Hz: \
                     |F/f| sim {:.5} exact {:.5} hold-delay {:.5}; rel diff exact {:.2e}, hold-delay {:.2e}",
                    sf.norm(),
                    lf.norm(),
                    af.norm(),
                    rel(sf, lf),
                    rel(sf, af)
                );
                assert!(rel(sf, lf) < 1e-3, "{timing} {rate} {f} Hz F: {sf} vs {lf}");
                assert!(rel(sx, lx) < 1e-3, "{timing} {rate} {f} Hz x: {sx} vs {lx}");
            }
        }
    }
}

#[test]
fn precorrected_force_response_is_its_closed_form() {
    // The correction adds A v_expected instead of A v: with S = m s^2 + c s + k and
    // v - v_expected = s (F - f) / S, eq. 16 gives
    // F/f = (a S + kh s) / ((s + a) S + kh s): 1 at fn, the uncorrected dip away from it.
    let (a, kh) = loop_constants();
    let mut cfg = analog("linear", false);
    cfg.controller.velocity_source = eft_core::VelocitySource::Precorrected;
    let model = LinearModel::build(&cfg).unwrap();
    for f in FREQS {
        let s = jw(f);
        let st = s * s * M + s * C + K;
        let expected = (st * a + s * kh) / ((s + a) * st + s * kh);
        let (force, _) = actuator_response(&model, f, Method::Sampled)[0];
        assert!(rel(force, expected) < 1e-9, "{f} Hz: {force} vs {expected}");
    }
    assert!(force_zeros(&model, 0).unwrap().is_none());
}

#[test]
fn the_stable_correction_gain_is_the_routh_hurwitz_bound_and_the_adaptive_box_stays_inside() {
    // Analog loop, correction scaled by g: m s^3 + (c + a m) s^2 + (k + a c + (1 - g) kh) s
    // + a k = 0, stable while (c + a m)(k + a c + (1 - g) kh) > m a k (Routh-Hurwitz), so
    // g < 1 + (k + a c - m a k / (c + a m)) / kh: an over-correction of 1.3 % is enough.
    let (a, kh) = loop_constants();
    let g_max = 1.0 + (K + a * C - M * a * K / (C + a * M)) / kh;
    let mut cfg = analog("linear", true);
    let rows = eft_analysis::compensators::compensators(&cfg).unwrap();
    for r in &rows {
        assert!(r.stable, "{:?}", r.prediction);
        assert!(
            (r.gain_margin.1 - g_max).abs() < 2e-4 && r.gain_margin.0 == 0.0,
            "{:?}: stable up to {} against {g_max}",
            r.prediction,
            r.gain_margin.1
        );
    }
    // The adaptive fit may roam its whole box without destabilising the sampled loop at
    // the lab's rates (docs/compensation.md).
    for (timing, rate) in [
        ("digital", 1024.0),
        ("digital", 2048.0),
        ("digital", 4096.0),
        ("mixed", 1024.0),
    ] {
        cfg.controller.timing = named(timing);
        cfg.controller.rate_hz = rate;
        let rows = eft_analysis::compensators::compensators(&cfg).unwrap();
        let adaptive = rows.iter().find(|r| r.box_stable.is_some()).unwrap();
        assert_eq!(adaptive.box_stable, Some(true), "{timing} {rate} Hz");
    }
}
