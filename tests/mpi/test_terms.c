/* The physics terms on the Poiseuille particle set (lattice walls, fluid on a lattice or disordered), on
   1 or 2 ranks, against closed forms and brute-force sums:
   1. the renormalised density gradient reproduces a linear field exactly on disordered particles;
   2. a uniform pressure exerts no force on a lattice (including next to the walls);
   3. the pairwise pressure and viscous terms conserve momentum: sum_i m_i a_i over fluid particles equals
      the force of the walls alone (fluid-fluid pairs cancel);
   4. the Picard matrix reproduces the residual for frozen viscosity: A(u) u - W b - g = F(u), g the forcing
      of the walls' prescribed velocities, summed pair by pair here (zero for walls at rest; with
      -test_moving_walls every wall particle slides along x with a velocity of its own; the paper's
      operators only: the accurate ones' moving walls are checked by 6);
   and for the operator options (-operators, -shear_gradient, -shear_rate, -visc_operator, -wall_velocity):
   5. on the lattice, a quadratic no-slip flow: the gradient is exact (corrected gradient with quadratic
      walls) and the normalised and consistent operators give k Lap u exactly (Newtonian k);
   6. on disordered particles, Couette flow (upper walls moving): the corrected gradient is exact, every
      pair shear rate equals the shear, and the viscous acceleration vanishes (Morris and quadratic walls);
   and, for the paper's operators and the operator options with the pair shear rate (a fluid that is not
   Newtonian):
   7. the exact Jacobian (the paper's: factored and assembled) equals central differences of the residual;
   and for every set:
   8. the explicit step's viscous acceleration (symmetric pair terms once per pair) equals the residual's
      full loop to round-off, at non-uniform densities and masses;
   and with the upper wall free slip (-upper_wall_slip; 5 and 6 model no-slip walls and are skipped):
   9. a uniform velocity has zero shear rate and zero viscous acceleration in every row that sees only fluid
      and the free-slip wall, while the rows next to the no-slip wall at rest feel it; 3, 4, 7 and 8 then
      check the slip wall's rows like the others.
   Values that depend on a particle are functions of its global id, so ghosts agree with their owners. */
#include <hbsph/viscous_terms.h>

static PetscReal Hash01(PetscReal gid, PetscInt salt)
{
  unsigned long long z = (unsigned long long)gid * 0x9E3779B97F4A7C15ULL + (unsigned long long)salt * 0xBF58476D1CE4E5B9ULL;
  z                    = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z                    = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return (PetscReal)(z >> 11) / 9007199254740992.0;
}

static int       failures     = 0;
static PetscBool moving_walls = PETSC_FALSE;
static PetscBool slip_walls   = PETSC_FALSE; /* -upper_wall_slip (the scene's option) */
static PetscReal body_x       = 0.0; /* the scene's body force along x, kept before TestUniformPressure zeroes it */

/* A wall particle's prescribed velocity: at rest, or (-test_moving_walls) sliding along x, tangentially. */
static void WallVelocity(const HbsphParticles *P, PetscInt i, PetscReal *u)
{
  for (PetscInt k = 0; k < P->dim; k++) u[k] = 0.0;
  if (moving_walls) u[0] = 2.0 * Hash01(P->gid[i], 31) - 1.0;
}

/* The channel height (the Poiseuille scene's -height, default 0.5 m: the scene keeps it to itself). */
static PetscReal HbsphTestHeight(HbsphSim sim)
{
  PetscReal H = 0.5;
  (void)sim;
  PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsGetReal(NULL, NULL, "-height", &H, NULL));
  return H;
}
#define CHECK(cond, ...) \
  do { \
    if (!(cond)) { \
      failures++; \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FAILED: " __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n")); \
    } \
  } while (0)

static PetscErrorCode Refresh(HbsphSim sim)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphSimRebuild(sim));
  PetscFunctionReturn(0);
}

/* Velocities of every local particle from a field of position (walls included: their prescribed velocity),
   uniform density, volumes and the operators' per-step matrices, then the gradient and viscosities. */
static PetscErrorCode SetField(HbsphSim sim, void (*field)(HbsphSim, const PetscReal *, PetscReal *, PetscReal *))
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    P->rho[i] = sim->eos.rho0;
    field(sim, &P->x[i * d], &P->u[i * d], NULL);
  }
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphUpdateOperatorGeometry(sim));
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscFunctionReturn(0);
}

/* u = A y (H - y) (1, 0.3, 0.2) in the fluid: zero on both walls (and their particles at rest), Lap u = -2 A (1, 0.3, 0.2), du_a/dy = A (H - 2y) (...). */
static void Quadratic(HbsphSim sim, const PetscReal *x, PetscReal *u, PetscReal *G)
{
  const PetscReal H = HbsphTestHeight(sim), A = 2.0, c[3] = {1.0, 0.3, 0.2};
  for (PetscInt a = 0; a < sim->dim; a++) {
    u[a] = x[1] <= 0.0 || x[1] >= H ? 0.0 : A * x[1] * (H - x[1]) * c[a]; /* walls: at rest */
    if (G)
      for (PetscInt b = 0; b < sim->dim; b++) G[a * sim->dim + b] = b == 1 ? A * (H - 2.0 * x[1]) * c[a] : 0.0;
  }
}

/* Couette: u = (S y, 0.4 S y, 0); the upper walls move with (S H, 0.4 S H, 0), the lower ones rest. */
static void Couette(HbsphSim sim, const PetscReal *x, PetscReal *u, PetscReal *G)
{
  const PetscReal S = 1.7, H = HbsphTestHeight(sim), y = x[1] < 0.0 ? 0.0 : (x[1] > H ? H : x[1]);
  for (PetscInt a = 0; a < sim->dim; a++) u[a] = 0.0;
  u[0] = S * y;
  u[1] = 0.4 * S * y;
  if (G) {
    for (PetscInt k = 0; k < sim->dim * sim->dim; k++) G[k] = 0.0;
    G[0 * sim->dim + 1] = S;
    G[1 * sim->dim + 1] = 0.4 * S;
  }
}

/* The largest error of the gradient of the owned fluid particles against the field's. */
static PetscReal GradientError(HbsphSim sim, void (*field)(HbsphSim, const PetscReal *, PetscReal *, PetscReal *))
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       worst = 0.0, u[3], G[9];
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    field(sim, &P->x[i * d], u, G);
    for (PetscInt k = 0; k < d * d; k++) worst = PetscMax(worst, PetscAbsReal(P->G[i * d * d + k] - G[k]));
  }
  return worst;
}

