//! Reading a finished run: `particles.csv` (positions per step), the case (`case.toml`, or a
//! `case` table in `run.json`) and `fields.h5` (mesh and nodal fields per output step).
//! Every failure is a [`PlotError`] naming the file; nothing here panics on a bad file.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::PlotError;
use crate::case::Case;

/// The header `particles.csv` must have, column for column.
pub const PARTICLE_HEADER: [&str; 12] = [
    "step", "t", "id", "x", "y", "theta", "u", "v", "omega", "fx", "fy", "torque",
];

/// One particle at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleState {
    pub id: usize,
    pub x: f64,
    pub y: f64,
    /// Rotation angle θ (rad).
    pub theta: f64,
}

/// All particles at one step, sorted by id.
#[derive(Debug, Clone, PartialEq)]
pub struct StepParticles {
    pub step: usize,
    pub t: f64,
    pub particles: Vec<ParticleState>,
}

/// `particles.csv`: the steps in increasing order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParticleTable {
    pub steps: Vec<StepParticles>,
}

/// One CSV row as written by the solver (velocities and loads are read but not plotted).
#[derive(Debug, Deserialize)]
struct Row {
    step: usize,
    t: f64,
    id: usize,
    x: f64,
    y: f64,
    theta: f64,
}

impl ParticleTable {
    /// Read `path` (`particles.csv`).
    pub fn read(path: &Path) -> Result<ParticleTable, PlotError> {
        let file = std::fs::File::open(path).map_err(|source| PlotError::Io {
            file: path.to_path_buf(),
            message: "cannot open the particle table",
            source,
        })?;
        Self::parse(file, path)
    }

    /// Parse CSV text from `reader`; `path` is only used in messages.
    pub fn parse(reader: impl std::io::Read, path: &Path) -> Result<ParticleTable, PlotError> {
        let fail = |line: u64, message: String, fix| PlotError::Csv {
            file: path.to_path_buf(),
            line,
            message,
            fix,
        };
        let mut csv = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(reader);
        let header = csv
            .headers()
            .map_err(|e| fail(1, e.to_string(), "check that the file is UTF-8 CSV"))?;
        if header.iter().ne(PARTICLE_HEADER) {
            let found = header.iter().collect::<Vec<_>>().join(",");
            let message = format!("header is `{found}`");
            return Err(fail(
                1,
                message,
                "expected `step,t,id,x,y,theta,u,v,omega,fx,fy,torque`",
            ));
        }
        let names = csv::StringRecord::from(PARTICLE_HEADER.to_vec());
        let mut steps: BTreeMap<usize, StepParticles> = BTreeMap::new();
        for record in csv.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                fail(line, e.to_string(), "every row needs 12 fields")
            })?;
            let line = record.position().map_or(0, |p| p.line());
            let row: Row = record.deserialize(Some(&names)).map_err(|e| {
                fail(
                    line,
                    e.to_string(),
                    "step and id are integers, the rest numbers",
                )
            })?;
            let entry = steps.entry(row.step).or_insert_with(|| StepParticles {
                step: row.step,
                t: row.t,
                particles: Vec::new(),
            });
            entry.particles.push(ParticleState {
                id: row.id,
                x: row.x,
                y: row.y,
                theta: row.theta,
            });
        }
        let mut steps: Vec<StepParticles> = steps.into_values().collect();
        for s in &mut steps {
            s.particles.sort_by_key(|p| p.id);
        }
        Ok(ParticleTable { steps })
    }

    /// The particles at `step`, if the table has it.
    pub fn at(&self, step: usize) -> Option<&StepParticles> {
        self.steps
            .binary_search_by_key(&step, |s| s.step)
            .ok()
            .map(|i| &self.steps[i])
    }

    /// Each particle's path: id → finite positions in step order.
    pub fn tracks(&self) -> BTreeMap<usize, Vec<[f64; 2]>> {
        let mut tracks: BTreeMap<usize, Vec<[f64; 2]>> = BTreeMap::new();
        for p in self.steps.iter().flat_map(|s| &s.particles) {
            if p.x.is_finite() && p.y.is_finite() {
                tracks.entry(p.id).or_default().push([p.x, p.y]);
            }
        }
        tracks
    }
}

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ParticleEvent {
    pub step: usize,
    pub t: f64,
    pub id: usize,
    pub event: String,
    pub x: f64,
    pub y: f64,
}

