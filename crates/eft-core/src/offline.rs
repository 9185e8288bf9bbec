//! Work done before the test, into caller-provided buffers: effective forces, the expected
//! (ideal, base-excited) response, and the paper's precorrected command.

use crate::command::Record;
use crate::controller::ControllerParams;
use crate::error::Error;
use crate::structure::Structure;

fn same_length(name: &'static str, expected: usize, got: usize) -> Result<(), Error> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::BufferLength {
            name,
            expected,
            got,
        })
    }
}

/// Effective forces `out[k][i] = -mass[i] accel[k]` (N) of a ground acceleration (m/s^2).
pub fn effective_force<const N: usize>(
    mass: &[f64; N],
    accel: &[f64],
    out: &mut [[f64; N]],
) -> Result<(), Error> {
    same_length("out", accel.len(), out.len())?;
    for (row, ag) in out.iter_mut().zip(accel.iter()) {
        for (f, m) in row.iter_mut().zip(mass.iter()) {
            *f = -m * ag;
        }
    }
    Ok(())
}

/// The expected response: the structure under base acceleration,
/// `M x'' + C x' + K x + r = -M 1 ag`, by RK4 with `substeps` steps per output interval
/// `dt` and the record linear between its samples. Writes x, v and the relative
/// acceleration at t = k dt; the three buffers must have the same length.
pub fn expected_response<const N: usize>(
    structure: &Structure<N>,
    record: &Record<'_>,
    dt: f64,
    substeps: usize,
    x_out: &mut [[f64; N]],
    v_out: &mut [[f64; N]],
    a_out: &mut [[f64; N]],
) -> Result<(), Error> {
    let mut stepper = ExpectedStepper::new(structure, *record, dt, substeps)?;
    same_length("v_out", x_out.len(), v_out.len())?;
    same_length("a_out", x_out.len(), a_out.len())?;
    for ((xo, vo), ao) in x_out.iter_mut().zip(v_out.iter_mut()).zip(a_out.iter_mut()) {
        (*xo, *vo, *ao) = stepper.next_sample();
    }
    Ok(())
}

/// The expected response one output sample at a time, in constant memory, for runs too
/// long to hold it whole; [`expected_response`] is this stepper into buffers.
#[derive(Clone, Debug)]
pub struct ExpectedStepper<'a, const N: usize> {
    structure: &'a Structure<N>,
    forces: crate::structure::StoryForces<N>,
    record: Record<'a>,
    dt: f64,
    substeps: usize,
    // State (x, v, z) as arrays; the base-excited structure has no actuator.
    x: [f64; N],
    v: [f64; N],
    z: [f64; N],
    k: usize,
    /// Every story linear: [`ExpectedStepper::next_sample`] skips the story laws.
    linear: bool,
    /// A single linear story with at most [`PERIOD_MAP_SUBSTEPS`] substeps: its period
    /// of RK4 substeps as the linear map it is.
    sdof: Option<PeriodMap>,
}

/// Most substeps a [`PeriodMap`] composes (the default is 4); more take the substeps one
/// by one.
pub const PERIOD_MAP_SUBSTEPS: usize = 16;

/// A single linear story's whole output interval of `substeps` RK4 substeps, under the
/// ground acceleration linear between the substeps' ends `g_0 .. g_S`, composed into the
/// linear map it is: `(x, v) -> a (x, v) + sum_j c_j g_j`. The same RK4 as the substeps
/// one by one, to rounding, for 4 + 2 (S + 1) multiply-adds instead of 8 S, and only its
/// first four are on the chain from one period to the next.
#[derive(Clone, Copy, Debug)]
struct PeriodMap {
    a: [[f64; 2]; 2],
    c: [[f64; 2]; PERIOD_MAP_SUBSTEPS + 1],
    substeps: usize,
}

impl PeriodMap {
    /// The composition of `substeps` (at most [`PERIOD_MAP_SUBSTEPS`]) steps of `map`.
    fn compose(map: &SubstepMap, substeps: usize) -> Self {
        let phi = &map.phi;
        let times = |m: [f64; 2]| {
            [
                phi[0][0] * m[0] + phi[0][1] * m[1],
                phi[1][0] * m[0] + phi[1][1] * m[1],
            ]
        };
        let mut pm = PeriodMap {
            a: [[1.0, 0.0], [0.0, 1.0]],
            c: [[0.0; 2]; PERIOD_MAP_SUBSTEPS + 1],
            substeps,
        };
        // y_{j+1} = phi y_j + p g_j + q g_{j+1}: every term so far is carried through phi.
        for j in 0..substeps {
            let [c0, c1] = [
                times([pm.a[0][0], pm.a[1][0]]),
                times([pm.a[0][1], pm.a[1][1]]),
            ];
            pm.a = [[c0[0], c1[0]], [c0[1], c1[1]]];
            for c in &mut pm.c[..=j] {
                *c = times(*c);
            }
            for i in 0..2 {
                pm.c[j][i] += map.p[i];
                pm.c[j + 1][i] += map.q[i];
            }
        }
        pm
    }

