/* How hbsph starts, refuses bad input and stops (src/errors.c, src/options_files.c).

   Bad input gets one line on rank 0, "hbsph: error: <option> <value>: <what is allowed>", and the exit
   code HBSPH_EXIT_REFUSED on every rank; internal failures (a bug, a library error) print PETSc's full
   trace and abort, as PETSc always does. Exit codes: 0 done, 1 the run stopped early (diverged, a solve
   failed), 2 interrupted by a signal, HBSPH_EXIT_REFUSED bad input, anything else an internal failure. */
#pragma once
#include <petscsys.h>

#define HBSPH_EXIT_REFUSED 64 /* EX_USAGE of sysexits.h */

/* MPI_Init, options files expanded (options_files.c), PetscInitialize, the error handler. Returns true if
   the program must exit now with *code (an options file was refused before PETSc started). */
PetscBool HbsphStart(int *argc, char ***argv, const char help[], int *code);
/* The end of main: with ierr from the run, the refusal line or PETSc's trace, agreement of all ranks on
   the exit code, PetscFinalize and MPI_Finalize. Returns the exit code. */
int HbsphEnd(PetscErrorCode ierr, int code);

/* The input phase (options, derived quantities, set-up, checks): PETSc's argument errors raised while
   reading options count as bad input. It ends before the first result is written. */
PetscErrorCode HbsphErrorsEndInput(void);
/* -help was given by the user (hbsph then sets up only). */
PetscBool HbsphHelpRequested(void);
/* The option names this run's options functions read (collected from the -help text PETSc produces for
   them), and whether one takes a value: for hints and checks of the command line. */
PetscBool HbsphOptionKnown(const char name[], PetscBool *takes_value);
/* The known option nearest to name (edit distance), or NULL if none is close. */
const char *HbsphOptionNearest(const char name[]);
/* A trial of the solver options (HbsphPreflightSolver): any error between the two calls is the options'
   fault when the user gave PETSc solver options (-snes_*, -ksp_*, -pc_*, -mat_*), else it is ours. */
PetscErrorCode HbsphErrorsTrialBegin(void);
PetscErrorCode HbsphErrorsTrialEnd(void);

/* options_files.c (before PetscInitialize; collective on MPI_COMM_WORLD). Returns 0, or non-zero with the
   refusal in err. */
int  HbsphOptionsFilesExpand(int argc, char **argv, int *nargc, char ***nargv, char *err, size_t errlen);
void HbsphOptionsFilesFree(int argc, char **argv);