static PetscErrorCode TestQuadraticLattice(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[2] = {0, 0}, glob[2], lap[3], u[3];

  PetscFunctionBeginUser;
  if (sim->wall_vel != HBSPH_WALL_VEL_QUADRATIC || sim->visc_op == HBSPH_VISC_OP_MORRIS || strcmp(sim->rheology_name, "newtonian")) PetscFunctionReturn(0);
  PetscCall(SetField(sim, Quadratic));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  Quadratic(sim, P->x, u, NULL);
  for (PetscInt a = 0; a < d; a++) lap[a] = -2.0 * 2.0 * (a == 0 ? 1.0 : (a == 1 ? 0.3 : 0.2)) * sim->rheo.k / sim->eos.rho0;
  loc[0] = sim->shear_gradient != HBSPH_GRADIENT_SPH ? GradientError(sim, Quadratic) : 0.0;
  for (PetscInt i = 0; i < P->n_fluid; i++)
    for (PetscInt a = 0; a < d; a++) loc[1] = PetscMax(loc[1], PetscAbsReal(P->av[i * d + a] - lap[a]));
  PetscCall(MPIU_Allreduce(loc, glob, 2, MPIU_REAL, MPIU_MAX, sim->comm));
  /* exact up to round-off: sums of ~30 terms of size k |u| / dx^2 ~ 100 |Lap u| (1e-11 relative to |Lap u| = 2) */
  CHECK(glob[0] < 1e-11, "quadratic flow on the lattice: gradient off by %g (tol 1e-11)", (double)glob[0]);
  CHECK(glob[1] < 1e-10, "quadratic flow on the lattice: viscous acceleration off k Lap u by %g (tol 1e-10)", (double)glob[1]);
  PetscCall(PetscPrintf(sim->comm, "quadratic no-slip flow on the lattice: max gradient error %.3e, max |a_v - k Lap u| %.3e (|k Lap u| = %.3g)\n", (double)glob[0], (double)glob[1], (double)PetscAbsReal(lap[0])));
  (void)u;
  PetscFunctionReturn(0);
}

/* The steady state of the same operators computed independently (scripts/lattice_reference.py --csv: y, u_x
   of each fluid row) must make the residual a_v + b vanish on the lattice: the C operators and the particle
   model agree. */
static PetscErrorCode TestLatticeSteady(HbsphSim sim, const char *csv)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       ys[1024], us[1024], loc = 0.0, glob;
  PetscInt        n = 0, missing = 0, gmissing;
  FILE           *fp;
  char            line[256];

  PetscFunctionBeginUser;
  fp = fopen(csv, "r");
  PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "cannot open %s", csv);
  while (fgets(line, sizeof line, fp) && n < 1024) {
    double y, u;
    if (sscanf(line, "%lf,%lf", &y, &u) == 2) ys[n] = y, us[n++] = u;
  }
  fclose(fp);
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    PetscInt k = -1;
    P->rho[i] = sim->eos.rho0;
    for (PetscInt a = 0; a < d; a++) P->u[i * d + a] = 0.0;
    if (!HbsphIsFluid(P, i)) continue;
    for (PetscInt m = 0; m < n; m++)
      if (PetscAbsReal(ys[m] - P->x[i * d + 1]) < 1e-6 * sim->dx) k = m;
    if (k < 0) missing++;
    else P->u[i * d] = us[k];
  }
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphUpdateOperatorGeometry(sim));
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  const PetscReal b = body_x; /* the body force along x (TestUniformPressure zeroed sim->body) */
  for (PetscInt i = 0; i < P->n_fluid; i++)
    for (PetscInt a = 0; a < d; a++) loc = PetscMax(loc, PetscAbsReal(P->av[i * d + a] + (a == 0 ? b : 0.0)));
  PetscCall(MPIU_Allreduce(&loc, &glob, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  PetscCall(MPIU_Allreduce(&missing, &gmissing, 1, MPIU_INT, MPI_SUM, sim->comm));
  CHECK(gmissing == 0, "%" PetscInt_FMT " fluid particles are on no row of %s", gmissing, csv);
  /* the model stops its Picard iteration at a relative change of 1e-12, which leaves a residual of 3e-12
     (11 rows) to 4e-10 (21 rows) of the body force; the 15 printed digits of u, times K mu ~ 2/dx^2 x 516 in
     the plug, add ~1e-11: bound 1e-8 of the body force (measured 8e-12 and 4e-10) */
  CHECK(glob < 1e-8 * b, "the lattice model's steady state leaves a residual %g of the body force %g here (tol 1e-8)", (double)glob, (double)b);
  PetscCall(PetscPrintf(sim->comm, "lattice model's steady state (%s, %" PetscInt_FMT " rows): max |a_v + b| = %.3e (body force %g)\n", csv, n, (double)glob, (double)b));
  PetscFunctionReturn(0);
}

static PetscErrorCode TestCouetteDisordered(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[3] = {0, 0, 0}, glob[3];
  /* the pair shear rate of G = [[0, S], [0, 0.4 S]] (Couette): S sqrt(1 + 2 0.4^2) = sqrt(2 D:D), or
     S sqrt(1 + 0.4^2) = sqrt(G:G) with -shear_rate_norm gradient */
  const PetscReal gd_exact = 1.7 * PetscSqrtReal(sim->shear_norm == HBSPH_SHEAR_NORM_GRADIENT ? 1.16 : 1.32);

  PetscFunctionBeginUser;
  if (sim->wall_vel == HBSPH_WALL_VEL_ZERO || sim->shear_gradient == HBSPH_GRADIENT_SPH) PetscFunctionReturn(0);
  PetscCall(SetField(sim, Couette));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  loc[0] = GradientError(sim, Couette);
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal mag = 0.0;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      HbsphViscousPairTerm t;
      if (sim->N->F[q] == 0.0) continue;
      if (d == 2) HbsphViscousPair(2, sim, i, q, P->u, &t);
      else HbsphViscousPair(3, sim, i, q, P->u, &t);
      for (PetscInt a = 0; a < d; a++) mag += PetscAbsReal(t.c * t.du[a]);
      if (sim->shear_rate == HBSPH_SHEAR_RATE_PAIR) loc[2] = PetscMax(loc[2], PetscAbsReal(t.gd - gd_exact));
    }
    for (PetscInt a = 0; a < d; a++) loc[1] = PetscMax(loc[1], PetscAbsReal(P->av[i * d + a]) / mag);
  }
  PetscCall(MPIU_Allreduce(loc, glob, 3, MPIU_REAL, MPIU_MAX, sim->comm));
  /* round-off: the gradient of a linear field (1e-10 of |G| = 1.8, as the density gradient above); the
     acceleration relative to the sum of the pair terms' magnitudes (1e-12); the pair shear rates against
     gd_exact (1.953, or 1.831 with the gradient norm; 1e-10). Needs -wall_beta_max >= 4 (1 + d_j/d_i is up to
     3.9 for the disordered first row: a capped beta is not exact). */
  CHECK(glob[0] < 1e-10, "Couette flow on disordered particles: gradient off by %g (tol 1e-10)", (double)glob[0]);
  /* only the consistent operator is exact for linear fields on disordered particles (the others keep the
     first moment of the neighbourhood, sum_j K_ij r_ji != 0: measured 0.24 of the sum of pair magnitudes) */
  if (sim->visc_op == HBSPH_VISC_OP_CONSISTENT) CHECK(glob[1] < 1e-12, "Couette flow on disordered particles: viscous acceleration %g of the sum of pair magnitudes (tol 1e-12)", (double)glob[1]);
  CHECK(glob[2] < 1e-10, "Couette flow on disordered particles: pair shear rate off by %g (tol 1e-10)", (double)glob[2]);
  PetscCall(PetscPrintf(sim->comm, "Couette flow on disordered particles: max gradient error %.3e, max |a_v| / sum |pair terms| %.3e, max pair shear-rate error %.3e\n", (double)glob[0], (double)glob[1], (double)glob[2]));
  PetscFunctionReturn(0);
}

