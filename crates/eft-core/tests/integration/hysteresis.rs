//! Hysteretic stories: the bilinear backbone and unloading, Bouc-Wen's limit, and EFT of a
//! yielding specimen (the effective force does not depend on the structure's nonlinearity).

use crate::common;

use eft_core::{
    Config, Correction, FlowLaw, GroundMotion, Integrator, Limits, Record, StoryLaw, Timing, Valve,
};

/// Integrate z along a drift history with small explicit steps; returns the story forces.
fn forces(law: StoryLaw, k: f64, drifts: &[f64]) -> Vec<f64> {
    let mut z = 0.0;
    let mut out = vec![law.force(k, drifts[0], z)];
    for w in drifts.windows(2) {
        let du = w[1] - w[0];
        z = law.project(z + law.z_rate(du, z));
        out.push(law.force(k, w[1], z));
    }
    out
}

fn ramp(from: f64, to: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| from + (to - from) * i as f64 / n as f64)
        .collect()
}

#[test]
fn bilinear_story_follows_its_backbone_and_unloads_elastically() {
    let (k, uy, r) = (10e6, 0.004, 0.1);
    let law = StoryLaw::Bilinear {
        post_yield_ratio: r,
        yield_drift: uy,
    };
    let mut path = ramp(0.0, 3.0 * uy, 3000);
    path.extend(ramp(3.0 * uy, -3.0 * uy, 6000).into_iter().skip(1));
    let f = forces(law, k, &path);
    // Loading: k u below yield, k uy + r k (u - uy) above.
    for (u, fi) in path.iter().zip(&f).take(3001) {
        let want = if *u <= uy {
            k * u
        } else {
            k * uy + r * k * (u - uy)
        };
        assert!((fi - want).abs() < 1e-6 * k * uy, "u {u}: {fi} vs {want}");
    }
    // Unloading from 3 uy: elastic with slope k for a drop of 2 uy in force ...
    let peak = k * uy + r * k * 2.0 * uy;
    // z runs from +uy down to -uy over 2 uy of unloading drift.
    let u_elastic = uy;
    for (u, fi) in path.iter().zip(&f).skip(3001) {
        if *u > u_elastic {
            let want = peak - k * (3.0 * uy - u);
            assert!(
                (fi - want).abs() < 1e-6 * k * uy,
                "unloading u {u}: {fi} vs {want}"
            );
        }
    }
    // ... then the lower branch: -k uy + r k (u + uy) (kinematic hardening).
    let last = *f.last().unwrap();
    let want = r * k * (-3.0 * uy) - (1.0 - r) * k * uy;
    assert!((last - want).abs() < 1e-6 * k * uy, "{last} vs {want}");
}

#[test]
fn bouc_wen_with_a_sharp_transition_approaches_bilinear() {
    let (k, uy, r) = (10e6, 0.004, 0.05);
    let path = ramp(0.0, 4.0 * uy, 40_000);
    let bl = forces(
        StoryLaw::Bilinear {
            post_yield_ratio: r,
            yield_drift: uy,
        },
        k,
        &path,
    );
    let bw = forces(
        StoryLaw::BoucWen {
            post_yield_ratio: r,
            yield_drift: uy,
            exponent: 25.0,
            beta_share: 0.5,
        },
        k,
        &path,
    );
    let gap = bl
        .iter()
        .zip(&bw)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(gap < 0.05 * k * uy, "largest gap {gap} N");
    // A smooth one (n = 1) yields gradually: below the bilinear force once z is nonzero.
    let soft = forces(
        StoryLaw::BoucWen {
            post_yield_ratio: r,
            yield_drift: uy,
            exponent: 1.0,
            beta_share: 0.5,
        },
        k,
        &path,
    );
    assert!(soft.iter().zip(&bl).skip(2).all(|(s, b)| s < b));
}

#[test]
fn eft_of_a_yielding_specimen_reproduces_its_base_excited_response() {
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.plant.structure.stories[0].law = StoryLaw::Bilinear {
        post_yield_ratio: 0.1,
        yield_drift: 0.003,
    };
    cfg.clock.timing = Timing::Analog;
    cfg.controllers[0].feedforward = true;
    cfg.integrator = Integrator::Auto;
    cfg.limits = [Limits::NONE];
    let n = 12 * 4096;
    let samples = common::run(&cfg, GroundMotion::new(record, [7940.0]).unwrap(), n);
    let (mut x, mut v, mut acc) = (vec![[0.0]; n], vec![[0.0]; n], vec![[0.0]; n]);
    eft_core::offline::expected_response(
        &cfg.plant.structure,
        &record,
        1.0 / 4096.0,
        4,
        &mut x,
        &mut v,
        &mut acc,
    )
    .unwrap();
    let got: Vec<f64> = samples.iter().map(|s| s.x[0]).collect();
    let want: Vec<f64> = x.iter().map(|x| x[0]).collect();
    // It yielded (peak drift beyond uy) and the EFT displacement follows the expected one.
    assert!(want.iter().any(|x| x.abs() > 0.003));
    let err = common::normalised_error(&got, &want);
    assert!(err < 1.0, "normalised displacement error {err}%");
    assert!(!samples[0].tripped);
}
