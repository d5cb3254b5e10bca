static const char help[] = "hbsph: weakly-compressible SPH for Herschel-Bulkley (yield-stress) fluids,\n"
                           "with an implicit viscous step solved by PETSc SNES.\n"
                           "Usage: mpiexec -n 2 hbsph -options_file inputs/poiseuille.opts [options]\n";

#include <hbsph/hbsph.h>
#include <hbsph/errors.h>
#include <hbsph/preflight.h>

/* Everything is checked before anything is written: options, derived quantities and memory, set-up
   (restart file, solver options), unused options, the output directory. */
static PetscErrorCode RunSim(HbsphSim sim, int *code)
{
  const PetscBool help_only = HbsphHelpRequested();
  PetscBool       failed;

  PetscFunctionBeginUser;
  PetscCall(HbsphSimSetFromOptions(sim));
  PetscCall(HbsphPreflight(sim));
  PetscCall(HbsphSimSetUp(sim));
  PetscCall(HbsphPreflightSolver(sim));
  PetscCall(HbsphCheckpointPrimeSolver(sim)); /* after the trial: the solver the run will use */
  PetscCall(HbsphSimCheckOptionsUsed(sim));
  if (!help_only) PetscCall(HbsphOutputPrepare(sim));
  PetscCall(HbsphErrorsEndInput());
  if (help_only) {
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "hbsph: -help given; set up only, nothing run.\n"));
  } else {
    PetscCall(HbsphSimView(sim, PETSC_VIEWER_STDOUT_WORLD));
    PetscCall(HbsphSimRun(sim));
    PetscCall(HbsphReportWrite(sim));
    PetscCall(HbsphOutputFinalize(sim));
  }
  failed = sim->stop_reason[0] ? PETSC_TRUE : PETSC_FALSE;
  if (failed) PetscCall(PetscPrintf(PETSC_COMM_WORLD, "hbsph: run stopped: %s%s%s\n", sim->stop_reason, sim->last_checkpoint[0] ? "; last good state in " : "", sim->last_checkpoint));
  else if (!help_only) {
    char err[128] = "";
    if (sim->err_l2 < PETSC_MAX_REAL) PetscCall(PetscSNPrintf(err, sizeof(err), "; relative L2 error %g, Linf %g", (double)sim->err_l2, (double)sim->err_linf));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "hbsph: done: %" PetscInt_FMT " steps to t = %g%s%s; reports in %s\n", sim->step, (double)sim->t, sim->steady ? " (steady)" : "", err, sim->output_dir));
  }
  *code = sim->stop_signal ? 2 : (failed ? 1 : 0);
  PetscFunctionReturn(0);
}

static PetscErrorCode Run(int *code)
{
  HbsphSim       sim = NULL;
  PetscErrorCode ierr;

  PetscFunctionBeginUser;
  PetscCall(HbsphSignalsInstall());
  PetscCall(HbsphSimCreate(PETSC_COMM_WORLD, &sim));
  ierr = RunSim(sim, code);
  if (!ierr) PetscCall(HbsphSimDestroy(&sim));
  PetscCall(HbsphSceneFinalizePackage());
  PetscCall(HbsphRheologyFinalizePackage());
  PetscFunctionReturn(ierr);
}

/* No PetscCall here: an error reaching main() would abort with MPI's banner; HbsphEnd decides between the
   one-line refusal and PETSc's trace. */
int main(int argc, char **argv)
{
  int            code = 0;
  PetscErrorCode ierr;

  if (HbsphStart(&argc, &argv, help, &code)) return code;
  ierr = Run(&code); /* before HbsphEnd reads code */
  return HbsphEnd(ierr, code);
}
