/* The slump test: a block of height H0 and width D0 (2D, plane strain) or a cylinder of height H0 and
   diameter D0 (3D) of a yield-stress fluid, released at rest (the mould lifted at t = 0: hydrostatic
   density, include/hbsph/tank.h) on a no-slip floor centred under it (-slump_slip: free slip), slumps and spreads until the yield
   stress stops it; the run ends at rest, when the kinetic energy has fallen below -ke_stop (default 1e-3)
   of its peak. The floor (-slump_floor, default long enough for the shallow-layer deposit below) ends in
   low walls; a deposit that reaches one is reported (floor_end_reached), never cut.
   Reports: final_height (the top of the deposit), slump_ratio s/H0 = 1 - final_height/H0, spread (the
   deposit's final width in 2D, its diameter in 3D: the outermost non-isolated particles plus a spacing),
   surface.csv (the surface height h against x in 2D, the radius r in 3D: in bins of one spacing, the
   highest non-isolated particle plus half a spacing), and the two closed forms with tau' = tau0/(rho0 g H0):
   - Pashias et al. 1996 (J. Rheol. 40:1179), the slump regime: s/H0 = 1 - 2 tau' (1 - ln(2 tau')), from
     a yielded lower part compressed slice by slice with no shear at the floor (slump_ratio_pashias);
   - the shallow-layer deposit of a yield-stress fluid at rest on a no-slip floor (Liu & Mei 1989; Coussot,
     Proust & Ancey 1996; in 3D the "fifty-cent rheometer" of Roussel & Coussot 2005), where the floor's
     shear stress equals tau0 everywhere: rho0 g h dh/dx = -tau0, so h = sqrt(2 tau0 (R - |x|)/(rho0 g)),
     with R from the volume: R = (3 A / (4 sqrt(2 tau0/(rho0 g))))^(2/3) for the area A = H0 D0 in 2D,
     R = (15 V / (8 pi sqrt(2 tau0/(rho0 g))))^(2/5) for V = pi D0^2 H0/4 in 3D (spread_lubrication =
     2 R, final_height_lubrication = h(0)); valid where the deposit is thin (small tau'). */
#include <hbsph/hbsph.h>
#include <hbsph/tank.h>
#include <hbsph/free_surface.h>

typedef struct {
  HbsphTank tank; /* first: the tank scenes' shared hooks (HbsphTankSceneSetUp) read it there */
  PetscReal H0, D0, floor, tau_prime;
  PetscInt  n;
  PetscBool tau_prime_set;
} Slump;

/* the shallow-layer deposit's radius (half-width in 2D) R and height h(0) for the yield stress tau0 */
static void Lubrication(HbsphSim sim, PetscReal tau0, PetscReal *R, PetscReal *h0)
{
  const Slump    *s = (const Slump *)sim->scene.ctx;
  const PetscReal c = PetscSqrtReal(2.0 * tau0 / (sim->eos.rho0 * sim->gravity));
  if (tau0 <= 0.0) {
    *R = *h0 = PETSC_MAX_REAL;
    return;
  }
  if (sim->dim == 2) *R = PetscPowReal(3.0 * s->H0 * s->D0 / (4.0 * c), 2.0 / 3.0);
  else *R = PetscPowReal(15.0 * (PETSC_PI * s->D0 * s->D0 * s->H0 / 4.0) / (8.0 * PETSC_PI * c), 0.4);
  *h0 = c * PetscSqrtReal(*R);
}

/* The radial coordinate of the deposit: |x| in 2D, the distance from the axis in 3D. */
static PetscReal Radius(PetscInt d, const PetscReal *x)
{
  return d == 2 ? PetscAbsReal(x[0]) : PetscSqrtReal(x[0] * x[0] + x[2] * x[2]);
}

