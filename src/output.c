/* Snapshots: one HDF5 file per snapshot, written in parallel through PETSc's HDF5 viewer, and an XDMF
   index (snapshots.xmf, a temporal collection) that ParaView and VisIt open directly.

   Layout of snap_%06d.h5 (N = all owned particles of all ranks, fluid and wall, in rank order):
     /position   N x dim       /velocity   N x dim      /velocity3  N x 3 (2D only: velocity padded with 0)
     /density, /pressure, /shear_rate, /viscosity, /yielded, /kind, /gid   N
     /kind: 0 fluid, 1 no-slip wall, 2 free-slip wall (HbsphKind)
     /free_surface  N (scenes with a free surface: 0 interior, 1 within the kernel support of the surface, 2 on it)
     attributes on "/": time (real), step (int), dim (int)
   Every file is written as name.tmp and renamed once complete, so a run killed mid-write never leaves a
   truncated snapshot or index behind. The index gives 2D positions as XY and the velocity from velocity3,
   since XDMF vectors have three components; it leaves out snapshots without particles, which VTK's XDMF
   reader cannot load. */
#include <hbsph/hbsph.h>
#include <petscviewerhdf5.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#if defined(PETSC_USE_COMPLEX)
  #error "hbsph's output wraps PetscReal arrays in Vecs and needs a real PETSc build"
#endif

/* What the XDMF index needs of each snapshot. Kept on rank 0 so the index is rewritten without reopening
   every earlier file; entries missing from the cache (a restart) are read back from the files. */
typedef struct {
  PetscBool  present;
  PetscReal  t;
  PetscInt64 step, n;
} SnapshotInfo;

static struct {
  char          dir[PETSC_MAX_PATH_LEN];
  PetscInt      n, cap;
  SnapshotInfo *info;
  PetscBool     finalizer;
} history;

static PetscErrorCode HistoryDestroy(void)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree(history.info));
  history.n      = 0;
  history.cap    = 0;
  history.dir[0] = 0;
  PetscFunctionReturn(0);
}

/* mkdir -p, remembering the directories it made (so that a refusal can remove them again). *err is 0 or
   the errno of the failing step; made[0..*nmade) are the created paths, outermost first. */
static PetscErrorCode MakePath(const char path[], int *err, char made[][PETSC_MAX_PATH_LEN], int maxmade, int *nmade)
{
  char        buf[PETSC_MAX_PATH_LEN];
  struct stat st;

  PetscFunctionBeginUser;
  *err   = 0;
  *nmade = 0;
  PetscCall(PetscStrncpy(buf, path, sizeof(buf)));
  for (char *c = buf + 1;; c++) {
    const char save = *c;
    if (save != '/' && save != 0) continue;
    *c = 0;
    /* a failing mkdir of a component that is already a directory (EEXIST, or EACCES on some mounts) is fine */
    if (mkdir(buf, 0777)) {
      const int e = errno;
      if (!(stat(buf, &st) == 0 && S_ISDIR(st.st_mode))) {
        *err = e == EEXIST ? ENOTDIR : e;
        PetscFunctionReturn(0);
      }
    } else if (*nmade < maxmade) PetscCall(PetscStrncpy(made[(*nmade)++], buf, PETSC_MAX_PATH_LEN));
    *c = save;
    if (!save) break;
  }
  PetscFunctionReturn(0);
}

/* Create dir if missing and check a file can be created in it (and removed again); on failure, remove
   the directories this call made, so that a refused run leaves nothing behind. */
static PetscErrorCode OutputDirCheck(const char dir[], int *err)
{
  char probe[PETSC_MAX_PATH_LEN], made[64][PETSC_MAX_PATH_LEN];
  int  fd, nmade = 0;

  PetscFunctionBeginUser;
  PetscCall(MakePath(dir, err, made, 64, &nmade));
  if (!*err) {
    PetscCall(PetscSNPrintf(probe, sizeof(probe), "%s/.hbsph_write_test.%d", dir, (int)getpid()));
    fd = open(probe, O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) *err = errno;
    else if (close(fd) || unlink(probe)) *err = errno;
  }
  if (*err)
    for (int k = nmade - 1; k >= 0; k--) (void)rmdir(made[k]);
  PetscFunctionReturn(0);
}

