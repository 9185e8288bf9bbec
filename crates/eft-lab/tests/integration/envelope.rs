//! The Fig. 5 servovalve sizing analysis against independent numbers: the catalogue of
//! docs/model.md recomputed here from the ratings, hand-computed points of eq. 5,
//! the published facts of records/README.md (peak relative velocity 0.233 m/s, PGA
//! 0.31882 g) and the paper's statements about the first 2 s of El Centro.

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::config::{LabConfig, ValveConfig};
use eft_lab::envelope::{
    CATALOGUE, DEFAULT_ALPHA, EnvelopeReport, ValveEnvelope, ValveVerdict, analyse,
    analyse_catalogue, catalogue, check, demand,
};
use eft_lab::error::LabError;
use proptest::prelude::*;

/// Standard gravity (m/s^2).
const G: f64 = 9.80665;
/// One US gallon per minute (m^3/s).
const GPM: f64 = 3.785411784e-3 / 60.0;
/// The rating drop, 1000 psi (Pa).
const PD: f64 = 6894757.293168;
/// The paper's actuator: piston area (m^2) and supply pressure (Pa).
const AREA: f64 = 0.0174;
const PS: f64 = 17.2e6;
/// The paper's SDOF mass (kg).
const MASS: f64 = 7940.0;
/// PGA of records/elcentro.csv (g), from records/README.md.
const PGA_G: f64 = 0.31882;
/// Peak relative velocity of the paper's SDOF under records/elcentro.csv (m/s), README.
const PEAK_VELOCITY: f64 = 0.233;

fn elcentro() -> Record {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records/elcentro.csv");
    match read(&path, &ReadOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("elcentro.csv: {e}"),
    }
}

/// The paper's configuration, written out here rather than taken from the presets.
fn paper_config() -> LabConfig {
    let mut c = LabConfig::default();
    c.specimen.masses_kg = vec![MASS];
    c.specimen.story_stiffness_n_per_m = vec![11.8e6];
    c.specimen.story_damping_n_s_per_m = vec![12.2e3];
    c.actuator.area_m2 = AREA;
    c.actuator.supply_pressure_pa = PS;
    c
}

fn ok<T>(r: Result<T, LabError>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

/// The key of a `LabError::Field`, or a panic.
fn field_key<T: std::fmt::Debug>(r: Result<T, LabError>) -> String {
    match r {
        Err(LabError::Field { key, .. }) => key,
        other => panic!("expected a field error, got {other:?}"),
    }
}

fn verdict<'a>(report: &'a EnvelopeReport, name: &str) -> &'a ValveVerdict {
    match report.valves.iter().find(|v| v.name == name) {
        Some(v) => v,
        None => panic!("no verdict for {name}"),
    }
}

/// alpha v_max = alpha ks sqrt(ps / pd) / A for a rating in gal/min (m/s), eq. 6.
fn usable_velocity(gpm: f64) -> f64 {
    DEFAULT_ALPHA * gpm * GPM * (PS / PD).sqrt() / AREA
}

