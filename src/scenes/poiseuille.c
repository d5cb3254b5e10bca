/* Plane Poiseuille flow between no-slip walls at y = 0 and y = H, periodic along x (and z in 3D), driven
   by a pressure gradient G applied as a body force G/rho0 along x; fluid at rest at t = 0. With
   -upper_wall_speed U the wall y = H slides along x (plane Couette-Poiseuille flow); with -upper_wall_slip it
   is a free-slip wall (no tangential stress), and the profile is the lower half of the channel of height 2 H
   (the incline's, with G for rho g sin(alpha)).
   Layout (PHYSICS.md "The benchmark"): ny rows from wall to wall inclusive, dx = H/(ny - 1), wall rows at
   y = 0 and y = H plus further ghost rows behind them (-wall_layers in all), fluid rows at y = j dx,
   j = 1 .. ny - 2. A free-slip wall is left out of the viscous operators (HBSPH_KIND_SLIP_WALL), so its
   surface lies half a spacing beyond the last fluid row, as a free surface does (the incline, the tank's
   floor): with -upper_wall_slip, dx = H/(ny - 3/2) and the upper wall rows start at y = H + dx/2. */
#include <hbsph/hbsph.h>
#include <hbsph/exact.h>

typedef struct {
  PetscReal H, G, lx, U;
  PetscInt  ny, nx, nz;
  PetscBool slip; /* the upper wall free slip */
} Poiseuille;

/* The model's ideal (unregularised) exact profile: the Herschel-Bulkley channel with walls at rest; with
   a sliding upper wall, plane Couette flow u = U y/H (uniform stress, so uniform shear rate, for any
   rheology) plus, for a Newtonian fluid, the parabola of the pressure gradient. */
static PetscErrorCode Exact(HbsphSim sim, const PetscReal *x, PetscReal *u)
{
  const Poiseuille *s = (const Poiseuille *)sim->scene.ctx;
  PetscReal         k = sim->rheo.k, n = sim->rheo.n, tau0 = sim->rheo.tau0;

  PetscFunctionBeginUser;
  HbsphRheologyEffective(sim->mu_fn, &sim->rheo, &n, &tau0);
  for (PetscInt d = 0; d < sim->dim; d++) u[d] = 0.0;
  if (s->slip) u[0] = HbsphPoiseuilleExact(PetscMin(x[1], s->H), 2.0 * s->H, s->G, k, n, tau0);
  else if (s->U == 0.0) u[0] = HbsphPoiseuilleExact(x[1], s->H, s->G, k, n, tau0);
  else u[0] = s->U * x[1] / s->H + 0.5 * s->G / k * x[1] * (s->H - x[1]); /* G = 0 unless Newtonian */
  PetscFunctionReturn(0);
}

static PetscBool FluidInside(HbsphSim sim, const PetscReal *x)
{
  const Poiseuille *s = (const Poiseuille *)sim->scene.ctx;
  return (PetscBool)(x[1] > 0.0 && x[1] < s->H);
}

/* The walls are the planes y = 0 and y = H: the slab 0 <= y <= H, unbounded along x and z. */
static PetscReal WallSurface(HbsphSim sim, const PetscReal *x, PetscReal *normal)
{
  const Poiseuille *s     = (const Poiseuille *)sim->scene.ctx;
  const PetscReal   lo[3] = {PETSC_MIN_REAL, 0.0, PETSC_MIN_REAL}, hi[3] = {PETSC_MAX_REAL, s->H, PETSC_MAX_REAL};
  return HbsphBoxSurface(sim->dim, lo, hi, x, normal);
}

