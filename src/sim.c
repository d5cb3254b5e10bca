/* The simulation object: options (each validated where it is read), set-up and the run summary. */
#include <hbsph/hbsph.h>
#include <hbsph/viscous_terms.h>
#include <hbsph/errors.h>
#include <string.h>

const char *const HbsphViscousSchemes[] = {"explicit", "implicit", "HbsphViscousScheme", "HBSPH_VISCOUS_", NULL};
const char *const HbsphViscosityMeans[] = {"arithmetic", "harmonic", "HbsphViscosityMean", "HBSPH_VISC_MEAN_", NULL};
const char *const HbsphWallViscosities[] = {"shepard", "pair", "HbsphWallViscosity", "HBSPH_WALL_VISC_", NULL};
const char *const HbsphWallVelocities[]  = {"zero", "morris", "quadratic", "HbsphWallVelocity", "HBSPH_WALL_VEL_", NULL};
const char *const HbsphShearGradients[]  = {"sph", "corrected", "deconvolved", "HbsphShearGradient", "HBSPH_GRADIENT_", NULL};
const char *const HbsphShearRateKinds[]  = {"particle", "pair", "HbsphShearRateKind", "HBSPH_SHEAR_RATE_", NULL};
const char *const HbsphShearNorms[]      = {"strain", "gradient", "HbsphShearNorm", "HBSPH_SHEAR_NORM_", NULL};
const char *const HbsphViscOperators[]   = {"morris", "normalised", "consistent", "HbsphViscOperator", "HBSPH_VISC_OP_", NULL};
const char *const HbsphOperatorSets[]    = {"paper", "accurate", "HbsphOperatorSet", "HBSPH_OPERATORS_", NULL};
const char *const HbsphIntegrators[]     = {"symplectic", "euler", "HbsphIntegrator", "HBSPH_INTEGRATOR_", NULL};
const char *const HbsphShiftContinuities[] = {"transport", "flow", "HbsphShiftContinuity", "HBSPH_SHIFT_CONTINUITY_", NULL};

PetscErrorCode HbsphSimCreate(MPI_Comm comm, HbsphSim *sim)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphLogEventsRegister());
  PetscCall(HbsphSceneRegisterAll());
  PetscCall(HbsphRheologyRegisterAll());
  PetscCall(PetscNew(sim));
  (*sim)->comm = comm;
  PetscCallMPI(MPI_Comm_rank(comm, &(*sim)->rank));
  PetscCallMPI(MPI_Comm_size(comm, &(*sim)->size));
  PetscFunctionReturn(0);
}

#define CHECK_POSITIVE(opt, v) PetscCheck((v) > 0.0, sim->comm, PETSC_ERR_USER_INPUT, opt " %g is out of range: allowed > 0", (double)(v))
#define CHECK_NONNEG(opt, v)   PetscCheck((v) >= 0.0, sim->comm, PETSC_ERR_USER_INPUT, opt " %g is out of range: allowed >= 0", (double)(v))