static PetscErrorCode View(HbsphSim sim, PetscViewer viewer)
{
  const Slump *s = (const Slump *)sim->scene.ctx;
  PetscReal    R, h0;

  PetscFunctionBeginUser;
  Lubrication(sim, sim->tau_yield, &R, &h0);
  PetscCall(PetscViewerASCIIPrintf(viewer, "Slump: %s of height %g and %s %g, %" PetscInt_FMT " particles across the height, %s floor %g; tau' = tau0/(rho0 g H0) = %g: Pashias s/H0 = %g, shallow-layer spread %g; at rest below -ke_stop %g of the peak kinetic energy\n", sim->dim == 2 ? "block" : "cylinder", (double)s->H0, sim->dim == 2 ? "width" : "diameter", (double)s->D0, s->n, s->tank.slip ? "free-slip" : "no-slip", (double)s->floor,
                                   (double)(sim->tau_yield / (sim->eos.rho0 * sim->gravity * s->H0)), (double)(1.0 - 2.0 * sim->tau_yield / (sim->eos.rho0 * sim->gravity * s->H0) * (1.0 - PetscLogReal(2.0 * sim->tau_yield / (sim->eos.rho0 * sim->gravity * s->H0)))), (double)(2.0 * R), (double)sim->ke_stop));
  PetscFunctionReturn(0);
}

static PetscErrorCode Report(HbsphSim sim, HbsphSummary summary)
{
  const Slump    *s = (const Slump *)sim->scene.ctx;
  HbsphParticles *P = sim->P;
  const PetscInt  d = sim->dim, nb = (PetscInt)PetscCeilReal(0.5 * s->floor / sim->dx - 1e-9);
  const PetscReal dx = sim->dx, taup = sim->tau_yield / (sim->eos.rho0 * sim->gravity * s->H0);
  PetscReal      *h, ext[3] = {PETSC_MIN_REAL, PETSC_MIN_REAL, PETSC_MIN_REAL}, top, R, h0;
  PetscInt        nbins = d == 2 ? 2 * nb : nb;

  PetscFunctionBeginUser;
  /* the surface in bins of one spacing (2D: x from -floor/2; 3D: r from 0), and the extent: max x, max -x
     (2D) or max r (3D), the top */
  PetscCall(PetscMalloc1(nbins, &h));
  for (PetscInt b = 0; b < nbins; b++) h[b] = 0.0;
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal *x = &P->x[i * d];
    PetscInt         b;
    if (P->lambda[i] <= HBSPH_FS_LAMBDA_SURFACE) continue; /* a drop or a lone particle is not the deposit */
    b = d == 2 ? (PetscInt)PetscFloorReal((x[0] + nb * dx) / dx) : (PetscInt)PetscFloorReal(Radius(d, x) / dx);
    if (b >= 0 && b < nbins) h[b] = PetscMax(h[b], x[1] + 0.5 * dx);
    ext[0] = PetscMax(ext[0], d == 2 ? x[0] : Radius(d, x));
    ext[1] = PetscMax(ext[1], d == 2 ? -x[0] : Radius(d, x));
    ext[2] = PetscMax(ext[2], x[1]);
  }
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, h, (PetscMPIInt)nbins, MPIU_REAL, MPIU_MAX, sim->comm));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, ext, 3, MPIU_REAL, MPIU_MAX, sim->comm));
  top = ext[2] + 0.5 * dx;
  if (sim->rank == 0) {
    FILE *fp;
    PetscCall(HbsphReportOpen(sim, "surface.csv", &fp));
    fprintf(fp, d == 2 ? "x,h\n" : "r,h\n");
    for (PetscInt b = 0; b < nbins; b++) fprintf(fp, "%.10g,%.10g\n", (double)(d == 2 ? (b + 0.5) * dx - nb * dx : (b + 0.5) * dx), (double)h[b]);
    PetscCall(HbsphReportClose(sim, "surface.csv", fp));
  }
  PetscCall(PetscFree(h));
  Lubrication(sim, sim->tau_yield, &R, &h0);
  PetscCall(HbsphSummaryAddReal(summary, "slump_height", s->H0));
  PetscCall(HbsphSummaryAddReal(summary, "slump_width", s->D0));
  PetscCall(HbsphSummaryAddInt(summary, "slump_n", s->n));
  PetscCall(HbsphSummaryAddReal(summary, "slump_floor", s->floor));
  PetscCall(HbsphSummaryAddReal(summary, "tau_prime", taup));
  PetscCall(HbsphSummaryAddReal(summary, "final_height", top));
  PetscCall(HbsphSummaryAddReal(summary, "slump_ratio", 1.0 - top / s->H0));
  PetscCall(HbsphSummaryAddReal(summary, "spread", d == 2 ? ext[0] + ext[1] + dx : 2.0 * ext[0] + dx));
  PetscCall(HbsphSummaryAddReal(summary, "slump_ratio_pashias", taup > 0.0 && taup < 0.5 ? 1.0 - 2.0 * taup * (1.0 - PetscLogReal(2.0 * taup)) : (taup >= 0.5 ? 0.0 : PETSC_MAX_REAL)));
  PetscCall(HbsphSummaryAddReal(summary, "spread_lubrication", R < PETSC_MAX_REAL ? 2.0 * R : PETSC_MAX_REAL));
  PetscCall(HbsphSummaryAddReal(summary, "final_height_lubrication", h0));
  PetscCall(HbsphSummaryAddReal(summary, "mach", sim->umax / sim->eos.c0));
  PetscCall(HbsphSummaryAddBool(summary, "floor_slip", s->tank.slip));
  PetscCall(HbsphSummaryAddBool(summary, "floor_end_reached", (PetscBool)(PetscMax(ext[0], ext[1]) + 0.5 * dx >= 0.5 * s->floor - dx)));
  PetscFunctionReturn(0);
}

