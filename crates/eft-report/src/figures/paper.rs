//! The paper's figures from our runs: force command against measured force (Fig. 4), the
//! force-velocity envelopes with the demand (Fig. 5), displacement expected against
//! measured and the force spectra (Figs. 6 and 10), and sweep results (metric against a
//! swept parameter). Units on the axes: kN, mm, mm/s, s, Hz.

use super::{Chart, Figure, Marker, Series, Style, VLine, line_chart, panels};
use eft_analysis::spectra::force_spectra;
use eft_lab::envelope::{Demand, ValveEnvelope, check};
use eft_lab::error::LabError;
use eft_lab::run::Signals;

/// Seconds shown either side of the peak command in the force figure, so that the lag of
/// a few milliseconds is visible.
pub const FORCE_WINDOW_S: f64 = 1.5;
/// Upper frequency of the spectra figures (Hz): the paper's Figs. 6c and 10c stop at 20.
pub const SPECTRUM_MAX_HZ: f64 = 20.0;

/// One run's signals under a name (a variant of a comparison set).
#[derive(Clone, Copy, Debug)]
pub struct Named<'a> {
    /// Variant name.
    pub name: &'a str,
    /// Its signals.
    pub signals: &'a Signals,
}

fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

/// Sample range `[i0, i1)` of `time` inside `[t0, t1]`.
fn window(time: &[f64], t0: f64, t1: f64) -> (usize, usize) {
    let i0 = time.partition_point(|t| *t < t0);
    let i1 = time.partition_point(|t| *t <= t1);
    (i0, i1.max(i0))
}