/// `events.csv` of the run in `outdir`, if it has one.
pub fn read_events(outdir: &Path) -> Result<Vec<ParticleEvent>, PlotError> {
    let path = outdir.join("events.csv");
    if !path.exists() {
        return Ok(Vec::new());
    }
    let error = |e: csv::Error| PlotError::Csv {
        file: path.clone(),
        line: e.position().map_or(0, |p| p.line()),
        message: e.to_string(),
        fix: "events.csv is written by the solver as step,t,id,event,x,y: rerun the case",
    };
    let mut reader = csv::Reader::from_path(&path).map_err(error)?;
    let rows: Result<Vec<ParticleEvent>, _> = reader.deserialize().collect();
    rows.map_err(error)
}

/// The case of the run in `outdir`: `case.toml` (the solver's copy), else a `case` table in
/// `run.json`.
pub fn read_case(outdir: &Path) -> Result<Case, PlotError> {
    let toml = outdir.join("case.toml");
    if toml.exists() {
        return Ok(Case::from_file(&toml)?);
    }
    let json = outdir.join("run.json");
    let Ok(text) = std::fs::read_to_string(&json) else {
        return Err(PlotError::NoCase {
            dir: outdir.to_path_buf(),
        });
    };
    let content = |message: String| PlotError::Content {
        file: json.clone(),
        item: "case".into(),
        message,
        fix: "plot a directory written by magsim-mpi (it copies the case to case.toml)",
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| content(e.to_string()))?;
    match value.get("case") {
        Some(case @ serde_json::Value::Object(_)) => {
            serde_json::from_value(case.clone()).map_err(|e| content(e.to_string()))
        }
        _ => Err(PlotError::NoCase {
            dir: outdir.to_path_buf(),
        }),
    }
}

/// The mesh of `fields.h5`: node coordinates and Quadrilateral_9 cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub nodes: Vec<[f64; 2]>,
    pub cells: Vec<[usize; 9]>,
}

/// The nodal fields of one output step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFields {
    /// Flux density B per node.
    pub b: Vec<[f64; 2]>,
    /// Velocity u per node, when the flow was solved.
    pub u: Option<Vec<[f64; 2]>>,
}

/// An open `fields.h5`.
pub struct FieldFile {
    path: PathBuf,
    file: hdf5::File,
}

impl FieldFile {
    /// Open `path` read-only.
    pub fn open(path: &Path) -> Result<FieldFile, PlotError> {
        let file = hdf5::File::open(path).map_err(|source| PlotError::Hdf5 {
            file: path.to_path_buf(),
            item: "(file)".into(),
            source,
        })?;
        Ok(FieldFile {
            path: path.to_path_buf(),
            file,
        })
    }

