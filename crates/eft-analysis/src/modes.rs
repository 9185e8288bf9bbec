//! Eigenvalues of the linearised loop: natural frequencies, damping, what each mode is,
//! stability, the longest stable RK4 substep, and the zeros of `F/f_cmd`.

use faer::{Mat, c64};

use super::discrete::closed_loop;
use super::model::LinearModel;
use super::rk4::ray_radius;
use eft_core::Timing;
use eft_lab::error::LabError;

/// What a pole is, judged from where it lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeKind {
    /// A real pole: the force loop's lag (a pure `a/(s+a)` once corrected).
    ForceLoop,
    /// A complex pair within 20 % of a natural frequency of the specimen (1-based mode).
    Structure(usize),
    /// A complex pair above the specimen's modes: the oil column's spring `kh = A^2/C12`
    /// against the masses.
    OilColumn,
    /// A complex pair below or between the specimen's modes that matches none of them.
    Other,
    /// A pole of the computation-delay line (sampled loops): at `z = 0`, or real and
    /// decaying by more than `e^-pi` per period.
    Delay,
}

impl std::fmt::Display for ModeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModeKind::ForceLoop => write!(f, "force loop"),
            ModeKind::Structure(i) => write!(f, "structure mode {i}"),
            ModeKind::OilColumn => write!(f, "oil column"),
            ModeKind::Other => write!(f, "other"),
            ModeKind::Delay => write!(f, "delay line"),
        }
    }
}

/// One pole (of a conjugate pair, only the one with `Im >= 0` is listed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pole {
    /// Continuous-time eigenvalue (1/s); for a sampled loop `ln(z) / T`.
    pub s: c64,
    /// Discrete eigenvalue `z` of a sampled loop; `None` under analog timing.
    pub z: Option<c64>,
    /// Natural frequency `|s| / 2 pi` (Hz).
    pub freq_hz: f64,
    /// Damping ratio `-Re s / |s|`.
    pub damping: f64,
    /// What it is.
    pub kind: ModeKind,
}

/// The eigen analysis of one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Modes {
    /// Closed-loop poles, ascending in frequency.
    pub poles: Vec<Pole>,
    /// Whether every closed-loop pole is stable (`Re s < 0`, or `|z| < 1` when sampled).
    pub stable: bool,
    /// Eigenvalues of the derivative RK4 integrates (1/s), all of them.
    pub rk4_eigenvalues: Vec<c64>,
    /// Largest `|lambda|` of those (1/s).
    pub fastest: f64,
    /// Longest stable RK4 substep (s): each eigenvalue's ray meets the boundary of the RK4
    /// region exactly there; `None` if some eigenvalue has `Re > 0` (no step is stable).
    pub max_stable_substep: Option<f64>,
    /// Longest substep eft-core's set-up accepts (s): `RK4_CHECK_RADIUS / |lambda|max`.
    pub core_rule_substep: f64,
    /// The configured substep (s).
    pub substep: f64,
}

/// `D^-1 m D` with D diagonal powers of two chosen so each row and column have similar
/// norms (Parlett and Reinsch's balancing): the loop mixes metres and pascals, entries
/// spanning 1e-6 to 1e10, and balancing keeps the eigenvalues accurate to rounding.
fn balanced(m: &Mat<f64>) -> Mat<f64> {
    let n = m.nrows();
    let mut b = m.clone();
    for _ in 0..100 {
        let mut changed = false;
        for i in 0..n {
            let (mut r, mut c) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    r += b[(i, j)].abs();
                    c += b[(j, i)].abs();
                }
            }
            if r == 0.0 || c == 0.0 {
                continue;
            }
            let mut f = 1.0;
            while c * f < r / (f * 4.0) {
                f *= 2.0;
            }
            while c * f > r * 4.0 / f {
                f /= 2.0;
            }
            if f != 1.0 {
                changed = true;
                for j in 0..n {
                    b[(i, j)] /= f;
                    b[(j, i)] *= f;
                }
            }
        }
        if !changed {
            break;
        }
    }
    b
}

fn eigenvalues(m: &Mat<f64>) -> Result<Vec<c64>, LabError> {
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    balanced(m)
        .eigenvalues()
        .map_err(|e| LabError::Internal(format!("eigenvalues did not converge: {e:?}")))
}

fn classify(s: c64, natural: &[f64]) -> ModeKind {
    if s.im.abs() <= 1e-9 * s.norm().max(1.0) {
        return ModeKind::ForceLoop;
    }
    let w = s.norm();
    for (i, wn) in natural.iter().enumerate() {
        if (w - wn).abs() <= 0.2 * wn {
            return ModeKind::Structure(i + 1);
        }
    }
    match natural.last() {
        Some(top) if w > *top => ModeKind::OilColumn,
        _ => ModeKind::Other,
    }
}

