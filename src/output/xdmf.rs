//! `fields.xdmf`: an XDMF 3 temporal collection over `fields.h5` that ParaView and meshio open.
use std::fmt::Write as _;

/// What the XDMF needs to know about one written step.
#[derive(Debug, Clone)]
pub struct StepEntry {
    pub step: usize,
    pub time: f64,
    /// (name, components per node) of each nodal field in `/steps/<step>`.
    pub fields: Vec<(String, usize)>,
}

/// The XDMF text for `steps` over a mesh of `nodes` nodes and `cells` Q2 cells stored in `h5`.
pub fn document(h5: &str, nodes: usize, cells: usize, steps: &[StepEntry]) -> String {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n");
    s.push_str("  <Grid Name=\"magsim\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for e in steps {
        let _ = writeln!(s, "   <Grid Name=\"step {}\" GridType=\"Uniform\">", e.step);
        let _ = writeln!(s, "    <Time Value=\"{:.17e}\"/>", e.time);
        let _ = writeln!(
            s,
            "    <Topology TopologyType=\"Quadrilateral_9\" NumberOfElements=\"{cells}\">\n     \
             <DataItem Dimensions=\"{cells} 9\" NumberType=\"Int\" Precision=\"8\" \
             Format=\"HDF\">{h5}:/mesh/cells</DataItem>\n    </Topology>"
        );
        let _ = writeln!(
            s,
            "    <Geometry GeometryType=\"XY\">\n     <DataItem Dimensions=\"{nodes} 2\" \
             NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{h5}:/mesh/nodes</DataItem>\n    \
             </Geometry>"
        );
        for (name, comp) in &e.fields {
            let (kind, dims) = if *comp == 1 {
                ("Scalar", format!("{nodes}"))
            } else {
                ("Vector", format!("{nodes} {comp}"))
            };
            let _ = writeln!(
                s,
                "    <Attribute Name=\"{name}\" AttributeType=\"{kind}\" Center=\"Node\">\n     \
                 <DataItem Dimensions=\"{dims}\" NumberType=\"Float\" Precision=\"8\" \
                 Format=\"HDF\">{h5}:/steps/{}/{name}</DataItem>\n    </Attribute>",
                e.step
            );
        }
        s.push_str("   </Grid>\n");
    }
    s.push_str("  </Grid>\n </Domain>\n</Xdmf>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn document_references_every_step_and_field() {
        let steps = [0usize, 10].map(|k| StepEntry {
            step: k,
            time: k as f64 * 0.1,
            fields: vec![("A".into(), 1), ("B".into(), 2)],
        });
        let d = document("fields.h5", 25, 4, &steps);
        assert_eq!(d.matches("<Grid Name=\"step").count(), 2);
        assert!(d.contains("fields.h5:/steps/10/B"));
        assert!(d.contains("Dimensions=\"25 2\""));
        assert!(d.contains("TopologyType=\"Quadrilateral_9\" NumberOfElements=\"4\""));
    }
}
