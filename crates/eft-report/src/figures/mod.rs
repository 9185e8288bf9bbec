//! Figures as SVG and PNG, drawn by plotters, from plain slices.
//!
//! [`line_chart`] draws one [`Chart`]; [`panels`] stacks several sharing one title (Bode
//! magnitude over phase, Fig. 6's three panels); [`bode_chart`] draws frequency responses.
//! The figures of runs, envelopes and sweeps built on them are in [`paper`].
//!
//! Text is laid out and rasterised with the DejaVu Sans font embedded in this crate
//! (ab_glyph), so a PNG looks the same on a machine without any font installed. The SVG
//! names the family `sans-serif`, which every browser has.

pub mod paper;

use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use rustfft::num_complex::Complex64;

use eft_lab::error::LabError;

/// DejaVu Sans 2.37 (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Width of a figure (px).
pub const WIDTH: u32 = 1000;
/// Height of one panel (px).
pub const PANEL_HEIGHT: u32 = 420;
/// Plot at most this many points per series: min/max per bucket keeps every peak visible.
pub const MAX_POINTS: usize = 4000;

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(0, 0, 0),
];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line (targets, references).
    Dashed,
    /// Dots, no line (sweep points).
    Points,
    /// A solid line with a dot at each point (a curve through few points).
    LinePoints,
}

/// One labelled series of (x, y) pairs; non-finite points break the line.
#[derive(Clone, Debug)]
pub struct Series<'a> {
    /// Legend text.
    pub label: String,
    /// x values (axis unit).
    pub x: &'a [f64],
    /// y values (axis unit), as many as `x`.
    pub y: &'a [f64],
    /// Line, dashed or points.
    pub style: Style,
}

/// A labelled point drawn as a cross, e.g. the first exceedance of an envelope.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Legend text.
    pub label: String,
    /// x (axis unit).
    pub x: f64,
    /// y (axis unit).
    pub y: f64,
    /// Draw it in the colour of this series (index into [`Chart::series`]); None: black.
    pub colour_of: Option<usize>,
}

/// A labelled vertical line across the plot, e.g. the natural frequency.
#[derive(Clone, Debug)]
pub struct VLine {
    /// Legend text.
    pub label: String,
    /// x (axis unit).
    pub x: f64,
}

/// One chart: axes, series, markers.
#[derive(Clone, Debug, Default)]
pub struct Chart<'a> {
    /// Title above the plot.
    pub title: String,
    /// x-axis label with its unit, e.g. "time (s)".
    pub x_label: String,
    /// y-axis label with its unit.
    pub y_label: String,
    /// Logarithmic x axis (non-positive x are left out).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y are left out).
    pub log_y: bool,
    /// x range; None: the data's.
    pub x_range: Option<(f64, f64)>,
    /// y range; None: the data's, padded 5 %.
    pub y_range: Option<(f64, f64)>,
    /// The series.
    pub series: Vec<Series<'a>>,
    /// Crosses with labels.
    pub markers: Vec<Marker>,
    /// Vertical lines with labels.
    pub vlines: Vec<VLine>,
}

/// A drawn figure: SVG text and PNG bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The SVG document.
    pub svg: String,
    /// The PNG file.
    pub png: Vec<u8>,
}

impl Figure {
    /// Write `{stem}.svg` and `{stem}.png` atomically.
    pub fn save(&self, stem: &std::path::Path, overwrite: bool) -> Result<(), LabError> {
        let mut outputs = eft_io::output::Outputs::new(&[], overwrite);
        self.stage(stem, &mut outputs)?;
        outputs.commit().map_err(LabError::from)
    }

    /// `{stem}.svg` and `{stem}.png` as outputs of a command, committed with the others.
    pub fn stage(
        &self,
        stem: &std::path::Path,
        outputs: &mut eft_io::output::Outputs,
    ) -> Result<(), LabError> {
        outputs.put(&stem.with_extension("svg"), self.svg.clone().into_bytes())?;
        outputs
            .put(&stem.with_extension("png"), self.png.clone())
            .map_err(LabError::from)
    }
}

fn register_font() -> Result<(), LabError> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(LabError::internal(
            "the embedded DejaVu Sans font does not parse",
        ))
    }
}

/// Draw one chart.
pub fn line_chart(chart: &Chart<'_>) -> Result<Figure, LabError> {
    panels("", std::slice::from_ref(chart))
}

