/* Time integration (a documented first-order splitting, PHYSICS.md "Pressure step" and "Viscous step"):
     1. p^n = EOS(rho^n), wall pressure; D rho/Dt and a_p from (x^n, u^n, rho^n)
     2. u*  = u^n + dt (a_p + b)
     3. u^{n+1} from u* by the viscous step, explicit (u* + dt a_v(u*)) or implicit (SNES, theta rule)
     4. x^{n+1} = x^n + dt u^{n+1},  rho^{n+1} = rho^n + dt D rho/Dt
   The loop computes only the terms the scene asked for, and does not know which scene it runs. */
#include <hbsph/hbsph.h>
#include <hbsph/free_surface.h>

/* dt = min(C_cfl h/(c0 + |u|max), C_f sqrt(h/|a|max) [, C_v rho0 h^2 / mu_max with -dt_viscous_limit, the
   default for explicit viscosity]) */
PetscErrorCode HbsphSimComputeDt(HbsphSim sim)
{
  PetscReal dt;

  PetscFunctionBeginUser;
  if (sim->dt_fixed > 0.0) {
    sim->dt = sim->dt_fixed;
    PetscFunctionReturn(0);
  }
  dt = sim->cfl * sim->h / (sim->eos.c0 + sim->umax);
  if (sim->amax > 0.0) dt = PetscMin(dt, sim->cforce * PetscSqrtReal(sim->h / sim->amax));
  if (sim->terms.viscosity && sim->dt_visc_limit && sim->mumax > 0.0) dt = PetscMin(dt, sim->cvisc * sim->eos.rho0 * sim->h * sim->h / sim->mumax);
  sim->dt = dt;
  PetscFunctionReturn(0);
}

/* Rebuild decomposition, halo and lists when a particle may have moved half the skin; else refresh positions. */
static PetscErrorCode UpdateNeighbourhood(HbsphSim sim, PetscBool force)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       dmax = 0.0, gmax;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal r2 = 0.0;
    for (PetscInt k = 0; k < d; k++) r2 += (P->x[i * d + k] - P->xref[i * d + k]) * (P->x[i * d + k] - P->xref[i * d + k]);
    dmax = PetscMax(dmax, r2);
  }
  PetscCall(MPIU_Allreduce(&dmax, &gmax, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  if (force || 2.0 * PetscSqrtReal(gmax) >= sim->skin) PetscCall(HbsphSimRebuild(sim));
  else {
    PetscCall(HbsphHaloUpdatePositions(sim->D, P));
    PetscCall(HbsphNeighboursUpdateKernel(sim->N, P, &sim->kernel));
  }
  PetscFunctionReturn(0);
}

/* Is the state sane? NaN or Inf, a density out of the band around rho0, a fluid particle on the wrong
   side of a wall, or a speed above -mach_max times c0 (sim->umax, the global maximum of this step's
   diagnostics: a run that grows without bound while staying finite, whose CFL step then shrinks with
   1/|u|) make the run stop with a message naming the cause (a diverging run says so). */
static PetscErrorCode CheckState(HbsphSim sim, char *why, size_t len)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscInt        bad[3] = {0, 0, 0}, gbad[3];

  PetscFunctionBeginUser;
  why[0] = 0;
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    for (PetscInt k = 0; k < d; k++) bad[0] += (PetscIsInfOrNanReal(P->u[i * d + k]) || PetscIsInfOrNanReal(P->x[i * d + k])) ? 1 : 0;
    if (PetscIsInfOrNanReal(P->rho[i]) || PetscAbsReal(P->rho[i] / sim->eos.rho0 - 1.0) > sim->rho_band) bad[1]++;
    if (sim->scene.fluid_inside && !sim->scene.fluid_inside(sim, &P->x[i * d])) bad[2]++;
  }
  PetscCall(MPIU_Allreduce(bad, gbad, 3, MPIU_INT, MPI_SUM, sim->comm));
  if (gbad[0]) PetscCall(PetscSNPrintf(why, len, "non-finite velocity or position of %" PetscInt_FMT " particle(s)", gbad[0]));
  else if (gbad[1]) PetscCall(PetscSNPrintf(why, len, "density of %" PetscInt_FMT " particle(s) outside rho0 (1 +- %g) (-rho_band)", gbad[1], (double)sim->rho_band));
  else if (gbad[2]) PetscCall(PetscSNPrintf(why, len, "%" PetscInt_FMT " fluid particle(s) crossed a wall", gbad[2]));
  else if (sim->umax > sim->mach_max * sim->eos.c0)
    PetscCall(PetscSNPrintf(why, len, "the largest speed %g exceeds -mach_max %g times c0 = %g (Mach %g; weak compressibility needs Mach <= 0.1)", (double)sim->umax, (double)sim->mach_max, (double)sim->eos.c0, (double)(sim->umax / sim->eos.c0)));
  PetscFunctionReturn(0);
}