/// Fig. 4: command force and measured force of actuator `act` against time, one panel per
/// run, over [`FORCE_WINDOW_S`] either side of the first run's peak command.
pub fn force_figure(runs: &[Named<'_>], act: usize) -> Result<Figure, LabError> {
    let Some(first) = runs.first() else {
        return Err(LabError::internal("no run to plot"));
    };
    let a0 = actuator(first.signals, act)?;
    let k_pk = a0
        .force_cmd
        .iter()
        .enumerate()
        .fold(
            (0, 0.0),
            |b, (k, f)| if f.abs() > b.1 { (k, f.abs()) } else { b },
        )
        .0;
    let t_pk = first.signals.time.get(k_pk).copied().unwrap_or(0.0);
    let mut data = Vec::new();
    for r in runs {
        let a = actuator(r.signals, act)?;
        let (i0, i1) = window(
            &r.signals.time,
            t_pk - FORCE_WINDOW_S,
            t_pk + FORCE_WINDOW_S,
        );
        data.push((
            r.name,
            &r.signals.time[i0..i1],
            scaled(&a.force_cmd[i0..i1], 1e-3),
            scaled(&a.force[i0..i1], 1e-3),
        ));
    }
    let charts: Vec<Chart<'_>> = data
        .iter()
        .map(|(name, t, cmd, f)| Chart {
            title: format!("{name}: actuator {act}"),
            x_label: "time (s)".into(),
            y_label: "force (kN)".into(),
            series: vec![
                Series {
                    label: "command f_cmd = -m ag".into(),
                    x: t,
                    y: cmd,
                    style: Style::Dashed,
                },
                Series {
                    label: "measured F".into(),
                    x: t,
                    y: f,
                    style: Style::Line,
                },
            ],
            ..Chart::default()
        })
        .collect();
    panels("Force command and measured force (Fig. 4)", &charts)
}

/// Figs. 6a-b and 10a-b: displacement of mass `mass` relative to the ground, expected
/// (base-excited structure) against measured, one panel per run, over the whole record.
pub fn displacement_figure(runs: &[Named<'_>], mass: usize) -> Result<Figure, LabError> {
    let mut data = Vec::new();
    for r in runs {
        let m = r
            .signals
            .masses
            .get(mass)
            .ok_or_else(|| LabError::internal(format!("no mass {mass} in run {}", r.name)))?;
        data.push((
            r.name,
            &r.signals.time[..],
            scaled(&m.x_expected, 1e3),
            scaled(&m.x, 1e3),
        ));
    }
    let charts: Vec<Chart<'_>> = data
        .iter()
        .map(|(name, t, exp, x)| Chart {
            title: format!("{name}: mass {mass}"),
            x_label: "time (s)".into(),
            y_label: "displacement (mm)".into(),
            series: vec![
                Series {
                    label: "expected (base-excited)".into(),
                    x: t,
                    y: exp,
                    style: Style::Dashed,
                },
                Series {
                    label: "measured x".into(),
                    x: t,
                    y: x,
                    style: Style::Line,
                },
            ],
            ..Chart::default()
        })
        .collect();
    panels("Displacement, expected and measured (Figs. 6, 10)", &charts)
}

/// Figs. 6c and 10c: Hann-windowed amplitude spectra of the command and of each run's
/// measured force (actuator `act`), and their ratio F/f_cmd, up to
/// [`SPECTRUM_MAX_HZ`], with the natural frequency `fn_hz` marked.
pub fn spectra_figure(runs: &[Named<'_>], act: usize, fn_hz: f64) -> Result<Figure, LabError> {
    let mut specs = Vec::new();
    for r in runs {
        let a = actuator(r.signals, act)?;
        let s = force_spectra(&a.force_cmd, &a.force, r.signals.dt);
        let keep = s.freq_hz.partition_point(|f| *f <= SPECTRUM_MAX_HZ);
        specs.push((
            r.name,
            s.freq_hz[..keep].to_vec(),
            scaled(&s.command[..keep], 1e-3),
            scaled(&s.measured[..keep], 1e-3),
            s.ratio[..keep].to_vec(),
        ));
    }
    let Some(first) = specs.first() else {
        return Err(LabError::internal("no run to plot"));
    };
    let mut amp = Vec::new();
    let mut ratio = Vec::new();
    for (name, f, _, m, r) in &specs {
        amp.push(Series {
            label: format!("F, {name}"),
            x: f,
            y: m,
            style: Style::Line,
        });
        ratio.push(Series {
            label: (*name).to_string(),
            x: f,
            y: r,
            style: Style::Line,
        });
    }
    // The command last, so each run keeps one colour in both panels.
    amp.push(Series {
        label: "command f_cmd".into(),
        x: &first.1,
        y: &first.2,
        style: Style::Dashed,
    });
    let fn_line = vec![VLine {
        label: format!("fn = {fn_hz:.2} Hz"),
        x: fn_hz,
    }];
    let charts = [
        Chart {
            title: format!("amplitude spectra, actuator {act} (Hann window)"),
            x_label: "frequency (Hz)".into(),
            y_label: "Fourier amplitude (kN)".into(),
            x_range: Some((0.0, SPECTRUM_MAX_HZ)),
            series: amp,
            vlines: fn_line.clone(),
            ..Chart::default()
        },
        Chart {
            title: "amplitude ratio F / f_cmd".into(),
            x_label: "frequency (Hz)".into(),
            y_label: "F / f_cmd (-)".into(),
            x_range: Some((0.0, SPECTRUM_MAX_HZ)),
            y_range: Some((0.0, 1.6)),
            series: ratio,
            vlines: fn_line,
            ..Chart::default()
        },
    ];
    panels("Force spectra (Figs. 6c, 10c)", &charts)
}

/// Fig. 5: the demand `(v(t), f_cmd(t))` of every actuator against each valve's
/// force-velocity envelope (eq. 5), with the first exceedance of each valve marked.
pub fn envelope_figure(demand: &Demand, envelopes: &[ValveEnvelope]) -> Result<Figure, LabError> {
    let mut owned = Vec::new();
    for (i, c) in demand.actuators.iter().enumerate() {
        owned.push((
            format!("demand, actuator {i}"),
            scaled(&c.velocity_m_per_s, 1e3),
            scaled(&c.force_n, 1e-3),
        ));
    }
    for e in envelopes {
        let b = e.boundary(200);
        owned.push((
            format!("{} envelope (alpha = {})", e.name, e.alpha),
            scaled(&b.velocity_m_per_s, 1e3),
            scaled(&b.force_n, 1e-3),
        ));
    }
    let mut markers = Vec::new();
    for (j, e) in envelopes.iter().enumerate() {
        let v = check(demand, e);
        let Some(t) = v.first_exceedance_s else {
            continue;
        };
        let k = demand.time_s.partition_point(|s| *s < t);
        let worst = v
            .actuators
            .iter()
            .filter(|a| a.first_exceedance_s == Some(t))
            .map(|a| a.actuator)
            .next()
            .unwrap_or(0);
        if let Some(c) = demand.actuators.get(worst) {
            if k < c.force_n.len() {
                markers.push(Marker {
                    label: format!("{} first leaves at {t:.2} s", e.name),
                    x: c.velocity_m_per_s[k] * 1e3,
                    y: c.force_n[k] * 1e-3,
                    colour_of: Some(demand.actuators.len() + j),
                });
            }
        }
    }
    let series = owned
        .iter()
        .enumerate()
        .map(|(j, (label, x, y))| Series {
            label: label.clone(),
            x,
            y,
            style: if j < demand.actuators.len() {
                Style::Line
            } else {
                Style::Dashed
            },
        })
        .collect();
    // Zoom on the demand, as the paper does: the envelopes' velocity limits near the
    // demand are what decides, not their far corners.
    let peak = |f: fn(&eft_lab::envelope::DemandCurve) -> &Vec<f64>| {
        demand
            .actuators
            .iter()
            .flat_map(|c| f(c).iter())
            .fold(0.0_f64, |a, v| a.max(v.abs()))
    };
    let (v_pk, f_pk) = (
        peak(|c| &c.velocity_m_per_s) * 1e3,
        peak(|c| &c.force_n) * 1e-3,
    );
    let zoom = |p: f64, k: f64| (p > 0.0).then_some((-k * p, k * p));
    line_chart(&Chart {
        title: "Force-velocity demand and servovalve envelopes (Fig. 5)".into(),
        x_range: zoom(v_pk, 1.6),
        y_range: zoom(f_pk, 2.5),
        x_label: "velocity relative to the ground (mm/s)".into(),
        y_label: "force (kN)".into(),
        series,
        markers,
        ..Chart::default()
    })
}

/// One curve of a sweep figure: a metric against the swept parameter.
#[derive(Clone, Debug)]
pub struct SweepCurve {
    /// Legend text (the other parameters' values).
    pub label: String,
    /// Parameter values.
    pub x: Vec<f64>,
    /// Metric values.
    pub y: Vec<f64>,
}

/// A metric against a swept parameter, one curve per combination of the other
/// parameters; `log_x` for rates and other geometric sweeps, `log_y` for errors that
/// span decades.
pub fn sweep_figure(
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[SweepCurve],
    log_x: bool,
    log_y: bool,
) -> Result<Figure, LabError> {
    line_chart(&Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        log_x,
        log_y,
        series: curves
            .iter()
            .map(|c| Series {
                label: c.label.clone(),
                x: &c.x,
                y: &c.y,
                style: Style::LinePoints,
            })
            .collect(),
        ..Chart::default()
    })
}

fn actuator(s: &Signals, act: usize) -> Result<&eft_lab::run::ActuatorSignals, LabError> {
    s.actuators
        .get(act)
        .ok_or_else(|| LabError::internal(format!("no actuator {act}")))
}
