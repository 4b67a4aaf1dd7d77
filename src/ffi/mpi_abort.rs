//! `MPI_Abort` on the world communicator: ends every rank of the job.

/// End every rank of the job with exit code `code`. MPI must be initialised.
pub fn abort_job(code: i32) -> ! {
    // SAFETY: called only after rsmpi's initialisation (the binary's panic hook and the
    // run's error path are installed after it); MPI_Abort ends the process.
    unsafe {
        mpi::ffi::MPI_Abort(mpi::ffi::RSMPI_COMM_WORLD, code);
    }
    unreachable!("MPI_Abort returned")
}