static PetscErrorCode CreateParticles(HbsphSim sim)
{
  const Poiseuille *s   = (const Poiseuille *)sim->scene.ctx;
  const PetscInt    d   = sim->dim, jlo = -(sim->wall_layers - 1), jhi = s->ny - 1 + (sim->wall_layers - 1);
  const PetscInt    nyt = jhi - jlo + 1, nz = d == 3 ? s->nz : 1;
  const PetscReal   dx = sim->dx, mass = sim->eos.rho0 * PetscPowRealInt(dx, d);
  const PetscInt64  total = (PetscInt64)s->nx * nyt * nz;

  PetscFunctionBeginUser;
  /* Each rank makes every size-th particle; migration then hands them to their owners. */
  for (PetscInt64 g = sim->rank; g < total; g += sim->size) {
    const PetscInt  ix = (PetscInt)(g % s->nx), j = jlo + (PetscInt)((g / s->nx) % nyt), iz = (PetscInt)(g / ((PetscInt64)s->nx * nyt));
    PetscReal       x[3] = {(ix + 0.5) * dx, j * dx, (iz + 0.5) * dx};
    const HbsphKind kind = j <= 0 ? HBSPH_KIND_WALL : (j >= s->ny - 1 ? (s->slip ? HBSPH_KIND_SLIP_WALL : HBSPH_KIND_WALL) : HBSPH_KIND_FLUID);
    PetscReal       u[3] = {j >= s->ny - 1 ? s->U : 0.0, 0.0, 0.0};
    PetscCall(HbsphParticlesAppend(sim->P, x, u, sim->eos.rho0, mass, g, kind));
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode View(HbsphSim sim, PetscViewer viewer)
{
  const Poiseuille *s = (const Poiseuille *)sim->scene.ctx;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "Channel: %" PetscInt_FMT " rows wall to wall, H %g, G %g, periodic length %g%s\n", s->ny, (double)s->H, (double)s->G, (double)s->lx, s->U != 0.0 ? ", upper wall sliding" : (s->slip ? ", upper wall free slip" : "")));
  PetscFunctionReturn(0);
}

