//! Record readers and processing against independent numbers: the records README table,
//! values written by the tests themselves, and hand-computed conversions.

use std::io::Write;

use eft_io::record::{
    Format, G, MAX_RESAMPLED_NPTS, ReadOptions, Record, RecordError, Units, detect_format, parse,
    parse_at2, parse_csv, parse_eqsig, parse_single_column, read,
};
use proptest::prelude::*;

/// The shipped records folder at the workspace root.
fn records_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records")
}

/// Reads a shipped record with default options.
fn shipped(name: &str) -> Record {
    let path = records_dir().join(name);
    match read(&path, &ReadOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("{name}: {e}"),
    }
}

/// Writes `contents` to a temporary file whose name ends in `suffix` and reads it back.
fn read_temp(suffix: &str, contents: &[u8], options: &ReadOptions) -> Result<Record, RecordError> {
    let mut f = tempfile::Builder::new()
        .suffix(suffix)
        .tempfile()
        .expect("temp file");
    f.write_all(contents).expect("write temp file");
    f.flush().expect("flush temp file");
    read(f.path(), options)
}

/// Unwraps a reader result, printing the error's message on failure.
fn ok(r: Result<Record, RecordError>) -> Record {
    match r {
        Ok(r) => r,
        Err(e) => panic!("unexpected error: {e} ({e:?})"),
    }
}

/// Unwraps an error, failing if the reader succeeded.
fn err(r: Result<Record, RecordError>) -> RecordError {
    match r {
        Ok(rec) => panic!("expected an error, got a record of {} samples", rec.npts()),
        Err(e) => e,
    }
}

/// `|a - b| <= rel * |b|`.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

/// An AT2 file with the given units line, NPTS/DT line and data lines (LF endings).
fn at2(units_line: &str, npts_line: &str, data: &[&str]) -> String {
    let mut s = String::from("PEER NGA STRONG MOTION DATABASE RECORD\n");
    s.push_str("Test event, 1/1/2000, Test station, 090\n");
    s.push_str(units_line);
    s.push('\n');
    s.push_str(npts_line);
    s.push('\n');
    for d in data {
        s.push_str(d);
        s.push('\n');
    }
    s
}

const UNITS_G: &str = "ACCELERATION TIME SERIES IN UNITS OF G";

// ---------------------------------------------------------------------------------------
// Shipped records against the README table
// ---------------------------------------------------------------------------------------

/// One row of `records/README.md`'s table.
struct Row {
    file: &'static str,
    npts: usize,
    dt: f64,
    /// |PGA| in g as printed in the table.
    pga_g: f64,
    /// Half a unit of the last printed digit of `pga_g`.
    pga_tol: f64,
    /// Time of the PGA as printed in the table.
    table_time: f64,
    /// Half a unit of the last printed digit of `table_time`.
    time_tol: f64,
    /// Index of the PGA sample (checked independently in the raw file).
    index: usize,
    /// Sign of the PGA sample.
    sign: f64,
    /// Line 2 of the AT2 file (None for the CSV).
    description: Option<&'static str>,
    /// First and last value in the file's units (g), as printed in the file.
    first_g: f64,
    last_g: f64,
}

/// The README table. Two entries are completed from the raw files (checked with a separate
/// Python reading of the text):
/// - `elcentro.csv`: the table prints the magnitude 0.31882 g; the sample (CSV line 104,
///   `2.04,-0.31882`) is negative.
/// - `RSN753_LOMAP_CLS000.AT2`: the table prints 2.62 s; the peak is sample 525, t = 2.625 s
///   (2.62 is that time rounded to two decimals), so the index, not 2.62, is asserted to
///   1e-9.
const TABLE: [Row; 5] = [
    Row {
        file: "elcentro.csv",
        npts: 1560,
        dt: 0.02,
        pga_g: 0.31882,
        pga_tol: 0.5e-5,
        table_time: 2.04,
        time_tol: 0.0,
        index: 102,
        sign: -1.0,
        description: None,
        first_g: 0.0,
        last_g: 0.0,
    },
    Row {
        file: "RSN6_IMPVALL_I-ELC180.AT2",
        npts: 5372,
        dt: 0.01,
        pga_g: 0.2808,
        pga_tol: 0.5e-4,
        table_time: 2.18,
        time_tol: 0.0,
        index: 218,
        sign: -1.0,
        description: Some("Imperial Valley-02, 5/19/1940, El Centro Array #9, 180"),
        first_g: 0.9984852e-3,
        last_g: -0.1790158e-3,
    },
    Row {
        file: "RSN753_LOMAP_CLS000.AT2",
        npts: 7997,
        dt: 0.005,
        pga_g: 0.6447,
        pga_tol: 0.5e-4,
        table_time: 2.62,
        time_tol: 0.005,
        index: 525,
        sign: 1.0,
        description: Some("Loma Prieta, 10/18/1989, Corralitos, 0"),
        first_g: 0.1394908e-2,
        last_g: 0.1722051e-4,
    },
    Row {
        file: "RSN1690_NORTH151_SYL360.AT2",
        npts: 1000,
        dt: 0.02,
        pga_g: 0.0619,
        pga_tol: 0.5e-4,
        table_time: 4.66,
        time_tol: 0.0,
        index: 233,
        sign: -1.0,
        description: Some("Northridge-05, 1/18/1994, Sylmar - County Hospital Grounds, 360"),
        first_g: -0.1283577e-2,
        last_g: -0.8332441e-4,
    },
    Row {
        file: "RSN77_SFERN_PUL164.AT2",
        npts: 4172,
        dt: 0.01,
        pga_g: 1.2190,
        pga_tol: 0.5e-4,
        table_time: 7.75,
        time_tol: 0.0,
        index: 775,
        sign: 1.0,
        description: Some("San Fernando, 2/9/1971, Pacoima Dam (upper left abut), 164"),
        first_g: -0.4486975e-3,
        last_g: -0.3428101e-3,
    },
];

