#include <hbsph/log_events.h>
#include <sys/resource.h>

PetscClassId  HBSPH_CLASSID;
PetscLogEvent HBSPH_EVENT_PARTITION, HBSPH_EVENT_MIGRATE, HBSPH_EVENT_HALO_BUILD, HBSPH_EVENT_HALO_UPDATE, HBSPH_EVENT_NEIGHBOURS;
PetscLogEvent HBSPH_EVENT_EOS_WALL, HBSPH_EVENT_DENSITY_GRADIENT, HBSPH_EVENT_CONTINUITY, HBSPH_EVENT_PRESSURE, HBSPH_EVENT_RHEOLOGY, HBSPH_EVENT_SHIFT, HBSPH_EVENT_FREE_SURFACE, HBSPH_EVENT_OPERATOR_GEOMETRY;
PetscLogEvent HBSPH_EVENT_VISC_EXPLICIT, HBSPH_EVENT_VISC_RESIDUAL, HBSPH_EVENT_VISC_MATRIX, HBSPH_EVENT_VISC_SOLVE, HBSPH_EVENT_VISC_PCSETUP, HBSPH_EVENT_OUTPUT, HBSPH_EVENT_REPORT;
PetscLogStage HBSPH_STAGE_SETUP, HBSPH_STAGE_TIMELOOP, HBSPH_STAGE_IO;

PetscErrorCode HbsphLogEventsRegister(void)
{
  static PetscBool registered = PETSC_FALSE;

  PetscFunctionBeginUser;
  if (registered) PetscFunctionReturn(0);
  registered = PETSC_TRUE;
  {
    /* the work counters of the viscous solve report their times from the events: log them always */
    PetscBool active;
    PetscCall(PetscLogIsActive(&active));
    if (!active) PetscCall(PetscLogDefaultBegin());
  }
  PetscCall(PetscClassIdRegister("hbsph", &HBSPH_CLASSID));
  PetscCall(PetscLogEventRegister("Partition", HBSPH_CLASSID, &HBSPH_EVENT_PARTITION));
  PetscCall(PetscLogEventRegister("Migrate", HBSPH_CLASSID, &HBSPH_EVENT_MIGRATE));
  PetscCall(PetscLogEventRegister("HaloBuild", HBSPH_CLASSID, &HBSPH_EVENT_HALO_BUILD));
  PetscCall(PetscLogEventRegister("HaloUpdate", HBSPH_CLASSID, &HBSPH_EVENT_HALO_UPDATE));
  PetscCall(PetscLogEventRegister("NeighbourSearch", HBSPH_CLASSID, &HBSPH_EVENT_NEIGHBOURS));
  PetscCall(PetscLogEventRegister("EOSWallPressure", HBSPH_CLASSID, &HBSPH_EVENT_EOS_WALL));
  PetscCall(PetscLogEventRegister("DensityGradient", HBSPH_CLASSID, &HBSPH_EVENT_DENSITY_GRADIENT));
  PetscCall(PetscLogEventRegister("Continuity", HBSPH_CLASSID, &HBSPH_EVENT_CONTINUITY));
  PetscCall(PetscLogEventRegister("PressureForce", HBSPH_CLASSID, &HBSPH_EVENT_PRESSURE));
  PetscCall(PetscLogEventRegister("ShearRateMuEff", HBSPH_CLASSID, &HBSPH_EVENT_RHEOLOGY));
  PetscCall(PetscLogEventRegister("Shifting", HBSPH_CLASSID, &HBSPH_EVENT_SHIFT));
  PetscCall(PetscLogEventRegister("FreeSurface", HBSPH_CLASSID, &HBSPH_EVENT_FREE_SURFACE));
  PetscCall(PetscLogEventRegister("OperatorGeometry", HBSPH_CLASSID, &HBSPH_EVENT_OPERATOR_GEOMETRY));
  PetscCall(PetscLogEventRegister("ViscExplicit", HBSPH_CLASSID, &HBSPH_EVENT_VISC_EXPLICIT));
  PetscCall(PetscLogEventRegister("ViscResidual", HBSPH_CLASSID, &HBSPH_EVENT_VISC_RESIDUAL));
  PetscCall(PetscLogEventRegister("ViscMatrix", HBSPH_CLASSID, &HBSPH_EVENT_VISC_MATRIX));
  PetscCall(PetscLogEventRegister("ViscSolve", HBSPH_CLASSID, &HBSPH_EVENT_VISC_SOLVE));
  PetscCall(PetscLogEventRegister("ViscPCSetUp", HBSPH_CLASSID, &HBSPH_EVENT_VISC_PCSETUP));
  PetscCall(PetscLogEventRegister("Output", HBSPH_CLASSID, &HBSPH_EVENT_OUTPUT));
  PetscCall(PetscLogEventRegister("Report", HBSPH_CLASSID, &HBSPH_EVENT_REPORT));
  PetscCall(PetscLogStageRegister("Setup", &HBSPH_STAGE_SETUP));
  PetscCall(PetscLogStageRegister("TimeLoop", &HBSPH_STAGE_TIMELOOP));
  PetscCall(PetscLogStageRegister("IO", &HBSPH_STAGE_IO));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCPUTime(PetscLogDouble *t)
{
  struct rusage r;

  PetscFunctionBeginUser;
  PetscCheck(getrusage(RUSAGE_SELF, &r) == 0, PETSC_COMM_SELF, PETSC_ERR_SYS, "getrusage failed");
  *t = (PetscLogDouble)r.ru_utime.tv_sec + 1e-6 * (PetscLogDouble)r.ru_utime.tv_usec + (PetscLogDouble)r.ru_stime.tv_sec + 1e-6 * (PetscLogDouble)r.ru_stime.tv_usec;
  PetscFunctionReturn(0);
}
