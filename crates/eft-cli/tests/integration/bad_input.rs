//! The bad-input catalogue (docs/bad-input.md), one test per row, through the real `eft`
//! binary: each checks the exit code, that the message names the file, line or field, and
//! that no output (nor a temporary file) is left behind. Row ids match the doc's table.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A scratch directory holding one row's inputs; outputs go to `out.mcap` / `out.json`.
struct Row {
    dir: tempfile::TempDir,
}

impl Row {
    fn new() -> Self {
        Row {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Write an input file and return its name.
    fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> String {
        std::fs::write(self.path().join(name), bytes).unwrap();
        name.to_string()
    }

    /// Run `eft` in the row's directory.
    fn eft(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_eft"))
            .args(args)
            .current_dir(self.path())
            .output()
            .unwrap()
    }

    /// `eft run --record records/elcentro.csv EXTRA..` in the row's directory.
    fn elcentro_run(&self, extra: &[&str]) -> Output {
        let rec = elcentro();
        let mut args = vec!["run", "--record", &rec];
        args.extend(extra);
        self.eft(&args)
    }

    /// `eft run --record REC EXTRA.. --out out.mcap --summary out.json`.
    fn run(&self, rec: &str, extra: &[&str]) -> Output {
        let mut args = vec!["run", "--record", rec];
        args.extend(extra);
        args.extend(["--out", "out.mcap", "--summary", "out.json"]);
        self.eft(&args)
    }

    /// Every file in the directory but `inputs`.
    fn outputs(&self, inputs: &[&str]) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(self.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| !inputs.contains(&n.as_str()))
            .collect();
        names.sort();
        names
    }
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The run failed with `code`, its message holds every word, and nothing but `inputs` is left.
fn fails(row: &Row, out: &Output, code: i32, words: &[&str], inputs: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for w in words {
        assert!(err.contains(w), "stderr lacks {w:?}: {err}");
    }
    // One line with the `eft: error:` prefix, never a panic or a backtrace.
    assert!(
        err.starts_with("eft: error: ") || err.starts_with("error: "),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        row.outputs(inputs),
        Vec::<String>::new(),
        "output left behind"
    );
}

/// The run succeeded and wrote both outputs (and no temporary file).
fn succeeds(row: &Row, out: &Output, inputs: &[&str]) -> String {
    assert!(out.status.success(), "{}", stderr(out));
    assert_eq!(row.outputs(inputs), ["out.json", "out.mcap"]);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A PEER .AT2 file with the given units line, NPTS/DT line and data lines.
fn at2(units: &str, npts_dt: &str, data: &[&str]) -> String {
    let mut s =
        format!("PEER NGA STRONG MOTION DATABASE RECORD\nTEST, STATION, 000\n{units}\n{npts_dt}\n");
    for line in data {
        s.push_str(line);
        s.push('\n');
    }
    s
}

const G_UNITS: &str = "ACCELERATION TIME SERIES IN UNITS OF G";

fn elcentro() -> String {
    let p: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "..",
        "..",
        "records",
        "elcentro.csv",
    ]
    .iter()
    .collect();
    p.display().to_string()
}

/// `eft run --record REC` under a 1 GB address-space limit, where an allocation sized from
/// the input aborts instead of exiting 2.
fn run_in_1_gb(row: &Row, rec: &str) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1000000 && exec '{}' run --record {rec} --out out.mcap --summary out.json",
            env!("CARGO_BIN_EXE_eft")
        ))
        .current_dir(row.path())
        .output()
        .unwrap()
}

/// `eft run` on El Centro's first 0.2 s with config file `cfg` (TOML text).
fn run_config(cfg: &str, words: &[&str]) {
    let row = Row::new();
    let c = row.write("c.toml", cfg);
    let out = row.run(&elcentro(), &["--to", "0.2", "--config", &c]);
    fails(&row, &out, 2, words, &["c.toml"]);
}

// ---- records ----------------------------------------------------------------------

#[test]
fn r01_empty_record() {
    let row = Row::new();
    let rec = row.write("empty.csv", "");
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["empty.csv", "file is empty"], &[&rec]);
}

#[test]
fn r02_csv_header_only() {
    let row = Row::new();
    let rec = row.write("hdr.csv", "time_s,accel_g\n");
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["hdr.csv:1:", "no data values"], &[&rec]);
}

#[test]
fn r03_at2_header_only() {
    let row = Row::new();
    let rec = row.write("hdr.AT2", at2(G_UNITS, "NPTS=    3, DT=   .0100 SEC,", &[]));
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["hdr.AT2:4:", "no data values"], &[&rec]);
}

#[test]
fn r04_binary_garbage() {
    let row = Row::new();
    // A fixed pseudo-random byte string (xorshift), so the row is reproducible.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let bytes: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 56) as u8
        })
        .collect();
    let rec = row.write("garbage.AT2", bytes);
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["garbage.AT2:"], &[&rec]);
}

#[test]
fn r05_utf8_bom_is_accepted() {
    let row = Row::new();
    let rec = row.write(
        "bom.csv",
        "\u{feff}time_s,accel_g\n0.0,0.0\n0.01,0.1\n0.02,-0.2\n0.03,0.0\n",
    );
    let stdout = succeeds(&row, &row.run(&rec, &[]), &[&rec]);
    // The reader saw 4 samples and the peak -0.2 g at 0.02 s.
    assert!(
        stdout.contains("4 samples, dt 0.01 s, PGA -0.2000 g at 0.020 s"),
        "{stdout}"
    );
}

#[test]
fn r06_crlf_line_ends_are_accepted() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS=    4, DT=   .0100 SEC,",
        &[" .0 .1E+00 -.2E+00 .0"],
    );
    let rec = row.write("crlf.AT2", text.replace('\n', "\r\n"));
    let stdout = succeeds(&row, &row.run(&rec, &[]), &[&rec]);
    assert!(
        stdout.contains("4 samples, dt 0.01 s, PGA -0.2000 g at 0.020 s"),
        "{stdout}"
    );
}