/// Draw `charts` stacked top to bottom under one `title` (empty: none).
pub fn panels(title: &str, charts: &[Chart<'_>]) -> Result<Figure, LabError> {
    register_font()?;
    if charts.is_empty() {
        return Err(LabError::internal("a figure needs at least one chart"));
    }
    let title_h = if title.is_empty() { 0 } else { 40 };
    let size = (WIDTH, title_h + PANEL_HEIGHT * charts.len() as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw_all(&root, title, title_h, charts)?;
        root.present().map_err(draw_error)?;
    }
    let mut rgb = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw_all(&root, title, title_h, charts)?;
        root.present().map_err(draw_error)?;
    }
    Ok(Figure {
        svg,
        png: encode_png(&rgb, size)?,
    })
}

fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, LabError> {
    let mut png = Vec::new();
    let mut enc = png::Encoder::new(&mut png, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(LabError::internal)?;
    writer.write_image_data(rgb).map_err(LabError::internal)?;
    writer.finish().map_err(LabError::internal)?;
    Ok(png)
}

fn draw_error(e: impl std::fmt::Display) -> LabError {
    LabError::internal(format!("drawing a figure: {e}"))
}

fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    title_h: u32,
    charts: &[Chart<'_>],
) -> Result<(), LabError> {
    root.fill(&WHITE).map_err(draw_error)?;
    let body = if title.is_empty() {
        root.clone()
    } else {
        let (top, body) = root.split_vertically(title_h);
        top.titled(title, (FAMILY, 24).into_font())
            .map_err(draw_error)?;
        body
    };
    let areas = body.split_evenly((charts.len(), 1));
    for (area, chart) in areas.iter().zip(charts) {
        draw_chart(area, chart)?;
    }
    Ok(())
}

/// The finite points of a series that an axis can show, split where a point is missing.
/// With a fixed range, points outside it break the line too: plotters would clamp them
/// onto the frame and draw lines along it.
fn segments(s: &Series<'_>, chart: &Chart<'_>) -> Vec<Vec<(f64, f64)>> {
    let (log_x, log_y) = (chart.log_x, chart.log_y);
    let n = s.x.len().min(s.y.len());
    let inside = |v: f64, r: Option<(f64, f64)>| r.is_none_or(|(lo, hi)| v >= lo && v <= hi);
    let ok = |x: f64, y: f64| {
        x.is_finite()
            && y.is_finite()
            && (!log_x || x > 0.0)
            && (!log_y || y > 0.0)
            && inside(x, chart.x_range)
            && inside(y, chart.y_range)
    };
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for i in 0..n {
        if ok(s.x[i], s.y[i]) {
            cur.push((s.x[i], s.y[i]));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter().map(|seg| thin(&seg)).collect()
}

/// At most [`MAX_POINTS`] points: for x in order, the min and max of each bucket (in
/// their order), so peaks survive; otherwise every k-th point.
fn thin(seg: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if seg.len() <= MAX_POINTS {
        return seg.to_vec();
    }
    let ordered = seg.windows(2).all(|w| w[1].0 >= w[0].0);
    if !ordered {
        let k = seg.len().div_ceil(MAX_POINTS);
        return seg.iter().step_by(k).copied().collect();
    }
    let bucket = seg.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for chunk in seg.chunks(bucket) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

/// The range of `values` (finite, and positive on a log axis), padded; a safe default
/// when empty or flat.
fn range_of(values: impl Iterator<Item = f64>, log: bool, pad: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        if hi <= lo {
            return (lo / 2.0, hi * 2.0);
        }
        if pad {
            let r = (hi / lo).powf(0.05);
            return (lo / r, hi * r);
        }
        return (lo, hi);
    }
    if hi <= lo {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - d, hi + d);
    }
    if pad {
        let d = 0.05 * (hi - lo);
        return (lo - d, hi + d);
    }
    (lo, hi)
}

fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart<'_>,
) -> Result<(), LabError> {
    let segs: Vec<Vec<Vec<(f64, f64)>>> = chart.series.iter().map(|s| segments(s, chart)).collect();
    let all = || segs.iter().flatten().flatten();
    let xs = all()
        .map(|p| p.0)
        .chain(chart.markers.iter().map(|m| m.x))
        .chain(chart.vlines.iter().map(|v| v.x));
    let x = chart
        .x_range
        .unwrap_or_else(|| range_of(xs, chart.log_x, false));
    let ys = all().map(|p| p.1).chain(chart.markers.iter().map(|m| m.y));
    let y = chart
        .y_range
        .unwrap_or_else(|| range_of(ys, chart.log_y, true));
    match (chart.log_x, chart.log_y) {
        (false, false) => plot(area, chart, &segs, x, y, x.0..x.1, y.0..y.1),
        (true, false) => plot(area, chart, &segs, x, y, (x.0..x.1).log_scale(), y.0..y.1),
        (false, true) => plot(area, chart, &segs, x, y, x.0..x.1, (y.0..y.1).log_scale()),
        (true, true) => plot(
            area,
            chart,
            &segs,
            x,
            y,
            (x.0..x.1).log_scale(),
            (y.0..y.1).log_scale(),
        ),
    }
}

fn plot<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart<'_>,
    segs: &[Vec<Vec<(f64, f64)>>],
    x: (f64, f64),
    y: (f64, f64),
    x_axis: X,
    y_axis: Y,
) -> Result<(), LabError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut ctx = ChartBuilder::on(area)
        .caption(&chart.title, (FAMILY, 20).into_font())
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(x_axis, y_axis)
        .map_err(draw_error)?;
    ctx.configure_mesh()
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .axis_desc_style((FAMILY, 16).into_font())
        .label_style((FAMILY, 14).into_font())
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(draw_error)?;
    let mut legend = false;
    for (k, (s, parts)) in chart.series.iter().zip(segs).enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let line = ShapeStyle::from(colour).stroke_width(2);
        for (j, seg) in parts.iter().enumerate() {
            let label = j == 0 && !s.label.is_empty();
            let pts = seg.iter().copied();
            let anno = match s.style {
                Style::Line => ctx
                    .draw_series(LineSeries::new(pts, line))
                    .map_err(draw_error)?,
                Style::Dashed => ctx
                    .draw_series(DashedLineSeries::new(pts, 8, 5, line))
                    .map_err(draw_error)?,
                Style::Points => ctx
                    .draw_series(pts.map(|p| Circle::new(p, 3, colour.filled())))
                    .map_err(draw_error)?,
                Style::LinePoints => {
                    ctx.draw_series(LineSeries::new(pts.clone(), line))
                        .map_err(draw_error)?;
                    ctx.draw_series(pts.map(|p| Circle::new(p, 3, colour.filled())))
                        .map_err(draw_error)?
                }
            };
            if label {
                legend = true;
                anno.label(s.label.as_str())
                    .legend(move |(lx, ly)| PathElement::new(vec![(lx, ly), (lx + 20, ly)], line));
            }
        }
    }
    for v in &chart.vlines {
        let style = ShapeStyle::from(RGBColor(90, 90, 90)).stroke_width(1);
        let anno = ctx
            .draw_series(DashedLineSeries::new([(v.x, y.0), (v.x, y.1)], 4, 4, style))
            .map_err(draw_error)?;
        if !v.label.is_empty() {
            legend = true;
            anno.label(v.label.as_str())
                .legend(move |(lx, ly)| PathElement::new(vec![(lx, ly), (lx + 20, ly)], style));
        }
    }
    for m in &chart.markers {
        let colour = m.colour_of.map_or(BLACK, |k| COLOURS[k % COLOURS.len()]);
        let style = ShapeStyle::from(colour).stroke_width(3);
        let anno = ctx
            .draw_series(std::iter::once(Cross::new((m.x, m.y), 9, style)))
            .map_err(draw_error)?;
        if !m.label.is_empty() {
            legend = true;
            anno.label(m.label.as_str())
                .legend(move |(lx, ly)| Cross::new((lx + 10, ly), 6, style));
        }
    }
    if legend {
        ctx.configure_series_labels()
            .position(legend_corner(chart, segs, x, y))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .label_font((FAMILY, 14).into_font())
            .draw()
            .map_err(draw_error)?;
    }
    Ok(())
}