/* The last check before the run: the output directory can be written and holds no earlier results; it is
   created here (and removed again if it cannot be used). */
PetscErrorCode HbsphOutputPrepare(HbsphSim sim)
{
  int    err = 0;
  size_t len;

  PetscFunctionBeginUser;
  PetscCheck(sim->output_dir[0], sim->comm, PETSC_ERR_USER_INPUT, "-output_dir must not be empty");
  PetscCall(PetscStrlen(sim->output_dir, &len));
  PetscCheck(len < PETSC_MAX_PATH_LEN - 64, sim->comm, PETSC_ERR_USER_INPUT, "-output_dir %.40s... is out of range: allowed up to %d characters (room for the file names in it)", sim->output_dir, PETSC_MAX_PATH_LEN - 65);
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_OUTPUT, 0, 0, 0, 0));
  {
    /* An earlier run's results are never overwritten unless the user asks. */
    const PetscBool overwrite = sim->output_overwrite;
    PetscBool       exists    = PETSC_FALSE;
    char            path[PETSC_MAX_PATH_LEN];
    if (sim->rank == 0) {
      const char *names[] = {"summary.json", "profile.csv", "snap_000000.h5"};
      for (size_t k = 0; k < sizeof(names) / sizeof(names[0]) && !exists; k++) {
        PetscCall(PetscSNPrintf(path, sizeof(path), "%s/%s", sim->output_dir, names[k]));
        exists = (PetscBool)(access(path, F_OK) == 0);
      }
    }
    PetscCallMPI(MPI_Bcast(&exists, 1, MPIU_BOOL, 0, sim->comm));
    PetscCheck(!exists || overwrite || sim->restarted, sim->comm, PETSC_ERR_USER_INPUT, "-output_dir %s already holds the results of an earlier run: choose another -output_dir, or pass -output_overwrite to replace them", sim->output_dir);
  }
  if (sim->rank == 0) PetscCall(OutputDirCheck(sim->output_dir, &err));
  PetscCallMPI(MPI_Bcast(&err, 1, MPI_INT, 0, sim->comm));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_OUTPUT, 0, 0, 0, 0));
  PetscCheck(!err, sim->comm, PETSC_ERR_USER_INPUT, "-output_dir %s cannot be written: %s", sim->output_dir, strerror(err));
  PetscCall(PetscInfo(NULL, "Snapshots go to %s\n", sim->output_dir));
  PetscFunctionReturn(0);
}

/* One field as a dataset "/name" of N x bs (N for bs = 1); collective. */
static PetscErrorCode WriteField(PetscViewer viewer, MPI_Comm comm, const char name[], PetscInt bs, PetscInt n, const PetscReal *a)
{
  Vec v;

  PetscFunctionBeginUser;
  PetscCall(VecCreateMPIWithArray(comm, bs, n * bs, PETSC_DECIDE, a, &v));
  PetscCall(PetscObjectSetName((PetscObject)v, name));
  PetscCall(VecView(v, viewer));
  PetscCall(VecDestroy(&v));
  PetscFunctionReturn(0);
}