#[test]
fn r07_non_numeric_token_names_line_and_column() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS=    6, DT=   .0100 SEC,",
        &[" .1E-01 .2E-01 .3E-01", " .4E-01 .5E-0x .6E-01"],
    );
    let rec = row.write("token.AT2", text);
    let out = row.run(&rec, &[]);
    fails(
        &row,
        &out,
        2,
        &["token.AT2:6:", "column 2", "\".5E-0x\" is not a number"],
        &[&rec],
    );
}

#[test]
fn r08_nan_value() {
    let row = Row::new();
    let rec = row.write("nan.csv", "time_s,accel_g\n0.0,0.1\n0.02,nan\n0.04,0.2\n");
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["nan.csv:3:", "nan"], &[&rec]);
}

#[test]
fn r09_infinite_value() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS=    3, DT=   .0100 SEC,",
        &[" .1E-01 1E+999 .3E-01"],
    );
    let rec = row.write("inf.AT2", text);
    let out = row.run(&rec, &[]);
    fails(
        &row,
        &out,
        2,
        &["inf.AT2:5:", "column 2", "1E+999"],
        &[&rec],
    );
}

#[test]
fn r10_fewer_values_than_npts() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS=    5, DT=   .0100 SEC,",
        &[" .1E-01 .2E-01 .3E-01"],
    );
    let rec = row.write("short.AT2", text);
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["short.AT2:", "5", "3"], &[&rec]);
}

#[test]
fn r11_more_values_than_npts() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS=    2, DT=   .0100 SEC,",
        &[" .1E-01 .2E-01", " .3E-01"],
    );
    let rec = row.write("long.AT2", text);
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["long.AT2:6:", "2"], &[&rec]);
}

#[test]
fn r12_npts_of_10_to_the_12_allocates_nothing_big() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS= 1000000000000, DT=   .0100 SEC,",
        &[" .1E-01 .2E-01 .3E-01"],
    );
    let rec = row.write("huge.AT2", text);
    // Under a 1 GB address-space limit: preallocating from NPTS (8 TB) would abort, not exit 2.
    let out = run_in_1_gb(&row, &rec);
    fails(&row, &out, 2, &["huge.AT2:", "1000000000000"], &[&rec]);
}

#[test]
fn r13_zero_dt() {
    let row = Row::new();
    let text = at2(
        G_UNITS,
        "NPTS=    3, DT=   .0000 SEC,",
        &[" .1E-01 .2E-01 .3E-01"],
    );
    let rec = row.write("dt0.AT2", text);
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["dt0.AT2:4:", "dt"], &[&rec]);
}

#[test]
fn r14_negative_dt() {
    let row = Row::new();
    let rec = row.write("neg.txt", "3 -0.01\n0.1 0.2 0.3\n");
    let out = row.run(&rec, &["--units", "g"]);
    fails(&row, &out, 2, &["neg.txt:1:", "-0.01"], &[&rec]);
}

#[test]
fn r15_missing_dt() {
    let row = Row::new();
    let rec = row.write("single.txt", "0.1\n0.2\n0.3\n");
    let out = row.run(&rec, &["--units", "g"]);
    fails(&row, &out, 2, &["single.txt:", "dt"], &[&rec]);
}

#[test]
fn r16_non_uniform_time_column() {
    let row = Row::new();
    let rec = row.write(
        "uneven.csv",
        "time_s,accel_g\n0.0,0.1\n0.02,0.2\n0.05,0.3\n0.06,0.2\n",
    );
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["uneven.csv:4:"], &[&rec]);
}

#[test]
fn r17_unknown_units_in_the_file() {
    let row = Row::new();
    let text = at2(
        "ACCELERATION TIME SERIES IN UNITS OF FURLONGS",
        "NPTS=    3, DT=   .0100 SEC,",
        &[" .1E-01 .2E-01 .3E-01"],
    );
    let rec = row.write("units.AT2", text);
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["units.AT2:3:", "FURLONGS"], &[&rec]);
}

#[test]
fn r18_unknown_units_flag() {
    let row = Row::new();
    let out = row.run(&elcentro(), &["--units", "furlongs"]);
    fails(&row, &out, 2, &["--units", "furlongs"], &[]);
}

#[test]
fn r19_single_column_without_units() {
    let row = Row::new();
    let rec = row.write("single.txt", "0.1\n0.2\n0.3\n");
    let out = row.run(&rec, &["--dt", "0.01"]);
    fails(&row, &out, 2, &["single.txt:", "units"], &[&rec]);
}

#[test]
fn r20_csv_with_one_column() {
    let row = Row::new();
    let rec = row.write("one.csv", "time_s,accel_g\n0.0,0.1\n0.02\n0.04,0.2\n");
    let out = row.run(&rec, &[]);
    fails(&row, &out, 2, &["one.csv:3:"], &[&rec]);
}

// ---- configurations ---------------------------------------------------------------

#[test]
fn r21_unknown_config_key() {
    run_config(
        "[controller]\nrate_hz = 2048.0\nwarp_drive = true\n",
        &["c.toml", "line 3", "warp_drive"],
    );
}

#[test]
fn r22_config_syntax_error() {
    run_config("[controller]\nrate_hz = = 2048.0\n", &["c.toml", "line 2"]);
}

#[test]
fn r23_config_wrong_type() {
    run_config(
        "[controller]\nrate_hz = \"fast\"\n",
        &["c.toml", "line 2", "rate_hz"],
    );
}

#[test]
fn r24_missing_required_field() {
    run_config(
        "[[specimen.hysteresis]]\nstory = 0\nlaw = \"bilinear\"\nyield_drift_m = 0.01\n",
        &["c.toml", "line 1", "missing field `post_yield_ratio`"],
    );
}

#[test]
fn r25_zero_mass() {
    run_config(
        "[specimen]\nmasses_kg = [0.0]\n",
        &["specimen.masses_kg", "0 at index 0"],
    );
}

#[test]
fn r26_negative_stiffness() {
    run_config(
        "[specimen]\nstory_stiffness_n_per_m = [-11.8e6]\n",
        &["specimen.story_stiffness_n_per_m", "-11800000"],
    );
}

