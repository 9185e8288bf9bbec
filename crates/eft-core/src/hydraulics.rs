//! Servovalve drive chains, flow laws (eqs. 13-14) and the actuator oil column (eq. 16).
//!
//! Unit decisions (the paper's Table 2 is ambiguous): the spool opening `alpha` is a
//! fraction (1 = fully open); "Kd = 20 %/amp" is read as 20 per ampere (full opening at
//! 50 mA = 10 V / 200 ohm, eq. 11); "Ksp = 0.1 V/%" as 0.1 per volt (full opening at 10 V on
//! the spool LVDT, eq. 12).

use crate::error::{Error, Field, non_negative, positive};
use crate::math::{sgn, sqrt};

/// One US gallon per minute in m^3/s.
pub const GPM: f64 = 3.785_411_784e-3 / 60.0;
/// One psi in Pa.
pub const PSI: f64 = 6_894.757_293_168;
/// The paper's supply pressure, 17.2 MPa (2500 psi).
pub const PAPER_SUPPLY_PRESSURE: f64 = 17.2e6;
/// Servovalve flow rating drop, 1000 psi.
pub const RATING_DROP: f64 = 1000.0 * PSI;
/// The paper's oil bulk modulus, 686 MPa.
pub const PAPER_BULK_MODULUS: f64 = 686e6;
/// Width of `1 - sgn(alpha) p / ps` around zero where the square root of eq. 13 is replaced
/// by a straight line, so the flow stays Lipschitz (and RK4 stable) at the supply pressure.
pub const FLOW_ROOT_REGULARISATION: f64 = 0.01;
/// Default cross-port relief pressure as a multiple of the supply pressure (1.1 ps).
pub const RELIEF_OVER_SUPPLY: f64 = 1.1;
/// Pressure override at which a relief valve passes the servovalve's maximum flow q_max, as
/// a fraction of its relief pressure: the relief conductance is `q_max / (0.1 p_relief)`.
pub const RELIEF_OVERRIDE: f64 = 0.1;

/// The volts-to-spool-opening chain of the valve and its driver (block c of Fig. 8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ValveDrive {
    /// Two-stage valve: `alpha = Kd Gain1 / R * Ve`.
    TwoStage {
        /// Mechanical gain Kd (opening per ampere).
        kd: f64,
        /// Controller gain Gain1 (V/V).
        gain1: f64,
        /// Controller resistance R (ohm).
        r: f64,
    },
    /// Three-stage valve with its inner spool loop solved algebraically:
    /// `alpha = Gain1 Gain2 (Kd/R) Ve / (1 + Gain2 (Kd/R) / Ksp)`.
    ThreeStage {
        /// Mechanical gain Kd (opening per ampere).
        kd: f64,
        /// Outer controller gain Gain1 (V/V).
        gain1: f64,
        /// Inner loop gain Gain2 (V/V).
        gain2: f64,
        /// Spool LVDT gain Ksp (opening per volt).
        ksp: f64,
        /// Controller resistance R (ohm).
        r: f64,
    },
}

impl ValveDrive {
    /// The paper's two-stage chain (Kd = 20 /A, Gain1 = 5, R = 200 ohm): Kc = 0.5 /V.
    pub const PAPER_TWO_STAGE: ValveDrive = ValveDrive::TwoStage {
        kd: 20.0,
        gain1: 5.0,
        r: 200.0,
    };
    /// The paper's three-stage chain (Gain1 = 1.05, Gain2 = 2, Ksp = 0.1 /V): Kc = 0.07 /V.
    pub const PAPER_THREE_STAGE: ValveDrive = ValveDrive::ThreeStage {
        kd: 20.0,
        gain1: 1.05,
        gain2: 2.0,
        ksp: 0.1,
        r: 200.0,
    };

    /// Overall gain Kc from error volts to spool opening (1/V).
    pub fn kc(&self) -> f64 {
        match *self {
            ValveDrive::TwoStage { kd, gain1, r } => kd * gain1 / r,
            ValveDrive::ThreeStage {
                kd,
                gain1,
                gain2,
                ksp,
                r,
            } => gain1 * gain2 * (kd / r) / (1.0 + gain2 * (kd / r) / ksp),
        }
    }

