//! The short, bounded fuzz of the normal test command (the long coverage-guided runs are
//! cargo-fuzz, docs/fuzzing.md): mutated shipped records through every reader, and
//! arbitrary, mutated and structured TOML through the config loader and its validation.
//! Nothing may panic; whatever is accepted must be well formed.

use eft_io::record::{
    ReadOptions, Record, RecordError, Units, parse, parse_at2, parse_csv, parse_eqsig,
    parse_single_column,
};
use eft_lab::config::{LabConfig, dump_default, field_docs, parse_config, validate};
use eft_lab::error::LabError;
use proptest::prelude::*;

fn shipped_bytes() -> Vec<(String, Vec<u8>)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records");
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "AT2" || e == "csv"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    assert!(out.len() >= 5, "the shipped records are missing");
    out
}

/// A record that a reader accepted must be well formed.
fn check_record(r: Result<Record, RecordError>) {
    match r {
        Ok(rec) => {
            assert!(rec.npts() > 0);
            assert!(rec.dt() > 0.0 && rec.dt().is_finite());
            assert!(rec.accel().iter().all(|a| a.is_finite()));
            assert_eq!(rec.provenance().npts, rec.npts());
        }
        // Every error must display (it names the file).
        Err(e) => assert!(e.to_string().starts_with("rec"), "{e}"),
    }
}

fn feed_every_reader(bytes: &[u8]) {
    let both = ReadOptions::default().with_dt(0.01).with_units(Units::G);
    check_record(parse_at2(bytes, "rec.AT2", &ReadOptions::default()));
    check_record(parse_csv(bytes, "rec.csv", &ReadOptions::default()));
    check_record(parse_single_column(bytes, "rec.txt", &both));
    check_record(parse_eqsig(bytes, "rec.txt", &both));
    check_record(parse(bytes, "rec", &both));
}

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Mutation {
    /// Overwrite the byte at (fraction of the length) with this value.
    Set(f64, u8),
    /// Insert a byte string at a position.
    Insert(f64, Vec<u8>),
    /// Delete a run of bytes.
    Delete(f64, usize),
    /// Cut the file at a position.
    Truncate(f64),
    /// Repeat a run of bytes (duplicated lines, values).
    Repeat(f64, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let pos = 0.0f64..1.0;
    let interesting = prop_oneof![
        proptest::collection::vec(any::<u8>(), 1..8),
        Just(b"NaN".to_vec()),
        Just(b"1E+999".to_vec()),
        Just(b"-".to_vec()),
        Just(b"\r\n".to_vec()),
        Just(b"\xef\xbb\xbf".to_vec()),
        Just(b"NPTS= 99999999999999,".to_vec()),
        Just(b"DT= 0.0".to_vec()),
        Just(b",".to_vec()),
        Just(b"\n\n".to_vec()),
    ];
    prop_oneof![
        (pos.clone(), any::<u8>()).prop_map(|(p, b)| Mutation::Set(p, b)),
        (pos.clone(), interesting).prop_map(|(p, s)| Mutation::Insert(p, s)),
        (pos.clone(), 1usize..64).prop_map(|(p, n)| Mutation::Delete(p, n)),
        pos.clone().prop_map(Mutation::Truncate),
        (pos, 1usize..200).prop_map(|(p, n)| Mutation::Repeat(p, n)),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len);
    match m {
        Mutation::Set(p, b) => {
            if !bytes.is_empty() {
                let i = at(*p, bytes.len() - 1);
                bytes[i] = *b;
            }
        }
        Mutation::Insert(p, s) => {
            let i = at(*p, bytes.len());
            bytes.splice(i..i, s.iter().copied());
        }
        Mutation::Delete(p, n) => {
            let i = at(*p, bytes.len());
            let j = (i + n).min(bytes.len());
            bytes.drain(i..j);
        }
        Mutation::Truncate(p) => bytes.truncate(at(*p, bytes.len())),
        Mutation::Repeat(p, n) => {
            let i = at(*p, bytes.len());
            let j = (i + n).min(bytes.len());
            let run = bytes[i..j].to_vec();
            bytes.splice(j..j, run);
        }
    }
}

/// A config error must be one of the input kinds, and say where.
fn check_config_error(e: &LabError) {
    assert!(e.is_bad_input(), "{e}");
    let text = e.to_string();
    assert!(
        text.starts_with("fuzz.toml: ") || text.starts_with("config `"),
        "{text}"
    );
}

/// Load `text`; when it parses, validate it. Never a panic; errors name the file or key.
fn load(text: &str) {
    match parse_config(text, "fuzz.toml") {
        Ok(cfg) => match validate(&cfg) {
            Ok(()) => {}
            // An unstable substep is the one numerical refusal of a valid-looking config.
            Err(LabError::Numerical(eft_core::Error::UnstableStep { max_substep, .. })) => {
                assert!(max_substep > 0.0);
            }
            Err(e) => check_config_error(&e),
        },
        Err(e) => check_config_error(&e),
    }
}

/// A TOML value of any kind, with the numbers that break things.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop_oneof![
            Just(0.0f64),
            Just(-1.0),
            Just(1e300),
            Just(-1e-300),
            Just(f64::MIN_POSITIVE),
            -1e9f64..1e9,
        ]
        .prop_map(|x| format!("{x:e}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        (0i64..100).prop_map(|n| n.to_string()),
        Just("18446744073709551615".to_string()),
        Just("-3".to_string()),
        any::<bool>().prop_map(|b| b.to_string()),
        "[a-z0-9 ]{0,10}".prop_map(|s| format!("\"{s}\"")),
        proptest::collection::vec(-1e7f64..1e7, 0..60)
            .prop_map(|v| format!("{v:?}").replace("[", "[ ")),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn mutated_shipped_records_never_panic(
        which in 0usize..5,
        edits in proptest::collection::vec(mutation(), 1..6),
    ) {
        let records = shipped_bytes();
        let (_, original) = &records[which % records.len()];
        let mut bytes = original.clone();
        for m in &edits {
            apply(&mut bytes, m);
        }
        feed_every_reader(&bytes);
    }

    #[test]
    fn arbitrary_config_text_never_panics(text in any::<String>()) {
        load(&text);
    }

    #[test]
    fn mutated_default_config_never_panics(
        edits in proptest::collection::vec(mutation(), 1..4),
    ) {
        let mut bytes = dump_default().unwrap().into_bytes();
        for m in &edits {
            apply(&mut bytes, m);
        }
        load(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn any_value_of_any_key_never_panics(
        picks in proptest::collection::vec((any::<proptest::sample::Index>(), toml_value()), 1..6),
    ) {
        // Keys of the real schema (section.key or section.channel.key), each given a value
        // of any type: wrong types, out-of-range numbers, NaN, huge arrays.
        let keys: Vec<String> = field_docs().into_keys().collect();
        let mut text = String::new();
        for (ix, value) in &picks {
            let key = ix.get(&keys);
            let (section, name) = key.rsplit_once('.').unwrap();
            text.push_str(&format!("[{section}]\n{name} = {value}\n"));
        }
        // Repeated sections are a TOML error; either way the loader must answer.
        load(&text);
        if let Ok(cfg) = parse_config(&text, "fuzz.toml") {
            // Whatever was accepted must survive a round trip through its own TOML.
            let back = eft_lab::config::to_toml(&cfg).unwrap();
            let again: LabConfig = parse_config(&back, "fuzz.toml").unwrap();
            let nan = format!("{:?}", again).contains("NaN");
            prop_assert!(again == cfg || nan, "{:?} != {:?}", again, cfg);
        }
    }
}