#[test]
fn r27_zero_piston_area() {
    run_config("[actuator]\narea_m2 = 0.0\n", &["actuator.area_m2"]);
}

#[test]
fn r28_negative_oil_volume() {
    run_config(
        "[actuator]\ncompressibility_m5_per_n = -1.93e-12\n",
        &["actuator.compressibility_m5_per_n"],
    );
}

#[test]
fn r29_zero_supply_pressure() {
    run_config(
        "[actuator]\nsupply_pressure_pa = 0.0\n",
        &["actuator.supply_pressure_pa"],
    );
}

#[test]
fn r30_negative_valve_gain() {
    run_config("[valve]\ngain1 = -1.0\n", &["valve", "gain1", "-1"]);
}

#[test]
fn r31_negative_force_calibration() {
    run_config(
        "[controller]\ncf_v_per_n = -2.8e-5\n",
        &["controller.cf_v_per_n"],
    );
}

#[test]
fn r32_rk4_unstable_substep() {
    let row = Row::new();
    let c = row.write(
        "c.toml",
        "[controller]\nintegrator = \"rk4\"\nrate_hz = 32.0\nsubsteps = 1\n",
    );
    let out = row.run(&elcentro(), &["--to", "0.2", "--config", &c]);
    // A loop RK4 cannot integrate is refused before the run (exit 3: numerical).
    fails(
        &row,
        &out,
        3,
        &["RK4 substep 3.125e-2 s is unstable", "substeps"],
        &["c.toml"],
    );
}

#[test]
fn r33_zero_controller_rate() {
    let row = Row::new();
    let out = row.run(&elcentro(), &["--to", "0.2", "--rate", "0"]);
    fails(&row, &out, 2, &["controller.rate_hz"], &[]);
}

#[test]
fn r34_zero_substeps() {
    let row = Row::new();
    let out = row.run(&elcentro(), &["--to", "0.2", "--substeps", "0"]);
    fails(
        &row,
        &out,
        2,
        &["controller.substeps", "at least one substep"],
        &[],
    );
}

#[test]
fn r35_delay_longer_than_the_buffer() {
    let row = Row::new();
    let out = row.run(&elcentro(), &["--to", "0.2", "--delay", "65"]);
    fails(
        &row,
        &out,
        2,
        &["controller.delay_periods", "65", "64-period buffer"],
        &[],
    );
}

#[test]
fn r36_sensor_delay_longer_than_the_buffer() {
    run_config("[sensors.lvdt]\ndelay_periods = 65\n", &["sensors", "65"]);
}

#[test]
fn r37_nan_interlock_limit() {
    run_config("[interlocks]\nforce_n = nan\n", &["interlocks", "NaN"]);
}

#[test]
fn r38_story_count_does_not_match_the_masses() {
    run_config(
        "[specimen]\nmasses_kg = [7940.0, 7940.0]\nstory_stiffness_n_per_m = [11.8e6]\n",
        &["specimen.story_stiffness_n_per_m", "1 entries for 2 masses"],
    );
}

#[test]
fn r39_unknown_preset() {
    run_config(
        "[valve]\npreset = \"45gpm\"\n",
        &["c.toml", "45gpm", "eft presets"],
    );
}

#[test]
fn r40_rayleigh_ratio_out_of_range() {
    run_config(
        "[specimen]\nrayleigh_zeta = 1.5\n",
        &["specimen.rayleigh_zeta", "[0, 1)"],
    );
}

// ---- command line and files ---------------------------------------------------------

#[test]
fn r41_missing_record_file() {
    let row = Row::new();
    let out = row.run("missing.csv", &[]);
    fails(&row, &out, 2, &["missing.csv", "No such file"], &[]);
}

#[test]
fn r42_record_is_a_directory() {
    let row = Row::new();
    std::fs::create_dir(row.path().join("rec.csv")).unwrap();
    let out = row.run("rec.csv", &[]);
    fails(&row, &out, 2, &["rec.csv", "directory"], &["rec.csv"]);
}

#[test]
fn r43_missing_config_file() {
    let row = Row::new();
    let out = row.run(&elcentro(), &["--config", "nope.toml"]);
    fails(&row, &out, 2, &["nope.toml", "No such file"], &[]);
}

#[test]
fn r44_config_is_a_directory() {
    let row = Row::new();
    std::fs::create_dir(row.path().join("cfg.toml")).unwrap();
    let out = row.run(&elcentro(), &["--config", "cfg.toml"]);
    fails(&row, &out, 2, &["cfg.toml", "directory"], &["cfg.toml"]);
}

#[test]
fn r45_unwritable_output_directory() {
    // sysfs refuses new files even to root; the check runs before the simulation.
    let row = Row::new();
    let out = row.elcentro_run(&["--out", "/sys/eft-bad-input-r45.mcap"]);
    fails(
        &row,
        &out,
        4,
        &["/sys/eft-bad-input-r45.mcap", "Permission denied"],
        &[],
    );
    assert!(out.stdout.is_empty(), "the run started");
}

#[test]
fn r46_missing_output_directory() {
    let row = Row::new();
    let out = row.elcentro_run(&["--out", "nodir/out.mcap"]);
    fails(&row, &out, 2, &["nodir/out.mcap", "No such file"], &[]);
    assert!(out.stdout.is_empty(), "the run started");
}

#[test]
fn r47_output_exists_is_refused_without_force() {
    let row = Row::new();
    row.write("out.mcap", "keep me");
    let out = row.run(&elcentro(), &["--to", "0.2"]);
    fails(
        &row,
        &out,
        2,
        &["out.mcap", "already exists", "--force"],
        &["out.mcap"],
    );
    assert_eq!(
        std::fs::read_to_string(row.path().join("out.mcap")).unwrap(),
        "keep me"
    );
}

#[test]
fn r48_output_exists_with_force_is_replaced() {
    let row = Row::new();
    row.write("out.mcap", "old");
    row.write("out.json", "old");
    let out = row.run(&elcentro(), &["--to", "0.2", "--force"]);
    succeeds(&row, &out, &[]);
    let mcap = std::fs::read(row.path().join("out.mcap")).unwrap();
    assert_eq!(&mcap[..8], b"\x89MCAP0\r\n");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(row.path().join("out.json")).unwrap()).unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 3);
}

