/* Published reference data read from a CSV file (tests/data/): rank 0 reads, every rank gets the rows and
   the same refusal. */
#pragma once
#include <hbsph/hbsph.h>

/* One data line, split at its commas into nf fields (a field may be empty): fill row[0 .. ncols) and return
   1, return 0 to leave the line out (not an error), or -1 if it is not a valid row. */
typedef int (*HbsphReferenceRowFn)(char *field[], int nf, PetscReal *row);

PetscErrorCode HbsphReferenceRead(HbsphSim sim, const char option[], const char file[], const char header[], const char rowform[], PetscInt ncols, HbsphReferenceRowFn parse, PetscInt *n, PetscReal **rows);
