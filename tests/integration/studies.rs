//! The controller-rate and robustness studies against independent physics: the closed-form
//! force transfer of docs/model.md with a partial correction, second-order convergence
//! of a sampled controller to the analog one, and parity with plain runs.

use std::f64::consts::PI;

use eft_analysis::spectra::force_spectra;
use eft_io::record::{ReadOptions, Record, Units, read};
use eft_lab::batch::metric_numbers;
use eft_lab::config::LabConfig;
use eft_lab::run::run;
use eft_lab::studies::{Factor, RateStudy, rate_study, robustness, with_factor};

fn elcentro(to: f64) -> Record {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/records/elcentro.csv");
    read(path, &ReadOptions::default())
        .unwrap()
        .segment(0.0, to)
        .unwrap()
}

/// Force normalised error of every row, in row order.
fn force_errors(rows: &[eft_lab::batch::Row]) -> Vec<f64> {
    rows.iter()
        .map(|r| metric_numbers(r.summary.as_ref().expect("run failed"))[1])
        .collect()
}

#[test]
fn a_sampled_controller_with_both_remedies_converges_to_the_analog_feedforward_error_at_second_order()
 {
    let rec = elcentro(8.0);
    let base = LabConfig::default();
    let study = RateStudy {
        rates_hz: vec![2048.0, 4096.0, 8192.0],
        delays: vec![1],
        timings: vec![eft_core::Timing::Digital],
        remedies: vec!["feedforward".into()],
    };
    let e = force_errors(&rate_study(&rec, &base, &study, 0).unwrap().rows);
    // The reference: the continuous (analog) loop with the same correction and feedforward.
    let mut analog = base.clone();
    analog.controller.timing = eft_core::Timing::Analog;
    analog.controller.correction = eft_core::Correction::Linear;
    analog.controller.feedforward = true;
    let e_analog = run(&rec, &analog, "analog").unwrap().summary.actuators[0]
        .force
        .normalised_error_pct;
    assert!(e_analog < 0.1, "analog with feedforward: {e_analog} %");
    // With the command's exact look-ahead, what the hold and delay of T leave is second
    // order in T (the jerk term first-order prediction omits, and the hold ripple the
    // feedforward takes out of the sampled force): halving T quarters it.
    for w in e.windows(2) {
        let ratio = w[0] / w[1];
        assert!((3.2..5.0).contains(&ratio), "{e:?}: ratio {ratio}");
    }
    assert!(e[2] > e_analog, "{e:?} vs analog {e_analog}");
    assert!(e[2] - e_analog < 1.0, "{e:?}");
}

#[test]
fn the_error_of_a_delayed_correction_grows_with_the_delay_for_both_set_ups() {
    let rec = elcentro(6.0);
    let study = RateStudy {
        rates_hz: vec![1024.0],
        delays: vec![0, 1, 2, 3],
        timings: vec![eft_core::Timing::Digital, eft_core::Timing::Mixed],
        remedies: vec!["correction".into()],
    };
    let res = rate_study(&rec, &LabConfig::default(), &study, 0).unwrap();
    assert_eq!(res.rows.len(), 8);
    let e = force_errors(&res.rows);
    for set in e.chunks(4) {
        assert!(set.windows(2).all(|w| w[1] > w[0]), "{e:?}");
    }
}

#[test]
fn robustness_at_zero_mismatch_is_a_plain_run_and_noise_only_adds_error() {
    let rec = elcentro(5.0);
    let base = LabConfig::default();
    let factors = [
        Factor {
            name: "correction_gain".into(),
            values: vec![1.0],
        },
        Factor {
            name: "assumed_mass".into(),
            values: vec![1.0],
        },
        Factor {
            name: "velocity_noise_m_per_s".into(),
            values: vec![0.0, 1e-3, 1e-2],
        },
    ];
    let res = robustness(&rec, &base, &[], &factors, 2).unwrap();
    let plain = metric_numbers(&run(&rec, &base, "plain").unwrap().summary);
    for row in &res.rows[..3] {
        assert_eq!(metric_numbers(row.summary.as_ref().unwrap()), plain);
    }
    let e = force_errors(&res.rows[2..]);
    assert!(e[0] < e[1] && e[1] < e[2], "{e:?}");
}

