//! `eft report`: one self-contained HTML page (inline SVG, no script, no network) for a
//! run's MCAP file or a sweep's `results.csv`: the figures, the summary tables, the
//! configuration and the record's provenance.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

use crate::figures::Figure;
use crate::figures::paper::{
    Named, SweepCurve, displacement_figure, envelope_figure, force_figure, spectra_figure,
    sweep_figure,
};
use eft_lab::envelope::{Demand, DemandCurve, ValveEnvelope, catalogue};
use eft_lab::error::LabError;
use eft_lab::mcap_in::StoredFile;

/// A report: the page and its figures (to save as PNG/SVG too).
#[derive(Clone, Debug)]
pub struct Report {
    /// The HTML page.
    pub html: String,
    /// (file stem, figure) of every figure on the page.
    pub figures: Vec<(String, Figure)>,
}

/// Build the report of `input`: an MCAP file of `eft run`, or a CSV of `eft batch` (or of
/// a study), chosen by the extension.
pub fn report(input: &Path) -> Result<Report, LabError> {
    let source = input.display().to_string();
    match input.extension().and_then(|e| e.to_str()) {
        Some("mcap") => run_report(&eft_lab::mcap_in::read(input)?, &source),
        Some("csv") => {
            let text = eft_io::input::read_text(input).map_err(|e| LabError::io(input, e))?;
            sweep_report(&text, &source)
        }
        _ => Err(LabError::field(
            &source,
            "is neither a .mcap run nor a .csv sweep".into(),
        )),
    }
}

/// Write `report` to `out` (HTML) atomically, and with `figures_dir` every figure as
/// `{stem}.svg` and `{stem}.png` there.
pub fn save(
    report: &Report,
    out: &Path,
    figures_dir: Option<&Path>,
    overwrite: bool,
) -> Result<(), LabError> {
    let mut outputs = eft_io::output::Outputs::new(&[], overwrite);
    stage(report, out, figures_dir, &mut outputs)?;
    outputs.commit().map_err(LabError::from)
}

/// [`save`] as outputs of a command, committed with the others.
pub fn stage(
    report: &Report,
    out: &Path,
    figures_dir: Option<&Path>,
    outputs: &mut eft_io::output::Outputs,
) -> Result<(), LabError> {
    if let Some(dir) = figures_dir {
        if dir.exists() && !dir.is_dir() {
            return Err(LabError::io(
                dir,
                std::io::Error::new(std::io::ErrorKind::NotADirectory, "is not a directory"),
            ));
        }
        std::fs::create_dir_all(dir).map_err(|e| LabError::io(dir, e))?;
        for (stem, fig) in &report.figures {
            fig.stage(&dir.join(stem), outputs)?;
        }
    }
    outputs
        .put(out, report.html.clone().into_bytes())
        .map_err(LabError::from)
}

/// HTML-escape text.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1040px;margin:1em auto;color:#222}\
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 6px;\
text-align:right}th{background:#eee}td.l,th.l{text-align:left}pre{background:#f6f6f6;\
padding:0.5em;overflow-x:auto}figure{margin:1em 0}svg{max-width:100%;height:auto}";

fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
         <style>{STYLE}</style></head><body>\n<h1>{}</h1>\n{body}\n<p><small>eft {} report. \
         Every figure is inline SVG; the page needs no network and no script.</small></p>\
         </body></html>\n",
        esc(title),
        esc(title),
        env!("CARGO_PKG_VERSION")
    )
}

/// The SVG of a figure, without its XML declaration, to sit inside the page.
fn inline(fig: &Figure, caption: &str) -> String {
    let svg = fig
        .svg
        .find("<svg")
        .map_or(fig.svg.as_str(), |i| &fig.svg[i..]);
    format!(
        "<figure>{svg}<figcaption>{}</figcaption></figure>\n",
        esc(caption)
    )
}

fn kv_table(rows: &BTreeMap<String, String>) -> String {
    let mut t = String::from("<table>");
    for (k, v) in rows {
        let _ = write!(
            t,
            "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>",
            esc(k),
            esc(v)
        );
    }
    t.push_str("</table>\n");
    t
}