static PetscErrorCode WriteSnapshotFile(HbsphSim sim, const char tmp[])
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = sim->dim, n = P->n_owned;
  PetscReal      *work;
  PetscViewer     viewer;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(3 * n + 1, &work));
  PetscCall(PetscViewerHDF5Open(sim->comm, tmp, FILE_MODE_WRITE, &viewer));
  /* pin the layout the index relies on: no time dimension, N rather than N x 1, doubles */
  PetscCall(PetscViewerHDF5SetDefaultTimestepping(viewer, PETSC_FALSE));
  PetscCall(PetscViewerHDF5SetBaseDimension2(viewer, PETSC_FALSE));
  PetscCall(PetscViewerHDF5SetSPOutput(viewer, PETSC_FALSE));

  PetscCall(WriteField(viewer, sim->comm, "position", d, n, P->x));
  PetscCall(WriteField(viewer, sim->comm, "velocity", d, n, P->u));
  if (d == 2) { /* XDMF vectors have 3 components */
    for (PetscInt i = 0; i < n; i++) {
      work[3 * i]     = P->u[2 * i];
      work[3 * i + 1] = P->u[2 * i + 1];
      work[3 * i + 2] = 0.0;
    }
    PetscCall(WriteField(viewer, sim->comm, "velocity3", 3, n, work));
  }
  PetscCall(WriteField(viewer, sim->comm, "density", 1, n, P->rho));
  PetscCall(WriteField(viewer, sim->comm, "pressure", 1, n, P->p));
  PetscCall(WriteField(viewer, sim->comm, "shear_rate", 1, n, P->gd));
  PetscCall(WriteField(viewer, sim->comm, "viscosity", 1, n, P->mu));
  /* yielded where the von Mises stress mu_eff gd exceeds the yield stress (HbsphYielded); walls 0 */
  for (PetscInt i = 0; i < n; i++) work[i] = HbsphIsFluid(P, i) && HbsphYielded(sim->tau_yield, P->mu[i], P->gd[i]) ? 1.0 : 0.0;
  PetscCall(WriteField(viewer, sim->comm, "yielded", 1, n, work));
  if (sim->terms.free_surface) PetscCall(WriteField(viewer, sim->comm, "free_surface", 1, n, P->fs)); /* 0 interior, 1 vicinity, 2 surface */
  PetscCall(WriteField(viewer, sim->comm, "kind", 1, n, P->kind));
  PetscCall(WriteField(viewer, sim->comm, "gid", 1, n, P->gid));

  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "time", PETSC_REAL, &sim->t));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "step", PETSC_INT, &sim->step));
  PetscCall(PetscViewerHDF5WriteAttribute(viewer, "/", "dim", PETSC_INT, &sim->dim));
  PetscCall(PetscViewerDestroy(&viewer));
  PetscCall(PetscFree(work));
  PetscFunctionReturn(0);
}

/* Rank 0: time, step and particle count of an earlier snapshot from its file (after a restart). */
static PetscErrorCode SnapshotInfoRead(const char file[], SnapshotInfo *s)
{
  hid_t       f, a, ds, sp;
  hsize_t     dims[2] = {0, 0};
  long long   step = 0;
  double      t    = 0;
  H5E_auto2_t func;
  void       *data;

  PetscFunctionBeginUser;
  s->present = PETSC_FALSE;
  if (access(file, R_OK)) PetscFunctionReturn(0);
  H5Eget_auto2(H5E_DEFAULT, &func, &data); /* a foreign or damaged file is skipped, not reported by HDF5 */
  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
  if ((f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT)) >= 0) {
    PetscBool ok = PETSC_TRUE;
    if ((a = H5Aopen_by_name(f, "/", "time", H5P_DEFAULT, H5P_DEFAULT)) >= 0) {
      ok = (PetscBool)(ok && H5Aread(a, H5T_NATIVE_DOUBLE, &t) >= 0);
      H5Aclose(a);
    } else ok = PETSC_FALSE;
    if ((a = H5Aopen_by_name(f, "/", "step", H5P_DEFAULT, H5P_DEFAULT)) >= 0) {
      ok = (PetscBool)(ok && H5Aread(a, H5T_NATIVE_LLONG, &step) >= 0);
      H5Aclose(a);
    } else ok = PETSC_FALSE;
    if ((ds = H5Dopen2(f, "/position", H5P_DEFAULT)) >= 0) {
      sp = H5Dget_space(ds);
      ok = (PetscBool)(ok && sp >= 0 && H5Sget_simple_extent_ndims(sp) == 2 && H5Sget_simple_extent_dims(sp, dims, NULL) >= 0);
      if (sp >= 0) H5Sclose(sp);
      H5Dclose(ds);
    } else ok = PETSC_FALSE;
    H5Fclose(f);
    if (ok) {
      s->present = PETSC_TRUE;
      s->t       = (PetscReal)t;
      s->step    = step;
      s->n       = (PetscInt64)dims[0];
    }
  }
  H5Eset_auto2(H5E_DEFAULT, func, data);
  PetscFunctionReturn(0);
}

