//! Runtime mass count to the core's compile-time N, and to the propagator storage each N
//! gets.

/// Call `$f::<N>($args)` for the N equal to `$n` (or `$f::<N, S>($args)` with the form
/// `with_masses!(n, store f(args))`, S the [`eft_core::PropagatorStore`] of that N), on a
/// thread with the stack a simulation of N masses needs (`crate::stack`), or return a
/// `LabError` naming the supported counts. Public so that eft-py, eft-rt and eft-analysis
/// dispatch with the same list.
///
/// Every count is at most [`eft_core::sim::PROPAGATOR_MAX_N`], so each simulation keeps its
/// propagator inline ([`eft_core::Dense`]); a count above it would carry none
/// ([`eft_core::RungeKuttaOnly`]: [`eft_core::Integrator::Auto`] never picks the propagator
/// there, and RK4 is faster).
#[macro_export]
macro_rules! with_masses {
    ($n:expr, store $f:ident($($arg:expr),*)) => {
        $crate::with_masses!(@list $n, store, $f, ($($arg),*))
    };
    ($n:expr, $f:ident($($arg:expr),*)) => {
        $crate::with_masses!(@list $n, plain, $f, ($($arg),*))
    };
    (@call plain, $f:ident, $m:literal, $s:ty, ($($arg:expr),*)) => { $f::<$m>($($arg),*) };
    (@call store, $f:ident, $m:literal, $s:ty, ($($arg:expr),*)) => { $f::<$m, $s>($($arg),*) };
    (@list $n:expr, $form:ident, $f:ident, $args:tt) => {{
        $crate::stack::on_simulation_stack(|| match $n {
            1 => $crate::with_masses!(@call $form, $f, 1, $crate::__core::Dense<1>, $args),
            2 => $crate::with_masses!(@call $form, $f, 2, $crate::__core::Dense<2>, $args),
            3 => $crate::with_masses!(@call $form, $f, 3, $crate::__core::Dense<3>, $args),
            4 => $crate::with_masses!(@call $form, $f, 4, $crate::__core::Dense<4>, $args),
            5 => $crate::with_masses!(@call $form, $f, 5, $crate::__core::Dense<5>, $args),
            6 => $crate::with_masses!(@call $form, $f, 6, $crate::__core::Dense<6>, $args),
            7 => $crate::with_masses!(@call $form, $f, 7, $crate::__core::Dense<7>, $args),
            8 => $crate::with_masses!(@call $form, $f, 8, $crate::__core::Dense<8>, $args),
            9 => $crate::with_masses!(@call $form, $f, 9, $crate::__core::Dense<9>, $args),
            10 => $crate::with_masses!(@call $form, $f, 10, $crate::__core::Dense<10>, $args),
            12 => $crate::with_masses!(@call $form, $f, 12, $crate::__core::Dense<12>, $args),
            20 => $crate::with_masses!(@call $form, $f, 20, $crate::__core::Dense<20>, $args),
            n => Err($crate::error::LabError::field(
                "specimen.masses_kg",
                format!("{n} masses; supported: {:?}", $crate::run::SUPPORTED_MASSES),
            )),
        })
    }};
}

pub(crate) use crate::with_masses;