#[test]
fn shipped_records_match_the_readme_table() {
    for row in &TABLE {
        let rec = shipped(row.file);
        let p = rec.provenance();
        let name = row.file;
        assert_eq!(rec.npts(), row.npts, "{name}: npts");
        assert_eq!(p.npts, row.npts, "{name}: provenance npts");
        assert!(close(rec.dt(), row.dt, 1e-12), "{name}: dt {}", rec.dt());
        assert_eq!(p.dt, rec.dt(), "{name}: provenance dt");
        let pga_g = p.pga / G;
        assert!(
            (pga_g - row.pga_g).abs() <= row.pga_tol,
            "{name}: PGA {pga_g} g, table {} g",
            row.pga_g
        );
        assert_eq!(p.pga_index, row.index, "{name}: PGA sample index");
        let expected_time = row.index as f64 * row.dt;
        assert!(
            close(p.pga_time, expected_time, 1e-9),
            "{name}: PGA time {} s, expected {expected_time} s",
            p.pga_time
        );
        assert!(
            (p.pga_time - row.table_time).abs() <= row.time_tol + 1e-9 * row.table_time,
            "{name}: PGA time {} s, table {} s",
            p.pga_time,
            row.table_time
        );
        assert_eq!(p.pga_sign, row.sign, "{name}: PGA sign");
        // The stored sample carries the sign and the magnitude.
        assert_eq!(
            rec.accel()[row.index],
            p.pga_sign * p.pga,
            "{name}: peak sample"
        );
        // No sample exceeds the PGA.
        assert!(rec.accel().iter().all(|a| a.abs() <= p.pga), "{name}: max");
        assert_eq!(
            p.description.as_deref(),
            row.description,
            "{name}: description"
        );
        assert_eq!(p.source_units, Units::G, "{name}: units");
        assert_eq!(
            p.path,
            records_dir().join(name).to_string_lossy(),
            "{name}: path"
        );
        assert!(p.processing.is_empty(), "{name}: processing");
        // First and last values as printed in the file, converted with g = 9.80665.
        assert_eq!(rec.accel()[0], row.first_g * 9.80665, "{name}: first value");
        assert_eq!(
            rec.accel()[row.npts - 1],
            row.last_g * 9.80665,
            "{name}: last value"
        );
        let expected_format = if name.ends_with(".AT2") {
            Format::PeerAt2
        } else {
            Format::Csv
        };
        assert_eq!(p.format, expected_format, "{name}: format");
    }
}

#[test]
fn shipped_csv_value_at_the_peak_line() {
    // elcentro.csv line 104 reads `2.04,-0.31882`.
    let rec = shipped("elcentro.csv");
    assert_eq!(rec.accel()[102], -0.31882 * 9.80665);
    // line 3 reads `0.02,0.0063`.
    assert_eq!(rec.accel()[1], 0.0063 * 9.80665);
}

// ---------------------------------------------------------------------------------------
// AT2 header variants and glued values
// ---------------------------------------------------------------------------------------

#[test]
fn at2_header_with_trailing_comma() {
    let text = at2(
        UNITS_G,
        "NPTS=      6, DT=   .0100 SEC,",
        &[
            "   .1000000E-02  -.2000000E-02   .3000000E-02",
            "  -.4000000E-02   .5000000E-02  -.6000000E-02",
        ],
    );
    let rec = ok(read_temp(".AT2", text.as_bytes(), &ReadOptions::default()));
    assert_eq!(rec.dt(), 0.01);
    let expected_g = [1e-3, -2e-3, 3e-3, -4e-3, 5e-3, -6e-3];
    let expected: Vec<f64> = expected_g.iter().map(|g| g * 9.80665).collect();
    assert_eq!(rec.accel(), expected.as_slice());
    let p = rec.provenance();
    assert_eq!(
        p.description.as_deref(),
        Some("Test event, 1/1/2000, Test station, 090")
    );
    assert_eq!(p.pga_index, 5);
    assert_eq!(p.pga_sign, -1.0);
    assert_eq!(p.pga, 6e-3 * 9.80665);
    assert!(close(p.pga_time, 0.05, 1e-12));
}

#[test]
fn at2_header_without_trailing_comma() {
    let text = at2(
        UNITS_G,
        "NPTS=   4, DT=   .0200 SEC                                              ",
        &["  -.1283577E-02  -.1036443E-02  -.9683491E-04   .2687785E-03"],
    );
    let rec = ok(read_temp(".at2", text.as_bytes(), &ReadOptions::default()));
    assert_eq!(rec.dt(), 0.02);
    let expected: Vec<f64> = [-0.1283577e-2, -0.1036443e-2, -0.9683491e-4, 0.2687785e-3]
        .iter()
        .map(|g| g * 9.80665)
        .collect();
    assert_eq!(rec.accel(), expected.as_slice());
}

#[test]
fn at2_older_positional_header() {
    let text = at2(
        UNITS_G,
        "5   0.00500   NPTS, DT",
        &["0.1 0.2 0.3", "0.4 0.5"],
    );
    let rec = ok(read_temp(".AT2", text.as_bytes(), &ReadOptions::default()));
    assert_eq!(rec.dt(), 0.005);
    assert_eq!(rec.npts(), 5);
    let expected: Vec<f64> = [0.1, 0.2, 0.3, 0.4, 0.5]
        .iter()
        .map(|g| g * 9.80665)
        .collect();
    assert_eq!(rec.accel(), expected.as_slice());
}

#[test]
fn at2_glued_negative_values_are_split() {
    let text = at2(
        UNITS_G,
        "NPTS=   7, DT=   .0100 SEC,",
        &[
            "   .1234E-02-.5678E-03  -.1000E+01-.2000E+01",
            "-.3000E+00-.4000E-01+.5000E-02",
        ],
    );
    let rec = ok(read_temp(".AT2", text.as_bytes(), &ReadOptions::default()));
    let expected: Vec<f64> = [0.1234e-2, -0.5678e-3, -1.0, -2.0, -0.3, -0.04, 0.005]
        .iter()
        .map(|g| g * 9.80665)
        .collect();
    assert_eq!(rec.accel(), expected.as_slice());
}

#[test]
fn at2_header_orders_and_token_forms() {
    // NPTS and DT in either order, labelled or positional (the labels after the numbers).
    for (line, npts, dt) in [
        ("DT= 0.005 SEC, NPTS= 3", 3, 0.005),
        ("0.00500   3   DT, NPTS", 3, 0.005),
        ("3   0.00500   NPTS, DT", 3, 0.005),
    ] {
        let rec = ok(parse_at2(
            at2(UNITS_G, line, &["0.1 0.2 0.3"]).as_bytes(),
            "o.AT2",
            &ReadOptions::default(),
        ));
        assert_eq!((rec.npts(), rec.dt()), (npts, dt), "{line}");
    }
    // No DT: the error names the header's line (line 4 of the file).
    let e = err(parse_at2(
        at2(UNITS_G, "NPTS= 3", &["0.1 0.2 0.3"]).as_bytes(),
        "n.AT2",
        &ReadOptions::default(),
    ));
    assert!(
        matches!(e, RecordError::MissingDt { line: Some(4), .. }),
        "{e:?}"
    );
    // Glued values split after a digit or a point only: a sign after a letter is not a
    // value boundary, so `abc-1` is one (bad) token.
    let rec = ok(parse_at2(
        at2(UNITS_G, "NPTS= 5, DT= 0.01 SEC", &["-1.5-2.5+3.5 1.-2."]).as_bytes(),
        "g.AT2",
        &ReadOptions::default(),
    ));
    let expected: Vec<f64> = [-1.5, -2.5, 3.5, 1.0, -2.0]
        .iter()
        .map(|g| g * 9.80665)
        .collect();
    assert_eq!(rec.accel(), expected.as_slice());
    for bad in ["abc-1 0.2", "1.2E-0x 0.2"] {
        let text = at2(UNITS_G, "NPTS= 2, DT= 0.01 SEC", &[bad]);
        assert!(
            parse_at2(text.as_bytes(), "b.AT2", &ReadOptions::default()).is_err(),
            "{bad}"
        );
    }
    // A count is a plain non-negative integer.
    for npts in ["-3", "3.0"] {
        let text = at2(
            UNITS_G,
            &format!("NPTS= {npts}, DT= 0.01 SEC"),
            &["0.1 0.2 0.3"],
        );
        assert!(
            parse_at2(text.as_bytes(), "c.AT2", &ReadOptions::default()).is_err(),
            "{npts}"
        );
    }
    // A velocity series, or an acceleration without units, is not read as acceleration.
    for units in [
        "VELOCITY TIME SERIES IN UNITS OF CM/S",
        "ACCELERATION TIME SERIES",
    ] {
        let text = at2(units, "NPTS= 3, DT= 0.01 SEC", &["0.1 0.2 0.3"]);
        assert!(
            parse_at2(text.as_bytes(), "v.AT2", &ReadOptions::default()).is_err(),
            "{units}"
        );
    }
}

