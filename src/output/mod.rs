//! Output: `fields.h5` + `fields.xdmf` (HDF5/XDMF time series), `run.json` (run summary), a
//! copy of the case. Only rank 0 touches the file system; fields are gathered to it first.
pub mod checkpoint;
pub mod hdf5;
pub mod runinfo;
pub mod xdmf;

use std::io::Write;
use std::path::{Path, PathBuf};

pub use self::hdf5::{FieldFile, NodalField};
pub use checkpoint::Checkpoint;
pub use runinfo::RunInfo;
pub use xdmf::StepEntry;

/// Output errors.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The directory exists, is not empty, and `--force` was not given.
    #[error("output directory {0} exists and is not empty; choose another with --output DIR or pass --force to overwrite")]
    NotEmpty(PathBuf),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("HDF5 error writing {path}: {source}")]
    Hdf5 {
        path: PathBuf,
        source: ::hdf5::Error,
    },
    /// A file needed to restart is missing or unreadable.
    #[error("cannot restart from {path}: {message}")]
    Corrupt { path: PathBuf, message: String },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The output directory: checked at start-up, created only when the first step is written,
/// so a run that fails before its first step leaves nothing behind.
#[derive(Debug)]
pub struct OutputDir {
    pub path: PathBuf,
    created: bool,
}

impl OutputDir {
    /// Refuse an existing non-empty directory unless `force`.
    pub fn check(path: &Path, force: bool) -> Result<OutputDir, OutputError> {
        if let Ok(mut entries) = std::fs::read_dir(path) {
            if entries.next().is_some() && !force {
                return Err(OutputError::NotEmpty(path.to_path_buf()));
            }
        }
        Ok(OutputDir {
            path: path.to_path_buf(),
            created: false,
        })
    }

    /// Create the directory (idempotent).
    pub fn create(&mut self) -> Result<(), OutputError> {
        if !self.created {
            self.created = !self.path.exists();
            std::fs::create_dir_all(&self.path).map_err(io_err(&self.path))?;
        }
        Ok(())
    }

    /// `path/name`.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// An existing output directory to continue (restart); it must exist.
    pub fn existing(path: &Path) -> Result<OutputDir, OutputError> {
        if !path.is_dir() {
            return Err(OutputError::Corrupt {
                path: path.to_path_buf(),
                message:
                    "no such output directory (--restart continues an earlier run's --output DIR)"
                        .into(),
            });
        }
        Ok(OutputDir {
            path: path.to_path_buf(),
            created: false,
        })
    }

    /// Remove the directory if this run created it (failure before the first step).
    pub fn abandon(&self) {
        if self.created {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Write `contents` to `path` atomically: temporary file, fsync, rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(io_err(&tmp))?;
    f.write_all(contents).map_err(io_err(&tmp))?;
    f.sync_all().map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))
}

/// The time series on rank 0: HDF5 fields plus the XDMF index rewritten after every step.
pub struct TimeSeries {
    h5: FieldFile,
    dir: PathBuf,
    nodes: usize,
    cells: usize,
    steps: Vec<StepEntry>,
}

impl TimeSeries {
    /// Create `fields.h5` with the mesh in `dir`.
    pub fn create(
        dir: &Path,
        nodes: &[[f64; 2]],
        cells: &[[usize; 9]],
        partition: &[i32],
    ) -> Result<TimeSeries, OutputError> {
        let path = dir.join("fields.h5");
        let h5 = FieldFile::create(&path, nodes, cells, partition)
            .map_err(|source| OutputError::Hdf5 { path, source })?;
        Ok(TimeSeries {
            h5,
            dir: dir.to_path_buf(),
            nodes: nodes.len(),
            cells: cells.len(),
            steps: Vec::new(),
        })
    }

    /// Continue the series in `dir` after a restart: steps after `last` are deleted, the
    /// XDMF index is rewritten for the rest.
    pub fn reopen(
        dir: &Path,
        last: usize,
        nodes: usize,
        cells: usize,
    ) -> Result<TimeSeries, OutputError> {
        let path = dir.join("fields.h5");
        let h5err = |source| OutputError::Hdf5 {
            path: path.clone(),
            source,
        };
        let h5 = FieldFile::open(&path).map_err(h5err)?;
        let mut steps = Vec::new();
        for (step, time, fields) in h5.stored_steps().map_err(h5err)? {
            if step > last {
                h5.remove_step(step).map_err(h5err)?;
            } else {
                steps.push(StepEntry { step, time, fields });
            }
        }
        let series = TimeSeries {
            h5,
            dir: dir.to_path_buf(),
            nodes,
            cells,
            steps,
        };
        let doc = xdmf::document("fields.h5", nodes, cells, &series.steps);
        write_atomic(&dir.join("fields.xdmf"), doc.as_bytes())?;
        Ok(series)
    }

    /// Replace `/particles` (rows × 12, columns of `particles.csv`) and flush.
    pub fn write_particles(&self, rows: &[[f64; 12]]) -> Result<(), OutputError> {
        let path = self.dir.join("fields.h5");
        self.h5
            .write_table("particles", rows)
            .map_err(|source| OutputError::Hdf5 { path, source })
    }

    /// Append one step and rewrite `fields.xdmf`.
    pub fn write_step(
        &mut self,
        step: usize,
        time: f64,
        fields: &[NodalField],
    ) -> Result<(), OutputError> {
        let path = self.dir.join("fields.h5");
        self.h5
            .write_step(step, time, fields)
            .map_err(|source| OutputError::Hdf5 { path, source })?;
        self.steps.push(StepEntry {
            step,
            time,
            fields: fields
                .iter()
                .map(|f| (f.name.to_string(), f.components))
                .collect(),
        });
        let doc = xdmf::document("fields.h5", self.nodes, self.cells, &self.steps);
        write_atomic(&self.dir.join("fields.xdmf"), doc.as_bytes())
    }
}
