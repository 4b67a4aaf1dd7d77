//! Output of a run: nodal A, B (and u, p, γ̇ when there is flow) gathered to rank 0 and
//! appended to the HDF5/XDMF time series; one `particles.csv` row per particle per step.
use super::simulation::Simulation;
use super::RunError;
use crate::magnetics::nodal::{finish_nodal_flux_density, nodal_flux_density_sums};
use crate::magnetics::permeability::Permeability;
use crate::magnetics::RootGather;
use crate::output::{write_atomic, NodalField, OutputDir, RunInfo, TimeSeries};
use crate::particles::DiskBins;
use crate::petsc::Petsc;
use crate::stokes::discrete::post::{nodal_pressure, nodal_shear_rate};
use std::io::Write;
use std::path::Path;

/// Header of `particles.csv` (and the columns of `/particles` in `fields.h5`).
pub const PARTICLE_COLUMNS: &str = "step,t,id,x,y,theta,u,v,omega,fx,fy,torque";

/// Gathers prepared once, and the open files on rank 0.
pub struct Writer<'p> {
    a: RootGather<'p>,
    b: Option<RootGather<'p>>,
    u: Option<RootGather<'p>>,
    p: Option<RootGather<'p>>,
    series: Option<TimeSeries>,
    csv: Option<std::io::BufWriter<std::fs::File>>,
    /// Every particle row written so far (for `/particles`).
    pub rows: Vec<[f64; 12]>,
    contacts: Option<std::io::BufWriter<std::fs::File>>,
    events: Option<std::io::BufWriter<std::fs::File>>,
}

impl<'p> Writer<'p> {
    /// Prepare the gathers (collective).
    pub fn new(petsc: &'p Petsc<'_>, sim: &Simulation<'p>) -> Result<Self, RunError> {
        let (u, p) = flow_gathers(petsc, sim)?;
        Ok(Writer {
            a: RootGather::new(petsc, &sim.dist, sim.magnetics.potential(), 1)?,
            b: None,
            u,
            p,
            series: None,
            csv: None,
            rows: Vec::new(),
            contacts: None,
            events: None,
        })
    }

    /// Gather the flow of a coupled system that was set up again (the particle list
    /// changed, and with it the layout). Collective.
    pub fn follow_flow(
        &mut self,
        petsc: &'p Petsc<'_>,
        sim: &Simulation<'p>,
    ) -> Result<(), RunError> {
        (self.u, self.p) = (None, None);
        (self.u, self.p) = flow_gathers(petsc, sim)?;
        Ok(())
    }

    /// Record this step's particle rows (rank 0 appends them to `particles.csv`).
    pub fn particle_rows(
        &mut self,
        rank: i32,
        out_dir: &mut OutputDir,
        sim: &Simulation,
        step: usize,
        t: f64,
    ) -> Result<(), RunError> {
        let p = &sim.particles;
        let start = self.rows.len();
        for (i, d) in p.disks.iter().enumerate() {
            let (v, f) = (p.velocity[i], p.magnetic[i]);
            self.rows.push([
                step as f64,
                t,
                p.ids[i] as f64,
                d.center[0],
                d.center[1],
                p.theta[i],
                v[0],
                v[1],
                v[2],
                f[0],
                f[1],
                f[2],
            ]);
        }
        if rank != 0 || p.disks.is_empty() {
            return Ok(());
        }
        let path = out_dir.file("particles.csv");
        let w = open_csv(&mut self.csv, out_dir, "particles.csv", PARTICLE_COLUMNS)?;
        for r in &self.rows[start..] {
            let line = format!(
                "{},{:.17e},{},{}",
                r[0] as usize,
                r[1],
                r[2] as usize,
                r[3..]
                    .iter()
                    .map(|v| format!("{v:.17e}"))
                    .collect::<Vec<_>>()
                    .join(",")
            );
            writeln!(w, "{line}").map_err(|e| io(&path, e))?;
        }
        w.flush().map_err(|e| io(&path, e))
    }

