/* The lid-driven cavity: a closed square box of side L (a cube in 3D), its lid y = L sliding along x with
   speed U, the other walls at rest, no body force; the fluid starts at rest. N fluid particles across, at
   ((i + 1/2) dx, (j + 1/2) dx), dx = L/N, and -wall_layers rows of wall particles behind every wall.
   Corners: the lid is the part of the top wall above the fluid, 0 < x < L (and 0 < z < L); the wall
   particles beyond the side walls (the corner blocks x < 0 or x > L above y = L) belong to the side walls
   and are at rest, as the side walls of the continuous problem are, so the velocity jumps from U to 0 at
   the two top corners (the corner singularity). With -wall_velocity morris every wall particle extrapolates
   the fluid velocity relative to its own prescribed velocity through the tangent plane of its nearest wall
   point (a corner particle: the corner's diagonal plane).
   Reports: centreline.csv (u(y) on x = L/2 and v(x) on y = L/2, from wall to wall, by Shepard-normalised SPH
   interpolation; z = L/2 in 3D; with -cavity_average_from, averaged over time, which removes the particles'
   noise from a steady flow) and, with -cavity_reference, the deviation from published points (the run's
   error measure against time, instantaneous, and reference.csv, averaged like the centrelines). */
#include <hbsph/hbsph.h>
#include <hbsph/reference.h>
#include <string.h>

typedef struct {
  PetscReal  L, U;
  PetscInt   n, nsamples, layers;
  /* reference points (coordinates in units of L, values in units of U) */
  char       reference[PETSC_MAX_PATH_LEN];
  PetscInt   nref;
  PetscBool *ref_vertical; /* vertical line: ux(y) at x; horizontal: uy(x) at y */
  PetscReal *ref_x, *ref_y, *ref_value;
  /* time averages of the samples (-cavity_average_from) */
  PetscReal  t_avg;
  PetscInt   avg_interval, navg;
  PetscReal  t_first; /* time of the first sample */
  PetscReal *avg_line, *avg_ref; /* sums: 2 nsamples * dim, nref */
} Cavity;

/* Inside, or past the wall surface by less than half a spacing (the first row of wall particles): a
   particle squeezed against a wall (the lid's corners) may touch the surface and is pushed back by the
   wall's pressure; one that reaches the wall particles has left the fluid (the run diverges). */
static PetscBool FluidInside(HbsphSim sim, const PetscReal *x)
{
  const Cavity   *s = (const Cavity *)sim->scene.ctx;
  const PetscReal m = 0.5 * sim->dx;
  for (PetscInt k = 0; k < sim->dim; k++)
    if (!(x[k] > -m && x[k] < s->L + m)) return PETSC_FALSE;
  return PETSC_TRUE;
}

static PetscReal WallSurface(HbsphSim sim, const PetscReal *x, PetscReal *normal)
{
  const Cavity   *s     = (const Cavity *)sim->scene.ctx;
  const PetscReal lo[3] = {0.0, 0.0, 0.0}, hi[3] = {s->L, s->L, s->L};
  return HbsphBoxSurface(sim->dim, lo, hi, x, normal);
}

static PetscErrorCode CreateParticles(HbsphSim sim)
{
  const Cavity    *s  = (const Cavity *)sim->scene.ctx;
  const PetscInt   d  = sim->dim, nt = s->n + 2 * s->layers;
  const PetscReal  dx = sim->dx, mass = sim->eos.rho0 * PetscPowRealInt(dx, d);
  const PetscInt64 total = (PetscInt64)nt * nt * (d == 3 ? nt : 1);

  PetscFunctionBeginUser;
  for (PetscInt64 g = sim->rank; g < total; g += sim->size) {
    PetscInt  idx[3] = {(PetscInt)(g % nt), (PetscInt)((g / nt) % nt), (PetscInt)(g / ((PetscInt64)nt * nt))};
    PetscReal x[3] = {0, 0, 0}, u[3] = {0, 0, 0};
    PetscBool fluid = PETSC_TRUE, lid;
    for (PetscInt k = 0; k < d; k++) {
      const PetscInt i = idx[k] - s->layers;
      x[k]             = (i + 0.5) * dx;
      if (i < 0 || i >= s->n) fluid = PETSC_FALSE;
    }
    /* the lid: above the fluid, over its whole width (not the corner blocks) */
    lid = (PetscBool)(x[1] > s->L && x[0] > 0.0 && x[0] < s->L && (d == 2 || (x[2] > 0.0 && x[2] < s->L)));
    if (lid) u[0] = s->U;
    PetscCall(HbsphParticlesAppend(sim->P, x, u, sim->eos.rho0, mass, g, fluid ? HBSPH_KIND_FLUID : HBSPH_KIND_WALL));
  }
  PetscFunctionReturn(0);
}

