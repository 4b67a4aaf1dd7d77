//! Pictures of a finished run: [`plot_run`] turns an output directory (`particles.csv`,
//! `fields.h5`, `case.toml`) into 800 × 800 PNGs.
//!
//! - `trajectories.png`: every particle's path, start and end marked, over the domain.
//! - `particles-step<k>.png` per snapshot: the particles as discs of their radius (a spoke
//!   shows θ) over |B|, with an arrow for the applied field's direction; wires and magnets
//!   near the domain are drawn where they are (`sources`).
//! - `field-B-step<k>.png` per snapshot: |B| as a colour map with a colour bar.
//! - `field-speed-step<k>.png` per snapshot when the flow was solved: |u| with streamlines.
//!
//! The pipeline reads like the pictures: read the run (`read`) → resample the nodal Q2 fields
//! at one point per pixel (`resample`) → colour them (`colormap`) → trace streamlines
//! (`streamline`) → draw (`canvas` frames every picture; `tracks`, `snapshot`, `field`).
//! Labels use DejaVu Sans, read at run time from `fonts-dejavu-core` (see `font`).
//!
//! ```no_run
//! use std::path::Path;
//! use magsim::plot::{plot_run, PlotOptions};
//! let opts = PlotOptions { times: Some(vec![0.0, 0.4]) };
//! let files = plot_run(Path::new("out/chain"), Path::new("out/chain/plots"), &opts)?;
//! # Ok::<(), magsim::plot::PlotError>(())
//! ```

mod canvas;
mod colormap;
mod error;
mod field;
mod font;
mod read;
mod resample;
mod snapshot;
mod sources;
mod streamline;
mod tracks;

use std::path::{Path, PathBuf};

pub use error::PlotError;
pub use font::DEJAVU_SANS;

use canvas::Layout;
use field::{SampledStep, Scene};
use read::{FieldFile, Mesh, ParticleTable};
use resample::Sampler;

/// What to plot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotOptions {
    /// Snapshot times; each is rounded to the nearest output step (a `/steps/<k>` of
    /// `fields.h5`, or a step of `particles.csv` when there are no fields), so that the
    /// particle and field pictures of a snapshot share k. Non-finite times are ignored.
    /// Default (`None`): the first and the last output step.
    pub times: Option<Vec<f64>>,
}

/// `fields.h5` with its mesh and list of output steps.
struct Fields {
    file: FieldFile,
    mesh: Mesh,
    steps: Vec<(usize, f64)>,
}

/// Everything read from an output directory.
struct RunData {
    case: crate::case::Case,
    particles: ParticleTable,
    fields: Option<Fields>,
}

impl RunData {
    /// Read the case, `particles.csv` and, if present, `fields.h5` of `outdir`.
    fn load(outdir: &Path) -> Result<RunData, PlotError> {
        if !outdir.is_dir() {
            return Err(PlotError::Io {
                file: outdir.to_path_buf(),
                message: "not a run output directory",
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            });
        }
        let case = read::read_case(outdir)?;
        let h5 = outdir.join("fields.h5");
        let fields = if h5.exists() {
            let file = FieldFile::open(&h5)?;
            let mesh = file.mesh()?;
            let steps = file.steps()?;
            Some(Fields { file, mesh, steps })
        } else {
            None
        };
        // A magnetostatics-only run (no particles, or the flow switched off) writes fields
        // but no particle table: plot its fields with no particles.
        let table = outdir.join("particles.csv");
        let particles = if table.exists() || fields.is_none() {
            ParticleTable::read(&table)?
        } else {
            ParticleTable::default()
        };
        Ok(RunData {
            case,
            particles,
            fields,
        })
    }

    /// The output steps and their times: those of `fields.h5`, else of `particles.csv`.
    fn output_steps(&self) -> Vec<(usize, f64)> {
        match &self.fields {
            Some(f) if !f.steps.is_empty() => f.steps.clone(),
            _ => self.particles.steps.iter().map(|s| (s.step, s.t)).collect(),
        }
    }