#[test]
fn r49_output_is_a_directory() {
    let row = Row::new();
    std::fs::create_dir(row.path().join("out.mcap")).unwrap();
    let out = row.run(&elcentro(), &["--to", "0.2"]);
    fails(&row, &out, 2, &["out.mcap", "directory"], &["out.mcap"]);
}

#[test]
fn r50_disk_full_mcap() {
    let row = Row::new();
    let out = row.elcentro_run(&["--to", "0.2", "--out", "/dev/full", "--force"]);
    fails(
        &row,
        &out,
        4,
        &["/dev/full", "No space left on device"],
        &[],
    );
}

#[test]
fn r51_disk_full_summary() {
    let row = Row::new();
    let out = row.elcentro_run(&[
        "--to",
        "0.2",
        "--no-mcap",
        "--summary",
        "/dev/full",
        "--force",
    ]);
    fails(
        &row,
        &out,
        4,
        &["/dev/full", "No space left on device"],
        &[],
    );
}

#[test]
fn r52_device_output_without_force_is_still_written_in_place() {
    // A device is not a file that --force protects: /dev/full fails as a full disk.
    let row = Row::new();
    let out = row.elcentro_run(&["--to", "0.2", "--out", "/dev/full"]);
    fails(
        &row,
        &out,
        4,
        &["/dev/full", "No space left on device"],
        &[],
    );
}

#[test]
fn r53_bad_flag_value() {
    let row = Row::new();
    let out = row.run(&elcentro(), &["--rate", "fast"]);
    fails(&row, &out, 2, &["--rate", "fast"], &[]);
}

#[test]
fn r54_sweep_with_an_unknown_key() {
    let row = Row::new();
    let sweep = row.write(
        "sweep.toml",
        format!(
            "records = [\"{}\"]\nto_s = 0.2\n[sweep]\n\"controller.warp\" = [1, 2]\n",
            elcentro()
        ),
    );
    let out = row.eft(&["batch", &sweep, "--out", "res"]);
    fails(&row, &out, 2, &["controller.warp"], &[&sweep]);
}

#[test]
fn r55_sweep_with_a_missing_record() {
    let row = Row::new();
    let sweep = row.write(
        "sweep.toml",
        "records = [\"gone.AT2\"]\n[sweep]\n\"controller.rate_hz\" = [1024]\n",
    );
    let out = row.eft(&["batch", &sweep, "--out", "res"]);
    fails(&row, &out, 2, &["gone.AT2", "No such file"], &[&sweep]);
}

// ---- runs that stop or trip ---------------------------------------------------------

#[test]
fn r56_diverging_loop_names_the_time_and_the_state() {
    // Twenty times the matched correction with the interlocks off: the loop grows until
    // a state passes a thousand times its physical limit (here the pressure: 1000 ps).
    let row = Row::new();
    let c = row.write(
        "c.toml",
        "[controller]\ncorrection_gain = 20.0\n[interlocks]\nenabled = false\n",
    );
    let out = row.run(&elcentro(), &["--to", "10", "--single", "--config", &c]);
    fails(
        &row,
        &out,
        3,
        &[
            "the simulation diverged at t = ",
            "Pressure of index 0 reached ",
            "beyond 1.7200e10 Pa (a thousand times its physical limit)",
        ],
        &["c.toml"],
    );
}

#[test]
fn r57_interlock_trip_is_reported_in_the_summary() {
    let row = Row::new();
    let c = row.write("c.toml", "[interlocks]\nforce_n = 20000.0\n");
    let out = row.run(&elcentro(), &["--to", "4", "--single", "--config", &c]);
    succeeds(&row, &out, &["c.toml"]);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(row.path().join("out.json")).unwrap()).unwrap();
    let trip = &json["runs"][0]["interlock"];
    assert_eq!(trip["limit"], "force", "{json}");
    assert_eq!(trip["threshold"].as_f64(), Some(20000.0));
    assert!(trip["value"].as_f64().unwrap().abs() > 20000.0);
}

#[test]
fn r58_stream_needs_a_single_run() {
    // The comparison set is three runs; a stream is one.
    let row = Row::new();
    let out = row.run(&elcentro(), &["--to", "0.2", "--stream"]);
    fails(&row, &out, 2, &["--stream", "--single"], &[]);
}

#[test]
fn r59_stream_that_diverges_leaves_no_file() {
    let row = Row::new();
    let c = row.write(
        "c.toml",
        "[controller]\ncorrection_gain = 20.0\n[interlocks]\nenabled = false\n",
    );
    let out = row.run(
        &elcentro(),
        &["--to", "10", "--single", "--stream", "--config", &c],
    );
    fails(
        &row,
        &out,
        3,
        &["the simulation diverged at t = "],
        &["c.toml"],
    );
}

// ---- digital compensation ------------------------------------------------------------

#[test]
fn r60_unknown_prediction_names_file_line_and_choices() {
    run_config(
        "[controller]\nprediction = \"cubic\"\n",
        &[
            "c.toml",
            "line 2",
            "\"cubic\" is not true, false or one of \"none\"",
        ],
    );
}

#[test]
fn r61_inner_force_loop_needs_digital_timing() {
    run_config(
        "[controller]\ntiming = \"mixed\"\nforce_loop_multiple = 2\n",
        &[
            "controller.force_loop_multiple",
            "unless the timing is digital",
        ],
    );
}

#[test]
fn r62_force_loop_multiple_is_bounded() {
    run_config(
        "[controller]\nforce_loop_multiple = 65\nsubsteps = 65\n",
        &["controller.force_loop_multiple", "from 1 to 64"],
    );
}

#[test]
fn r63_substeps_must_split_into_the_inner_loop() {
    run_config(
        "[controller]\nforce_loop_multiple = 3\nsubsteps = 4\n",
        &[
            "controller.substeps",
            "a multiple of the force-loop multiple",
        ],
    );
}

// ---- sizes and values that parse (reliability round two) ----------------------------

