/* The simulation object and the interfaces of hbsph's modules. */
#pragma once
#include <petscsnes.h>
#include <hbsph/kernel.h>
#include <hbsph/eos.h>
#include <hbsph/rheology.h>
#include <hbsph/viscous_pair.h>
#include <hbsph/operators.h>
#include <hbsph/shear.h>
#include <hbsph/particles.h>
#include <hbsph/domain.h>
#include <hbsph/neighbours.h>
#include <hbsph/log_events.h>

typedef struct _n_HbsphSim *HbsphSim;

typedef enum { HBSPH_VISCOUS_EXPLICIT, HBSPH_VISCOUS_IMPLICIT } HbsphViscousScheme;
typedef enum { HBSPH_VISC_SOLVER_FIXEDPOINT, HBSPH_VISC_SOLVER_JACOBI, HBSPH_VISC_SOLVER_PICARD, HBSPH_VISC_SOLVER_NEWTON, HBSPH_VISC_SOLVER_JFNK, HBSPH_VISC_SOLVER_ANDERSON, HBSPH_VISC_SOLVER_NGMRES } HbsphViscSolverPreset;
extern const char *const HbsphViscSolverPresets[];
/* The Jacobian the Newton-type presets hand to SNES (-visc_jacobian): the Picard matrix, the exact one as
   a product of its pieces or assembled, or matrix-free differences of the residual (-snes_mf_operator) */
typedef enum { HBSPH_VISC_JACOBIAN_PICARD, HBSPH_VISC_JACOBIAN_EXACT, HBSPH_VISC_JACOBIAN_ASSEMBLED, HBSPH_VISC_JACOBIAN_MF } HbsphViscJacobianType;
extern const char *const HbsphViscJacobianTypes[];
extern const char *const HbsphViscousSchemes[];
extern const char *const HbsphViscosityMeans[];
typedef enum { HBSPH_WALL_VISC_SHEPARD, HBSPH_WALL_VISC_PAIR } HbsphWallViscosity;
extern const char *const HbsphWallViscosities[];
typedef enum { HBSPH_INTEGRATOR_SYMPLECTIC, HBSPH_INTEGRATOR_EULER } HbsphIntegrator;
extern const char *const HbsphIntegrators[];
/* The velocity whose divergence gives D rho/Dt when particles shift (-shift_continuity): the particles'
   transport velocity u + dr/dt (the density follows the particle arrangement) or the flow velocity u alone
   (Sun et al. 2017's delta+-SPH) */
typedef enum { HBSPH_SHIFT_CONTINUITY_TRANSPORT, HBSPH_SHIFT_CONTINUITY_FLOW } HbsphShiftContinuity;
extern const char *const HbsphShiftContinuities[];
extern const char *const HbsphWallVelocities[]; /* HbsphWallVelocity, operators.h */
extern const char *const HbsphShearGradients[];
extern const char *const HbsphShearRateKinds[];
extern const char *const HbsphShearNorms[]; /* HbsphShearNorm, shear.h */
extern const char *const HbsphViscOperators[];
typedef enum { HBSPH_OPERATORS_PAPER, HBSPH_OPERATORS_ACCURATE } HbsphOperatorSet;
extern const char *const HbsphOperatorSets[];

/* The terms a scene needs; the time loop computes only those. A scene sets them whole, naming those it
   needs in a compound literal (the others are off). */
typedef struct {
  PetscBool continuity;   /* D rho / Dt from the velocity divergence */
  PetscBool delta_sph;    /* the diffusive term of delta-SPH (needs the renormalised density gradient) */
  PetscBool pressure;     /* pressure acceleration from the Tait EOS */
  PetscBool body_force;   /* constant body force per unit mass */
  PetscBool viscosity;    /* generalised-Newtonian viscous term */
  PetscBool walls;        /* ghost-particle walls (wall pressure) */
  PetscBool shifting;     /* particle shifting (include/hbsph/shifting.h): scenes whose particles mix */
  PetscBool free_surface; /* free-surface detection and its treatment in delta-SPH and shifting (free_surface.c) */
} HbsphTerms;

