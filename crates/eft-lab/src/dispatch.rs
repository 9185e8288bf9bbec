//! Runtime mass count to the core's compile-time N.

/// Call `$f::<N>($args)` for the N equal to `$n`, on a thread with the stack a
/// simulation of N masses needs (`crate::stack`), or return a `LabError` naming the
/// supported counts. Public so that eft-py dispatches its stepper with the same list.
#[macro_export]
macro_rules! with_masses {
    ($n:expr, $f:ident($($arg:expr),*)) => {
        $crate::stack::on_simulation_stack(|| match $n {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            9 => $f::<9>($($arg),*),
            10 => $f::<10>($($arg),*),
            12 => $f::<12>($($arg),*),
            15 => $f::<15>($($arg),*),
            16 => $f::<16>($($arg),*),
            20 => $f::<20>($($arg),*),
            25 => $f::<25>($($arg),*),
            30 => $f::<30>($($arg),*),
            40 => $f::<40>($($arg),*),
            50 => $f::<50>($($arg),*),
            n => Err($crate::error::LabError::field(
                "specimen.masses_kg",
                format!("{n} masses; supported: {:?}", $crate::run::SUPPORTED_MASSES),
            )),
        })
    };
}

pub(crate) use crate::with_masses;
