//! METIS_NodeND: a fill-reducing order of a symmetric graph.

/// METIS failed to order the fluid graph.
#[derive(Debug, thiserror::Error)]
#[error("METIS_NodeND failed on the fluid graph of {vertices} unknowns (code {code})")]
pub struct OrderingError {
    pub vertices: usize,
    pub code: i32,
}

/// A fill-reducing order of the symmetric graph `xadj`, `adjncy` (CSR, no self loops, both
/// directions stored): the 0-based position of each vertex in the pivot order.
pub fn nested_dissection(xadj: &[i32], adjncy: &[i32]) -> Result<Vec<usize>, OrderingError> {
    let n = xadj.len() - 1;
    let mut nv = n as metis_sys::idx_t;
    let mut xadj = xadj.to_vec();
    let mut adjncy = adjncy.to_vec();
    let mut options = [-1 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    let mut perm = vec![0 as metis_sys::idx_t; n];
    let mut iperm = vec![0 as metis_sys::idx_t; n];
    if n == 0 {
        return Ok(Vec::new());
    }
    // SAFETY: the arrays have the lengths METIS reads (n + 1, xadj[n], NOPTIONS, n, n);
    // METIS_SetDefaultOptions fills `options` first.
    let code = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        metis_sys::METIS_NodeND(
            &mut nv,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if code != metis_sys::rstatus_et_METIS_OK {
        return Err(OrderingError { vertices: n, code });
    }
    // METIS: row i of the permuted matrix is row perm[i] of the original, so iperm[v] is
    // the place of v.
    Ok(iperm.iter().map(|&p| p as usize).collect())
}