#[test]
fn the_force_delivered_at_fn_with_a_scaled_correction_matches_the_closed_form() {
    // Analog loop, linear flow, a sine of the ground at the specimen's fn. A correction
    // scaled by g leaves (1 - g) of the A x' flow, so (docs/model.md)
    //   F / f_cmd = a Z / ((s + a) Z + (1 - g) kh s),   Z = m s^2 + c s + k,
    // and at s = i wn, Z = i wn c.
    let mut base = LabConfig::default();
    base.controller.timing = eft_core::Timing::Analog;
    base.controller.correction = eft_core::Correction::Linear;
    let (m, k, c): (f64, f64, f64) = (7940.0, 11.8e6, 12.2e3);
    let wn = (k / m).sqrt();
    let act = &base.actuator;
    let v = &base.valve;
    let kh = act.area_m2 * act.area_m2 / act.compressibility_m5_per_n;
    let q_max = v.rated_flow_gpm * 3.785_411_784e-3 / 60.0
        * (act.supply_pressure_pa / v.rating_drop_pa).sqrt();
    let kdr = v.kd_per_a / v.r_ohm;
    let kc = v.gain1 * v.gain2 * kdr / (1.0 + v.gain2 * kdr / v.ksp_per_v);
    let a = act.area_m2 / act.compressibility_m5_per_n * q_max * kc * base.controller.cf_v_per_n;
    assert!((a - 158.5).abs() < 0.5, "a = {a}");
    // A sine at fn for 30 s; the transient is gone after 10 s, and the last 2^14 samples
    // hold a whole number of cycles, so the tone sits on one bin of their spectrum.
    let dt = 1.0 / 1024.0;
    let keep = 1 << 14;
    let k_tone = (keep as f64 * dt * wn / (2.0 * PI)).round();
    let w = 2.0 * PI * k_tone / (keep as f64 * dt);
    let n = (30.0 / dt) as usize;
    let ag: Vec<f64> = (0..n).map(|i| 0.05 * (w * i as f64 * dt).sin()).collect();
    let rec = Record::from_samples(dt, ag, "sine at fn", Units::G).unwrap();
    for g in [0.5, 0.8, 0.95, 1.0] {
        let mut cfg = with_factor(&base, "correction_gain", g).unwrap();
        cfg.controller.rate_hz = 1.0 / dt;
        let out = run(&rec, &cfg, "g").unwrap();
        let a_sig = &out.signals.actuators[0];
        let len = a_sig.force.len();
        let s = force_spectra(
            &a_sig.force_cmd[len - keep..],
            &a_sig.force[len - keep..],
            out.signals.dt,
        );
        let measured = s.ratio[k_tone as usize];
        let z_re = k - m * w * w;
        let z_im = c * w;
        // a Z / ((i w + a) Z + (1 - g) kh i w)
        let (num_re, num_im) = (a * z_re, a * z_im);
        let den_re = a * z_re - w * z_im;
        let den_im = w * z_re + a * z_im + (1.0 - g) * kh * w;
        let expected =
            ((num_re * num_re + num_im * num_im) / (den_re * den_re + den_im * den_im)).sqrt();
        assert!(
            (measured / expected - 1.0).abs() < 0.01,
            "g = {g}: {measured} against the closed form {expected}"
        );
    }
    // The same factor through a config: with_factor sets the key the study names.
    assert_eq!(
        with_factor(&base, "correction_gain", 0.7)
            .unwrap()
            .controller
            .correction_gain,
        0.7
    );
}

#[test]
fn the_assumed_structure_scales_default_to_the_true_structure_and_reject_bad_values() {
    let rec = elcentro(3.0);
    let mut base = LabConfig::default();
    base.controller.velocity_source = eft_core::VelocitySource::Precorrected;
    let plain = run(&rec, &base, "p").unwrap();
    let exact = with_factor(&base, "assumed_stiffness", 1.0).unwrap();
    assert_eq!(run(&rec, &exact, "p").unwrap().signals, plain.signals);
    // A wrong stiffness changes what the controller does, not the reference the metrics
    // compare with: the expected displacement stays the true structure's.
    let soft = with_factor(&base, "assumed_stiffness", 0.8).unwrap();
    let out = run(&rec, &soft, "p").unwrap();
    assert_eq!(
        out.signals.masses[0].x_expected,
        plain.signals.masses[0].x_expected
    );
    assert_ne!(
        out.signals.actuators[0].force,
        plain.signals.actuators[0].force
    );
    for (factor, bad) in [("assumed_stiffness", 0.0), ("assumed_damping", -0.1)] {
        let cfg = with_factor(&base, factor, bad).unwrap();
        let e = run(&rec, &cfg, "p").unwrap_err().to_string();
        assert!(e.contains(&format!("controller.{factor}_scale")), "{e}");
    }
}