static PetscErrorCode WriteDataItem(FILE *fp, PetscInt64 n, PetscInt bs, const char file[], const char dset[])
{
  PetscFunctionBeginUser;
  if (bs > 1) fprintf(fp, "          <DataItem Dimensions=\"%lld %d\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/%s</DataItem>\n", (long long)n, (int)bs, file, dset);
  else fprintf(fp, "          <DataItem Dimensions=\"%lld\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/%s</DataItem>\n", (long long)n, file, dset);
  PetscFunctionReturn(0);
}

/* Rank 0: the XDMF index of snapshots [0, count) to path; *err is 0 or an errno. */
static PetscErrorCode WriteXdmf(HbsphSim sim, const char path[], PetscInt count, int *err)
{
  static const char *const scalars[] = {"density", "pressure", "shear_rate", "viscosity", "yielded", "free_surface", "kind", "gid"};
  FILE                    *fp;

  PetscFunctionBeginUser;
  *err = 0;
  if (!(fp = fopen(path, "w"))) {
    *err = errno;
    PetscFunctionReturn(0);
  }
  fprintf(fp, "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n  <Domain>\n");
  fprintf(fp, "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
  for (PetscInt k = 0; k < count; k++) {
    const SnapshotInfo *s = &history.info[k];
    char                file[64];
    if (!s->present || !s->n) continue; /* VTK's XDMF reader fails on an empty geometry */
    PetscCall(PetscSNPrintf(file, sizeof(file), "snap_%06" PetscInt_FMT ".h5", k));
    fprintf(fp, "      <Grid Name=\"step_%lld\" GridType=\"Uniform\">\n", (long long)s->step);
    fprintf(fp, "        <Time Value=\"%.17g\"/>\n", (double)s->t);
    fprintf(fp, "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%lld\" NodesPerElement=\"1\"/>\n", (long long)s->n);
    fprintf(fp, "        <Geometry GeometryType=\"%s\">\n", sim->dim == 2 ? "XY" : "XYZ");
    PetscCall(WriteDataItem(fp, s->n, sim->dim, file, "position"));
    fprintf(fp, "        </Geometry>\n");
    fprintf(fp, "        <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n");
    PetscCall(WriteDataItem(fp, s->n, 3, file, sim->dim == 2 ? "velocity3" : "velocity"));
    fprintf(fp, "        </Attribute>\n");
    for (size_t a = 0; a < sizeof(scalars) / sizeof(scalars[0]); a++) {
      if (!strcmp(scalars[a], "free_surface") && !sim->terms.free_surface) continue;
      fprintf(fp, "        <Attribute Name=\"%s\" AttributeType=\"Scalar\" Center=\"Node\">\n", scalars[a]);
      PetscCall(WriteDataItem(fp, s->n, 1, file, scalars[a]));
      fprintf(fp, "        </Attribute>\n");
    }
    fprintf(fp, "      </Grid>\n");
  }
  fprintf(fp, "    </Grid>\n  </Domain>\n</Xdmf>\n");
  if (ferror(fp)) *err = errno ? errno : EIO;
  if (fclose(fp) && !*err) *err = errno;
  PetscFunctionReturn(0);
}

/* Rank 0: record snapshot k in the history (reading back earlier ones it lacks), rewrite the index. */
static PetscErrorCode UpdateIndex(HbsphSim sim, PetscInt k, PetscInt64 n, int *err)
{
  char      path[PETSC_MAX_PATH_LEN], tmp[PETSC_MAX_PATH_LEN];
  PetscBool same;

  PetscFunctionBeginUser;
  PetscCall(PetscStrcmp(history.dir, sim->output_dir, &same));
  if (!same) {
    PetscCall(HistoryDestroy());
    PetscCall(PetscStrncpy(history.dir, sim->output_dir, sizeof(history.dir)));
  }
  if (!history.finalizer) {
    PetscCall(PetscRegisterFinalize(HistoryDestroy));
    history.finalizer = PETSC_TRUE;
  }
  if (k + 1 > history.cap) {
    SnapshotInfo *info;
    PetscInt      cap = PetscMax(k + 1, 2 * history.cap);
    PetscCall(PetscCalloc1(cap, &info));
    if (history.info) PetscCall(PetscArraycpy(info, history.info, history.n));
    PetscCall(PetscFree(history.info));
    history.info = info;
    history.cap  = cap;
  }
  history.n = PetscMin(history.n, k); /* a fresh run into the same directory starts over */
  for (PetscInt j = history.n; j < k; j++) {
    PetscCall(PetscSNPrintf(path, sizeof(path), "%s/snap_%06" PetscInt_FMT ".h5", sim->output_dir, j));
    PetscCall(SnapshotInfoRead(path, &history.info[j]));
  }
  history.info[k] = (SnapshotInfo){PETSC_TRUE, sim->t, (PetscInt64)sim->step, n};
  history.n       = k + 1;

  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/snapshots.xmf", sim->output_dir));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp", path));
  PetscCall(WriteXdmf(sim, tmp, history.n, err));
  if (!*err && rename(tmp, path)) *err = errno;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphOutputSnapshot(HbsphSim sim)
{
  const PetscInt k = sim->snapshots_written;
  char           path[PETSC_MAX_PATH_LEN], tmp[PETSC_MAX_PATH_LEN];
  PetscInt64     n_total;
  int            err = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_OUTPUT, 0, 0, 0, 0));
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/snap_%06" PetscInt_FMT ".h5", sim->output_dir, k));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp", path));
  PetscCall(HbsphParticlesGlobalCounts(sim->P, sim->comm, NULL, &n_total));
  PetscCall(WriteSnapshotFile(sim, tmp));
  PetscCallMPI(MPI_Barrier(sim->comm)); /* every rank has closed the file */
  if (sim->rank == 0 && rename(tmp, path)) err = errno;
  PetscCallMPI(MPI_Bcast(&err, 1, MPI_INT, 0, sim->comm));
  PetscCheck(!err, sim->comm, PETSC_ERR_FILE_WRITE, "Cannot rename %s to %s: %s", tmp, path, strerror(err));

  if (sim->rank == 0) PetscCall(UpdateIndex(sim, k, n_total, &err));
  PetscCallMPI(MPI_Bcast(&err, 1, MPI_INT, 0, sim->comm));
  PetscCheck(!err, sim->comm, PETSC_ERR_FILE_WRITE, "Cannot write %s/snapshots.xmf: %s", sim->output_dir, strerror(err));
  sim->snapshots_written++;
  PetscCall(PetscInfo(NULL, "Wrote %s: %" PetscInt64_FMT " particles at t = %g, step %" PetscInt_FMT "\n", path, n_total, (double)sim->t, sim->step));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_OUTPUT, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* Every snapshot is complete on disk once HbsphOutputSnapshot returns; only the index cache is freed. */
PetscErrorCode HbsphOutputFinalize(HbsphSim sim)
{
  PetscFunctionBeginUser;
  PetscCall(HistoryDestroy());
  PetscFunctionReturn(0);
}
