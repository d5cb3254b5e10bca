/* Derived quantities checked before any work: what the options imply (spacing, kernel, particle mass,
   speed of sound and the equation of state, the first time step, the number of steps and particles) must
   be finite and within what the run can hold, and the memory it needs must fit the node.

   The memory estimate is kept here, in one place: a fixed cost per process plus bytes per particle,
   calibrated from the maximum process memory (-memory_view) of 1-rank runs at two sizes each (the slope
   removes the fixed cost):
     2D: scripts/bench_memory.sh (81 rows, 8,330 and 24,990 particles): explicit 965, implicit 4,581 B
         (the newton preset's exact Jacobian keeps 2 d coefficients per pair: issue 13; with the accurate
         set, OPERATORS=accurate, 1,133 and 4,359 B since -visc_pair_record, 3,744 without it, 3,347 before
         its exact Jacobian; 3D, 21 rows, accurate: 13,000 B implicit, 10,903 without the record);
     3D: -dim 3 -ny 11 -lx 1.4 / 2.0 (11,760 / 24,000 particles), -max_steps 5: explicit 2,759 B,
         implicit 13,693 B per particle;
     fixed cost (the intercepts): 44 to 51 MB per process (libraries, MPI, PETSc).
   A test (memory_estimate_*) holds the estimate against the peak resident memory of a run. */
#include <hbsph/preflight.h>
#include <hbsph/errors.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <sys/resource.h>

#define MIB (1024.0 * 1024.0)

static const PetscReal bytes_per_particle[2][2] = {
  {965.0, 4580.0},   /* 2D: explicit, implicit */
  {2760.0, 13700.0}, /* 3D */
};
static const PetscReal bytes_per_process = 50.0e6;

static struct {
  PetscReal estimate;  /* whole run, all ranks */
  PetscReal particles; /* the particle count the estimate is for */
} preflight;

PetscReal HbsphMemoryEstimate(PetscInt dim, HbsphViscousScheme scheme, PetscBool viscosity, PetscReal n_particles, PetscInt ranks)
{
  const PetscInt implicit = (viscosity && scheme == HBSPH_VISCOUS_IMPLICIT) ? 1 : 0;
  return ranks * bytes_per_process + n_particles * bytes_per_particle[dim == 3 ? 1 : 0][implicit];
}

/* Memory this process may use on its node: MemAvailable, or less under a cgroup (v2) limit. */
static PetscReal NodeAvailable(void)
{
  PetscReal avail = -1.0;
  FILE     *fp    = fopen("/proc/meminfo", "r");
  char      line[256];

  if (fp) {
    while (fgets(line, sizeof(line), fp)) {
      double kb;
      if (sscanf(line, "MemAvailable: %lf kB", &kb) == 1) avail = kb * 1024.0;
    }
    fclose(fp);
  }
  if ((fp = fopen("/sys/fs/cgroup/memory.max", "r"))) {
    double max, cur = 0.0;
    if (fscanf(fp, "%lf", &max) == 1) { /* "max" (no limit) does not parse */
      FILE *fc = fopen("/sys/fs/cgroup/memory.current", "r");
      if (fc) {
        if (fscanf(fc, "%lf", &cur) != 1) cur = 0.0;
        fclose(fc);
      }
      if (avail < 0.0 || max - cur < avail) avail = max - cur;
    }
    fclose(fp);
  }
  return avail;
}

static void Bytes(PetscReal b, char *s, size_t n)
{
  if (b >= 1e12) snprintf(s, n, "%.1f TB", (double)(b / 1e12));
  else if (b >= 1e9) snprintf(s, n, "%.1f GB", (double)(b / 1e9));
  else snprintf(s, n, "%.0f MB", (double)(b / 1e6));
}

#define FINITE_POSITIVE(v) (!PetscIsInfOrNanReal(v) && (v) > 0.0)