#[test]
fn r64_a_huge_dt_is_refused_before_any_allocation() {
    // Two samples 1e10 s apart: 4e13 controller periods at 4096 Hz (hundreds of TB), which
    // used to abort on the allocation (exit 134). Under a 1 GB address-space limit.
    let row = Row::new();
    let text = at2(G_UNITS, "NPTS=    2, DT= 1E10 SEC,", &[" .1E-01 .2E-01"]);
    let rec = row.write("slow.AT2", text);
    let out = run_in_1_gb(&row, &rec);
    fails(
        &row,
        &out,
        2,
        &["controller.rate_hz", "periods", "at most 4294967296"],
        &[&rec],
    );
}

#[test]
fn r65_a_paced_run_of_a_trillion_seconds_is_refused() {
    let row = Row::new();
    let out = row.eft(&[
        "rt",
        "--record",
        &elcentro(),
        "--duration",
        "1e12",
        "--controller-only",
    ]);
    fails(&row, &out, 2, &["duration", "at most 4294967296"], &[]);
}

#[test]
fn r66_a_bulk_modulus_that_is_not_a_positive_number_is_refused() {
    // nan used to switch the stroke limit off and -5 the interlocks with it.
    for value in ["nan", "-5.0", "0.0"] {
        run_config(
            &format!("[actuator]\nbulk_modulus_pa = {value}\n"),
            &["actuator.bulk_modulus_pa"],
        );
    }
}

#[test]
fn r67_a_misspelt_timing_names_the_file_line_and_choices() {
    run_config(
        "[controller]\ntiming = \"digitl\"\n",
        &[
            "c.toml",
            "line 2",
            "\"digitl\" is not one of \"analog\", \"digital\", \"mixed\"",
        ],
    );
}

#[test]
fn r68_a_failing_output_leaves_none_of_the_others() {
    // The MCAP target is a full device: the summary, written in place before this round,
    // must not be committed either.
    let row = Row::new();
    let out = row.elcentro_run(&["--to", "2", "--summary", "s.json", "--out", "/dev/full"]);
    fails(&row, &out, 4, &["/dev/full", "No space left"], &[]);
}

#[test]
fn r69_two_outputs_that_are_one_file_are_refused_even_with_force() {
    for force in [false, true] {
        let row = Row::new();
        let mut args = vec![
            "run",
            "--record",
            "REC",
            "--to",
            "2",
            "--out",
            "x.mcap",
            "--summary",
            "./x.mcap",
        ];
        let rec = elcentro();
        args[2] = &rec;
        if force {
            args.push("--force");
        }
        let out = row.eft(&args);
        fails(
            &row,
            &out,
            2,
            &["./x.mcap", "is the same file as the output x.mcap"],
            &[],
        );
    }
}

#[test]
fn r70_an_output_that_is_an_input_is_refused_by_inode() {
    let row = Row::new();
    let text = std::fs::read(elcentro()).unwrap();
    let rec = row.write("in.csv", &text);
    // The record itself, and a hard link to it under another name.
    std::fs::hard_link(row.path().join("in.csv"), row.path().join("link.csv")).unwrap();
    for target in ["in.csv", "link.csv"] {
        let out = row.eft(&["run", "--record", &rec, "--out", target, "--force"]);
        fails(
            &row,
            &out,
            2,
            &[target, "is the same file as the input in.csv"],
            &["in.csv", "link.csv"],
        );
        assert_eq!(std::fs::read(row.path().join(target)).unwrap(), text);
    }
    // A config given as the summary.
    let cfg = row.write("c.toml", "[controller]\nrate_hz = 1024.0\n");
    let out = row.eft(&[
        "run",
        "--record",
        &rec,
        "--config",
        &cfg,
        "--summary",
        &cfg,
        "--no-mcap",
        "--force",
    ]);
    fails(
        &row,
        &out,
        2,
        &["c.toml", "is the same file as the input c.toml"],
        &["in.csv", "link.csv", "c.toml"],
    );
    // The same for `eft envelope --summary` and `eft rt --out`.
    for args in [
        vec!["envelope", "--record", &rec, "--summary", &rec, "--force"],
        vec![
            "rt",
            "--record",
            &rec,
            "--controller-only",
            "--duration",
            "0.1",
            "--no-rt",
            "--out",
            &rec,
            "--force",
        ],
    ] {
        let out = row.eft(&args);
        fails(
            &row,
            &out,
            2,
            &["in.csv", "is the same file as the input in.csv"],
            &["in.csv", "link.csv", "c.toml"],
        );
        assert_eq!(std::fs::read(row.path().join("in.csv")).unwrap(), text);
    }
}

#[cfg(unix)]
#[test]
fn r71_an_interrupted_run_leaves_no_output_and_no_temporary() {
    // SIGINT and SIGTERM while the comparison set runs or its MCAP is written: the exit is
    // 128 + the signal, and neither the summary nor the MCAP (nor a temporary) remains.
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let row = Row::new();
        let child = Command::new(env!("CARGO_BIN_EXE_eft"))
            .args([
                "run",
                "--record",
                &elcentro(),
                "--summary",
                "s.json",
                "--out",
                "o.mcap",
            ])
            .current_dir(row.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait until the MCAP temporary exists, so the signal lands mid-write.
        let start = std::time::Instant::now();
        while row.outputs(&[]).is_empty() && start.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let seen = row.outputs(&[]);
        let killed = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child.wait_with_output().unwrap().status;
        assert!(
            seen.iter().all(|n| n.starts_with(".o.mcap.tmp-")),
            "{seen:?}"
        );
        assert_eq!(status.code(), Some(code), "SIG{signal}");
        assert_eq!(row.outputs(&[]), Vec::<String>::new(), "SIG{signal}");
    }
}