    fn validate(&self, i: usize) -> Result<(), Error> {
        match *self {
            ValveDrive::TwoStage { kd, gain1, r } => {
                for v in [kd, gain1, r] {
                    positive(Field::ValveDrive, i, v)?;
                }
            }
            ValveDrive::ThreeStage {
                kd,
                gain1,
                gain2,
                ksp,
                r,
            } => {
                for v in [kd, gain1, gain2, ksp, r] {
                    positive(Field::ValveDrive, i, v)?;
                }
            }
        }
        Ok(())
    }
}

/// Which flow law the valve follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowLaw {
    /// Eq. 14 linearised at null: `q = Kv alpha - Gv p`, no spool saturation.
    Linear,
    /// Eq. 13: `q = q_max alpha sqrt(1 - sgn(alpha) p / ps)`, `|alpha| <= 1`; the flow goes
    /// through zero and reverses where `sgn(alpha) p` exceeds `ps`.
    Nonlinear,
}

/// A servovalve: drive chain and flow law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Valve {
    /// Volts-to-opening chain.
    pub drive: ValveDrive,
    /// Maximum flow with the full supply pressure across the valve, q_max (m^3/s).
    pub q_max: f64,
    /// Flow gain of the linear law, Kv (m^3/s per unit opening); q_max by default.
    pub flow_gain: f64,
    /// Flow-pressure coefficient of the linear law, Gv (m^5/(N s)); 0 by default.
    pub pressure_coeff: f64,
    /// Linear or nonlinear flow.
    pub law: FlowLaw,
}

/// `q_max = ks sqrt(ps / pd)`: maximum flow from a rating `ks` (m^3/s) at drop `pd` (Pa).
pub fn q_max_from_rating(ks: f64, ps: f64, pd: f64) -> f64 {
    ks * sqrt(ps / pd)
}

impl Valve {
    /// A valve rated `gpm` gallons per minute at 1000 psi, for supply pressure `ps` (Pa).
    pub fn rated(gpm: f64, ps: f64, drive: ValveDrive, law: FlowLaw) -> Self {
        let q_max = q_max_from_rating(gpm * GPM, ps, RATING_DROP);
        Valve {
            drive,
            q_max,
            flow_gain: q_max,
            pressure_coeff: 0.0,
            law,
        }
    }

    /// The 15 gpm two-stage valve (gains as the 30 gpm) at the paper's supply pressure.
    pub fn gpm15(law: FlowLaw) -> Self {
        Self::rated(
            15.0,
            PAPER_SUPPLY_PRESSURE,
            ValveDrive::PAPER_TWO_STAGE,
            law,
        )
    }

    /// The 30 gpm two-stage valve of Table 2.
    pub fn gpm30(law: FlowLaw) -> Self {
        Self::rated(
            30.0,
            PAPER_SUPPLY_PRESSURE,
            ValveDrive::PAPER_TWO_STAGE,
            law,
        )
    }

    /// The 90 gpm three-stage valve of Table 2.
    pub fn gpm90(law: FlowLaw) -> Self {
        Self::rated(
            90.0,
            PAPER_SUPPLY_PRESSURE,
            ValveDrive::PAPER_THREE_STAGE,
            law,
        )
    }

    /// Check the parameters of valve `i`.
    pub fn validate(&self, i: usize) -> Result<(), Error> {
        self.drive.validate(i)?;
        positive(Field::ValveFlow, i, self.q_max)?;
        positive(Field::ValveFlow, i, self.flow_gain)?;
        non_negative(Field::ValvePressureCoefficient, i, self.pressure_coeff)
    }
}

/// `sgn(d) sqrt(|d|)`, straight through zero within `FLOW_ROOT_REGULARISATION`.
#[inline]
pub fn signed_root(d: f64) -> f64 {
    let eps = FLOW_ROOT_REGULARISATION;
    if d.abs() >= eps {
        // `sgn(d) sqrt(|d|)` for the nonzero d here, without a multiply after the root.
        sqrt(d.abs()).copysign(d)
    } else {
        d / sqrt(eps)
    }
}

