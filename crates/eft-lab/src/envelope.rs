//! Servovalve sizing: the force-velocity envelope of the paper's Fig. 5 (eqs. 5-6).
//!
//! Before a test one asks whether the hydraulic system can deliver the power the motion
//! demands. For each actuator `i` the demand is the curve `(f_cmd_i(t), v_i(t))`: the
//! effective force `f_cmd_i = -m_i ag(t)` it must apply while its piston moves with the
//! expected velocity `v_i(t)` of the base-excited structure (docs/model.md). A valve
//! is adequate when every point of that curve lies inside the actuator's force-velocity
//! envelope.
//!
//! # The envelope
//!
//! With the full supply pressure across the piston the actuator pushes `f_max = A ps`; with
//! the full supply pressure across the valve the piston moves at `v_max = q_max / A`, where
//! `q_max = ks sqrt(ps / pd)` (eq. 6: rated flow `ks` at the rating drop `pd`). Eq. 5 is
//!
//! ```text
//! f(v) = sgn(v) f_max (1 - v^2 / (alpha^2 v_max^2))
//! ```
//!
//! with `alpha` the largest spool opening one counts on (the paper's conservative 0.8,
//! [`DEFAULT_ALPHA`]). It follows from the nonlinear flow law (eq. 13) in steady state:
//! `q = A v` and `F = A p` give `A v = q_max a sqrt(1 - sgn(v) F / f_max)` for the spool
//! opening `a`, so the actuator can push `F` while moving at `v` iff it needs no more than
//! `alpha`:
//!
//! ```text
//! sgn(v) F <= f_max (1 - v^2 / (alpha^2 v_max^2))      (for v = 0: |F| <= f_max)
//! ```
//!
//! and, because the load pressure can never exceed the supply pressure, `|F| <= f_max`.
//! That second condition only bites in the quadrants where the force opposes the velocity
//! (`sgn(v) F < 0`) and the force alone exceeds `f_max`; without it a force of any size
//! opposing a slow motion would pass, while the same force at `v = 0` fails. The
//! feasible region is therefore the S-shaped set bounded by the two parabolas of eq. 5 and
//! the lines `F = +-f_max` ([`ValveEnvelope::boundary`]).
//!
//! The **margin** of a demand point is how much force is left,
//!
//! ```text
//! margin = min(f_max (1 - v^2 / (alpha^2 v_max^2)) - sgn(v) F,  f_max - |F|)    (N)
//! ```
//!
//! (`f_max - |F|` at `v = 0`); it is `>= 0` exactly inside the envelope. Where
//! `|F| <= f_max` and `sgn(v) F < f_max` the **required opening**
//! `alpha_req = A |v| / (q_max sqrt(1 - sgn(v) F / f_max))` is defined, and
//! `margin >= 0` iff `alpha_req <= alpha`.
//!
//! # The demand
//!
//! [`demand`] integrates the expected response with [`eft_core::offline::expected_response`]
//! (RK4, the record linear between its samples) on a grid of step
//! `dt = record dt / ceil(record dt * 4096 Hz)`: at most 1/4096 s, and every record sample
//! is a grid point, so the peaks of `|f_cmd|` (which lie on record samples) are not
//! missed. Each grid step takes enough RK4 substeps that `|lambda| h <= 0.1` for a bound
//! on the structure's fastest eigenvalue. The demand covers the record's duration,
//! `(npts - 1) dt`; times are measured from the record's first sample.
//!
//! # Use
//!
//! ```no_run
//! use eft_lab::config::LabConfig;
//! use eft_lab::envelope::{DEFAULT_ALPHA, analyse, catalogue};
//! use eft_io::record::{ReadOptions, read};
//!
//! let rec = read("records/elcentro.csv", &ReadOptions::default())?;
//! let report = analyse(&rec, &LabConfig::default(), &catalogue(), DEFAULT_ALPHA)?;
//! for v in &report.valves {
//!     println!("{}: adequate {} (first exceedance {:?} s)", v.name, v.adequate, v.first_exceedance_s);
//! }
//! # Ok::<(), eft_lab::error::LabError>(())
//! ```

use eft_core::hydraulics::{GPM, q_max_from_rating};
use serde::{Deserialize, Serialize};