/* A row of the reference file, line,x,y,ux,uy: `vertical` rows give ux at (x, y) on a vertical line,
   `horizontal` rows uy; coordinates in units of L, velocities in units of U. Points on the walls are the
   boundary conditions and are left out (an SPH sample on the lid averages the lid's particles with the
   fluid's, which says nothing about the flow). Row: (vertical, x, y, value). */
static int ReferenceRow(char *f[], int nf, PetscReal *row)
{
  char   kind[32];
  double x, y, ux = NAN, uy = NAN;

  if (nf != 5 || sscanf(f[0], "%31s", kind) != 1 || sscanf(f[1], "%lf", &x) != 1 || sscanf(f[2], "%lf", &y) != 1) return -1;
  (void)sscanf(f[3], "%lf", &ux); /* one of the two is empty */
  (void)sscanf(f[4], "%lf", &uy);
  const PetscBool vertical = (PetscBool)!strcmp(kind, "vertical"), horizontal = (PetscBool)!strcmp(kind, "horizontal");
  const double    v        = vertical ? ux : uy;
  if (!(vertical || horizontal) || PetscIsInfOrNanReal(v) || PetscIsInfOrNanReal(x) || PetscIsInfOrNanReal(y)) return -1;
  if (x <= 0.0 || x >= 1.0 || y <= 0.0 || y >= 1.0) return 0; /* on a wall: a boundary condition, not a result */
  row[0] = vertical ? 1.0 : 0.0;
  row[1] = x;
  row[2] = y;
  row[3] = v;
  return 1;
}

static PetscErrorCode ReadReference(HbsphSim sim, Cavity *s)
{
  PetscReal *buf;
  PetscInt   n;

  PetscFunctionBeginUser;
  PetscCall(HbsphReferenceRead(sim, "-cavity_reference", s->reference, "line,x,y,ux,uy", "'vertical,x,y,ux,' or 'horizontal,x,y,,uy' with finite numbers", 4, ReferenceRow, &n, &buf));
  s->nref = n;
  PetscCall(PetscMalloc4(n, &s->ref_vertical, n, &s->ref_x, n, &s->ref_y, n, &s->ref_value));
  for (PetscInt q = 0; q < n; q++) {
    s->ref_vertical[q] = buf[4 * q] > 0.5 ? PETSC_TRUE : PETSC_FALSE;
    s->ref_x[q]        = buf[4 * q + 1];
    s->ref_y[q]        = buf[4 * q + 2];
    s->ref_value[q]    = buf[4 * q + 3];
  }
  PetscCall(PetscFree(buf));
  PetscFunctionReturn(0);
}

/* The sampled velocity component of every reference point (ux on vertical lines, uy on horizontal), in
   units of U. */
static PetscErrorCode SampleReference(HbsphSim sim, PetscReal *value)
{
  const Cavity  *s = (const Cavity *)sim->scene.ctx;
  const PetscInt d = sim->dim;
  PetscReal     *x, *u;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc2(s->nref * d, &x, s->nref * d, &u));
  for (PetscInt q = 0; q < s->nref; q++) {
    x[q * d]     = s->ref_x[q] * s->L;
    x[q * d + 1] = s->ref_y[q] * s->L;
    if (d == 3) x[q * d + 2] = 0.5 * s->L;
  }
  PetscCall(HbsphSampleVelocity(sim, s->nref, x, u, NULL));
  for (PetscInt q = 0; q < s->nref; q++) value[q] = u[q * d + (s->ref_vertical[q] ? 0 : 1)] / s->U;
  PetscCall(PetscFree2(x, u));
  PetscFunctionReturn(0);
}

/* The error measure against the reference: RMS and largest deviation over its points, in units of U. */
static PetscErrorCode Error(HbsphSim sim, PetscReal *l2, PetscReal *linf)
{
  const Cavity *s = (const Cavity *)sim->scene.ctx;
  PetscReal    *v, sum = 0.0, mx = 0.0;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(s->nref, &v));
  PetscCall(SampleReference(sim, v));
  for (PetscInt q = 0; q < s->nref; q++) {
    const PetscReal e = PetscAbsReal(v[q] - s->ref_value[q]);
    sum += e * e;
    mx = PetscMax(mx, e);
  }
  PetscCall(PetscFree(v));
  *l2   = PetscSqrtReal(sum / s->nref);
  *linf = mx;
  PetscFunctionReturn(0);
}

