//! The exact boundary of the classical RK4 stability region along a ray.
//!
//! RK4 multiplies a mode `e^(lambda t)` by `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24` per
//! step, `z = lambda h`; the step is stable while `|R(z)| <= 1`.

use faer::c64;

/// The RK4 amplification factor `R(z)`.
pub fn amplification(z: c64) -> c64 {
    let one = c64::new(1.0, 0.0);
    one + z * (one + z * (c64::new(0.5, 0.0) + z * (c64::new(1.0 / 6.0, 0.0) + z / 24.0)))
}

/// Where the ray `z = r e^(i theta)` first leaves the RK4 region (`|R| = 1`), to rounding;
/// `None` when it starts outside (a growing mode, `cos theta > 0`, except the imaginary
/// axis, which the region contains up to `2 sqrt 2`).
pub fn ray_radius(theta: f64) -> Option<f64> {
    let dir = c64::new(theta.cos(), theta.sin());
    let inside = |r: f64| amplification(dir * r).norm() <= 1.0;
    // Off the imaginary axis in the right half plane the region is left at once.
    if dir.re > 1e-12 {
        return None;
    }
    // The region lies within |z| < 3; scan outward in steps much finer than its width,
    // then bisect the first crossing.
    const STEP: f64 = 1e-3;
    let mut r = STEP;
    while r < 4.0 {
        if !inside(r) {
            let (mut lo, mut hi) = (r - STEP, r);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if inside(mid) { lo = mid } else { hi = mid }
            }
            return Some(lo);
        }
        r += STEP;
    }
    None
}