use crate::config::{ActuatorConfig, LabConfig, ValveConfig};
use crate::error::LabError;
use eft_io::record::Record;

/// The paper's conservative largest spool opening (80 %).
pub const DEFAULT_ALPHA: f64 = 0.8;

/// The valve presets of the catalogue (docs/model.md), smallest first.
pub const CATALOGUE: [&str; 3] = ["15gpm", "30gpm", "90gpm"];

/// The demand grid is at least this fine (Hz): its step is at most 1/4096 s.
pub const DEMAND_RATE_HZ: f64 = 4096.0;

/// Most demand values [`demand`] computes: grid points times masses (2^24).
pub const MAX_DEMAND_SAMPLES: usize = 1 << 24;

/// Most RK4 steps times masses [`demand`] integrates (2^28).
pub const MAX_RK4_WORK: usize = 1 << 28;

/// Target `|lambda| h` of the RK4 substeps of the expected response.
const RK4_LAMBDA_H: f64 = 0.1;

/// The catalogue valves ("15gpm", "30gpm", "90gpm"), smallest first.
pub fn catalogue() -> Vec<ValveConfig> {
    CATALOGUE
        .iter()
        .filter_map(|name| ValveConfig::preset(name))
        .collect()
}

/// One valve on one actuator: the numbers of eqs. 5-6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValveEnvelope {
    /// The valve's preset name ("15gpm", ..., or "custom").
    pub name: String,
    /// Rated flow ks at the rating drop (gal/min).
    pub rated_flow_gpm: f64,
    /// Rating pressure drop pd (Pa).
    pub rating_drop_pa: f64,
    /// Piston area A (m^2).
    pub area_m2: f64,
    /// Supply pressure ps (Pa).
    pub supply_pressure_pa: f64,
    /// Maximum flow q_max = ks sqrt(ps / pd) (m^3/s), eq. 6.
    pub q_max_m3_per_s: f64,
    /// Force with the full supply pressure across the piston, f_max = A ps (N).
    pub f_max_n: f64,
    /// Velocity with the full supply pressure across the valve, v_max = q_max / A (m/s).
    pub v_max_m_per_s: f64,
    /// Largest spool opening counted on, alpha (fraction, 1 = fully open).
    pub alpha: f64,
}

fn check_positive(key: &str, value: f64, unit: &str) -> Result<(), LabError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(LabError::field(
            key,
            format!("{value} {unit} is invalid (expected a finite value > 0)"),
        ))
    }
}

fn check_alpha(alpha: f64) -> Result<(), LabError> {
    if alpha.is_finite() && alpha > 0.0 && alpha <= 1.0 {
        Ok(())
    } else {
        Err(LabError::field(
            "alpha",
            format!("spool opening {alpha} is invalid (expected 0 < alpha <= 1)"),
        ))
    }
}

fn check_actuator(actuator: &ActuatorConfig) -> Result<(), LabError> {
    check_positive("actuator.area_m2", actuator.area_m2, "m^2")?;
    check_positive(
        "actuator.supply_pressure_pa",
        actuator.supply_pressure_pa,
        "Pa",
    )
}