PetscErrorCode HbsphPreflight(HbsphSim sim)
{
  const PetscInt  d = sim->dim;
  PetscReal       n_est = 1.0, vol = 1.0, mass, mu0 = 0.0, dmu, bnorm, dt, dt_cfl, dt_f = (PetscReal)INFINITY, dt_v = (PetscReal)INFINITY; /* inf: the limit does not apply */
  PetscReal       limit_mib = -1.0;
  PetscBool       limit_set = PETSC_FALSE;
  const PetscReal imax      = (PetscReal)PETSC_MAX_INT;

  PetscFunctionBeginUser;
  PetscOptionsBegin(sim->comm, NULL, "Checks before the run", "hbsph");
  PetscCall(PetscOptionsReal("-memory_limit", "Memory the run may use on each node, MiB (default: the node's available memory, MemAvailable or its cgroup limit; 0: no check)", "HbsphPreflight", limit_mib, &limit_mib, &limit_set));
  PetscOptionsEnd();
  PetscCheck(!limit_set || (limit_mib >= 0.0 && !PetscIsInfOrNanReal(limit_mib)), sim->comm, PETSC_ERR_USER_INPUT, "-memory_limit %g is out of range: allowed >= 0 MiB (0: no check)", (double)limit_mib);

  /* The geometry and the particles */
  PetscCheck(FINITE_POSITIVE(sim->dx), sim->comm, PETSC_ERR_USER_INPUT, "particle spacing dx %g is out of range: allowed finite and > 0 (from the scene's size and resolution options)", (double)sim->dx);
  PetscCheck(FINITE_POSITIVE(sim->h) && FINITE_POSITIVE(sim->kernel.alpha), sim->comm, PETSC_ERR_USER_INPUT, "kernel h %g is out of range: allowed a finite h = 1.5 dx whose kernel normalisation 1/h^%" PetscInt_FMT " is finite (dx %g)", (double)sim->h, d, (double)sim->dx);
  for (PetscInt k = 0; k < d; k++) {
    const PetscReal len = sim->scene.hi[k] - sim->scene.lo[k];
    PetscCheck(FINITE_POSITIVE(len), sim->comm, PETSC_ERR_USER_INPUT, "scene extent %g along axis %" PetscInt_FMT " is out of range: allowed finite and > 0", (double)len, k);
    vol *= len;
    n_est *= len / sim->dx;
  }
  mass = sim->eos.rho0 * PetscPowRealInt(sim->dx, d);
  PetscCheck(FINITE_POSITIVE(mass), sim->comm, PETSC_ERR_USER_INPUT, "particle mass %g is out of range: rho0 dx^%" PetscInt_FMT " (rho0 %g, dx %g) must be finite and > 0", (double)mass, d, (double)sim->eos.rho0, (double)sim->dx);
  PetscCheck(!PetscIsInfOrNanReal(n_est), sim->comm, PETSC_ERR_USER_INPUT, "particle count %g is out of range: the scene (box %g m^%" PetscInt_FMT " at dx %g) must hold a finite number", (double)n_est, (double)vol, d, (double)sim->dx);
  if (sim->scene.particle_estimate) n_est = sim->scene.particle_estimate(sim); /* the scene knows better than its box */
  PetscCheck(FINITE_POSITIVE(n_est), sim->comm, PETSC_ERR_USER_INPUT, "particle count %g is out of range: scene %s must make a finite, positive number of particles (at dx %g)", (double)n_est, sim->scene.name, (double)sim->dx);
  n_est               = PetscFloorReal(n_est + 0.5);
  preflight.particles = n_est;
  {
    /* PETSc's indices are 32-bit: the global counts, the viscous unknowns, each rank's neighbour pairs
       (the particles within support + skin: 34 in 2D, 150 in 3D at -skin 0.3; bounds 40 and 160, and 1.5
       for imbalance) and the report's gather on rank 0 must stay below 2^31 - 1. */
    const PetscReal pairs = d == 3 ? 160.0 : 40.0, per_rank = 1.5 * n_est / sim->size;
    PetscCheck(n_est <= imax && n_est * d <= imax, sim->comm, PETSC_ERR_USER_INPUT, "particle count %.3g is out of range: allowed <= %.3g (PETSc's 32-bit indices: %" PetscInt_FMT " velocity unknowns per particle); use a coarser resolution or a smaller scene", (double)n_est, (double)(imax / d), d);
    PetscCheck(per_rank * pairs <= imax, sim->comm, PETSC_ERR_USER_INPUT, "particle count %.3g is out of range: allowed <= %.3g on %d rank(s) (each rank's neighbour list, about %.0f pairs per particle, is indexed with 32 bits); use more ranks or fewer particles", (double)n_est, (double)(imax / pairs / 1.5 * sim->size), (int)sim->size, (double)pairs);
    PetscCheck(n_est * (2 * d + 6) <= imax, sim->comm, PETSC_ERR_USER_INPUT, "particle count %.3g is out of range: allowed <= %.3g (profile.csv is gathered on rank 0 with 32-bit counts)", (double)n_est, (double)(imax / (2 * d + 6)));
  }

  /* The fluid: speed of sound and the equation of state */
  PetscCheck(!PetscIsInfOrNanReal(sim->scene.u_ref), sim->comm, PETSC_ERR_USER_INPUT, "the scene's velocity scale %g is out of range: allowed finite (it sets c0 = 10 times it unless -c0 is given; check the scene's options)", (double)sim->scene.u_ref);
  PetscCheck(FINITE_POSITIVE(sim->eos.c0), sim->comm, PETSC_ERR_USER_INPUT, "c0 %g is out of range: allowed finite and > 0 (-c0)", (double)sim->eos.c0);
  PetscCheck(FINITE_POSITIVE(sim->eos.rho0 * sim->eos.c0 * sim->eos.c0 / sim->eos.gamma), sim->comm, PETSC_ERR_USER_INPUT, "c0 %g is out of range: the Tait stiffness rho0 c0^2/gamma = %g must be finite (rho0 %g, -eos_gamma %g)", (double)sim->eos.c0, (double)(sim->eos.rho0 * sim->eos.c0 * sim->eos.c0 / sim->eos.gamma), (double)sim->eos.rho0, (double)sim->eos.gamma);
  PetscCheck(!PetscIsInfOrNanReal(sim->eos.p_background), sim->comm, PETSC_ERR_USER_INPUT, "-p_background %g is out of range: allowed finite and >= 0", (double)sim->eos.p_background);

  /* The first time step: dt = min(C_cfl h/c0, C_f sqrt(h/|b|) [, C_v rho0 h^2/mu(0)]) or -dt */
  bnorm  = PetscSqrtReal(HbsphDot(d, sim->body, sim->body));
  PetscCheck(!PetscIsInfOrNanReal(bnorm), sim->comm, PETSC_ERR_USER_INPUT, "body force %g is out of range: allowed finite (from the scene's driving options)", (double)bnorm);
  dt_cfl = sim->cfl * sim->h / sim->eos.c0;
  if (bnorm > 0.0) dt_f = sim->cforce * PetscSqrtReal(sim->h / bnorm);
  if (sim->terms.viscosity) {
    sim->mu_fn(&sim->rheo, 0.0, &mu0, &dmu);
    PetscCheck(FINITE_POSITIVE(mu0), sim->comm, PETSC_ERR_USER_INPUT, "viscosity at rest %g is out of range: allowed finite and > 0 (-rheology %s with -hb_k %g, -hb_tau0 %g, -hb_gamma0 %g, -hb_n %g)", (double)mu0, sim->rheology_name, (double)sim->rheo.k, (double)sim->rheo.tau0, (double)sim->rheo.gamma0, (double)sim->rheo.n);
    if (sim->dt_visc_limit) dt_v = sim->cvisc * sim->eos.rho0 * sim->h * sim->h / mu0;
  }
  dt = sim->dt_fixed > 0.0 ? sim->dt_fixed : PetscMin(dt_cfl, PetscMin(dt_f, dt_v));
  dt = PetscMin(dt, sim->t_final);
  if (sim->dt_fixed > 0.0) {
    PetscCheck(!PetscIsInfOrNanReal(sim->dt_fixed), sim->comm, PETSC_ERR_USER_INPUT, "-dt %g is out of range: allowed finite and > 0 (0: chosen every step)", (double)sim->dt_fixed);
    PetscCheck(sim->dt_fixed >= sim->dt_floor, sim->comm, PETSC_ERR_USER_INPUT, "-dt %g is out of range: allowed >= -dt_floor %g (the run would stop at its first step)", (double)sim->dt_fixed, (double)sim->dt_floor);
  } else
    PetscCheck(FINITE_POSITIVE(dt) && dt >= sim->dt_floor, sim->comm, PETSC_ERR_USER_INPUT, "first time step %g is out of range: allowed >= -dt_floor %g, or the run stops at its first step (dt = min of C_cfl h/c0 = %g, C_f sqrt(h/|b|) = %g, C_v rho0 h^2/mu = %g; h %g, c0 %g)", (double)dt, (double)sim->dt_floor, (double)dt_cfl, (double)dt_f, (double)dt_v, (double)sim->h, (double)sim->eos.c0);
  /* Memory, node by node */
  {
    MPI_Comm    node;
    PetscMPIInt node_size, node_rank;
    PetscReal   need, avail, worst[2];
    struct {
      double      ratio;
      int         rank;
    } mine, top;
    char sneed[32], savail[32];

    preflight.estimate = HbsphMemoryEstimate(d, sim->scheme, sim->terms.viscosity, n_est, sim->size);
    PetscCallMPI(MPI_Comm_split_type(sim->comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node));
    PetscCallMPI(MPI_Comm_size(node, &node_size));
    PetscCallMPI(MPI_Comm_rank(node, &node_rank));
    need  = HbsphMemoryEstimate(d, sim->scheme, sim->terms.viscosity, n_est * node_size / sim->size, node_size);
    avail = limit_set ? limit_mib * MIB : NodeAvailable();
    PetscCallMPI(MPI_Bcast(&avail, 1, MPIU_REAL, 0, node)); /* the node's ranks agree on what it has */
    PetscCallMPI(MPI_Comm_free(&node));
    mine.ratio = (limit_set && limit_mib == 0.0) || avail <= 0.0 ? 0.0 : need / avail;
    mine.rank  = sim->rank;
    PetscCallMPI(MPI_Allreduce(&mine, &top, 1, MPI_DOUBLE_INT, MPI_MAXLOC, sim->comm));
    worst[0] = need;
    worst[1] = avail;
    PetscCallMPI(MPI_Bcast(worst, 2, MPIU_REAL, top.rank, sim->comm));
    Bytes(worst[0], sneed, sizeof(sneed));
    Bytes(worst[1], savail, sizeof(savail));
    PetscCheck(top.ratio <= 1.0, sim->comm, PETSC_ERR_USER_INPUT, "particle count %.3g is out of range: the run needs about %s on a node (%.0f B per particle with %s viscosity in %" PetscInt_FMT "D, %.0f MB per process), the node has %s %s; use fewer particles or more nodes, or -memory_limit 0 to run anyway", (double)n_est, sneed,
               (double)bytes_per_particle[d == 3 ? 1 : 0][sim->terms.viscosity && sim->scheme == HBSPH_VISCOUS_IMPLICIT], sim->terms.viscosity ? HbsphViscousSchemes[sim->scheme] : "no", d, (double)(bytes_per_process / 1e6), savail, limit_set ? "(-memory_limit)" : "available");
  }
  PetscFunctionReturn(0);
}