#[test]
fn csv_column_names_that_carry_units() {
    let text = "time,accel_cm_s2\n0,98.0665\n0.01,-245.16625\n0.02,49.03325\n";
    let rec = ok(parse_csv(text.as_bytes(), "c.csv", &ReadOptions::default()));
    for (a, b) in rec.accel().iter().zip(SI) {
        assert!(close(*a, b, 1e-12), "{a} vs {b}");
    }
    // Millimetres are not a unit eft reads, and a bare `accel` names none.
    for header in ["time,accel_mm/s2", "time,accel"] {
        let text = format!("{header}\n0,0.1\n0.01,-0.25\n");
        assert!(
            parse_csv(text.as_bytes(), "u.csv", &ReadOptions::default()).is_err(),
            "{header}"
        );
    }
}

#[test]
fn at2_accepts_bom_crlf_and_fortran_d_exponents() {
    let text = at2(
        UNITS_G,
        "NPTS=   3, DT=   .0100 SEC,",
        &["0.1D-01 -0.2d+00 0.3E+00"],
    )
    .replace('\n', "\r\n");
    let mut bytes = b"\xEF\xBB\xBF".to_vec();
    bytes.extend_from_slice(text.as_bytes());
    let rec = ok(parse_at2(&bytes, "bom.AT2", &ReadOptions::default()));
    let expected: Vec<f64> = [0.01, -0.2, 0.3].iter().map(|g| g * 9.80665).collect();
    assert_eq!(rec.accel(), expected.as_slice());
    assert_eq!(
        rec.provenance().description.as_deref(),
        Some("Test event, 1/1/2000, Test station, 090")
    );
}

// ---------------------------------------------------------------------------------------
// Units
// ---------------------------------------------------------------------------------------

/// The same motion, 0.1 g, -0.25 g, 0.05 g, in m/s^2 (computed by hand: x 9.80665).
const SI: [f64; 3] = [0.980665, -2.4516625, 0.4903325];

#[test]
fn at2_units_give_the_same_si_values() {
    let cases: [(&str, [&str; 3]); 10] = [
        ("IN UNITS OF G", ["0.1", "-0.25", "0.05"]),
        ("IN UNITS OF CM/S/S", ["98.0665", "-245.16625", "49.03325"]),
        ("IN UNITS OF CM/S^2", ["98.0665", "-245.16625", "49.03325"]),
        (
            "IN UNITS OF CM/SEC/SEC",
            ["98.0665", "-245.16625", "49.03325"],
        ),
        ("IN UNITS OF CM/S2", ["98.0665", "-245.16625", "49.03325"]),
        ("IN UNITS OF GAL", ["98.0665", "-245.16625", "49.03325"]),
        ("IN UNITS OF M/S/S", ["0.980665", "-2.4516625", "0.4903325"]),
        ("IN UNITS OF M/S2", ["0.980665", "-2.4516625", "0.4903325"]),
        ("IN UNITS OF M/S^2", ["0.980665", "-2.4516625", "0.4903325"]),
        (
            "ACCELERATION IN CM/SEC/SEC",
            ["98.0665", "-245.16625", "49.03325"],
        ),
    ];
    for (units, values) in cases {
        let line = format!("ACCELERATION TIME SERIES {units}");
        let text = at2(&line, "NPTS= 3, DT= 0.01 SEC", &[&values.join(" ")]);
        let rec = ok(parse_at2(text.as_bytes(), "u.AT2", &ReadOptions::default()));
        for (a, b) in rec.accel().iter().zip(SI) {
            assert!(close(*a, b, 1e-12), "{units}: {a} vs {b}");
        }
    }
}

#[test]
fn csv_units_from_the_header_or_the_argument() {
    let cases = [
        ("time_s,accel_g", ["0.1", "-0.25", "0.05"]),
        ("time_s,accel_m/s2", ["0.980665", "-2.4516625", "0.4903325"]),
        ("time,accel (cm/s/s)", ["98.0665", "-245.16625", "49.03325"]),
        ("t,gal", ["98.0665", "-245.16625", "49.03325"]),
        (
            "time [s],acceleration [m/s^2]",
            ["0.980665", "-2.4516625", "0.4903325"],
        ),
    ];
    for (header, values) in cases {
        let text = format!(
            "{header}\n0.00,{}\n0.01,{}\n0.02,{}\n",
            values[0], values[1], values[2]
        );
        let rec = ok(parse_csv(text.as_bytes(), "u.csv", &ReadOptions::default()));
        assert_eq!(rec.dt(), 0.01, "{header}");
        for (a, b) in rec.accel().iter().zip(SI) {
            assert!(close(*a, b, 1e-12), "{header}: {a} vs {b}");
        }
    }
    // The argument overrides the header: the header says g, the values are gal.
    let text = "time_s,accel_g\n0.00,98.0665\n0.01,-245.16625\n0.02,49.03325\n";
    let opts = ReadOptions::default().with_units(Units::CmPerS2);
    let rec = ok(parse_csv(text.as_bytes(), "o.csv", &opts));
    assert_eq!(rec.provenance().source_units, Units::CmPerS2);
    for (a, b) in rec.accel().iter().zip(SI) {
        assert!(close(*a, b, 1e-12), "override: {a} vs {b}");
    }
    // A header the units cannot be read from is fine when the argument names them.
    let text = "time,acceleration\n0,0.1\n0.01,-0.25\n0.02,0.05\n";
    let rec = ok(parse_csv(
        text.as_bytes(),
        "a.csv",
        &ReadOptions::default().with_units(Units::G),
    ));
    for (a, b) in rec.accel().iter().zip(SI) {
        assert!(close(*a, b, 1e-12));
    }
}