/// `sgn(v)`, with `sgn(0) = 0`.
fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl ValveEnvelope {
    /// The envelope of `valve` on `actuator` with largest opening `alpha` (0 < alpha <= 1).
    ///
    /// Errors name the key at fault: `alpha`, `actuator.area_m2`,
    /// `actuator.supply_pressure_pa`, `valve.rated_flow_gpm` or `valve.rating_drop_pa`.
    /// Only the rated flow and rating drop of the valve are used.
    pub fn new(
        valve: &ValveConfig,
        actuator: &ActuatorConfig,
        alpha: f64,
    ) -> Result<ValveEnvelope, LabError> {
        Self::keyed(valve, actuator, alpha, "valve")
    }

    /// [`ValveEnvelope::new`] with the valve's keys under `section` (e.g. `valves[1]`).
    fn keyed(
        valve: &ValveConfig,
        actuator: &ActuatorConfig,
        alpha: f64,
        section: &str,
    ) -> Result<ValveEnvelope, LabError> {
        check_alpha(alpha)?;
        check_actuator(actuator)?;
        check_positive(
            &format!("{section}.rated_flow_gpm"),
            valve.rated_flow_gpm,
            "gal/min",
        )?;
        check_positive(
            &format!("{section}.rating_drop_pa"),
            valve.rating_drop_pa,
            "Pa",
        )?;
        let (a, ps) = (actuator.area_m2, actuator.supply_pressure_pa);
        let q_max = q_max_from_rating(valve.rated_flow_gpm * GPM, ps, valve.rating_drop_pa);
        let (f_max, v_max) = (a * ps, q_max / a);
        for (what, x) in [("q_max", q_max), ("f_max", f_max), ("v_max", v_max)] {
            if !(x.is_finite() && x > 0.0) {
                return Err(LabError::field(
                    section,
                    format!("{what} = {x} is not a finite value > 0"),
                ));
            }
        }
        Ok(ValveEnvelope {
            name: valve.preset.clone(),
            rated_flow_gpm: valve.rated_flow_gpm,
            rating_drop_pa: valve.rating_drop_pa,
            area_m2: a,
            supply_pressure_pa: ps,
            q_max_m3_per_s: q_max,
            f_max_n: f_max,
            v_max_m_per_s: v_max,
            alpha,
        })
    }

    /// The largest velocity at zero force, alpha v_max (m/s).
    pub fn usable_velocity(&self) -> f64 {
        self.alpha * self.v_max_m_per_s
    }

    /// Eq. 5: the force capacity `sgn(v) f_max (1 - v^2 / (alpha^2 v_max^2))` (N) at
    /// velocity `v` (m/s); `f_max` at `v = 0`.
    pub fn force_at(&self, v: f64) -> f64 {
        let r = v / self.usable_velocity();
        let s = if v == 0.0 { 1.0 } else { sgn(v) };
        s * self.f_max_n * (1.0 - r * r)
    }

    /// Force left (N) for a demand of force `force` (N) at velocity `v` (m/s): `>= 0` inside
    /// the envelope (see the module docs for the formula).
    pub fn margin(&self, force: f64, v: f64) -> f64 {
        let bound = self.f_max_n - force.abs();
        if v == 0.0 {
            return bound;
        }
        let r = v / self.usable_velocity();
        let parabola = self.f_max_n * (1.0 - r * r) - sgn(v) * force;
        parabola.min(bound)
    }

    /// Whether the actuator can push `force` (N) while moving at `v` (m/s).
    pub fn contains(&self, force: f64, v: f64) -> bool {
        self.margin(force, v) >= 0.0
    }

    /// The spool opening the demand needs, `A |v| / (q_max sqrt(1 - sgn(v) F / f_max))`
    /// (fraction; may exceed 1); `Some(0)` at `v = 0` with `|F| <= f_max`; `None` where no
    /// opening delivers the force (`|F| > f_max`, or `sgn(v) F >= f_max` with `v != 0`).
    pub fn required_opening(&self, force: f64, v: f64) -> Option<f64> {
        if force.is_nan() || force.abs() > self.f_max_n || !v.is_finite() {
            return None;
        }
        if v == 0.0 {
            return Some(0.0);
        }
        let arg = 1.0 - sgn(v) * force / self.f_max_n;
        (arg > 0.0).then(|| self.area_m2 * v.abs() / (self.q_max_m3_per_s * arg.sqrt()))
    }

    /// Eq. 5 sampled at `points` velocities (at least 2) evenly from `-alpha v_max` to
    /// `alpha v_max`, for plotting Fig. 5. The curve jumps from `-f_max` to `f_max` at
    /// `v = 0`: with an odd `points` the middle sample is `v = 0` with `f_max`.
    pub fn curve(&self, points: usize) -> EnvelopeCurve {
        let n = points.max(2);
        let u = self.usable_velocity();
        let velocity: Vec<f64> = (0..n)
            .map(|j| -u + 2.0 * u * j as f64 / (n - 1) as f64)
            .collect();
        let force = velocity.iter().map(|&v| self.force_at(v)).collect();
        EnvelopeCurve {
            velocity_m_per_s: velocity,
            force_n: force,
        }
    }

    /// The closed boundary of the feasible region (margin >= 0), `points` samples (at
    /// least 2) on each parabola: from `(v, F) = (0, f_max)` along eq. 5 to
    /// `(sqrt(2) alpha v_max, -f_max)`, along `F = -f_max` to `(0, -f_max)`, along the other
    /// parabola to `(-sqrt(2) alpha v_max, f_max)` and back along `F = f_max`. The last
    /// point repeats the first.
    pub fn boundary(&self, points: usize) -> EnvelopeCurve {
        let n = points.max(2);
        let u = self.usable_velocity();
        let mut velocity = Vec::with_capacity(2 * n + 1);
        let mut force = Vec::with_capacity(2 * n + 1);
        for side in [1.0, -1.0] {
            for j in 0..n {
                // From F = side f_max down to -side f_max: v = side u sqrt(1 - F/(side f_max)).
                let s = j as f64 / (n - 1) as f64;
                let f = side * self.f_max_n * (1.0 - 2.0 * s);
                velocity.push(side * u * (2.0 * s).sqrt());
                force.push(f);
            }
        }
        velocity.push(0.0);
        force.push(self.f_max_n);
        EnvelopeCurve {
            velocity_m_per_s: velocity,
            force_n: force,
        }
    }
}

