/* Checkpoint and restart in HDF5, and clean stops on SIGTERM / SIGINT.

   checkpoint_%08d.h5 (the step) holds, through PETSc's HDF5 viewer:
     /particles  N x record   every owned particle's migrating fields (HbsphParticlesPack), in rank order
     /xref       N x dim      each one's position at the last neighbour-list build (the Verlet reference)
     /counts     ranks        particles per rank, so a restart on as many ranks reads back the same layout
     /owner      cells        the cell -> rank map in cell-id order, so ownership (and summation order) is
                              unchanged (written and read in blocks by all ranks: src/cellmap.c)
     attributes on /particles: "format" (CHECKPOINT_FORMAT), time-stepping, steady-criterion, energy-balance,
     counter and decomposition state, and what must match on restart (scene, rheology, viscous operators and
     the continuity under shifting, background pressure, dim, dx, box, rho0, cells).
   Written as name.tmp and renamed when complete: a run killed mid-write leaves the earlier checkpoints
   intact and readable, and earlier checkpoints are never overwritten (one file per step).

   Bitwise restart: writing a checkpoint changes nothing in the run, and a restart on the same number of
   ranks rebuilds the decomposition, halo and neighbour lists from the positions of the last build (/xref)
   with the same cell map, so it holds the same particles in the same order, the same ghosts and the same
   pair lists as the uninterrupted run at that step; then the positions of the step are put back. The
   continued run is then the uninterrupted one, step for step (ctest restart_*). On another number of
   ranks the particles are repartitioned from their positions, and only round-off differs.

   A restart file is checked on rank 0 before PETSc reads it (HbsphCheckpointCheck): not readable, not
   HDF5, not an hbsph checkpoint, another format version, or another scene, rheology, viscous operators,
   background pressure, dimension, spacing, box, density or cell grid is refused with a sentence that says which, on every rank. */
#include <hbsph/hbsph.h>
#include <petscviewerhdf5.h>
#include <errno.h>
#include <signal.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The viscous operators of a run as one string (the checkpoint's "operators" attribute): a restart must
   continue with the same ones, whatever the scene's default (-operators). */
static PetscErrorCode OperatorsOf(HbsphSim sim, char *s, size_t len)
{
  /* -shear_rate_norm only when not the default, so that the checkpoints written before the option continue;
     -shift_continuity with shifting on */
  const char *norm = sim->shear_norm == HBSPH_SHEAR_NORM_GRADIENT ? " -shear_rate_norm gradient" : "";
  char        shift[64] = "";

  PetscFunctionBeginUser;
  if (sim->terms.shifting) PetscCall(PetscSNPrintf(shift, sizeof(shift), " -shift_continuity %s", HbsphShiftContinuities[sim->shift_continuity]));
  PetscCall(PetscSNPrintf(s, len, "-shear_gradient %s -shear_rate %s -visc_operator %s -wall_velocity %s%s%s", HbsphShearGradients[sim->shear_gradient], HbsphShearRateKinds[sim->shear_rate], HbsphViscOperators[sim->visc_op], HbsphWallVelocities[sim->wall_vel], norm, shift));
  PetscFunctionReturn(0);
}

/* 3: the steady windows; 4: the kinetic-energy peak of -ke_stop (issue 12); 5: the viscous solver's
   preconditioner set-ups (the hierarchy's and the latest, issue 13); 6: the viscous operators and the
   background pressure (their defaults depend on the scene since issue 14); 7: the energy balance of the
   scenes driven by gravity, and -shift_continuity among the operators */
#define CHECKPOINT_FORMAT "hbsph checkpoint 7"

/* Read by HbsphCheckpointRead, used by HbsphCheckpointPrimeSolver once the solver exists; the arrays are
   this module's. */
static HbsphViscousSolverState pending;
static PetscBool               pending_read;

static PetscErrorCode FreeSetup(HbsphViscousSetup *rec)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree4(rec->x, rec->u, rec->rho, rec->vol));
  rec->have = PETSC_FALSE;
  PetscFunctionReturn(0);
}

static volatile sig_atomic_t pending_signal = 0;

static void OnSignal(int sig)
{
  pending_signal = sig;
}

/* After PetscInitialize (which installs PETSc's own handler): SIGTERM and SIGINT only set a flag that the
   time loop reads once per step, on all ranks together. */
PetscErrorCode HbsphSignalsInstall(void)
{
  struct sigaction sa;

  PetscFunctionBeginUser;
  memset(&sa, 0, sizeof(sa));
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  PetscCheck(sigaction(SIGTERM, &sa, NULL) == 0 && sigaction(SIGINT, &sa, NULL) == 0, PETSC_COMM_SELF, PETSC_ERR_SYS, "Cannot install signal handlers: %s", strerror(errno));
  PetscFunctionReturn(0);
}

int HbsphSignalPending(void)
{
  return (int)pending_signal;
}

