/* Plane Poiseuille flow between no-slip walls at y = 0 and y = H, periodic along x (and z in 3D), driven
   by a pressure gradient G applied as a body force G/rho0 along x; fluid at rest at t = 0.
   Layout (PHYSICS.md "The benchmark"): ny rows from wall to wall inclusive, dx = H/(ny - 1), wall rows at
   y = 0 and y = H plus further ghost rows beyond them, fluid rows at y = j dx, j = 1 .. ny - 2. */
#include <hbsph/hbsph.h>
#include <hbsph/exact.h>

typedef struct {
  PetscReal H, G, lx;
  PetscInt  ny, nx, nz, layers;
} Poiseuille;

static Poiseuille poiseuille; /* one scene per run */

/* The model's ideal (unregularised) exact profile. */
static PetscErrorCode Exact(HbsphSim sim, const PetscReal *x, PetscReal *u)
{
  PetscReal k = sim->rheo.k, n = sim->rheo.n, tau0 = sim->rheo.tau0;

  PetscFunctionBeginUser;
  if (!strcmp(sim->rheology_name, "newtonian")) {
    n    = 1.0;
    tau0 = 0.0;
  } else if (!strcmp(sim->rheology_name, "bingham")) n = 1.0;
  else if (!strcmp(sim->rheology_name, "power_law")) tau0 = 0.0;
  for (PetscInt d = 0; d < sim->dim; d++) u[d] = 0.0;
  u[0] = HbsphPoiseuilleExact(x[1], poiseuille.H, poiseuille.G, k, n, tau0);
  PetscFunctionReturn(0);
}

static PetscBool FluidInside(HbsphSim sim, const PetscReal *x)
{
  return (PetscBool)(x[1] > 0.0 && x[1] < poiseuille.H);
}

/* Distance to the nearer wall plane, y = 0 or y = H, from either side. */
static PetscReal WallDistance(HbsphSim sim, const PetscReal *x)
{
  return PetscMin(PetscAbsReal(x[1]), PetscAbsReal(poiseuille.H - x[1]));
}

static PetscErrorCode CreateParticles(HbsphSim sim)
{
  const Poiseuille *s   = &poiseuille;
  const PetscInt    d   = sim->dim, jlo = -(s->layers - 1), jhi = s->ny - 1 + (s->layers - 1);
  const PetscInt    nyt = jhi - jlo + 1, nz = d == 3 ? s->nz : 1;
  const PetscReal   dx = sim->dx, mass = sim->eos.rho0 * PetscPowRealInt(dx, d);
  const PetscInt64  total = (PetscInt64)s->nx * nyt * nz;

  PetscFunctionBeginUser;
  /* Each rank makes every size-th particle; migration then hands them to their owners. */
  for (PetscInt64 g = sim->rank; g < total; g += sim->size) {
    const PetscInt ix = (PetscInt)(g % s->nx), j = jlo + (PetscInt)((g / s->nx) % nyt), iz = (PetscInt)(g / ((PetscInt64)s->nx * nyt));
    PetscReal      x[3] = {(ix + 0.5) * dx, j * dx, (iz + 0.5) * dx};
    const HbsphKind kind = (j <= 0 || j >= s->ny - 1) ? HBSPH_KIND_WALL : HBSPH_KIND_FLUID;
    PetscCall(HbsphParticlesAppend(sim->P, x, NULL, sim->eos.rho0, mass, g, kind));
  }
  PetscFunctionReturn(0);
}

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Poiseuille(HbsphSim sim, HbsphScene *scene)
{
  Poiseuille *s = &poiseuille;
  PetscReal   lx_in;
  PetscBool   set;

  PetscFunctionBeginUser;
  PetscOptionsBegin(sim->comm, NULL, "Poiseuille scene", "hbsph");
  s->ny = 21;
  PetscCall(PetscOptionsInt("-ny", "Particle rows across the channel, wall to wall inclusive (dx = H/(ny-1))", "", s->ny, &s->ny, NULL));
  PetscCheck(s->ny >= 5, sim->comm, PETSC_ERR_USER_INPUT, "-ny %" PetscInt_FMT " is too small: allowed >= 5 (three fluid rows inside the kernel support of 3 dx)", s->ny);
  s->H = 0.5;
  PetscCall(PetscOptionsReal("-height", "Channel height H (m)", "", s->H, &s->H, NULL));
  PetscCheck(s->H > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-height %g is out of range: allowed > 0", (double)s->H);
  s->G = 10.0;
  PetscCall(PetscOptionsReal("-dpdx", "Pressure-gradient magnitude G (Pa/m), applied as body force G/rho0 along x", "", s->G, &s->G, NULL));
  PetscCheck(s->G >= 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-dpdx %g is out of range: allowed >= 0", (double)s->G);
  sim->dx = s->H / (s->ny - 1);
  lx_in   = 12 * sim->dx;
  PetscCall(PetscOptionsReal("-lx", "Periodic length along x (and z in 3D) (m); rounded to whole spacings; default 12 dx", "", lx_in, &lx_in, &set));
  PetscCheck(lx_in > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-lx %g is out of range: allowed > 0", (double)lx_in);
  s->layers = 3;
  PetscCall(PetscOptionsInt("-wall_layers", "Rows of wall (ghost) particles on each wall, including the one on the wall", "", s->layers, &s->layers, NULL));
  PetscCheck(s->layers >= 3, sim->comm, PETSC_ERR_USER_INPUT, "-wall_layers %" PetscInt_FMT " is out of range: allowed >= 3 (the kernel reaches 3 dx)", s->layers);
  PetscOptionsEnd();

  s->nx = PetscMax(1, (PetscInt)PetscFloorReal(lx_in / sim->dx + 0.5));
  s->nz = s->nx;
  s->lx = s->nx * sim->dx;

  PetscCall(PetscStrncpy(scene->name, "poiseuille", sizeof(scene->name)));
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    scene->lo[k]       = 0.0;
    scene->hi[k]       = s->lx;
    scene->periodic[k] = PETSC_TRUE;
  }
  scene->lo[1]       = -(s->layers - 0.5) * sim->dx;
  scene->hi[1]       = s->H + (s->layers - 0.5) * sim->dx;
  scene->periodic[1] = PETSC_FALSE;
  scene->ny          = s->ny;
  scene->height      = s->H;
  scene->G           = s->G;
  scene->has_exact   = PETSC_TRUE;
  scene->exact       = Exact;
  scene->create_particles = CreateParticles;
  scene->fluid_inside     = FluidInside;
  scene->wall_distance    = WallDistance;

  /* Body force and the terms this scene needs: no free surface, walls yes. */
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) sim->body[k] = 0.0;
  sim->body[0]             = s->G / sim->eos.rho0;
  sim->terms.continuity    = PETSC_TRUE;
  sim->terms.delta_sph     = PETSC_TRUE;
  sim->terms.pressure      = PETSC_TRUE;
  sim->terms.body_force    = s->G > 0.0 ? PETSC_TRUE : PETSC_FALSE;
  sim->terms.viscosity     = PETSC_TRUE;
  sim->terms.walls         = PETSC_TRUE;
  sim->terms.free_surface  = PETSC_FALSE;
  {
    PetscReal u[3], xc[3] = {0.0, 0.5 * s->H, 0.0};
    PetscCall(Exact(sim, xc, u));
    scene->u_ref = u[0];
  }
  PetscFunctionReturn(0);
}