/* The points of the two centrelines, wall to wall: m on x = L/2 (vertical), then m on y = L/2. */
static void CentrelinePoints(HbsphSim sim, PetscReal *x)
{
  const Cavity  *s = (const Cavity *)sim->scene.ctx;
  const PetscInt d = sim->dim, m = s->nsamples;

  for (PetscInt q = 0; q < m; q++) {
    const PetscReal t = s->L * q / (m - 1);
    PetscReal      *v = &x[q * d], *h = &x[(m + q) * d];
    v[0] = 0.5 * s->L;
    v[1] = t;
    h[0] = t;
    h[1] = 0.5 * s->L;
    if (d == 3) v[2] = h[2] = 0.5 * s->L;
  }
}

/* Accumulate the samples every -cavity_average_interval steps in the averaging window after steady state
   (-steady_average), or from t = -cavity_average_from on. */
static PetscErrorCode Monitor(HbsphSim sim)
{
  Cavity         *s = (Cavity *)sim->scene.ctx;
  const PetscInt  d = sim->dim, m = s->nsamples;
  const PetscBool on = (PetscBool)(sim->averaging || (s->t_avg >= 0.0 && sim->t >= s->t_avg));
  PetscReal      *x, *u, *v;

  PetscFunctionBeginUser;
  if (!on || sim->step % s->avg_interval) PetscFunctionReturn(0);
  if (!s->navg) s->t_first = sim->t;
  PetscCall(PetscMalloc3(2 * m * d, &x, 2 * m * d, &u, s->nref + 1, &v));
  CentrelinePoints(sim, x);
  PetscCall(HbsphSampleVelocity(sim, 2 * m, x, u, NULL));
  for (PetscInt q = 0; q < 2 * m * d; q++) s->avg_line[q] += u[q];
  if (s->nref) {
    PetscCall(SampleReference(sim, v));
    for (PetscInt q = 0; q < s->nref; q++) s->avg_ref[q] += v[q];
  }
  s->navg++;
  PetscCall(PetscFree3(x, u, v));
  PetscFunctionReturn(0);
}

static PetscErrorCode View(HbsphSim sim, PetscViewer viewer)
{
  const Cavity   *s  = (const Cavity *)sim->scene.ctx;
  const PetscReal Re = sim->eos.rho0 * s->U * s->L / sim->rheo.k, Bn = PetscSqrtReal(2.0) * sim->tau_yield * s->L / (sim->rheo.k * s->U);

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "Cavity: side %g, lid speed %g, %" PetscInt_FMT " particles across; Re = rho U L / k = %g, Bn = sqrt(2) tau0 L / (k U) = %g%s%s\n", (double)s->L, (double)s->U, s->n, (double)Re, (double)Bn, s->nref ? "; reference " : "", s->nref ? s->reference : ""));
  PetscFunctionReturn(0);
}

