//! The check every record-parser fuzz target makes: any bytes, any options, never a panic,
//! a hang or a huge allocation; a record the parser accepts holds only finite samples at a
//! positive dt.

use eft_io::record::{ReadOptions, Record, RecordError, Units};

/// A record parser's signature (`parse_at2`, `parse_csv`, ...).
pub type Parser = fn(&[u8], &str, &ReadOptions) -> Result<Record, RecordError>;

/// Feed `data` to `parse`: the first byte chooses the options (units override, a given dt
/// or none), the rest is the file.
pub fn check_record_parser(data: &[u8], parse: Parser) {
    let Some((&sel, bytes)) = data.split_first() else {
        return;
    };
    let mut options = ReadOptions::default();
    options.units = [
        None,
        Some(Units::G),
        Some(Units::CmPerS2),
        Some(Units::MPerS2),
    ][usize::from(sel & 3)];
    options.dt = [None, Some(0.01), Some(0.005), Some(0.02)][usize::from((sel >> 2) & 3)];
    if let Ok(rec) = parse(bytes, "fuzz", &options) {
        assert!(rec.dt() > 0.0 && rec.dt().is_finite());
        assert!(rec.accel().iter().all(|a| a.is_finite()));
    }
}