#[test]
fn single_column_and_eqsig_units() {
    let opts = |u| ReadOptions::default().with_dt(0.01).with_units(u);
    let cases = [
        (Units::G, "0.1\n-0.25\n0.05\n"),
        (Units::CmPerS2, "98.0665\n-245.16625\n49.03325\n"),
        (Units::MPerS2, "0.980665\n-2.4516625\n0.4903325\n"),
    ];
    for (u, body) in cases {
        let text = format!("# comment\n\n{body}\n");
        let rec = ok(parse_single_column(text.as_bytes(), "s.txt", &opts(u)));
        assert_eq!(rec.dt(), 0.01);
        for (a, b) in rec.accel().iter().zip(SI) {
            assert!(close(*a, b, 1e-12), "{u}: {a} vs {b}");
        }
        let text = format!("3 0.01\n{}", body.replace('\n', " "));
        let rec = ok(parse_eqsig(
            text.as_bytes(),
            "e.txt",
            &ReadOptions::default().with_units(u),
        ));
        for (a, b) in rec.accel().iter().zip(SI) {
            assert!(close(*a, b, 1e-12), "{u}: {a} vs {b}");
        }
    }
    assert_eq!("gal".parse::<Units>().ok(), Some(Units::CmPerS2));
    assert_eq!("CM/S/S".parse::<Units>().ok(), Some(Units::CmPerS2));
    assert_eq!("m/s^2".parse::<Units>().ok(), Some(Units::MPerS2));
    assert_eq!("g".parse::<Units>().ok(), Some(Units::G));
    assert!(matches!(
        "mm/s2".parse::<Units>(),
        Err(RecordError::UnknownUnits { line: None, .. })
    ));
    assert_eq!(Units::G.to_si(), 9.80665);
    assert_eq!(Units::CmPerS2.to_si(), 0.01);
    assert_eq!(Units::MPerS2.to_si(), 1.0);
}

#[test]
fn eqsig_with_label_line_as_eqsig_writes_it() {
    // eqsig's save_values_and_dt writes: label, "npts dt" ("%i %.4f"), values ("%.6f").
    let text = "my motion\n4 0.0100\n0.100000\n-0.200000\n0.300000\n-0.400000";
    let opts = ReadOptions::default().with_units(Units::MPerS2);
    let rec = ok(read_temp(".txt", text.as_bytes(), &opts));
    assert_eq!(rec.provenance().format, Format::Eqsig);
    assert_eq!(rec.provenance().description.as_deref(), Some("my motion"));
    assert_eq!(rec.accel(), &[0.1, -0.2, 0.3, -0.4]);
    assert_eq!(rec.dt(), 0.01);
}

// ---------------------------------------------------------------------------------------
// Format choice
// ---------------------------------------------------------------------------------------

#[test]
fn read_picks_the_reader_from_extension_and_contents() {
    assert_eq!(detect_format("x.AT2", b""), Format::PeerAt2);
    assert_eq!(detect_format("x.at2", b""), Format::PeerAt2);
    assert_eq!(detect_format("dir.d/x.CSV", b""), Format::Csv);
    assert_eq!(detect_format("x.txt", b"1000 0.01\n0.1\n"), Format::Eqsig);
    assert_eq!(
        detect_format("x", b"label\n1000 0.01\n0.1\n"),
        Format::Eqsig
    );
    assert_eq!(detect_format("x.txt", b"0.1\n0.2\n"), Format::SingleColumn);
    assert_eq!(detect_format("x.dat", b"1000\n0.2\n"), Format::SingleColumn);

    // single-column needs dt: read() without one says so.
    let e = err(read_temp(
        ".txt",
        b"0.1\n0.2\n",
        &ReadOptions::default().with_units(Units::G),
    ));
    assert!(
        matches!(e, RecordError::MissingDt { line: None, .. }),
        "{e:?}"
    );
    let rec = ok(read_temp(
        ".txt",
        b"0.1\n0.2\n",
        &ReadOptions::default().with_units(Units::G).with_dt(0.005),
    ));
    assert_eq!(rec.provenance().format, Format::SingleColumn);
    assert_eq!(rec.accel(), &[0.1 * 9.80665, 0.2 * 9.80665]);

    // The explicit format overrides the extension.
    let csv = "time_s,accel_g\n0,0.1\n0.5,0.2\n";
    let rec = ok(parse(
        csv.as_bytes(),
        "looks.AT2",
        &ReadOptions::default().with_format(Format::Csv),
    ));
    assert_eq!(rec.provenance().format, Format::Csv);
    assert_eq!(rec.dt(), 0.5);
    assert_eq!("at2".parse::<Format>().ok(), Some(Format::PeerAt2));
    assert_eq!(
        "single-column".parse::<Format>().ok(),
        Some(Format::SingleColumn)
    );
    assert!(matches!(
        "xls".parse::<Format>(),
        Err(RecordError::UnknownFormat { .. })
    ));
}

#[test]
fn missing_file_keeps_the_io_error_kind() {
    let e = err(read("/nonexistent/dir/none.AT2", &ReadOptions::default()));
    assert!(matches!(e, RecordError::Io { .. }), "{e:?}");
    assert_eq!(e.io_kind(), Some(std::io::ErrorKind::NotFound));
    assert!(
        e.to_string().starts_with("/nonexistent/dir/none.AT2: "),
        "{e}"
    );
    assert!(std::error::Error::source(&e).is_some());
}

#[test]
fn given_dt_must_match_the_file() {
    let text = at2(UNITS_G, "NPTS= 2, DT= 0.01 SEC", &["0.1 0.2"]);
    let opts = ReadOptions::default().with_dt(0.02);
    let e = err(parse_at2(text.as_bytes(), "d.AT2", &opts));
    assert!(
        matches!(e, RecordError::DtConflict { file_dt, given_dt, .. } if file_dt == 0.01 && given_dt == 0.02),
        "{e:?}"
    );
    ok(parse_at2(
        text.as_bytes(),
        "d.AT2",
        &ReadOptions::default().with_dt(0.01),
    ));
}

// ---------------------------------------------------------------------------------------
// Bad inputs: the right variant, line and column
// ---------------------------------------------------------------------------------------

#[test]
fn not_a_number_message_names_file_line_and_column() {
    let text = at2(
        UNITS_G,
        "NPTS= 8, DT= 0.01 SEC",
        &["0.1 0.2", "0.3 0.4", "0.5 0.6 1.2E-0x 0.8"],
    );
    let e = err(parse_at2(
        text.as_bytes(),
        "records/x.AT2",
        &ReadOptions::default(),
    ));
    assert!(
        matches!(&e, RecordError::NotANumber { line: 7, column: 3, token, .. } if token == "1.2E-0x"),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        r#"records/x.AT2:7: column 3: "1.2E-0x" is not a number"#
    );
    assert_eq!(e.line(), Some(7));
}