fn paper_envelope(gpm: f64) -> ValveEnvelope {
    let mut valve = ValveConfig::gpm90();
    valve.preset = "custom".into();
    valve.rated_flow_gpm = gpm;
    ok(ValveEnvelope::new(
        &valve,
        &paper_config().actuator,
        DEFAULT_ALPHA,
    ))
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

/// Grid points per record interval of the module's demand for a 0.02 s record.
const SUB: usize = 82;

/// The demand of the paper's SDOF from the exact solution of `m x'' + c x' + k x = -m ag`
/// with `ag` linear between samples (the paper's "piecewise-linear analysis"), evaluated
/// in closed form at `SUB` points per record interval; independent of the module's RK4.
struct ExactDemand {
    dt: f64,
    force: Vec<f64>,
    velocity: Vec<f64>,
}

fn exact_demand(rec: &Record) -> ExactDemand {
    let (m, k, c) = (MASS, 11.8e6, 12.2e3);
    let w = (k / m).sqrt();
    let zeta = c / (2.0 * m * w);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let ag = rec.accel();
    let h = rec.dt();
    let (mut x0, mut v0) = (0.0_f64, 0.0_f64);
    let mut force = vec![-m * ag[0]];
    let mut velocity = vec![0.0];
    for i in 0..ag.len() - 1 {
        let p0 = -m * ag[i];
        let slope = -m * (ag[i + 1] - ag[i]) / h;
        // Particular solution (p0 + slope t)/k - c slope/k^2; the rest is homogeneous.
        let xp0 = p0 / k - c * slope / (k * k);
        let vp = slope / k;
        let a = x0 - xp0;
        let b = (v0 - vp + zeta * w * a) / wd;
        let at = |t: f64| {
            let (e, cs, sn) = ((-zeta * w * t).exp(), (wd * t).cos(), (wd * t).sin());
            let x = (p0 + slope * t) / k - c * slope / (k * k) + e * (a * cs + b * sn);
            let v = vp + e * ((-zeta * w * a + wd * b) * cs + (-zeta * w * b - wd * a) * sn);
            (x, v)
        };
        for j in 1..=SUB {
            let t = h * j as f64 / SUB as f64;
            let (_, v) = at(t);
            force.push(p0 + slope * t);
            velocity.push(v);
        }
        (x0, v0) = at(h);
    }
    ExactDemand {
        dt: h / SUB as f64,
        force,
        velocity,
    }
}

/// The margin written out by hand: eq. 5 against sgn(v) F, and |F| <= f_max.
fn hand_margin(f: f64, v: f64, gpm: f64) -> f64 {
    let f_max = AREA * PS;
    if v == 0.0 {
        return f_max - f.abs();
    }
    let r = v / usable_velocity(gpm);
    (f_max * (1.0 - r * r) - v.signum() * f).min(f_max - f.abs())
}

impl ExactDemand {
    fn first_exceedance(&self, gpm: f64) -> Option<f64> {
        (0..self.force.len())
            .find(|&k| hand_margin(self.force[k], self.velocity[k], gpm) < 0.0)
            .map(|k| k as f64 * self.dt)
    }

    fn worst_margin(&self, gpm: f64) -> f64 {
        (0..self.force.len())
            .map(|k| hand_margin(self.force[k], self.velocity[k], gpm))
            .fold(f64::INFINITY, f64::min)
    }

    fn max_required_opening(&self, gpm: f64) -> f64 {
        let q_max = gpm * GPM * (PS / PD).sqrt();
        (0..self.force.len())
            .map(|k| {
                let (f, v) = (self.force[k], self.velocity[k]);
                AREA * v.abs() / (q_max * (1.0 - v.signum() * f / (AREA * PS)).sqrt())
            })
            .fold(0.0, f64::max)
    }

    fn peak_velocity(&self) -> f64 {
        self.velocity.iter().fold(0.0, |a, v| a.max(v.abs()))
    }
}

#[test]
fn catalogue_matches_physics_md_table() {
    // docs/model.md: q_max 1.49, 2.99, 8.98 L/s; A ps = 299 kN.
    let names: Vec<String> = catalogue().into_iter().map(|v| v.preset).collect();
    assert_eq!(names, CATALOGUE);
    let act = paper_config().actuator;
    // (gal/min, ks in L/s, q_max in L/s) as tabulated. The table's 8.98 L/s for 90 gpm is
    // a rounding slip: 5.678 L/s x sqrt(17.2 MPa / 6.895 MPa) = 8.968 L/s.
    for (valve, (gpm, ks_lps, q_lps)) in catalogue().iter().zip([
        (15.0, 0.946, 1.49),
        (30.0, 1.893, 2.99),
        (90.0, 5.678, 8.98),
    ]) {
        assert!((gpm * GPM * 1e3 - ks_lps).abs() < 0.0005);
        let e = ok(ValveEnvelope::new(valve, &act, DEFAULT_ALPHA));
        assert_eq!(e.rated_flow_gpm, gpm);
        let q = gpm * GPM * (PS / PD).sqrt();
        assert!(close(e.q_max_m3_per_s, q, 1e-12), "{} q_max", e.name);
        assert!(
            (e.q_max_m3_per_s * 1e3 - q_lps).abs() < 0.015,
            "{} table",
            e.name
        );
        assert!(close(e.f_max_n, AREA * PS, 1e-12));
        assert!((e.f_max_n / 1e3 - 299.0).abs() < 0.5);
        assert!(close(e.v_max_m_per_s, q / AREA, 1e-12));
        assert!(close(e.usable_velocity(), usable_velocity(gpm), 1e-12));
    }
}

#[test]
fn eq5_at_hand_computed_points() {
    let e = paper_envelope(30.0);
    let (f, u) = (AREA * PS, usable_velocity(30.0));
    assert_eq!(e.force_at(0.0), e.f_max_n);
    assert!(close(e.force_at(0.0), f, 1e-12));
    assert!(e.force_at(u).abs() < 1e-9 * f);
    assert!(e.force_at(-u).abs() < 1e-9 * f);
    assert!(close(e.force_at(0.5 * u), 0.75 * f, 1e-12));
    assert!(close(e.force_at(-0.5 * u), -0.75 * f, 1e-12));
    assert!(close(e.force_at(2.0 * u), -3.0 * f, 1e-12));
    // At v = 0 the margin is f_max - |F|; at alpha v_max with zero force it is zero.
    assert!(close(e.margin(0.25 * f, 0.0), 0.75 * f, 1e-12));
    assert!(close(e.margin(-0.25 * f, 0.0), 0.75 * f, 1e-12));
    assert!(e.margin(0.0, u).abs() < 1e-9 * f);
    assert!(e.margin(0.0, -u).abs() < 1e-9 * f);
    assert!(e.contains(f, 0.0) && !e.contains(1.0001 * f, 0.0));
    // Required opening: A v / q_max at zero force; alpha exactly on the parabola.
    let q = 30.0 * GPM * (PS / PD).sqrt();
    let Some(a0) = e.required_opening(0.0, 0.1) else {
        panic!("opening undefined at zero force")
    };
    assert!(close(a0, AREA * 0.1 / q, 1e-12));
    let Some(a_edge) = e.required_opening(0.75 * f, 0.5 * u) else {
        panic!("opening undefined on the parabola")
    };
    assert!(close(a_edge, DEFAULT_ALPHA, 1e-12));
    assert_eq!(e.required_opening(0.5 * f, 0.0), Some(0.0));
    assert_eq!(e.required_opening(f, 0.01), None);
    assert_eq!(e.required_opening(-1.5 * f, 0.01), None);
}

#[test]
fn margin_sign_in_all_four_quadrants() {
    let e = paper_envelope(15.0);
    let (f, u) = (e.f_max_n, e.usable_velocity());
    // (force / f_max, velocity / (alpha v_max), expected margin / f_max), by hand.
    let cases = [
        // I: v > 0, F > 0 (the actuator does work): capacity 0.75 at half speed.
        (0.5, 0.5, 0.25),
        (0.8, 0.5, -0.05),
        (0.1, 1.1, -0.31),
        // III: v < 0, F < 0, the mirror image.
        (-0.5, -0.5, 0.25),
        (-0.8, -0.5, -0.05),
        (-0.1, -1.1, -0.31),
        // II: v < 0, F > 0 (the load assists): F >= f_max (r^2 - 1) = 0.44 at r = 1.2.
        (0.6, -1.2, 0.16),
        (0.2, -1.2, -0.24),
        // ... and the pressure bound |F| <= f_max.
        (1.2, -0.5, -0.2),
        // IV: v > 0, F < 0, the mirror image of II.
        (-0.6, 1.2, 0.16),
        (-0.2, 1.2, -0.24),
        (-1.2, 0.5, -0.2),
    ];
    for (fr, vr, want) in cases {
        let m = e.margin(fr * f, vr * u) / f;
        assert!(
            (m - want).abs() < 1e-12,
            "F = {fr} f_max, v = {vr} u: margin {m}, want {want}"
        );
        assert_eq!(e.contains(fr * f, vr * u), want >= 0.0);
        if let Some(a) = e.required_opening(fr * f, vr * u) {
            assert_eq!(a <= DEFAULT_ALPHA, want >= 0.0, "opening {a} at {fr}, {vr}");
        } else {
            assert!(want < 0.0);
        }
    }
}

#[test]
fn curve_and_boundary_lie_on_the_envelope() {
    let e = paper_envelope(90.0);
    let c = e.curve(101);
    assert_eq!(c.velocity_m_per_s.len(), 101);
    assert!(close(c.velocity_m_per_s[0], -e.usable_velocity(), 1e-12));
    assert!(close(c.velocity_m_per_s[100], e.usable_velocity(), 1e-12));
    assert_eq!(c.velocity_m_per_s[50], 0.0);
    assert_eq!(c.force_n[50], e.f_max_n);
    assert!(c.force_n[0].abs() < 1e-9 * e.f_max_n && c.force_n[100].abs() < 1e-9 * e.f_max_n);
    let b = e.boundary(64);
    assert_eq!(b.force_n.len(), 129);
    assert_eq!(
        (b.velocity_m_per_s[0], b.force_n[0]),
        (b.velocity_m_per_s[128], b.force_n[128])
    );
    let top = 2f64.sqrt() * e.usable_velocity();
    assert!(close(b.velocity_m_per_s[63], top, 1e-12));
    assert!(close(b.velocity_m_per_s[127], -top, 1e-12));
    for (&v, &f) in b.velocity_m_per_s.iter().zip(b.force_n.iter()) {
        assert!(e.margin(f, v).abs() < 1e-9 * e.f_max_n, "({v}, {f})");
    }
}

#[test]
fn elcentro_full_record_needs_the_90_gpm_valve() {
    let rec = elcentro();
    let report = ok(analyse_catalogue(&rec, &paper_config()));
    let f_max = AREA * PS;
    let peak_force = MASS * PGA_G * G;
    // Analytic verdicts. Sufficient for adequacy: every point has |v| <= peak |v| and
    // |F| <= m PGA, so the margin is >= f_max (1 - vpk^2/u^2) - m PGA.
    // Sufficient for inadequacy: at the time of peak |v| the margin is at most
    // f_max (1 - vpk^2/u^2) + m PGA.
    for (name, gpm) in [("15gpm", 15.0), ("30gpm", 30.0), ("90gpm", 90.0)] {
        let u = usable_velocity(gpm);
        let low = f_max * (1.0 - (PEAK_VELOCITY / u).powi(2)) - peak_force;
        let high = f_max * (1.0 - (PEAK_VELOCITY / u).powi(2)) + peak_force;
        let v = verdict(&report, name);
        if gpm == 90.0 {
            assert!(low > 0.0, "analytic: 90 gpm adequate");
            assert!(v.adequate && v.first_exceedance_s.is_none(), "{v:?}");
            assert!(v.worst_margin_n >= low * 0.99);
            assert!(v.max_required_opening.is_some_and(|a| a <= DEFAULT_ALPHA));
        } else {
            assert!(high < 0.0, "analytic: {name} inadequate");
            assert!(!v.adequate && v.first_exceedance_s.is_some(), "{v:?}");
            assert!(
                v.worst_margin_n <= high * 0.99,
                "{name}: {}",
                v.worst_margin_n
            );
            assert!(v.max_required_opening.is_some_and(|a| a > DEFAULT_ALPHA));
            assert!(v.time_outside_s > 0.0);
        }
        assert!(v.worst_margin_fraction == v.worst_margin_n / v.f_max_n);
        // Peak demands: m PGA exactly (a record sample is a grid point), |v| per README.
        assert!(
            close(v.peak_force_n, peak_force, 1e-4),
            "{}",
            v.peak_force_n
        );
        assert!(close(v.peak_force_fraction, peak_force / f_max, 1e-4));
        assert!((v.peak_velocity_m_per_s - PEAK_VELOCITY).abs() < 0.0015);
        assert!(close(
            v.peak_flow_m3_per_s,
            AREA * v.peak_velocity_m_per_s,
            1e-12
        ));
        assert!(close(
            v.peak_flow_fraction,
            AREA * v.peak_velocity_m_per_s / (gpm * GPM * (PS / PD).sqrt()),
            1e-12
        ));
    }
    // The same verdicts, times and margins from the exact solution and the hand margin.
    let exact = exact_demand(&rec);
    for v in &report.valves {
        let (te, we) = (
            exact.first_exceedance(v.rated_flow_gpm),
            exact.worst_margin(v.rated_flow_gpm),
        );
        assert_eq!(v.first_exceedance_s.is_some(), te.is_some(), "{}", v.name);
        if let (Some(t), Some(te)) = (v.first_exceedance_s, te) {
            assert!((t - te).abs() <= 2.0 * exact.dt, "{}: {t} vs {te}", v.name);
        }
        assert!((v.worst_margin_n - we).abs() < 1e-4 * f_max, "{}", v.name);
    }
    assert_eq!(report.smallest_adequate.as_deref(), Some("90gpm"));
    assert_eq!(report.record.npts, 1560);
    assert_eq!(report.record.dt_s, 0.02);
    assert!(close(report.record.pga_m_per_s2, PGA_G * G, 1e-9));
    assert!(report.demand_dt_s <= 1.0 / 4096.0);
    assert_eq!(report.masses_kg, vec![MASS]);
}

#[test]
fn elcentro_first_two_seconds_against_the_paper() {
    // The paper (Fig. 5, 2 s El Centro segment): the 15 gpm valve leaves the envelope
    // "approximately 1.75 s" into the loading function; the 30 gpm valve stays inside for
    // the whole 2 s; longer segments leave the 30 gpm envelope too.
    //
    // For the first 2 s of records/elcentro.csv the physics does NOT give the 1.75 s: the
    // exact piecewise-linear response (computed here, independently of the module) peaks
    // at about 0.058 m/s within 0-2 s, below alpha v_max = 0.0687 m/s of the 15 gpm valve,
    // so it needs at most about 69 % opening and stays inside. The 15 gpm valve first
    // leaves at 2.44 s, just after the segment, and the 30 gpm valve at 2.53 s. The test
    // pins what the physics gives and the parts of the paper's statement it reproduces.
    let full = elcentro();
    let rec = ok(full.segment(0.0, 2.0).map_err(LabError::from));
    assert_eq!(rec.npts(), 101);
    let report = ok(analyse_catalogue(&rec, &paper_config()));
    let exact = exact_demand(&rec);
    // The paper's second statement: 30 gpm inside for the whole 2 s segment.
    let v30 = verdict(&report, "30gpm");
    assert!(v30.adequate && v30.first_exceedance_s.is_none(), "{v30:?}");
    assert!(exact.first_exceedance(30.0).is_none());
    // 15 gpm: the module agrees with the exact solution (inside, opening below alpha).
    let v15 = verdict(&report, "15gpm");
    assert_eq!(v15.first_exceedance_s, exact.first_exceedance(15.0));
    assert!(v15.adequate && v15.first_exceedance_s.is_none(), "{v15:?}");
    let open = exact.max_required_opening(15.0);
    assert!((0.6..DEFAULT_ALPHA).contains(&open), "exact opening {open}");
    assert!(
        v15.max_required_opening
            .is_some_and(|a| (a - open).abs() < 1e-4)
    );
    assert!(exact.peak_velocity() < usable_velocity(15.0));
    assert_eq!(report.smallest_adequate.as_deref(), Some("15gpm"));
    assert_eq!(report.record.processing.len(), 1);
    // Over the whole record the 15 gpm valve leaves first, within 0.5 s after the
    // segment, and the 30 gpm valve after it ("longer segments" in the paper).
    let long = ok(analyse_catalogue(&full, &paper_config()));
    let exact_full = exact_demand(&full);
    let (Some(t15), Some(t30)) = (
        verdict(&long, "15gpm").first_exceedance_s,
        verdict(&long, "30gpm").first_exceedance_s,
    ) else {
        panic!("15 and 30 gpm should leave the envelope over the whole record")
    };
    assert!(
        (2.0..2.5).contains(&t15) && t30 > t15,
        "15: {t15} s, 30: {t30} s"
    );
    let dt = 0.02 / 82.0;
    for (t, gpm) in [(t15, 15.0), (t30, 30.0)] {
        let Some(te) = exact_full.first_exceedance(gpm) else {
            panic!("exact: {gpm} gpm stays inside")
        };
        assert!(
            (t - te).abs() <= 2.0 * dt,
            "{gpm} gpm: {t} s vs exact {te} s"
        );
    }
}

#[test]
fn a_strong_enough_record_defeats_even_the_90_gpm_valve() {
    let rec = elcentro();
    let cfg = paper_config();
    let base = ok(analyse_catalogue(&rec, &cfg));
    let scaled = ok(analyse_catalogue(
        &ok(rec.scale(10.0).map_err(LabError::from)),
        &cfg,
    ));
    let (b, s) = (verdict(&base, "90gpm"), verdict(&scaled, "90gpm"));
    assert!(b.adequate);
    assert!(!s.adequate && s.worst_margin_n < 0.0);
    // The structure is linear: force and velocity scale exactly with the record.
    assert!(close(
        s.peak_velocity_m_per_s,
        10.0 * b.peak_velocity_m_per_s,
        1e-9
    ));
    assert!(close(s.peak_force_n, 10.0 * b.peak_force_n, 1e-9));
    // 10 x 0.233 m/s is far beyond alpha v_max = 0.413 m/s of the 90 gpm valve.
    assert!(s.peak_velocity_m_per_s > 5.0 * usable_velocity(90.0));
    assert_eq!(scaled.smallest_adequate, None);
}

#[test]
fn demand_is_the_effective_force_and_the_expected_velocity() {
    let rec = elcentro();
    let d = ok(demand(&rec, &paper_config()));
    // 0.02 s split into ceil(0.02 * 4096) = 82 steps.
    assert!(close(d.dt_s, 0.02 / 82.0, 1e-15));
    assert_eq!(d.time_s.len(), 1559 * 82 + 1);
    assert_eq!(d.actuators.len(), 1);
    let c = &d.actuators[0];
    assert_eq!(c.mass_kg, MASS);
    assert_eq!(c.force_n.len(), d.time_s.len());
    assert_eq!(c.velocity_m_per_s.len(), d.time_s.len());
    assert_eq!(c.velocity_m_per_s[0], 0.0);
    for (k, &a) in rec.accel().iter().enumerate() {
        assert!((c.force_n[82 * k] + MASS * a).abs() < 1e-9 * MASS * PGA_G * G);
    }
    // The expected velocity against the exact piecewise-linear solution.
    let exact = exact_demand(&rec);
    assert_eq!(exact.velocity.len(), c.velocity_m_per_s.len());
    let err = exact
        .velocity
        .iter()
        .zip(&c.velocity_m_per_s)
        .fold(0.0_f64, |e, (a, b)| e.max((a - b).abs()));
    assert!(err < 1e-6, "max velocity error {err} m/s");
    assert!((exact.peak_velocity() - PEAK_VELOCITY).abs() < 0.0015);
    // Halfway between samples the record is linear.
    let mid = -MASS * 0.5 * (rec.accel()[10] + rec.accel()[11]);
    assert!((c.force_n[82 * 10 + 41] - mid).abs() < 1e-9 * MASS * PGA_G * G);
}

#[test]
fn two_masses_get_one_actuator_each() {
    let rec = ok(elcentro().segment(0.0, 5.0).map_err(LabError::from));
    let mut cfg = paper_config();
    cfg.specimen.masses_kg = vec![MASS, 0.5 * MASS];
    cfg.specimen.story_stiffness_n_per_m = vec![11.8e6, 11.8e6];
    cfg.specimen.story_damping_n_s_per_m = vec![12.2e3, 12.2e3];
    let d = ok(demand(&rec, &cfg));
    assert_eq!(d.actuators.len(), 2);
    for (f0, f1) in d.actuators[0].force_n.iter().zip(&d.actuators[1].force_n) {
        assert!((f1 - 0.5 * f0).abs() <= 1e-12 * f0.abs());
    }
    let v = check(&d, &paper_envelope(15.0));
    assert_eq!(v.actuators.len(), 2);
    assert_eq!(v.adequate, v.actuators.iter().all(|a| a.adequate));
    let worst = v
        .actuators
        .iter()
        .map(|a| a.worst_margin_n)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(v.worst_margin_n, worst);
    assert_eq!(
        v.worst_margin_n,
        v.actuators[v.worst_actuator].worst_margin_n
    );
    let peak_v = v
        .actuators
        .iter()
        .map(|a| a.peak_velocity_m_per_s)
        .fold(0.0, f64::max);
    assert_eq!(v.peak_velocity_m_per_s, peak_v);
}

#[test]
fn report_round_trips_through_json() {
    let rec = ok(elcentro().segment(0.0, 2.0).map_err(LabError::from));
    let report = ok(analyse_catalogue(&rec, &paper_config()));
    let json = match serde_json::to_string_pretty(&report) {
        Ok(j) => j,
        Err(e) => panic!("{e}"),
    };
    for key in [
        "\"first_exceedance_s\"",
        "\"worst_margin_n\"",
        "\"peak_flow_m3_per_s\"",
        "\"q_max_m3_per_s\"",
        "\"pga_m_per_s2\"",
        "\"alpha\": 0.8",
    ] {
        assert!(json.contains(key), "{key} missing");
    }
    let back: EnvelopeReport = match serde_json::from_str(&json) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    // Floats may move by an ulp through serde_json's default parser: compare the trees.
    let (a, b) = (serde_json::to_value(&back), serde_json::from_str(&json));
    let (Ok(a), Ok(b)) = (a, b) else {
        panic!("json values")
    };
    let b: serde_json::Value = b;
    assert_eq!(a, b);
    assert_eq!(back.valves.len(), 3);
    assert_eq!(back.record, report.record);
    assert_eq!(
        back.valves.iter().map(|v| v.adequate).collect::<Vec<_>>(),
        report.valves.iter().map(|v| v.adequate).collect::<Vec<_>>()
    );
}

#[test]
fn bad_inputs_name_the_field() {
    let rec = ok(elcentro().segment(0.0, 1.0).map_err(LabError::from));
    let cfg = paper_config();
    let valves = catalogue();
    for alpha in [0.0, -0.5, 1.01, f64::NAN, f64::INFINITY] {
        assert_eq!(field_key(analyse(&rec, &cfg, &valves, alpha)), "alpha");
        assert_eq!(
            field_key(ValveEnvelope::new(&valves[0], &cfg.actuator, alpha)),
            "alpha"
        );
    }
    let mut bad = valves.clone();
    bad[1].rated_flow_gpm = 0.0;
    assert_eq!(
        field_key(analyse(&rec, &cfg, &bad, 0.8)),
        "valves[1].rated_flow_gpm"
    );
    assert_eq!(
        field_key(ValveEnvelope::new(&bad[1], &cfg.actuator, 0.8)),
        "valve.rated_flow_gpm"
    );
    let mut bad = valves.clone();
    bad[2].rating_drop_pa = f64::NAN;
    assert_eq!(
        field_key(analyse(&rec, &cfg, &bad, 0.8)),
        "valves[2].rating_drop_pa"
    );
    let mut c = cfg.clone();
    c.actuator.area_m2 = 0.0;
    assert_eq!(
        field_key(analyse(&rec, &c, &valves, 0.8)),
        "actuator.area_m2"
    );
    let mut c = cfg.clone();
    c.actuator.supply_pressure_pa = -1.0;
    assert_eq!(
        field_key(analyse(&rec, &c, &valves, 0.8)),
        "actuator.supply_pressure_pa"
    );
    let mut c = cfg.clone();
    c.specimen.masses_kg = vec![-1.0];
    assert_eq!(
        field_key(analyse(&rec, &c, &valves, 0.8)),
        "specimen.masses_kg"
    );
    let mut c = cfg.clone();
    c.specimen.masses_kg = vec![1.0; 11];
    assert_eq!(field_key(demand(&rec, &c)), "specimen.masses_kg");
    let mut c = cfg.clone();
    c.specimen.story_stiffness_n_per_m = vec![];
    assert_eq!(
        field_key(demand(&rec, &c)),
        "specimen.story_stiffness_n_per_m"
    );
    // The valve section of the configuration is ignored, however bad.
    let mut c = cfg.clone();
    c.valve.rated_flow_gpm = -3.0;
    assert!(analyse(&rec, &c, &valves, 0.8).is_ok());
    // No valves: an empty but valid report.
    let r = ok(analyse(&rec, &cfg, &[], 0.8));
    assert!(r.valves.is_empty() && r.smallest_adequate.is_none());
}

proptest! {
    /// Inside the envelope exactly when the required opening is at most alpha.
    #[test]
    fn margin_agrees_with_the_required_opening(
        fr in -1.0f64..1.0,
        vr in -2.0f64..2.0,
        alpha in 0.05f64..=1.0,
    ) {
        let mut valve = ValveConfig::gpm90();
        valve.rated_flow_gpm = 30.0;
        let e = ok(ValveEnvelope::new(&valve, &paper_config().actuator, alpha));
        let (f, v) = (fr * e.f_max_n, vr * e.v_max_m_per_s);
        let m = e.margin(f, v);
        prop_assert!(m.is_finite());
        if m.abs() > 1e-9 * e.f_max_n {
            match e.required_opening(f, v) {
                Some(a) => prop_assert_eq!(a <= alpha, m > 0.0),
                None => prop_assert!(m < 0.0),
            }
        }
    }
}