/// A sampled curve in the force-velocity plane.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeCurve {
    /// Velocity of each point (m/s).
    pub velocity_m_per_s: Vec<f64>,
    /// Force of each point (N).
    pub force_n: Vec<f64>,
}

/// The demand of one actuator: force and velocity on the demand grid.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DemandCurve {
    /// The mass the actuator drives (kg).
    pub mass_kg: f64,
    /// Effective force f_cmd = -m ag (N), at each time of [`Demand::time_s`].
    pub force_n: Vec<f64>,
    /// Expected velocity of the mass relative to the ground (m/s), at each time.
    pub velocity_m_per_s: Vec<f64>,
}

/// The force-velocity demand of a record on a specimen, one curve per actuator.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Demand {
    /// Step of the demand grid (s).
    pub dt_s: f64,
    /// RK4 substeps per grid step of the expected response.
    pub rk4_substeps: usize,
    /// Time of each point (s), from the record's first sample.
    pub time_s: Vec<f64>,
    /// One curve per actuator (= per mass), bottom first.
    pub actuators: Vec<DemandCurve>,
}

/// The force-velocity demand of `record` on the specimen of `config` (only its `specimen`
/// section is used): `f_cmd_i = -m_i ag` and the expected velocity of each mass, on a
/// grid of step `record dt / ceil(record dt * 4096 Hz)` over the record's duration.
///
/// Errors: a bad specimen (the key at fault), a number of masses outside
/// [`SUPPORTED_MASSES`](crate::run::SUPPORTED_MASSES), a grid beyond [`MAX_DEMAND_SAMPLES`] or [`MAX_RK4_WORK`]
/// (`record`), or a response that overflows (`Numerical`).
pub fn demand(record: &Record, config: &LabConfig) -> Result<Demand, LabError> {
    crate::dispatch::with_masses!(config.masses(), demand_n(record, config))
}

/// A bound on the magnitude of the fastest eigenvalue of the base-excited structure
/// (1/s), by Gershgorin discs on M^-1 K and M^-1 C: `c_rate + sqrt(k_rate)`.
fn eigenvalue_bound<const N: usize>(s: &eft_core::Structure<N>) -> f64 {
    let a1 = s.rayleigh.stiffness_coeff;
    let (mut k_rate, mut c_rate) = (0.0_f64, 0.0_f64);
    for i in 0..N {
        let k_here = s.stories[i].stiffness;
        let c_here = s.stories[i].damping + a1 * k_here;
        let (k_up, c_up) = match s.stories.get(i + 1) {
            Some(up) => (up.stiffness, up.damping + a1 * up.stiffness),
            None => (0.0, 0.0),
        };
        k_rate = k_rate.max(2.0 * (k_here + k_up) / s.mass[i]);
        c_rate = c_rate.max(2.0 * (c_here + c_up) / s.mass[i]);
    }
    s.rayleigh.mass_coeff + c_rate + k_rate.sqrt()
}