/// The page of one MCAP file.
pub fn run_report(file: &StoredFile, source: &str) -> Result<Report, LabError> {
    let Some(first) = file.runs.first() else {
        return Err(LabError::field(source, "has no run".into()));
    };
    let mut body = format!(
        "<p>Source: <code>{}</code></p>\n<h2>Record</h2>\n",
        esc(source)
    );
    body.push_str(&kv_table(&file.record));
    body.push_str("<h2>Tracking summary</h2>\n<table><tr><th class=\"l\">variant</th><th>act</th>\
        <th>force delay (ms)</th><th>force norm. error (%)</th><th>force peak error (%)</th>\
        <th>displ. delay (ms)</th><th>displ. norm. error (%)</th><th>displ. peak error (%)</th>\
        <th>F/f_cmd near fn</th><th>peak force / A ps</th><th>peak spool</th><th class=\"l\">interlock</th></tr>\n");
    for r in &file.runs {
        for (i, a) in r.summary.actuators.iter().enumerate() {
            let trip = r.summary.interlock.as_ref().map_or("ok".to_string(), |t| {
                format!("{} (act {}) at {:.3} s", t.limit, t.actuator, t.time_s)
            });
            let _ = writeln!(
                body,
                "<tr><td class=\"l\">{}</td><td>{i}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td>\
                 <td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.3}</td><td>{:.2}</td><td>{:.2}</td>\
                 <td class=\"l\">{}</td></tr>",
                esc(&r.name),
                a.force.delay_ms,
                a.force.normalised_error_pct,
                a.force.peak_error_pct,
                a.displacement.delay_ms,
                a.displacement.normalised_error_pct,
                a.displacement.peak_error_pct,
                a.fourier_ratio_near_fn,
                a.peak_force_n / a.force_capacity_n,
                a.peak_spool,
                esc(&trip)
            );
        }
    }
    body.push_str("</table>\n<ul>");
    for r in &file.runs {
        let _ = write!(
            body,
            "<li><b>{}</b>: {}</li>",
            esc(&r.name),
            esc(&r.summary.description)
        );
    }
    body.push_str("</ul>\n<h2>Figures</h2>\n");
    let named: Vec<Named<'_>> = file
        .runs
        .iter()
        .map(|r| Named {
            name: &r.name,
            signals: &r.signals,
        })
        .collect();
    let fn_hz = first.summary.natural_frequency_hz;
    let mut figures = Vec::new();
    let n = first.summary.actuators.len();
    for i in 0..n {
        let sfx = if n > 1 {
            format!("-{i}")
        } else {
            String::new()
        };
        figures.push((format!("force{sfx}"), force_figure(&named, i)?, format!(
            "Fig. 4: command and measured force of actuator {i}, {:.1} s either side of the peak command.",
            crate::figures::paper::FORCE_WINDOW_S
        )));
        figures.push((format!("displacement{sfx}"), displacement_figure(&named, i)?, format!(
            "Figs. 6 and 10: displacement of mass {i}, expected (the base-excited structure) and measured."
        )));
        figures.push((format!("spectra{sfx}"), spectra_figure(&named, i, fn_hz)?, format!(
            "Figs. 6c and 10c: Hann-windowed amplitude spectra of command and measured force of actuator {i} and their ratio."
        )));
    }
    // Fig. 5 from the stored demand: the command and the expected velocity of each mass.
    let demand = Demand {
        dt_s: first.signals.dt,
        rk4_substeps: first.config.controller.substeps,
        time_s: first.signals.time.clone(),
        actuators: first
            .signals
            .actuators
            .iter()
            .zip(&first.signals.masses)
            .zip(&first.config.specimen.masses_kg)
            .map(|((a, m), kg)| DemandCurve {
                mass_kg: *kg,
                force_n: a.force_cmd.clone(),
                velocity_m_per_s: m.v_expected.clone(),
            })
            .collect(),
    };
    let envelopes = catalogue()
        .iter()
        .map(|v| ValveEnvelope::new(v, &first.config.actuator, eft_lab::envelope::DEFAULT_ALPHA))
        .collect::<Result<Vec<_>, _>>()?;
    figures.push((
        "envelope".into(),
        envelope_figure(&demand, &envelopes)?,
        "Fig. 5: force-velocity demand (command force, expected velocity) against each catalogue valve's envelope; crosses mark where each valve is first exceeded.".into(),
    ));
    for (_, fig, caption) in &figures {
        body.push_str(&inline(fig, caption));
    }
    body.push_str("<h2>Configuration</h2>\n");
    for r in &file.runs {
        let _ = writeln!(
            body,
            "<details><summary>{}</summary><pre>{}</pre></details>",
            esc(&r.name),
            esc(&r.config_toml)
        );
    }
    body.push_str("<h2>Output</h2>\n");
    body.push_str(&kv_table(&file.output));
    Ok(Report {
        html: page("eft run report", &body),
        figures: figures.into_iter().map(|(s, f, _)| (s, f)).collect(),
    })
}

/// A CSV table: header and rows of cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Csv {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<String>>,
}