/// The actuator: piston, oil column, leakage and supply.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuator {
    /// Piston area A (m^2).
    pub area: f64,
    /// Oil compressibility C12 = V / (4 beta) (m^5/N).
    pub compressibility: f64,
    /// Total leakage G = G1 + Gv of eq. 16 (m^5/(N s)).
    pub leakage: f64,
    /// Hydraulic supply pressure ps (Pa).
    pub supply_pressure: f64,
    /// Oil bulk modulus beta (Pa): with C12 = V / (4 beta) it gives the stroke.
    pub bulk_modulus: f64,
    /// Cross-port relief pressure (Pa): above it, oil crosses the piston from the high to
    /// the low chamber; `f64::INFINITY` = no relief valves.
    pub relief_pressure: f64,
}

impl Actuator {
    /// The paper's 340 kN actuator (Table 2): A = 0.0174 m^2, C12 = 1.93e-12 m^5/N, G = 0,
    /// ps = 17.2 MPa, beta = 686 MPa; cross-port relief at 1.1 ps (not in the paper).
    pub const fn paper() -> Self {
        Actuator {
            area: 0.0174,
            compressibility: 1.93e-12,
            leakage: 0.0,
            supply_pressure: PAPER_SUPPLY_PRESSURE,
            bulk_modulus: PAPER_BULK_MODULUS,
            relief_pressure: RELIEF_OVER_SUPPLY * PAPER_SUPPLY_PRESSURE,
        }
    }

    /// Check the parameters of actuator `i`.
    pub fn validate(&self, i: usize) -> Result<(), Error> {
        positive(Field::Area, i, self.area)?;
        positive(Field::Compressibility, i, self.compressibility)?;
        non_negative(Field::Leakage, i, self.leakage)?;
        positive(Field::SupplyPressure, i, self.supply_pressure)?;
        positive(Field::BulkModulus, i, self.bulk_modulus)?;
        if self.relief_pressure.is_nan() || self.relief_pressure <= 0.0 {
            return Err(Error::Invalid {
                field: Field::ReliefPressure,
                index: i,
                value: self.relief_pressure,
                expected: "a relief pressure > 0 Pa",
            });
        }
        Ok(())
    }

    /// Hydraulic stiffness kh = A^2 / C12 (N/m).
    pub fn hydraulic_stiffness(&self) -> f64 {
        self.area * self.area / self.compressibility
    }

    /// Stroke V / A = 4 beta C12 / A (m), with V = A x stroke.
    pub fn stroke(&self) -> f64 {
        4.0 * self.bulk_modulus * self.compressibility / self.area
    }

    /// Force capacity A ps (N).
    pub fn force_capacity(&self) -> f64 {
        self.area * self.supply_pressure
    }
}

/// Force-loop pole `a = (A / C12) Kv Kc CF` (1/s) of the linearised loop, from piston area
/// A, compressibility C12, flow gain Kv, valve drive gain Kc and force feedback gain CF.
pub fn loop_pole(area: f64, compressibility: f64, flow_gain: f64, kc: f64, cf: f64) -> f64 {
    area / compressibility * flow_gain * kc * cf
}

/// [`loop_pole`] of `actuator` driven by `valve` with force feedback gain `cf` (V/N).
pub fn force_loop_pole(actuator: &Actuator, valve: &Valve, cf: f64) -> f64 {
    loop_pole(
        actuator.area,
        actuator.compressibility,
        valve.flow_gain,
        valve.drive.kc(),
        cf,
    )
}

/// Relief conductance `K_r` (m^5/(N s)) of a relief valve at `relief_pressure` beside
/// `valve`: it passes the valve's maximum flow q_max at 10 % override (0 with no relief).
pub fn relief_conductance(valve: &Valve, relief_pressure: f64) -> f64 {
    valve.q_max / (RELIEF_OVERRIDE * relief_pressure)
}

