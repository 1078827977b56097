//! `frictionmon plot`: the files of [`crate::plot`] and one line per file written on stdout.

use std::io::Write;
use std::path::Path;

use super::*;
use crate::plot::plot_file;

/// `frictionmon plot FILE [--out DIR]`: the plots of the recording `file` into `out` (default:
/// `FILE`'s name with `-plots`, beside it); prints each file written, and on stderr the plots
/// left out and why.
pub fn plot(file: &Path, out: Option<&Path>) -> Result<(), AppError> {
    let rendered = plot_file(file, out)?;
    let mut stdout = std::io::stdout().lock();
    for f in &rendered.files {
        let _ = writeln!(stdout, "{}", f.display());
    }
    for s in &rendered.skipped {
        eprintln!("frictionmon: {s}");
    }
    Ok(())
}
