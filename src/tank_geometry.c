/* Tanks and fluid blocks of the free-surface scenes: include/hbsph/tank.h. */
#include <hbsph/tank.h>
#include <hbsph/free_surface.h>

/* the open box of the tank's inside: x (z) between the ends, y from the floor up without bound */
static void InsideBox(const HbsphTank *t, PetscReal lo[], PetscReal hi[])
{
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    lo[k] = t->lo[k];
    hi[k] = t->hi[k];
  }
  lo[1] = 0.0;
  hi[1] = PETSC_MAX_REAL;
}

PetscReal HbsphTankWallSurface(const HbsphTank *t, const PetscReal *x, PetscReal *normal)
{
  PetscReal lo[HBSPH_MAX_DIM], hi[HBSPH_MAX_DIM];
  InsideBox(t, lo, hi);
  return HbsphBoxSurface(t->dim, lo, hi, x, normal);
}

PetscBool HbsphTankInBlock(const HbsphTank *t, const PetscReal *x)
{
  if (!(x[1] > t->blo[1] && x[1] < t->bhi[1])) return PETSC_FALSE;
  if (t->shape == HBSPH_BLOCK_CYLINDER) {
    const PetscReal a = x[0] - t->centre[0], b = t->dim == 3 ? x[2] - t->centre[2] : 0.0;
    return (PetscBool)(a * a + b * b < t->radius * t->radius);
  }
  for (PetscInt k = 0; k < t->dim; k++)
    if (k != 1 && !(x[k] > t->blo[k] && x[k] < t->bhi[k])) return PETSC_FALSE;
  return PETSC_TRUE;
}

/* In a wall: the floor slab below y = 0, or a side wall's slab below its top, within the wall layers. */
static PetscBool InWall(const HbsphTank *t, const PetscReal *x)
{
  const PetscReal thick = t->layers * t->dx;
  PetscBool       beyond = PETSC_FALSE; /* outside the inside box along x or z */
  for (PetscInt k = 0; k < t->dim; k++) {
    if (k == 1) continue;
    if (x[k] < t->lo[k] - thick || x[k] > t->hi[k] + thick) return PETSC_FALSE; /* beyond the walls altogether */
    if (x[k] < t->lo[k] || x[k] > t->hi[k]) beyond = PETSC_TRUE;
  }
  if (x[1] < -thick) return PETSC_FALSE;
  if (x[1] < 0.0) return PETSC_TRUE;
  return (PetscBool)(beyond && x[1] < t->wall_top);
}

/* Not in a wall and not below the floor's level: a particle under the slab, or beside the tank below the
   floor, has left it through a wall or over one, which InWall alone does not see (a slump on a free-slip
   floor lost one unseen until the Mach check: tau' = 0.05, docs/RESULTS.md). */
PetscBool HbsphTankFluidInside(const HbsphTank *t, const PetscReal *x)
{
  return (PetscBool)(!InWall(t, x) && x[1] >= 0.0);
}

void HbsphTankDomain(const HbsphTank *t, PetscReal top, PetscReal lo[], PetscReal hi[])
{
  const PetscReal thick = t->layers * t->dx;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    lo[k] = t->lo[k] - thick;
    hi[k] = t->hi[k] + thick;
  }
  lo[1] = -thick;
  hi[1] = PetscMax(top, t->wall_top);
}

PetscBool HbsphTankBlockFits(const HbsphTank *t, char why[], size_t len)
{
  const char *const axis[3] = {"x", "y", "z"};
  PetscReal         blo[HBSPH_MAX_DIM], bhi[HBSPH_MAX_DIM];

  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    blo[k] = t->blo[k];
    bhi[k] = t->bhi[k];
  }
  if (t->shape == HBSPH_BLOCK_CYLINDER) {
    blo[0] = t->centre[0] - t->radius;
    bhi[0] = t->centre[0] + t->radius;
    blo[2] = t->centre[2] - t->radius;
    bhi[2] = t->centre[2] + t->radius;
  }
  if (blo[1] < 0.0) {
    (void)PetscSNPrintf(why, len, "the block's bottom y = %g is below the floor y = 0", (double)blo[1]);
    return PETSC_FALSE;
  }
  for (PetscInt k = 0; k < t->dim; k++) {
    if (k == 1) continue;
    if (blo[k] < t->lo[k] - 1e-12 * t->dx || bhi[k] > t->hi[k] + 1e-12 * t->dx) {
      (void)PetscSNPrintf(why, len, "the block spans %s = %g .. %g, beyond the tank's walls at %s = %g and %g", axis[k], (double)blo[k], (double)bhi[k], axis[k], (double)t->lo[k], (double)t->hi[k]);
      return PETSC_FALSE;
    }
  }
  if (!(bhi[1] > blo[1])) {
    (void)PetscSNPrintf(why, len, "the block is empty (height %g)", (double)(bhi[1] - blo[1]));
    return PETSC_FALSE;
  }
  return PETSC_TRUE;
}

/* The lattice of the tank's particles: x_k = lo[k] + (i + 1/2) dx for i in [-L, n_k - L), y = (j + 1/2) dx
   for j in [-L, n_1 - L); n[k] points along axis k (1 beyond dim), their product returned. */
