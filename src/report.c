/* Run reports: error against the exact solution, progress lines with error against wall time, and the
   files summary.json, profile.csv and error_history.csv (written to a temporary name and renamed, so a
   run killed mid-write never leaves a truncated report). */
#include <hbsph/hbsph.h>
#include <errno.h>
#include <unistd.h>

/* Relative L2 and Linf errors over fluid particles, PHYSICS.md "What a correct implementation reaches". */
PetscErrorCode HbsphSimComputeError(HbsphSim sim, PetscReal *l2, PetscReal *linf)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[2] = {0, 0}, glob[2], mloc[2] = {0, 0}, mglob[2];

  PetscFunctionBeginUser;
  if (!sim->scene.has_exact) {
    *l2 = *linf = PETSC_MAX_REAL;
    PetscFunctionReturn(0);
  }
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal ue[HBSPH_MAX_DIM], e2 = 0.0, u2 = 0.0;
    PetscCall(sim->scene.exact(sim, &P->x[i * d], ue));
    for (PetscInt k = 0; k < d; k++) {
      e2 += (P->u[i * d + k] - ue[k]) * (P->u[i * d + k] - ue[k]);
      u2 += ue[k] * ue[k];
    }
    loc[0] += e2;
    loc[1] += u2;
    mloc[0] = PetscMax(mloc[0], e2);
    mloc[1] = PetscMax(mloc[1], u2);
  }
  PetscCall(MPIU_Allreduce(loc, glob, 2, MPIU_REAL, MPIU_SUM, sim->comm));
  PetscCall(MPIU_Allreduce(mloc, mglob, 2, MPIU_REAL, MPIU_MAX, sim->comm));
  *l2   = glob[1] > 0.0 ? PetscSqrtReal(glob[0] / glob[1]) : PETSC_MAX_REAL;
  *linf = mglob[1] > 0.0 ? PetscSqrtReal(mglob[0] / mglob[1]) : PETSC_MAX_REAL;
  PetscFunctionReturn(0);
}

/* A progress line on rank 0 about every 2 s of wall time (or every -progress_interval steps); the
   decision uses the wall time all ranks agreed on in the step's diagnostics allreduce, so the collective
   error computation stays collective without a reduction of its own every step. */
PetscErrorCode HbsphReportProgress(HbsphSim sim, PetscBool force)
{
  PetscLogDouble now, gnow;
  PetscReal      l2, linf;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&now));
  now -= sim->wall_start;
  if (!force) {
    if (sim->progress_interval > 0) {
      if (sim->step % sim->progress_interval) PetscFunctionReturn(0);
    } else if (sim->wall_agreed - (sim->wall_last_progress - sim->wall_start) < 2.0) PetscFunctionReturn(0); /* agreed in StepDiagnostics' allreduce */
  }
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_REPORT, 0, 0, 0, 0));
  PetscCall(MPIU_Allreduce(&now, &gnow, 1, MPI_DOUBLE, MPI_MAX, sim->comm));
  PetscCall(HbsphSimComputeError(sim, &l2, &linf));
  sim->err_l2   = l2;
  sim->err_linf = linf;
  {
    const PetscReal sps = (sim->step - sim->step_last_progress) / PetscMax(gnow - (sim->wall_last_progress - sim->wall_start), 1e-9);
    char            err[64] = "n/a", its[64] = "";
    if (l2 < PETSC_MAX_REAL) PetscCall(PetscSNPrintf(err, sizeof(err), "%.4e", (double)l2));
    if (sim->solves) PetscCall(PetscSNPrintf(its, sizeof(its), "  snes/step %.2f ksp/step %.1f", (double)sim->snes_its / sim->solves, (double)sim->ksp_its / sim->solves));
    PetscCall(PetscPrintf(sim->comm, "step %7" PetscInt_FMT "  t %.5e  dt %.3e  wall %8.2f s  steps/s %8.1f  err_l2 %s  rate %.2e%s\n", sim->step, (double)sim->t, (double)sim->dt, gnow, (double)(sim->step ? sps : 0.0), err, (double)sim->rate, its));
  }
  if (sim->n_hist + 1 > sim->cap_hist) {
    sim->cap_hist = PetscMax(64, 2 * sim->cap_hist);
    PetscCall(PetscRealloc(3 * sim->cap_hist * sizeof(PetscReal), &sim->hist));
  }
  sim->hist[3 * sim->n_hist]     = gnow;
  sim->hist[3 * sim->n_hist + 1] = sim->t;
  sim->hist[3 * sim->n_hist + 2] = l2;
  sim->n_hist++;
  sim->wall_last_progress = sim->wall_start + gnow;
  sim->step_last_progress = sim->step;
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_REPORT, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

