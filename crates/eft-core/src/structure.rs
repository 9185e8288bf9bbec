//! The specimen: N lumped masses on a fixed base joined by stories (a shear building).
//!
//! Story `i` joins mass `i - 1` to mass `i` (mass `-1` is the ground), so stiffness and
//! damping are tridiagonal: every force here costs O(N), never a dense N x N product.

use crate::error::{Error, Field, non_negative, positive};
use crate::hysteresis::StoryLaw;
use crate::math::{sin, sqrt};

/// One story: stiffness, dashpot and force law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Story {
    /// Initial stiffness k (N/m).
    pub stiffness: f64,
    /// Story dashpot c (N s/m) acting on the drift rate.
    pub damping: f64,
    /// Force law of the story (linear or hysteretic).
    pub law: StoryLaw,
}

impl Story {
    /// A linear elastic story.
    pub const fn linear(stiffness: f64, damping: f64) -> Self {
        Story {
            stiffness,
            damping,
            law: StoryLaw::Linear,
        }
    }
}

/// Rayleigh damping `C += a0 M + a1 K` (K the initial stiffness); both zero by default.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Rayleigh {
    /// Mass-proportional coefficient a0 (1/s).
    pub mass_coeff: f64,
    /// Stiffness-proportional coefficient a1 (s).
    pub stiffness_coeff: f64,
}

impl Rayleigh {
    /// Coefficients giving damping ratio `zeta` at both circular frequencies `w1` and `w2` (rad/s).
    pub fn from_modes(zeta: f64, w1: f64, w2: f64) -> Self {
        Rayleigh {
            mass_coeff: 2.0 * zeta * w1 * w2 / (w1 + w2),
            stiffness_coeff: 2.0 * zeta / (w1 + w2),
        }
    }
}

/// A shear building of N lumped masses (SDOF is N = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Structure<const N: usize> {
    /// Lumped mass of each floor (kg), bottom first.
    pub mass: [f64; N],
    /// Story `i` joins mass `i - 1` (the ground for `i = 0`) to mass `i`.
    pub stories: [Story; N],
    /// Rayleigh damping on top of the story dashpots.
    pub rayleigh: Rayleigh,
}

impl Structure<1> {
    /// The paper's specimen (Table 1): m = 7940 kg, k = 11.8e6 N/m, c = 12.2e3 N s/m.
    pub const fn paper_specimen() -> Self {
        Structure {
            mass: [7940.0],
            stories: [Story::linear(11.8e6, 12.2e3)],
            rayleigh: Rayleigh {
                mass_coeff: 0.0,
                stiffness_coeff: 0.0,
            },
        }
    }
}

impl<const N: usize> Structure<N> {
    /// A uniform shear building: every floor of mass `m`, every story `k` and `c`.
    pub const fn uniform(m: f64, k: f64, c: f64) -> Self {
        Structure {
            mass: [m; N],
            stories: [Story::linear(k, c); N],
            rayleigh: Rayleigh {
                mass_coeff: 0.0,
                stiffness_coeff: 0.0,
            },
        }
    }

    /// Check every parameter (N >= 1, masses > 0, stiffness and damping >= 0; a zero-stiffness
    /// story decouples the masses above it).
    pub fn validate(&self) -> Result<(), Error> {
        if N == 0 {
            return Err(Error::Invalid {
                field: Field::Mass,
                index: 0,
                value: 0.0,
                expected: "at least one mass",
            });
        }
        for (i, m) in self.mass.iter().enumerate() {
            positive(Field::Mass, i, *m)?;
        }
        for (i, s) in self.stories.iter().enumerate() {
            non_negative(Field::StoryStiffness, i, s.stiffness)?;
            non_negative(Field::StoryDamping, i, s.damping)?;
            s.law.validate(i)?;
        }
        non_negative(Field::Rayleigh, 0, self.rayleigh.mass_coeff)?;
        non_negative(Field::Rayleigh, 1, self.rayleigh.stiffness_coeff)?;
        Ok(())
    }

    /// True when every story is linear (the structure has no hysteretic state).
    pub fn is_linear(&self) -> bool {
        self.stories.iter().all(|s| s.law.is_linear())
    }

    /// Relative acceleration of each mass under actuator forces `f`, and the rate of each
    /// story's hysteretic state: `M a = f - (story forces) - a0 M v`.
    #[inline]
    pub fn accelerations(
        &self,
        x: &[f64; N],
        v: &[f64; N],
        z: &[f64; N],
        f: &[f64; N],
        a: &mut [f64; N],
        dz: &mut [f64; N],
    ) {
        StoryForces::new(self).accelerations::<false>(self, x, v, z, f, a, dz);
    }