typedef struct {
  const char *name;
  PetscReal  *value;
} RealState;

/* The scalar state a restarted run needs, as reals (counters stay exact below 2^53). */
static PetscInt StateTable(HbsphSim sim, RealState *t, PetscReal *counters)
{
  PetscInt n = 0;
  t[n++]     = (RealState){"t", &sim->t};
  t[n++]     = (RealState){"dt_prev", &sim->dt_prev};
  t[n++]     = (RealState){"dt_scale", &sim->dt_scale};
  t[n++]     = (RealState){"umax", &sim->umax};
  t[n++]     = (RealState){"amax", &sim->amax};
  t[n++]     = (RealState){"mumax", &sim->mumax};
  t[n++]     = (RealState){"rate", &sim->rate};
  t[n++]     = (RealState){"t_steady_last", &sim->t_steady_last};
  t[n++]     = (RealState){"E_steady_last", &sim->E_steady_last};
  t[n++]     = (RealState){"E_window_sum", &sim->E_window_sum};
  t[n++]     = (RealState){"n_window", &sim->n_window};
  t[n++]     = (RealState){"t_window_start", &sim->t_window_start};
  t[n++]     = (RealState){"t_steady", &sim->t_steady};
  t[n++]     = (RealState){"ke_peak", &sim->ke_peak};
  t[n++]     = (RealState){"energy_work", &sim->energy_work};
  t[n++]     = (RealState){"energy_shift_work", &sim->energy_shift_work};
  t[n++]     = (RealState){"energy_ke0", &sim->energy_ke0};
  t[n++]     = (RealState){"energy_elastic0", &sim->energy_elastic0};
  t[n++]     = (RealState){"energy_excess_max", &sim->energy_excess_max};
  t[n++]     = (RealState){"energy_work_max", &sim->energy_work_max};
  t[n++]     = (RealState){"step", &counters[0]};
  t[n++]     = (RealState){"steady_hits", &counters[1]};
  t[n++]     = (RealState){"snapshots_written", &counters[2]};
  t[n++]     = (RealState){"snes_its", &counters[3]};
  t[n++]     = (RealState){"ksp_its", &counters[4]};
  t[n++]     = (RealState){"solves", &counters[5]};
  return n;
}

static PetscErrorCode OpenViewer(HbsphSim sim, const char file[], PetscFileMode mode, PetscViewer *viewer)
{
  PetscFunctionBeginUser;
  PetscCall(PetscViewerHDF5Open(sim->comm, file, mode, viewer));
  PetscCall(PetscViewerHDF5SetDefaultTimestepping(*viewer, PETSC_FALSE));
  PetscCall(PetscViewerHDF5SetBaseDimension2(*viewer, PETSC_FALSE));
  PetscCall(PetscViewerHDF5SetSPOutput(*viewer, PETSC_FALSE));
  PetscFunctionReturn(0);
}

/* What a restart must match, written as attributes of /particles and compared by HbsphCheckpointCheck. */
typedef struct {
  PetscReal ranks, dim, record, dx, rho0, ncells, lo[HBSPH_MAX_DIM], hi[HBSPH_MAX_DIM];
} Layout;

static void LayoutOf(HbsphSim sim, Layout *L)
{
  PetscInt rec;
  (void)HbsphParticlesRecordSize(sim->P, &rec);
  L->ranks  = (PetscReal)sim->size;
  L->dim    = (PetscReal)sim->dim;
  L->record = (PetscReal)rec;
  L->dx     = sim->dx;
  L->rho0   = sim->eos.rho0;
  L->ncells = (PetscReal)sim->D->ncells;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    L->lo[k] = k < sim->dim ? sim->scene.lo[k] : 0.0;
    L->hi[k] = k < sim->dim ? sim->scene.hi[k] : 0.0;
  }
}

static const char *const layout_names[] = {"ranks", "dim", "record", "dx", "rho0", "cells", "lo0", "lo1", "lo2", "hi0", "hi1", "hi2"};

static PetscReal *LayoutEntry(Layout *L, PetscInt k)
{
  PetscReal *v[] = {&L->ranks, &L->dim, &L->record, &L->dx, &L->rho0, &L->ncells, &L->lo[0], &L->lo[1], &L->lo[2], &L->hi[0], &L->hi[1], &L->hi[2]};
  return v[k];
}
#define LAYOUT_ENTRIES 12

/* A field of `bs` reals per owned particle as the dataset /name, in rank order. Collective. */
static PetscErrorCode WriteOwned(HbsphSim sim, PetscViewer viewer, const char name[], PetscInt bs, PetscInt n, const PetscReal *a);
static PetscErrorCode ReadOwned(HbsphSim sim, PetscViewer viewer, const char name[], PetscInt bs, PetscInt n, PetscReal *a);