#include <hbsph/scene.h>

typedef struct _n_HbsphViscousSolver   *HbsphViscousSolver;
typedef struct _n_HbsphViscousJacobian *HbsphViscousJacobian;

/* The work of the implicit viscous solves in this process (a restarted run counts from its restart):
   counts, and seconds from the log events of the time-loop stage. */
typedef struct {
  PetscInt64     solves;     /* viscous solves (one per time step, plus retries) */
  PetscInt64     residuals;  /* residual evaluations (also those of matrix-free products) */
  PetscInt64     assemblies; /* Picard (and exact Jacobian) assemblies */
  PetscInt64     assemblies_from_record; /* exact assemblies from the last residual's pair terms (-visc_pair_record) */
  PetscInt64     pc_setups;  /* set-ups of the scalar preconditioner */
  PetscInt64     ksp_its;    /* Krylov iterations */
  PetscInt64     continuation_stages; /* solves of the continuation in the regularisation (-visc_continuation) */
  PetscInt64     smoother_switches;   /* switches of the scalar AMG to SOR smoothing after a failed linear solve (0 or 1) */
  PetscInt64     picard_fallbacks;    /* Picard fall-backs after a failed Newton solve (-visc_picard_fallback), the failed ones included */
  PetscInt64     stagnations;         /* solves stopped by the stagnation test (-visc_stagnation_its) */
  PetscLogDouble t_residual, t_assembly, t_pc_setup, t_ksp, t_solve;
} HbsphViscousWork;

/* The state a set-up of the viscous step's scalar preconditioner was built from, for a bitwise restart
   (src/checkpoint.c): the owned particles' positions, velocities (of fluid particles: the iterate the Picard
   matrix was assembled at), densities and volumes, the step and the regularisation (a continuation stage
   changes it). The arrays belong to the solver (HbsphViscousSolverGetState) or to the caller
   (HbsphViscousSolverSetState). */
typedef struct {
  PetscBool  have;
  PetscInt   n;                     /* owned particles */
  PetscReal *x, *u, *rho, *vol;     /* n * dim, n * dim, n, n */
  PetscReal  dt, gamma0, m;
  PetscBool  exact;                 /* As assembled by the exact Jacobian's pass (else the Picard pass) */
} HbsphViscousSetup;

/* The viscous solver's state across time steps: the set-up that built the scalar AMG hierarchy of this
   layout (its interpolation is kept: -scalar_pc_gamg_reuse_interpolation) and the latest set-up (the
   preconditioner kept across steps, -visc_pc_max_age), their flags, and the smoother switch. */
typedef struct {
  HbsphViscousSetup first, last;
  PetscInt          preset, jacobian; /* the writer's -visc_solver and -visc_jacobian: replayed only into the same */
  PetscInt          pc_step;
  PetscBool         pc_valid, pc_weak, sor_smoother, sor_retried;
} HbsphViscousSolverState;

struct _n_HbsphSim {
  MPI_Comm    comm;
  PetscMPIInt rank, size;
  PetscInt    dim;