#[test]
fn r72_sizes_and_thread_counts_from_flags_are_bounded() {
    let row = Row::new();
    let rec = elcentro();
    let huge = "18446744073709551615";
    let cases: [(Vec<&str>, &[&str]); 3] = [
        (
            vec![
                "rt",
                "--record",
                &rec,
                "--controller-only",
                "--duration",
                "1",
                "--ring",
                huge,
            ],
            &["ring", "at most 1048576"],
        ),
        (
            vec!["analyze", "--points", huge],
            &["--points", "at most 1000000"],
        ),
        (
            vec![
                "rate-study",
                "--record",
                &rec,
                "--to",
                "1",
                "--rates",
                "1024",
                "--out",
                "r.csv",
                "--threads",
                "5000",
            ],
            &["threads", "at most 256"],
        ),
    ];
    for (args, words) in cases {
        let out = row.eft(&args);
        fails(&row, &out, 2, words, &[]);
    }
}

#[test]
fn r73_a_missing_directory_for_a_second_output_leaves_the_first_unwritten() {
    let row = Row::new();
    let rec = elcentro();
    let cases: [(Vec<&str>, &str); 3] = [
        (
            vec!["analyze", "--out", "b.csv", "--plot", "nodir/p"],
            "nodir/p-force.svg",
        ),
        (
            vec![
                "rate-study",
                "--record",
                &rec,
                "--to",
                "1",
                "--rates",
                "1024",
                "--out",
                "r.csv",
                "--report",
                "nodir/r.html",
            ],
            "nodir/r.html",
        ),
        (
            vec![
                "robustness",
                "--record",
                &rec,
                "--to",
                "1",
                "--out",
                "r.csv",
                "--report",
                "nodir/r.html",
            ],
            "nodir/r.html",
        ),
    ];
    for (args, missing) in cases {
        let out = row.eft(&args);
        fails(&row, &out, 2, &[missing, "No such file"], &[]);
    }
}

#[test]
fn r74_a_report_over_its_own_input_is_refused() {
    let row = Row::new();
    let made = row.elcentro_run(&["--to", "1", "--single", "--out", "in.mcap"]);
    assert!(made.status.success(), "{}", stderr(&made));
    let before = std::fs::read(row.path().join("in.mcap")).unwrap();
    let out = row.eft(&["report", "in.mcap", "--out", "in.mcap", "--force"]);
    fails(
        &row,
        &out,
        2,
        &["in.mcap", "is the same file as the input in.mcap"],
        &["in.mcap"],
    );
    assert_eq!(std::fs::read(row.path().join("in.mcap")).unwrap(), before);
}

#[test]
fn r75_a_closed_stdout_ends_the_command_quietly() {
    // The reader of stdout is gone before eft writes (as `eft run | head` once head exits):
    // exit 141 (128 + SIGPIPE) with nothing on stderr, not a "Broken pipe" panic.
    let row = Row::new();
    let rec = elcentro();
    for args in [
        vec!["config", "--dump"],
        vec![
            "run",
            "--record",
            rec.as_str(),
            "--to",
            "1",
            "--single",
            "--no-mcap",
        ],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_eft"))
            .args(&args)
            .current_dir(row.path())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(141), "{args:?}: {}", stderr(&out));
        assert_eq!(stderr(&out), "", "{args:?}");
        assert_eq!(row.outputs(&[]), Vec::<String>::new());
    }
}

#[test]
fn r76_records_that_cannot_give_a_finite_metric_are_refused() {
    // Each used to finish with exit 0 and NaN (null) metrics in the summary.
    let row = Row::new();
    let tiny = row.write(
        "tiny.AT2",
        at2(
            G_UNITS,
            "NPTS=    4, DT= 1E-300 SEC,",
            &[" .1E-01 .2E-01 .1E-01 .0E-01"],
        ),
    );
    let one = row.write("one.txt", "0.1\n");
    let rec = elcentro();
    let cases: [(Vec<&str>, &[&str]); 5] = [
        (
            vec![&tiny],
            &["tiny.AT2", "shorter than one controller period"],
        ),
        (
            vec![
                &one,
                "--format",
                "single-column",
                "--dt",
                "0.01",
                "--units",
                "g",
            ],
            &["one.txt", "1 sample(s)", "at least two"],
        ),
        (
            vec![&rec, "--scale", "0"],
            &["elcentro.csv", "peak ground acceleration 0e0"],
        ),
        (
            vec![&rec, "--scale", "1e-170"],
            &["elcentro.csv", "at least 1e-9 m/s^2"],
        ),
        (
            vec![&rec, "--resample", "1e6"],
            &["elcentro.csv", "1 sample(s)"],
        ),
    ];
    for (rec_args, words) in cases {
        let (file, extra) = rec_args.split_first().unwrap();
        let out = row.run(file, extra);
        fails(&row, &out, 2, words, &["tiny.AT2", "one.txt"]);
    }
}

#[test]
fn r78_a_streamed_file_reports_and_a_corrupt_one_is_refused() {
    let row = Row::new();
    let rec = elcentro();
    let made = row.eft(&[
        "run", "--record", &rec, "--to", "1", "--single", "--stream", "--out", "s.mcap",
    ]);
    assert!(made.status.success(), "{}", stderr(&made));
    // Every MCAP eft writes is readable by every eft reader (was: `missing field
    // description`).
    let out = row.eft(&["report", "s.mcap", "--out", "s.html"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        std::fs::read_to_string(row.path().join("s.html"))
            .unwrap()
            .contains("<svg")
    );
    // One bit flipped in the middle: the chunk's CRC no longer matches (was: exit 0).
    let mut bytes = std::fs::read(row.path().join("s.mcap")).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 4;
    let bad = row.write("bad.mcap", bytes);
    let out = row.eft(&["report", &bad, "--out", "bad.html"]);
    fails(
        &row,
        &out,
        2,
        &["bad.mcap: not a readable MCAP file", "CRC"],
        &["s.mcap", "s.html", "bad.mcap"],
    );
}

#[cfg(unix)]
#[test]
fn r79_inputs_that_are_not_regular_files_or_not_text_are_refused() {
    let row = Row::new();
    let fifo = row.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    // /dev/zero used to grow past 4 GB, a FIFO with no writer to block forever, and a
    // UTF-16 config to exit 4.
    let utf16 = row.write("u16.toml", b"\xff\xfe[\x00c\x00]\x00");
    let rec = elcentro();
    let cases: [(Vec<&str>, &[&str]); 4] = [
        (
            vec!["run", "--record", "/dev/zero", "--no-mcap"],
            &["/dev/zero", "more than 256 MiB"],
        ),
        (
            vec!["run", "--record", "fifo", "--no-mcap"],
            &["fifo", "file is empty"],
        ),
        (
            vec![
                "run",
                "--record",
                &rec,
                "--config",
                "/dev/zero",
                "--no-mcap",
            ],
            &["/dev/zero", "more than 256 MiB"],
        ),
        (
            vec!["run", "--record", &rec, "--config", &utf16, "--no-mcap"],
            &["u16.toml", "not UTF-8 text"],
        ),
    ];
    for (args, words) in cases {
        let out = row.eft(&args);
        fails(&row, &out, 2, words, &["fifo", "u16.toml"]);
    }
    // A FIFO with a writer (a shell's `--config <(...)`) is read like a file.
    let writer = std::thread::spawn({
        let fifo = fifo.clone();
        move || std::fs::write(fifo, "[controller]\nrate_hz = 2048.0\n").unwrap()
    });
    let out = row.eft(&[
        "run",
        "--record",
        &rec,
        "--to",
        "1",
        "--single",
        "--no-mcap",
        "--config",
        "fifo",
    ]);
    writer.join().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("digital 2048 Hz"));
}