static const char *const setup_names[] = {"first", "last"};
static const char *const setup_attrs[] = {"dt", "gamma0", "m", "exact"};
static const char *const setup_sets[]  = {"x", "u", "rho", "vol"};
static const char *const solver_flags[] = {"solver_pc_step", "solver_pc_valid", "solver_pc_weak", "solver_sor", "solver_sor_retried", "solver_preset", "solver_jacobian"};
#define SETUP_ATTRS  4
#define SETUP_SETS   4
#define SOLVER_FLAGS 7

/* A set-up's datasets: per owned particle bs[j] reals of arrays a[j] (setup_sets). */
static void SetupSets(PetscInt dim, HbsphViscousSetup *r, PetscInt bs[], PetscReal *a[])
{
  bs[0] = bs[1] = dim;
  bs[2] = bs[3] = 1;
  a[0]          = r->x;
  a[1]          = r->u;
  a[2]          = r->rho;
  a[3]          = r->vol;
}

/* The viscous solver's state (HbsphViscousSolverState): per set-up s (first, last) the attributes
   solver_<s> (1 if recorded) and solver_<s>_<a> for a in setup_attrs, and the datasets /solver_<s>_<d> for d
   in setup_sets (owned particles); the attributes solver_flags. Collective. */
static PetscErrorCode WriteSolverState(HbsphSim sim, PetscViewer viewer)
{
  HbsphViscousSolverState st;
  HbsphViscousSetup      *rec[2];
  char                    name[64];
  PetscReal               flags[SOLVER_FLAGS];

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(&st, sizeof st));
  if (sim->vs) PetscCall(HbsphViscousSolverGetState(sim->vs, &st));
  rec[0] = &st.first;
  rec[1] = &st.last;
  for (PetscInt k = 0; k < 2; k++) {
    const PetscReal have = rec[k]->have ? 1.0 : 0.0, v[SETUP_ATTRS] = {rec[k]->dt, rec[k]->gamma0, rec[k]->m, rec[k]->exact ? 1.0 : 0.0};
    PetscInt        bs[SETUP_SETS];
    PetscReal      *a[SETUP_SETS];
    PetscCall(PetscSNPrintf(name, sizeof name, "solver_%s", setup_names[k]));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", name, PETSC_REAL, &have));
    if (!rec[k]->have) continue;
    for (PetscInt j = 0; j < SETUP_ATTRS; j++) {
      PetscCall(PetscSNPrintf(name, sizeof name, "solver_%s_%s", setup_names[k], setup_attrs[j]));
      PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", name, PETSC_REAL, &v[j]));
    }
    SetupSets(sim->dim, rec[k], bs, a);
    for (PetscInt j = 0; j < SETUP_SETS; j++) {
      PetscCall(PetscSNPrintf(name, sizeof name, "solver_%s_%s", setup_names[k], setup_sets[j]));
      PetscCall(WriteOwned(sim, viewer, name, bs[j], rec[k]->n, a[j]));
    }
  }
  flags[0] = (PetscReal)st.pc_step;
  flags[1] = st.pc_valid ? 1.0 : 0.0;
  flags[2] = st.pc_weak ? 1.0 : 0.0;
  flags[3] = st.sor_smoother ? 1.0 : 0.0;
  flags[4] = st.sor_retried ? 1.0 : 0.0;
  flags[5] = (PetscReal)st.preset;
  flags[6] = (PetscReal)st.jacobian;
  for (PetscInt j = 0; j < SOLVER_FLAGS; j++) PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", solver_flags[j], PETSC_REAL, &flags[j]));
  PetscFunctionReturn(0);
}

/* The solver's state into `pending`: the set-ups only on as many ranks (same: the same layout, n owned
   particles here), the flags always. Collective. */