static PetscInt64 TankLattice(const HbsphTank *t, PetscInt n[HBSPH_MAX_DIM])
{
  PetscInt64 total = 1;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    if (k >= t->dim) n[k] = 1;
    else if (k == 1) n[k] = t->layers + (PetscInt)PetscCeilReal(PetscMax(t->wall_top, t->bhi[1]) / t->dx - 1e-9);
    else n[k] = (PetscInt)PetscFloorReal((t->hi[k] - t->lo[k]) / t->dx + 0.5) + 2 * t->layers;
    total *= n[k];
  }
  return total;
}

PetscReal HbsphTankParticleEstimate(const HbsphTank *t)
{
  const PetscInt L = t->layers;
  PetscInt       n[HBSPH_MAX_DIM];
  PetscReal      across = 1.0, inside = 1.0, fluid = 1.0;

  (void)TankLattice(t, n);
  for (PetscInt k = 0; k < t->dim; k++) {
    if (k == 1) continue;
    across *= n[k];         /* the floor's points in one row, under the side walls too */
    inside *= n[k] - 2 * L; /* those between the side walls */
  }
  /* the floor's L rows, and the side walls' points at y < wall_top (the rows j >= 0 with (j + 1/2) dx < wall_top) */
  const PetscReal walls = L * across + (across - inside) * PetscMax(PetscCeilReal(t->wall_top / t->dx - 0.5 - 1e-9), 0.0);
  if (t->shape == HBSPH_BLOCK_CYLINDER) fluid = t->dim == 3 ? PETSC_PI * t->radius * t->radius : 2.0 * t->radius;
  else
    for (PetscInt k = 0; k < t->dim; k++)
      if (k != 1) fluid *= t->bhi[k] - t->blo[k];
  fluid *= (t->bhi[1] - t->blo[1]) / PetscPowRealInt(t->dx, t->dim);
  return walls + fluid;
}

PetscErrorCode HbsphTankCreateParticles(HbsphSim sim, const HbsphTank *t)
{
  const PetscInt  d = t->dim, L = t->layers;
  const PetscReal dx = t->dx, vol = PetscPowRealInt(dx, d);
  PetscInt        n[HBSPH_MAX_DIM];
  const PetscInt64 total = TankLattice(t, n);

  PetscFunctionBeginUser;
  for (PetscInt64 g = sim->rank; g < total; g += sim->size) {
    const PetscInt idx[3] = {(PetscInt)(g % n[0]), (PetscInt)((g / n[0]) % n[1]), (PetscInt)(g / ((PetscInt64)n[0] * n[1]))};
    PetscReal      x[3] = {0, 0, 0}, u[3] = {0, 0, 0};
    for (PetscInt k = 0; k < d; k++) x[k] = (k == 1 ? 0.0 : t->lo[k]) + (idx[k] - L + 0.5) * dx;
    if (InWall(t, x)) PetscCall(HbsphParticlesAppend(sim->P, x, u, sim->eos.rho0, sim->eos.rho0 * vol, g, t->slip ? HBSPH_KIND_SLIP_WALL : HBSPH_KIND_WALL));
    else if (HbsphTankInBlock(t, x)) {
      const PetscReal rho = HbsphHydrostaticDensity(&sim->eos, sim->gravity, t->bhi[1] - x[1]);
      PetscCall(HbsphParticlesAppend(sim->P, x, u, rho, rho * vol, g, HBSPH_KIND_FLUID));
    }
  }
  PetscFunctionReturn(0);
}

/* The hooks of a tank scene: its context begins with the HbsphTank. */
static PetscReal TankSceneWallSurface(HbsphSim sim, const PetscReal *x, PetscReal *normal)
{
  return HbsphTankWallSurface((const HbsphTank *)sim->scene.ctx, x, normal);
}

static PetscBool TankSceneFluidInside(HbsphSim sim, const PetscReal *x)
{
  return HbsphTankFluidInside((const HbsphTank *)sim->scene.ctx, x);
}

static PetscReal TankSceneParticleEstimate(HbsphSim sim)
{
  return HbsphTankParticleEstimate((const HbsphTank *)sim->scene.ctx);
}

static PetscErrorCode TankSceneCreateParticles(HbsphSim sim)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphTankCreateParticles(sim, (const HbsphTank *)sim->scene.ctx));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphTankSceneSetUp(HbsphSim sim, HbsphScene *scene)
{
  PetscBool set;

  PetscFunctionBeginUser;
  scene->create_particles  = TankSceneCreateParticles;
  scene->particle_estimate = TankSceneParticleEstimate;
  scene->wall_surface     = TankSceneWallSurface;
  scene->fluid_inside     = TankSceneFluidInside;
  scene->gravity          = PETSC_TRUE;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) scene->periodic[k] = PETSC_FALSE;
  sim->terms = (HbsphTerms){.continuity = PETSC_TRUE, .delta_sph = PETSC_TRUE, .pressure = PETSC_TRUE, .body_force = PETSC_TRUE, .viscosity = PETSC_TRUE, .walls = PETSC_TRUE, .shifting = PETSC_TRUE, .free_surface = PETSC_TRUE};
  /* no steady state to wait for: the tank is at rest (the criterion would measure noise), the dam break a
     transient, the slump ends at rest (-ke_stop) */
  PetscCall(PetscOptionsHasName(NULL, NULL, "-steady_tol", &set));
  if (!set) sim->steady_tol = 0.0;
  PetscFunctionReturn(0);
}