    /// Follow a population update: the new layout's gathers if the particle list changed
    /// (collective), and its events appended to `events.csv` as `step,t,id,event,x,y` (rank 0;
    /// the file is created with the first event).
    pub fn population(
        &mut self,
        petsc: &'p Petsc<'_>,
        out_dir: &mut OutputDir,
        sim: &Simulation<'p>,
        update: &super::simulation::PopulationUpdate,
    ) -> Result<(), RunError> {
        if update.changed {
            self.follow_flow(petsc, sim)?;
        }
        let events = &update.events;
        if petsc.rank() != 0 || events.is_empty() {
            return Ok(());
        }
        let path = out_dir.file("events.csv");
        let w = open_csv(
            &mut self.events,
            out_dir,
            "events.csv",
            "step,t,id,event,x,y",
        )?;
        for e in events {
            let (s, t, id, kind) = (e.step, e.t, e.id, e.kind.name());
            let [x, y] = e.at;
            writeln!(w, "{s},{t:.17e},{id},{kind},{x:.17e},{y:.17e}").map_err(|e| io(&path, e))?;
        }
        w.flush().map_err(|e| io(&path, e))
    }

    /// Append `step,t,gap,chains` (smallest current gap, number of chains) to `contacts.csv` (rank 0, runs with particles).
    pub fn contact_row(
        &mut self,
        rank: i32,
        out_dir: &mut OutputDir,
        sim: &Simulation,
        step: usize,
        t: f64,
    ) -> Result<(), RunError> {
        if rank != 0 || sim.particles.disks.is_empty() {
            return Ok(());
        }
        let path = out_dir.file("contacts.csv");
        let w = open_csv(
            &mut self.contacts,
            out_dir,
            "contacts.csv",
            "step,t,gap,chains",
        )?;
        writeln!(
            w,
            "{step},{t:.17e},{:.17e},{}",
            sim.particles.gap,
            sim.chains()
        )
        .map_err(|e| io(&path, e))?;
        w.flush().map_err(|e| io(&path, e))
    }

    /// The nodal potential in natural order on rank 0 (collective; empty elsewhere).
    pub fn gather_potential(&mut self, sim: &Simulation<'p>) -> Result<Vec<f64>, RunError> {
        Ok(self.a.gather(sim.magnetics.potential())?)
    }

    /// The earlier potentials of the magnetic initial guess, likewise (newest first).
    pub fn gather_earlier_potentials(
        &mut self,
        sim: &Simulation<'p>,
    ) -> Result<Vec<Vec<f64>>, RunError> {
        let earlier = sim.magnetics.earlier_potentials();
        let gathered: Result<Vec<_>, _> = earlier.into_iter().map(|v| self.a.gather(v)).collect();
        Ok(gathered?)
    }

    /// Write the fields of step `step` at time `t` (collective; rank 0 writes).
    pub fn write_step(
        &mut self,
        petsc: &'p Petsc<'_>,
        sim: &Simulation<'p>,
        out_dir: &mut OutputDir,
        step: usize,
        t: f64,
    ) -> Result<(), RunError> {
        let (mesh, dist) = (&sim.mesh, &sim.dist);
        let a = self.a.gather(sim.magnetics.potential())?;
        let sums = sim
            .magnetics
            .local_potential(|la| nodal_flux_density_sums(petsc, mesh, dist, la))??;
        if self.b.is_none() {
            self.b = Some(RootGather::new(petsc, dist, &sums, 3)?);
        }
        let b_sums = self.b.as_mut().expect("set above").gather(&sums)?;
        let flow = match (&sim.flow, self.u.as_mut(), self.p.as_mut()) {
            (Some(f), Some(gu), Some(gp)) => Some((
                gu.gather(&f.system.solution)?,
                gp.gather(&f.system.solution)?,
            )),
            _ => None,
        };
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
        let mut fields = vec![NodalField::new("A", &a, 1), NodalField::new("B", &b, 2)];
        let derived;
        if let Some((u, pv)) = &flow {
            let bins = DiskBins::new(&sim.particles.disks);
            let perm = Permeability {
                disks: &sim.particles.disks,
                bins: &bins,
            };
            let zero_mean = sim
                .flow
                .as_ref()
                .is_some_and(|f| f.dofs.boundary.pin_pressure);
            derived = (
                nodal_pressure(mesh, pv, &perm, zero_mean),
                nodal_shear_rate(mesh, u),
            );
            fields.push(NodalField::new("u", u, 2));
            fields.push(NodalField::new("p", &derived.0, 1));
            fields.push(NodalField::new("shear_rate", &derived.1, 1));
        }
        let series = self.series.as_mut().expect("set above");
        series.write_step(step, t, &fields)?;
        series.write_particles(&self.rows)?;
        Ok(())
    }