static PetscErrorCode ReadSolverState(HbsphSim sim, PetscViewer viewer, PetscBool same, PetscInt n)
{
  HbsphViscousSetup *rec[2] = {&pending.first, &pending.last};
  char               name[64];
  PetscReal          flags[SOLVER_FLAGS];

  PetscFunctionBeginUser;
  for (PetscInt j = 0; j < SOLVER_FLAGS; j++) PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", solver_flags[j], PETSC_REAL, NULL, &flags[j]));
  pending.pc_step      = (PetscInt)flags[0];
  pending.pc_valid     = (PetscBool)(flags[1] != 0.0);
  pending.pc_weak      = (PetscBool)(flags[2] != 0.0);
  pending.sor_smoother = (PetscBool)(flags[3] != 0.0);
  pending.sor_retried  = (PetscBool)(flags[4] != 0.0);
  pending.preset       = (PetscInt)flags[5];
  pending.jacobian     = (PetscInt)flags[6];
  for (PetscInt k = 0; k < 2; k++) {
    PetscReal have = 0.0, exact = 0.0, *v[SETUP_ATTRS] = {&rec[k]->dt, &rec[k]->gamma0, &rec[k]->m, &exact}, *a[SETUP_SETS];
    PetscInt  bs[SETUP_SETS];
    PetscCall(FreeSetup(rec[k]));
    PetscCall(PetscSNPrintf(name, sizeof name, "solver_%s", setup_names[k]));
    PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", name, PETSC_REAL, NULL, &have));
    if (!same || have == 0.0) continue;
    for (PetscInt j = 0; j < SETUP_ATTRS; j++) {
      PetscCall(PetscSNPrintf(name, sizeof name, "solver_%s_%s", setup_names[k], setup_attrs[j]));
      PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", name, PETSC_REAL, NULL, v[j]));
    }
    rec[k]->exact = (PetscBool)(exact != 0.0);
    rec[k]->n     = n;
    PetscCall(PetscMalloc4(n * sim->dim + 1, &rec[k]->x, n * sim->dim + 1, &rec[k]->u, n + 1, &rec[k]->rho, n + 1, &rec[k]->vol));
    SetupSets(sim->dim, rec[k], bs, a);
    for (PetscInt j = 0; j < SETUP_SETS; j++) {
      PetscCall(PetscSNPrintf(name, sizeof name, "solver_%s_%s", setup_names[k], setup_sets[j]));
      PetscCall(ReadOwned(sim, viewer, name, bs[j], n, a[j]));
    }
    rec[k]->have = PETSC_TRUE;
  }
  pending_read = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* A field of `bs` reals per owned particle as the dataset /name, in rank order. Collective. */
static PetscErrorCode WriteOwned(HbsphSim sim, PetscViewer viewer, const char name[], PetscInt bs, PetscInt n, const PetscReal *a)
{
  Vec v;

  PetscFunctionBeginUser;
  PetscCall(VecCreateMPIWithArray(sim->comm, bs, n * bs, PETSC_DECIDE, a, &v));
  PetscCall(PetscObjectSetName((PetscObject)v, name));
  PetscCall(VecView(v, viewer));
  PetscCall(VecDestroy(&v));
  PetscFunctionReturn(0);
}

/* The dataset /name of `bs` reals per owned particle, n of them here (the writer's layout). Collective. */
static PetscErrorCode ReadOwned(HbsphSim sim, PetscViewer viewer, const char name[], PetscInt bs, PetscInt n, PetscReal *a)
{
  const PetscScalar *v;
  Vec                x;

  PetscFunctionBeginUser;
  PetscCall(VecCreate(sim->comm, &x));
  PetscCall(VecSetBlockSize(x, bs));
  PetscCall(VecSetSizes(x, n * bs, PETSC_DETERMINE));
  PetscCall(VecSetFromOptions(x));
  PetscCall(PetscObjectSetName((PetscObject)x, name));
  PetscCall(VecLoad(x, viewer));
  PetscCall(VecGetArrayRead(x, &v));
  PetscCall(PetscArraycpy(a, v, n * bs));
  PetscCall(VecRestoreArrayRead(x, &v));
  PetscCall(VecDestroy(&x));
  PetscFunctionReturn(0);
}

/* The cell -> rank map as /owner, in cell-id order, each rank writing its block of the map's directory
   (src/cellmap.c). Collective. The decomposition's format lives here and in ReadOwnerMap only. */
static PetscErrorCode WriteOwnerMap(HbsphSim sim, PetscViewer viewer)
{
  Vec v;

  PetscFunctionBeginUser;
  PetscCall(HbsphCellMapGetOwnerVec(sim->D, &v));
  PetscCall(PetscObjectSetName((PetscObject)v, "owner"));
  PetscCall(VecView(v, viewer));
  PetscCall(VecDestroy(&v));
  PetscFunctionReturn(0);
}

/* The cell -> rank map of a checkpoint written on as many ranks, read in blocks by every rank. Collective. */
static PetscErrorCode ReadOwnerMap(HbsphSim sim, PetscViewer viewer)
{
  Vec v;

  PetscFunctionBeginUser;
  PetscCall(VecCreate(sim->comm, &v));
  PetscCall(VecSetSizes(v, PETSC_DECIDE, sim->D->ncells));
  PetscCall(VecSetFromOptions(v));
  PetscCall(PetscObjectSetName((PetscObject)v, "owner"));
  PetscCall(VecLoad(v, viewer));
  PetscCall(HbsphCellMapSetFromOwnerVec(sim->D, v));
  PetscCall(VecDestroy(&v));
  sim->D->partitioned = PETSC_TRUE;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCheckpointWrite(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  PetscInt        rec, ns;
  PetscReal      *buf, counters[6], decomp[3];
  RealState       st[32];
  Layout          L;
  PetscViewer     viewer;
  char            path[PETSC_MAX_PATH_LEN], tmp[PETSC_MAX_PATH_LEN];
  int             err = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_OUTPUT, 0, 0, 0, 0));
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/checkpoint_%08" PetscInt_FMT ".h5", sim->output_dir, sim->step));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp", path));
  PetscCall(HbsphParticlesRecordSize(P, &rec));
  PetscCall(PetscMalloc1(P->n_owned * rec + 1, &buf));
  for (PetscInt i = 0; i < P->n_owned; i++) PetscCall(HbsphParticlesPack(P, i, &buf[i * rec]));
  PetscCall(OpenViewer(sim, tmp, FILE_MODE_WRITE, &viewer));
  PetscCall(WriteOwned(sim, viewer, "particles", rec, P->n_owned, buf));
  PetscCall(WriteOwned(sim, viewer, "xref", sim->dim, P->n_owned, P->xref));
  {
    PetscReal n = (PetscReal)P->n_owned;
    PetscCall(WriteOwned(sim, viewer, "counts", 1, 1, &n));
  }
  PetscCall(WriteOwnerMap(sim, viewer));
  PetscCall(WriteSolverState(sim, viewer));
  counters[0] = (PetscReal)sim->step;
  counters[1] = (PetscReal)sim->steady_hits;
  counters[2] = (PetscReal)sim->snapshots_written;
  counters[3] = (PetscReal)sim->snes_its;
  counters[4] = (PetscReal)sim->ksp_its;
  counters[5] = (PetscReal)sim->solves;
  ns          = StateTable(sim, st, counters);
  for (PetscInt k = 0; k < ns; k++) PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", st[k].name, PETSC_REAL, st[k].value));
  /* the decomposition's state: the repartition rule compares against the imbalance of the last partition */
  decomp[0] = sim->D->partition_imbalance;
  decomp[1] = (PetscReal)sim->D->n_rebuilds;
  decomp[2] = (PetscReal)sim->D->n_partitions;
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "partition_imbalance", PETSC_REAL, &decomp[0]));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "rebuilds", PETSC_REAL, &decomp[1]));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "repartitions", PETSC_REAL, &decomp[2]));
  LayoutOf(sim, &L);
  for (PetscInt k = 0; k < LAYOUT_ENTRIES; k++) PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", layout_names[k], PETSC_REAL, LayoutEntry(&L, k)));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "format", PETSC_STRING, CHECKPOINT_FORMAT));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "scene", PETSC_STRING, sim->scene.name));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "rheology", PETSC_STRING, sim->rheology_name));
  {
    char ops[256];
    PetscCall(OperatorsOf(sim, ops, sizeof(ops)));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "operators", PETSC_STRING, ops));
    PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/particles", "p_background", PETSC_REAL, &sim->eos.p_background));
  }
  PetscCall(PetscViewerDestroy(&viewer));
  PetscCall(PetscFree(buf));
  PetscCallMPI(MPI_Barrier(sim->comm));
  if (sim->rank == 0 && rename(tmp, path)) err = errno;
  PetscCallMPI(MPI_Bcast(&err, 1, MPI_INT, 0, sim->comm));
  PetscCheck(!err, sim->comm, PETSC_ERR_FILE_WRITE, "Cannot rename %s to %s: %s", tmp, path, strerror(err));
  PetscCall(PetscStrncpy(sim->last_checkpoint, path, sizeof(sim->last_checkpoint)));
  sim->checkpoint_step = sim->step;
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_OUTPUT, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* Rank 0, HDF5 directly (its own error printing off): a real or string attribute of /particles. */
static PetscBool AttrReal(hid_t f, const char name[], PetscReal *v)
{
  double    x = 0;
  PetscBool ok;
  hid_t     a = H5Aopen_by_name(f, "/particles", name, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return PETSC_FALSE;
  ok = (PetscBool)(H5Aread(a, H5T_NATIVE_DOUBLE, &x) >= 0);
  H5Aclose(a);
  *v = (PetscReal)x;
  return ok;
}

static PetscBool AttrString(hid_t f, const char name[], char *s, size_t len)
{
  PetscBool ok = PETSC_FALSE;
  hid_t     a  = H5Aopen_by_name(f, "/particles", name, H5P_DEFAULT, H5P_DEFAULT), t, m;
  s[0]         = 0;
  if (a < 0) return PETSC_FALSE;
  t = H5Aget_type(a);
  if (t >= 0 && H5Tget_class(t) == H5T_STRING && !H5Tis_variable_str(t) && H5Tget_size(t) < len) {
    m = H5Tcopy(H5T_C_S1);
    H5Tset_size(m, H5Tget_size(t));
    ok = (PetscBool)(H5Aread(a, m, s) >= 0);
    s[H5Tget_size(t)] = 0;
    H5Tclose(m);
  }
  if (t >= 0) H5Tclose(t);
  H5Aclose(a);
  return ok;
}

static PetscBool HasDataset(hid_t f, const char name[])
{
  return (PetscBool)(H5Lexists(f, name, H5P_DEFAULT) > 0);
}

/* Rank 0: why file cannot restart this run (why[0] = 0 if it can). */
static PetscErrorCode CheckOnRank0(HbsphSim sim, const char file[], char why[], size_t len)
{
  struct stat st;
  H5E_auto2_t func;
  void       *data;
  hid_t       f;
  htri_t      is;
  char        format[64], scene[128], rheology[128], ops[256], myops[256];
  PetscReal   pb = 0.0;
  Layout      mine, theirs;

  PetscFunctionBeginUser;
  why[0] = 0;
  if (stat(file, &st)) {
    PetscCall(PetscSNPrintf(why, len, "cannot be read (%s)", strerror(errno)));
    PetscFunctionReturn(0);
  }
  if (S_ISDIR(st.st_mode)) {
    PetscCall(PetscSNPrintf(why, len, "is a directory, not a checkpoint file (checkpoint_<step>.h5)"));
    PetscFunctionReturn(0);
  }
  if (access(file, R_OK)) {
    PetscCall(PetscSNPrintf(why, len, "cannot be read (%s)", strerror(errno)));
    PetscFunctionReturn(0);
  }
  H5Eget_auto2(H5E_DEFAULT, &func, &data);
  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
  is = H5Fis_hdf5(file);
  if (is <= 0) PetscCall(PetscSNPrintf(why, len, "is not an hbsph checkpoint: not an HDF5 file"));
  else if ((f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT)) < 0) PetscCall(PetscSNPrintf(why, len, "is not an hbsph checkpoint: HDF5 cannot open it"));
  else {
    LayoutOf(sim, &mine);
    if (!HasDataset(f, "/particles") || !AttrString(f, "format", format, sizeof(format))) {
      /* a snapshot (snap_*.h5) or an older checkpoint has no format attribute */
      if (HasDataset(f, "/position")) PetscCall(PetscSNPrintf(why, len, "is an hbsph snapshot, not a checkpoint: restart from a checkpoint_<step>.h5 (-checkpoint_interval)"));
      else if (HasDataset(f, "/particles")) PetscCall(PetscSNPrintf(why, len, "is a checkpoint of an older hbsph (no format attribute; this hbsph reads \"%s\")", CHECKPOINT_FORMAT));
      else PetscCall(PetscSNPrintf(why, len, "is not an hbsph checkpoint: an HDF5 file without /particles"));
    } else if (strcmp(format, CHECKPOINT_FORMAT)) PetscCall(PetscSNPrintf(why, len, "is a checkpoint of format \"%s\": this hbsph reads \"%s\"", format, CHECKPOINT_FORMAT));
    else if (!HasDataset(f, "/xref") || !HasDataset(f, "/counts") || !HasDataset(f, "/owner")) PetscCall(PetscSNPrintf(why, len, "is an incomplete checkpoint (/xref, /counts or /owner missing)"));
    else {
      PetscBool ok = PETSC_TRUE;
      for (PetscInt k = 0; k < LAYOUT_ENTRIES; k++) ok = (PetscBool)(ok && AttrReal(f, layout_names[k], LayoutEntry(&theirs, k)));
      ok = (PetscBool)(ok && AttrString(f, "scene", scene, sizeof(scene)) && AttrString(f, "rheology", rheology, sizeof(rheology)));
      ok = (PetscBool)(ok && AttrString(f, "operators", ops, sizeof(ops)) && AttrReal(f, "p_background", &pb));
      PetscCall(OperatorsOf(sim, myops, sizeof(myops)));
      if (!ok) PetscCall(PetscSNPrintf(why, len, "is a damaged checkpoint (attributes of /particles missing)"));
      else if (strcmp(scene, sim->scene.name)) PetscCall(PetscSNPrintf(why, len, "is a checkpoint of scene %s: this run is scene %s (-scene)", scene, sim->scene.name));
      else if ((PetscInt)theirs.dim != sim->dim) PetscCall(PetscSNPrintf(why, len, "is a checkpoint of a %dD run: this run is %" PetscInt_FMT "D (-dim)", (int)theirs.dim, sim->dim));
      else if (theirs.record != mine.record) PetscCall(PetscSNPrintf(why, len, "holds %d reals per particle: this hbsph keeps %d (a checkpoint of another hbsph)", (int)theirs.record, (int)mine.record));
      else if (strcmp(rheology, sim->rheology_name)) PetscCall(PetscSNPrintf(why, len, "is a checkpoint of a %s run: this run is %s (-rheology)", rheology, sim->rheology_name));
      else if (strcmp(ops, myops)) PetscCall(PetscSNPrintf(why, len, "was written with the viscous operators %s: this run has %s (give the same -operators or the options that differ)", ops, myops));
      else if (PetscAbsReal(pb - sim->eos.p_background) > 1e-12 * PetscMax(PetscAbsReal(pb), 1.0)) PetscCall(PetscSNPrintf(why, len, "was written with -p_background %g: this run has %g", (double)pb, (double)sim->eos.p_background));
      else if (PetscAbsReal(theirs.dx - mine.dx) > 1e-12 * mine.dx) PetscCall(PetscSNPrintf(why, len, "was written with dx = %g: this run has dx = %g (give the same resolution options, e.g. -ny)", (double)theirs.dx, (double)mine.dx));
      else if (PetscAbsReal(theirs.rho0 - mine.rho0) > 1e-12 * mine.rho0) PetscCall(PetscSNPrintf(why, len, "was written with -rho0 %g: this run has %g (the particles' masses are rho0 dx^d)", (double)theirs.rho0, (double)mine.rho0));
      else {
        for (PetscInt k = 0; k < sim->dim && !why[0]; k++)
          if (PetscAbsReal(theirs.lo[k] - mine.lo[k]) > 1e-9 * mine.dx || PetscAbsReal(theirs.hi[k] - mine.hi[k]) > 1e-9 * mine.dx)
            PetscCall(PetscSNPrintf(why, len, "was written for the box [%g, %g] along axis %" PetscInt_FMT ": this run's is [%g, %g] (give the same scene options, e.g. -lx, -height, -wall_layers)", (double)theirs.lo[k], (double)theirs.hi[k], k, (double)mine.lo[k], (double)mine.hi[k]));
        if (!why[0] && (PetscMPIInt)theirs.ranks == sim->size && theirs.ncells != mine.ncells)
          PetscCall(PetscSNPrintf(why, len, "was written with %d cells of the interaction reach: this run has %d (give the same -skin)", (int)theirs.ncells, (int)mine.ncells));
      }
    }
    H5Fclose(f);
  }
  H5Eset_auto2(H5E_DEFAULT, func, data);
  PetscFunctionReturn(0);
}