/// Parse CSV as [`eft_lab::batch::to_csv`] writes it (quoted cells may hold commas, quotes
/// and newlines). Errors name the line.
pub fn parse_csv(text: &str, source: &str) -> Result<Csv, LabError> {
    let mut records: Vec<(usize, Vec<String>)> = Vec::new();
    let (mut cells, mut cell) = (Vec::new(), String::new());
    let (mut quoted, mut line, mut start) = (false, 1, 1);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                cell.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if cell.is_empty() => quoted = true,
            (false, ',') => cells.push(std::mem::take(&mut cell)),
            (false, '\n') => {
                cells.push(std::mem::take(&mut cell));
                records.push((start, std::mem::take(&mut cells)));
                line += 1;
                start = line;
            }
            (false, '\r') => {}
            (_, c) => {
                if c == '\n' {
                    line += 1;
                }
                cell.push(c);
            }
        }
    }
    if quoted {
        return Err(LabError::field(
            &format!("{source}:{start}"),
            "a quoted cell is not closed".into(),
        ));
    }
    if !cell.is_empty() || !cells.is_empty() {
        cells.push(cell);
        records.push((start, cells));
    }
    let mut it = records.into_iter();
    let Some((_, header)) = it.next() else {
        return Err(LabError::field(source, "is empty".into()));
    };
    let mut rows = Vec::new();
    for (l, r) in it {
        if r.len() != header.len() {
            return Err(LabError::field(
                &format!("{source}:{l}"),
                format!("has {} cells, the header {}", r.len(), header.len()),
            ));
        }
        rows.push(r);
    }
    Ok(Csv { header, rows })
}

/// Metrics a sweep report plots, with their axis labels.
pub const SWEEP_METRICS: [(&str, &str); 3] = [
    ("force_normalised_error_pct", "force normalised error (%)"),
    (
        "displacement_normalised_error_pct",
        "displacement normalised error (%)",
    ),
    ("force_delay_ms", "force delay (ms)"),
];

/// A labelled curve of (x, y) points, as gathered from the rows.
type Curve = (String, Vec<(f64, f64)>);

/// Most curves on one panel of a sweep figure before it is split by another parameter.
const MAX_CURVES: usize = 8;