static PetscErrorCode OpenTemp(HbsphSim sim, const char name[], char path[], char tmp[], FILE **fp)
{
  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, PETSC_MAX_PATH_LEN, "%s/%s", sim->output_dir, name));
  PetscCall(PetscSNPrintf(tmp, PETSC_MAX_PATH_LEN, "%s.tmp", path));
  *fp = fopen(tmp, "w");
  PetscCheck(*fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "Cannot write %s: %s", tmp, strerror(errno));
  PetscFunctionReturn(0);
}

static PetscErrorCode CloseRename(FILE *fp, const char path[], const char tmp[])
{
  PetscFunctionBeginUser;
  PetscCheck(fflush(fp) == 0 && fsync(fileno(fp)) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot write %s: %s", tmp, strerror(errno));
  PetscCheck(fclose(fp) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot close %s: %s", tmp, strerror(errno));
  PetscCheck(rename(tmp, path) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot rename %s to %s: %s", tmp, path, strerror(errno));
  PetscFunctionReturn(0);
}

static void JsonReal(FILE *fp, const char *key, PetscReal v, PetscBool last)
{
  if (v == PETSC_MAX_REAL || PetscIsInfOrNanReal(v)) fprintf(fp, "  \"%s\": null%s\n", key, last ? "" : ",");
  else fprintf(fp, "  \"%s\": %.10g%s\n", key, (double)v, last ? "" : ",");
}

static PetscErrorCode WriteProfile(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim, nc = 2 * d + 6; /* gid, x, u, rho, p, gd, mu, ux_exact */
  PetscReal      *rows, *all = NULL;
  PetscMPIInt     n = (PetscMPIInt)(P->n_fluid * nc), *counts = NULL, *displs = NULL, total = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(P->n_fluid * nc, &rows));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal *r = &rows[i * nc], ue[HBSPH_MAX_DIM] = {0, 0, 0};
    if (sim->scene.has_exact) PetscCall(sim->scene.exact(sim, &P->x[i * d], ue));
    r[0] = P->gid[i];
    for (PetscInt k = 0; k < d; k++) {
      r[1 + k]     = P->x[i * d + k];
      r[1 + d + k] = P->u[i * d + k];
    }
    r[2 * d + 1] = P->rho[i];
    r[2 * d + 2] = P->p[i];
    r[2 * d + 3] = P->gd[i];
    r[2 * d + 4] = P->mu[i];
    r[2 * d + 5] = sim->scene.has_exact ? ue[0] : NAN;
  }
  if (sim->rank == 0) PetscCall(PetscMalloc2(sim->size, &counts, sim->size, &displs));
  PetscCallMPI(MPI_Gather(&n, 1, MPI_INT, counts, 1, MPI_INT, 0, sim->comm));
  if (sim->rank == 0) {
    for (PetscMPIInt r = 0; r < sim->size; r++) {
      displs[r] = total;
      total += counts[r];
    }
    PetscCall(PetscMalloc1(total, &all));
  }
  PetscCallMPI(MPI_Gatherv(rows, n, MPIU_REAL, all, counts, displs, MPIU_REAL, 0, sim->comm));
  if (sim->rank == 0) {
    const PetscInt np = total / nc;
    PetscInt      *perm;
    PetscReal     *key;
    char           path[PETSC_MAX_PATH_LEN], tmp[PETSC_MAX_PATH_LEN];
    FILE          *fp;
    PetscCall(PetscMalloc2(np, &perm, np, &key));
    for (PetscInt i = 0; i < np; i++) {
      perm[i] = i;
      key[i]  = all[i * nc];
    }
    PetscCall(PetscSortRealWithPermutation(np, key, perm)); /* by particle identity: files compare across rank counts */
    PetscCall(OpenTemp(sim, "profile.csv", path, tmp, &fp));
    fprintf(fp, d == 2 ? "x,y,ux,uy,rho,p,gammadot,mu_eff,ux_exact\n" : "x,y,z,ux,uy,uz,rho,p,gammadot,mu_eff,ux_exact\n");
    for (PetscInt q = 0; q < np; q++) {
      const PetscReal *r = &all[perm[q] * nc];
      for (PetscInt c = 1; c < nc; c++) fprintf(fp, "%.12g%s", (double)r[c], c + 1 < nc ? "," : "\n");
    }
    PetscCall(CloseRename(fp, path, tmp));
    PetscCall(PetscFree2(perm, key));
    PetscCall(PetscFree(all));
    PetscCall(PetscFree2(counts, displs));
  }
  PetscCall(PetscFree(rows));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphReportWrite(HbsphSim sim)
{
  PetscLogDouble now, wall;
  char           snes_type[64] = "none";

  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(HBSPH_STAGE_IO));
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_REPORT, 0, 0, 0, 0));
  PetscCall(PetscTime(&now));
  now -= sim->wall_start;
  PetscCall(MPIU_Allreduce(&now, &wall, 1, MPI_DOUBLE, MPI_MAX, sim->comm));
  PetscCall(HbsphSimComputeError(sim, &sim->err_l2, &sim->err_linf));
  PetscCall(WriteProfile(sim));
  if (sim->vs) {
    SNESType t;
    PetscCall(HbsphViscousSolverGetSNESType(sim->vs, &t));
    PetscCall(PetscStrncpy(snes_type, t, sizeof(snes_type)));
  }
  if (sim->rank == 0) {
    char  path[PETSC_MAX_PATH_LEN], tmp[PETSC_MAX_PATH_LEN];
    FILE *fp;
    PetscCall(OpenTemp(sim, "summary.json", path, tmp, &fp));
    fprintf(fp, "{\n");
    fprintf(fp, "  \"scene\": \"%s\",\n  \"dim\": %d,\n  \"ranks\": %d,\n  \"ny\": %d,\n", sim->scene.name, (int)sim->dim, (int)sim->size, (int)sim->scene.ny);
    fprintf(fp, "  \"n_fluid\": %lld,\n  \"n_total\": %lld,\n", (long long)sim->n_fluid_global, (long long)sim->n_total_global);
    JsonReal(fp, "dx", sim->dx, PETSC_FALSE);
    JsonReal(fp, "h", sim->h, PETSC_FALSE);
    JsonReal(fp, "c0", sim->eos.c0, PETSC_FALSE);
    fprintf(fp, "  \"rheology\": \"%s\",\n", sim->rheology_name);
    JsonReal(fp, "hb_k", sim->rheo.k, PETSC_FALSE);
    JsonReal(fp, "hb_n", sim->rheo.n, PETSC_FALSE);
    JsonReal(fp, "hb_tau0", sim->rheo.tau0, PETSC_FALSE);
    JsonReal(fp, "hb_gamma0", sim->rheo.gamma0, PETSC_FALSE);
    fprintf(fp, "  \"viscous_scheme\": \"%s\",\n  \"snes_type\": \"%s\",\n", HbsphViscousSchemes[sim->scheme], snes_type);
    fprintf(fp, "  \"visc_mean\": \"%s\",\n  \"wall_viscosity\": \"%s\",\n  \"wall_velocity\": \"%s\",\n", HbsphViscosityMeans[sim->visc_mean], HbsphWallViscosities[sim->wall_visc], HbsphWallVelocities[sim->wall_vel]);
    JsonReal(fp, "theta", sim->theta, PETSC_FALSE);
    fprintf(fp, "  \"steps\": %d,\n", (int)sim->step);
    JsonReal(fp, "t_final", sim->t, PETSC_FALSE);
    JsonReal(fp, "dt_last", sim->dt, PETSC_FALSE);
    JsonReal(fp, "wall_seconds", wall, PETSC_FALSE);
    JsonReal(fp, "particle_steps_per_second", wall > 0 ? (PetscReal)sim->n_total_global * sim->step / wall : 0.0, PETSC_FALSE);
    JsonReal(fp, "err_l2_rel", sim->err_l2, PETSC_FALSE);
    JsonReal(fp, "err_linf_rel", sim->err_linf, PETSC_FALSE);
    fprintf(fp, "  \"snes_iterations\": %lld,\n  \"ksp_iterations\": %lld,\n  \"solves\": %lld,\n", (long long)sim->snes_its, (long long)sim->ksp_its, (long long)sim->solves);
    JsonReal(fp, "snes_per_step", sim->solves ? (PetscReal)sim->snes_its / sim->solves : 0.0, PETSC_FALSE);
    JsonReal(fp, "ksp_per_step", sim->solves ? (PetscReal)sim->ksp_its / sim->solves : 0.0, PETSC_FALSE);
    fprintf(fp, "  \"rebuilds\": %d,\n  \"repartitions\": %d,\n", (int)sim->D->n_rebuilds, (int)sim->D->n_partitions);
    fprintf(fp, "  \"steady\": %s,\n", sim->steady ? "true" : "false");
    fprintf(fp, "  \"status\": \"%s\",\n  \"stop_reason\": \"%s\"\n}\n", sim->stop_reason[0] ? "failed" : "ok", sim->stop_reason[0] ? sim->stop_reason : (sim->steady ? "steady" : "t_final or max_steps reached"));
    PetscCall(CloseRename(fp, path, tmp));

    PetscCall(OpenTemp(sim, "error_history.csv", path, tmp, &fp));
    fprintf(fp, "wall_seconds,t,err_l2_rel\n");
    for (PetscInt k = 0; k < sim->n_hist; k++) fprintf(fp, "%.6g,%.10g,%.10g\n", (double)sim->hist[3 * k], (double)sim->hist[3 * k + 1], (double)sim->hist[3 * k + 2]);
    PetscCall(CloseRename(fp, path, tmp));
  }
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_REPORT, 0, 0, 0, 0));
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(0);
}
