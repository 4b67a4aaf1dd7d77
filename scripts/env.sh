# Sourced by the scripts: MPI as root, no hypre OpenMP threads, cargo on PATH.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMP_NUM_THREADS=1
[ -d "$HOME/.cargo/bin" ] && export PATH="$HOME/.cargo/bin:$PATH"
# mpirun flags for a small shared machine: allow more ranks than cores, do not pin, and yield
# when idle (busy polling on 2 loaded cores halves the speed).
MPIRUN_FLAGS=(--oversubscribe --bind-to none --mca mpi_yield_when_idle 1)