#[test]
fn r80_a_run_too_large_for_memory_is_refused_pointing_to_stream() {
    // 1e8 Hz over El Centro: 3.1e9 periods, 74.8 GB of the summary's signals (was: growing
    // without limit).
    let row = Row::new();
    let out = row.run(&elcentro(), &["--rate", "1e8"]);
    fails(
        &row,
        &out,
        2,
        &[
            "controller.rate_hz",
            "3118000001 periods",
            "at most 4.3 GB",
            "--stream",
        ],
        &[],
    );
}

#[test]
fn r81_a_sweep_of_a_hundred_million_runs_is_refused_before_building_them() {
    let row = Row::new();
    let values: Vec<String> = (0..100).map(|i| format!("{}", 1000 + i)).collect();
    let values = values.join(",");
    let mut sweep = format!("records = [\"{}\"]\n[sweep]\n", elcentro());
    for key in ["rate_hz", "cf_v_per_n", "correction_gain", "min_root"] {
        sweep.push_str(&format!("\"controller.{key}\" = [{values}]\n"));
    }
    let file = row.write("s.toml", sweep);
    let out = row.eft(&["batch", &file, "--out", "o"]);
    fails(
        &row,
        &out,
        2,
        &["sweep", "1.000e8 runs", "at most 1000000"],
        &["s.toml"],
    );
}

#[test]
fn r82_exit_codes_and_fields_name_the_real_cause() {
    let row = Row::new();
    let rec = elcentro();
    row.write("afile", "");
    let sweep = row.write(
        "s.toml",
        format!(
            "records = [\"{rec}\"]\nto_s = 1.0\n[sweep]\n\"controller.correction\" = [\"none\"]\n"
        ),
    );
    let drop = row.write(
        "drop.toml",
        "[valve]\npreset = \"custom\"\nrating_drop_pa = -1\n",
    );
    let big = row.write(
        "big.AT2",
        at2(
            G_UNITS,
            "NPTS=    3, DT= 0.01 SEC,",
            &[" .1E-01 1E306 .1E-01"],
        ),
    );
    let bits = row.write("bits.toml", "[sensors.lvdt]\nbits = 100\n");
    let range = row.write("range.toml", "[sensors.velocity]\nrange = -1\n");
    let hyst = row.write(
        "hyst.toml",
        "[[specimen.hysteresis]]\nstory = 0\nlaw = \"bilinear\"\npost_yield_ratio = 0.1\n\
         yield_drift_m = 0.01\n[[specimen.hysteresis]]\nstory = 0\nlaw = \"bouc-wen\"\n\
         post_yield_ratio = 0.2\nyield_drift_m = 0.02\n",
    );
    let inputs = [
        "afile",
        "s.toml",
        "drop.toml",
        "big.AT2",
        "bits.toml",
        "range.toml",
        "hyst.toml",
    ];
    let cases: [(Vec<&str>, &[&str]); 7] = [
        // Was exit 4 (`File exists`).
        (
            vec!["batch", &sweep, "--out", "afile"],
            &["afile", "is not a directory"],
        ),
        // Was blamed on valve.rated_flow_gpm.
        (
            vec!["run", "--record", &rec, "--config", &drop, "--no-mcap"],
            &["valve.rating_drop_pa", "-1 Pa"],
        ),
        // Was "NaN at index 1" without the file.
        (
            vec!["run", "--record", &big, "--no-mcap"],
            &["big.AT2", "sample 2 (t = 0.01 s)", "check the units"],
        ),
        // Were "sensors" alone; a negative range was accepted.
        (
            vec!["run", "--record", &rec, "--config", &bits, "--no-mcap"],
            &["sensors.lvdt.bits", "at most 52"],
        ),
        (
            vec!["run", "--record", &rec, "--config", &range, "--no-mcap"],
            &["sensors.velocity.range", "-1"],
        ),
        // Two laws on one story used to keep one silently.
        (
            vec!["run", "--record", &rec, "--config", &hyst, "--no-mcap"],
            &["specimen.hysteresis.story", "story 0 has two laws"],
        ),
        // Was exit 4.
        (
            vec!["report", "a.mcap", "--figures", "afile"],
            &["afile", "is not a directory"],
        ),
    ];
    let made = row.eft(&[
        "run", "--record", &rec, "--to", "1", "--single", "--out", "a.mcap",
    ]);
    assert!(made.status.success(), "{}", stderr(&made));
    let mut inputs = inputs.to_vec();
    inputs.push("a.mcap");
    for (args, words) in cases {
        let out = row.eft(&args);
        fails(&row, &out, 2, words, &inputs);
    }
}

