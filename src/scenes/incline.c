/* A Herschel-Bulkley layer of depth h flowing down a plane inclined at angle alpha, free surface on top,
   periodic along the slope (x, and z in 3D). Coordinates along (x) and normal to (y) the plane, the floor
   y = 0; gravity g (sin alpha, -cos alpha). The fluid starts at rest with the hydrostatic density of the
   normal component, p = rho0 g cos(alpha) (h - y).
   Closed form of the steady flow: the shear stress rho0 g sin(alpha) (h - y) vanishes at the surface as it
   does on the centre plane of the channel, so the profile is the lower half of the Poiseuille scene's with
   G = rho0 g sin(alpha) and H = 2 h: a plug of depth tau0/G under the surface, the no-slip floor below
   (include/hbsph/exact.h). The core reports profile.csv and err_l2_rel against it.
   Layout (the channel's, PHYSICS.md "The benchmark"): a row of wall particles on the floor y = 0 and
   -wall_layers - 1 rows below it, N fluid rows at y = j dx, j = 1 .. N, so that the fluid's mass reaches
   half a spacing above the top row: h = (N + 1/2) dx.
   Near the surface the kernel support is cut off: the viscous term sums over the neighbours that exist,
   which imposes no stress across the surface (the missing half of the sum is the stress-free condition, as
   the symmetric half of the channel is), and the shear rate is the SPH gradient over the same neighbours
   (it reads low by the missing fraction where the shear rate does not vanish; under the surface of this
   flow it vanishes, and for a yield-stress fluid the layer below the surface is a plug). The run measures
   both against the closed form. */
#include <hbsph/hbsph.h>
#include <hbsph/exact.h>
#include <hbsph/free_surface.h>

typedef struct {
  PetscReal angle, h, lx;
  PetscInt  n, nx, nz;
} Incline;

/* the driving stress gradient G = rho0 g sin(alpha) of the model's ideal profile */
static PetscReal Drive(HbsphSim sim)
{
  const Incline *s = (const Incline *)sim->scene.ctx;
  return sim->eos.rho0 * sim->gravity * PetscSinReal(s->angle * PETSC_PI / 180.0);
}

static PetscErrorCode Exact(HbsphSim sim, const PetscReal *x, PetscReal *u)
{
  const Incline *s = (const Incline *)sim->scene.ctx;
  PetscReal      k = sim->rheo.k, n = sim->rheo.n, tau0 = sim->rheo.tau0;

  PetscFunctionBeginUser;
  HbsphRheologyEffective(sim->mu_fn, &sim->rheo, &n, &tau0);
  for (PetscInt d = 0; d < sim->dim; d++) u[d] = 0.0;
  u[0] = HbsphPoiseuilleExact(PetscMin(x[1], s->h), 2.0 * s->h, Drive(sim), k, n, tau0);
  PetscFunctionReturn(0);
}

static PetscBool FluidInside(HbsphSim sim, const PetscReal *x)
{
  return (PetscBool)(x[1] > 0.0);
}

static PetscReal WallSurface(HbsphSim sim, const PetscReal *x, PetscReal *normal)
{
  const PetscReal lo[3] = {PETSC_MIN_REAL, 0.0, PETSC_MIN_REAL}, hi[3] = {PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL};
  return HbsphBoxSurface(sim->dim, lo, hi, x, normal);
}