fn demand_n<const N: usize>(record: &Record, config: &LabConfig) -> Result<Demand, LabError> {
    // Only the specimen matters here; the other sections take their defaults so that
    // nothing else in the caller's configuration can fail the translation.
    let specimen_only = LabConfig {
        specimen: config.specimen.clone(),
        ..LabConfig::default()
    };
    let structure = specimen_only.to_core::<N>()?.config.plant.structure;
    let rec_dt = record.dt();
    let npts = record.npts();
    let sub_f = (rec_dt * DEMAND_RATE_HZ - 1e-9).ceil().max(1.0);
    let points_f = (npts.saturating_sub(1) as f64) * sub_f + 1.0;
    let values = points_f * N as f64;
    if values.is_nan() || values > MAX_DEMAND_SAMPLES as f64 {
        return Err(LabError::field(
            "record",
            format!(
                "{npts} samples at dt = {rec_dt} s need {points_f} demand points per mass at \
                 {DEMAND_RATE_HZ} Hz for {N} masses (at most {MAX_DEMAND_SAMPLES} values)"
            ),
        ));
    }
    // Both are whole numbers within MAX_DEMAND_SAMPLES here, so the casts are exact.
    let (sub, points) = (sub_f as usize, points_f as usize);
    let dt = rec_dt / sub as f64;
    let substeps_f = (eigenvalue_bound(&structure) * dt / RK4_LAMBDA_H)
        .ceil()
        .max(1.0);
    let work = substeps_f * points_f * N as f64;
    if work.is_nan() || work > MAX_RK4_WORK as f64 {
        return Err(LabError::field(
            "record",
            format!(
                "the specimen is too stiff for this record: {substeps_f} RK4 substeps per \
                 {dt} s step over {points} steps for {N} masses exceed {MAX_RK4_WORK}"
            ),
        ));
    }
    let substeps = substeps_f as usize;
    let core_record = eft_core::Record {
        dt: rec_dt,
        samples: record.accel(),
    };
    let mut x = vec![[0.0; N]; points];
    let mut v = vec![[0.0; N]; points];
    let mut a = vec![[0.0; N]; points];
    eft_core::offline::expected_response(
        &structure,
        &core_record,
        dt,
        substeps,
        &mut x,
        &mut v,
        &mut a,
    )
    .map_err(LabError::core)?;
    drop((x, a));
    let time_s: Vec<f64> = (0..points).map(|k| k as f64 * dt).collect();
    let mut actuators = Vec::with_capacity(N);
    for i in 0..N {
        let m = structure.mass[i];
        let mut force = Vec::with_capacity(points);
        let mut velocity = Vec::with_capacity(points);
        for (k, (vk, &t)) in v.iter().zip(time_s.iter()).enumerate() {
            let f = -m * core_record.at(t);
            if !(f.is_finite() && vk[i].is_finite()) {
                return Err(LabError::Numerical(eft_core::Error::Diverged {
                    time: k as f64 * dt,
                    var: eft_core::StateVar::Velocity,
                    index: i,
                    // Record samples are checked finite on load, so the velocity is the culprit.
                    value: vk[i],
                    bound: f64::INFINITY,
                }));
            }
            force.push(f);
            velocity.push(vk[i]);
        }
        actuators.push(DemandCurve {
            mass_kg: m,
            force_n: force,
            velocity_m_per_s: velocity,
        });
    }
    Ok(Demand {
        dt_s: dt,
        rk4_substeps: substeps,
        time_s,
        actuators,
    })
}