  /* discretisation and physics */
  PetscReal           dx, h, skin;
  HbsphKernel         kernel;
  HbsphEOS            eos;
  char                rheology_name[64];
  HbsphRheologyFn     mu_fn;
  HbsphRheologyParams rheo;
  PetscReal           tau_yield; /* the yield stress of the chosen model (0 for newtonian and power_law) */
  HbsphViscosityMean  visc_mean;
  HbsphWallViscosity  wall_visc;
  HbsphWallVelocity   wall_vel;
  PetscBool           slip_walls;    /* the scene makes free-slip wall particles (HBSPH_KIND_SLIP_WALL): the paper's pair loops take their branch */
  PetscReal           wall_beta_max; /* cap of the Morris factor */
  HbsphOperatorSet    operators;     /* the preset the four operator options below default to */
  HbsphShearGradient  shear_gradient;
  HbsphShearRateKind  shear_rate;
  HbsphShearNorm      shear_norm;    /* -shear_rate_norm: sqrt(2 D:D) or sqrt(G:G) (shear.h) */
  HbsphViscOperator   visc_op;
  PetscBool           need_R;        /* the gradient matrix R_i differs from I (corrected gradient, quadratic walls) */
  PetscInt            wall_layers;   /* rows of wall (ghost) particles a scene puts behind each wall surface */
  PetscReal           eta2;  /* (eta h)^2 in the viscous denominator */
  PetscReal           delta; /* delta-SPH coefficient */
  PetscReal           shift_R, shift_max; /* particle shifting: weight of close pairs, cap in dx */
  HbsphShiftContinuity shift_continuity;  /* -shift_continuity: the velocity of D rho/Dt under shifting */
  PetscReal           body[HBSPH_MAX_DIM];
  PetscReal           gravity; /* g of the gravity-driven scenes (-gravity; 0 for the others), body = g scene.gravity_dir */
  HbsphTerms          terms;
  HbsphScene          scene;

  /* time stepping */
  HbsphViscousScheme    scheme;
  HbsphIntegrator       integrator;
  HbsphViscSolverPreset visc_preset;
  PetscReal          theta;
  PetscReal          t, t_final, dt, dt_prev, dt_fixed, cfl, cforce, cvisc, dt_floor, steady_tol;
  PetscInt           step, max_steps, max_retries;
  PetscReal          umax, amax, mumax, rate; /* diagnostics of the last step; rate: steady criterion */
  PetscReal          rho_band;                /* stop when |rho/rho0 - 1| exceeds this */
  PetscReal          mach_max;                /* stop when the largest fluid speed exceeds this times c0 */
  PetscBool          dt_visc_limit;           /* include C_v rho0 h^2/mu_max in the time-step rule */
  PetscReal          dt_scale;                /* reduction of dt after failed solves, recovering over steps */
  PetscReal         *xsave, *rhosave;         /* the last good state (with P->uold) */
  PetscInt           cap_save;
  PetscInt           steady_interval, steady_hits;
  PetscReal          t_steady_last, E_steady_last;
  PetscReal          steady_window;   /* > 0: compare the means of E over windows of this length (s) */
  PetscReal          E_window_sum, n_window, t_window_start; /* the window being summed */
  PetscBool          steady;
  PetscReal          steady_average;  /* after steady state, run this much longer while scenes average their reports */
  PetscReal          t_steady;        /* when the steady criterion was met (-1: not yet) */
  PetscBool          averaging;       /* in the averaging window after steady state */
  PetscReal          ke_stop;         /* stop at rest: kinetic energy below this fraction of its peak (-ke_stop; 0 off) */
  PetscReal          ke_peak, t_rest; /* the largest kinetic energy seen so far; when the run came to rest (-1: not yet) */
  PetscBool          at_rest;
  /* The energy balance of the scenes driven by gravity (timeloop.c EnergyBalance; checkpointed): the work of
     gravity on the flow and on the shifting displacements, the kinetic and elastic energy at the start, the
     largest excess K + E - K0 - E0 - W of the energy over that work, and the largest W. */
  PetscReal          energy_work, energy_shift_work, energy_ke0, energy_elastic0, energy_excess_max, energy_work_max;

  /* parallel particles */
  HbsphParticles     *P;
  HbsphDomain        *D;
  HbsphNeighbours    *N;
  PetscBool           lists_changed; /* neighbour lists rebuilt since the last matrix set-up */
  HbsphViscousSolver  vs;

