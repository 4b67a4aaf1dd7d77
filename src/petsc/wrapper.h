/* Everything magsim calls in PETSc: Vec, Mat, KSP, PC (fieldsplit included), IS, options, logging;
   and MUMPS's double-precision driver (the coupled Stokes LDLT in a given pivot order). */
#include <petscksp.h>
#include <dmumps_c.h>