#[test]
fn at2_bad_inputs() {
    let p = |s: &str| parse_at2(s.as_bytes(), "bad.AT2", &ReadOptions::default());
    let d = ReadOptions::default();

    assert!(matches!(err(p("")), RecordError::Empty { .. }));
    assert!(matches!(
        err(parse_at2(b"\xEF\xBB\xBF \r\n", "b.AT2", &d)),
        RecordError::Empty { .. }
    ));

    let e = err(p(&at2(UNITS_G, "NPTS= 3, DT= 0.01 SEC", &[])));
    assert!(matches!(e, RecordError::NoData { line: 4, .. }), "{e:?}");

    let e = err(p("TITLE\nEVENT\nACCELERATION TIME SERIES IN UNITS OF G\n"));
    assert!(
        matches!(e, RecordError::TruncatedHeader { line: 4, .. }),
        "{e:?}"
    );
    let e = err(p("TITLE\n"));
    assert!(
        matches!(e, RecordError::TruncatedHeader { line: 2, .. }),
        "{e:?}"
    );

    let e = err(p(&at2(
        UNITS_G,
        "NPTS= 3, DT= 0.01 SEC",
        &["0.1", "0.2 NaN"],
    )));
    assert!(
        matches!(&e, RecordError::NonFinite { line: 6, column: 2, token, .. } if token == "NaN"),
        "{e:?}"
    );
    let e = err(p(&at2(UNITS_G, "NPTS= 3, DT= 0.01 SEC", &["0.1 inf 0.3"])));
    assert!(
        matches!(
            e,
            RecordError::NonFinite {
                line: 5,
                column: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p(&at2(
        UNITS_G,
        "NPTS= 3, DT= 0.01 SEC",
        &["0.1 -Infinity 0.3"],
    )));
    assert!(
        matches!(
            e,
            RecordError::NonFinite {
                line: 5,
                column: 2,
                ..
            }
        ),
        "{e:?}"
    );
    // Finite in g but infinite in m/s^2.
    let e = err(p(&at2(UNITS_G, "NPTS= 1, DT= 0.01 SEC", &["1.7E+308"])));
    assert!(
        matches!(
            e,
            RecordError::NonFinite {
                line: 5,
                column: 1,
                ..
            }
        ),
        "{e:?}"
    );

    for dt_line in [
        "NPTS= 3, DT= 0.0 SEC",
        "NPTS= 3, DT= -.0100 SEC,",
        "0003 -0.01 NPTS, DT",
    ] {
        let e = err(p(&at2(UNITS_G, dt_line, &["0.1 0.2 0.3"])));
        assert!(
            matches!(e, RecordError::InvalidDt { line: Some(4), .. }),
            "{dt_line}: {e:?}"
        );
    }
    for no_dt in ["NPTS= 3", "NPTS= 3, DT=", "3   NPTS"] {
        let e = err(p(&at2(UNITS_G, no_dt, &["0.1 0.2 0.3"])));
        assert!(
            matches!(e, RecordError::MissingDt { line: Some(4), .. }),
            "{no_dt}: {e:?}"
        );
    }
    for bad in [
        "NPTS= 3.5, DT= 0.01",
        "NPTS= -3, DT= 0.01",
        "NPTS= x, DT= 0.01",
        "NPTS, DT",
        "",
        "NPTS= 99999999999999999999999, DT= 0.01",
        "NPTS= 3, DT= abc",
    ] {
        let e = err(p(&at2(UNITS_G, bad, &["0.1 0.2 0.3"])));
        assert!(
            matches!(e, RecordError::BadHeader { line: 4, .. }),
            "{bad:?}: {e:?}"
        );
    }

    for units in [
        "ACCELERATION TIME SERIES IN UNITS OF FURLONGS",
        "VELOCITY TIME SERIES IN UNITS OF CM/S",
        "ACCELERATION TIME SERIES",
        "",
    ] {
        let e = err(p(&at2(units, "NPTS= 1, DT= 0.01 SEC", &["0.1"])));
        assert!(
            matches!(e, RecordError::UnknownUnits { line: Some(3), .. }),
            "{units}: {e:?}"
        );
    }

    let e = err(p(&at2(
        UNITS_G,
        "NPTS= 5, DT= 0.01 SEC",
        &["0.1 0.2", "0.3 0.4", ""],
    )));
    assert!(
        matches!(
            e,
            RecordError::TooFewValues {
                npts: 5,
                found: 4,
                line: 7,
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains('5') && msg.contains('4'), "{msg}");

    let e = err(p(&at2(
        UNITS_G,
        "NPTS= 3, DT= 0.01 SEC",
        &["0.1 0.2", "0.3 0.4", "0.5"],
    )));
    assert!(
        matches!(
            e,
            RecordError::TooManyValues {
                npts: 3,
                found: 5,
                line: 6,
                ..
            }
        ),
        "{e:?}"
    );

    let e = err(p(&at2(
        UNITS_G,
        "NPTS= 3, DT= 0.01 SEC",
        &["0.1 abc-1 0.3"],
    )));
    assert!(
        matches!(
            e,
            RecordError::NotANumber {
                line: 5,
                column: 2,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn huge_npts_is_not_preallocated() {
    // 10^12 samples would be 8 TB; the reader must report the shortfall, not allocate.
    let text = at2(
        UNITS_G,
        "NPTS= 1000000000000, DT= 0.01 SEC",
        &["0.1 0.2 0.3"],
    );
    let e = err(parse_at2(
        text.as_bytes(),
        "huge.AT2",
        &ReadOptions::default(),
    ));
    assert!(
        matches!(
            e,
            RecordError::TooFewValues {
                npts: 1_000_000_000_000,
                found: 3,
                ..
            }
        ),
        "{e:?}"
    );
    let text = "1000000000000 0.01\n0.1 0.2\n";
    let opts = ReadOptions::default().with_units(Units::G);
    let e = err(parse_eqsig(text.as_bytes(), "huge.txt", &opts));
    assert!(
        matches!(
            e,
            RecordError::TooFewValues {
                npts: 1_000_000_000_000,
                found: 2,
                line: 2,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn csv_bad_inputs() {
    let p = |s: &str| parse_csv(s.as_bytes(), "bad.csv", &ReadOptions::default());

    assert!(matches!(err(p("")), RecordError::Empty { .. }));
    assert!(matches!(err(p("\n\n  \n")), RecordError::Empty { .. }));
    let e = err(p("time_s,accel_g\n\n"));
    assert!(matches!(e, RecordError::NoData { line: 2, .. }), "{e:?}");
    let e = err(p("# only a comment\n"));
    assert!(matches!(e, RecordError::NoData { line: 1, .. }), "{e:?}");

    let e = err(p(
        "time_s,accel_g\n0.00,0.1\n0.01,0.2\n0.02,0.3\n0.04,0.4\n",
    ));
    assert!(
        matches!(e, RecordError::NonUniformTime { line: 5, expected, found, .. }
            if (expected - 0.03).abs() < 1e-15 && found == 0.04),
        "{e:?}"
    );
    // A deviation just above 1e-6 dt is caught, one just below is accepted.
    let e = err(p("time_s,accel_g\n0,0\n1,0\n2.0000011,0\n"));
    assert!(
        matches!(e, RecordError::NonUniformTime { line: 4, .. }),
        "{e:?}"
    );
    ok(p("time_s,accel_g\n0,0\n1,0\n2.0000009,0\n"));

    let e = err(p("time_s,accel_furlongs\n0,0.1\n0.01,0.2\n"));
    assert!(
        matches!(&e, RecordError::UnknownUnits { line: Some(1), text, .. } if text == "accel_furlongs"),
        "{e:?}"
    );
    let e = err(p("time_s,acceleration\n0,0.1\n0.01,0.2\n"));
    assert!(
        matches!(e, RecordError::UnknownUnits { line: Some(1), .. }),
        "{e:?}"
    );
    // Header-less file: numbers on line 1 and no units argument.
    let e = err(p("0,0.1\n0.01,0.2\n"));
    assert!(matches!(e, RecordError::MissingUnits { .. }), "{e:?}");
    let rec = ok(parse_csv(
        b"0,0.1\n0.01,0.2\n",
        "h.csv",
        &ReadOptions::default().with_units(Units::G),
    ));
    assert_eq!(rec.npts(), 2);

    let e = err(p("time_s,accel_g\n0.00,0.1\n0.00,0.2\n"));
    assert!(
        matches!(e, RecordError::InvalidDt { line: Some(3), .. }),
        "{e:?}"
    );
    let e = err(p("time_s,accel_g\n0.10,0.1\n0.00,0.2\n"));
    assert!(
        matches!(e, RecordError::InvalidDt { line: Some(3), .. }),
        "{e:?}"
    );
    let e = err(p("time_s,accel_g\n0.00,0.1\n"));
    assert!(
        matches!(e, RecordError::MissingDt { line: Some(2), .. }),
        "{e:?}"
    );

    let e = err(p("time_s,accel_g\n0.00,0.1\n0.01,0.2\n0.02,nan\n"));
    assert!(
        matches!(
            e,
            RecordError::NonFinite {
                line: 4,
                column: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p("time_s,accel_g\n0.00,0.1\n0.01,0.2\n0.0x,0.3\n"));
    assert!(
        matches!(&e, RecordError::NotANumber { line: 4, column: 1, token, .. } if token == "0.0x"),
        "{e:?}"
    );
    let e = err(p("time_s,accel_g\n0.00,0.1\n0.01,\n"));
    assert!(
        matches!(
            e,
            RecordError::NotANumber {
                line: 3,
                column: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p("time_s,accel_g\n0.00,0.1\n0.01,0.2,7\n"));
    assert!(
        matches!(
            e,
            RecordError::WrongColumnCount {
                line: 3,
                expected: 2,
                found: 3,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p("time_s\n0.00\n"));
    assert!(
        matches!(
            e,
            RecordError::WrongColumnCount {
                line: 1,
                expected: 2,
                found: 1,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn csv_accepts_bom_crlf_comments_and_rebases_time() {
    let bytes = b"\xEF\xBB\xBF# exported\r\n\"time_s\",\"accel_g\"\r\n1.50,0.1\r\n1.52,-0.2\r\n\r\n1.54,0.3\r\n";
    let rec = ok(parse_csv(bytes, "b.csv", &ReadOptions::default()));
    assert_eq!(rec.npts(), 3);
    assert!(close(rec.dt(), 0.02, 1e-12), "{}", rec.dt());
    assert_eq!(rec.accel(), &[0.1 * 9.80665, -0.2 * 9.80665, 0.3 * 9.80665]);
    assert_eq!(
        rec.provenance().processing,
        ["time column starts at 1.5 s; re-based to 0"]
    );
    assert!(close(rec.provenance().pga_time, 0.04, 1e-12));
}

#[test]
fn single_column_bad_inputs() {
    let both = ReadOptions::default().with_dt(0.01).with_units(Units::G);
    let p = |s: &str, o: &ReadOptions| parse_single_column(s.as_bytes(), "s.txt", o);

    assert!(matches!(err(p("", &both)), RecordError::Empty { .. }));
    let e = err(p("# header\n\n# more\n", &both));
    assert!(matches!(e, RecordError::NoData { line: 3, .. }), "{e:?}");
    let e = err(p("0.1\n", &ReadOptions::default().with_units(Units::G)));
    assert!(
        matches!(e, RecordError::MissingDt { line: None, .. }),
        "{e:?}"
    );
    for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        let e = err(p(
            "0.1\n",
            &ReadOptions::default().with_units(Units::G).with_dt(dt),
        ));
        assert!(
            matches!(e, RecordError::InvalidDt { line: None, .. }),
            "{dt}: {e:?}"
        );
    }
    let e = err(p("0.1\n", &ReadOptions::default().with_dt(0.01)));
    assert!(matches!(e, RecordError::MissingUnits { .. }), "{e:?}");
    let e = err(p("0.1\n# c\n0.2\nabc\n", &both));
    assert!(
        matches!(&e, RecordError::NotANumber { line: 4, column: 1, token, .. } if token == "abc"),
        "{e:?}"
    );
    let e = err(p("0.1\n-inf\n", &both));
    assert!(matches!(e, RecordError::NonFinite { line: 2, .. }), "{e:?}");
    let e = err(p("0.1\n0.2 0.3\n", &both));
    assert!(
        matches!(
            e,
            RecordError::WrongColumnCount {
                line: 2,
                expected: 1,
                found: 2,
                ..
            }
        ),
        "{e:?}"
    );
    // BOM and CRLF are fine.
    let rec = ok(parse_single_column(
        b"\xEF\xBB\xBF0.5\r\n-0.25\r\n",
        "s.txt",
        &both,
    ));
    assert_eq!(rec.accel(), &[0.5 * 9.80665, -0.25 * 9.80665]);
}

#[test]
fn eqsig_bad_inputs() {
    let g = ReadOptions::default().with_units(Units::G);
    let p = |s: &str| parse_eqsig(s.as_bytes(), "e.txt", &g);

    assert!(matches!(err(p("")), RecordError::Empty { .. }));
    let e = err(p("3 0.01\n"));
    assert!(matches!(e, RecordError::NoData { line: 1, .. }), "{e:?}");
    let e = err(p("3 0.01\n0.1 0.2\n"));
    assert!(
        matches!(
            e,
            RecordError::TooFewValues {
                npts: 3,
                found: 2,
                line: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p("2 0.01\n0.1\n0.2\n0.3\n"));
    assert!(
        matches!(
            e,
            RecordError::TooManyValues {
                npts: 2,
                found: 3,
                line: 4,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p("3 0\n0.1 0.2 0.3\n"));
    assert!(
        matches!(e, RecordError::InvalidDt { line: Some(1), .. }),
        "{e:?}"
    );
    let e = err(p("label\n3 -0.01\n0.1 0.2 0.3\n"));
    assert!(
        matches!(e, RecordError::InvalidDt { line: Some(2), .. }),
        "{e:?}"
    );
    let e = err(p("3.5 0.01\n0.1 0.2 0.3\n"));
    assert!(matches!(e, RecordError::BadHeader { line: 1, .. }), "{e:?}");
    let e = err(p("3 0.01\n0.1 0.2\n0.3 NaN\n"));
    assert!(
        matches!(
            e,
            RecordError::NonFinite {
                line: 3,
                column: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(p("3 0.01\n0.1 0.2\n0.3,\n"));
    assert!(
        matches!(
            e,
            RecordError::NotANumber {
                line: 3,
                column: 1,
                ..
            }
        ),
        "{e:?}"
    );
    let e = err(parse_eqsig(
        b"3 0.01\n0.1 0.2 0.3\n",
        "e.txt",
        &ReadOptions::default(),
    ));
    assert!(matches!(e, RecordError::MissingUnits { .. }), "{e:?}");
    let rec = ok(parse_eqsig(
        b"\xEF\xBB\xBF3 0.01\r\n0.1\r\n0.2\r\n0.3\r\n",
        "e.txt",
        &g,
    ));
    assert_eq!(rec.npts(), 3);
}

// ---------------------------------------------------------------------------------------
// Processing
// ---------------------------------------------------------------------------------------

/// A record from values written in full precision (Rust's shortest round-trip form).
fn from_values(values: &[f64], dt: f64) -> Record {
    let text: String = values.iter().map(|v| format!("{v:e}\n")).collect();
    let opts = ReadOptions::default().with_dt(dt).with_units(Units::MPerS2);
    ok(parse_single_column(text.as_bytes(), "mem", &opts))
}

#[test]
fn segment_keeps_the_closed_interval_and_rebases_time() {
    let rec = shipped("elcentro.csv");
    let seg = ok(rec.segment(2.0, 5.0));
    // Samples k = 100 (t = 2.00 s) to k = 250 (t = 5.00 s) inclusive.
    assert_eq!(seg.npts(), 151);
    assert_eq!(seg.accel(), &rec.accel()[100..=250]);
    assert_eq!(seg.dt(), rec.dt());
    let p = seg.provenance();
    assert_eq!(p.npts, 151);
    assert_eq!(p.pga_index, 2); // the PGA sample (t = 2.04 s) is now third
    assert!(close(p.pga_time, 0.04, 1e-12));
    assert_eq!(p.pga, 0.31882 * 9.80665);
    assert_eq!(p.processing, ["segment 2.000-5.000 s"]);

    let seg = ok(rec.segment(0.0, 5.0));
    assert_eq!(seg.npts(), 251);
    assert_eq!(seg.provenance().processing, ["segment 0.000-5.000 s"]);
    // Bounds between samples: 0.01..0.05 keeps t = 0.02, 0.04.
    let seg = ok(rec.segment(0.01, 0.05));
    assert_eq!(seg.accel(), &rec.accel()[1..=2]);
    // Past the end is clipped; before the start is clipped.
    assert_eq!(ok(rec.segment(31.0, 100.0)).npts(), 10);
    assert_eq!(ok(rec.segment(-1.0, 0.02)).npts(), 2);

    for (a, b) in [
        (5.0, 5.0),
        (5.0, 2.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
        (40.0, 50.0),
        (-2.0, -1.0),
        (0.005, 0.015),
    ] {
        let e = err(rec.segment(a, b));
        assert!(
            matches!(
                e,
                RecordError::InvalidArgument {
                    operation: "segment",
                    ..
                }
            ),
            "{a}..{b}: {e:?}"
        );
    }
}

#[test]
fn scale_and_scale_to_pga() {
    let rec = shipped("elcentro.csv");
    let twice = ok(rec.scale(2.0));
    for (a, b) in twice.accel().iter().zip(rec.accel()) {
        assert_eq!(*a, 2.0 * b);
    }
    assert_eq!(twice.provenance().pga, 2.0 * 0.31882 * 9.80665);
    assert_eq!(twice.provenance().processing, ["scale x2.000"]);
    let neg = ok(rec.scale(-1.0));
    assert_eq!(neg.provenance().pga_sign, 1.0);
    for f in [f64::NAN, f64::INFINITY, 1e308] {
        assert!(matches!(
            err(rec.scale(f)),
            RecordError::InvalidArgument {
                operation: "scale",
                ..
            }
        ));
    }

    for row in &TABLE {
        let rec = shipped(row.file);
        for target in [3.0, 0.5 * 9.80665, 1.0 / 3.0, 12.345] {
            let s = ok(rec.scale_to_pga(target));
            let p = s.provenance();
            assert_eq!(p.pga, target, "{}: {target}", row.file);
            let max = s.accel().iter().fold(0.0f64, |m, a| m.max(a.abs()));
            assert_eq!(max, target, "{}: max |a|", row.file);
            assert_eq!(s.accel()[row.index], row.sign * target, "{}", row.file);
            assert_eq!(p.pga_sign, row.sign);
            let factor = target / rec.provenance().pga;
            for (a, b) in s.accel().iter().zip(rec.accel()) {
                assert!((a - b * factor).abs() <= 4.0 * f64::EPSILON * target);
            }
            assert_eq!(p.processing.len(), 1);
            assert!(
                p.processing[0].starts_with("scale to PGA "),
                "{:?}",
                p.processing
            );
        }
    }
    let g = ok(rec.scale_to_pga(3.0));
    assert_eq!(
        g.provenance().processing[0],
        format!("scale to PGA 3.000 m/s^2 (x{})", 3.0 / (0.31882 * 9.80665))
    );
    for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            err(rec.scale_to_pga(t)),
            RecordError::InvalidArgument {
                operation: "scale_to_pga",
                ..
            }
        ));
    }
    let zeros = from_values(&[0.0, 0.0, 0.0], 0.01);
    assert!(matches!(
        err(zeros.scale_to_pga(1.0)),
        RecordError::InvalidArgument { .. }
    ));
}

#[test]
fn resampling_a_linear_ramp_is_exact() {
    let dt = 0.01;
    let ramp = |t: f64| 0.3 + 1.7 * t;
    let values: Vec<f64> = (0..101).map(|k| ramp(k as f64 * dt)).collect();
    let rec = from_values(&values, dt);
    for new_dt in [0.003, 0.0025, 1.0 / 4096.0, 0.017, 0.05, 0.3] {
        let r = ok(rec.resample(new_dt));
        // Span 1 s: floor(1 / new_dt) + 1 samples.
        let expected_n = (1.0 / new_dt + 1e-9).floor() as usize + 1;
        assert_eq!(r.npts(), expected_n, "{new_dt}");
        assert_eq!(r.dt(), new_dt);
        for (j, a) in r.accel().iter().enumerate() {
            let t = j as f64 * new_dt;
            assert!(
                close(*a, ramp(t), 1e-12),
                "{new_dt}: t {t}: {a} vs {}",
                ramp(t)
            );
        }
        assert!(r.duration() <= rec.duration() + 1e-12 && r.duration() > rec.duration() - new_dt);
    }
}

#[test]
fn resampling_el_centro_keeps_the_original_samples() {
    let rec = shipped("elcentro.csv");
    // Independent copy of the data: the CSV's text, parsed here.
    let raw = std::fs::read_to_string(records_dir().join("elcentro.csv")).expect("read csv");
    let g: Vec<f64> = raw
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(1)
                .expect("2 columns")
                .parse::<f64>()
                .expect("number")
                * 9.80665
        })
        .collect();
    assert_eq!(g.len(), 1560);

    let new_dt = 1.0 / 4096.0;
    let r = ok(rec.resample(new_dt));
    // 31.18 s * 4096 = 127713.28 -> samples 0..=127713.
    assert_eq!(r.npts(), 127_714);
    assert_eq!(r.provenance().processing, ["resample dt 0.000244140625 s"]);
    // Original sample times on the 1/4096 s grid: t = 0.5 m s, k = 25 m, j = 2048 m.
    for m in 0..=62 {
        assert_eq!(r.accel()[2048 * m], g[25 * m], "t = {} s", 0.5 * m as f64);
    }
    // Between samples: linear interpolation of the file's values.
    for j in [1usize, 7, 83, 1000, 8355, 50_001, 127_713] {
        let t = j as f64 * new_dt;
        let k = (t / 0.02).floor() as usize;
        let frac = t / 0.02 - k as f64;
        let expected = g[k] + frac * (g[k + 1] - g[k]);
        let tol = 1e-12 * g[k].abs().max(g[k + 1].abs()).max(1e-3);
        assert!(
            (r.accel()[j] - expected).abs() <= tol,
            "j {j}: {} vs {expected}",
            r.accel()[j]
        );
    }
    assert!(r.provenance().pga <= rec.provenance().pga);

    // dt / 4: every original sample is kept exactly.
    let q = ok(rec.resample(0.005));
    assert_eq!(q.npts(), 4 * 1559 + 1);
    for (k, gk) in g.iter().enumerate() {
        assert_eq!(q.accel()[4 * k], *gk, "k {k}");
    }
    assert_eq!(q.provenance().pga, rec.provenance().pga);
    assert_eq!(q.provenance().pga_index, 4 * 102);
    assert!(close(q.provenance().pga_time, 2.04, 1e-12));

    for bad in [0.0, -0.01, f64::NAN, f64::INFINITY, 1e-12] {
        assert!(
            matches!(
                err(rec.resample(bad)),
                RecordError::InvalidArgument {
                    operation: "resample",
                    ..
                }
            ),
            "{bad}"
        );
    }
    let e = err(rec.resample(1e-12));
    assert!(
        e.to_string().contains(&MAX_RESAMPLED_NPTS.to_string()),
        "{e}"
    );
}

#[test]
fn processing_steps_are_logged_in_order() {
    let rec = shipped("RSN6_IMPVALL_I-ELC180.AT2");
    let out = ok(ok(ok(rec.segment(1.0, 6.0)).scale(0.5)).resample(0.0025));
    let p = out.provenance();
    assert_eq!(
        p.processing,
        [
            "segment 1.000-6.000 s",
            "scale x0.500",
            "resample dt 0.002500 s"
        ]
    );
    assert_eq!(p.npts, 2001);
    assert_eq!(p.dt, 0.0025);
    assert_eq!(p.format, Format::PeerAt2);
    // The PGA (sample 218, t = 2.18 s) is at 1.18 s after the segment, 4 x 118 after resampling.
    assert_eq!(p.pga_index, 472);
    assert_eq!(p.pga, 0.5 * 0.2807955 * 9.80665);
    assert_eq!(p.pga_sign, -1.0);
}

// ---------------------------------------------------------------------------------------
// Never panic
// ---------------------------------------------------------------------------------------

/// Feeds `bytes` to every reader; a successful record must be well formed.
fn feed_all(bytes: &[u8]) {
    let both = ReadOptions::default().with_dt(0.01).with_units(Units::G);
    let results = [
        parse_at2(bytes, "p.AT2", &ReadOptions::default()),
        parse_at2(bytes, "p.AT2", &both),
        parse_csv(bytes, "p.csv", &ReadOptions::default()),
        parse_csv(bytes, "p.csv", &both),
        parse_single_column(bytes, "p.txt", &both),
        parse_eqsig(bytes, "p.txt", &both),
        parse(bytes, "p.txt", &ReadOptions::default()),
        parse(bytes, "p", &both),
    ];
    for r in results {
        match r {
            Ok(rec) => {
                assert!(rec.npts() > 0);
                assert!(rec.dt() > 0.0 && rec.dt().is_finite());
                assert!(rec.accel().iter().all(|a| a.is_finite()));
                let p = rec.provenance();
                assert_eq!(p.npts, rec.npts());
                assert!(rec.accel().iter().all(|a| a.abs() <= p.pga));
            }
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
}

/// Text lines made of the characters the readers care about.
fn line_strategy() -> impl Strategy<Value = String> {
    prop_oneof![
        "[ 0-9.eEdD+\\-,]{0,40}",
        "[ 0-9.eE+\\-NPTSDTsecunitsofgGcm/=,_()a-z\t#\"]{0,50}",
        any::<String>(),
        Just("NPTS=   5, DT=   .0100 SEC,".to_string()),
        Just("5 0.01".to_string()),
        Just("time_s,accel_g".to_string()),
        Just("ACCELERATION TIME SERIES IN UNITS OF G".to_string()),
        Just(".1234E-02-.5678E-03".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        feed_all(&bytes);
    }

    #[test]
    fn arbitrary_lines_never_panic(
        lines in proptest::collection::vec(line_strategy(), 0..12),
        crlf in any::<bool>(),
        bom in any::<bool>(),
    ) {
        let mut text = if bom { "\u{feff}".to_string() } else { String::new() };
        text.push_str(&lines.join(if crlf { "\r\n" } else { "\n" }));
        feed_all(text.as_bytes());
    }

    #[test]
    fn arbitrary_data_after_valid_headers_never_panic(
        lines in proptest::collection::vec(line_strategy(), 0..8),
        npts in 0usize..20,
    ) {
        let body = lines.join("\n");
        let at2_text = at2(UNITS_G, &format!("NPTS= {npts}, DT= .0100 SEC,"), &[&body]);
        feed_all(at2_text.as_bytes());
        feed_all(format!("time_s,accel_g\n{body}").as_bytes());
        feed_all(format!("{npts} 0.01\n{body}").as_bytes());
    }

    #[test]
    fn processing_never_panics(
        values in proptest::collection::vec(-1e3f64..1e3, 1..50),
        dt in 1e-3f64..1.0,
        a in -5.0f64..60.0,
        b in -5.0f64..60.0,
        factor in -1e3f64..1e3,
        new_dt in 1e-3f64..2.0,
    ) {
        let rec = from_values(&values, dt);
        let _ = rec.segment(a, b);
        let _ = rec.scale(factor);
        let _ = rec.scale_to_pga(factor.abs());
        if let Ok(r) = rec.resample(new_dt) {
            prop_assert!(r.accel().iter().all(|x| x.is_finite()));
            prop_assert!(r.duration() <= rec.duration() * (1.0 + 1e-9) + 1e-12);
        }
    }
}
