//! `eft presets`: the built-in presets, one line each.

use eft_lab::error::LabError;

/// Print every preset.
pub(crate) fn run() -> Result<(), LabError> {
    for (section, name, description) in eft_lab::config::presets() {
        println!("[{section}] preset = \"{name}\"\n    {description}");
    }
    Ok(())
}