/* D rho/Dt from the velocity -shift_continuity names: the flow velocity P->u, or the transport velocity of
   the particles, P->u plus the shifting displacement over the step (in the scratch P->av, free at this
   point of the step); with the halo refreshed unless the caller knows it is current. */
static PetscErrorCode StepContinuity(HbsphSim sim, PetscBool halo_current)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  if (!sim->terms.shifting || sim->shift_continuity == HBSPH_SHIFT_CONTINUITY_FLOW) {
    if (!halo_current) PetscCall(HbsphHaloUpdate(sim->D, P, P->u, d));
    PetscCall(HbsphComputeContinuity(sim, P->u));
    PetscFunctionReturn(0);
  }
  for (PetscInt i = 0; i < P->n_owned * d; i++) P->av[i] = P->u[i] + (i < P->n_fluid * d ? P->dr[i] / sim->dt : 0.0);
  PetscCall(HbsphHaloUpdate(sim->D, P, P->av, d));
  PetscCall(HbsphComputeContinuity(sim, P->av));
  PetscFunctionReturn(0);
}

/* One step of size sim->dt from the state in P; *converged is false if the implicit solve failed, in
   which case the state is left as it was (positions and densities change only after the solve). The
   state at the start is kept (uold, xsave, rhosave) so that a step found to diverge can be undone. */
static PetscErrorCode Step(HbsphSim sim, PetscBool *converged)
{
  HbsphParticles *P  = sim->P;
  const PetscInt  d  = P->dim, nf = P->n_fluid;
  const PetscReal dt = sim->dt;

  PetscFunctionBeginUser;
  *converged = PETSC_TRUE;
  if (nf * d > sim->cap_save) {
    sim->cap_save = 2 * nf * d;
    PetscCall(PetscFree2(sim->xsave, sim->rhosave));
    PetscCall(PetscMalloc2(sim->cap_save, &sim->xsave, sim->cap_save, &sim->rhosave));
  }
  PetscCall(PetscArraycpy(P->uold, P->u, nf * d));
  PetscCall(PetscArraycpy(sim->xsave, P->x, nf * d));
  PetscCall(PetscArraycpy(sim->rhosave, P->rho, nf));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->u, d));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->rho, 1));
  if (sim->terms.pressure || sim->terms.walls) PetscCall(HbsphComputePressure(sim));
  HbsphParticlesComputeVolumes(P, sim->terms.pressure); /* rho and p are fixed for the rest of the step */
  if (sim->terms.viscosity) PetscCall(HbsphUpdateOperatorGeometry(sim));
  if (sim->terms.free_surface) PetscCall(HbsphComputeFreeSurface(sim)); /* read by delta-SPH's gradient and shifting */
  if (sim->terms.shifting) PetscCall(HbsphComputeShift(sim)); /* at x^n, added to the advection below */
  if (sim->terms.continuity) {
    if (sim->terms.delta_sph) PetscCall(HbsphComputeDensityGradient(sim));
    if (sim->integrator == HBSPH_INTEGRATOR_EULER) PetscCall(StepContinuity(sim, PETSC_TRUE));
  }
  PetscCall(HbsphComputePressureAcceleration(sim));
  for (PetscInt i = 0; i < nf * d; i++) P->u[i] += dt * P->acc[i];
  if (sim->terms.viscosity) {
    PetscCall(HbsphHaloUpdate(sim->D, P, P->u, d));
    PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
    if (sim->scheme == HBSPH_VISCOUS_EXPLICIT) {
      PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_EXPLICIT, 0, 0, 0, 0));
      PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
      for (PetscInt i = 0; i < nf * d; i++) P->u[i] += dt * P->av[i];
      PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_EXPLICIT, 0, 0, 0, 0));
    } else {
      PetscCall(HbsphViscousSolverSolve(sim->vs, converged));
      if (!*converged) {
        PetscCall(PetscArraycpy(P->u, P->uold, nf * d));
        PetscFunctionReturn(0);
      }
    }
  }
  if (sim->terms.continuity && sim->integrator == HBSPH_INTEGRATOR_SYMPLECTIC) {
    /* D rho/Dt from the new velocity: the acoustic system (rho, u) is then advanced by the symplectic
       Euler rule, u from rho^n, rho from u^{n+1}, which conserves the acoustic energy; from u^n (euler)
       it is the explicit Euler rule, whose acoustic modes grow by sqrt(1 + (omega dt)^2) a step unless
       viscosity or delta-SPH damps them faster (a Newtonian lid-driven cavity at Re = 100 blows up). */
    PetscCall(StepContinuity(sim, PETSC_FALSE));
  }
  for (PetscInt i = 0; i < nf * d; i++) P->x[i] += dt * P->u[i];
  if (sim->terms.shifting)
    for (PetscInt i = 0; i < nf * d; i++) P->x[i] += P->dr[i];
  if (sim->terms.continuity)
    for (PetscInt i = 0; i < nf; i++) P->rho[i] += dt * P->drho[i];
  /* A free surface carries no tension (eos_wall.c: p >= 0), so below rho0 a density changes nothing but the
     volume m/rho. On the surface and next to it, where the neighbours of a thinning jet or a splash move
     apart and no pressure resists, it would fall without bound (a dam break at 20 particles across the
     column crossed rho0/2 at T = 2.4): there it is held at rho0, the density of the pressure-free fluid. */
  if (sim->terms.free_surface && sim->terms.continuity)
    for (PetscInt i = 0; i < nf; i++)
      if (P->fs[i] != HBSPH_FS_INTERIOR) P->rho[i] = PetscMax(P->rho[i], sim->eos.rho0);
  PetscFunctionReturn(0);
}