  /* output and reports */
  char           output_dir[PETSC_MAX_PATH_LEN];
  PetscInt       output_interval, progress_interval, snapshots_written;
  PetscBool      output_overwrite, allow_unused_options;
  PetscInt       checkpoint_interval, checkpoint_step;
  char           restart_file[PETSC_MAX_PATH_LEN], last_checkpoint[PETSC_MAX_PATH_LEN];
  PetscBool      restarted, force_rebuild;
  int            stop_signal;
  PetscLogDouble wall_start, wall_last_progress;
  PetscLogDouble cpu_start; /* process CPU time at the start of the time loop (HbsphCPUTime) */
  PetscReal      wall_agreed; /* elapsed wall time, max over ranks, from the last step's diagnostics */
  PetscInt64     snes_its, ksp_its, solves, n_fluid_global, n_total_global;
  PetscReal      err_l2, err_linf;
  PetscInt       n_hist, cap_hist;
  PetscReal     *hist; /* (wall seconds, t, err_l2) triples */
  PetscInt       step_last_progress;
  char           stop_reason[256];
};

/* The pair viscosity mu_ij of fluid particle i and neighbour j (PHYSICS.md "Walls"): a wall's viscosity
   is the Shepard average of the fluid next to it (shepard, set by HbsphComputeShearRate), or that of the
   fluid particle it interacts with (pair: mu_ij = mu_i). Shared by the residual and the matrix. */
static inline PetscReal HbsphPairViscosity(HbsphSim sim, PetscInt i, PetscInt j)
{
  const HbsphParticles *P = sim->P;
  if (!HbsphIsFluid(P, j) && sim->wall_visc == HBSPH_WALL_VISC_PAIR) return P->mu[i];
  return HbsphViscosityPairMean(sim->visc_mean, P->mu[i], P->mu[j]);
}

/* beta of fluid particle i and wall particle j: the wall shows i the velocity u_j with
   u_i - u_j = beta (u_i - U_j), U_j the wall particle's prescribed velocity (P->u); beta = 1 for walls
   that carry their own velocity (-wall_velocity zero), HbsphMorrisBeta for Morris's extrapolation, with
   d_i the distance of i from the tangent plane of j's wall surface (HbsphWallPlaneDistance). Shared by the
   shear rate, the residual, the matrix and the tests. For no-slip walls only: every caller takes a
   free-slip wall (HBSPH_KIND_SLIP_WALL) apart first, whose difference is the normal one of
   HbsphSlipWallDifference (not scalar: HbsphViscousJacobian keeps it as N, added to the Picard operator and
   the exact Jacobian). */
static inline PetscReal HbsphWallBeta(HbsphSim sim, PetscInt i, PetscInt j)
{
  const HbsphParticles *P = sim->P;
  const PetscInt        d = P->dim;
  if (sim->wall_vel == HBSPH_WALL_VEL_ZERO) return 1.0;
  return HbsphMorrisBeta(HbsphWallPlaneDistance(d, &P->wnormal[j * d], P->woffset[j], &P->x[i * d]), P->wdist[j], sim->wall_beta_max);
}

/* The geometry of fluid particle i and wall particle j the wall extrapolations use: d_i, i's distance from
   the tangent plane of j's wall surface (HbsphWallPlaneDistance), d_j = j's distance behind the surface,
   and n, the surface's normal into the fluid (-wnormal_j). */
static inline PetscReal HbsphWallPairGeometry(HbsphSim sim, PetscInt i, PetscInt j, PetscReal *n)
{
  const HbsphParticles *P = sim->P;
  const PetscInt        d = P->dim;
  for (PetscInt k = 0; k < d; k++) n[k] = -P->wnormal[j * d + k];
  return HbsphWallPlaneDistance(d, &P->wnormal[j * d], P->woffset[j], &P->x[i * d]);
}

/* f of the wall difference u_j - u_i = -f (u_i - U_j) (+ G_i v for quadratic walls), operators.h:
   1 for walls with their own velocity, beta Morris, beta^2 quadratic (no-slip walls, HbsphWallBeta). */
static inline PetscReal HbsphWallFactor(HbsphSim sim, PetscInt i, PetscInt j)
{
  return HbsphWallDiffFactor(sim->wall_vel, HbsphWallBeta(sim, i, j));
}

