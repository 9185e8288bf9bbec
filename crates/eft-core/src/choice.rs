//! Enumerations chosen by name in configs and on command lines (timing, correction, flow
//! law, ...): each variant's name is written once, here, and front ends parse and print
//! through [`Choice`].

/// An enumeration whose variants have names: the configs' and the command line's spelling.
pub trait Choice: Copy + PartialEq + 'static {
    /// Every variant, in the order the docs list them.
    const ALL: &'static [Self];

    /// The variant's name.
    fn name(self) -> &'static str;

    /// The variant called `name`.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|c| c.name() == name)
    }
}

/// `impl Choice`, `Display` and an inherent `name` for `$ty` from `Variant => "name"` pairs;
/// invoke it in the crate that defines `$ty` (eft-lab names its own enumerations with it).
#[macro_export]
macro_rules! choice {
    ($ty:ty { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $crate::Choice for $ty {
            const ALL: &'static [Self] = &[$(<$ty>::$variant),+];
            fn name(self) -> &'static str {
                <$ty>::name(self)
            }
        }

        impl core::fmt::Display for $ty {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl $ty {
            /// The name used in configs, tables and on the command line.
            pub const fn name(self) -> &'static str {
                match self {
                    $(<$ty>::$variant => $name),+
                }
            }
        }
    };
}

choice!(crate::sim::Timing { Analog => "analog", Digital => "digital", Mixed => "mixed" });
choice!(crate::sim::Integrator { Auto => "auto", Rk4 => "rk4", Propagator => "propagator" });
choice!(crate::controller::Correction { None => "none", Linear => "linear", Nonlinear => "nonlinear" });
choice!(crate::controller::VelocitySource { Measured => "measured", Precorrected => "precorrected" });
choice!(crate::hydraulics::FlowLaw { Linear => "linear", Nonlinear => "nonlinear" });
choice!(crate::interlock::Limit {
    Force => "force",
    Stroke => "stroke",
    Velocity => "velocity",
    Spool => "spool",
    Pressure => "pressure",
});
choice!(crate::compensation::Prediction {
    None => "none",
    First => "first",
    Second => "second",
    Model => "model",
    Polynomial => "polynomial",
    Adaptive => "adaptive",
});