static PetscErrorCode StepDiagnostics(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[5] = {0, 0, 0, (PetscReal)HbsphSignalPending(), 0}, glob[5];
  PetscLogDouble  now;

  PetscFunctionBeginUser;
  PetscCall(PetscTime(&now));
  loc[4] = (PetscReal)(now - sim->wall_start);
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal u2 = 0, a2 = 0;
    for (PetscInt k = 0; k < d; k++) {
      u2 += P->u[i * d + k] * P->u[i * d + k];
      a2 += P->acc[i * d + k] * P->acc[i * d + k];
    }
    loc[0] = PetscMax(loc[0], u2);
    loc[1] = PetscMax(loc[1], a2);
    loc[2] = PetscMax(loc[2], P->mu[i]);
  }
  PetscCall(MPIU_Allreduce(loc, glob, 5, MPIU_REAL, MPIU_MAX, sim->comm));
  sim->wall_agreed = glob[4]; /* the wall time all ranks agree on, for the progress decision */
  sim->umax        = PetscSqrtReal(glob[0]);
  sim->amax        = PetscSqrtReal(glob[1]);
  sim->mumax       = glob[2];
  sim->stop_signal = (int)glob[3]; /* any rank's SIGTERM/SIGINT stops all ranks at the same step */
  PetscFunctionReturn(0);
}

/* Steady state: every -steady_interval steps, the relative rate of change of the mass-weighted RMS
   velocity, |E(t) - E(t - W)| / (E W). A per-step max|du|/dt would measure the acoustic jitter of the
   particles (pressure noise as rows of particles slide past each other), not the approach to steady
   flow; over a window of many acoustic periods it is the approach that remains. Two consecutive
   windows must pass. With -steady_window T, E is the mean of its samples over windows of length T and
   successive windows' means are compared (W = T): where the particles keep rearranging in a steady flow
   (a cavity's vortex), E itself fluctuates by more than the tolerance allows between two samples. */
/* At rest (-ke_stop f, scenes driven by gravity): at the same checks, the kinetic energy sum m u^2 / 2 has
   fallen below f times the largest value seen at them (a slump or a surge that a yield stress stops). */
