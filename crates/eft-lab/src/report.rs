//! What a run prints and saves: the table a test engineer reads at a glance, and the
//! machine-readable summary (JSON).

use serde::{Deserialize, Serialize};

use crate::run::RunSummary;
use eft_io::record::Record;

/// The record's provenance as it travels into every output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordInfo {
    /// File read.
    pub path: String,
    /// Format read.
    pub format: String,
    /// Station / component line, if the file has one.
    pub description: Option<String>,
    /// Samples.
    pub npts: usize,
    /// Sample interval (s).
    pub dt_s: f64,
    /// Peak ground acceleration (m/s^2, signed).
    pub pga_m_s2: f64,
    /// Peak ground acceleration (g, signed).
    pub pga_g: f64,
    /// Time of the PGA (s).
    pub pga_time_s: f64,
    /// Processing applied after reading.
    pub processing: Vec<String>,
}

impl RecordInfo {
    /// The provenance of `rec`.
    pub fn of(rec: &Record) -> Self {
        let p = rec.provenance();
        RecordInfo {
            path: p.path.clone(),
            format: p.format.to_string(),
            description: p.description.clone(),
            npts: p.npts,
            dt_s: p.dt,
            pga_m_s2: p.pga_sign * p.pga,
            pga_g: p.pga_sign * p.pga / eft_io::record::G,
            pga_time_s: p.pga_time,
            processing: p.processing.clone(),
        }
    }
}

/// The summary file of `eft run`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// eft version that wrote it.
    pub eft_version: String,
    /// The record.
    pub record: RecordInfo,
    /// One entry per variant.
    pub runs: Vec<RunSummary>,
}

impl Summary {
    /// Collect the summaries of one record's runs.
    pub fn new(rec: &Record, runs: Vec<RunSummary>) -> Self {
        Summary {
            eft_version: env!("CARGO_PKG_VERSION").into(),
            record: RecordInfo::of(rec),
            runs,
        }
    }

    /// As pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// The at-a-glance table.
    pub fn table(&self) -> String {
        let r = &self.record;
        let mut out = format!(
            "record  {} ({}{}) {} samples, dt {} s, PGA {:.4} g at {:.3} s\n",
            r.path,
            r.format,
            r.description
                .as_deref()
                .map(|d| format!(", {d}"))
                .unwrap_or_default(),
            r.npts,
            r.dt_s,
            r.pga_g,
            r.pga_time_s
        );
        if !r.processing.is_empty() {
            out.push_str(&format!(
                "        processing: {}\n",
                r.processing.join("; ")
            ));
        }
        if let Some(first) = self.runs.first() {
            out.push_str(&format!(
                "loop    fn = {:.3} Hz, {} steps of {:.1} us ({:.2} s)\n",
                first.natural_frequency_hz,
                first.steps,
                1e6 / first.rate_hz,
                first.duration_s
            ));
        }
        out.push_str(
            "\n                  force F vs f_cmd            displacement x vs expected   F/f_cmd   peak / capacity            interlock\n\
             variant       act delay ms  norm %  peak %    delay ms  norm %  peak %      near fn   force  veloc  flow  spool\n",
        );
        for run in &self.runs {
            for (i, a) in run.actuators.iter().enumerate() {
                let trip = match &run.interlock {
                    Some(t) => {
                        format!("TRIP {} (act {}) at {:.3} s", t.limit, t.actuator, t.time_s)
                    }
                    None => "ok".into(),
                };
                out.push_str(&format!(
                    "{:<13} {:>3} {:>8.2} {:>7.2} {:>7.2}    {:>8.2} {:>7.2} {:>7.2}      {:>7.3}   {:>5.2} {:>6.2} {:>5.2} {:>6.2}  {}\n",
                    if i == 0 { run.variant.as_str() } else { "" },
                    i,
                    a.force.delay_ms,
                    a.force.normalised_error_pct,
                    a.force.peak_error_pct,
                    a.displacement.delay_ms,
                    a.displacement.normalised_error_pct,
                    a.displacement.peak_error_pct,
                    a.fourier_ratio_near_fn,
                    a.peak_force_n / a.force_capacity_n,
                    a.peak_velocity_m_per_s / a.velocity_capacity_m_per_s,
                    a.peak_flow_m3_per_s / a.flow_capacity_m3_per_s,
                    a.peak_spool,
                    trip
                ));
                if let Some(p) = &a.post_trip {
                    out.push_str(&format!(
                        "{:<17} after the trip: peak force {:.2} of capacity, pressure {:.2} MPa, velocity {:.3} m/s, displacement {:.2} mm\n",
                        "",
                        p.peak_force_n / a.force_capacity_n,
                        p.peak_pressure_pa * 1e-6,
                        p.peak_velocity_m_per_s,
                        p.peak_displacement_m * 1e3
                    ));
                }
            }
        }
        out.push_str("\nvariants:\n");
        for run in &self.runs {
            out.push_str(&format!("  {:<13} {}\n", run.variant, run.description));
        }
        out
    }
}
