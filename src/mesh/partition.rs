//! METIS k-way partition of the element dual graph (cells adjacent across an edge).
use super::Mesh;

/// Partitioning failed inside METIS.
#[derive(Debug, thiserror::Error)]
#[error("METIS failed to partition {cells} cells into {parts} parts: {reason}")]
pub struct PartitionError {
    pub cells: usize,
    pub parts: usize,
    pub reason: String,
}

/// Owning part of every cell, in `0..parts`. Deterministic (fixed seed), so every rank could
/// compute it; the driver computes it on rank 0 and broadcasts it anyway.
pub fn partition_cells(mesh: &Mesh, parts: usize) -> Result<Vec<i32>, PartitionError> {
    let n = mesh.num_cells();
    if parts <= 1 || n == 0 {
        return Ok(vec![0; n]);
    }
    let fail = |reason: String| PartitionError {
        cells: n,
        parts,
        reason,
    };
    let (xadj, adjncy) = mesh.dual_graph();
    let mut part = vec![0 as metis::Idx; n];
    metis::Graph::new(1, parts as metis::Idx, &xadj, &adjncy)
        .map_err(|e| fail(format!("{e:?}")))?
        .set_option(metis::option::Seed(1))
        .set_option(metis::option::Contig(true))
        .part_kway(&mut part)
        .map_err(|e| fail(format!("{e:?}")))?;
    Ok(part)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partitions_are_balanced_and_cover_all_parts() {
        let mesh = crate::mesh::rectangle([0.0, 1.0], [0.0, 1.0], 40, 40);
        for parts in [2usize, 3, 4] {
            let p = partition_cells(&mesh, parts).unwrap();
            let mut count = vec![0usize; parts];
            for &q in &p {
                count[q as usize] += 1;
            }
            let ideal = mesh.num_cells() as f64 / parts as f64;
            for c in count {
                assert!(
                    (c as f64) < 1.05 * ideal && (c as f64) > 0.9 * ideal,
                    "{c} vs {ideal}"
                );
            }
            assert_eq!(p, partition_cells(&mesh, parts).unwrap(), "deterministic");
        }
    }
}