static PetscErrorCode CheckSteady(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  PetscReal       loc[2] = {0, 0}, glob[2], E;

  PetscFunctionBeginUser;
  if ((sim->steady_tol <= 0.0 && sim->ke_stop <= 0.0) || sim->step % sim->steady_interval) PetscFunctionReturn(0);
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    loc[0] += P->mass[i] * HbsphDot(P->dim, &P->u[i * P->dim], &P->u[i * P->dim]);
    loc[1] += P->mass[i];
  }
  PetscCall(MPIU_Allreduce(loc, glob, 2, MPIU_REAL, MPIU_SUM, sim->comm));
  if (sim->ke_stop > 0.0) {
    const PetscReal ke = 0.5 * glob[0];
    sim->ke_peak       = PetscMax(sim->ke_peak, ke);
    if (sim->step > 0 && ke < sim->ke_stop * sim->ke_peak) {
      sim->at_rest = PETSC_TRUE;
      sim->t_rest  = sim->t;
      sim->steady  = PETSC_TRUE;
      PetscFunctionReturn(0);
    }
  }
  if (sim->steady_tol <= 0.0) PetscFunctionReturn(0);
  E = glob[1] > 0 ? PetscSqrtReal(glob[0] / glob[1]) : 0.0;
  if (sim->steady_window > 0.0) {
    PetscBool closed = (PetscBool)(sim->t - sim->t_window_start >= sim->steady_window * (1.0 - 1e-12));
    sim->E_window_sum += E;
    sim->n_window += 1.0;
    if (closed) {
      E                   = sim->E_window_sum / sim->n_window;
      sim->E_window_sum   = 0.0;
      sim->n_window       = 0.0;
      sim->t_window_start = sim->t;
    } else E = -1.0; /* no new value */
  }
  if (E >= 0.0) {
    if (sim->t_steady_last > 0.0 || sim->step > 0) {
      const PetscReal W = sim->t - sim->t_steady_last;
      sim->rate         = W > 0 ? PetscAbsReal(E - sim->E_steady_last) / (PetscMax(E, PETSC_SMALL) * W) : PETSC_MAX_REAL;
      sim->steady_hits  = (sim->rate < sim->steady_tol && sim->t_steady_last > 0.0) ? sim->steady_hits + 1 : 0;
      if (sim->steady_hits >= 2 && sim->t_steady < 0.0) {
        sim->t_steady  = sim->t;
        sim->averaging = (PetscBool)(sim->steady_average > 0.0);
      }
    }
    sim->t_steady_last = sim->t;
    sim->E_steady_last = E;
  }
  /* steady, once the averaging window after it (-steady_average) has passed too */
  if (sim->t_steady >= 0.0 && sim->t >= sim->t_steady + sim->steady_average * (1.0 - 1e-12)) sim->steady = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* The fields of the present state that the reports and the first time step read (volumes, shear rate and
   viscosity, free-surface classes), from the positions, velocities and densities with their halo current. */
static PetscErrorCode StateFields(HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  PetscFunctionBeginUser;
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  if (sim->terms.viscosity) {
    PetscCall(HbsphUpdateOperatorGeometry(sim));
    PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  }
  if (sim->terms.free_surface) PetscCall(HbsphComputeFreeSurface(sim));
  PetscFunctionReturn(0);
}

/* The elastic energy of the fluid's compression in this process, sum_i m_i e(rho_i) (HbsphEOSElasticEnergy);
   with a free surface only compressions count: it carries no tension (eos_wall.c). */
static PetscReal LocalElasticEnergy(HbsphSim sim)
{
  const HbsphParticles *P = sim->P;
  PetscReal             e = 0.0;

  for (PetscInt i = 0; i < P->n_fluid; i++)
    if (!sim->terms.free_surface || P->rho[i] > sim->eos.rho0) e += P->mass[i] * HbsphEOSElasticEnergy(&sim->eos, P->rho[i]);
  return e;
}

/* K0 and E0, at the start of a run (a restart reads the balance from its checkpoint). */
static PetscErrorCode EnergyBalanceStart(HbsphSim sim)
{
  const PetscReal e = LocalElasticEnergy(sim);

  PetscFunctionBeginUser;
  PetscCall(HbsphSimComputeIntegrals(sim, &sim->energy_ke0, NULL, NULL));
  PetscCall(MPIU_Allreduce(&e, &sim->energy_elastic0, 1, MPIU_REAL, MPIU_SUM, sim->comm));
  PetscFunctionReturn(0);
}