    /// `(x, v)` one interval on from `y`, under `g[..=substeps]`.
    #[inline(always)]
    fn apply(&self, y: [f64; 2], g: &[f64; PERIOD_MAP_SUBSTEPS + 1]) -> [f64; 2] {
        let (mut f0, mut f1) = (0.0, 0.0);
        for (c, g) in self.c[..=self.substeps].iter().zip(g) {
            f0 += c[0] * g;
            f1 += c[1] * g;
        }
        let a = &self.a;
        [
            a[0][0] * y[0] + a[0][1] * y[1] + f0,
            a[1][0] * y[0] + a[1][1] * y[1] + f1,
        ]
    }
}

/// RK4's substep of one linear story (mass) under a ground acceleration linear over the
/// substep, `g0` at its start and `g1` at its end, is linear in the state and the two:
/// `(x, v) -> phi (x, v) + p g0 + q g1`. Built by stepping the unit states and inputs
/// through [`ExpectedStepper`]'s own RK4 substep, it is that substep to rounding; a
/// [`PeriodMap`] composes it over the interval.
#[derive(Clone, Copy, Debug)]
struct SubstepMap {
    phi: [[f64; 2]; 2],
    p: [f64; 2],
    q: [f64; 2],
}

impl<'a, const N: usize> ExpectedStepper<'a, N> {
    /// Start at rest at t = 0; checks the structure, the record, `dt` and `substeps`.
    pub fn new(
        structure: &'a Structure<N>,
        record: Record<'a>,
        dt: f64,
        substeps: usize,
    ) -> Result<Self, Error> {
        structure.validate()?;
        record.validate()?;
        crate::error::positive(crate::error::Field::Record, 0, dt)?;
        if substeps == 0 {
            return Err(Error::Invalid {
                field: crate::error::Field::Substeps,
                index: 0,
                value: 0.0,
                expected: "at least one substep",
            });
        }
        let mut stepper = ExpectedStepper {
            structure,
            forces: crate::structure::StoryForces::new(structure),
            record,
            dt,
            substeps,
            x: [0.0; N],
            v: [0.0; N],
            z: [0.0; N],
            k: 0,
            linear: structure.is_linear(),
            sdof: None,
        };
        if N == 1 && stepper.linear && substeps <= PERIOD_MAP_SUBSTEPS {
            let map = stepper.substep_map(dt / substeps as f64);
            stepper.sdof = Some(PeriodMap::compose(&map, substeps));
        }
        Ok(stepper)
    }

    /// [`SubstepMap`] of a single linear story for substep `h`: the substep's images of
    /// the unit displacement, the unit velocity, and a unit `g0` and `g1` from rest.
    fn substep_map(&self, h: f64) -> SubstepMap {
        let step = |x: f64, v: f64, g0: f64, g1: f64| {
            let (mut xs, mut vs, zero) = ([0.0; N], [0.0; N], [0.0; N]);
            xs[0] = x;
            vs[0] = v;
            let (x1, v1, _) = self.substep::<true>((xs, vs, zero), h, g0, g1, None);
            [x1[0], v1[0]]
        };
        let (ex, ev) = (step(1.0, 0.0, 0.0, 0.0), step(0.0, 1.0, 0.0, 0.0));
        SubstepMap {
            phi: [[ex[0], ev[0]], [ex[1], ev[1]]],
            p: step(0.0, 0.0, 1.0, 0.0),
            q: step(0.0, 0.0, 0.0, 1.0),
        }
    }

    /// Relative accelerations and hysteretic rates at (x, v, z) under ground acceleration
    /// `ag`; `LINEAR` (every story linear) skips the story laws, which then give the same
    /// forces and no hysteretic state.
    #[inline(always)]
    fn deriv<const LINEAR: bool>(
        &self,
        x: &[f64; N],
        v: &[f64; N],
        z: &[f64; N],
        ag: f64,
        a: &mut [f64; N],
        dz: &mut [f64; N],
    ) {
        let mut f = [0.0; N];
        for (fi, m) in f.iter_mut().zip(self.structure.mass.iter()) {
            *fi = -m * ag;
        }
        self.forces
            .accelerations::<LINEAR>(self.structure, x, v, z, &f, a, dz);
    }

