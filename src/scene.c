/* Scene registry: a scene sets geometry, particles, boundaries, body force and the terms it needs. */
#include <hbsph/hbsph.h>

PetscFunctionList HbsphSceneList = NULL;

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Poiseuille(HbsphSim, HbsphScene *);

PetscErrorCode HbsphSceneRegister(const char name[], HbsphSceneCreateFn fn)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListAdd(&HbsphSceneList, name, fn));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSceneRegisterAll(void)
{
  PetscFunctionBeginUser;
  if (HbsphSceneList) PetscFunctionReturn(0);
  PetscCall(HbsphSceneRegister("poiseuille", HbsphSceneCreate_Poiseuille));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSceneFinalizePackage(void)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFunctionListDestroy(&HbsphSceneList));
  PetscFunctionReturn(0);
}