PetscErrorCode HbsphSimSetFromOptions(HbsphSim sim)
{
  char                scene_name[64] = "poiseuille";
  PetscBool           set;
  PetscReal           c0 = 0.0, m = 0.0, skin, eta;

  PetscFunctionBeginUser;
  PetscOptionsBegin(sim->comm, NULL, "hbsph: SPH for Herschel-Bulkley fluids", "hbsph");
  PetscCall(PetscOptionsFList("-scene", "Scene to run (each scene's own options are listed below under its name)", "HbsphSceneRegister", HbsphSceneList, scene_name, scene_name, sizeof(scene_name), &set));
  sim->dim = 2;
  PetscCall(PetscOptionsInt("-dim", "Spatial dimension", "", sim->dim, &sim->dim, NULL));
  PetscCheck(sim->dim == 2 || sim->dim == 3, sim->comm, PETSC_ERR_USER_INPUT, "-dim %" PetscInt_FMT " is out of range: allowed 2 or 3", sim->dim);

  /* Fluid */
  sim->eos.rho0 = 1.0;
  PetscCall(PetscOptionsReal("-rho0", "Reference density (kg/m^d)", "", sim->eos.rho0, &sim->eos.rho0, NULL));
  CHECK_POSITIVE("-rho0", sim->eos.rho0);
  PetscCall(PetscOptionsReal("-c0", "Artificial speed of sound (m/s); default 10 times the scene's velocity scale", "", c0, &c0, &set));
  PetscCheck(!set || c0 > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-c0 %g is out of range: allowed > 0", (double)c0);
  sim->eos.gamma = 7.0;
  PetscCall(PetscOptionsReal("-eos_gamma", "Tait exponent", "", sim->eos.gamma, &sim->eos.gamma, NULL));
  PetscCheck(sim->eos.gamma >= 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-eos_gamma %g is out of range: allowed >= 1", (double)sim->eos.gamma);

  PetscCall(PetscStrncpy(sim->rheology_name, "herschel_bulkley", sizeof(sim->rheology_name)));
  PetscCall(PetscOptionsFList("-rheology", "Rheology model", "", HbsphRheologyList, sim->rheology_name, sim->rheology_name, sizeof(sim->rheology_name), NULL));
  PetscCall(PetscFunctionListFind(HbsphRheologyList, sim->rheology_name, &sim->mu_fn));
  PetscCheck(sim->mu_fn, sim->comm, PETSC_ERR_USER_INPUT, "-rheology %s is unknown: allowed %s", sim->rheology_name, HbsphRheologyNames);
  sim->rheo.k = 0.5;
  PetscCall(PetscOptionsReal("-hb_k", "Consistency k (Pa s^n); the viscosity of a Newtonian fluid", "", sim->rheo.k, &sim->rheo.k, NULL));
  CHECK_POSITIVE("-hb_k", sim->rheo.k);
  sim->rheo.n = 0.5;
  PetscCall(PetscOptionsReal("-hb_n", "Flow index n", "", sim->rheo.n, &sim->rheo.n, NULL));
  CHECK_POSITIVE("-hb_n", sim->rheo.n);
  sim->rheo.tau0 = 0.5;
  PetscCall(PetscOptionsReal("-hb_tau0", "Yield stress tau0 (Pa)", "", sim->rheo.tau0, &sim->rheo.tau0, NULL));
  CHECK_NONNEG("-hb_tau0", sim->rheo.tau0);
  sim->rheo.gamma0 = 1e-3;
  PetscCall(PetscOptionsReal("-hb_gamma0", "Regularisation shear rate gd0 (1/s)", "", sim->rheo.gamma0, &sim->rheo.gamma0, NULL));
  CHECK_POSITIVE("-hb_gamma0", sim->rheo.gamma0);
  m = 1.0 / sim->rheo.gamma0;
  PetscCall(PetscOptionsReal("-papanastasiou_m", "Papanastasiou exponent m (s); default 1/gd0", "", m, &m, NULL));
  CHECK_POSITIVE("-papanastasiou_m", m);
  sim->rheo.m = m;
  HbsphRheologyEffective(sim->mu_fn, &sim->rheo, NULL, &sim->tau_yield);

  /* Discretisation */
  skin = 0.3;
  PetscCall(PetscOptionsReal("-skin", "Verlet skin, in particle spacings: neighbour lists and halos are rebuilt when a particle has moved half of it", "", skin, &skin, NULL));
  CHECK_NONNEG("-skin", skin);
  sim->delta = 0.1;
  PetscCall(PetscOptionsReal("-delta_sph", "delta-SPH diffusion coefficient delta (0 turns the term off)", "", sim->delta, &sim->delta, NULL));
  CHECK_NONNEG("-delta_sph", sim->delta);
  eta = 0.01;
  PetscCall(PetscOptionsReal("-visc_eta", "eta/h in the viscous term's r^2 + eta^2", "", eta, &eta, NULL));
  CHECK_POSITIVE("-visc_eta", eta);
  sim->visc_mean = HBSPH_VISC_MEAN_ARITHMETIC;
  PetscCall(PetscOptionsEnum("-visc_mean", "Pair mean of the effective viscosity", "", HbsphViscosityMeans, (PetscEnum)sim->visc_mean, (PetscEnum *)&sim->visc_mean, NULL));
  sim->wall_visc = HBSPH_WALL_VISC_SHEPARD;
  PetscCall(PetscOptionsEnum("-wall_viscosity", "Viscosity of wall particles: Shepard average of the fluid next to them (PHYSICS.md's reference), or that of the interacting fluid particle", "", HbsphWallViscosities, (PetscEnum)sim->wall_visc, (PetscEnum *)&sim->wall_visc, NULL));
  sim->wall_layers = 3;
  PetscCall(PetscOptionsInt("-wall_layers", "Rows of wall (ghost) particles behind each wall surface (scenes with walls)", "", sim->wall_layers, &sim->wall_layers, NULL));
  PetscCheck(sim->wall_layers >= 3, sim->comm, PETSC_ERR_USER_INPUT, "-wall_layers %" PetscInt_FMT " is out of range: allowed >= 3 (the kernel reaches 3 dx)", sim->wall_layers);

  /* Time stepping */
  sim->scheme = HBSPH_VISCOUS_IMPLICIT;
  PetscCall(PetscOptionsEnum("-viscous_scheme", "Viscous term: explicit or implicit (SNES)", "", HbsphViscousSchemes, (PetscEnum)sim->scheme, (PetscEnum *)&sim->scheme, NULL));
  sim->visc_preset = HBSPH_VISC_SOLVER_NEWTON;
  PetscCall(PetscOptionsEnum("-visc_solver", "Preset of SNES/KSP/PC choices of the implicit step (any -snes_, -ksp_, -pc_ option overrides it)", "", HbsphViscSolverPresets, (PetscEnum)sim->visc_preset, (PetscEnum *)&sim->visc_preset, NULL));
  sim->integrator = HBSPH_INTEGRATOR_SYMPLECTIC;
  PetscCall(PetscOptionsEnum("-time_integrator", "Density update of the explicit step: symplectic (D rho/Dt from the new velocity: the acoustic waves keep their energy) or euler (from the velocity at the start of the step, hbsph 0.1: they grow unless the viscosity damps them)", "", HbsphIntegrators, (PetscEnum)sim->integrator, (PetscEnum *)&sim->integrator, NULL));
  sim->theta = 1.0;
  PetscCall(PetscOptionsReal("-visc_theta", "Implicit weight theta of the viscous step: 1/2 trapezoidal (the paper), 1 backward Euler", "", sim->theta, &sim->theta, NULL));
  PetscCheck(sim->theta >= 0.5 && sim->theta <= 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_theta %g is out of range: allowed [0.5, 1]", (double)sim->theta);
  sim->t_final = 20.0;
  PetscCall(PetscOptionsReal("-t_final", "Final time (s)", "", sim->t_final, &sim->t_final, NULL));
  CHECK_POSITIVE("-t_final", sim->t_final);
  sim->max_steps = PETSC_MAX_INT;
  PetscCall(PetscOptionsInt("-max_steps", "Maximum number of time steps", "", sim->max_steps, &sim->max_steps, NULL));
  PetscCheck(sim->max_steps >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-max_steps %" PetscInt_FMT " is out of range: allowed >= 0", sim->max_steps);
  sim->cfl = 0.25;
  PetscCall(PetscOptionsReal("-cfl", "Convective (acoustic) Courant number C_cfl in dt <= C_cfl h/(c0 + |u|max)", "", sim->cfl, &sim->cfl, NULL));
  PetscCheck(sim->cfl > 0.0 && sim->cfl <= 2.0, sim->comm, PETSC_ERR_USER_INPUT, "-cfl %g is out of range: allowed (0, 2]", (double)sim->cfl);
  sim->cforce = 0.25;
  PetscCall(PetscOptionsReal("-cforce", "Force number C_f in dt <= C_f sqrt(h/|a|max)", "", sim->cforce, &sim->cforce, NULL));
  CHECK_POSITIVE("-cforce", sim->cforce);
  sim->cvisc = 0.125;
  PetscCall(PetscOptionsReal("-cvisc", "Viscous number C_v in dt <= C_v rho h^2/mu_max (see -dt_viscous_limit)", "", sim->cvisc, &sim->cvisc, NULL));
  CHECK_POSITIVE("-cvisc", sim->cvisc);
  sim->dt_visc_limit = (PetscBool)(sim->scheme == HBSPH_VISCOUS_EXPLICIT);
  PetscCall(PetscOptionsBool("-dt_viscous_limit", "Include C_v rho h^2/mu_max in the time-step rule (default: with explicit viscosity only; the literal fixed point -visc_solver fixedpoint converges only below about this step)", "", sim->dt_visc_limit, &sim->dt_visc_limit, NULL));
  sim->dt_fixed = 0.0;
  PetscCall(PetscOptionsReal("-dt", "Fixed time step (s); 0 chooses it from the limits above every step", "", sim->dt_fixed, &sim->dt_fixed, NULL));
  CHECK_NONNEG("-dt", sim->dt_fixed);
  sim->rho_band = 0.5;
  PetscCall(PetscOptionsReal("-rho_band", "Stop as diverged when a fluid density leaves rho0 (1 +- this)", "", sim->rho_band, &sim->rho_band, NULL));
  PetscCheck(sim->rho_band > 0.0 && sim->rho_band < 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-rho_band %g is out of range: allowed (0, 1)", (double)sim->rho_band);
  sim->mach_max = 1.0;
  PetscCall(PetscOptionsReal("-mach_max", "Stop as diverged when the largest fluid speed exceeds this times c0 (weak compressibility assumes Mach <= 0.1)", "", sim->mach_max, &sim->mach_max, NULL));
  CHECK_POSITIVE("-mach_max", sim->mach_max);
  sim->dt_floor = 1e-12;
  PetscCall(PetscOptionsReal("-dt_floor", "Stop as diverged when the time step falls below this (s)", "", sim->dt_floor, &sim->dt_floor, NULL));
  CHECK_POSITIVE("-dt_floor", sim->dt_floor);
  sim->max_retries = 3;
  PetscCall(PetscOptionsInt("-visc_retries", "Retries of a step with half the time step when the viscous solve fails", "", sim->max_retries, &sim->max_retries, NULL));
  PetscCheck(sim->max_retries >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-visc_retries %" PetscInt_FMT " is out of range: allowed >= 0", sim->max_retries);
  sim->steady_tol = 1e-3;
  PetscCall(PetscOptionsReal("-steady_tol", "Stop when the RMS velocity changes by less than this relative rate (1/s) over two windows; 0 turns it off", "", sim->steady_tol, &sim->steady_tol, NULL));
  CHECK_NONNEG("-steady_tol", sim->steady_tol);
  sim->steady_average = 0.0;
  PetscCall(PetscOptionsReal("-steady_average", "Once steady, run this much longer (s) while scenes that report time averages (cavity) average their samples", "", sim->steady_average, &sim->steady_average, NULL));
  PetscCheck(sim->steady_average >= 0.0 && sim->steady_average < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-steady_average %g is out of range: allowed >= 0", (double)sim->steady_average);
  sim->t_steady        = -1.0;
  sim->steady_interval = 200;
  PetscCall(PetscOptionsInt("-steady_interval", "Steps in a window of the steady criterion", "", sim->steady_interval, &sim->steady_interval, NULL));
  PetscCheck(sim->steady_interval >= 1, sim->comm, PETSC_ERR_USER_INPUT, "-steady_interval %" PetscInt_FMT " is out of range: allowed >= 1", sim->steady_interval);
  sim->steady_window = 0.0;
  PetscCall(PetscOptionsReal("-steady_window", "Average the RMS velocity over windows of this length (s), sampled every -steady_interval steps, and compare successive windows' means (for flows whose particles keep rearranging, e.g. the cavity); 0: the values -steady_interval steps apart", "", sim->steady_window, &sim->steady_window, NULL));
  PetscCheck(sim->steady_window >= 0.0 && sim->steady_window < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-steady_window %g is out of range: allowed >= 0", (double)sim->steady_window);

  /* Output */
  PetscCall(PetscStrncpy(sim->output_dir, "out", sizeof(sim->output_dir)));
  PetscCall(PetscOptionsString("-output_dir", "Directory for summary.json, profile.csv and HDF5 snapshots", "", sim->output_dir, sim->output_dir, sizeof(sim->output_dir), NULL));
  sim->output_overwrite = PETSC_FALSE;
  PetscCall(PetscOptionsBool("-output_overwrite", "Replace the results of an earlier run in -output_dir", "", sim->output_overwrite, &sim->output_overwrite, NULL));
  sim->allow_unused_options = PETSC_FALSE;
  PetscCall(PetscOptionsBool("-allow_unused_options", "Accept options that this run does not use (otherwise an error)", "", sim->allow_unused_options, &sim->allow_unused_options, NULL));
  sim->checkpoint_interval = 0;
  PetscCall(PetscOptionsInt("-checkpoint_interval", "Steps between HDF5 checkpoints (0: only when a run stops early); restart with -restart", "", sim->checkpoint_interval, &sim->checkpoint_interval, NULL));
  PetscCheck(sim->checkpoint_interval >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-checkpoint_interval %" PetscInt_FMT " is out of range: allowed >= 0", sim->checkpoint_interval);
  sim->restart_file[0] = 0;
  PetscCall(PetscOptionsString("-restart", "Continue from this checkpoint file (give the run's other options again)", "", sim->restart_file, sim->restart_file, sizeof(sim->restart_file), &sim->restarted));
  sim->output_interval = 0;
  PetscCall(PetscOptionsInt("-output_interval", "Steps between HDF5 snapshots (0: initial and final only)", "", sim->output_interval, &sim->output_interval, NULL));
  PetscCheck(sim->output_interval >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-output_interval %" PetscInt_FMT " is out of range: allowed >= 0", sim->output_interval);
  sim->progress_interval = 0;
  PetscCall(PetscOptionsInt("-progress_interval", "Steps between progress lines (0: about every 2 s of wall time)", "", sim->progress_interval, &sim->progress_interval, NULL));
  PetscCheck(sim->progress_interval >= 0, sim->comm, PETSC_ERR_USER_INPUT, "-progress_interval %" PetscInt_FMT " is out of range: allowed >= 0", sim->progress_interval);
  PetscOptionsEnd();

  /* The scene reads its own options and sets dx, geometry, body force and terms. */
  PetscCall(HbsphSceneSetFromOptions(sim, scene_name));

  /* Options whose defaults the scene sets */
  PetscOptionsBegin(sim->comm, NULL, "hbsph: operators and terms (defaults per scene)", "hbsph");
  /* The operators (docs/OPERATORS.md): the scene sets the default of -operators, -operators those of the four
     options after it. */
  sim->operators = sim->scene.operators;
  PetscCall(PetscOptionsEnum("-operators", "Viscous operators: paper (Park & Zohdi 2019: -shear_gradient sph -shear_rate particle -visc_operator morris -wall_velocity zero) or accurate (corrected, pair, normalised, quadratic; with a background pressure, see -p_background); the four options override it; default per scene (docs/OPERATORS.md)", "", HbsphOperatorSets, (PetscEnum)sim->operators, (PetscEnum *)&sim->operators, NULL));
  {
    const PetscBool acc = (PetscBool)(sim->operators == HBSPH_OPERATORS_ACCURATE);
    sim->shear_gradient = acc ? HBSPH_GRADIENT_CORRECTED : HBSPH_GRADIENT_SPH;
    sim->shear_rate     = acc ? HBSPH_SHEAR_RATE_PAIR : HBSPH_SHEAR_RATE_PARTICLE;
    sim->visc_op        = acc ? HBSPH_VISC_OP_NORMALISED : HBSPH_VISC_OP_MORRIS;
    sim->wall_vel       = acc ? HBSPH_WALL_VEL_QUADRATIC : HBSPH_WALL_VEL_ZERO;
  }
  PetscCall(PetscOptionsEnum("-shear_gradient", "Velocity gradient of the shear rate: sph (the paper), corrected (renormalised, exact for linear fields on any particle set) or deconvolved (corrected, then one van Cittert step 2 G - <G> that removes the kernel's O(h^2) smoothing)", "", HbsphShearGradients, (PetscEnum)sim->shear_gradient, (PetscEnum *)&sim->shear_gradient, NULL));
  PetscCall(PetscOptionsEnum("-shear_rate", "Where the viscosity is evaluated: particle (mu_eff of each particle's shear rate, averaged by -visc_mean; the paper) or pair (mu_eff of the gradient at each pair's midpoint: keeps the yield surface sharp)", "", HbsphShearRateKinds, (PetscEnum)sim->shear_rate, (PetscEnum *)&sim->shear_rate, NULL));
  sim->shear_norm = HBSPH_SHEAR_NORM_STRAIN;
  PetscCall(PetscOptionsEnum("-shear_rate_norm", "Norm of the velocity gradient the viscosity is a function of: strain (sqrt(2 D:D), the rate of strain; rigid rotation does not shear) or gradient (sqrt(G:G), rotation included: the norm the Laplacian-form viscous operators dissipate, with which their continuum form is the derivative of one convex dissipation; the same in simple shear; docs/OPERATORS.md \"Known limitation\")", "", HbsphShearNorms, (PetscEnum)sim->shear_norm, (PetscEnum *)&sim->shear_norm, NULL));
  PetscCall(PetscOptionsEnum("-visc_operator", "Viscous operator: morris (Morris / Shao-Lo, the paper), normalised (divided by the kernel's second moment on the particles: exact Laplacian of quadratics on a lattice) or consistent (tensor-normalised and gradient-corrected: exact for quadratics on any particle set)", "", HbsphViscOperators, (PetscEnum)sim->visc_op, (PetscEnum *)&sim->visc_op, NULL));
  PetscCall(PetscOptionsEnum("-wall_velocity", "Velocity of wall particles in the viscous term and shear rate: zero (their own velocity, the paper), morris (the fluid velocity extrapolated linearly through the wall, Morris et al. 1997) or quadratic (the parabola through the wall velocity, the fluid particle's velocity and its normal derivative)", "", HbsphWallVelocities, (PetscEnum)sim->wall_vel, (PetscEnum *)&sim->wall_vel, NULL));
  sim->wall_beta_max = 2.0;
  PetscCall(PetscOptionsReal("-wall_beta_max", "Cap of the Morris factor beta = 1 + d_wall/d_fluid (-wall_velocity morris)", "", sim->wall_beta_max, &sim->wall_beta_max, NULL));
  PetscCheck(sim->wall_beta_max >= 1.0, sim->comm, PETSC_ERR_USER_INPUT, "-wall_beta_max %g is out of range: allowed >= 1", (double)sim->wall_beta_max);
  PetscCall(PetscOptionsBool("-shifting", "Particle shifting (delta+-SPH, Sun et al. 2017): keeps mixing particles uniform; default on in scenes whose particles mix (cavity)", "", sim->terms.shifting, &sim->terms.shifting, NULL));
  sim->shift_R = 0.2;
  PetscCall(PetscOptionsReal("-shift_R", "Particle shifting: weight R of close pairs in 1 + R (W/W(dx))^4", "", sim->shift_R, &sim->shift_R, NULL));
  PetscCheck(sim->shift_R >= 0.0 && sim->shift_R < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-shift_R %g is out of range: allowed >= 0", (double)sim->shift_R);
  sim->shift_max = 0.1;
  PetscCall(PetscOptionsReal("-shift_max", "Particle shifting: largest displacement per step, in particle spacings", "", sim->shift_max, &sim->shift_max, NULL));
  PetscCheck(sim->shift_max > 0.0 && sim->shift_max <= 0.5, sim->comm, PETSC_ERR_USER_INPUT, "-shift_max %g is out of range: allowed (0, 0.5]", (double)sim->shift_max);
  /* transport keeps the volumes m/rho those of the particles' arrangement; the dam break needs flow (its
     inputs), the tank at rest drifts with it (docs/RESULTS.md "The dam break's energy") */
  sim->shift_continuity = HBSPH_SHIFT_CONTINUITY_TRANSPORT;
  if (sim->terms.shifting) PetscCall(PetscOptionsEnum("-shift_continuity", "Particle shifting: the velocity whose divergence gives D rho/Dt, transport (u + dr/dt: the density follows the particles) or flow (u: Sun et al. 2017; inputs/dambreak.opts)", "", HbsphShiftContinuities, (PetscEnum)sim->shift_continuity, (PetscEnum *)&sim->shift_continuity, NULL));
  if (sim->scene.gravity) { /* read only for the scenes driven by gravity: given to another, it is an unused option */
    PetscReal dir[HBSPH_MAX_DIM] = {0, 0, 0}, len;
    PetscBool set;
    sim->gravity = 9.81;
    PetscCall(PetscOptionsReal("-gravity", "Gravitational acceleration g (m/s^2), along -y (the incline tilts it into the slope's coordinates)", "", sim->gravity, &sim->gravity, NULL));
    PetscCheck(sim->gravity > 0.0 && sim->gravity < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-gravity %g is out of range: allowed > 0 (scene %s is driven by gravity)", (double)sim->gravity, sim->scene.name);
    for (PetscInt k = 0; k < sim->dim; k++) dir[k] = sim->scene.gravity_dir[k];
    len = PetscSqrtReal(HbsphDot(sim->dim, dir, dir));
    if (len == 0.0) { /* the default: along -y */
      dir[1] = -1.0;
      len    = 1.0;
    }
    for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) sim->body[k] = k < sim->dim ? sim->gravity * dir[k] / len : 0.0;
    sim->terms.body_force = PETSC_TRUE;
    sim->ke_stop          = sim->scene.ke_stop;
    PetscCall(PetscOptionsReal("-ke_stop", "Stop when the kinetic energy has fallen below this fraction of its peak, the flow at rest (0 < f < 1; default per scene, unset: off)", "", sim->ke_stop, &sim->ke_stop, &set));
    PetscCheck(!set || (sim->ke_stop > 0.0 && sim->ke_stop < 1.0), sim->comm, PETSC_ERR_USER_INPUT, "-ke_stop %g is out of range: allowed (0, 1)", (double)sim->ke_stop);
  }
  PetscOptionsEnd();
  sim->ke_peak = 0.0;
  sim->t_rest  = -1.0;
  if (sim->scene.configure) PetscCall(sim->scene.configure(sim));
  sim->h      = 1.5 * sim->dx;
  sim->skin   = skin * sim->dx;
  sim->kernel = HbsphKernelCreate(sim->dim, sim->h);
  sim->eta2   = (eta * sim->h) * (eta * sim->h);
  sim->eos.c0 = c0 > 0.0 ? c0 : 10.0 * PetscMax(sim->scene.u_ref, 0.1);
  /* The background pressure, read once c0 is known (-help shows this run's default). Operators other than
     the paper's need one where nothing fixes the pressure's level: without it, on the 11-row benchmark the
     first fluid row next to each wall buckles from t = 8 s (growth 2.5 /s) with the pair shear rate; with
     2.3 times the wall stress it stays flat to t = 40 s (0.46 times only delays the buckling to t = 14 s),
     while hundreds of times the stresses slow or stop the flow (eos.h). A free surface fixes p = 0 there. */
  sim->eos.p_background = 0.0;
  if (!HbsphOperatorsArePaper(sim) && !sim->terms.free_surface)
    sim->eos.p_background = sim->scene.stress_ref > 0.0 ? HBSPH_P_BACKGROUND_STRESSES * sim->scene.stress_ref : HBSPH_P_BACKGROUND_FRACTION * sim->eos.rho0 * sim->eos.c0 * sim->eos.c0;
  PetscOptionsBegin(sim->comm, NULL, "hbsph: equation of state (defaults per scene and operators)", "hbsph");
  PetscCall(PetscOptionsReal("-p_background", "Background pressure (Pa); default 0, or with operators other than the paper's in scenes without a free surface 2.5 times the scene's stress scale (the channel's wall stress G H/2), else 5% of rho0 c0^2 (the pair shear rate's wall rows need it: docs/OPERATORS.md)", "", sim->eos.p_background, &sim->eos.p_background, NULL));
  PetscOptionsEnd();
  CHECK_NONNEG("-p_background", sim->eos.p_background);
  PetscCheck(!sim->terms.free_surface || sim->eos.p_background == 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-p_background %g is out of range for scene %s, which has a free surface: allowed 0 (the pressure at a free surface is zero)", (double)sim->eos.p_background, sim->scene.name);
  PetscCheck(sim->wall_vel == HBSPH_WALL_VEL_ZERO || (sim->terms.walls && sim->scene.wall_surface), sim->comm, PETSC_ERR_USER_INPUT, "-wall_velocity %s needs a scene with walls; scene %s has none", HbsphWallVelocities[sim->wall_vel], sim->scene.name);
  sim->need_R = (PetscBool)(sim->shear_gradient != HBSPH_GRADIENT_SPH || sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC);
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSimSetUp(HbsphSim sim)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogStagePush(HBSPH_STAGE_SETUP));
  PetscCall(HbsphParticlesCreate(sim->dim, &sim->P));
  PetscCall(HbsphParticlesEnableFields(sim->P, (HbsphOperatorsArePaper(sim) ? 0 : HBSPH_FIELDS_OPERATORS) | (sim->terms.free_surface ? HBSPH_FIELDS_FREE_SURFACE : 0)));
  PetscCall(HbsphDomainCreate(sim->comm, sim->dim, sim->scene.lo, sim->scene.hi, sim->scene.periodic, sim->kernel.support + sim->skin, &sim->D));
  PetscCall(HbsphDomainSetFromOptions(sim->D));
  PetscCall(HbsphNeighboursCreate(sim->kernel.support + sim->skin, &sim->N));
  sim->dt_scale        = 1.0;
  sim->checkpoint_step = -1;
  if (sim->restarted) {
    PetscCall(HbsphCheckpointRead(sim, sim->restart_file)); /* also the decomposition and lists, as they were */
    PetscCall(HbsphNeighboursUpdateKernel(sim->N, sim->P, &sim->kernel));
    PetscCall(HbsphUpdateWallGeometry(sim));
    sim->lists_changed = PETSC_TRUE;
  } else {
    PetscCall(sim->scene.create_particles(sim));
    PetscCall(HbsphSimRebuild(sim));
  }
  PetscCall(HbsphParticlesGlobalCounts(sim->P, sim->comm, &sim->n_fluid_global, &sim->n_total_global));
  if (sim->restarted) {
    /* free-slip walls come from the scene's options (-upper_wall_slip, -slump_slip), which choose the pair
       loops and the solver's operators (sim->slip_walls), their particles from the checkpoint: the two must
       agree */
    PetscBool slip = PETSC_FALSE;
    for (PetscInt i = sim->P->n_fluid; i < sim->P->n_owned && !slip; i++) slip = HbsphIsSlipWall(sim->P, i);
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &slip, 1, MPIU_BOOL, MPI_LOR, sim->comm));
    PetscCheck(slip == sim->slip_walls, sim->comm, PETSC_ERR_USER_INPUT, "-restart %s: its walls are %s, but this run's options ask for %s walls (-upper_wall_slip, -slump_slip): restart with the options of the run that wrote it", sim->restart_file, slip ? "free slip" : "no slip", sim->slip_walls ? "free-slip" : "no-slip");
  }
  if (sim->scheme == HBSPH_VISCOUS_IMPLICIT && sim->terms.viscosity) PetscCall(HbsphViscousSolverCreate(sim, &sim->vs));
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphUpdateWallGeometry(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  if (!sim->terms.walls) PetscFunctionReturn(0);
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    PetscReal *n = &P->wnormal[i * d];
    if (HbsphIsFluid(P, i)) continue;
    const PetscReal dist = sim->scene.wall_surface(sim, &P->x[i * d], n);
    /* the tangent plane through the foot point x - dist n: n . y = n . x - dist */
    P->woffset[i] = HbsphDot(d, n, &P->x[i * d]) - dist;
    P->wdist[i]   = PetscAbsReal(dist);
  }
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSimRebuild(HbsphSim sim)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphDomainRebuild(sim->D, sim->P));
  PetscCall(HbsphNeighboursBuild(sim->N, sim->P));
  PetscCall(HbsphNeighboursUpdateKernel(sim->N, sim->P, &sim->kernel));
  PetscCall(HbsphUpdateWallGeometry(sim));
  sim->lists_changed = PETSC_TRUE;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSimDestroy(HbsphSim *sim)
{
  PetscFunctionBeginUser;
  if (!*sim) PetscFunctionReturn(0);
  PetscCall(HbsphViscousSolverDestroy(&(*sim)->vs));
  PetscCall(HbsphSceneDestroy(*sim));
  PetscCall(HbsphNeighboursDestroy(&(*sim)->N));
  PetscCall(HbsphDomainDestroy(&(*sim)->D));
  PetscCall(HbsphParticlesDestroy(&(*sim)->P));
  PetscCall(PetscFree((*sim)->hist));
  PetscCall(PetscFree2((*sim)->xsave, (*sim)->rhosave));
  PetscCall(PetscFree(*sim));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphSimView(HbsphSim sim, PetscViewer viewer)
{
  const HbsphTerms *T = &sim->terms;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "hbsph: scene %s, %" PetscInt_FMT "D, %" PetscInt64_FMT " fluid + %" PetscInt64_FMT " wall particles, dx %g, h %g, c0 %g\n", sim->scene.name, sim->dim, sim->n_fluid_global, sim->n_total_global - sim->n_fluid_global, (double)sim->dx, (double)sim->h, (double)sim->eos.c0));
  if (sim->scene.view) PetscCall(sim->scene.view(sim, viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Rheology: %s (k %g, n %g, tau0 %g, gd0 %g); viscosity %s, mean %s, wall viscosity %s, wall velocity %s, theta %g\n", sim->rheology_name, (double)sim->rheo.k, (double)sim->rheo.n, (double)sim->rheo.tau0, (double)sim->rheo.gamma0, HbsphViscousSchemes[sim->scheme], HbsphViscosityMeans[sim->visc_mean], HbsphWallViscosities[sim->wall_visc], HbsphWallVelocities[sim->wall_vel], (double)sim->theta));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Operators: %s (shear gradient %s, shear rate %s%s, viscous operator %s, wall velocity %s); background pressure %g\n", HbsphOperatorSets[sim->operators], HbsphShearGradients[sim->shear_gradient], HbsphShearRateKinds[sim->shear_rate], sim->shear_norm == HBSPH_SHEAR_NORM_GRADIENT ? " of the gradient norm" : "", HbsphViscOperators[sim->visc_op], HbsphWallVelocities[sim->wall_vel], (double)sim->eos.p_background));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Terms on: continuity %s, delta-SPH %s, pressure %s, body force %s, viscosity %s, walls %s, free surface %s, shifting %s\n", T->continuity ? "yes" : "no", T->delta_sph && sim->delta > 0 ? "yes" : "no", T->pressure ? "yes" : "no", T->body_force ? "yes" : "no", T->viscosity ? "yes" : "no", T->walls ? "yes" : "no", T->free_surface ? "yes" : "no", T->shifting ? "yes" : "no"));
  if (T->shifting) PetscCall(PetscViewerASCIIPrintf(viewer, "Particle shifting: R %g, cap %g dx, density from the %s velocity\n", (double)sim->shift_R, (double)sim->shift_max, HbsphShiftContinuities[sim->shift_continuity]));
  PetscCall(HbsphDomainView(sim->D, sim->P, viewer));
  PetscFunctionReturn(0);
}

/* The command line as a whole, once every options function has run: an option that takes a value but was
   given none (PETSc would silently keep the default), a value too long for any of hbsph's buffers, and
   options that this run does not use (misspelled, or not applicable to this configuration) are refused
   in one line, with the nearest known option name as a hint, unless -allow_unused_options. Viewer options
   (-ksp_view, -snes_view, -mat_view, ...) are queried only when the object is viewed, later in the run,
   so they are not judged here. The known names and which take values come from errors.c. */
PetscErrorCode HbsphSimCheckOptionsUsed(HbsphSim sim)
{
  PetscInt        n, bad = 0;
  char          **names, **values, *all = NULL, msg[2048] = "";
  const PetscBool allow = sim->allow_unused_options;

  PetscFunctionBeginUser;
  /* decided on rank 0 (where PETSc prints the help text the known names come from) and broadcast */
  if (sim->rank == 0) {
    char *save = NULL, *prev = NULL;
    PetscCall(PetscOptionsGetAll(NULL, &all));
    for (char *t = strtok_r(all, " ", &save); !msg[0]; t = strtok_r(NULL, " ", &save)) {
      PetscBool key = PETSC_FALSE, takes_value, used;
      if (t) PetscCall(PetscOptionsValidKey(t, &key));
      if (prev && (!t || key) && HbsphOptionKnown(prev, &takes_value) && takes_value) {
        PetscCall(PetscOptionsUsed(NULL, prev + 1, &used));
        if (used) PetscCall(PetscSNPrintf(msg, sizeof(msg), "%s: needs a value (see -help for what it takes)", prev));
      }
      if (!t) break;
      if (!key && strlen(t) >= PETSC_MAX_PATH_LEN - 1) PetscCall(PetscSNPrintf(msg, sizeof(msg), "%s %.40s... is out of range: allowed values up to %d characters", prev ? prev : "an option", t, PETSC_MAX_PATH_LEN - 2));
      prev = key ? t : NULL;
    }
    PetscCall(PetscFree(all));
    if (!msg[0]) {
      PetscCall(PetscOptionsLeftGet(NULL, &n, &names, &values));
      for (PetscInt i = 0; i < n; i++) {
        size_t      len, mlen;
        PetscBool   viewer = PETSC_FALSE;
        char        dashed[256], item[512];
        const char *hint;
        PetscCall(PetscStrlen(names[i], &len));
        if (len >= 4 && !strcmp(names[i] + len - 4, "view")) viewer = PETSC_TRUE;
        if (strstr(names[i], "_view_") || strstr(names[i], "view_")) viewer = PETSC_TRUE;
        if (viewer) continue;
        PetscCall(PetscSNPrintf(dashed, sizeof(dashed), "-%s", names[i]));
        hint = HbsphOptionNearest(dashed);
        if (allow) {
          PetscCall(PetscPrintf(PETSC_COMM_SELF, "hbsph: option %s%s%.40s was not used by this run (allowed by -allow_unused_options)\n", dashed, values[i] ? " " : "", values[i] ? values[i] : ""));
          continue;
        }
        PetscCall(PetscSNPrintf(item, sizeof(item), "%s%s%s%.40s: not used by this run%s%s%s", bad ? "; " : "", dashed, values[i] ? " " : "", values[i] ? values[i] : "", hint ? " (did you mean " : "", hint ? hint : "", hint ? "?)" : ""));
        PetscCall(PetscStrlen(msg, &mlen));
        if (mlen + strlen(item) < sizeof(msg) - 64) PetscCall(PetscStrlcat(msg, item, sizeof(msg)));
        bad++;
      }
      PetscCall(PetscOptionsLeftRestore(NULL, &n, &names, &values));
      if (bad) {
        char tail[64];
        PetscCall(PetscSNPrintf(tail, sizeof(tail), "; -allow_unused_options accepts %s", bad > 1 ? "them" : "it"));
        PetscCall(PetscStrlcat(msg, tail, sizeof(msg)));
      }
    }
  }
  PetscCallMPI(MPI_Bcast(msg, (PetscMPIInt)sizeof(msg), MPI_CHAR, 0, sim->comm));
  PetscCheck(!msg[0], sim->comm, PETSC_ERR_USER_INPUT, "%s", msg);
  PetscFunctionReturn(0);
}