/* operators.c: the per-step matrices of the operator options (R_i, n_i, A_i, s1_i, the interpolation of
   -shear_gradient deconvolved), from positions, volumes and densities; call whenever those change (once
   per step after the volumes). */
PetscErrorCode HbsphUpdateOperatorGeometry(HbsphSim sim);

/* The wall geometry of the local wall particles (owned and ghosts) from the scene: distance to the wall
   surface, its normal and the tangent plane's offset. Walls do not move, so once per rebuild. */
PetscErrorCode HbsphUpdateWallGeometry(HbsphSim sim);
/* Rebuild decomposition, halo, neighbour lists, kernel factors and wall geometry. */
PetscErrorCode HbsphSimRebuild(HbsphSim sim);

/* sim.c */
PetscErrorCode HbsphSimCreate(MPI_Comm comm, HbsphSim *sim);
PetscErrorCode HbsphSimSetFromOptions(HbsphSim sim);
PetscErrorCode HbsphSimSetUp(HbsphSim sim);
PetscErrorCode HbsphSimDestroy(HbsphSim *sim);
PetscErrorCode HbsphSimView(HbsphSim sim, PetscViewer viewer);

/* rheology.c */
PetscErrorCode HbsphRheologyRegisterAll(void);
PetscErrorCode HbsphRheologyFinalizePackage(void);
extern PetscFunctionList HbsphRheologyList;
extern const char *const HbsphRheologyNames; /* "herschel_bulkley, bingham, ...": the registered models */
PetscErrorCode HbsphComputeShearRate(HbsphSim sim, const PetscReal *u, PetscReal *G);
PetscErrorCode HbsphComputeVelocityGradient(HbsphSim sim, const PetscReal *u, PetscReal *G);
/* eos_wall.c */
PetscErrorCode HbsphComputePressure(HbsphSim sim);
/* continuity.c */
PetscErrorCode HbsphComputeDensityGradient(HbsphSim sim);
PetscErrorCode HbsphComputeContinuity(HbsphSim sim, const PetscReal *u);
/* pressure.c */
PetscErrorCode HbsphComputePressureAcceleration(HbsphSim sim);
/* free_surface.c */
PetscErrorCode HbsphComputeFreeSurface(HbsphSim sim);
/* shifting.c */
PetscErrorCode HbsphComputeShift(HbsphSim sim);
/* viscous.c: the viscous acceleration of the explicit step (the operator options' symmetric pair terms once
   per pair of owned fluid particles), and the implicit residual's (every pair from both rows, optionally
   recording the pair terms) */