/// How one actuator's demand fares against one valve's envelope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActuatorCheck {
    /// Actuator (= mass) index, 0-based, bottom first.
    pub actuator: usize,
    /// The mass it drives (kg).
    pub mass_kg: f64,
    /// Whether the margin stays >= 0 over the whole record.
    pub adequate: bool,
    /// First time the demand leaves the envelope (s; a demand-grid time); `None` if never.
    pub first_exceedance_s: Option<f64>,
    /// Total time spent outside the envelope (s): points outside times the grid step.
    pub time_outside_s: f64,
    /// Smallest margin over the record (N); negative when the valve is inadequate.
    pub worst_margin_n: f64,
    /// The smallest margin as a fraction of f_max.
    pub worst_margin_fraction: f64,
    /// Time of the smallest margin (s), the first if several share it.
    pub worst_time_s: f64,
    /// Demand force at the smallest margin (N).
    pub worst_force_n: f64,
    /// Demand velocity at the smallest margin (m/s).
    pub worst_velocity_m_per_s: f64,
    /// Spool opening needed at the smallest margin (fraction; may exceed 1); `None` where
    /// no opening delivers the force.
    pub required_opening_at_worst: Option<f64>,
    /// Largest spool opening needed over the record (fraction): the valve is adequate iff
    /// it is <= alpha. `None` if at some point no opening delivers the force.
    pub max_required_opening: Option<f64>,
    /// Peak required flow A max|v| (m^3/s).
    pub peak_flow_m3_per_s: f64,
    /// Peak required flow as a fraction of q_max.
    pub peak_flow_fraction: f64,
    /// Peak |f_cmd| (N).
    pub peak_force_n: f64,
    /// Peak |f_cmd| as a fraction of f_max.
    pub peak_force_fraction: f64,
    /// Peak |v| (m/s).
    pub peak_velocity_m_per_s: f64,
}

/// The verdict on one valve: its envelope, the worst of its actuators, and each actuator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValveVerdict {
    /// The valve's preset name ("15gpm", ..., or "custom").
    pub name: String,
    /// Rated flow ks at the rating drop (gal/min).
    pub rated_flow_gpm: f64,
    /// Rating pressure drop pd (Pa).
    pub rating_drop_pa: f64,
    /// Maximum flow q_max = ks sqrt(ps / pd) (m^3/s).
    pub q_max_m3_per_s: f64,
    /// f_max = A ps (N).
    pub f_max_n: f64,
    /// v_max = q_max / A (m/s).
    pub v_max_m_per_s: f64,
    /// alpha v_max, the largest velocity at zero force (m/s).
    pub usable_velocity_m_per_s: f64,
    /// Whether every actuator's demand stays inside the envelope over the whole record.
    pub adequate: bool,
    /// Earliest first exceedance over the actuators (s); `None` if never.
    pub first_exceedance_s: Option<f64>,
    /// Total time during which at least one actuator is outside the envelope (s).
    pub time_outside_s: f64,
    /// Smallest margin over actuators and time (N).
    pub worst_margin_n: f64,
    /// The smallest margin as a fraction of f_max.
    pub worst_margin_fraction: f64,
    /// Time of the smallest margin (s).
    pub worst_time_s: f64,
    /// Actuator with the smallest margin (0-based).
    pub worst_actuator: usize,
    /// Spool opening needed at the smallest margin (fraction); `None` where undefined.
    pub required_opening_at_worst: Option<f64>,
    /// Largest spool opening needed over actuators and time (fraction); `None` if at some
    /// point no opening delivers the force.
    pub max_required_opening: Option<f64>,
    /// Largest peak required flow A max|v| over the actuators (m^3/s).
    pub peak_flow_m3_per_s: f64,
    /// That peak flow as a fraction of q_max.
    pub peak_flow_fraction: f64,
    /// Largest peak |f_cmd| over the actuators (N).
    pub peak_force_n: f64,
    /// That peak force as a fraction of f_max.
    pub peak_force_fraction: f64,
    /// Largest peak |v| over the actuators (m/s).
    pub peak_velocity_m_per_s: f64,
    /// Each actuator (one per mass).
    pub actuators: Vec<ActuatorCheck>,
}

