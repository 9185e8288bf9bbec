//! Story force laws: linear, bilinear with kinematic hardening, Bouc-Wen.
//!
//! The hysteretic laws split the story into a linear spring `alpha k u` in parallel with a
//! hysteretic spring `(1 - alpha) k z`, where `z` (a displacement, |z| <= yield drift) is an
//! integrated state. Writing bilinear this way keeps it a rate law that RK4 integrates like
//! Bouc-Wen, instead of an event-driven return map.

use crate::error::{Error, Field};
use crate::math::{powf, sgn};

/// How a story resists drift beyond its linear stiffness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StoryLaw {
    /// Linear elastic: `r = k u`.
    Linear,
    /// Bilinear with kinematic hardening: initial stiffness `k`, post-yield stiffness
    /// `post_yield_ratio * k`, yield at drift `yield_drift` (m).
    Bilinear {
        /// Post-yield to initial stiffness ratio (0 <= ratio < 1).
        post_yield_ratio: f64,
        /// Drift at first yield (m).
        yield_drift: f64,
    },
    /// Bouc-Wen: `z' = u' (1 - |z/uy|^n (b sgn(u' z) + 1 - b))`, which yields at `uy` for
    /// any `b`; `b = 0.5` is the usual `beta = gamma` choice.
    BoucWen {
        /// Post-yield to initial stiffness ratio (0 <= ratio < 1).
        post_yield_ratio: f64,
        /// Yield drift uy (m).
        yield_drift: f64,
        /// Sharpness n of the transition (>= 1; large n approaches bilinear).
        exponent: f64,
        /// Share b = beta / (beta + gamma) of the loading term (0..=1).
        beta_share: f64,
    },
}

impl StoryLaw {
    /// Check the law's parameters.
    pub fn validate(&self, story: usize) -> Result<(), Error> {
        let bad = |value: f64, expected: &'static str| {
            Err(Error::Invalid {
                field: Field::Hysteresis,
                index: story,
                value,
                expected,
            })
        };
        match *self {
            StoryLaw::Linear => Ok(()),
            StoryLaw::Bilinear {
                post_yield_ratio,
                yield_drift,
            } => {
                if !(0.0..1.0).contains(&post_yield_ratio) {
                    return bad(post_yield_ratio, "a post-yield ratio in [0, 1)");
                }
                if !(yield_drift.is_finite() && yield_drift > 0.0) {
                    return bad(yield_drift, "a yield drift > 0");
                }
                Ok(())
            }
            StoryLaw::BoucWen {
                post_yield_ratio,
                yield_drift,
                exponent,
                beta_share,
            } => {
                if !(0.0..1.0).contains(&post_yield_ratio) {
                    return bad(post_yield_ratio, "a post-yield ratio in [0, 1)");
                }
                if !(yield_drift.is_finite() && yield_drift > 0.0) {
                    return bad(yield_drift, "a yield drift > 0");
                }
                if !(exponent.is_finite() && exponent >= 1.0) {
                    return bad(exponent, "an exponent >= 1");
                }
                if !(0.0..=1.0).contains(&beta_share) {
                    return bad(beta_share, "a beta share in [0, 1]");
                }
                Ok(())
            }
        }
    }

    /// True for the linear law (no hysteretic state).
    pub const fn is_linear(&self) -> bool {
        matches!(self, StoryLaw::Linear)
    }

    /// Story force (N) at drift `u` with hysteretic state `z`, for initial stiffness `k`.
    #[inline]
    pub fn force(&self, k: f64, u: f64, z: f64) -> f64 {
        match *self {
            StoryLaw::Linear => k * u,
            StoryLaw::Bilinear {
                post_yield_ratio: a,
                ..
            }
            | StoryLaw::BoucWen {
                post_yield_ratio: a,
                ..
            } => a * k * u + (1.0 - a) * k * z,
        }
    }

    /// Rate of the hysteretic state for drift rate `du` (the linear law has none).
    #[inline]
    pub fn z_rate(&self, du: f64, z: f64) -> f64 {
        match *self {
            StoryLaw::Linear => 0.0,
            StoryLaw::Bilinear { yield_drift, .. } => {
                // Elastic unless on the yield surface and still loading outward.
                if (z >= yield_drift && du > 0.0) || (z <= -yield_drift && du < 0.0) {
                    0.0
                } else {
                    du
                }
            }
            StoryLaw::BoucWen {
                yield_drift,
                exponent,
                beta_share,
                ..
            } => {
                let r = powf((z / yield_drift).abs(), exponent);
                du * (1.0 - r * (beta_share * sgn(du * z) + 1.0 - beta_share))
            }
        }
    }

    /// Keep `z` on or inside the yield surface after a step (RK4 stages may overshoot it).
    #[inline]
    pub fn project(&self, z: f64) -> f64 {
        match *self {
            StoryLaw::Linear => 0.0,
            StoryLaw::Bilinear { yield_drift, .. } => z.clamp(-yield_drift, yield_drift),
            StoryLaw::BoucWen { .. } => z,
        }
    }
}