PetscErrorCode HbsphComputeViscousAcceleration(HbsphSim sim, const PetscReal *u, PetscReal *av);
PetscErrorCode HbsphComputeViscousAccelerationRecord(HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *c, PetscReal *gq);
/* viscous_solver.c */
PetscErrorCode HbsphViscousSolverCreate(HbsphSim sim, HbsphViscousSolver *vs);
PetscErrorCode HbsphViscousSolverDestroy(HbsphViscousSolver *vs);
PetscErrorCode HbsphViscousSolverSolve(HbsphViscousSolver vs, PetscBool *converged);
PetscErrorCode HbsphViscousSolverPrepare(HbsphViscousSolver vs);
PetscErrorCode HbsphViscousSolverGetObjects(HbsphViscousSolver vs, SNES *snes, Vec *U, Vec *B, Mat *A);
/* The Picard operator the SNES takes for the Picard preset: A = As (x) I, or with free-slip walls the shell A + N */
PetscErrorCode HbsphViscousSolverGetPicardOperator(HbsphViscousSolver vs, Mat *Jp);
PetscErrorCode HbsphViscousSolverGetState(HbsphViscousSolver vs, HbsphViscousSolverState *state);
PetscErrorCode HbsphViscousSolverSetState(HbsphViscousSolver vs, const HbsphViscousSolverState *state);
PetscErrorCode HbsphViscousSolverGetJacobian(HbsphViscousSolver vs, HbsphViscousJacobian *jac, const PetscReal **G);
PetscErrorCode HbsphViscousSolverGetWork(HbsphViscousSolver vs, HbsphViscousWork *work);
PetscErrorCode HbsphViscousSolverGetJacobianType(HbsphViscousSolver vs, HbsphViscJacobianType *type);
PetscErrorCode HbsphViscousSolverGetRtolChange(HbsphViscousSolver vs, PetscBool *rtol_change); /* -visc_rtol_change */
PetscErrorCode HbsphViscousSolverGetStagnation(HbsphViscousSolver vs, PetscInt *its, PetscReal *ratio); /* -visc_stagnation_its, _ratio */
PetscErrorCode HbsphViscousSolverGetPairRecord(HbsphViscousSolver vs, PetscBool *pair_record); /* -visc_pair_record, where it applies */
/* viscous_jacobian.c */
PetscErrorCode HbsphViscousJacobianCreate(HbsphSim sim, PetscBool exact, HbsphViscousJacobian *jac);
PetscErrorCode HbsphViscousJacobianDestroy(HbsphViscousJacobian *jac);
PetscErrorCode HbsphViscousJacobianSetUp(HbsphViscousJacobian jac);
PetscErrorCode HbsphViscousJacobianAssemblePicard(HbsphViscousJacobian jac);
PetscErrorCode HbsphViscousJacobianAssembleExact(HbsphViscousJacobian jac, const PetscReal *G, PetscBool from_record);
PetscErrorCode HbsphViscousJacobianMult(HbsphViscousJacobian jac, Vec x, Vec y);
PetscErrorCode HbsphViscousJacobianGetAssembled(HbsphViscousJacobian jac, Mat *J);
PetscErrorCode HbsphViscousJacobianGetPicard(HbsphViscousJacobian jac, Mat *As, Mat *A);
/* Free-slip walls (sim->slip_walls): y += N x, their pair terms' normal part that the scalar Picard matrix
   leaves out (the Picard operator is then A + N, a shell). */
PetscErrorCode HbsphViscousJacobianSlipMultAdd(HbsphViscousJacobian jac, Vec x, Vec y);
PetscErrorCode HbsphViscousJacobianSetRecord(HbsphViscousJacobian jac, PetscBool record);
PetscErrorCode HbsphViscousJacobianGetRecord(HbsphViscousJacobian jac, PetscBool *record);
PetscErrorCode HbsphViscousJacobianGetRecordArrays(HbsphViscousJacobian jac, PetscReal **c, PetscReal **gq);
/* timeloop.c */
PetscErrorCode HbsphSimRun(HbsphSim sim);
PetscErrorCode HbsphSimComputeDt(HbsphSim sim);
/* report.c */
PetscErrorCode HbsphSimComputeError(HbsphSim sim, PetscReal *l2, PetscReal *linf);
PetscErrorCode HbsphSimComputeIntegrals(HbsphSim sim, PetscReal *ke, PetscReal *umax, PetscReal *unyielded);
PetscErrorCode HbsphReportProgress(HbsphSim sim, PetscBool force);
PetscErrorCode HbsphReportWrite(HbsphSim sim);
/* checkpoint.c */
PetscErrorCode HbsphCheckpointWrite(HbsphSim sim);
PetscErrorCode HbsphCheckpointRead(HbsphSim sim, const char file[]);
PetscErrorCode HbsphCheckpointPrimeSolver(HbsphSim sim);
PetscErrorCode HbsphSignalsInstall(void);
int            HbsphSignalPending(void);
/* output.c */
PetscErrorCode HbsphOutputPrepare(HbsphSim sim);
PetscErrorCode HbsphOutputSnapshot(HbsphSim sim);
PetscErrorCode HbsphOutputFinalize(HbsphSim sim);
PetscErrorCode HbsphViscousSolverGetSNESType(HbsphViscousSolver vs, SNESType *type);
PetscErrorCode HbsphSimCheckOptionsUsed(HbsphSim sim);