    /// (x, v, relative acceleration) at t = k dt for the next k, then advance to k + 1.
    pub fn next_sample(&mut self) -> ([f64; N], [f64; N], [f64; N]) {
        if self.linear {
            self.advance::<true>()
        } else {
            self.advance::<false>()
        }
    }

    /// [`next_sample`](Self::next_sample) for linear (`LINEAR`) or hysteretic stories. The
    /// linear case is the same arithmetic on the same values: a linear story's force is
    /// `k u` either way, its state z stays 0 (its rate and projection are 0), so only the
    /// work on z is left out. A single linear story steps by its [`PeriodMap`] instead.
    #[inline(always)]
    fn advance<const LINEAR: bool>(&mut self) -> ([f64; N], [f64; N], [f64; N]) {
        let (record, dt, substeps) = (self.record, self.dt, self.substeps);
        let h = dt / substeps as f64;
        let t = self.k as f64 * dt;
        let (mut x, mut v, mut z) = (self.x, self.v, self.z);
        let (xo, vo) = (x, v);
        let mut ao = [0.0; N];
        let mut dzo = [0.0; N];
        let g_t = record.at(t);
        self.deriv::<LINEAR>(&x, &v, &z, g_t, &mut ao, &mut dzo);
        if let (true, Some(map)) = (LINEAR, &self.sdof) {
            let mut g = [0.0; PERIOD_MAP_SUBSTEPS + 1];
            g[0] = g_t;
            for (j, g) in g[1..=substeps].iter_mut().enumerate() {
                *g = record.at(t + (j + 1) as f64 * h);
            }
            let y = map.apply([x[0], v[0]], &g);
            (x[0], v[0]) = (y[0], y[1]);
        } else {
            for j in 0..substeps {
                let t0 = t + j as f64 * h;
                let (g0, g1) = (record.at(t0), record.at(t0 + h));
                // The first stage of the first substep is the sample's own derivative
                // (the same state at t0 = t + 0 = t).
                let first = (j == 0).then_some((ao, dzo));
                (x, v, z) = self.substep::<LINEAR>((x, v, z), h, g0, g1, first);
            }
        }
        (self.x, self.v, self.z) = (x, v, z);
        self.k += 1;
        (xo, vo, ao)
    }

    /// One RK4 substep of `h` from `(x, v, z)` under a ground acceleration linear from `g0`
    /// to `g1`; `first` is the derivative at the start when the caller has it.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn substep<const LINEAR: bool>(
        &self,
        (x, v, z): ([f64; N], [f64; N], [f64; N]),
        h: f64,
        g0: f64,
        g1: f64,
        first: Option<([f64; N], [f64; N])>,
    ) -> ([f64; N], [f64; N], [f64; N]) {
        let (mut x, mut v, mut z) = (x, v, z);
        let gm = 0.5 * (g0 + g1);
        let (mut a2, mut a3, mut a4) = ([0.0; N], [0.0; N], [0.0; N]);
        let (mut z2, mut z3, mut z4) = ([0.0; N], [0.0; N], [0.0; N]);
        let (a1, z1) = match first {
            Some(d) => d,
            None => {
                let (mut a1, mut z1) = ([0.0; N], [0.0; N]);
                self.deriv::<LINEAR>(&x, &v, &z, g0, &mut a1, &mut z1);
                (a1, z1)
            }
        };
        let (x2, v2, zz2) = (
            lin(&x, 0.5 * h, &v),
            lin(&v, 0.5 * h, &a1),
            lin(&z, 0.5 * h, &z1),
        );
        self.deriv::<LINEAR>(&x2, &v2, &zz2, gm, &mut a2, &mut z2);
        let (x3, v3, zz3) = (
            lin(&x, 0.5 * h, &v2),
            lin(&v, 0.5 * h, &a2),
            lin(&z, 0.5 * h, &z2),
        );
        self.deriv::<LINEAR>(&x3, &v3, &zz3, gm, &mut a3, &mut z3);
        let (x4, v4, zz4) = (lin(&x, h, &v3), lin(&v, h, &a3), lin(&z, h, &z3));
        self.deriv::<LINEAR>(&x4, &v4, &zz4, g1, &mut a4, &mut z4);
        for i in 0..N {
            x[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
            if !LINEAR {
                z[i] += h / 6.0 * (z1[i] + 2.0 * z2[i] + 2.0 * z3[i] + z4[i]);
                z[i] = self.structure.stories[i].law.project(z[i]);
            }
        }
        (x, v, z)
    }
}

