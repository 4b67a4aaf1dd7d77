//! `fields.h5`: the mesh once, then one group per output step. Written by rank 0 from
//! gathered fields (the files stay in the mesh's natural order whatever the rank count), and
//! flushed after every step so a killed run leaves all earlier steps readable.
use std::path::Path;

/// Errors writing HDF5 output.
pub type H5Result<T> = std::result::Result<T, hdf5::Error>;

/// A step found in an existing file: (step, time, (field name, components) per dataset).
pub type StoredStep = (usize, f64, Vec<(String, usize)>);

/// An open `fields.h5` on rank 0.
pub struct FieldFile {
    file: hdf5::File,
}

/// One nodal dataset of a step: name, values (row-major), components per node.
pub struct NodalField<'a> {
    pub name: &'a str,
    pub values: &'a [f64],
    pub components: usize,
}

impl<'a> NodalField<'a> {
    /// `values` of a field of `components` per node, written under `name`.
    pub fn new(name: &'a str, values: &'a [f64], components: usize) -> Self {
        NodalField {
            name,
            values,
            components,
        }
    }
}

impl FieldFile {
    /// Create the file and write `/mesh/nodes` (N×2), `/mesh/cells` (E×9, Quadrilateral_9
    /// order) and `/mesh/partition` (E, owning rank).
    pub fn create(
        path: &Path,
        nodes: &[[f64; 2]],
        cells: &[[usize; 9]],
        partition: &[i32],
    ) -> H5Result<FieldFile> {
        let file = hdf5::File::create(path)?;
        let mesh = file.create_group("mesh")?;
        let flat_nodes: Vec<f64> = nodes.iter().flatten().copied().collect();
        mesh.new_dataset::<f64>()
            .shape([nodes.len(), 2])
            .create("nodes")?
            .write_raw(&flat_nodes)?;
        let flat_cells: Vec<i64> = cells.iter().flatten().map(|&n| n as i64).collect();
        mesh.new_dataset::<i64>()
            .shape([cells.len(), 9])
            .create("cells")?
            .write_raw(&flat_cells)?;
        mesh.new_dataset::<i32>()
            .shape([partition.len()])
            .create("partition")?
            .write_raw(partition)?;
        file.create_group("steps")?;
        file.flush()?;
        Ok(FieldFile { file })
    }

    /// Open an existing file to continue it (restart).
    pub fn open(path: &Path) -> H5Result<FieldFile> {
        Ok(FieldFile {
            file: hdf5::File::open_rw(path)?,
        })
    }

    /// The steps stored, ascending: (step, time, (field name, components) per dataset).
    pub fn stored_steps(&self) -> H5Result<Vec<StoredStep>> {
        let steps = self.file.group("steps")?;
        let mut out = Vec::new();
        for name in steps.member_names()? {
            let Ok(step) = name.parse::<usize>() else {
                continue;
            };
            let g = steps.group(&name)?;
            let time: f64 = g.attr("time")?.read_scalar()?;
            let mut fields = Vec::new();
            for f in g.member_names()? {
                let shape = g.dataset(&f)?.shape();
                fields.push((f, shape.get(1).copied().unwrap_or(1)));
            }
            out.push((step, time, fields));
        }
        out.sort_by_key(|s| s.0);
        Ok(out)
    }

    /// Delete `/steps/<step>`.
    pub fn remove_step(&self, step: usize) -> H5Result<()> {
        self.file.group("steps")?.unlink(&step.to_string())?;
        self.file.flush()
    }

    /// Replace the 2-D table `/name` (rows × columns) and flush.
    pub fn write_table<const C: usize>(&self, name: &str, rows: &[[f64; C]]) -> H5Result<()> {
        if self.file.link_exists(name) {
            self.file.unlink(name)?;
        }
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let ds = self
            .file
            .new_dataset::<f64>()
            .shape([rows.len(), C])
            .create(name)?;
        ds.write_raw(&flat)?;
        let cols: hdf5::types::VarLenUnicode =
            crate::run::PARTICLE_COLUMNS.parse().expect("ASCII header");
        ds.new_attr::<hdf5::types::VarLenUnicode>()
            .create("columns")?
            .write_scalar(&cols)?;
        self.file.flush()
    }

    /// Write `/steps/<step>` with attribute `time` and the given nodal fields, then flush.
    pub fn write_step(&self, step: usize, time: f64, fields: &[NodalField]) -> H5Result<()> {
        let group = self.file.group("steps")?.create_group(&step.to_string())?;
        group
            .new_attr::<f64>()
            .create("time")?
            .write_scalar(&time)?;
        for f in fields {
            let n = f.values.len() / f.components;
            let ds = if f.components == 1 {
                group.new_dataset::<f64>().shape([n]).create(f.name)?
            } else {
                group
                    .new_dataset::<f64>()
                    .shape([n, f.components])
                    .create(f.name)?
            };
            ds.write_raw(f.values)?;
        }
        self.file.flush()
    }
}