/// The corner whose box (40 % of the width, 35 % of the height) holds the fewest data
/// points, so the legend hides as little as possible.
fn legend_corner(
    chart: &Chart<'_>,
    segs: &[Vec<Vec<(f64, f64)>>],
    x: (f64, f64),
    y: (f64, f64),
) -> SeriesLabelPosition {
    let frac = |v: f64, (lo, hi): (f64, f64), log: bool| {
        if log {
            (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        }
    };
    let mut count = [0usize; 4];
    for &(px, py) in segs.iter().flatten().flatten() {
        let (u, v) = (frac(px, x, chart.log_x), frac(py, y, chart.log_y));
        let (left, right, low, high) = (u < 0.4, u > 0.6, v < 0.35, v > 0.65);
        for (k, inside) in [high && right, high && left, low && left, low && right]
            .into_iter()
            .enumerate()
        {
            count[k] += usize::from(inside);
        }
    }
    let corners = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerLeft,
        SeriesLabelPosition::LowerRight,
    ];
    // Ties keep the first corner, upper right.
    let best = (0..4).min_by_key(|&k| (count[k], k)).unwrap_or(0);
    corners[best].clone()
}

/// A tick label: few digits, scientific notation for very large or small numbers.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// Bode plot: magnitude (dB) over phase (degrees) against frequency (Hz, log axis), one
/// curve per `(label, response)`, each response sampled at `freq_hz`. The phase is
/// unwrapped along frequency so it does not jump by 360 degrees.
pub fn bode_chart(
    title: &str,
    freq_hz: &[f64],
    curves: &[(&str, &[Complex64])],
    vlines: &[VLine],
) -> Result<Figure, LabError> {
    let mag: Vec<Vec<f64>> = curves
        .iter()
        .map(|(_, h)| h.iter().map(|z| 20.0 * z.norm().log10()).collect())
        .collect();
    let phase: Vec<Vec<f64>> = curves.iter().map(|(_, h)| unwrapped_phase_deg(h)).collect();
    fn series<'a>(
        curves: &[(&str, &[Complex64])],
        freq_hz: &'a [f64],
        v: &'a [Vec<f64>],
    ) -> Vec<Series<'a>> {
        curves
            .iter()
            .zip(v)
            .map(|((label, _), y)| Series {
                label: (*label).to_string(),
                x: freq_hz,
                y,
                style: Style::Line,
            })
            .collect()
    }
    let charts = [
        Chart {
            title: "magnitude".into(),
            x_label: "frequency (Hz)".into(),
            y_label: "magnitude (dB)".into(),
            log_x: true,
            series: series(curves, freq_hz, &mag),
            vlines: vlines.to_vec(),
            ..Chart::default()
        },
        Chart {
            title: "phase".into(),
            x_label: "frequency (Hz)".into(),
            y_label: "phase (degrees)".into(),
            log_x: true,
            series: series(curves, freq_hz, &phase),
            vlines: vlines.to_vec(),
            ..Chart::default()
        },
    ];
    panels(title, &charts)
}