static PetscErrorCode TestUniformPressure(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       worst = 0.0, gworst;

  PetscFunctionBeginUser;
  sim->terms.body_force = PETSC_FALSE; /* the pressure term alone (and a hydrostatic-free wall pressure) */
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) sim->body[k] = 0.0;
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) P->rho[i] = 1.01 * sim->eos.rho0;
  PetscCall(HbsphComputePressure(sim));
  HbsphParticlesComputeVolumes(P, PETSC_TRUE);
  PetscCall(HbsphComputePressureAcceleration(sim));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal scale = 0.0, a = 0.0;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt j = sim->N->idx[q];
      PetscReal      r2 = 0.0;
      for (PetscInt k = 0; k < d; k++) r2 += PetscSqr(P->x[i * d + k] - P->x[j * d + k]);
      scale += P->mass[j] * 2.0 * P->p[i] / PetscSqr(P->rho[i]) * PetscAbsReal(sim->N->F[q]) * PetscSqrtReal(r2);
    }
    for (PetscInt k = 0; k < d; k++) a += PetscSqr(P->acc[i * d + k]);
    worst = PetscMax(worst, PetscSqrtReal(a) / scale);
  }
  PetscCall(MPIU_Allreduce(&worst, &gworst, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  /* round-off of a sum of ~30 terms of either sign: 1e-13 of the sum of magnitudes */
  CHECK(gworst < 1e-13, "uniform pressure force on a lattice is %g of its scale (tol 1e-13)", (double)gworst);
  PetscCall(PetscPrintf(sim->comm, "uniform pressure: max |a_p| / (2p/rho^2 sum m |grad W|) = %.3e\n", (double)gworst));
  PetscFunctionReturn(0);
}

static PetscErrorCode Disorder(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_fluid; i++)
    for (PetscInt k = 0; k < d; k++) P->x[i * d + k] += 0.6 * sim->dx * (Hash01(P->gid[i], 1 + k) - 0.5);
  PetscCall(Refresh(sim));
  PetscFunctionReturn(0);
}

/* 9. With the upper wall free slip, the fluid moving uniformly along it (U = (0.7, 0, 0.3)) over walls at
   rest: a row whose support holds only fluid and free-slip walls sees no velocity difference (the slip wall
   shows it its own tangential velocity and is left out of the operators' sums), so its shear rate and
   viscous acceleration vanish to round-off (bound 1e-12 of the largest values of the rows next to the
   no-slip floor, which do feel their wall: that they are nonzero shows the test can fail). Then the fluid
   moving uniformly towards it (U = (0, 0.2, 0)): the rows next to the slip wall feel it along its normal y
   only (their acceleration's other components vanish to round-off, 1e-12 of the normal one), the rows that
   see only fluid not at all. */
/* The kinds of wall within fluid row i's support: no-slip and free-slip. */
static void RowWalls(HbsphSim sim, PetscInt i, PetscBool *noslip, PetscBool *slip)
{
  const HbsphParticles *P = sim->P;
  *noslip = *slip = PETSC_FALSE;
  for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
    const PetscInt j = sim->N->idx[q];
    if (sim->N->F[q] == 0.0) continue;
    if (P->kind[j] == (PetscReal)HBSPH_KIND_WALL) *noslip = PETSC_TRUE;
    if (HbsphIsSlipWall(P, j)) *slip = PETSC_TRUE;
  }
}

