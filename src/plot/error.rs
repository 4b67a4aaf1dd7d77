//! Plot errors: every variant names the file that failed and, where there is one, the fix.
use std::path::PathBuf;

use crate::case::CaseError;

/// Why a run directory could not be plotted.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The TrueType font for labels is missing or unreadable.
    #[error(
        "{}: cannot read the label font: {message}. Fix: install it \
         (`apt-get install fonts-dejavu-core`)",
        file.display()
    )]
    Font { file: PathBuf, message: String },
    /// A file or directory could not be read, created or listed.
    #[error("{}: {message}: {source}", file.display())]
    Io {
        file: PathBuf,
        message: &'static str,
        source: std::io::Error,
    },
    /// `particles.csv` or `events.csv` is malformed.
    #[error("{}: line {line}: {message}. Fix: {fix}", file.display())]
    Csv {
        file: PathBuf,
        line: u64,
        message: String,
        fix: &'static str,
    },
    /// `fields.h5` could not be opened or an item in it read.
    #[error("{}: `{item}`: {source}", file.display())]
    Hdf5 {
        file: PathBuf,
        item: String,
        source: hdf5::Error,
    },
    /// `fields.h5` or `run.json` holds something other than the solver writes.
    #[error("{}: `{item}`: {message}. Fix: {fix}", file.display())]
    Content {
        file: PathBuf,
        item: String,
        message: String,
        fix: &'static str,
    },
    /// The case (`case.toml` in the run directory) is invalid.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// Neither `case.toml` nor a `case` table in `run.json` is there.
    #[error(
        "{}: no case found (neither case.toml nor a `case` table in run.json). \
         Fix: plot a directory written by magsim-mpi",
        dir.display()
    )]
    NoCase { dir: PathBuf },
    /// The run wrote no step at all.
    #[error(
        "{}: no step to plot (particles.csv has no rows and fields.h5 no /steps/<k>). \
         Fix: let the run write at least step 0",
        dir.display()
    )]
    NoSteps { dir: PathBuf },
    /// plotters failed drawing or encoding a picture.
    #[error("{}: cannot draw the picture: {message}", file.display())]
    Draw { file: PathBuf, message: String },
}

impl PlotError {
    /// A plotters error while drawing `file`.
    pub(crate) fn draw(file: &std::path::Path, e: impl std::fmt::Display) -> PlotError {
        PlotError::Draw {
            file: file.to_path_buf(),
            message: e.to_string(),
        }
    }
}
