/* A driver of src/errors.c's contract, for tests/runs/errors_contract.py: -mode chooses what goes wrong.
     refuse        bad input found on every rank (PETSC_ERR_USER_INPUT, the "<option> <value> is out of
                   range: allowed ..." form of hbsph's checks)
     refuse_rank1  bad input found on rank 1 only, while rank 0 waits in a collective it never leaves
     petsc_option  a value PETSc's options functions cannot read (-test_real abc)
     internal      an internal error (PETSC_ERR_PLIB) on every rank
     late          an argument error after the input phase (not bad input any more: a bug)
     ok            nothing: exit code 0 */
#include <hbsph/errors.h>

static PetscErrorCode Body(const char mode[])
{
  PetscMPIInt rank;
  PetscBool   is;
  PetscReal   r = 0.0;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  PetscCall(PetscStrcmp(mode, "refuse", &is));
  PetscCheck(!is, PETSC_COMM_WORLD, PETSC_ERR_USER_INPUT, "-test_value 3 is out of range: allowed > 5");
  PetscCall(PetscStrcmp(mode, "refuse_rank1", &is));
  if (is) {
    PetscCheck(rank != 1, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT, "-test_value 1 is out of range: allowed on rank 0 only");
    PetscCallMPI(MPI_Barrier(PETSC_COMM_WORLD)); /* rank 1 never comes */
  }
  PetscCall(PetscStrcmp(mode, "petsc_option", &is));
  if (is) {
    PetscOptionsBegin(PETSC_COMM_WORLD, NULL, "errors driver", "");
    PetscCall(PetscOptionsReal("-test_real", "A real number", "", r, &r, NULL));
    PetscOptionsEnd();
  }
  PetscCall(PetscStrcmp(mode, "internal", &is));
  PetscCheck(!is, PETSC_COMM_SELF, PETSC_ERR_PLIB, "a deliberate internal error");
  PetscCall(PetscStrcmp(mode, "late", &is));
  if (is) {
    PetscCall(HbsphErrorsEndInput());
    SETERRQ(PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "an argument error after the input phase");
  }
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  char           mode[64] = "ok";
  int            code     = 0;
  PetscErrorCode ierr;

  if (HbsphStart(&argc, &argv, NULL, &code)) return code;
  ierr = PetscOptionsGetString(NULL, NULL, "-mode", mode, sizeof(mode), NULL);
  if (!ierr) ierr = Body(mode);
  return HbsphEnd(ierr, code);
}