fn check_actuator_demand(
    index: usize,
    curve: &DemandCurve,
    time_s: &[f64],
    dt: f64,
    env: &ValveEnvelope,
    outside_any: &mut [bool],
) -> ActuatorCheck {
    let mut first = None;
    let mut outside = 0usize;
    let (mut worst, mut worst_k) = (f64::INFINITY, 0usize);
    let mut max_open = Some(0.0_f64);
    let (mut peak_f, mut peak_v) = (0.0_f64, 0.0_f64);
    for (k, (&f, &v)) in curve
        .force_n
        .iter()
        .zip(curve.velocity_m_per_s.iter())
        .enumerate()
    {
        // A NaN demand (only possible in a hand-built `Demand`) counts as far outside.
        let m = match env.margin(f, v) {
            m if m.is_nan() => f64::NEG_INFINITY,
            m => m,
        };
        if m < 0.0 {
            outside += 1;
            if let Some(o) = outside_any.get_mut(k) {
                *o = true;
            }
            if first.is_none() {
                first = Some(k);
            }
        }
        if m < worst {
            worst = m;
            worst_k = k;
        }
        max_open = match (max_open, env.required_opening(f, v)) {
            (Some(a), Some(b)) => Some(a.max(b)),
            _ => None,
        };
        peak_f = peak_f.max(f.abs());
        peak_v = peak_v.max(v.abs());
    }
    let at = |k: usize| time_s.get(k).copied().unwrap_or(k as f64 * dt);
    let (wf, wv) = (
        curve.force_n.get(worst_k).copied().unwrap_or(0.0),
        curve.velocity_m_per_s.get(worst_k).copied().unwrap_or(0.0),
    );
    if curve.force_n.is_empty() {
        worst = env.f_max_n;
    }
    let peak_flow = env.area_m2 * peak_v;
    ActuatorCheck {
        actuator: index,
        mass_kg: curve.mass_kg,
        adequate: first.is_none(),
        first_exceedance_s: first.map(at),
        time_outside_s: outside as f64 * dt,
        worst_margin_n: worst,
        worst_margin_fraction: worst / env.f_max_n,
        worst_time_s: at(worst_k),
        worst_force_n: wf,
        worst_velocity_m_per_s: wv,
        required_opening_at_worst: env.required_opening(wf, wv),
        max_required_opening: max_open,
        peak_flow_m3_per_s: peak_flow,
        peak_flow_fraction: peak_flow / env.q_max_m3_per_s,
        peak_force_n: peak_f,
        peak_force_fraction: peak_f / env.f_max_n,
        peak_velocity_m_per_s: peak_v,
    }
}

/// Check a computed demand against one valve's envelope.
pub fn check(demand: &Demand, envelope: &ValveEnvelope) -> ValveVerdict {
    let points = demand
        .actuators
        .iter()
        .map(|c| c.force_n.len())
        .max()
        .unwrap_or(0);
    let mut outside_any = vec![false; points];
    let actuators: Vec<ActuatorCheck> = demand
        .actuators
        .iter()
        .enumerate()
        .map(|(i, c)| {
            check_actuator_demand(
                i,
                c,
                &demand.time_s,
                demand.dt_s,
                envelope,
                &mut outside_any,
            )
        })
        .collect();
    let time_outside = outside_any.iter().filter(|&&o| o).count() as f64 * demand.dt_s;
    let worst = actuators
        .iter()
        .min_by(|a, b| a.worst_margin_n.total_cmp(&b.worst_margin_n));
    let first = actuators
        .iter()
        .filter_map(|a| a.first_exceedance_s)
        .min_by(f64::total_cmp);
    let max_of = |get: fn(&ActuatorCheck) -> f64| actuators.iter().map(get).fold(0.0, f64::max);
    let max_open = actuators
        .iter()
        .try_fold(0.0_f64, |acc, a| a.max_required_opening.map(|b| acc.max(b)));
    let peak_flow = max_of(|a| a.peak_flow_m3_per_s);
    let peak_force = max_of(|a| a.peak_force_n);
    let worst_margin = worst.map_or(envelope.f_max_n, |w| w.worst_margin_n);
    ValveVerdict {
        name: envelope.name.clone(),
        rated_flow_gpm: envelope.rated_flow_gpm,
        rating_drop_pa: envelope.rating_drop_pa,
        q_max_m3_per_s: envelope.q_max_m3_per_s,
        f_max_n: envelope.f_max_n,
        v_max_m_per_s: envelope.v_max_m_per_s,
        usable_velocity_m_per_s: envelope.usable_velocity(),
        adequate: actuators.iter().all(|a| a.adequate),
        first_exceedance_s: first,
        time_outside_s: time_outside,
        worst_margin_n: worst_margin,
        worst_margin_fraction: worst_margin / envelope.f_max_n,
        worst_time_s: worst.map_or(0.0, |w| w.worst_time_s),
        worst_actuator: worst.map_or(0, |w| w.actuator),
        required_opening_at_worst: worst.and_then(|w| w.required_opening_at_worst),
        max_required_opening: max_open,
        peak_flow_m3_per_s: peak_flow,
        peak_flow_fraction: peak_flow / envelope.q_max_m3_per_s,
        peak_force_n: peak_force,
        peak_force_fraction: peak_force / envelope.f_max_n,
        peak_velocity_m_per_s: max_of(|a| a.peak_velocity_m_per_s),
        actuators,
    }
}

