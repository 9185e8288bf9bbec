//! Atomic outputs: nothing half-written, and a file another process creates meanwhile is
//! never replaced.

use std::io::Write;

use eft_io::output::{AtomicFile, OutputError};

#[test]
fn a_target_created_during_the_write_is_kept_and_the_commit_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.csv");
    let out = AtomicFile::create(&path, false).unwrap();
    out.file().write_all(b"ours").unwrap();
    // Another process wins the race for the name.
    std::fs::write(&path, b"theirs").unwrap();
    match out.commit() {
        Err(OutputError::Exists { path: p }) => assert!(p.ends_with("out.csv"), "{p}"),
        other => panic!("expected Exists, got {other:?}"),
    }
    assert_eq!(std::fs::read(&path).unwrap(), b"theirs");
    // And the temporary file is gone: only their file is left.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn a_commit_with_overwrite_replaces_the_target_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.csv");
    std::fs::write(&path, b"old contents, longer than the new").unwrap();
    let out = AtomicFile::create(&path, true).unwrap();
    out.file().write_all(b"new").unwrap();
    out.commit().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}