/// The hydraulics of `N` actuators with their constants derived once, stored per quantity
/// so the step path's loop over actuators vectorises: the spool opening, the flow laws
/// (eqs. 13-14) and the oil column (eq. 16). The one implementation of these equations:
/// the step path, the offline helpers, the analysis and the tests all call it, and it does
/// no division and no drive-chain arithmetic. Methods take the actuator index `i`; an index
/// of `N` or more reads as a closed valve on an empty actuator (zero flow, zero force).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hydraulics<const N: usize> {
    /// Piston area A (m^2).
    area: [f64; N],
    /// Valve drive gain Kc (1/V).
    kc: [f64; N],
    /// Linear-law flow gain Kv and flow-pressure coefficient Gv.
    flow_gain: [f64; N],
    pressure_coeff: [f64; N],
    /// Nonlinear-law maximum flow q_max (m^3/s).
    q_max: [f64; N],
    /// `1 / ps` (1/Pa).
    inv_supply: [f64; N],
    /// Leakage G (m^5/(N s)).
    leakage: [f64; N],
    /// `1 / C12` (N/m^5).
    inv_compressibility: [f64; N],
    /// `G / C12` and `A / C12`, the nonlinear law's pressure-rate coefficients.
    leakage_rate: [f64; N],
    area_rate: [f64; N],
    /// Valves following the nonlinear law.
    nonlinear: [bool; N],
    /// Cross-port relief pressure (Pa) and relief conductance over C12 (1/s).
    relief_pressure: [f64; N],
    relief_rate: [f64; N],
}

/// `a[i]`, or 0 past the end (callers loop over `0..N`, where the check compiles away).
#[inline(always)]
fn at<const N: usize>(a: &[f64; N], i: usize) -> f64 {
    a.get(i).copied().unwrap_or(0.0)
}

impl<const N: usize> Hydraulics<N> {
    /// The hydraulics of `actuators[i]` driven by `valves[i]`.
    pub fn new(actuators: &[Actuator; N], valves: &[Valve; N]) -> Self {
        let (a, v) = (actuators, valves);
        Hydraulics {
            area: core::array::from_fn(|i| a[i].area),
            kc: core::array::from_fn(|i| v[i].drive.kc()),
            flow_gain: core::array::from_fn(|i| v[i].flow_gain),
            pressure_coeff: core::array::from_fn(|i| v[i].pressure_coeff),
            q_max: core::array::from_fn(|i| v[i].q_max),
            inv_supply: core::array::from_fn(|i| 1.0 / a[i].supply_pressure),
            leakage: core::array::from_fn(|i| a[i].leakage),
            inv_compressibility: core::array::from_fn(|i| 1.0 / a[i].compressibility),
            leakage_rate: core::array::from_fn(|i| a[i].leakage / a[i].compressibility),
            area_rate: core::array::from_fn(|i| a[i].area / a[i].compressibility),
            nonlinear: core::array::from_fn(|i| v[i].law == FlowLaw::Nonlinear),
            relief_pressure: core::array::from_fn(|i| a[i].relief_pressure),
            relief_rate: core::array::from_fn(|i| {
                relief_conductance(&v[i], a[i].relief_pressure) / a[i].compressibility
            }),
        }
    }

    /// Whether valve `i` follows the nonlinear law (eq. 13).
    #[inline(always)]
    pub fn is_nonlinear(&self, i: usize) -> bool {
        self.nonlinear.get(i).copied().unwrap_or(false)
    }

    /// Piston force `A p` (N) of actuator `i` at load pressure `p` (Pa).
    #[inline(always)]
    pub fn force(&self, i: usize, p: f64) -> f64 {
        at(&self.area, i) * p
    }

    /// Spool opening of valve `i` for error volts `ve`: `Kc ve`, saturated at +-1 for the
    /// nonlinear law.
    #[inline(always)]
    pub fn opening(&self, i: usize, ve: f64) -> f64 {
        let alpha = at(&self.kc, i) * ve;
        if self.is_nonlinear(i) {
            alpha.clamp(-1.0, 1.0)
        } else {
            alpha
        }
    }

    /// Flow into actuator `i` (m^3/s) at opening `alpha` and load pressure `p` (Pa): eq. 14
    /// `Kv alpha - Gv p` or eq. 13 `q_max alpha sqrt(1 - sgn(alpha) p / ps)` (through zero and
    /// reversing where `sgn(alpha) p` exceeds `ps`). Finite for every finite input.
    #[inline(always)]
    pub fn flow(&self, i: usize, alpha: f64, p: f64) -> f64 {
        if self.is_nonlinear(i) {
            // `p * (sgn(alpha) / ps)` equals `(sgn(alpha) p) / ps` with the division
            // cached, keeping the scaling by +-1 off the pressure's dependency chain.
            at(&self.q_max, i)
                * alpha
                * signed_root(1.0 - p * (sgn(alpha) * at(&self.inv_supply, i)))
        } else {
            at(&self.flow_gain, i) * alpha - at(&self.pressure_coeff, i) * p
        }
    }