/* Once g is known: tau0 from -slump_tau_prime, the floor long enough (unless given), c0's velocity scale
   sqrt(g H0) (the fluid falls about H0/2: its speed stays below that; the hydrostatic pressure changes the
   density by about 1%), and the geometry made. */
static PetscErrorCode Configure(HbsphSim sim)
{
  Slump     *s = (Slump *)sim->scene.ctx;
  HbsphTank *t = &s->tank;
  PetscReal  R, h0;
  char       why[256];
  PetscInt   m;

  PetscFunctionBeginUser;
  if (s->tau_prime_set) {
    PetscBool tau0_set;
    PetscCall(PetscOptionsHasName(NULL, NULL, "-hb_tau0", &tau0_set));
    PetscCheck(!tau0_set, sim->comm, PETSC_ERR_USER_INPUT, "-slump_tau_prime %g and -hb_tau0 both set the yield stress: give one of them", (double)s->tau_prime);
    PetscCheck(sim->tau_yield > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-slump_tau_prime %g needs a rheology with a yield stress (any but newtonian and power_law); -rheology is %s", (double)s->tau_prime, sim->rheology_name);
    sim->rheo.tau0 = s->tau_prime * sim->eos.rho0 * sim->gravity * s->H0;
    sim->tau_yield = sim->rheo.tau0;
  }
  if (s->floor <= 0.0) { /* default: 1.5 times the larger of the shallow-layer spread and D0 + 2 H0 */
    Lubrication(sim, sim->tau_yield, &R, &h0);
    s->floor = 1.5 * PetscMax(R < PETSC_MAX_REAL ? 2.0 * R : 0.0, s->D0 + 2.0 * s->H0);
    PetscCheck(sim->tau_yield > 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-slump_floor is needed for a fluid without a yield stress (-rheology %s): it spreads without bound", sim->rheology_name);
  }
  m        = (PetscInt)PetscCeilReal(0.5 * s->floor / sim->dx - 1e-9); /* a whole number of spacings each side of the axis */
  s->floor = 2.0 * m * sim->dx;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    t->lo[k]     = -0.5 * s->floor;
    t->hi[k]     = 0.5 * s->floor;
    t->centre[k] = 0.0;
  }
  t->blo[1]   = 0.0;
  t->bhi[1]   = s->H0;
  t->blo[0]   = t->blo[2] = -0.5 * s->D0;
  t->bhi[0]   = t->bhi[2] = 0.5 * s->D0;
  t->radius   = 0.5 * s->D0;
  t->wall_top = 0.5 * s->H0;
  PetscCheck(HbsphTankBlockFits(t, why, sizeof(why)), sim->comm, PETSC_ERR_USER_INPUT, "-slump_floor %g is out of range: the %s of -slump_width %g does not fit on it (%s): allowed > -slump_width", (double)s->floor, sim->dim == 2 ? "block" : "cylinder", (double)s->D0, why);
  HbsphTankDomain(t, 1.25 * s->H0, sim->scene.lo, sim->scene.hi);
  sim->scene.u_ref = PetscSqrtReal(sim->gravity * s->H0);
  PetscFunctionReturn(0);
}

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Slump(HbsphSim sim, HbsphScene *scene)
{
  Slump     *s;
  HbsphTank *t;
  PetscBool  set;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&s));
  scene->ctx     = s;
  PetscOptionsBegin(sim->comm, NULL, "Scene slump: slump test of a yield-stress fluid (Pashias et al. 1996)", "hbsph");
  s->H0 = 0.1;
  PetscCall(PetscOptionsReal("-slump_height", "Height H0 of the block (cylinder) (m)", "", s->H0, &s->H0, NULL));
  PetscCheck(s->H0 > 0.0 && s->H0 < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-slump_height %g is out of range: allowed > 0", (double)s->H0);
  s->D0 = s->H0;
  PetscCall(PetscOptionsReal("-slump_width", "Width D0 of the block in 2D, diameter of the cylinder in 3D (m), rounded to whole spacings (even in 2D); default H0", "", s->D0, &s->D0, NULL));
  PetscCheck(s->D0 > 0.0 && s->D0 < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-slump_width %g is out of range: allowed > 0", (double)s->D0);
  s->n = 20;
  PetscCall(PetscOptionsInt("-slump_n", "Particles across the height H0 (dx = H0/N)", "", s->n, &s->n, NULL));
  PetscCheck(s->n >= 4, sim->comm, PETSC_ERR_USER_INPUT, "-slump_n %" PetscInt_FMT " is out of range: allowed >= 4", s->n);
  s->floor = 0.0;
  PetscCall(PetscOptionsReal("-slump_floor", "Length of the floor (2D), its side (3D), centred under the block (m); default 1.5 times the larger of the shallow-layer deposit's spread and D0 + 2 H0", "", s->floor, &s->floor, &set));
  PetscCheck(!set || (s->floor > 0.0 && s->floor < PETSC_MAX_REAL), sim->comm, PETSC_ERR_USER_INPUT, "-slump_floor %g is out of range: allowed > 0", (double)s->floor);
  s->tau_prime = 0.0;
  PetscCall(PetscOptionsReal("-slump_tau_prime", "Dimensionless yield stress tau' = tau0/(rho0 g H0): sets -hb_tau0 (default: unset, -hb_tau0 applies)", "", s->tau_prime, &s->tau_prime, &s->tau_prime_set));
  PetscCheck(!s->tau_prime_set || (s->tau_prime > 0.0 && s->tau_prime < PETSC_MAX_REAL), sim->comm, PETSC_ERR_USER_INPUT, "-slump_tau_prime %g is out of range: allowed > 0", (double)s->tau_prime);
  s->tank.slip = PETSC_FALSE;
  PetscCall(PetscOptionsBool("-slump_slip", "Free-slip floor and end walls (no tangential stress, Pashias's assumption) instead of no slip", "", s->tank.slip, &s->tank.slip, NULL));
  PetscOptionsEnd();
  sim->slip_walls = s->tank.slip;
  sim->dx = s->H0 / s->n;
  {
    PetscInt nw = (PetscInt)PetscFloorReal(s->D0 / sim->dx + 0.5);
    if (sim->dim == 2) nw = 2 * ((nw + 1) / 2); /* even: the block symmetric about x = 0 on the lattice */
    PetscCheck(nw >= 2, sim->comm, PETSC_ERR_USER_INPUT, "-slump_width %g is out of range: allowed >= 2 H0/N = %g", (double)s->D0, (double)(2 * sim->dx));
    s->D0 = nw * sim->dx;
  }
  PetscCheck(!set || s->floor > s->D0, sim->comm, PETSC_ERR_USER_INPUT, "-slump_floor %g is out of range: allowed > -slump_width %g (the block must stand on the floor)", (double)s->floor, (double)s->D0);
  t         = &s->tank;
  t->dim    = sim->dim;
  t->layers = sim->wall_layers;
  t->dx     = sim->dx;
  t->shape  = sim->dim == 3 ? HBSPH_BLOCK_CYLINDER : HBSPH_BLOCK_BOX;

  PetscCall(PetscStrncpy(scene->name, "slump", sizeof(scene->name)));
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) { /* the box is set by Configure once the floor's length is known */
    scene->lo[k]       = -1.0;
    scene->hi[k]       = 1.0;
  }
  PetscCall(HbsphTankSceneSetUp(sim, scene));
  scene->view             = View;
  scene->report           = Report;
  scene->configure        = Configure;
  scene->ke_stop          = 1e-3; /* it ends at rest */
  PetscFunctionReturn(0);
}