static PetscErrorCode TestSlipWall(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  const PetscReal U[3] = {0.7, 0.0, 0.3}, V[3] = {0.0, 0.2, 0.0};
  PetscReal       loc[5] = {0, 0, 0, 0, 0}, glob[5], nloc[3] = {0, 0, 0}, nglob[3];

  PetscFunctionBeginUser;
  if (!slip_walls) PetscFunctionReturn(0);
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    P->rho[i] = sim->eos.rho0;
    for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = HbsphIsFluid(P, i) ? U[k] : 0.0;
  }
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphUpdateOperatorGeometry(sim));
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscBool noslip, slip;
    PetscReal a = 0.0;
    RowWalls(sim, i, &noslip, &slip);
    for (PetscInt k = 0; k < d; k++) a = PetscMax(a, PetscAbsReal(P->av[i * d + k]));
    if (noslip) {
      loc[2] = PetscMax(loc[2], P->gd[i]);
      loc[3] = PetscMax(loc[3], a);
    } else {
      loc[0] = PetscMax(loc[0], P->gd[i]);
      loc[1] = PetscMax(loc[1], a);
      if (slip) loc[4] = 1.0; /* a row next to the slip wall was checked */
    }
  }
  PetscCall(MPIU_Allreduce(loc, glob, 5, MPIU_REAL, MPIU_MAX, sim->comm));
  CHECK(glob[4] == 1.0, "free-slip wall: no fluid row sees it alone");
  CHECK(glob[2] > 0.0 && glob[3] > 0.0, "free-slip wall: the rows next to the no-slip wall do not feel it (shear rate %g, acceleration %g)", (double)glob[2], (double)glob[3]);
  CHECK(glob[0] <= 1e-12 * glob[2], "free-slip wall: a uniform flow has shear rate %g in a row away from the no-slip wall (tol 1e-12 of %g)", (double)glob[0], (double)glob[2]);
  CHECK(glob[1] <= 1e-12 * glob[3], "free-slip wall: a uniform flow has viscous acceleration %g in a row away from the no-slip wall (tol 1e-12 of %g)", (double)glob[1], (double)glob[3]);
  PetscCall(PetscPrintf(sim->comm, "free-slip wall, uniform flow along it: rows away from the no-slip wall: max shear rate %.3e, max |a_v| %.3e; rows next to it: %.3e, %.3e\n", (double)glob[0], (double)glob[1], (double)glob[2], (double)glob[3]));
  /* towards it */
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++)
    for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = HbsphIsFluid(P, i) ? V[k] : 0.0;
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscBool noslip, slip;
    RowWalls(sim, i, &noslip, &slip);
    if (!noslip && !slip)
      for (PetscInt k = 0; k < d; k++) nloc[0] = PetscMax(nloc[0], PetscAbsReal(P->av[i * d + k]));
    else if (slip && !noslip) {
      nloc[1] = PetscMax(nloc[1], PetscAbsReal(P->av[i * d + 1]));
      for (PetscInt k = 0; k < d; k++)
        if (k != 1) nloc[2] = PetscMax(nloc[2], PetscAbsReal(P->av[i * d + k]));
    }
  }
  PetscCall(MPIU_Allreduce(nloc, nglob, 3, MPIU_REAL, MPIU_MAX, sim->comm));
  CHECK(nglob[1] > 0.0, "free-slip wall: a uniform flow towards it is not felt by the rows next to it");
  CHECK(nglob[2] <= 1e-12 * nglob[1], "free-slip wall: a uniform flow towards it gives a tangential acceleration %g (tol 1e-12 of the normal %g)", (double)nglob[2], (double)nglob[1]);
  CHECK(nglob[0] <= 1e-12 * nglob[1], "free-slip wall: a uniform flow towards it accelerates a row that sees no wall by %g (tol 1e-12 of %g)", (double)nglob[0], (double)nglob[1]);
  PetscCall(PetscPrintf(sim->comm, "free-slip wall, uniform flow towards it: rows next to it: max |a_y| %.3e, max tangential |a| %.3e; rows without walls: max |a| %.3e\n", (double)nglob[1], (double)nglob[2], (double)nglob[0]));
  PetscFunctionReturn(0);
}

static PetscErrorCode TestLinearGradient(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  const PetscReal g[3] = {0.3, -0.7, 0.2};
  PetscReal       worst = 0.0, gworst;

  PetscFunctionBeginUser;
  /* from each particle's local position (ghosts carry their periodic shift), so the field is linear locally */
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) P->rho[i] = 1.0 + HbsphDot(d, g, &P->x[i * d]);
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphComputeDensityGradient(sim));
  for (PetscInt i = 0; i < P->n_fluid; i++)
    for (PetscInt k = 0; k < d; k++) worst = PetscMax(worst, PetscAbsReal(P->gradrho[i * d + k] - g[k]));
  PetscCall(MPIU_Allreduce(&worst, &gworst, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  /* exact up to round-off in the sums and the inverse of a well-conditioned matrix */
  CHECK(gworst < 1e-10, "renormalised gradient of a linear field is off by %g (tol 1e-10)", (double)gworst);
  PetscCall(PetscPrintf(sim->comm, "renormalised gradient of a linear field on disordered particles: max error %.3e\n", (double)gworst));
  PetscFunctionReturn(0);
}

/* sum_i m_i a_i over fluid particles against the wall contribution computed pair by pair. */
static PetscErrorCode TestMomentum(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       loc[3 * HBSPH_MAX_DIM + 2] = {0}, glob[3 * HBSPH_MAX_DIM + 2];

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    P->rho[i] = sim->eos.rho0;
    P->p[i]   = 1.0 + Hash01(P->gid[i], 11);
    P->mu[i]  = 0.1 + Hash01(P->gid[i], 12);
    if (HbsphIsFluid(P, i))
      for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = Hash01(P->gid[i], 13 + k) - 0.5;
    else WallVelocity(P, i, &P->u[i * d]);
  }
  sim->terms.body_force = PETSC_FALSE;
  HbsphParticlesComputeVolumes(P, PETSC_TRUE);
  PetscCall(HbsphUpdateOperatorGeometry(sim));
  if (sim->shear_rate == HBSPH_SHEAR_RATE_PAIR || sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC) {
    /* the pair viscosities (and the quadratic walls) need the gradient; particle viscosities stay random */
    PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
    for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) P->mu[i] = 0.1 + Hash01(P->gid[i], 12);
  }
  PetscCall(HbsphComputePressureAcceleration(sim));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    for (PetscInt k = 0; k < d; k++) {
      loc[k] += P->mass[i] * P->acc[i * d + k];
      loc[HBSPH_MAX_DIM + k] += P->mass[i] * P->av[i * d + k];
    }
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt j = sim->N->idx[q];
      PetscReal      rij[HBSPH_MAX_DIM];
      const PetscReal r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
      const PetscReal F  = sim->N->F[q];
      const PetscReal fp = P->mass[i] * P->mass[j] * (P->p[i] / PetscSqr(P->rho[i]) + P->p[j] / PetscSqr(P->rho[j])) * F;
      loc[3 * HBSPH_MAX_DIM] += PetscAbsReal(fp) * PetscSqrtReal(r2);
      HbsphViscousPairTerm t;
      if (d == 2) HbsphViscousPair(2, sim, i, q, P->u, &t);
      else HbsphViscousPair(3, sim, i, q, P->u, &t);
      if (HbsphIsFluid(P, j)) {
        loc[3 * HBSPH_MAX_DIM + 1] += PetscAbsReal(P->mass[i] * t.c);
        continue;
      }
      for (PetscInt k = 0; k < d; k++) {
        loc[k] -= -fp * rij[k];                                  /* wall on fluid, pressure */
        loc[HBSPH_MAX_DIM + k] -= P->mass[i] * t.c * t.du[k]; /* wall on fluid, viscous (the shared pair term) */
      }
    }
  }
  PetscCall(MPIU_Allreduce(loc, glob, 3 * HBSPH_MAX_DIM + 2, MPIU_REAL, MPIU_SUM, sim->comm));
  for (PetscInt k = 0; k < d; k++) {
    const PetscReal ep = PetscAbsReal(glob[k]) / glob[3 * HBSPH_MAX_DIM], ev = PetscAbsReal(glob[HBSPH_MAX_DIM + k]) / glob[3 * HBSPH_MAX_DIM + 1];
    /* fluid-fluid pairs cancel exactly in exact arithmetic: round-off relative to the sum of magnitudes */
    CHECK(ep < 1e-13, "pressure: fluid-fluid momentum residue %g (tol 1e-13)", (double)ep);
    /* the consistent operator is not conservative (its pair weights A_i : e e and the G_i s1_i term) */
    if (sim->visc_op != HBSPH_VISC_OP_CONSISTENT) CHECK(ev < 1e-13, "viscous (uniform density): fluid-fluid momentum residue %g (tol 1e-13)", (double)ev);
    PetscCall(PetscPrintf(sim->comm, "momentum, component %" PetscInt_FMT ": pressure residue %.3e, viscous residue %.3e (relative to the sum of pair magnitudes)\n", k, (double)ep, (double)ev));
  }
  PetscFunctionReturn(0);
}