/// Bode plot of one quantity of an [`analysis`](eft_analysis) result: every curve of
/// that quantity, labelled by variant (and actuator when there are several).
pub fn bode_figure(
    bode: &eft_analysis::response::Bode,
    quantity: eft_analysis::response::Quantity,
    title: &str,
    vlines: &[VLine],
) -> Result<Figure, LabError> {
    let several = bode.curves.iter().any(|c| c.actuator > 0);
    // A curve equal to an earlier one (the configured loop is usually one of the comparison
    // set) would hide under it: draw it once, with both names.
    let mut chosen: Vec<&eft_analysis::response::BodeCurve> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    for c in bode.curves.iter().filter(|c| c.quantity == quantity) {
        let name = match several {
            true => format!("{}, actuator {}", c.label, c.actuator + 1),
            false => c.label.clone(),
        };
        let same = |k: &&eft_analysis::response::BodeCurve| {
            k.actuator == c.actuator && k.values == c.values
        };
        match chosen.iter().position(same) {
            Some(i) => labels[i] = format!("{} = {}", labels[i], c.label),
            None => {
                chosen.push(c);
                labels.push(name);
            }
        }
    }
    let curves: Vec<(&str, &[Complex64])> = chosen
        .iter()
        .zip(&labels)
        .map(|(c, l)| (l.as_str(), c.values.as_slice()))
        .collect();
    bode_chart(title, &bode.freq_hz, &curves, vlines)
}