static PetscErrorCode Report(HbsphSim sim, HbsphSummary summary)
{
  const Poiseuille *s = (const Poiseuille *)sim->scene.ctx;

  PetscFunctionBeginUser;
  PetscCall(HbsphSummaryAddInt(summary, "ny", s->ny));
  PetscCall(HbsphSummaryAddReal(summary, "height", s->H));
  PetscCall(HbsphSummaryAddReal(summary, "dpdx", s->G));
  PetscCall(HbsphSummaryAddReal(summary, "upper_wall_speed", s->U));
  PetscCall(HbsphSummaryAddBool(summary, "upper_wall_slip", s->slip));
  PetscFunctionReturn(0);
}

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Poiseuille(HbsphSim sim, HbsphScene *scene)
{
  Poiseuille *s;
  PetscReal   lx_in;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&s));
  scene->ctx     = s;
  PetscOptionsBegin(sim->comm, NULL, "Scene poiseuille: plane Poiseuille flow (the paper's benchmark)", "hbsph");
  s->ny = 21;
  PetscCall(PetscOptionsInt("-ny", "Particle rows across the channel, wall to wall inclusive (dx = H/(ny-1); H/(ny - 3/2) with -upper_wall_slip)", "", s->ny, &s->ny, NULL));
  PetscCheck(s->ny >= 5, sim->comm, PETSC_ERR_USER_INPUT, "-ny %" PetscInt_FMT " is out of range: allowed >= 5 (three fluid rows inside the kernel support of 3 dx)", s->ny);
  s->H = 0.5;
  PetscCall(PetscOptionsReal("-height", "Channel height H (m)", "", s->H, &s->H, NULL));
  PetscCheck(s->H > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-height %g is out of range: allowed > 0", (double)s->H);
  s->G = 10.0;
  PetscCall(PetscOptionsReal("-dpdx", "Pressure-gradient magnitude G (Pa/m), applied as body force G/rho0 along x", "", s->G, &s->G, NULL));
  PetscCheck(s->G >= 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-dpdx %g is out of range: allowed >= 0", (double)s->G);
  s->U = 0.0;
  PetscCall(PetscOptionsReal("-upper_wall_speed", "Speed U of the upper wall y = H along x (m/s): plane Couette-Poiseuille flow; the exact profile needs -dpdx 0 unless -rheology newtonian", "", s->U, &s->U, NULL));
  PetscCheck(PetscAbsReal(s->U) < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-upper_wall_speed %g is out of range: allowed finite", (double)s->U);
  s->slip = PETSC_FALSE;
  PetscCall(PetscOptionsBool("-upper_wall_slip", "The upper wall y = H free slip (no tangential stress) instead of no slip: the exact profile is the lower half of the channel of height 2 H", "", s->slip, &s->slip, NULL));
  PetscCheck(!s->slip || s->U == 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-upper_wall_slip and -upper_wall_speed %g exclude each other: a free-slip wall carries no tangential stress, so it drives no flow", (double)s->U);
  sim->dx = s->H / (s->slip ? s->ny - 1.5 : s->ny - 1);
  lx_in   = 12 * sim->dx;
  PetscCall(PetscOptionsReal("-lx", "Periodic length along x (and z in 3D) (m); rounded to whole spacings; default 12 dx", "", lx_in, &lx_in, NULL));
  PetscCheck(lx_in > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-lx %g is out of range: allowed > 0", (double)lx_in);
  /* counted in spacings below: the count must fit an integer (the preflight then bounds the particles) */
  PetscCheck(lx_in / sim->dx < 1e9, sim->comm, PETSC_ERR_USER_INPUT, "-lx %g is out of range: allowed < 1e9 spacings (%g m at dx %g)", (double)lx_in, (double)(1e9 * sim->dx), (double)sim->dx);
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
  scene->lo[1]            = -(sim->wall_layers - 0.5) * sim->dx;
  scene->hi[1]            = (s->slip ? (s->ny - 1) * sim->dx : s->H) + (sim->wall_layers - 0.5) * sim->dx; /* the upper wall's first row */
  scene->periodic[1]      = PETSC_FALSE;
  scene->exact            = Exact;
  sim->slip_walls         = s->slip;
  scene->create_particles = CreateParticles;
  scene->fluid_inside     = FluidInside;
  scene->wall_surface     = WallSurface;
  scene->view             = View;
  scene->report           = Report;

  /* Body force and the terms this scene needs: no free surface, walls yes. */
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) sim->body[k] = 0.0;
  sim->body[0]            = s->G / sim->eos.rho0;
  sim->terms = (HbsphTerms){.continuity = PETSC_TRUE, .delta_sph = PETSC_TRUE, .pressure = PETSC_TRUE, .body_force = (PetscBool)(s->G > 0.0), .viscosity = PETSC_TRUE, .walls = PETSC_TRUE};
  /* 0.75% / 0.18% at 21 / 41 rows against the paper operators' 13% / 3.4%, stable at 11 rows with the
     background pressure it brings (docs/OPERATORS.md "Defaults per scene") */
  scene->operators = HBSPH_OPERATORS_ACCURATE;
  if (s->U != 0.0 && s->G != 0.0 && sim->mu_fn != HbsphRheologyNewtonian) scene->exact = NULL; /* no closed form */
  {
    PetscReal u[3], xc[3] = {0.0, s->slip ? s->H : 0.5 * s->H, 0.0};
    PetscCall(Exact(sim, xc, u));
    scene->u_ref = PetscMax(PetscAbsReal(u[0]), PetscAbsReal(s->U));
  }
  /* the stress scale: the wall shear stress of the pressure-driven flow (whatever the rheology, by the
     force balance), plus that of the sliding wall's simple shear; it sets the default background pressure */
  {
    PetscReal n;
    HbsphRheologyEffective(sim->mu_fn, &sim->rheo, &n, NULL);
    scene->stress_ref = (s->slip ? 1.0 : 0.5) * s->G * s->H + (s->U != 0.0 ? sim->tau_yield + sim->rheo.k * PetscPowReal(PetscAbsReal(s->U) / s->H, n) : 0.0);
  }
  PetscFunctionReturn(0);
}