    /// Spool opening and flow of valve `i` under error volts `ve` at load pressure `p`.
    #[inline(always)]
    pub fn valve(&self, i: usize, ve: f64, p: f64) -> (f64, f64) {
        let alpha = self.opening(i, ve);
        (alpha, self.flow(i, alpha, p))
    }

    /// Load-pressure rate (Pa/s) of actuator `i` by eq. 16, `C12 p' = q - G p - A v`, under
    /// error volts `ve` at load pressure `p` and piston velocity `v`.
    #[inline(always)]
    pub fn pressure_rate(&self, i: usize, ve: f64, p: f64, v: f64) -> f64 {
        if self.is_nonlinear(i) {
            // Eq. 13 scaled by 1 / C12 before the root, so only a multiply and a
            // subtraction follow the square root on the pressure's dependency chain.
            let alpha = (at(&self.kc, i) * ve).clamp(-1.0, 1.0);
            let scaled_q = at(&self.q_max, i) * alpha * at(&self.inv_compressibility, i);
            let root = signed_root(1.0 - p * (sgn(alpha) * at(&self.inv_supply, i)));
            scaled_q * root - (at(&self.leakage_rate, i) * p + at(&self.area_rate, i) * v)
        } else {
            self.linear_pressure_rate(i, ve, p, v)
        }
    }

    /// Slow every relief valve whose rate `K_r / C12` exceeds `max` (1/s) to `max`: the
    /// largest rate the integrator's substep takes stably (the relief then passes less
    /// flow at a given override, and the pressure overshoots its relief pressure more).
    pub fn cap_relief_rate(&mut self, max: f64) {
        for r in &mut self.relief_rate {
            *r = r.min(max);
        }
    }

    /// [`Hydraulics::pressure_rate`] once an interlock has tripped, where the load pressure
    /// is no longer held near the tracking range: cross-port relief valves pass
    /// `K_r (|p| - p_relief)` from the high to the low chamber, and beyond `|p| = ps` the low
    /// chamber cavitates (its pressure `(ps - |p|) / 2` would fall below zero), so only the
    /// high chamber's capacitance `2 C12` resists and the rate halves (docs/model.md).
    #[inline(always)]
    pub fn tripped_pressure_rate(&self, i: usize, ve: f64, p: f64, v: f64) -> f64 {
        let over = p.abs() - at(&self.relief_pressure, i);
        let relief = if over > 0.0 {
            at(&self.relief_rate, i) * over.copysign(p)
        } else {
            0.0
        };
        let rate = self.pressure_rate(i, ve, p, v) - relief;
        if p.abs() * at(&self.inv_supply, i) > 1.0 {
            0.5 * rate
        } else {
            rate
        }
    }

    /// Whether every load pressure in `p` is below half its relief pressure and half its
    /// supply pressure. The tripped oil column ([`Self::tripped_pressure_rate`]) is the
    /// held one below both; half of them leaves room for the pressure between two samples
    /// a controller period apart. False for a NaN pressure.
    #[inline]
    pub fn well_below_relief_and_supply(&self, p: &[f64; N]) -> bool {
        (0..N).all(|i| {
            let twice = 2.0 * p[i].abs();
            twice < self.relief_pressure[i] && twice * self.inv_supply[i] < 1.0
        })
    }

    /// [`Hydraulics::pressure_rate`] of a valve known to follow the linear law (eq. 14).
    #[inline(always)]
    pub fn linear_pressure_rate(&self, i: usize, ve: f64, p: f64, v: f64) -> f64 {
        let q = at(&self.flow_gain, i) * (at(&self.kc, i) * ve) - at(&self.pressure_coeff, i) * p;
        (q - at(&self.leakage, i) * p - at(&self.area, i) * v) * at(&self.inv_compressibility, i)
    }
}
