/* Run reports: error against the exact solution, progress lines with error against wall time, and the
   files summary.json, profile.csv and error_history.csv (written to a temporary name and renamed, so a
   run killed mid-write never leaves a truncated report). */
#include <hbsph/hbsph.h>
#include <hbsph/preflight.h>
#include <hbsph/free_surface.h>
#include <errno.h>
#include <unistd.h>

/* Relative L2 and Linf errors over fluid particles against the scene's exact solution, PHYSICS.md "What a
   correct implementation reaches", or the scene's own error measure against a reference. */
PetscErrorCode HbsphSimComputeError(HbsphSim sim, PetscReal *l2, PetscReal *linf)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[2] = {0, 0}, glob[2], mloc[2] = {0, 0}, mglob[2];

  PetscFunctionBeginUser;
  if (sim->scene.error) {
    PetscCall(sim->scene.error(sim, l2, linf));
    PetscFunctionReturn(0);
  }
  if (!sim->scene.exact) {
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
    char            err[64] = "", its[160] = "";
    if (l2 < PETSC_MAX_REAL) PetscCall(PetscSNPrintf(err, sizeof(err), "err_l2 %.4e", (double)l2));
    else {
      PetscReal ke;
      PetscCall(HbsphSimComputeIntegrals(sim, &ke, NULL, NULL));
      PetscCall(PetscSNPrintf(err, sizeof(err), "ke %.6e", (double)ke));
    }
    if (sim->solves) PetscCall(PetscSNPrintf(its, sizeof(its), "  snes/step %.2f ksp/step %.1f", (double)sim->snes_its / sim->solves, (double)sim->ksp_its / sim->solves));
    if (sim->vs) {
      HbsphViscousWork w;
      size_t           len;
      PetscCall(HbsphViscousSolverGetWork(sim->vs, &w));
      PetscCall(PetscStrlen(its, &len));
      if (w.solves) PetscCall(PetscSNPrintf(its + len, sizeof(its) - len, " res/step %.1f asm/step %.2f pcsetup/step %.2f", (double)w.residuals / w.solves, (double)w.assemblies / w.solves, (double)w.pc_setups / w.solves));
    }
    PetscCall(PetscPrintf(sim->comm, "step %7" PetscInt_FMT "  t %.5e  dt %.3e  wall %8.2f s  steps/s %8.1f  %s  rate %.2e%s\n", sim->step, (double)sim->t, (double)sim->dt, gnow, (double)(sim->step ? sps : 0.0), err, (double)sim->rate, its));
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

PetscErrorCode HbsphReportOpen(HbsphSim sim, const char name[], FILE **fp)
{
  char tmp[PETSC_MAX_PATH_LEN];

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s/%s.tmp", sim->output_dir, name));
  *fp = fopen(tmp, "w");
  PetscCheck(*fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "Cannot write %s: %s", tmp, strerror(errno));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphReportClose(HbsphSim sim, const char name[], FILE *fp)
{
  char path[PETSC_MAX_PATH_LEN], tmp[PETSC_MAX_PATH_LEN];

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(path, sizeof(path), "%s/%s", sim->output_dir, name));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp", path));
  PetscCheck(fflush(fp) == 0 && fsync(fileno(fp)) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot write %s: %s", tmp, strerror(errno));
  PetscCheck(fclose(fp) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot close %s: %s", tmp, strerror(errno));
  PetscCheck(rename(tmp, path) == 0, PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot rename %s to %s: %s", tmp, path, strerror(errno));
  PetscFunctionReturn(0);
}

/* summary.json as a list of "key": value entries, written by rank 0 at the end. */
struct _n_HbsphSummary {
  char  *buf;
  size_t len, cap;
};

static PetscErrorCode SummaryEntry(HbsphSummary s, const char key[], const char value[])
{
  size_t need, kl, vl;

  PetscFunctionBeginUser;
  PetscCall(PetscStrlen(key, &kl));
  PetscCall(PetscStrlen(value, &vl));
  need = s->len + kl + vl + 16;
  if (need > s->cap) {
    s->cap = PetscMax(2 * s->cap, need + 1024);
    PetscCall(PetscRealloc(s->cap, &s->buf));
  }
  PetscCall(PetscSNPrintf(s->buf + s->len, s->cap - s->len, "%s  \"%s\": %s", s->len ? ",\n" : "", key, value));
  PetscCall(PetscStrlen(s->buf, &s->len));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSummaryAddReal(HbsphSummary s, const char key[], PetscReal v)
{
  char value[64];

  PetscFunctionBeginUser;
  if (v == PETSC_MAX_REAL || PetscIsInfOrNanReal(v)) PetscCall(PetscStrncpy(value, "null", sizeof(value)));
  else PetscCall(PetscSNPrintf(value, sizeof(value), "%.10g", (double)v));
  PetscCall(SummaryEntry(s, key, value));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSummaryAddInt(HbsphSummary s, const char key[], PetscInt64 v)
{
  char value[64];

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(value, sizeof(value), "%lld", (long long)v));
  PetscCall(SummaryEntry(s, key, value));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSummaryAddBool(HbsphSummary s, const char key[], PetscBool v)
{
  PetscFunctionBeginUser;
  PetscCall(SummaryEntry(s, key, v ? "true" : "false"));
  PetscFunctionReturn(0);
}

/* A JSON string: quotes, backslashes and control characters escaped. */
PetscErrorCode HbsphSummaryAddString(HbsphSummary s, const char key[], const char v[])
{
  char   value[1024];
  size_t n = 0;

  PetscFunctionBeginUser;
  value[n++] = '"';
  for (const char *c = v; *c && n < sizeof(value) - 8; c++) {
    if (*c == '"' || *c == '\\') {
      value[n++] = '\\';
      value[n++] = *c;
    } else if ((unsigned char)*c < 0x20) value[n++] = ' ';
    else value[n++] = *c;
  }
  value[n++] = '"';
  value[n]   = 0;
  PetscCall(SummaryEntry(s, key, value));
  PetscFunctionReturn(0);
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
    if (sim->scene.exact) PetscCall(sim->scene.exact(sim, &P->x[i * d], ue));
    r[0] = P->gid[i];
    for (PetscInt k = 0; k < d; k++) {
      r[1 + k]     = P->x[i * d + k];
      r[1 + d + k] = P->u[i * d + k];
    }
    r[2 * d + 1] = P->rho[i];
    r[2 * d + 2] = P->p[i];
    r[2 * d + 3] = P->gd[i];
    r[2 * d + 4] = P->mu[i];
    r[2 * d + 5] = sim->scene.exact ? ue[0] : NAN;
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
    FILE          *fp;
    PetscCall(PetscMalloc2(np, &perm, np, &key));
    for (PetscInt i = 0; i < np; i++) {
      perm[i] = i;
      key[i]  = all[i * nc];
    }
    PetscCall(PetscSortRealWithPermutation(np, key, perm)); /* by particle identity: files compare across rank counts */
    PetscCall(HbsphReportOpen(sim, "profile.csv", &fp));
    fprintf(fp, d == 2 ? "x,y,ux,uy,rho,p,gammadot,mu_eff,ux_exact\n" : "x,y,z,ux,uy,uz,rho,p,gammadot,mu_eff,ux_exact\n");
    /* 17 significant digits: every double round-trips, so two runs compare bit for bit */
    for (PetscInt q = 0; q < np; q++) {
      const PetscReal *r = &all[perm[q] * nc];
      for (PetscInt c = 1; c < nc; c++) fprintf(fp, "%.17g%s", (double)r[c], c + 1 < nc ? "," : "\n");
    }
    PetscCall(HbsphReportClose(sim, "profile.csv", fp));
    PetscCall(PetscFree2(perm, key));
    PetscCall(PetscFree(all));
    PetscCall(PetscFree2(counts, displs));
  }
  PetscCall(PetscFree(rows));
  PetscFunctionReturn(0);
}

/* Integral quantities of the fluid: kinetic energy sum m u^2 / 2, the largest speed, and the unyielded
   fraction (by volume) where the von Mises stress mu_eff gd stays below the yield stress. Collective. */
PetscErrorCode HbsphSimComputeIntegrals(HbsphSim sim, PetscReal *ke, PetscReal *umax, PetscReal *unyielded)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       sum[3] = {0, 0, 0}, gsum[3], mx = 0.0, gmx;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal u2 = HbsphDot(d, &P->u[i * d], &P->u[i * d]), V = P->mass[i] / P->rho[i];
    sum[0] += 0.5 * P->mass[i] * u2;
    sum[1] += V;
    if (!HbsphYielded(sim->tau_yield, P->mu[i], P->gd[i])) sum[2] += V;
    mx = PetscMax(mx, u2);
  }
  PetscCall(MPIU_Allreduce(sum, gsum, 3, MPIU_REAL, MPIU_SUM, sim->comm));
  PetscCall(MPIU_Allreduce(&mx, &gmx, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  if (ke) *ke = gsum[0];
  if (umax) *umax = PetscSqrtReal(gmx);
  if (unyielded) *unyielded = gsum[1] > 0.0 ? gsum[2] / gsum[1] : 0.0;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphReportWrite(HbsphSim sim)
{
  PetscLogDouble       now, wall, cpu;
  char                 snes_type[64] = "none";
  struct _n_HbsphSummary summary = {NULL, 0, 0};
  HbsphSummary         S = &summary;
  PetscReal            ke, umax, unyielded, mem_estimate, mem_particles, mem_peak;
  PetscInt64           pairs[2];
  HbsphViscousWork       work  = {0};
  HbsphViscJacobianType  jtype = HBSPH_VISC_JACOBIAN_PICARD;
  PetscBool              rtol_change = PETSC_FALSE, pair_record = PETSC_FALSE;
  PetscInt               stag_its = 0;
  PetscReal              stag_ratio = 0.0;

  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(HBSPH_STAGE_IO));
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_REPORT, 0, 0, 0, 0));
  PetscCall(PetscTime(&now));
  now -= sim->wall_start;
  PetscCall(MPIU_Allreduce(&now, &wall, 1, MPI_DOUBLE, MPI_MAX, sim->comm));
  /* CPU time of the time loop, max over ranks: on a shared machine the wall time also counts the time
     other jobs held the core */
  PetscCall(HbsphCPUTime(&now));
  now -= sim->cpu_start;
  PetscCall(MPIU_Allreduce(&now, &cpu, 1, MPI_DOUBLE, MPI_MAX, sim->comm));
  /* neighbour-list entries (all owned rows; fluid rows), for the benchmarks' pairs per second */
  PetscCall(HbsphNeighboursCountPairs(sim->N, sim->P, sim->comm, pairs));
  PetscCall(HbsphSimComputeError(sim, &sim->err_l2, &sim->err_linf));
  PetscCall(HbsphSimComputeIntegrals(sim, &ke, &umax, &unyielded));
  PetscCall(WriteProfile(sim));
  PetscCall(HbsphMemoryReport(sim, &mem_estimate, &mem_particles, &mem_peak));
  if (sim->vs) {
    SNESType t;
    PetscCall(HbsphViscousSolverGetSNESType(sim->vs, &t));
    PetscCall(PetscStrncpy(snes_type, t, sizeof(snes_type)));
    PetscCall(HbsphViscousSolverGetWork(sim->vs, &work));
    PetscCall(HbsphViscousSolverGetJacobianType(sim->vs, &jtype));
    PetscCall(HbsphViscousSolverGetRtolChange(sim->vs, &rtol_change));
    PetscCall(HbsphViscousSolverGetStagnation(sim->vs, &stag_its, &stag_ratio));
    PetscCall(HbsphViscousSolverGetPairRecord(sim->vs, &pair_record));
  }
  PetscCall(HbsphSummaryAddString(S, "scene", sim->scene.name));
  PetscCall(HbsphSummaryAddInt(S, "dim", sim->dim));
  PetscCall(HbsphSummaryAddInt(S, "ranks", sim->size));
  PetscCall(HbsphSummaryAddInt(S, "n_fluid", sim->n_fluid_global));
  PetscCall(HbsphSummaryAddInt(S, "n_total", sim->n_total_global));
  PetscCall(HbsphSummaryAddReal(S, "dx", sim->dx));
  PetscCall(HbsphSummaryAddReal(S, "h", sim->h));
  PetscCall(HbsphSummaryAddReal(S, "c0", sim->eos.c0));
  PetscCall(HbsphSummaryAddReal(S, "rho0", sim->eos.rho0));
  PetscCall(HbsphSummaryAddString(S, "rheology", sim->rheology_name));
  PetscCall(HbsphSummaryAddReal(S, "hb_k", sim->rheo.k));
  PetscCall(HbsphSummaryAddReal(S, "hb_n", sim->rheo.n));
  PetscCall(HbsphSummaryAddReal(S, "hb_tau0", sim->rheo.tau0));
  PetscCall(HbsphSummaryAddReal(S, "hb_gamma0", sim->rheo.gamma0));
  PetscCall(HbsphSummaryAddString(S, "viscous_scheme", HbsphViscousSchemes[sim->scheme]));
  PetscCall(HbsphSummaryAddString(S, "snes_type", snes_type));
  PetscCall(HbsphSummaryAddString(S, "visc_mean", HbsphViscosityMeans[sim->visc_mean]));
  PetscCall(HbsphSummaryAddString(S, "wall_viscosity", HbsphWallViscosities[sim->wall_visc]));
  PetscCall(HbsphSummaryAddString(S, "wall_velocity", HbsphWallVelocities[sim->wall_vel]));
  PetscCall(HbsphSummaryAddString(S, "operators", HbsphOperatorSets[sim->operators]));
  PetscCall(HbsphSummaryAddReal(S, "p_background", sim->eos.p_background));
  PetscCall(HbsphSummaryAddString(S, "shear_gradient", HbsphShearGradients[sim->shear_gradient]));
  PetscCall(HbsphSummaryAddString(S, "shear_rate", HbsphShearRateKinds[sim->shear_rate]));
  PetscCall(HbsphSummaryAddString(S, "shear_rate_norm", HbsphShearNorms[sim->shear_norm]));
  PetscCall(HbsphSummaryAddString(S, "visc_operator", HbsphViscOperators[sim->visc_op]));
  PetscCall(HbsphSummaryAddBool(S, "shifting", sim->terms.shifting));
  if (sim->terms.shifting) PetscCall(HbsphSummaryAddString(S, "shift_continuity", HbsphShiftContinuities[sim->shift_continuity]));
  PetscCall(HbsphSummaryAddReal(S, "theta", sim->theta));
  PetscCall(HbsphSummaryAddInt(S, "steps", sim->step));
  PetscCall(HbsphSummaryAddReal(S, "t_final", sim->t));
  PetscCall(HbsphSummaryAddReal(S, "time", sim->t));
  PetscCall(HbsphSummaryAddReal(S, "dt_last", sim->dt));
  PetscCall(HbsphSummaryAddReal(S, "wall_seconds", wall));
  PetscCall(HbsphSummaryAddReal(S, "particle_steps_per_second", wall > 0 ? (PetscReal)sim->n_total_global * sim->step / wall : 0.0));
  PetscCall(HbsphSummaryAddReal(S, "cpu_seconds", cpu));
  PetscCall(HbsphSummaryAddReal(S, "err_l2_rel", sim->err_l2));
  PetscCall(HbsphSummaryAddReal(S, "err_linf_rel", sim->err_linf));
  PetscCall(HbsphSummaryAddInt(S, "snes_iterations", sim->snes_its));
  PetscCall(HbsphSummaryAddInt(S, "ksp_iterations", sim->ksp_its));
  PetscCall(HbsphSummaryAddInt(S, "solves", sim->solves));
  PetscCall(HbsphSummaryAddReal(S, "snes_per_step", sim->solves ? (PetscReal)sim->snes_its / sim->solves : 0.0));
  PetscCall(HbsphSummaryAddReal(S, "ksp_per_step", sim->solves ? (PetscReal)sim->ksp_its / sim->solves : 0.0));
  if (sim->vs) {
    /* the work per viscous solve of this process (from its restart, if restarted), times of rank 0 */
    const PetscReal w = work.solves ? 1.0 / (PetscReal)work.solves : 0.0;
    PetscCall(HbsphSummaryAddString(S, "visc_solver", HbsphViscSolverPresets[sim->visc_preset]));
    PetscCall(HbsphSummaryAddString(S, "visc_jacobian", HbsphViscJacobianTypes[jtype]));
    PetscCall(HbsphSummaryAddBool(S, "visc_rtol_change", rtol_change));
    PetscCall(HbsphSummaryAddBool(S, "visc_pair_record", pair_record));
    PetscCall(HbsphSummaryAddInt(S, "assemblies_from_record", work.assemblies_from_record)); /* of this process */
    PetscCall(HbsphSummaryAddReal(S, "residuals_per_step", w * work.residuals));
    PetscCall(HbsphSummaryAddReal(S, "assemblies_per_step", w * work.assemblies));
    PetscCall(HbsphSummaryAddReal(S, "pc_setups_per_step", w * work.pc_setups));
    PetscCall(HbsphSummaryAddInt(S, "continuation_stages", work.continuation_stages));
    PetscCall(HbsphSummaryAddInt(S, "smoother_switches", work.smoother_switches));
    PetscCall(HbsphSummaryAddInt(S, "picard_fallbacks", work.picard_fallbacks));
    PetscCall(HbsphSummaryAddInt(S, "visc_stagnation_its", stag_its));
    PetscCall(HbsphSummaryAddReal(S, "visc_stagnation_ratio", stag_ratio));
    PetscCall(HbsphSummaryAddInt(S, "stagnations", work.stagnations));
    PetscCall(HbsphSummaryAddReal(S, "residual_seconds_per_step", w * work.t_residual));
    PetscCall(HbsphSummaryAddReal(S, "assembly_seconds_per_step", w * work.t_assembly));
    PetscCall(HbsphSummaryAddReal(S, "pc_setup_seconds_per_step", w * work.t_pc_setup));
    PetscCall(HbsphSummaryAddReal(S, "ksp_seconds_per_step", w * work.t_ksp));
    PetscCall(HbsphSummaryAddReal(S, "viscous_solve_seconds_per_step", w * work.t_solve));
  }
  PetscCall(HbsphSummaryAddInt(S, "rebuilds", sim->D->n_rebuilds));
  PetscCall(HbsphSummaryAddInt(S, "neighbour_pairs", pairs[0]));
  PetscCall(HbsphSummaryAddInt(S, "fluid_neighbour_pairs", pairs[1]));
  PetscCall(HbsphSummaryAddInt(S, "repartitions", sim->D->n_partitions));
  PetscCall(HbsphSummaryAddReal(S, "memory_estimate_bytes", mem_estimate)); /* the preflight's estimate (src/preflight.c) */
  PetscCall(HbsphSummaryAddReal(S, "memory_peak_bytes", mem_peak));         /* peak resident memory, summed over ranks */
  PetscCall(HbsphSummaryAddReal(S, "particle_estimate", mem_particles)); /* the particle count the estimate assumed */
  PetscCall(HbsphSummaryAddReal(S, "u_max", umax));
  PetscCall(HbsphSummaryAddReal(S, "kinetic_energy", ke));
  PetscCall(HbsphSummaryAddReal(S, "unyielded_fraction", unyielded));
  PetscCall(HbsphSummaryAddBool(S, "steady", sim->steady));
  PetscCall(HbsphSummaryAddReal(S, "t_steady", sim->t_steady >= 0.0 ? sim->t_steady : PETSC_MAX_REAL));
  PetscCall(HbsphSummaryAddString(S, "status", sim->stop_reason[0] ? "failed" : "ok"));
  PetscCall(HbsphSummaryAddString(S, "stop_reason", sim->stop_reason[0] ? sim->stop_reason : (sim->at_rest ? "at rest (kinetic energy below -ke_stop of its peak)" : (sim->steady ? "steady" : "t_final or max_steps reached"))));
  if (sim->scene.gravity) {
    PetscCall(HbsphSummaryAddReal(S, "gravity", sim->gravity));
    PetscCall(HbsphSummaryAddReal(S, "ke_stop", sim->ke_stop));
    PetscCall(HbsphSummaryAddReal(S, "ke_peak", sim->ke_peak));
    PetscCall(HbsphSummaryAddBool(S, "at_rest", sim->at_rest));
    PetscCall(HbsphSummaryAddReal(S, "t_rest", sim->t_rest >= 0.0 ? sim->t_rest : PETSC_MAX_REAL));
    /* the energy balance (timeloop.c EnergyBalance): excess = K + E - K0 - E0 - W <= 0 in a fluid that
       dissipates; _rel: over the largest W */
    PetscCall(HbsphSummaryAddReal(S, "gravity_work", sim->energy_work));
    PetscCall(HbsphSummaryAddReal(S, "shift_gravity_work", sim->energy_shift_work));
    PetscCall(HbsphSummaryAddReal(S, "kinetic_energy_gain", ke - sim->energy_ke0));
    PetscCall(HbsphSummaryAddReal(S, "elastic_energy_initial", sim->energy_elastic0));
    PetscCall(HbsphSummaryAddReal(S, "energy_excess_max", sim->energy_excess_max));
    PetscCall(HbsphSummaryAddReal(S, "energy_excess_max_rel", sim->energy_work_max > 0.0 ? sim->energy_excess_max / sim->energy_work_max : 0.0));
  }
  if (sim->terms.free_surface) {
    PetscInt64 n[2] = {0, 0}, g[2];
    for (PetscInt i = 0; i < sim->P->n_fluid; i++) {
      n[0] += sim->P->fs[i] == HBSPH_FS_SURFACE ? 1 : 0;
      n[1] += sim->P->fs[i] == HBSPH_FS_VICINITY ? 1 : 0;
    }
    PetscCall(MPIU_Allreduce(n, g, 2, MPIU_INT64, MPI_SUM, sim->comm));
    PetscCall(HbsphSummaryAddInt(S, "n_free_surface", g[0]));
    PetscCall(HbsphSummaryAddInt(S, "n_free_surface_vicinity", g[1]));
  }
  if (sim->scene.report) PetscCall(sim->scene.report(sim, S));
  if (sim->rank == 0) {
    FILE *fp;
    PetscCall(HbsphReportOpen(sim, "summary.json", &fp));
    fprintf(fp, "{\n%s\n}\n", S->buf ? S->buf : "");
    PetscCall(HbsphReportClose(sim, "summary.json", fp));

    PetscCall(HbsphReportOpen(sim, "error_history.csv", &fp));
    fprintf(fp, "wall_seconds,t,err_l2_rel\n");
    for (PetscInt k = 0; k < sim->n_hist; k++) {
      const PetscReal e = sim->hist[3 * k + 2];
      if (e < PETSC_MAX_REAL) fprintf(fp, "%.6g,%.10g,%.10g\n", (double)sim->hist[3 * k], (double)sim->hist[3 * k + 1], (double)e);
      else fprintf(fp, "%.6g,%.10g,nan\n", (double)sim->hist[3 * k], (double)sim->hist[3 * k + 1]);
    }
    PetscCall(HbsphReportClose(sim, "error_history.csv", fp));
  }
  PetscCall(PetscFree(S->buf));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_REPORT, 0, 0, 0, 0));
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(0);
}