static PetscErrorCode Report(HbsphSim sim, HbsphSummary summary)
{
  const Cavity  *s = (const Cavity *)sim->scene.ctx;
  const PetscInt d = sim->dim, m = s->nsamples;
  PetscReal     *x, *u;

  PetscFunctionBeginUser;
  PetscCall(HbsphSummaryAddInt(summary, "cavity_n", s->n));
  PetscCall(HbsphSummaryAddReal(summary, "cavity_length", s->L));
  PetscCall(HbsphSummaryAddReal(summary, "cavity_lid", s->U));
  PetscCall(HbsphSummaryAddReal(summary, "reynolds", sim->eos.rho0 * s->U * s->L / sim->rheo.k));
  PetscCall(HbsphSummaryAddReal(summary, "bingham_number", PetscSqrtReal(2.0) * sim->tau_yield * s->L / (sim->rheo.k * s->U)));
  PetscCall(HbsphSummaryAddReal(summary, "mach", sim->umax / sim->eos.c0));
  PetscCall(HbsphSummaryAddInt(summary, "average_samples", s->navg));
  if (s->navg) PetscCall(HbsphSummaryAddReal(summary, "average_from", s->t_first));
  /* the two centrelines, wall to wall: the time average if one was taken, else the final state */
  PetscCall(PetscMalloc2(2 * m * d, &x, 2 * m * d, &u));
  CentrelinePoints(sim, x);
  if (s->navg)
    for (PetscInt q = 0; q < 2 * m * d; q++) u[q] = s->avg_line[q] / s->navg;
  else PetscCall(HbsphSampleVelocity(sim, 2 * m, x, u, NULL));
  if (sim->rank == 0) {
    FILE *fp;
    PetscCall(HbsphReportOpen(sim, "centreline.csv", &fp));
    fprintf(fp, "line,x,y,ux,uy\n");
    for (PetscInt q = 0; q < 2 * m; q++) fprintf(fp, "%s,%.10g,%.10g,%.10g,%.10g\n", q < m ? "vertical" : "horizontal", (double)x[q * d], (double)x[q * d + 1], (double)u[q * d], (double)u[q * d + 1]);
    PetscCall(HbsphReportClose(sim, "centreline.csv", fp));
  }
  PetscCall(PetscFree2(x, u));
  if (s->nref) {
    PetscReal *v, sum = 0.0, mx = 0.0;
    PetscCall(PetscMalloc1(s->nref, &v));
    if (s->navg)
      for (PetscInt q = 0; q < s->nref; q++) v[q] = s->avg_ref[q] / s->navg;
    else PetscCall(SampleReference(sim, v));
    for (PetscInt q = 0; q < s->nref; q++) {
      const PetscReal e = PetscAbsReal(v[q] - s->ref_value[q]);
      sum += e * e;
      mx = PetscMax(mx, e);
    }
    if (sim->rank == 0) {
      FILE *fp;
      PetscCall(HbsphReportOpen(sim, "reference.csv", &fp));
      fprintf(fp, "line,x,y,reference,sampled,deviation\n");
      for (PetscInt q = 0; q < s->nref; q++) fprintf(fp, "%s,%.6g,%.6g,%.6g,%.6g,%.3e\n", s->ref_vertical[q] ? "vertical" : "horizontal", (double)s->ref_x[q], (double)s->ref_y[q], (double)s->ref_value[q], (double)v[q], (double)(v[q] - s->ref_value[q]));
      PetscCall(HbsphReportClose(sim, "reference.csv", fp));
    }
    PetscCall(PetscFree(v));
    PetscCall(HbsphSummaryAddString(summary, "reference", s->reference));
    PetscCall(HbsphSummaryAddInt(summary, "reference_points", s->nref));
    PetscCall(HbsphSummaryAddReal(summary, "reference_rms", PetscSqrtReal(sum / s->nref)));
    PetscCall(HbsphSummaryAddReal(summary, "reference_max", mx));
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode Destroy(HbsphSim sim)
{
  Cavity *s = (Cavity *)sim->scene.ctx;

  PetscFunctionBeginUser;
  if (!s) PetscFunctionReturn(0);
  PetscCall(PetscFree4(s->ref_vertical, s->ref_x, s->ref_y, s->ref_value));
  PetscCall(PetscFree2(s->avg_line, s->avg_ref));
  PetscFunctionReturn(0);
}

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Cavity(HbsphSim sim, HbsphScene *scene)
{
  Cavity   *s;
  PetscReal Bn = -1.0;
  PetscBool bn_set, tau0_set;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&s));
  scene->ctx     = s;
  scene->destroy = Destroy;
  PetscOptionsBegin(sim->comm, NULL, "Scene cavity: lid-driven cavity (Ghia, Ghia & Shin 1982; Bingham: Syrakos et al. 2013)", "hbsph");
  s->L = 1.0;
  PetscCall(PetscOptionsReal("-cavity_length", "Side L of the square (cubic) cavity (m)", "", s->L, &s->L, NULL));
  PetscCheck(s->L > 0.0 && s->L < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_length %g is out of range: allowed > 0", (double)s->L);
  s->U = 1.0;
  PetscCall(PetscOptionsReal("-cavity_lid", "Lid speed U along x (m/s)", "", s->U, &s->U, NULL));
  PetscCheck(s->U > 0.0 && s->U < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_lid %g is out of range: allowed > 0", (double)s->U);
  s->n = 50;
  PetscCall(PetscOptionsInt("-cavity_n", "Fluid particles across the cavity (dx = L/N)", "", s->n, &s->n, NULL));
  PetscCheck(s->n >= 6, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_n %" PetscInt_FMT " is out of range: allowed >= 6 (two kernel supports of 3 dx across)", s->n);
  PetscCall(PetscOptionsReal("-cavity_bn", "Bingham number Bn = sqrt(2) tau0 L/(k U) in the convention of the cavity benchmarks (yield criterion on sqrt(tau:tau)): sets -hb_tau0 = Bn k U/(sqrt(2) L) (default: unset, -hb_tau0 applies)", "", Bn, &Bn, &bn_set));
  PetscCheck(!bn_set || (Bn >= 0.0 && Bn < PETSC_MAX_REAL), sim->comm, PETSC_ERR_USER_INPUT, "-cavity_bn %g is out of range: allowed >= 0", (double)Bn);
  s->nsamples = 101;
  PetscCall(PetscOptionsInt("-cavity_samples", "Points on each centreline of centreline.csv, wall to wall", "", s->nsamples, &s->nsamples, NULL));
  PetscCheck(s->nsamples >= 2, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_samples %" PetscInt_FMT " is out of range: allowed >= 2", s->nsamples);
  s->reference[0] = 0;
  PetscCall(PetscOptionsString("-cavity_reference", "CSV of published centreline points (header line,x,y,ux,uy; x, y in units of L, velocities of U), e.g. tests/data/ghia1982_re100.csv: the run's error measure", "", s->reference, s->reference, sizeof(s->reference), NULL));
  s->t_avg = -1.0;
  PetscCall(PetscOptionsReal("-cavity_average_from", "Report the centrelines and the reference deviation as time averages from this time on (s), as well as in the window -steady_average after steady state; negative: only in that window", "", s->t_avg, &s->t_avg, NULL));
  PetscCheck(s->t_avg < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_average_from %g is out of range: allowed finite", (double)s->t_avg);
  s->avg_interval = 10;
  PetscCall(PetscOptionsInt("-cavity_average_interval", "Steps between the samples of the time average", "", s->avg_interval, &s->avg_interval, NULL));
  PetscCheck(s->avg_interval >= 1, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_average_interval %" PetscInt_FMT " is out of range: allowed >= 1", s->avg_interval);
  PetscOptionsEnd();

  if (bn_set) {
    PetscCall(PetscOptionsHasName(NULL, NULL, "-hb_tau0", &tau0_set));
    PetscCheck(!tau0_set, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_bn %g and -hb_tau0 both set the yield stress: give one of them", (double)Bn);
    PetscCheck(sim->tau_yield > 0.0 || Bn == 0.0, sim->comm, PETSC_ERR_USER_INPUT, "-cavity_bn %g needs a rheology with a yield stress (any but newtonian and power_law); -rheology is %s", (double)Bn, sim->rheology_name);
    sim->rheo.tau0 = Bn * sim->rheo.k * s->U / (PetscSqrtReal(2.0) * s->L);
    sim->tau_yield = sim->rheo.tau0;
  }
  if (s->reference[0]) PetscCall(ReadReference(sim, s));
  PetscCall(PetscCalloc2(2 * s->nsamples * sim->dim, &s->avg_line, s->nref + 1, &s->avg_ref));
  s->layers = sim->wall_layers;
  sim->dx   = s->L / s->n;

  PetscCall(PetscStrncpy(scene->name, "cavity", sizeof(scene->name)));
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    scene->lo[k]       = -s->layers * sim->dx;
    scene->hi[k]       = s->L + s->layers * sim->dx;
    scene->periodic[k] = PETSC_FALSE;
  }
  /* The velocity scale of the default c0 = 10 u_ref: besides the lid speed (Mach 0.1), the speed of a
     pressure of the viscous and plastic stresses, sqrt((k U/L + tau0)/rho0), so that rho0 c0^2 is at least
     100 times the stress scale and the density varies by about 1% however slow the flow. In a creeping
     flow (Re = rho U L/k << 1) the pressure is set by the stresses, not by rho U^2: c0 = 10 U would let
     the density vary by 1/Re of that, i.e. the fluid would be compressible (Mach^2/Re, not Mach^2). */
  scene->u_ref            = PetscMax(s->U, PetscSqrtReal((sim->rheo.k * s->U / s->L + sim->tau_yield) / sim->eos.rho0));
  scene->create_particles = CreateParticles;
  scene->fluid_inside     = FluidInside;
  scene->wall_surface     = WallSurface;
  scene->view             = View;
  scene->report           = Report;
  scene->monitor          = Monitor;
  if (s->nref) scene->error = Error;

  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) sim->body[k] = 0.0;
  /* No body force, no free surface. No particle shifting by default: with the background pressure of
     inputs/cavity.opts the circulating particles stay ordered, and shifting (-shifting) measured no better
     against Ghia at N = 25 (RMS 0.034 against 0.025 at t = 20; it also kept the RMS velocity from settling
     to the steady criterion). */
  sim->terms = (HbsphTerms){.continuity = PETSC_TRUE, .delta_sph = PETSC_TRUE, .pressure = PETSC_TRUE, .viscosity = PETSC_TRUE, .walls = PETSC_TRUE};
  PetscFunctionReturn(0);
}