/* The explicit step's viscous acceleration (HbsphComputeViscousAcceleration: the operator options' symmetric
   pair terms once per pair of owned fluid particles, added to both rows) against the residual's full loop
   (HbsphComputeViscousAccelerationRecord: every pair from both rows), at random velocities, viscosities,
   densities (1%) and masses (20%), so that K_ij != K_ji: a swapped mass or density in the mirrored term is
   off by O(1%), the summation order by round-off (bound 1e-13 of the row's sum of pair magnitudes). */
static PetscErrorCode TestHalfLoop(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim, nl = P->n_owned + P->n_ghost;
  PetscReal      *mass0, *afull, loc = 0.0, glob;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc2(nl, &mass0, P->n_fluid * d, &afull));
  PetscCall(PetscArraycpy(mass0, P->mass, nl));
  for (PetscInt i = 0; i < nl; i++) {
    P->rho[i] = sim->eos.rho0 * (1.0 + 0.01 * (Hash01(P->gid[i], 31) - 0.5));
    P->mass[i] *= 1.0 + 0.2 * (Hash01(P->gid[i], 32) - 0.5);
    P->mu[i] = 0.1 + Hash01(P->gid[i], 33);
    if (HbsphIsFluid(P, i))
      for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = Hash01(P->gid[i], 34 + k) - 0.5;
    else WallVelocity(P, i, &P->u[i * d]);
  }
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphUpdateOperatorGeometry(sim));
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphComputeViscousAccelerationRecord(sim, P->u, afull, NULL, NULL));
  PetscCall(HbsphComputeViscousAcceleration(sim, P->u, P->av));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal mag = 0.0, e = 0.0;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->act[i]; q++) {
      HbsphViscousPairTerm t;
      if (d == 2) HbsphViscousPair(2, sim, i, q, P->u, &t);
      else HbsphViscousPair(3, sim, i, q, P->u, &t);
      for (PetscInt k = 0; k < d; k++) mag += PetscAbsReal(t.c * t.du[k]);
    }
    for (PetscInt k = 0; k < d; k++) e = PetscMax(e, PetscAbsReal(P->av[i * d + k] - afull[i * d + k]));
    if (mag > 0.0) loc = PetscMax(loc, e / mag);
  }
  PetscCall(MPIU_Allreduce(&loc, &glob, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  CHECK(glob < 1e-13, "explicit viscous acceleration (each pair once) against the full loop: %g of the row's pair magnitudes (tol 1e-13)", (double)glob);
  PetscCall(PetscPrintf(sim->comm, "explicit viscous acceleration against the full loop: %.3e of the row's pair magnitudes\n", (double)glob));
  PetscCall(PetscArraycpy(P->mass, mass0, nl));
  PetscCall(PetscFree2(mass0, afull));
  PetscFunctionReturn(0);
}

static PetscErrorCode TestPicardConsistency(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  SNES            snes;
  Vec             U, B, F, AU;
  Mat             A, Jp;
  PetscReal       nr, nf;
  PetscScalar    *u;

  PetscFunctionBeginUser;
  /* with quadratic walls or the consistent operator, U_j also enters through G_i: g is not the sum below */
  PetscCheck(!moving_walls || (sim->wall_vel != HBSPH_WALL_VEL_QUADRATIC && sim->visc_op != HBSPH_VISC_OP_CONSISTENT), sim->comm, PETSC_ERR_SUP, "-test_moving_walls needs -wall_velocity zero|morris and -visc_operator morris|normalised");
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    P->rho[i] = sim->eos.rho0 * (1.0 + 0.01 * (Hash01(P->gid[i], 21) - 0.5));
    if (HbsphIsFluid(P, i))
      for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = Hash01(P->gid[i], 22 + k);
    else WallVelocity(P, i, &P->u[i * d]);
  }
  sim->dt = 1e-3;
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphUpdateOperatorGeometry(sim));
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphViscousSolverPrepare(sim->vs));
  PetscCall(HbsphViscousSolverGetObjects(sim->vs, &snes, &U, &B, &A));
  PetscCall(HbsphViscousSolverGetPicardOperator(sim->vs, &Jp));
  PetscCall(VecDuplicate(U, &F));
  PetscCall(VecDuplicate(U, &AU));
  PetscCall(SNESComputeFunction(snes, U, F));
  PetscCall(SNESComputeJacobian(snes, U, A, A));
  PetscCall(MatMult(Jp, U, AU)); /* A = As (x) I, or with free-slip walls the Picard operator A + N */
  /* AU - W b - g - F, g_i = theta dt w_i sum_walls mu_ij K_ij beta_ij U_j (the walls' velocities, which
     the matrix does not see: they are the Picard iteration's right-hand side); a free-slip wall's
     du_ij = -n n^T (u_i - U_j) has its u_i part in N (pair term and, with G-dependent residuals, its part of
     G_i tau'_i): g holds its U_j part n n^T U_j (zero for walls at rest), so that N is checked here */
  {
    const PetscScalar *b, *f;
    PetscCall(VecGetArray(AU, &u));
    PetscCall(VecGetArrayRead(B, &b));
    PetscCall(VecGetArrayRead(F, &f));
    for (PetscInt i = 0; i < P->n_fluid; i++) {
      const PetscReal w = P->rho[i] / sim->eos.rho0;
      PetscReal       g[HBSPH_MAX_DIM] = {0, 0, 0}, Ss[9] = {0}, Gs[9], tau[HBSPH_MAX_DIM] = {0, 0, 0}, duU[HBSPH_MAX_DIM];
      PetscBool       slip = PETSC_FALSE;
      for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
        const PetscInt       j = sim->N->idx[q];
        HbsphViscousPairTerm t;
        if (HbsphIsFluid(P, j)) continue;
        if (HbsphIsSlipWall(P, j)) {
          /* the free-slip wall's U_j part of du, n n^T U_j, and of G_i */
          const PetscReal zero[HBSPH_MAX_DIM] = {0, 0, 0};
          PetscReal       rij[HBSPH_MAX_DIM];
          (void)HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
          HbsphSlipWallDifference(d, &P->wnormal[j * d], zero, &P->u[j * d], duU);
          HbsphGradientAdd(d, P->vol[j], sim->N->F[q], rij, duU, Ss);
          slip = PETSC_TRUE;
        }
        /* walls at rest or Morris: the pair term is c (U_j - u_i), c = mu_ij K_ij beta_ij w_ij */
        if (d == 2) HbsphViscousPair(2, sim, i, q, P->u, &t);
        else HbsphViscousPair(3, sim, i, q, P->u, &t);
        const PetscReal c = sim->theta * sim->dt * w * t.c;
        for (PetscInt k = 0; k < d; k++) g[k] += c * (t.slip ? duU[k] : P->u[j * d + k]);
        if (t.quadratic)
          for (PetscInt k = 0; k < d; k++) tau[k] -= c * t.v[k];
      }
      if (slip) {
        /* the residual holds G_i tau'_i (quadratic walls, the consistent operator: PicardLoopOperators) with
           tau'_i = -sum_quadratic c_ij v_ij + theta dt w_i mu_i s1_i; the slip walls' U_j part of G_i there */
        if (sim->visc_op == HBSPH_VISC_OP_CONSISTENT)
          for (PetscInt k = 0; k < d; k++) tau[k] += sim->theta * sim->dt * w * P->mu[i] * P->s1[i * d + k];
        HbsphGradientApply(d, Ss, sim->need_R ? &P->R[i * d * d] : NULL, Gs);
        for (PetscInt a = 0; a < d; a++)
          for (PetscInt b = 0; b < d; b++) g[a] -= Gs[a * d + b] * tau[b];
      }
      for (PetscInt k = 0; k < d; k++) u[i * d + k] -= w * b[i * d + k] + g[k] + f[i * d + k];
    }
    PetscCall(VecRestoreArrayRead(F, &f));
    PetscCall(VecRestoreArrayRead(B, &b));
    PetscCall(VecRestoreArray(AU, &u));
  }
  PetscCall(VecNorm(AU, NORM_INFINITY, &nr));
  PetscCall(VecNorm(F, NORM_INFINITY, &nf));
  {
    PetscReal nu;
    PetscCall(VecNorm(U, NORM_INFINITY, &nu));
    /* round-off of row sums of ~30 terms of size up to theta dt mu K u ~ O(|u|) */
    CHECK(nr < 1e-12 * nu, "Picard matrix: |A u - W b - g - F(u)| = %g, |u| = %g (tol 1e-12 |u|)", (double)nr, (double)nu);
    PetscCall(PetscPrintf(sim->comm, "Picard matrix against the residual at frozen viscosity: |A u - W b - g - F(u)|_inf = %.3e (|F| = %.3e, |u| = %.3e)\n", (double)nr, (double)nf, (double)nu));
  }
  PetscCall(VecDestroy(&F));
  PetscCall(VecDestroy(&AU));
  PetscFunctionReturn(0);
}

