/* Everything magsim calls in PETSc: Vec, Mat, KSP, PC (fieldsplit included), IS, options, logging. */
#include <petscksp.h>
