//! An output's error (eft-io's `OutputError`) becomes the `LabError` it was before the
//! split: the same variant, the same message, the same exit class.

use eft_io::output::{Outputs, check_target};
use eft_lab::error::LabError;

#[test]
fn an_existing_output_is_output_exists_with_the_same_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    std::fs::write(&path, b"{}").unwrap();
    let e = LabError::from(check_target(&path, false).unwrap_err());
    assert!(matches!(&e, LabError::OutputExists { .. }), "{e:?}");
    assert_eq!(e.to_string(), format!("{}: already exists", path.display()));
    assert!(e.is_bad_input());
}

#[test]
fn an_output_that_is_an_input_is_same_file_with_the_same_message() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rec.csv");
    std::fs::write(&input, b"t,a\n").unwrap();
    let mut outputs = Outputs::new(&[&input], true);
    let e = LabError::from(outputs.reserve(&input).unwrap_err());
    assert!(
        matches!(&e, LabError::SameFile { what: "input", .. }),
        "{e:?}"
    );
    let shown = input.display().to_string();
    assert_eq!(
        e.to_string(),
        format!("{shown}: is the same file as the input {shown}")
    );
    assert!(e.is_bad_input());
}

#[test]
fn a_missing_directory_is_io_naming_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no-such-dir").join("s.json");
    let e = LabError::from(check_target(&path, false).unwrap_err());
    match &e {
        LabError::Io { path: p, source } => {
            assert_eq!(p, &path.display().to_string());
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected Io, got {other:?}"),
    }
    assert!(
        e.to_string().starts_with(&format!("{}: ", path.display())),
        "{e}"
    );
}

#[test]
fn an_output_used_before_it_is_reserved_is_internal() {
    let mut outputs = Outputs::new(&[], false);
    let e = LabError::from(outputs.set("x.json".as_ref(), Vec::new()).unwrap_err());
    assert!(matches!(&e, LabError::Internal(_)), "{e:?}");
    assert_eq!(e.to_string(), "internal error: x.json: not reserved");
    assert!(!e.is_bad_input());
}