/* The exact Jacobian (factored, and assembled as one matrix) against central differences of the residual,
   at a velocity field whose shear rates all lie far above gd0 (F is smooth there: the regularisation's kink
   at gd0 is out of reach of the differencing step). */
static PetscErrorCode TestExactJacobian(HbsphSim sim)
{
  HbsphParticles      *P = sim->P;
  const PetscInt       d = P->dim;
  SNES                 snes;
  Vec                  U, V, Up, Fp, Fm, Jv, Av, FD;
  Mat                  A, Jfull;
  HbsphViscousJacobian jac;
  const PetscReal     *G;
  PetscReal            gdmin = PETSC_MAX_REAL, ggdmin, eps, njv, nerr, npic, nfd;
  PetscScalar         *v;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_owned + P->n_ghost; i++) {
    P->rho[i] = sim->eos.rho0 * (1.0 + 0.01 * (Hash01(P->gid[i], 31) - 0.5));
    /* walls move (each with a velocity of its own): the wall velocity U_j enters the residual and the
       viscosity derivative through u_i - U_j */
    for (PetscInt k = 0; k < d; k++) P->u[i * d + k] = HbsphIsFluid(P, i) ? Hash01(P->gid[i], 32 + k) - 0.5 : 0.5 * (Hash01(P->gid[i], 35 + k) - 0.5);
  }
  sim->dt = 1e-3;
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphComputeShearRate(sim, P->u, NULL));
  PetscCall(HbsphViscousSolverPrepare(sim->vs));
  PetscCall(HbsphViscousSolverGetObjects(sim->vs, &snes, &U, NULL, NULL));
  PetscCall(HbsphViscousSolverGetPicardOperator(sim->vs, &A)); /* As (x) I, or with free-slip walls A + N */
  PetscCall(HbsphViscousSolverGetJacobian(sim->vs, &jac, &G));
  PetscCall(VecDuplicate(U, &V));
  PetscCall(VecDuplicate(U, &Up));
  PetscCall(VecDuplicate(U, &Fp));
  PetscCall(VecDuplicate(U, &Fm));
  PetscCall(VecDuplicate(U, &Jv));
  PetscCall(VecDuplicate(U, &Av));
  PetscCall(VecDuplicate(U, &FD));
  PetscCall(VecGetArray(V, &v));
  for (PetscInt i = 0; i < P->n_fluid; i++)
    for (PetscInt k = 0; k < d; k++) v[i * d + k] = Hash01(P->gid[i], 41 + k) - 0.5;
  PetscCall(VecRestoreArray(V, &v));
  /* the factors at U: the residual loads U's velocity, shear rates, viscosities and gradients */
  PetscCall(SNESComputeFunction(snes, U, Fp));
  for (PetscInt i = 0; i < P->n_fluid; i++) gdmin = PetscMin(gdmin, P->gd[i]);
  PetscCall(MPIU_Allreduce(&gdmin, &ggdmin, 1, MPIU_REAL, MPIU_MIN, sim->comm));
  PetscCall(HbsphViscousJacobianAssemblePicard(jac));
  {
    /* The operator options' assembly at the residual's point takes that residual's pair terms
       (-visc_pair_record, the default): it must be the one evaluated anew, bitwise, the Picard matrix and
       the product alike. The central differences below test the first. */
    PetscBool record;
    PetscReal nd;
    PetscCall(HbsphViscousJacobianGetRecord(jac, &record));
    PetscCall(HbsphViscousJacobianAssembleExact(jac, G, PETSC_TRUE));
    PetscCall(HbsphViscousJacobianMult(jac, V, Jv));
    PetscCall(MatMult(A, V, Av));
    PetscCall(HbsphViscousJacobianAssembleExact(jac, G, PETSC_FALSE));
    PetscCall(HbsphViscousJacobianMult(jac, V, Fm));
    PetscCall(MatMult(A, V, FD));
    CHECK(record == (PetscBool)!HbsphOperatorsArePaper(sim), "pair record: kept %d with the %s operators", (int)record, HbsphOperatorsArePaper(sim) ? "paper's" : "options'");
    PetscCall(VecAXPY(Fm, -1.0, Jv));
    PetscCall(VecNorm(Fm, NORM_INFINITY, &nd));
    CHECK(nd == 0.0, "exact Jacobian from the residual's record against the one evaluated anew: |J v - J' v| = %g (bitwise expected)", (double)nd);
    PetscCall(VecAXPY(FD, -1.0, Av));
    PetscCall(VecNorm(FD, NORM_INFINITY, &nd));
    CHECK(nd == 0.0, "Picard matrix from the residual's record against the one evaluated anew: |A v - A' v| = %g (bitwise expected)", (double)nd);
  }
  /* central differences, step eps |V| = 1e-5: a shear-rate change of about eps / dx = 2e-4 1/s against the
     smallest shear rate (checked below to be above 0.1 1/s, 100 gd0): truncation (eps gd'/gd)^2 ~ 1e-6 relative
     at worst, round-off 1e-16 / 1e-5 ~ 1e-11 */
  eps = 1e-5;
  PetscCall(VecWAXPY(Up, eps, V, U));
  PetscCall(SNESComputeFunction(snes, Up, Fp));
  PetscCall(VecWAXPY(Up, -eps, V, U));
  PetscCall(SNESComputeFunction(snes, Up, Fm));
  PetscCall(VecWAXPY(FD, -1.0, Fm, Fp));
  PetscCall(VecScale(FD, 0.5 / eps));
  PetscCall(VecNorm(FD, NORM_INFINITY, &nfd));
  PetscCall(VecNorm(Jv, NORM_INFINITY, &njv));
  PetscCall(VecAXPY(Av, -1.0, FD));
  PetscCall(VecNorm(Av, NORM_INFINITY, &npic));
  PetscCall(VecAXPY(FD, -1.0, Jv));
  PetscCall(VecNorm(FD, NORM_INFINITY, &nerr));
  CHECK(ggdmin > 100.0 * sim->rheo.gamma0, "Jacobian test: smallest shear rate %g is too close to gd0 %g for the differences", (double)ggdmin, (double)sim->rheo.gamma0);
  /* 1e-5: the differencing error above is about 1e-6 at worst; a wrong or missing pair term (a factor 1/2 of
     the pair mean, a sign, the Shepard chain of the walls) errs by a sizeable fraction of the viscosity
     correction, which is npic (the Picard matrix alone), asserted to be 100 times the tolerance */
  CHECK(nerr < 1e-5 * njv, "exact Jacobian: |J v - FD| = %g, |J v| = %g (tol 1e-5 |J v|)", (double)nerr, (double)njv);
  CHECK(npic > 1e-3 * njv, "the viscosity correction of the Jacobian is too small to be tested: |A v - FD| = %g, |J v| = %g", (double)npic, (double)njv);
  PetscCall(PetscPrintf(sim->comm, "exact Jacobian against central differences of the residual: |J v - FD|_inf = %.3e, |J v|_inf = %.3e, Picard matrix alone %.3e (min shear rate %.3g)\n", (double)nerr, (double)njv, (double)npic, (double)ggdmin));

  /* the assembled two-ring matrix (the paper's operators) equals the factored product, and every one of its
     columns equals the central difference of the residual along that unknown (entries outside the stencil
     included) */
  if (!HbsphOperatorsArePaper(sim)) goto done;
  PetscCall(HbsphViscousJacobianGetAssembled(jac, &Jfull));
  PetscCall(MatMult(Jfull, V, Up));
  PetscCall(VecAXPY(Up, -1.0, Jv));
  PetscCall(VecNorm(Up, NORM_INFINITY, &nerr));
  CHECK(nerr < 1e-12 * njv, "assembled Jacobian against the factored one: |J v - J_f v| = %g, |J v| = %g (tol 1e-12 |J v|)", (double)nerr, (double)njv);
  {
    PetscInt  N, lo, hi;
    PetscReal worst = 0.0, jmax;
    Vec       col;
    PetscCall(VecGetSize(U, &N));
    PetscCall(VecGetOwnershipRange(U, &lo, &hi));
    PetscCall(VecDuplicate(U, &col));
    PetscCall(MatNorm(Jfull, NORM_MAX, &jmax));
    for (PetscInt c = 0; c < N; c++) {
      PetscReal e;
      PetscCall(VecCopy(U, Up));
      if (c >= lo && c < hi) PetscCall(VecSetValue(Up, c, eps, ADD_VALUES));
      PetscCall(VecAssemblyBegin(Up));
      PetscCall(VecAssemblyEnd(Up));
      PetscCall(SNESComputeFunction(snes, Up, Fp));
      PetscCall(VecCopy(U, Up));
      if (c >= lo && c < hi) PetscCall(VecSetValue(Up, c, -eps, ADD_VALUES));
      PetscCall(VecAssemblyBegin(Up));
      PetscCall(VecAssemblyEnd(Up));
      PetscCall(SNESComputeFunction(snes, Up, Fm));
      PetscCall(VecWAXPY(FD, -1.0, Fm, Fp));
      PetscCall(VecScale(FD, 0.5 / eps));
      PetscCall(MatGetColumnVector(Jfull, col, c));
      PetscCall(VecAXPY(FD, -1.0, col));
      PetscCall(VecNorm(FD, NORM_INFINITY, &e));
      worst = PetscMax(worst, e);
    }
    /* the same differencing error bound as above, relative to the largest entry */
    CHECK(worst < 1e-5 * jmax, "assembled Jacobian column by column: max |J_ij - FD_ij| = %g, max |J_ij| = %g (tol 1e-5)", (double)worst, (double)jmax);
    PetscCall(PetscPrintf(sim->comm, "assembled exact Jacobian (%" PetscInt_FMT " columns) against central differences: max entry error %.3e of max entry %.3e\n", N, (double)worst, (double)jmax));
    PetscCall(VecDestroy(&col));
  }
  PetscCall(MatDestroy(&Jfull));