    /// The fields of `step` resampled for `sampler`, if `fields.h5` has that step.
    fn sampled(
        &self,
        sampler: &Sampler,
        step: usize,
        t: f64,
    ) -> Result<Option<SampledStep>, PlotError> {
        let Some(f) = &self.fields else {
            return Ok(None);
        };
        if f.steps.iter().all(|s| s.0 != step) {
            return Ok(None);
        }
        let nodal = f.file.step(step, f.mesh.nodes.len())?;
        Ok(Some(SampledStep::new(sampler, &f.mesh, step, t, &nodal)))
    }
}

/// The steps nearest to `times` (sorted, without repeats), or the first and last of
/// `available` (sorted by step) when `times` is `None`.
fn select_steps(available: &[(usize, f64)], times: Option<&[f64]>) -> Vec<(usize, f64)> {
    let mut chosen: Vec<(usize, f64)> = match times {
        None => available
            .first()
            .into_iter()
            .chain(available.last())
            .copied()
            .collect(),
        Some(times) => times
            .iter()
            .filter(|t| t.is_finite())
            .filter_map(|&t| {
                let gap = |s: &&(usize, f64)| (s.1 - t).abs();
                available
                    .iter()
                    .min_by(|a, b| gap(a).total_cmp(&gap(b)))
                    .copied()
            })
            .collect(),
    };
    chosen.sort_by_key(|s| s.0);
    chosen.dedup_by_key(|s| s.0);
    chosen
}

/// Draw the pictures of the run in `outdir` into `plotdir` (created if missing) and return
/// the files written, in order: `trajectories.png`, then per snapshot
/// `particles-step<k>.png`, `field-B-step<k>.png` and `field-speed-step<k>.png` (the last two
/// when `fields.h5` has step k; the speed when it has `u`).
pub fn plot_run(
    outdir: &Path,
    plotdir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    font::register_default()?;
    let run = RunData::load(outdir)?;
    let steps = run.output_steps();
    if steps.is_empty() {
        return Err(PlotError::NoSteps {
            dir: outdir.to_path_buf(),
        });
    }
    let snapshots = select_steps(&steps, opts.times.as_deref());
    std::fs::create_dir_all(plotdir).map_err(|source| PlotError::Io {
        file: plotdir.to_path_buf(),
        message: "cannot create the plot directory",
        source,
    })?;
    let trajectories = plotdir.join("trajectories.png");
    let events = read::read_events(outdir)?;
    tracks::draw(&trajectories, &run.case, &run.particles, &events)?;
    let mut written = vec![trajectories];
    let near = sources::near_points(&run.case);
    let with_bar = Layout::holding(&run.case.domain, &near, true);
    let plain = Layout::holding(&run.case.domain, &near, false);
    let sampler = run
        .fields
        .as_ref()
        .map(|f| Sampler::new(&f.mesh.nodes, &f.mesh.cells, with_bar.pixel_grid()));
    for (step, t) in snapshots {
        let sampled = match &sampler {
            Some(s) => run.sampled(s, step, t)?,
            None => None,
        };
        let scene = Scene {
            case: &run.case,
            layout: if sampled.is_some() { &with_bar } else { &plain },
            particles: run.particles.at(step),
        };
        written.push(snapshot::draw(plotdir, &scene, step, t, sampled.as_ref())?);
        if let Some(s) = &sampled {
            written.extend(field::draw(plotdir, &scene, s)?);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEPS: [(usize, f64); 3] = [(0, 0.0), (10, 0.2), (20, 0.4)];

    #[test]
    fn by_default_the_first_and_last_output_steps_are_plotted() {
        assert_eq!(select_steps(&STEPS, None), vec![(0, 0.0), (20, 0.4)]);
        assert_eq!(select_steps(&STEPS[..1], None), vec![(0, 0.0)]);
        assert!(select_steps(&[], None).is_empty());
    }

    #[test]
    fn times_round_to_the_nearest_output_step_once_each() {
        let times = [0.39, 0.21, 0.25, 7.0, -1.0, f64::NAN];
        assert_eq!(
            select_steps(&STEPS, Some(&times)),
            vec![(0, 0.0), (10, 0.2), (20, 0.4)]
        );
        assert_eq!(select_steps(&STEPS, Some(&[0.11])), vec![(10, 0.2)]);
        assert!(select_steps(&STEPS, Some(&[])).is_empty());
    }
}