/// The phase of `h` in degrees, unwrapped: consecutive values never differ by more than
/// 180 degrees.
pub fn unwrapped_phase_deg(h: &[Complex64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(h.len());
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for z in h {
        let p = z.arg().to_degrees();
        if let Some(q) = prev {
            let d = p + offset - q;
            offset -= 360.0 * (d / 360.0).round();
        }
        let v = p + offset;
        out.push(v);
        prev = Some(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_peaks_of_a_long_series() {
        let seg: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64, if i == 54_321 { 7.0 } else { (i as f64).sin() }))
            .collect();
        let t = thin(&seg);
        assert!(t.len() <= MAX_POINTS + 2);
        assert!(t.contains(&(54_321.0, 7.0)));
        assert!(t.windows(2).all(|w| w[1].0 >= w[0].0));
    }

    #[test]
    fn missing_points_break_a_line_and_log_axes_drop_non_positive_values() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.0, f64::NAN, 2.0, -1.0, 3.0];
        let s = Series {
            label: String::new(),
            x: &x,
            y: &y,
            style: Style::Line,
        };
        let mut chart = Chart::default();
        assert_eq!(segments(&s, &chart).len(), 2);
        chart.log_y = true;
        assert_eq!(
            segments(&s, &chart),
            vec![vec![(1.0, 1.0)], vec![(3.0, 2.0)], vec![(5.0, 3.0)]]
        );
        chart.x_range = Some((0.0, 3.5));
        assert_eq!(
            segments(&s, &chart),
            vec![vec![(1.0, 1.0)], vec![(3.0, 2.0)]]
        );
    }

    #[test]
    fn unwrapping_follows_a_pure_delay_past_minus_180_degrees() {
        // e^{-i w tau}: the phase falls linearly, -360 f tau degrees, with no jumps.
        let tau = 0.01;
        let f: Vec<f64> = (1..400).map(|k| k as f64 * 0.5).collect();
        let h: Vec<Complex64> = f
            .iter()
            .map(|f| Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * f * tau))
            .collect();
        let p = unwrapped_phase_deg(&h);
        for (fi, pi) in f.iter().zip(&p) {
            assert!((pi + 360.0 * fi * tau).abs() < 1e-9, "{fi}: {pi}");
        }
    }

    #[test]
    fn a_bode_chart_has_a_magnitude_and_a_phase_panel() {
        // a / (s + a) at a = 2 pi 10: -3 dB and -45 degrees at 10 Hz.
        let f: Vec<f64> = (0..200).map(|k| 0.1 * 1.05_f64.powi(k)).collect();
        let a = 2.0 * std::f64::consts::PI * 10.0;
        let h: Vec<Complex64> = f
            .iter()
            .map(|f| Complex64::new(a, 0.0) / Complex64::new(a, 2.0 * std::f64::consts::PI * f))
            .collect();
        let fig = bode_chart("lag", &f, &[("a/(s+a)", &h)], &[]).unwrap();
        for text in [
            "magnitude (dB)",
            "phase (degrees)",
            "frequency (Hz)",
            "a/(s+a)",
        ] {
            assert!(fig.svg.contains(text), "{text}");
        }
        let p = unwrapped_phase_deg(&h);
        let k = f.iter().position(|x| *x >= 10.0).unwrap();
        let expected = -(f[k] / 10.0).atan().to_degrees();
        assert!((p[k] - expected).abs() < 1e-9);
    }

    #[test]
    fn a_chart_draws_as_svg_with_its_labels_and_as_a_png() {
        let x: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let fig = line_chart(&Chart {
            title: "a sine".into(),
            x_label: "time (s)".into(),
            y_label: "force (kN)".into(),
            series: vec![Series {
                label: "sin t".into(),
                x: &x,
                y: &y,
                style: Style::Line,
            }],
            markers: vec![Marker {
                label: "peak".into(),
                x: 1.6,
                y: 1.0,
                colour_of: None,
            }],
            ..Chart::default()
        })
        .unwrap();
        for text in ["a sine", "time (s)", "force (kN)", "sin t", "peak"] {
            assert!(fig.svg.contains(text), "{text}");
        }
        assert_eq!(&fig.png[..8], b"\x89PNG\r\n\x1a\n");
        // The PNG decodes to the declared size, and text was rasterised: the embedded
        // font drew dark pixels in the title band above the plot.
        let decoder = png::Decoder::new(std::io::Cursor::new(&fig.png));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (WIDTH, PANEL_HEIGHT));
        let dark = buf[..(WIDTH * 3 * 30) as usize]
            .chunks(3)
            .filter(|p| p.iter().all(|c| *c < 100))
            .count();
        assert!(dark > 50, "{dark} dark pixels in the title band");
    }
}