#[test]
fn r83_a_csv_clock_far_from_zero_and_a_segment_past_the_end_read_as_given() {
    // Times from 1e9 s at 0.01 s (a logger's epoch clock) used to be refused as off-grid;
    // `--to 1000` on a 31 s record was logged as "segment 0.000-1000.000 s".
    let row = Row::new();
    let mut csv = String::from("time,accel\n");
    for k in 0..500 {
        csv.push_str(&format!(
            "{:.2},{}\n",
            1e9 + k as f64 * 0.01,
            0.01 * ((k % 7) as f64 - 3.0)
        ));
    }
    let late = row.write("late.csv", csv);
    let out = row.eft(&[
        "run",
        "--record",
        &late,
        "--units",
        "g",
        "--single",
        "--no-mcap",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("500 samples"), "{text}");
    assert!(text.contains("re-based to 0"), "{text}");
    let out = row.elcentro_run(&["--to", "1000", "--single", "--no-mcap"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("segment 0.000-31.180 s"), "{text}");
}

#[test]
fn r85_relief_pressures_and_ramps_that_are_not_physical_name_their_key() {
    for (cfg, words) in [
        (
            "[actuator]\nrelief_pressure_pa = nan\n",
            &["actuator.relief_pressure_pa", "NaN"][..],
        ),
        (
            "[interlocks]\nramp_down_s = -1\n",
            &["interlocks.ramp_down_s", "not a time >= 0 s"],
        ),
        (
            "[interlocks]\nramp_down_s = nan\n",
            &["interlocks.ramp_down_s", "not a time >= 0 s"],
        ),
    ] {
        run_config(cfg, words);
    }
}

/// A three-story building with the 90 gpm linear valve on El Centro times 3: the top
/// actuator's spool interlock trips at 2.153 s.
const THREE_STORIES: &str = "[specimen]\npreset = \"custom\"\nmasses_kg = [7940.0, 7940.0, 7940.0]\n\
    story_stiffness_n_per_m = [11.8e6, 11.8e6, 11.8e6]\nstory_damping_n_s_per_m = [12.2e3, 12.2e3, 12.2e3]\n\
    [valve]\npreset = \"90gpm\"\n";

fn tripped_summary(row: &Row, extra: &str) -> serde_json::Value {
    let c = row.write("c.toml", format!("{THREE_STORIES}{extra}"));
    let out = row.elcentro_run(&[
        "--scale",
        "3",
        "--config",
        &c,
        "--single",
        "--correction",
        "linear",
        "--no-mcap",
        "--summary",
        "s.json",
        "--force",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(row.path().join("s.json")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    s["runs"][0].clone()
}

#[test]
fn r86_a_trip_is_physical_and_the_tracking_stops_at_it() {
    // The post-trip oil column used to build to 1.93 A ps (-577 kN on a 3-story run) and
    // the tracking metrics included it (NRMS 420-2800 %).
    let row = Row::new();
    let relief = tripped_summary(&row, "");
    let none = tripped_summary(&row, "[actuator]\nrelief_pressure_pa = -1\n");
    let ramp = tripped_summary(&row, "[interlocks]\nramp_down_s = 0.1\n");
    let trip = &relief["interlock"];
    assert_eq!(trip["limit"], "spool");
    assert_eq!(trip["actuator"], 2);
    let t = trip["time_s"].as_f64().unwrap();
    assert!((t - 2.153).abs() < 1e-3, "trip at {t}");
    let capacity = relief["actuators"][0]["force_capacity_n"].as_f64().unwrap();
    let worst_after = |run: &serde_json::Value| {
        (0..3)
            .map(|i| {
                run["actuators"][i]["post_trip"]["peak_force_n"]
                    .as_f64()
                    .unwrap()
            })
            .fold(0.0, f64::max)
            / capacity
    };
    // Relief at 1.1 ps: the force stays within the relief pressure plus its override
    // (10 % of it at the valve's full flow, less at the top mass's 0.8 of it).
    let (with, without, ramped) = (worst_after(&relief), worst_after(&none), worst_after(&ramp));
    assert!(with > 1.1 && with < 1.1 * 1.1, "with relief {with}");
    // Without relief the closed column passes ps (the low chamber cavitates) towards 2 ps.
    assert!(without > 1.5 && without < 2.0, "without relief {without}");
    assert!(ramped < 0.8, "ramped down over 0.1 s {ramped}");
    for i in 0..3 {
        let a = &relief["actuators"][i];
        let nrms = a["force"]["normalised_error_pct"].as_f64().unwrap();
        assert!(nrms < 20.0, "actuator {i}: NRMS {nrms} % up to the trip");
        // What happens after the trip changes none of the metrics before it.
        for other in [&none, &ramp] {
            let b = &other["actuators"][i];
            for key in ["force", "displacement"] {
                assert_eq!(a[key], b[key], "actuator {i} {key}");
            }
            assert_eq!(a["peak_force_n"], b["peak_force_n"]);
            assert_ne!(a["post_trip"], b["post_trip"]);
        }
    }
}

#[test]
fn r87_a_length_prefix_past_its_record_is_refused_without_allocating_it() {
    // Found by fuzz/fuzz_targets/mcap.rs: mcap 0.26 reserved a string's length before
    // checking it, so a 20 kB file with one corrupt prefix asked for 2.5 GB.
    let row = Row::new();
    let made = row.elcentro_run(&["--to", "0.2", "--single", "--out", "a.mcap"]);
    assert!(made.status.success(), "{}", stderr(&made));
    let mut bytes = std::fs::read(row.path().join("a.mcap")).unwrap();
    // The `eft.record` metadata record's name: a u32 length of 10, then the name.
    let name = b"\x0a\x00\x00\x00eft.record";
    let at = bytes
        .windows(name.len())
        .position(|w| w == name)
        .expect("the eft.record metadata");
    bytes[at..at + 4].copy_from_slice(&0x9700_0000u32.to_le_bytes());
    let bad = row.write("bad.mcap", bytes);
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1000000 && exec '{}' report {bad} --out bad.html",
            env!("CARGO_BIN_EXE_eft")
        ))
        .current_dir(row.path())
        .output()
        .unwrap();
    fails(
        &row,
        &out,
        2,
        &[
            "bad.mcap: not a readable MCAP file",
            "longer than the record",
        ],
        &["a.mcap", "bad.mcap"],
    );
}