fn lin<const N: usize>(y: &[f64; N], h: f64, d: &[f64; N]) -> [f64; N] {
    let mut out = *y;
    crate::state::axpy(&mut out, h, d);
    out
}

/// The paper's precorrected command (in force units, N): the effective force plus the
/// linear correction of the expected velocity, `f + gain A v / (Kv Kc CF)`, so that
/// `CF * out` is the command-plus-correction voltage.
pub fn precorrected_command<const N: usize>(
    force: &[[f64; N]],
    velocity: &[[f64; N]],
    controllers: &[ControllerParams; N],
    out: &mut [[f64; N]],
) -> Result<(), Error> {
    same_length("velocity", force.len(), velocity.len())?;
    same_length("out", force.len(), out.len())?;
    for ((o, f), v) in out.iter_mut().zip(force.iter()).zip(velocity.iter()) {
        for (((oi, fi), vi), c) in o
            .iter_mut()
            .zip(f.iter())
            .zip(v.iter())
            .zip(controllers.iter())
        {
            *oi = fi + c.correction_gain * c.area * vi / (c.flow_gain * c.kc * c.cf);
        }
    }
    Ok(())
}

/// The exact response of a linear SDOF, `m x'' + c x' + k x = -m ag(t)`, from rest, with
/// the record linear between its samples (the reference solution of records/README.md):
/// x and v at every sample of `accel` (interval `dt`). Each step is the exact map of the
/// interval, `y1 = Φ y0 + Γa ag0 + Γb (ag1 − ag0)/dt`, from the exponential of the
/// augmented matrix [[A, B, 0], [0, 0, 1], [0, 0, 0]] dt, computed once; so the result is
/// exact to rounding at any dt, and one step costs eight multiply-adds.
pub fn sdof_exact_response(
    mass: f64,
    stiffness: f64,
    damping: f64,
    accel: &[f64],
    dt: f64,
    x_out: &mut [f64],
    v_out: &mut [f64],
) -> Result<(), Error> {
    use crate::error::{Field, non_negative, positive};
    positive(Field::Mass, 0, mass)?;
    positive(Field::StoryStiffness, 0, stiffness)?;
    non_negative(Field::StoryDamping, 0, damping)?;
    Record { dt, samples: accel }.validate()?;
    same_length("x_out", accel.len(), x_out.len())?;
    same_length("v_out", accel.len(), v_out.len())?;
    // State (x, v), inputs (ag, ag'): x' = v, v' = -(k x + c v)/m - ag.
    let mut aug = [[0.0; 4]; 4];
    aug[0][1] = dt;
    aug[1][0] = -stiffness / mass * dt;
    aug[1][1] = -damping / mass * dt;
    aug[1][2] = -dt;
    aug[2][3] = dt;
    let e = expm4(&aug);
    let (mut x, mut v) = (0.0, 0.0);
    let n = accel.len();
    for k in 0..n {
        x_out[k] = x;
        v_out[k] = v;
        if k + 1 < n {
            let a0 = accel[k];
            let slope = (accel[k + 1] - a0) / dt;
            let x1 = e[0][0] * x + e[0][1] * v + e[0][2] * a0 + e[0][3] * slope;
            v = e[1][0] * x + e[1][1] * v + e[1][2] * a0 + e[1][3] * slope;
            x = x1;
        }
    }
    Ok(())
}

/// exp(m) of a 4x4 matrix by scaling and squaring a 24-term Taylor series (the scaled
/// norm is at most 1/2, so the series is exact to rounding).
fn expm4(m: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let norm = m
        .iter()
        .map(|row| row.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 && squarings < 64 {
        scale *= 0.5;
        squarings += 1;
    }
    let mul = |a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]| {
        let mut c = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                for l in 0..4 {
                    c[i][j] += a[i][l] * b[l][j];
                }
            }
        }
        c
    };
    let mut a = *m;
    for row in a.iter_mut() {
        for x in row.iter_mut() {
            *x *= scale;
        }
    }
    let mut sum = [[0.0; 4]; 4];
    let mut term = [[0.0; 4]; 4];
    for i in 0..4 {
        sum[i][i] = 1.0;
        term[i][i] = 1.0;
    }
    for n in 1..=24 {
        term = mul(&term, &a);
        for row in term.iter_mut() {
            for x in row.iter_mut() {
                *x /= n as f64;
            }
        }
        for i in 0..4 {
            for j in 0..4 {
                sum[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..squarings {
        sum = mul(&sum, &sum);
    }
    sum
}