/// The page of a sweep CSV (`eft batch` or a study): per metric, the metric against the
/// numeric parameter with the most values, one curve per combination of the others.
pub fn sweep_report(text: &str, source: &str) -> Result<Report, LabError> {
    let csv = parse_csv(text, source)?;
    let col = |name: &str| csv.header.iter().position(|h| h == name);
    let first_metric = col(eft_lab::batch::METRIC_COLUMNS[0]).ok_or_else(|| {
        LabError::field(
            source,
            format!(
                "has no {} column: not an eft sweep",
                eft_lab::batch::METRIC_COLUMNS[0]
            ),
        )
    })?;
    // Parameters: every column between `record` and the first metric, and the record.
    let start = col("record").map_or(0, |r| r + 1);
    let mut params: Vec<usize> = (start..first_metric).collect();
    if let Some(r) = col("record") {
        params.push(r);
    }
    let distinct =
        |c: usize| -> BTreeSet<&str> { csv.rows.iter().map(|r| r[c].as_str()).collect() };
    let numeric = |c: usize| csv.rows.iter().all(|r| r[c].parse::<f64>().is_ok());
    let x_col = params
        .iter()
        .copied()
        .filter(|&c| numeric(c) && distinct(c).len() > 1)
        .max_by_key(|&c| distinct(c).len());
    let mut others: Vec<usize> = params
        .iter()
        .copied()
        .filter(|&c| Some(c) != x_col && distinct(c).len() > 1)
        .collect();
    // Split into panels by the parameters with the fewest values until each panel has at
    // most MAX_CURVES curves.
    others.sort_by_key(|&c| distinct(c).len());
    let mut panel_keys = Vec::new();
    // A robustness study's factors have different units: one panel each.
    if let Some(k) = others.iter().position(|&c| csv.header[c] == "factor") {
        panel_keys.push(others.remove(k));
    }
    let count = |keys: &[usize]| keys.iter().map(|&c| distinct(c).len()).product::<usize>();
    while count(&others) > MAX_CURVES && others.len() > 1 {
        panel_keys.push(others.remove(0));
    }
    let x_name = x_col.map_or("run id".to_string(), |c| csv.header[c].clone());
    let log_x = x_col.is_some_and(|c| {
        let v: Vec<f64> = csv.rows.iter().filter_map(|r| r[c].parse().ok()).collect();
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |a, x| (a.0.min(*x), a.1.max(*x)));
        lo > 0.0 && hi / lo >= 8.0
    });
    let label_of = |r: &[String], keys: &[usize]| -> String {
        keys.iter()
            .map(|&c| format!("{} = {}", short(&csv.header[c]), r[c]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut body = format!(
        "<p>Source: <code>{}</code>, {} runs; x axis: {}.</p>\n",
        esc(source),
        csv.rows.len(),
        esc(&x_name)
    );
    let mut figures = Vec::new();
    for (metric, axis) in SWEEP_METRICS {
        let Some(mc) = col(metric) else { continue };
        // panel label -> curve label -> points
        // Panels and curves in the order the rows first show them (a study's rows come in
        // its own order: remedies none to feedforward, factors as listed).
        let mut panels: Vec<(String, Vec<Curve>)> = Vec::new();
        for (k, r) in csv.rows.iter().enumerate() {
            let x = x_col.map_or(k as f64, |c| r[c].parse().unwrap_or(f64::NAN));
            let y = r[mc].parse().unwrap_or(f64::NAN);
            let (p, c) = (label_of(r, &panel_keys), label_of(r, &others));
            let pi = panels.iter().position(|e| e.0 == p).unwrap_or_else(|| {
                panels.push((p, Vec::new()));
                panels.len() - 1
            });
            let curves = &mut panels[pi].1;
            let ci = curves.iter().position(|e| e.0 == c).unwrap_or_else(|| {
                curves.push((c, Vec::new()));
                curves.len() - 1
            });
            curves[ci].1.push((x, y));
        }
        for (j, (panel, curves)) in panels.iter().enumerate() {
            let curves: Vec<SweepCurve> = curves
                .iter()
                .map(|(label, pts)| {
                    let mut pts = pts.clone();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    SweepCurve {
                        label: if label.is_empty() {
                            metric.to_string()
                        } else {
                            label.clone()
                        },
                        x: pts.iter().map(|p| p.0).collect(),
                        y: pts.iter().map(|p| p.1).collect(),
                    }
                })
                .collect();
            let title = if panel.is_empty() {
                format!("{axis} against {}", short(&x_name))
            } else {
                format!("{axis}: {panel}")
            };
            // Errors span decades across rates and remedies: log y when they do.
            let ys = curves
                .iter()
                .flat_map(|c| c.y.iter())
                .filter(|v| v.is_finite());
            let (lo, hi) = ys.fold((f64::INFINITY, 0.0_f64), |a, v| (a.0.min(*v), a.1.max(*v)));
            let log_y = lo > 0.0 && hi / lo > 30.0;
            let x_label = if let Some(f) = panel.strip_prefix("factor = ") {
                let unit = if f.ends_with("_m_per_s") || f.ends_with("_periods") {
                    ""
                } else {
                    " (scale, 1 = exact)"
                };
                format!("{f}{unit}")
            } else {
                axis_label(&x_name)
            };
            let fig = sweep_figure(&title, &x_label, axis, &curves, log_x, log_y)?;
            body.push_str(&inline(&fig, &title));
            figures.push((format!("{metric}-{j}"), fig));
        }
    }
    body.push_str("<h2>Results</h2>\n<table><tr>");
    for h in &csv.header {
        let _ = write!(body, "<th>{}</th>", esc(h));
    }
    body.push_str("</tr>\n");
    for r in &csv.rows {
        body.push_str("<tr>");
        for c in r {
            let cell = match c.parse::<f64>() {
                Ok(v) if c.contains('.') || c.contains('e') => format!("{v:.4}"),
                _ => c.clone(),
            };
            let _ = write!(body, "<td>{}</td>", esc(&cell));
        }
        body.push_str("</tr>\n");
    }
    body.push_str("</table>\n");
    Ok(Report {
        html: page("eft sweep report", &body),
        figures,
    })
}

/// A parameter name without its section, for legends.
fn short(key: &str) -> &str {
    key.rsplit_once('.').map_or(key, |(_, k)| k)
}

/// An axis label with the unit a known parameter carries.
fn axis_label(key: &str) -> String {
    let unit = if key.ends_with("_hz") {
        " (Hz)"
    } else if key.ends_with("_periods") {
        " (controller periods)"
    } else if key.ends_with("_pct") {
        " (%)"
    } else if key.ends_with("scale") || key.ends_with("gain") {
        " (-)"
    } else {
        ""
    };
    format!("{}{unit}", short(key))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_cells_may_hold_quotes_commas_and_newlines() {
        let csv = parse_csv("a,b\n1,\"x, \"\"y\"\"\nz\"\n", "t.csv").unwrap();
        assert_eq!(csv.header, ["a", "b"]);
        assert_eq!(csv.rows, [["1", "x, \"y\"\nz"]]);
        let e = parse_csv("a,b\n1\n", "t.csv").unwrap_err().to_string();
        assert!(e.contains("t.csv:2"), "{e}");
        // An unclosed quote is an error naming its line, not the rest of the file in a cell.
        let e = parse_csv("a,b\n1,\"x\n2,3\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv:2") && e.contains("not closed"), "{e}");
    }

    #[test]
    fn html_is_escaped() {
        assert_eq!(esc("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
    }
}