/// Where the record of a report came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordSummary {
    /// The file the record was read from.
    pub path: String,
    /// Number of samples.
    pub npts: usize,
    /// Sample interval (s).
    pub dt_s: f64,
    /// Duration (npts - 1) dt (s).
    pub duration_s: f64,
    /// Peak ground acceleration (m/s^2).
    pub pga_m_per_s2: f64,
    /// Time of the PGA (s).
    pub pga_time_s: f64,
    /// What was done to the record since it was read (segment, scale, ...).
    pub processing: Vec<String>,
}

/// The servovalve sizing analysis (Fig. 5) of a record on a specimen and actuator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeReport {
    /// The record.
    pub record: RecordSummary,
    /// Largest spool opening counted on (fraction, 1 = fully open).
    pub alpha: f64,
    /// Step of the demand grid (s).
    pub demand_dt_s: f64,
    /// RK4 substeps per grid step of the expected response.
    pub rk4_substeps: usize,
    /// The masses, one actuator each (kg), bottom first.
    pub masses_kg: Vec<f64>,
    /// Piston area A (m^2).
    pub area_m2: f64,
    /// Supply pressure ps (Pa).
    pub supply_pressure_pa: f64,
    /// f_max = A ps (N).
    pub f_max_n: f64,
    /// The adequate valve with the smallest q_max, by name; `None` if none is adequate.
    pub smallest_adequate: Option<String>,
    /// One verdict per valve, in the order given.
    pub valves: Vec<ValveVerdict>,
}

/// The Fig. 5 analysis: the demand of `record` on the specimen and actuator of `config`
/// (its `valve` and other sections are ignored) against each of `valves` (e.g.
/// [`catalogue`]) with largest spool opening `alpha` (e.g. [`DEFAULT_ALPHA`]).
///
/// Errors name the key at fault: `alpha` (outside (0, 1]), `actuator.area_m2`,
/// `actuator.supply_pressure_pa`, `valves[i].rated_flow_gpm`, `valves[i].rating_drop_pa`,
/// a specimen key, or `record` (see [`demand`]).
pub fn analyse(
    record: &Record,
    config: &LabConfig,
    valves: &[ValveConfig],
    alpha: f64,
) -> Result<EnvelopeReport, LabError> {
    check_alpha(alpha)?;
    check_actuator(&config.actuator)?;
    let envelopes = valves
        .iter()
        .enumerate()
        .map(|(i, v)| ValveEnvelope::keyed(v, &config.actuator, alpha, &format!("valves[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    let d = demand(record, config)?;
    let verdicts: Vec<ValveVerdict> = envelopes.iter().map(|e| check(&d, e)).collect();
    let smallest_adequate = verdicts
        .iter()
        .filter(|v| v.adequate)
        .min_by(|a, b| a.q_max_m3_per_s.total_cmp(&b.q_max_m3_per_s))
        .map(|v| v.name.clone());
    let p = record.provenance();
    Ok(EnvelopeReport {
        record: RecordSummary {
            path: p.path.clone(),
            npts: p.npts,
            dt_s: p.dt,
            duration_s: record.duration(),
            pga_m_per_s2: p.pga,
            pga_time_s: p.pga_time,
            processing: p.processing.clone(),
        },
        alpha,
        demand_dt_s: d.dt_s,
        rk4_substeps: d.rk4_substeps,
        masses_kg: d.actuators.iter().map(|c| c.mass_kg).collect(),
        area_m2: config.actuator.area_m2,
        supply_pressure_pa: config.actuator.supply_pressure_pa,
        f_max_n: config.actuator.area_m2 * config.actuator.supply_pressure_pa,
        smallest_adequate,
        valves: verdicts,
    })
}

/// [`analyse`] against the [`catalogue`] with alpha = [`DEFAULT_ALPHA`].
pub fn analyse_catalogue(record: &Record, config: &LabConfig) -> Result<EnvelopeReport, LabError> {
    analyse(record, config, &catalogue(), DEFAULT_ALPHA)
}