    fn h5_error(&self, item: &str) -> impl FnOnce(hdf5::Error) -> PlotError + '_ {
        let item = item.to_string();
        move |source| PlotError::Hdf5 {
            file: self.path.clone(),
            item,
            source,
        }
    }

    fn content_error(&self, item: &str, message: String) -> PlotError {
        PlotError::Content {
            file: self.path.clone(),
            item: item.into(),
            message,
            fix: "plot a fields.h5 written by magsim-mpi",
        }
    }

    /// The dataset `name` as a rows × `columns` table (`columns = 1`: a 1-D dataset), with
    /// `rows` checked when given.
    fn table<T: hdf5::H5Type>(
        &self,
        name: &str,
        columns: usize,
        rows: Option<usize>,
    ) -> Result<Vec<T>, PlotError> {
        let ds = self.file.dataset(name).map_err(self.h5_error(name))?;
        let shape = ds.shape();
        let ok_columns = match columns {
            1 => shape.len() == 1,
            c => shape.len() == 2 && shape[1] == c,
        };
        if !ok_columns || rows.is_some_and(|r| shape[0] != r) {
            let want = rows.map_or("N".to_string(), |r| r.to_string());
            let message = format!("shape is {shape:?}, expected {want} × {columns}");
            return Err(self.content_error(name, message));
        }
        ds.read_raw::<T>().map_err(self.h5_error(name))
    }

    /// `/mesh/nodes` and `/mesh/cells`, with every cell's node index checked.
    pub fn mesh(&self) -> Result<Mesh, PlotError> {
        let flat = self.table::<f64>("mesh/nodes", 2, None)?;
        let nodes: Vec<[f64; 2]> = flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let flat = self.table::<i64>("mesh/cells", 9, None)?;
        let mut cells = Vec::with_capacity(flat.len() / 9);
        for (e, c) in flat.chunks_exact(9).enumerate() {
            let mut cell = [0usize; 9];
            for (k, &n) in c.iter().enumerate() {
                cell[k] = usize::try_from(n)
                    .ok()
                    .filter(|&n| n < nodes.len())
                    .ok_or_else(|| {
                        let message = format!("cell {e} has node {n}, outside 0..{}", nodes.len());
                        self.content_error("mesh/cells", message)
                    })?;
            }
            cells.push(cell);
        }
        Ok(Mesh { nodes, cells })
    }

    /// The output steps `/steps/<k>` and their `time` attributes, in increasing k.
    pub fn steps(&self) -> Result<Vec<(usize, f64)>, PlotError> {
        if !self.file.link_exists("steps") {
            return Ok(Vec::new());
        }
        let group = self.file.group("steps").map_err(self.h5_error("steps"))?;
        let names = group.member_names().map_err(self.h5_error("steps"))?;
        let mut steps = Vec::with_capacity(names.len());
        for name in names {
            let item = format!("steps/{name}");
            let k: usize = name
                .parse()
                .map_err(|_| self.content_error(&item, "not a step number".into()))?;
            let g = group.group(&name).map_err(self.h5_error(&item))?;
            let attr = g
                .attr("time")
                .map_err(self.h5_error(&format!("{item}@time")))?;
            let t = attr
                .read_scalar::<f64>()
                .map_err(self.h5_error(&format!("{item}@time")))?;
            steps.push((k, t));
        }
        steps.sort_by_key(|s| s.0);
        Ok(steps)
    }

    /// B (and u, when present) of output step `step` on a mesh of `n_nodes` nodes.
    pub fn step(&self, step: usize, n_nodes: usize) -> Result<StepFields, PlotError> {
        let pairs = |flat: Vec<f64>| flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let b = self.table::<f64>(&format!("steps/{step}/B"), 2, Some(n_nodes))?;
        let u_name = format!("steps/{step}/u");
        let u = if self.file.link_exists(&u_name) {
            Some(pairs(self.table::<f64>(&u_name, 2, Some(n_nodes))?))
        } else {
            None
        };
        Ok(StepFields { b: pairs(b), u })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "step,t,id,x,y,theta,u,v,omega,fx,fy,torque\n";

    fn parse(text: &str) -> Result<ParticleTable, PlotError> {
        ParticleTable::parse(text.as_bytes(), Path::new("run/particles.csv"))
    }

    #[test]
    fn rows_are_grouped_by_step_and_sorted_by_id() {
        let text = format!(
            "{HEADER}0,0,1,2.0,3.0,0,0,0,0,0,0,0\n0,0,0,1.0,1.5,0,0,0,0,0,0,0\n\
             1,0.5,0,1.1,1.6,0.2,0,0,0,0,0,0\n1,0.5,1,2.1,3.1,0,0,0,0,0,0,0\n"
        );
        let table = parse(&text).unwrap();
        assert_eq!(table.steps.len(), 2);
        assert_eq!(table.steps[0].particles[0].x, 1.0);
        assert_eq!(table.at(1).unwrap().t, 0.5);
        assert_eq!(table.at(1).unwrap().particles[0].theta, 0.2);
        assert!(table.at(2).is_none());
        assert_eq!(table.tracks()[&1], vec![[2.0, 3.0], [2.1, 3.1]]);
    }

    #[test]
    fn a_wrong_header_names_the_file_and_the_expected_header() {
        let e = parse("step,t,id,x,y\n0,0,0,1,1\n").unwrap_err().to_string();
        assert!(e.contains("run/particles.csv: line 1"), "{e}");
        assert!(e.contains("expected `step,t,id,x,y,theta"), "{e}");
    }

    #[test]
    fn a_bad_number_names_the_line() {
        let e = parse(&format!(
            "{HEADER}0,0,0,1,1,0,0,0,0,0,0,0\n0,0,1,oops,1,0,0,0,0,0,0,0\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 3"), "{e}");
        let e = parse(&format!("{HEADER}0,0,0,1,1\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("12 fields"), "{e}");
    }

    #[test]
    fn an_empty_table_has_no_steps() {
        assert!(parse(HEADER).unwrap().steps.is_empty());
    }

    #[test]
    fn a_missing_field_file_is_named() {
        let e = FieldFile::open(Path::new("/nonexistent/fields.h5"))
            .err()
            .unwrap();
        assert!(e.to_string().contains("/nonexistent/fields.h5"), "{e}");
    }

    #[test]
    fn a_directory_without_a_case_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_case(dir.path()).unwrap_err();
        assert!(matches!(e, PlotError::NoCase { .. }), "{e}");
    }
}