/* Refuse a file that cannot restart this run, on every rank, with the reason found on rank 0. */
static PetscErrorCode HbsphCheckpointCheck(HbsphSim sim, const char file[])
{
  char why[1024] = "";

  PetscFunctionBeginUser;
  PetscCheck(file[0], sim->comm, PETSC_ERR_USER_INPUT, "-restart: needs a checkpoint file (checkpoint_<step>.h5 of an earlier run)");
  if (sim->rank == 0) PetscCall(CheckOnRank0(sim, file, why, sizeof(why)));
  PetscCallMPI(MPI_Bcast(why, (PetscMPIInt)sizeof(why), MPI_CHAR, 0, sim->comm));
  PetscCheck(!why[0], sim->comm, PETSC_ERR_USER_INPUT, "-restart %s: %s", file, why);
  PetscFunctionReturn(0);
}

/* Replace the (empty) particle store and the state by a checkpoint's, and build the decomposition, halo
   and neighbour lists as the writing run had them (see the top of this file). Collective. */
PetscErrorCode HbsphCheckpointRead(HbsphSim sim, const char file[])
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = sim->dim;
  PetscInt        rec, ns, nloc, n = 0;
  PetscReal       counters[6] = {0}, ranks, decomp[3] = {0, 0, 0}, *xnow = NULL, *gidnow = NULL;
  RealState       st[32];
  Vec             v;
  PetscViewer     viewer;
  PetscBool       same;

  PetscFunctionBeginUser;
  PetscCall(HbsphCheckpointCheck(sim, file));
  PetscCall(OpenViewer(sim, file, FILE_MODE_READ, &viewer));
  PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", "ranks", PETSC_REAL, NULL, &ranks));
  PetscCall(HbsphParticlesRecordSize(P, &rec));
  same = (PetscBool)((PetscMPIInt)ranks == sim->size);

  /* Same number of ranks: the same particles on the same ranks, in the same order; else an even split
     that migration then sorts out. */
  if (same) {
    PetscReal cnt;
    PetscCall(VecCreate(sim->comm, &v));
    PetscCall(VecSetSizes(v, 1, PETSC_DETERMINE));
    PetscCall(VecSetFromOptions(v));
    PetscCall(PetscObjectSetName((PetscObject)v, "counts"));
    PetscCall(VecLoad(v, viewer));
    PetscCall(VecGetValues(v, 1, &sim->rank, &cnt));
    nloc = (PetscInt)cnt;
    PetscCall(VecDestroy(&v));
  } else nloc = PETSC_DECIDE;
  PetscCall(VecCreate(sim->comm, &v));
  PetscCall(VecSetBlockSize(v, rec));
  PetscCall(VecSetSizes(v, nloc == PETSC_DECIDE ? PETSC_DECIDE : nloc * rec, PETSC_DETERMINE));
  PetscCall(VecSetFromOptions(v));
  PetscCall(PetscObjectSetName((PetscObject)v, "particles"));
  PetscCall(VecLoad(v, viewer));
  {
    const PetscScalar *a;
    PetscInt           m;
    PetscCall(VecGetLocalSize(v, &m));
    n          = m / rec;
    P->n_owned = P->n_ghost = 0;
    PetscCall(HbsphParticlesReserve(P, n + 1));
    PetscCall(VecGetArrayRead(v, &a));
    for (PetscInt i = 0; i < n; i++) PetscCall(HbsphParticlesUnpack(P, i, &a[i * rec]));
    PetscCall(VecRestoreArrayRead(v, &a));
    P->n_owned = n;
  }
  PetscCall(VecDestroy(&v));
  if (same) {
    /* build from the positions of the last build: x <- xref, the step's positions kept by identity */
    PetscCall(PetscMalloc2(n * d + 1, &xnow, n + 1, &gidnow));
    PetscCall(PetscArraycpy(xnow, P->x, n * d));
    PetscCall(PetscArraycpy(gidnow, P->gid, n));
    PetscCall(ReadOwned(sim, viewer, "xref", d, n, P->x));
    PetscCall(ReadOwnerMap(sim, viewer));
    PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", "partition_imbalance", PETSC_REAL, NULL, &decomp[0]));
    PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", "rebuilds", PETSC_REAL, NULL, &decomp[1]));
    PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", "repartitions", PETSC_REAL, NULL, &decomp[2]));
    sim->D->partition_imbalance = decomp[0];
  }
  PetscCall(ReadSolverState(sim, viewer, same, n));
  ns = StateTable(sim, st, counters);
  for (PetscInt k = 0; k < ns; k++) PetscCall(PetscViewerHDF5ReadAttribute(viewer, "/particles", st[k].name, PETSC_REAL, NULL, st[k].value));
  sim->step              = (PetscInt)counters[0];
  sim->steady_hits       = (PetscInt)counters[1];
  sim->snapshots_written = (PetscInt)counters[2];
  sim->snes_its          = (PetscInt64)counters[3];
  sim->ksp_its           = (PetscInt64)counters[4];
  sim->solves            = (PetscInt64)counters[5];
  sim->checkpoint_step   = sim->step;
  sim->averaging         = (PetscBool)(sim->t_steady >= 0.0 && sim->steady_average > 0.0); /* as CheckSteady set it */
  PetscCall(PetscViewerDestroy(&viewer));
  P->n_fluid = 0; /* the rebuild that follows sorts fluid first and counts */

  PetscCall(HbsphDomainRebuild(sim->D, P));
  PetscCall(HbsphNeighboursBuild(sim->N, P));
  if (same) {
    /* the step's positions back, matched by identity (the rebuild keeps a sorted layout in place, so this
       is the identity permutation unless the layout was not the writer's) */
    PetscInt *perm;
    PetscCheck(P->n_owned == n, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Restart rebuild moved particles between ranks (%" PetscInt_FMT " owned, %" PetscInt_FMT " read)", P->n_owned, n);
    PetscCall(PetscMalloc1(n + 1, &perm));
    for (PetscInt i = 0; i < n; i++) perm[i] = i;
    PetscCall(PetscSortRealWithPermutation(n, gidnow, perm));
    for (PetscInt i = 0; i < n; i++) {
      PetscInt lo = 0, hi = n - 1, hit = -1;
      while (lo <= hi) {
        const PetscInt mid = (lo + hi) / 2;
        const PetscReal g  = gidnow[perm[mid]];
        if (g == P->gid[i]) {
          hit = perm[mid];
          break;
        }
        if (g < P->gid[i]) lo = mid + 1;
        else hi = mid - 1;
      }
      PetscCheck(hit >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Restart: particle %g not found after the rebuild", (double)P->gid[i]);
      for (PetscInt k = 0; k < d; k++) P->x[i * d + k] = xnow[hit * d + k];
    }
    PetscCall(PetscFree(perm));
    PetscCall(PetscFree2(xnow, gidnow));
    PetscCall(HbsphHaloUpdatePositions(sim->D, P));
    sim->D->n_rebuilds   = (PetscInt)decomp[1];
    sim->D->n_partitions = (PetscInt)decomp[2];
  }
  PetscFunctionReturn(0);
}

/* After a restart, once the viscous solver exists: its state across steps as the writing run left it (its
   preconditioner set up again from the same states on as many ranks: HbsphViscousSolverSetState). */
PetscErrorCode HbsphCheckpointPrimeSolver(HbsphSim sim)
{
  PetscFunctionBeginUser;
  if (pending_read && sim->vs) PetscCall(HbsphViscousSolverSetState(sim->vs, &pending));
  PetscCall(FreeSetup(&pending.first));
  PetscCall(FreeSetup(&pending.last));
  pending_read = PETSC_FALSE;
  PetscFunctionReturn(0);
}