done:
  PetscCall(VecDestroy(&V));
  PetscCall(VecDestroy(&Up));
  PetscCall(VecDestroy(&Fp));
  PetscCall(VecDestroy(&Fm));
  PetscCall(VecDestroy(&Jv));
  PetscCall(VecDestroy(&Av));
  PetscCall(VecDestroy(&FD));
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  HbsphSim sim;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  {
    PetscBool has_ny;
    PetscCall(PetscOptionsHasName(NULL, NULL, "-ny", &has_ny));
    PetscCall(PetscOptionsInsertString(NULL, "-visc_solver picard -skin 0.3"));
    /* the exact Jacobian (test 7): of the paper's operators, and of the operator options with the pair
       shear rate (HbsphOperatorsHaveExactJacobian; the sets these tests run: any but deconvolved gradients
       or the particle shear rate) */
    {
      const char *ops[] = {"-shear_gradient", "-shear_rate", "-visc_operator"};
      char        wv[64] = "zero", set_name[64] = "paper";
      PetscBool   paper  = PETSC_TRUE, set;
      for (size_t k = 0; k < sizeof ops / sizeof ops[0]; k++) {
        PetscCall(PetscOptionsHasName(NULL, NULL, ops[k], &set));
        if (set) paper = PETSC_FALSE;
      }
      /* the paper's operators unless the test chooses others (the poiseuille scene's default is the
         accurate set) */
      PetscCall(PetscOptionsGetString(NULL, NULL, "-operators", set_name, sizeof set_name, &set));
      if (!set) PetscCall(PetscOptionsInsertString(NULL, "-operators paper"));
      if (strcmp(set_name, "paper")) paper = PETSC_FALSE;
      PetscCall(PetscOptionsGetString(NULL, NULL, "-wall_velocity", wv, sizeof wv, NULL));
      PetscCall(PetscStrInList(wv, "zero,morris", ',', &set));
      if (paper && set) PetscCall(PetscOptionsInsertString(NULL, "-visc_jacobian exact"));
      if (!paper) {
        char      sr[64], sg[64] = "corrected", rh[64] = "";
        PetscBool has_jac;
        /* the set's own shear rate (accurate: pair; paper: particle) unless chosen; not for a Newtonian
           fluid: its Jacobian is the Picard matrix, nothing to test */
        PetscCall(PetscStrncpy(sr, strcmp(set_name, "accurate") ? "particle" : "pair", sizeof sr));
        PetscCall(PetscOptionsGetString(NULL, NULL, "-rheology", rh, sizeof rh, NULL));
        if (!strcmp(rh, "newtonian")) PetscCall(PetscStrncpy(sr, "none", sizeof sr));
        PetscCall(PetscOptionsGetString(NULL, NULL, "-shear_rate", sr, sizeof sr, NULL));
        PetscCall(PetscOptionsGetString(NULL, NULL, "-shear_gradient", sg, sizeof sg, NULL));
        PetscCall(PetscOptionsHasName(NULL, NULL, "-visc_jacobian", &has_jac));
        if (!has_jac && !strcmp(sr, "pair") && strcmp(sg, "deconvolved")) PetscCall(PetscOptionsInsertString(NULL, "-visc_jacobian exact"));
      }
    }
    if (!has_ny) PetscCall(PetscOptionsInsertString(NULL, "-ny 11")); /* the default layout; -ny N to change it */
  }
  PetscCall(PetscOptionsGetBool(NULL, NULL, "-test_moving_walls", &moving_walls, NULL));
  PetscCall(PetscOptionsGetBool(NULL, NULL, "-upper_wall_slip", &slip_walls, NULL));
  PetscCall(HbsphSimCreate(PETSC_COMM_WORLD, &sim));
  PetscCall(HbsphSimSetFromOptions(sim));
  PetscCall(HbsphSimSetUp(sim));
  body_x = sim->body[0];
  PetscCall(TestUniformPressure(sim));
  if (!slip_walls) PetscCall(TestQuadraticLattice(sim)); /* 5: a no-slip flow */
  {
    char      csv[PETSC_MAX_PATH_LEN];
    PetscBool set;
    PetscCall(PetscOptionsGetString(NULL, NULL, "-lattice_csv", csv, sizeof csv, &set));
    if (set) PetscCall(TestLatticeSteady(sim, csv));
  }
  PetscCall(Disorder(sim));
  PetscCall(TestLinearGradient(sim));
  if (!slip_walls) PetscCall(TestCouetteDisordered(sim)); /* 6: the upper walls sliding */
  PetscCall(TestSlipWall(sim));
  PetscCall(TestMomentum(sim));
  PetscCall(TestHalfLoop(sim));
  PetscCall(TestPicardConsistency(sim));
  {
    HbsphViscJacobianType jtype;
    PetscCall(HbsphViscousSolverGetJacobianType(sim->vs, &jtype));
    if (jtype == HBSPH_VISC_JACOBIAN_EXACT) PetscCall(TestExactJacobian(sim));
  }
  PetscCall(HbsphSimDestroy(&sim));
  PetscCall(HbsphSceneFinalizePackage());
  PetscCall(HbsphRheologyFinalizePackage());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%d failure(s)\n", failures));
  PetscCall(PetscFinalize());
  return failures ? 1 : 0;
}