/* The energy balance of a scene driven by gravity, after every accepted step. Gravity does work on the
   flow, W = sum over the steps of dt sum_i m_i g . u_i^{n+1} (the step's advection, x += dt u), and
   the kinetic energy K and the elastic energy of the compression E can grow by no more than W in a fluid
   that dissipates: the excess K + E - K0 - E0 - W stays at or below 0, up to the discretisation's error
   (the time integration; the pairing of the continuity and pressure terms, the walls, delta-SPH and the
   surface's floors are not exactly energy-conserving either). Energy that the flow's equations create
   shows here. The shifting displacements dr move the particles through gravity's potential with nothing to
   balance them: their work sum m g . dr is summed apart. The excess is floored at 0 (its largest value
   from 0 on). One reduction of four numbers per step; scenes without gravity skip it. */
static PetscErrorCode EnergyBalance(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[4] = {0.0, 0.0, 0.0, 0.0}, glob[4];

  PetscFunctionBeginUser;
  if (!sim->scene.gravity) PetscFunctionReturn(0);
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal *u = &P->u[i * d];
    loc[0] += P->mass[i] * sim->dt * HbsphDot(d, sim->body, u);
    if (sim->terms.shifting) loc[1] += P->mass[i] * HbsphDot(d, sim->body, &P->dr[i * d]);
    loc[2] += 0.5 * P->mass[i] * HbsphDot(d, u, u);
  }
  loc[3] = LocalElasticEnergy(sim);
  PetscCall(MPIU_Allreduce(loc, glob, 4, MPIU_REAL, MPIU_SUM, sim->comm));
  sim->energy_work += glob[0];
  sim->energy_shift_work += glob[1];
  sim->energy_work_max   = PetscMax(sim->energy_work_max, sim->energy_work);
  sim->energy_excess_max = PetscMax(sim->energy_excess_max, glob[2] + glob[3] - sim->energy_ke0 - sim->energy_elastic0 - sim->energy_work);
  PetscFunctionReturn(0);
}