    /// Undamped natural circular frequencies (rad/s) of the linear (initial-stiffness)
    /// structure, ascending; exact to rounding by Sturm-sequence bisection.
    pub fn natural_frequencies(&self) -> [f64; N] {
        // Symmetric form M^-1/2 K M^-1/2: diagonal d_i, off-diagonal e_i (i, i+1).
        let mut d = [0.0; N];
        let mut e2 = [0.0; N];
        let mut upper = 0.0_f64;
        for i in 0..N {
            let ki = self.stories[i].stiffness;
            let above = if i + 1 < N {
                self.stories[i + 1].stiffness
            } else {
                0.0
            };
            d[i] = (ki + above) / self.mass[i];
            if i + 1 < N {
                e2[i] = above * above / (self.mass[i] * self.mass[i + 1]);
            }
        }
        // Gershgorin bound for the largest eigenvalue.
        for i in 0..N {
            let left = if i > 0 { sqrt(e2[i - 1]) } else { 0.0 };
            let right = if i + 1 < N { sqrt(e2[i]) } else { 0.0 };
            upper = upper.max(d[i] + left + right);
        }
        // Number of eigenvalues below `lambda` (Sturm count of the LDL^T pivots).
        let count_below = |lambda: f64| -> usize {
            let mut count = 0;
            let mut q = 1.0;
            for i in 0..N {
                let prev = if i > 0 { e2[i - 1] / q } else { 0.0 };
                q = d[i] - lambda - prev;
                if q == 0.0 {
                    q = -f64::EPSILON * (d[i].abs() + lambda.abs());
                }
                if q < 0.0 {
                    count += 1;
                }
            }
            count
        };
        let mut w = [0.0; N];
        for (j, wj) in w.iter_mut().enumerate() {
            let (mut lo, mut hi) = (0.0, upper * (1.0 + 1e-12) + f64::MIN_POSITIVE);
            // 200 halvings reach the rounding floor of any f64 interval.
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if count_below(mid) > j {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            *wj = sqrt(0.5 * (lo + hi));
        }
        w
    }
}

/// Closed-form circular frequency (rad/s) of mode `i` (1-based) of a uniform N-story shear
/// building: `2 sqrt(k/m) sin((2i - 1) pi / (2 (2N + 1)))`.
pub fn uniform_building_frequency(n: usize, i: usize, m: f64, k: f64) -> f64 {
    let arg = (2 * i).saturating_sub(1) as f64 * core::f64::consts::PI / (2.0 * (2 * n + 1) as f64);
    2.0 * sqrt(k / m) * sin(arg)
}

/// The structure's force constants derived once (no division on the step path): the one
/// implementation of `M a = f - (story forces) - a0 M v` that every caller uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StoryForces<const N: usize> {
    /// Story stiffness k (N/m).
    stiffness: [f64; N],
    /// Story dashpot plus the Rayleigh stiffness term, `c + a1 k` (N s/m).
    damping: [f64; N],
    /// Rayleigh mass term `a0 m` (N s/m).
    mass_damping: [f64; N],
    /// `1 / m` (1/kg).
    inv_mass: [f64; N],
}

impl<const N: usize> StoryForces<N> {
    /// The constants of `s`.
    pub fn new(s: &Structure<N>) -> Self {
        let (a0, a1) = (s.rayleigh.mass_coeff, s.rayleigh.stiffness_coeff);
        let mut c = StoryForces {
            stiffness: [0.0; N],
            damping: [0.0; N],
            mass_damping: [0.0; N],
            inv_mass: [0.0; N],
        };
        for i in 0..N {
            let (story, m) = (&s.stories[i], s.mass[i]);
            c.stiffness[i] = story.stiffness;
            c.damping[i] = story.damping + a1 * story.stiffness;
            c.mass_damping[i] = a0 * m;
            c.inv_mass[i] = 1.0 / m;
        }
        c
    }

    /// Accelerations `a` under forces `f` and, unless `LINEAR` (every story linear, `dz`
    /// left untouched), the hysteretic rates `dz` of `structure`'s stories.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn accelerations<const LINEAR: bool>(
        &self,
        structure: &Structure<N>,
        x: &[f64; N],
        v: &[f64; N],
        z: &[f64; N],
        f: &[f64; N],
        a: &mut [f64; N],
        dz: &mut [f64; N],
    ) {
        // Story shears: drift and drift rate of story i join mass i - 1 (the ground below
        // mass 0) to mass i.
        let mut shear = [0.0; N];
        for i in 0..N {
            let (x_below, v_below) = if i == 0 {
                (0.0, 0.0)
            } else {
                (x[i - 1], v[i - 1])
            };
            let u = x[i] - x_below;
            let du = v[i] - v_below;
            if LINEAR {
                shear[i] = self.stiffness[i] * u + self.damping[i] * du;
            } else {
                let law = &structure.stories[i].law;
                shear[i] = law.force(self.stiffness[i], u, z[i]) + self.damping[i] * du;
                dz[i] = law.z_rate(du, z[i]);
            }
        }
        // Mass i carries +s_i from below and -s_(i+1) from above.
        for i in 0..N {
            let above = if i + 1 < N { shear[i + 1] } else { 0.0 };
            a[i] = (f[i] - shear[i] + above - self.mass_damping[i] * v[i]) * self.inv_mass[i];
        }
    }
}