/* One solve of the implicit viscous step on the initial state, with the solver exactly as the run will use
   it, and then everything put back (the particles' fields, the counters, and the solver made afresh): PETSc
   options that SNESSetFromOptions accepts but that fail in a solve (-snes_max_it -4, a preconditioner the
   matrix cannot take, ...) are refused before any work. A solve that does not converge is not an error
   (the run retries with smaller steps). Collective. */
PetscErrorCode HbsphPreflightSolver(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = sim->dim, n = P->n_owned + P->n_ghost;
  PetscReal      *u, *uold, *gd, *mu, *av, *vol, dt = sim->dt;
  PetscInt64      its[3] = {sim->snes_its, sim->ksp_its, sim->solves};
  PetscBool       converged;
  PetscErrorCode  ierr;

  PetscFunctionBeginUser;
  if (!sim->vs) PetscFunctionReturn(0);
  {
    /* PETSc 3.18's GMRES sizes its Hessenberg matrix (restart + 2)^2 in a 32-bit int and crashes past
       about 46,000 (measured: SEGV at -ksp_gmres_restart 100000000): refused before the trial */
    SNES      snes;
    KSP       ksp;
    PetscBool gmres;
    PetscInt  restart;
    PetscCall(HbsphViscousSolverGetObjects(sim->vs, &snes, NULL, NULL, NULL));
    PetscCall(SNESGetKSP(snes, &ksp));
    PetscCall(PetscObjectTypeCompareAny((PetscObject)ksp, &gmres, KSPGMRES, KSPFGMRES, ""));
    if (gmres) {
      PetscCall(KSPGMRESGetRestart(ksp, &restart));
      PetscCheck(restart >= 1 && restart <= 10000, sim->comm, PETSC_ERR_USER_INPUT, "-ksp_gmres_restart %" PetscInt_FMT " is out of range: allowed 1 to 10000 (GMRES keeps restart + 1 vectors and a (restart + 2)^2 matrix)", restart);
    }
  }
  PetscCall(PetscMalloc6(n * d + 1, &u, n * d + 1, &uold, n + 1, &gd, n + 1, &mu, n * d + 1, &av, n + 1, &vol));
  PetscCall(PetscArraycpy(u, P->u, n * d));
  PetscCall(PetscArraycpy(uold, P->uold, n * d));
  PetscCall(PetscArraycpy(gd, P->gd, n));
  PetscCall(PetscArraycpy(mu, P->mu, n));
  PetscCall(PetscArraycpy(av, P->av, n * d));
  PetscCall(PetscArraycpy(vol, P->vol, n));

  PetscCall(HbsphSimComputeDt(sim));
  PetscCall(PetscArraycpy(P->uold, P->u, n * d)); /* the predictor's u^n */
  /* u* = u^n + dt b (the pressure acceleration of a state at rest is small): a residual the solver must
     reduce, so that the linear solver and the preconditioner are set up and used as in a step */
  for (PetscInt i = 0; i < P->n_fluid; i++)
    for (PetscInt k = 0; k < d; k++) P->u[i * d + k] += sim->dt * sim->body[k];
  PetscCall(HbsphHaloUpdate(sim->D, P, P->u, d));
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphErrorsTrialBegin());
  ierr = HbsphViscousSolverSolve(sim->vs, &converged);
  PetscCall(HbsphErrorsTrialEnd());
  PetscCall(ierr);

  PetscCall(PetscArraycpy(P->u, u, n * d));
  PetscCall(PetscArraycpy(P->uold, uold, n * d));
  PetscCall(PetscArraycpy(P->gd, gd, n));
  PetscCall(PetscArraycpy(P->mu, mu, n));
  PetscCall(PetscArraycpy(P->av, av, n * d));
  PetscCall(PetscArraycpy(P->vol, vol, n));
  PetscCall(PetscFree6(u, uold, gd, mu, av, vol));
  sim->dt       = dt;
  sim->snes_its = its[0];
  sim->ksp_its  = its[1];
  sim->solves   = its[2];
  PetscCall(HbsphViscousSolverDestroy(&sim->vs));
  PetscCall(HbsphViscousSolverCreate(sim, &sim->vs));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphMemoryReport(HbsphSim sim, PetscReal *estimate, PetscReal *particles, PetscReal *peak)
{
  struct rusage ru;
  PetscReal     mine = 0.0;

  PetscFunctionBeginUser;
  if (!getrusage(RUSAGE_SELF, &ru)) mine = (PetscReal)ru.ru_maxrss * 1024.0; /* kB on Linux */
  PetscCall(MPIU_Allreduce(&mine, peak, 1, MPIU_REAL, MPIU_SUM, sim->comm));
  *estimate  = preflight.estimate;
  *particles = preflight.particles;
  PetscFunctionReturn(0);
}