/* Undo the step just taken (found to diverge): back to the state at its start. */
static PetscErrorCode UndoStep(HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  PetscFunctionBeginUser;
  PetscCall(PetscArraycpy(P->u, P->uold, P->n_fluid * P->dim));
  PetscCall(PetscArraycpy(P->x, sim->xsave, P->n_fluid * P->dim));
  PetscCall(PetscArraycpy(P->rho, sim->rhosave, P->n_fluid));
  sim->t -= sim->dt;
  sim->step--;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSimRun(HbsphSim sim)
{
  HbsphParticles *P = sim->P;

  PetscFunctionBeginUser;
  if (sim->terms.delta_sph && sim->delta == 0.0) sim->terms.delta_sph = PETSC_FALSE;
  PetscCall(PetscTime(&sim->wall_start));
  PetscCall(HbsphCPUTime(&sim->cpu_start));
  sim->wall_last_progress = sim->wall_start;
  sim->step_last_progress = sim->step;
  if (!sim->restarted) {
    /* The viscosity of the initial state sets the first explicit viscous limit. */
    PetscCall(HbsphHaloUpdate(sim->D, P, P->u, P->dim));
    PetscCall(StateFields(sim));
    sim->amax = PetscSqrtReal(HbsphDot(sim->dim, sim->body, sim->body));
    {
      PetscReal mu = 0.0;
      for (PetscInt i = 0; i < P->n_fluid; i++) mu = PetscMax(mu, P->mu[i]);
      PetscCall(MPIU_Allreduce(&mu, &sim->mumax, 1, MPIU_REAL, MPIU_MAX, sim->comm));
    }
    PetscCall(HbsphOutputSnapshot(sim));
  } else PetscCall(PetscPrintf(sim->comm, "Restarted from %s at step %" PetscInt_FMT ", t = %g\n", sim->restart_file, sim->step, (double)sim->t));
  PetscCall(HbsphReportProgress(sim, PETSC_TRUE));
  if (sim->scene.gravity && !sim->restarted) PetscCall(EnergyBalanceStart(sim));

  PetscCall(PetscLogStagePush(HBSPH_STAGE_TIMELOOP));
  while (sim->t < sim->t_final * (1.0 - 1e-12) && sim->step < sim->max_steps) {
    PetscBool converged = PETSC_FALSE;
    PetscInt  retries   = 0;
    char      why[160];

    if (sim->step > 0 || sim->restarted) PetscCall(UpdateNeighbourhood(sim, sim->force_rebuild));
    sim->force_rebuild = PETSC_FALSE;
    PetscCall(HbsphSimComputeDt(sim));
    sim->dt = PetscMin(sim->dt * sim->dt_scale, sim->t_final - sim->t);
    for (;;) {
      PetscCall(Step(sim, &converged));
      if (converged) break;
      if (retries >= sim->max_retries || sim->dt_fixed > 0.0) break;
      retries++;
      sim->dt *= 0.5;
      PetscCall(PetscPrintf(sim->comm, "step %" PetscInt_FMT ": viscous solve failed; retry %" PetscInt_FMT " of %" PetscInt_FMT " with dt = %g\n", sim->step, retries, sim->max_retries, (double)sim->dt));
    }
    if (!converged) {
      PetscCall(PetscSNPrintf(sim->stop_reason, sizeof(sim->stop_reason), "viscous solve failed at step %" PetscInt_FMT ", t = %g, dt = %g after %" PetscInt_FMT " retries (the explicit viscous limit here is about %g)", sim->step, (double)sim->t, (double)sim->dt, retries, (double)(sim->cvisc * sim->eos.rho0 * sim->h * sim->h / PetscMax(sim->mumax, PETSC_SMALL))));
      break;
    }
    sim->dt_scale = retries ? sim->dt_scale * PetscPowRealInt(0.5, retries) : PetscMin(1.0, 1.25 * sim->dt_scale);
    sim->t += sim->dt;
    sim->step++;
    PetscCall(StepDiagnostics(sim));
    PetscCall(CheckState(sim, why, sizeof(why)));
    if (why[0]) {
      PetscCall(PetscSNPrintf(sim->stop_reason, sizeof(sim->stop_reason), "diverged at step %" PetscInt_FMT ", t = %g, dt = %g: %s", sim->step, (double)sim->t, (double)sim->dt, why));
      PetscCall(UndoStep(sim));
      break;
    }
    for (PetscInt i = 0; i < P->n_fluid * P->dim; i++) P->du[i] = P->u[i] - P->uold[i];
    PetscCall(EnergyBalance(sim));
    sim->dt_prev = sim->dt;
    if (sim->dt < sim->dt_floor) {
      PetscCall(PetscSNPrintf(sim->stop_reason, sizeof(sim->stop_reason), "diverged: time step %g fell below -dt_floor %g at step %" PetscInt_FMT ", t = %g", (double)sim->dt, (double)sim->dt_floor, sim->step, (double)sim->t));
      break;
    }
    if (sim->stop_signal) {
      PetscCall(PetscSNPrintf(sim->stop_reason, sizeof(sim->stop_reason), "interrupted by signal %d at step %" PetscInt_FMT ", t = %g", sim->stop_signal, sim->step, (double)sim->t));
      break;
    }
    if (sim->scene.monitor) PetscCall(sim->scene.monitor(sim));
    if (sim->output_interval > 0 && sim->step % sim->output_interval == 0) PetscCall(HbsphOutputSnapshot(sim));
    if (sim->checkpoint_interval > 0 && sim->step % sim->checkpoint_interval == 0) PetscCall(HbsphCheckpointWrite(sim));
    PetscCall(HbsphReportProgress(sim, PETSC_FALSE));
    PetscCall(CheckSteady(sim));
    if (sim->steady) break;
  }
  PetscCall(PetscLogStagePop());
  /* A run that stops early leaves a checkpoint of its last good state; so does a checkpointing run. */
  if ((sim->stop_reason[0] || sim->checkpoint_interval > 0) && sim->checkpoint_step != sim->step) PetscCall(HbsphCheckpointWrite(sim));
  /* Fields of the final state for the reports (shear rate, viscosity), with the ghosts' positions and
     velocities brought up to date (the loop refreshes positions at the start of the next step). */
  PetscCall(HbsphHaloUpdatePositions(sim->D, P));
  PetscCall(HbsphNeighboursUpdateKernel(sim->N, P, &sim->kernel));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->u, P->dim));
  PetscCall(HbsphHaloUpdate(sim->D, P, P->rho, 1)); /* the last step changed rho: the ghosts' too */
  PetscCall(StateFields(sim));
  PetscCall(HbsphReportProgress(sim, PETSC_TRUE));
  PetscCall(HbsphOutputSnapshot(sim));
  PetscFunctionReturn(0);
}