/// Poles, stability and RK4 limits of `model`.
pub fn modes(model: &LinearModel) -> Result<Modes, LabError> {
    let t = model.period;
    let mut poles = Vec::new();
    let stable;
    match model.timing {
        Timing::Analog => {
            let ev = eigenvalues(&model.a)?;
            stable = ev.iter().all(|s| s.re < 0.0);
            for s in ev.into_iter().filter(|s| s.im >= 0.0) {
                poles.push(Pole {
                    s,
                    z: None,
                    freq_hz: s.norm() / (2.0 * std::f64::consts::PI),
                    damping: if s.norm() > 0.0 {
                        -s.re / s.norm()
                    } else {
                        1.0
                    },
                    kind: classify(s, &model.natural_frequencies),
                });
            }
        }
        Timing::Digital | Timing::Mixed => {
            let ev = eigenvalues(&closed_loop(model))?;
            stable = ev.iter().all(|z| z.norm() < 1.0);
            for z in ev.into_iter().filter(|z| z.im >= 0.0) {
                if z.norm() < 1e-12 {
                    poles.push(Pole {
                        s: c64::new(f64::NEG_INFINITY, 0.0),
                        z: Some(z),
                        freq_hz: f64::INFINITY,
                        damping: 1.0,
                        kind: ModeKind::Delay,
                    });
                    continue;
                }
                let s = z.ln() / t;
                let kind = match classify(s, &model.natural_frequencies) {
                    // A real pole decaying by more than e^-pi a period is the delay line's
                    // pole moved off z = 0 by the loop, not the force loop's lag.
                    ModeKind::ForceLoop if -s.re * t > std::f64::consts::PI => ModeKind::Delay,
                    k => k,
                };
                poles.push(Pole {
                    s,
                    z: Some(z),
                    freq_hz: s.norm() / (2.0 * std::f64::consts::PI),
                    damping: -s.re / s.norm(),
                    kind,
                });
            }
        }
    }
    poles.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
    let rk4_eigenvalues = eigenvalues(&model.a)?;
    let fastest = rk4_eigenvalues.iter().map(|l| l.norm()).fold(0.0, f64::max);
    let mut max_stable_substep = Some(f64::INFINITY);
    for l in &rk4_eigenvalues {
        // A held plant without leakage integrates the flow: an eigenvalue at 0, found at
        // rounding level, which constrains no step.
        if l.norm() <= 1e-9 * fastest {
            continue;
        }
        // Real parts at rounding level are on the imaginary axis.
        let re = if l.re.abs() <= 1e-12 * l.norm() {
            0.0
        } else {
            l.re
        };
        match ray_radius(l.im.atan2(re)) {
            Some(r) => {
                if let Some(h) = max_stable_substep.as_mut() {
                    *h = h.min(r / l.norm());
                }
            }
            None => max_stable_substep = None,
        }
    }
    Ok(Modes {
        poles,
        stable,
        rk4_eigenvalues,
        fastest,
        max_stable_substep,
        core_rule_substep: eft_core::integrate::RK4_CHECK_RADIUS / fastest,
        substep: t / model.substeps as f64,
    })
}

/// Zeros of `F_i / f_cmd_i` under analog timing with the measured velocity (the
/// transmission zeros of the pencil `[[A, b], [c, d]] - s [[I, 0], [0, 0]]`), `None` when
/// the input is not a plain state-space one (sampled loops, or the precorrected velocity,
/// whose expected response is a second dynamic system).
pub fn force_zeros(model: &LinearModel, actuator: usize) -> Result<Option<Vec<c64>>, LabError> {
    if model.timing != Timing::Analog {
        return Ok(None);
    }
    let (n, m) = (model.states(), model.masses);
    let reads_expected = (0..n)
        .any(|i| (0..m).any(|j| model.b_cmd[2][(i, j)] != 0.0 || model.b_cmd[3][(i, j)] != 0.0));
    if reads_expected || actuator >= m {
        return Ok(None);
    }
    // B(s) = B0 + s B1 (force and its rate), so C (sI - A)^-1 B(s) equals
    // C (sI - A)^-1 (B0 + A B1) + C B1.
    let b0 = Mat::from_fn(n, 1, |i, _| {
        (0..m)
            .map(|j| model.b_cmd[0][(i, j)] * model.command_masses[j])
            .sum::<f64>()
    });
    let b1 = Mat::from_fn(n, 1, |i, _| {
        (0..m)
            .map(|j| model.b_cmd[1][(i, j)] * model.command_masses[j])
            .sum::<f64>()
    });
    let b = &b0 + &model.a * &b1;
    let p = model.pressure_index(actuator);
    let c = model.areas[actuator];
    let d = c * b1[(p, 0)];
    let mut pencil = Mat::<f64>::zeros(n + 1, n + 1);
    let mut e = Mat::<f64>::zeros(n + 1, n + 1);
    for i in 0..n {
        for j in 0..n {
            pencil[(i, j)] = model.a[(i, j)];
        }
        pencil[(i, n)] = b[(i, 0)];
        e[(i, i)] = 1.0;
    }
    pencil[(n, p)] = c;
    pencil[(n, n)] = d;
    let ge = pencil
        .generalized_eigen(&e)
        .map_err(|e| LabError::Internal(format!("generalised eigenvalues failed: {e:?}")))?;
    let (sa, sb) = (ge.S_a(), ge.S_b());
    let scale = (0..n + 1)
        .flat_map(|i| (0..n + 1).map(move |j| (i, j)))
        .map(|(i, j)| pencil[(i, j)].abs())
        .fold(1.0, f64::max);
    let mut zeros: Vec<c64> = (0..n + 1)
        .filter_map(|k| {
            let (alpha, beta) = (sa[k], sb[k]);
            // An infinite zero has beta at rounding level against alpha.
            (beta.norm() > 1e-10 * alpha.norm().max(f64::MIN_POSITIVE) && beta.norm() > 0.0)
                .then(|| alpha / beta)
                .filter(|z| z.norm() < 1e8 * scale)
        })
        .collect();
    zeros.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    Ok(Some(zeros))
}
