//! Field output of a run: gathers nodal A and B to rank 0, which appends them to the
//! HDF5/XDMF time series (created with the first output step).
use super::RunError;
use crate::magnetics::nodal::{finish_nodal_flux_density, nodal_flux_density_sums};
use crate::magnetics::{Magnetostatics, RootGather};
use crate::mesh::{numbering::Distribution, Mesh};
use crate::output::{write_atomic, NodalField, OutputDir, RunInfo, TimeSeries};
use crate::petsc::{Petsc, Vector};
use std::path::Path;

/// Gathers prepared once, and the open time series on rank 0.
pub struct Writer<'p> {
    scalar: RootGather<'p>,
    block3: Option<RootGather<'p>>,
    series: Option<TimeSeries>,
}

impl<'p> Writer<'p> {
    /// Prepare the gathers (collective).
    pub fn new(
        petsc: &'p Petsc<'_>,
        dist: &Distribution,
        a: &Vector<'p>,
    ) -> Result<Self, RunError> {
        Ok(Writer {
            scalar: RootGather::new(petsc, dist, a, 1)?,
            block3: None,
            series: None,
        })
    }

    /// Write step `step` at time `t` (collective; rank 0 writes).
    #[allow(clippy::too_many_arguments)]
    pub fn write_step(
        &mut self,
        petsc: &'p Petsc<'_>,
        mesh: &Mesh,
        dist: &Distribution,
        magnetics: &Magnetostatics<'p>,
        out_dir: &mut OutputDir,
        step: usize,
        t: f64,
    ) -> Result<(), RunError> {
        let a = self.scalar.gather(magnetics.potential())?;
        let sums =
            magnetics.local_potential(|la| nodal_flux_density_sums(petsc, mesh, dist, la))??;
        if self.block3.is_none() {
            self.block3 = Some(RootGather::new(petsc, dist, &sums, 3)?);
        }
        let b_sums = self.block3.as_mut().expect("set above").gather(&sums)?;
        if petsc.rank() != 0 {
            return Ok(());
        }
        if self.series.is_none() {
            out_dir.create()?;
            self.series = Some(TimeSeries::create(
                &out_dir.path,
                &mesh.nodes,
                &mesh.cells,
                &dist.cell_owner,
            )?);
        }
        let b = finish_nodal_flux_density(&b_sums);
        let fields = [
            NodalField {
                name: "A",
                values: &a,
                components: 1,
            },
            NodalField {
                name: "B",
                values: &b,
                components: 2,
            },
        ];
        self.series
            .as_mut()
            .expect("set above")
            .write_step(step, t, &fields)?;
        Ok(())
    }

    /// Write `run.json` and a copy of the case (rank 0).
    pub fn finish(
        &self,
        out_dir: &mut OutputDir,
        info: &RunInfo,
        case: &Path,
    ) -> Result<(), RunError> {
        out_dir.create()?;
        let json = serde_json::to_vec_pretty(info).expect("RunInfo serialises");
        write_atomic(&out_dir.file("run.json"), &json)?;
        if let Ok(text) = std::fs::read(case) {
            write_atomic(&out_dir.file("case.toml"), &text)?;
        }
        Ok(())
    }
}