static PetscErrorCode CreateParticles(HbsphSim sim)
{
  const Incline   *s   = (const Incline *)sim->scene.ctx;
  const PetscInt   d   = sim->dim, jlo = -(sim->wall_layers - 1), nyt = s->n - jlo + 1, nz = d == 3 ? s->nz : 1;
  const PetscReal  dx  = sim->dx, vol = PetscPowRealInt(dx, d), gn = sim->gravity * PetscCosReal(s->angle * PETSC_PI / 180.0);
  const PetscInt64 total = (PetscInt64)s->nx * nyt * nz;

  PetscFunctionBeginUser;
  for (PetscInt64 g = sim->rank; g < total; g += sim->size) {
    const PetscInt  ix = (PetscInt)(g % s->nx), j = jlo + (PetscInt)((g / s->nx) % nyt), iz = (PetscInt)(g / ((PetscInt64)s->nx * nyt));
    const PetscReal x[3] = {(ix + 0.5) * dx, j * dx, (iz + 0.5) * dx}, u[3] = {0, 0, 0};
    if (j <= 0) PetscCall(HbsphParticlesAppend(sim->P, x, u, sim->eos.rho0, sim->eos.rho0 * vol, g, HBSPH_KIND_WALL));
    else {
      const PetscReal rho = HbsphHydrostaticDensity(&sim->eos, gn, s->h - x[1]);
      PetscCall(HbsphParticlesAppend(sim->P, x, u, rho, rho * vol, g, HBSPH_KIND_FLUID));
    }
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode View(HbsphSim sim, PetscViewer viewer)
{
  const Incline *s = (const Incline *)sim->scene.ctx;
  PetscReal      u[3], x[3] = {0, s->h, 0};

  PetscFunctionBeginUser;
  PetscCall(Exact(sim, x, u));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Incline: angle %g deg, depth %g, %" PetscInt_FMT " fluid rows, periodic length %g; G = rho0 g sin(alpha) = %g, plug depth tau0/G = %g, surface speed (closed form) %g\n", (double)s->angle, (double)s->h, s->n, (double)s->lx, (double)Drive(sim), (double)(sim->tau_yield / Drive(sim)), (double)u[0]));
  PetscFunctionReturn(0);
}

static PetscErrorCode Report(HbsphSim sim, HbsphSummary summary)
{
  const Incline  *s = (const Incline *)sim->scene.ctx;
  HbsphParticles *P = sim->P;
  const PetscInt  d = sim->dim;
  PetscReal       u[3], x[3] = {0, s->h, 0}, loc[2] = {0, 0}, glob[2], top = 0.0, gtop;

  PetscFunctionBeginUser;
  PetscCall(Exact(sim, x, u));
  /* the surface: the mean speed of the particles flagged on it, and the top of the fluid */
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    top = PetscMax(top, P->x[i * d + 1]);
    if (P->fs[i] == HBSPH_FS_SURFACE) {
      loc[0] += P->u[i * d];
      loc[1] += 1.0;
    }
  }
  PetscCall(MPIU_Allreduce(loc, glob, 2, MPIU_REAL, MPIU_SUM, sim->comm));
  PetscCall(MPIU_Allreduce(&top, &gtop, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  PetscCall(HbsphSummaryAddReal(summary, "incline_angle", s->angle));
  PetscCall(HbsphSummaryAddReal(summary, "incline_depth", s->h));
  PetscCall(HbsphSummaryAddInt(summary, "incline_n", s->n));
  PetscCall(HbsphSummaryAddReal(summary, "incline_lx", s->lx));
  PetscCall(HbsphSummaryAddReal(summary, "drive", Drive(sim)));
  PetscCall(HbsphSummaryAddReal(summary, "plug_depth", sim->tau_yield / Drive(sim)));
  PetscCall(HbsphSummaryAddReal(summary, "surface_speed_exact", u[0]));
  PetscCall(HbsphSummaryAddReal(summary, "surface_speed", glob[1] > 0 ? glob[0] / glob[1] : PETSC_MAX_REAL));
  PetscCall(HbsphSummaryAddReal(summary, "surface_height", gtop + 0.5 * sim->dx));
  PetscFunctionReturn(0);
}

/* Once g is known: c0's velocity scale, the larger of the surface speed and sqrt(g cos(alpha) h) (the
   hydrostatic pressure then changes the density by about 1%). */
static PetscErrorCode Configure(HbsphSim sim)
{
  const Incline *s = (const Incline *)sim->scene.ctx;
  PetscReal      u[3], x[3] = {0, s->h, 0};

  PetscFunctionBeginUser;
  PetscCall(Exact(sim, x, u));
  sim->scene.u_ref = PetscMax(u[0], PetscSqrtReal(sim->gravity * PetscCosReal(s->angle * PETSC_PI / 180.0) * s->h));
  PetscFunctionReturn(0);
}

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Incline(HbsphSim sim, HbsphScene *scene)
{
  Incline  *s;
  PetscReal lx_in;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&s));
  scene->ctx     = s;
  PetscOptionsBegin(sim->comm, NULL, "Scene incline: a layer flowing down an inclined plane under gravity, free surface on top", "hbsph");
  s->angle = 30.0;
  PetscCall(PetscOptionsReal("-incline_angle", "Inclination alpha of the plane (degrees)", "", s->angle, &s->angle, NULL));
  PetscCheck(s->angle > 0.0 && s->angle < 90.0, sim->comm, PETSC_ERR_USER_INPUT, "-incline_angle %g is out of range: allowed (0, 90) degrees", (double)s->angle);
  s->h = 0.25;
  PetscCall(PetscOptionsReal("-incline_depth", "Depth h of the layer, normal to the plane (m)", "", s->h, &s->h, NULL));
  PetscCheck(s->h > 0.0 && s->h < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-incline_depth %g is out of range: allowed > 0", (double)s->h);
  s->n = 10;
  PetscCall(PetscOptionsInt("-incline_n", "Fluid rows across the layer (dx = h/(N + 1/2))", "", s->n, &s->n, NULL));
  PetscCheck(s->n >= 3, sim->comm, PETSC_ERR_USER_INPUT, "-incline_n %" PetscInt_FMT " is out of range: allowed >= 3 (the kernel support is 3 dx)", s->n);
  sim->dx = s->h / (s->n + 0.5);
  lx_in   = 12 * sim->dx;
  PetscCall(PetscOptionsReal("-incline_lx", "Periodic length along the slope (and across it in 3D) (m); rounded to whole spacings; default 12 dx", "", lx_in, &lx_in, NULL));
  PetscCheck(lx_in > 0.0 && lx_in < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-incline_lx %g is out of range: allowed > 0", (double)lx_in);
  PetscOptionsEnd();
  s->nx = PetscMax(1, (PetscInt)PetscFloorReal(lx_in / sim->dx + 0.5));
  s->nz = s->nx;
  s->lx = s->nx * sim->dx;

  PetscCall(PetscStrncpy(scene->name, "incline", sizeof(scene->name)));
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    scene->lo[k]       = 0.0;
    scene->hi[k]       = s->lx;
    scene->periodic[k] = PETSC_TRUE;
  }
  scene->lo[1]       = -(sim->wall_layers - 0.5) * sim->dx;
  scene->hi[1]       = s->h + 4.0 * sim->dx;
  scene->periodic[1] = PETSC_FALSE;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) scene->gravity_dir[k] = 0.0;
  scene->gravity_dir[0]   = PetscSinReal(s->angle * PETSC_PI / 180.0);
  scene->gravity_dir[1]   = -PetscCosReal(s->angle * PETSC_PI / 180.0);
  scene->gravity          = PETSC_TRUE;
  scene->ke_stop          = 0.0;
  scene->exact            = Exact;
  scene->create_particles = CreateParticles;
  scene->fluid_inside     = FluidInside;
  scene->wall_surface     = WallSurface;
  scene->view             = View;
  scene->report           = Report;
  scene->configure        = Configure;

  /* no particle shifting: rows of particles slide past each other, as in the channel, and nothing clumps */
  sim->terms = (HbsphTerms){.continuity = PETSC_TRUE, .delta_sph = PETSC_TRUE, .pressure = PETSC_TRUE, .body_force = PETSC_TRUE, .viscosity = PETSC_TRUE, .walls = PETSC_TRUE, .free_surface = PETSC_TRUE};
  /* against the closed form 0.81% / 0.26% at 10 / 20 rows, the paper operators' 11.6% / 3.1% (docs/OPERATORS.md
     "Defaults per scene"); the free surface fixes the pressure's level (no background pressure) */
  scene->operators = HBSPH_OPERATORS_ACCURATE;
  PetscFunctionReturn(0);
}