    /// Continue the output of an earlier run after its step `last` (rank 0; restart): rows of
    /// later steps are cut from `particles.csv` and `contacts.csv` (so none is duplicated or
    /// lost), later HDF5 steps deleted, and the files reopened for appending.
    pub fn resume(
        &mut self,
        out_dir: &OutputDir,
        sim: &Simulation,
        last: usize,
    ) -> Result<(), RunError> {
        let keep = |line: &str| {
            line.split(',')
                .next()
                .and_then(|s| s.parse::<usize>().ok())
                .is_some_and(|s| s <= last)
        };
        for (name, slot) in [
            ("particles.csv", &mut self.csv),
            ("contacts.csv", &mut self.contacts),
            ("events.csv", &mut self.events),
        ] {
            let path = out_dir.file(name);
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let mut lines = text.lines();
            let mut kept = format!("{}\n", lines.next().unwrap_or_default());
            for l in lines.filter(|l| keep(l)) {
                kept += l;
                kept += "\n";
            }
            write_atomic(&path, kept.as_bytes())?;
            let f = std::fs::OpenOptions::new()
                .append(true)
                .open(&path)
                .map_err(|e| io(&path, e))?;
            *slot = Some(std::io::BufWriter::new(f));
            if name == "particles.csv" {
                self.rows = parse_rows(&kept);
            }
        }
        if out_dir.file("fields.h5").exists() {
            let (n, c) = (sim.mesh.num_nodes(), sim.mesh.num_cells());
            self.series = Some(TimeSeries::reopen(&out_dir.path, last, n, c)?);
        }
        Ok(())
    }

    /// Write `run.json`, the final `/particles` table and a copy of the case (rank 0).
    pub fn finish(
        &mut self,
        out_dir: &mut OutputDir,
        info: &RunInfo,
        case: &Path,
    ) -> Result<(), RunError> {
        out_dir.create()?;
        if let Some(series) = self.series.as_mut() {
            series.write_particles(&self.rows)?;
        }
        let json = serde_json::to_vec_pretty(info).expect("RunInfo serialises");
        write_atomic(&out_dir.file("run.json"), &json)?;
        if let Ok(text) = std::fs::read(case) {
            write_atomic(&out_dir.file("case.toml"), &text)?;
        }
        Ok(())
    }
}

/// Gathers of the velocity and the vertex pressures to rank 0, in natural node order (none
/// without flow). Collective.
fn flow_gathers<'p>(
    petsc: &'p Petsc<'_>,
    sim: &Simulation<'p>,
) -> Result<(Option<RootGather<'p>>, Option<RootGather<'p>>), RunError> {
    let root = petsc.rank() == 0;
    Ok(match &sim.flow {
        Some(f) => {
            let d = &f.dofs;
            let nodes = sim.mesh.num_nodes();
            let ui: Vec<i32> = if root {
                d.vel.iter().flatten().copied().collect()
            } else {
                vec![]
            };
            let vertex = sim.mesh.vertex_mask();
            let any = d.pres.iter().copied().find(|&g| g >= 0).unwrap_or(0);
            // Non-vertex nodes read some pressure (overwritten by interpolation).
            let pi: Vec<i32> = if root {
                (0..nodes)
                    .map(|n| if vertex[n] { d.pres[n] } else { any })
                    .collect()
            } else {
                vec![]
            };
            let like = &f.system.solution;
            (
                Some(RootGather::with_indices(petsc, like, &ui)?),
                Some(RootGather::with_indices(petsc, like, &pi)?),
            )
        }
        None => (None, None),
    })
}

type CsvFile = std::io::BufWriter<std::fs::File>;

/// The open CSV file of `slot`, created with its `header` in `out_dir` on first use.
fn open_csv<'a>(
    slot: &'a mut Option<CsvFile>,
    out_dir: &mut OutputDir,
    name: &str,
    header: &str,
) -> Result<&'a mut CsvFile, RunError> {
    if slot.is_none() {
        out_dir.create()?;
        let path = out_dir.file(name);
        let f = std::fs::File::create(&path).map_err(|e| io(&path, e))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "{header}").map_err(|e| io(&path, e))?;
        *slot = Some(w);
    }
    Ok(slot.as_mut().expect("set above"))
}

/// The rows of a `particles.csv` text (header skipped).
fn parse_rows(text: &str) -> Vec<[f64; 12]> {
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            <[f64; 12]>::try_from(v).ok()
        })
        .collect()
}

fn io(path: &Path, source: std::io::Error) -> RunError {
    RunError::Output(crate::output::OutputError::Io {
        path: path.to_path_buf(),
        source,
    })
}
