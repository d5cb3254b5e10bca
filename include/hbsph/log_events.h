/* Profiling: one PETSc class, an event per phase and stages for set-up, time loop and I/O, so that
   -log_view answers "where did the time go". */
#pragma once
#include <petscsys.h>

PETSC_EXTERN PetscClassId  HBSPH_CLASSID;
PETSC_EXTERN PetscLogEvent HBSPH_EVENT_PARTITION, HBSPH_EVENT_MIGRATE, HBSPH_EVENT_HALO_BUILD, HBSPH_EVENT_HALO_UPDATE, HBSPH_EVENT_NEIGHBOURS;
PETSC_EXTERN PetscLogEvent HBSPH_EVENT_EOS_WALL, HBSPH_EVENT_DENSITY_GRADIENT, HBSPH_EVENT_CONTINUITY, HBSPH_EVENT_PRESSURE, HBSPH_EVENT_RHEOLOGY, HBSPH_EVENT_SHIFT, HBSPH_EVENT_FREE_SURFACE, HBSPH_EVENT_OPERATOR_GEOMETRY;
PETSC_EXTERN PetscLogEvent HBSPH_EVENT_VISC_EXPLICIT, HBSPH_EVENT_VISC_RESIDUAL, HBSPH_EVENT_VISC_MATRIX, HBSPH_EVENT_VISC_SOLVE, HBSPH_EVENT_VISC_PCSETUP, HBSPH_EVENT_OUTPUT, HBSPH_EVENT_REPORT;
PETSC_EXTERN PetscLogStage HBSPH_STAGE_SETUP, HBSPH_STAGE_TIMELOOP, HBSPH_STAGE_IO;

PetscErrorCode HbsphLogEventsRegister(void);
/* CPU time (user + system) of this process in seconds, from getrusage: on a shared machine the wall time
   also counts the time other jobs held the core. (PETSc 3.18's PetscGetCPUTime divides times()'s clock
   ticks by CLOCKS_PER_SEC, 1e4 too small on Linux.) */
PetscErrorCode HbsphCPUTime(PetscLogDouble *t);
