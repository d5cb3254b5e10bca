/* The dam break of Martin & Moyce (1952): a column of width a and height H (default 2 a: n^2 = H/a = 2)
   against the end wall x = 0 of a tank of length L (default 6 a), released at t = 0 (the gate removed: the
   column starts at rest with its hydrostatic density); in 3D the column fills the tank's width W along z.
   The surge front runs along the floor: x_front, the largest x of the fluid particles that are not
   isolated (lambda above the surface threshold of free_surface.h: a drop thrown ahead of the surge has
   lambda near 0), plus half a spacing (the particle's share of the lattice: x_front = a at t = 0). Z =
   x_front / a against T = t n sqrt(g/a) (PHYSICS.md's convention).
   Reports: front.csv (t,T,x_front,Z every 0.01 in T), and with -dambreak_reference (T,Z points, e.g.
   tests/data/martin_moyce_1952_n2.csv) the deviation of Z at each point the run reached (reference.csv,
   reference_rms and reference_max in summary.json), and again with the run's clock offset by the T0 that
   fits best (reference_shift_T, reference_rms_shifted: a delayed release in the experiment). With a
   yield-stress fluid the surge slows and stops: -ke_stop ends the run at rest. */
#include <hbsph/hbsph.h>
#include <hbsph/reference.h>
#include <hbsph/tank.h>
#include <hbsph/free_surface.h>

typedef struct {
  HbsphTank tank; /* first: the tank scenes' shared hooks (HbsphTankSceneSetUp) read it there */
  PetscReal a, H, L, W;
  PetscInt  n;
  char      reference[PETSC_MAX_PATH_LEN];
  PetscInt  nref;
  PetscReal *ref_T, *ref_Z;
  /* the front's history */
  PetscInt   nrec, caprec;
  PetscReal *rec; /* (t, x_front) pairs */
  PetscReal  T_next;
} Dambreak;

/* T per unit time: n sqrt(g/a) = sqrt(g H)/a */
static PetscReal TimeScale(HbsphSim sim)
{
  const Dambreak *s = (const Dambreak *)sim->scene.ctx;
  return PetscSqrtReal(sim->gravity * s->H) / s->a;
}

/* the front: the largest x of the fluid particles that are not isolated, plus half a spacing (collective) */
static PetscErrorCode Front(HbsphSim sim, PetscReal *xf)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  PetscReal       mx = PETSC_MIN_REAL;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_fluid; i++)
    if (P->lambda[i] > HBSPH_FS_LAMBDA_SURFACE) mx = PetscMax(mx, P->x[i * d]);
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &mx, 1, MPIU_REAL, MPIU_MAX, sim->comm));
  *xf = mx + 0.5 * sim->dx;
  PetscFunctionReturn(0);
}

static PetscErrorCode Record(HbsphSim sim, PetscReal xf)
{
  Dambreak *s = (Dambreak *)sim->scene.ctx;

  PetscFunctionBeginUser;
  if (s->nrec + 1 > s->caprec) {
    s->caprec = PetscMax(256, 2 * s->caprec);
    PetscCall(PetscRealloc(2 * s->caprec * sizeof(PetscReal), &s->rec));
  }
  s->rec[2 * s->nrec]     = sim->t;
  s->rec[2 * s->nrec + 1] = xf;
  s->nrec++;
  PetscFunctionReturn(0);
}

/* after every step: the front, recorded every 0.01 in T */
static PetscErrorCode Monitor(HbsphSim sim)
{
  Dambreak *s = (Dambreak *)sim->scene.ctx;
  PetscReal xf;

  PetscFunctionBeginUser;
  if (sim->t * TimeScale(sim) < s->T_next) PetscFunctionReturn(0);
  PetscCall(Front(sim, &xf));
  PetscCall(Record(sim, xf));
  s->T_next = sim->t * TimeScale(sim) + 0.01;
  PetscFunctionReturn(0);
}

/* Z of the recorded history at T (linear interpolation); false outside it */
static PetscBool FrontAt(const Dambreak *s, PetscReal Ts, PetscReal T, PetscReal *Z)
{
  for (PetscInt k = 1; k < s->nrec; k++) {
    const PetscReal T0 = s->rec[2 * (k - 1)] * Ts, T1 = s->rec[2 * k] * Ts;
    if (T >= T0 && T <= T1 && T1 > T0) {
      const PetscReal w = (T - T0) / (T1 - T0);
      *Z                = ((1.0 - w) * s->rec[2 * k - 1] + w * s->rec[2 * k + 1]) / s->a;
      return PETSC_TRUE;
    }
  }
  return PETSC_FALSE;
}

/* The RMS deviation from the reference points the run reached, with the run's clock offset by T0 (its Z at
   T_q - T0 against Z_q); false if one of those points falls outside the run under the offset. *m: the
   number of points the run reached (with T0 = 0). */
static PetscBool ShiftedRMS(const Dambreak *s, PetscReal Ts, PetscReal T0, PetscInt *m, PetscReal *rms)
{
  PetscReal sum = 0.0, Z, Zs;

  *m   = 0;
  *rms = PETSC_MAX_REAL;
  for (PetscInt q = 0; q < s->nref; q++) {
    if (!FrontAt(s, Ts, s->ref_T[q], &Z)) continue; /* beyond the run */
    if (!FrontAt(s, Ts, s->ref_T[q] - T0, &Zs)) return PETSC_FALSE;
    sum += (Zs - s->ref_Z[q]) * (Zs - s->ref_Z[q]);
    (*m)++;
  }
  if (*m) *rms = PetscSqrtReal(sum / *m);
  return PETSC_TRUE;
}

/* The offset T0 >= 0 (steps of 1e-3 up to 1) that minimises ShiftedRMS over the points the run reached
   (PETSC_MAX_REAL for both if it reached none). A release that takes time in the experiment (Martin & Moyce
   lifted a gate) delays its surge by a constant T0: what remains after the offset is the difference of the
   two surges' speeds and shapes. A run that lags the measurements is not searched (T0 < 0). */
static void BestShift(const Dambreak *s, PetscReal Ts, PetscReal *T0best, PetscReal *rms)
{
  *T0best = PETSC_MAX_REAL;
  *rms    = PETSC_MAX_REAL;
  for (PetscInt k = 0; k <= 1000; k++) {
    PetscInt  m;
    PetscReal r;
    if (!ShiftedRMS(s, Ts, 1e-3 * k, &m, &r)) break; /* larger offsets reach further back still */
    if (m && r < *rms) {
      *rms    = r;
      *T0best = 1e-3 * k;
    }
  }
}

static PetscErrorCode View(HbsphSim sim, PetscViewer viewer)
{
  const Dambreak *s = (const Dambreak *)sim->scene.ctx;

  PetscFunctionBeginUser;
  PetscCall(PetscViewerASCIIPrintf(viewer, "Dam break: column %g wide, %g high (n^2 = %g), %" PetscInt_FMT " particles across, tank %g long%s; T = t sqrt(g H)/a, t_final = T %g%s%s\n", (double)s->a, (double)s->H, (double)(s->H / s->a), s->n, (double)s->L, sim->dim == 3 ? " (and its width along z)" : "", (double)(sim->t_final * TimeScale(sim)), s->nref ? "; reference " : "", s->nref ? s->reference : ""));
  PetscFunctionReturn(0);
}

static PetscErrorCode Report(HbsphSim sim, HbsphSummary summary)
{
  Dambreak       *s  = (Dambreak *)sim->scene.ctx;
  const PetscReal Ts = TimeScale(sim);
  PetscReal       xf;

  PetscFunctionBeginUser;
  PetscCall(Front(sim, &xf));
  if (!s->nrec || s->rec[2 * (s->nrec - 1)] < sim->t) PetscCall(Record(sim, xf));
  if (sim->rank == 0) {
    FILE *fp;
    PetscCall(HbsphReportOpen(sim, "front.csv", &fp));
    fprintf(fp, "t,T,x_front,Z\n");
    for (PetscInt k = 0; k < s->nrec; k++) fprintf(fp, "%.10g,%.10g,%.10g,%.10g\n", (double)s->rec[2 * k], (double)(s->rec[2 * k] * Ts), (double)s->rec[2 * k + 1], (double)(s->rec[2 * k + 1] / s->a));
    PetscCall(HbsphReportClose(sim, "front.csv", fp));
  }
  PetscCall(HbsphSummaryAddReal(summary, "dambreak_a", s->a));
  PetscCall(HbsphSummaryAddInt(summary, "dambreak_n", s->n));
  PetscCall(HbsphSummaryAddReal(summary, "dambreak_height", s->H));
  PetscCall(HbsphSummaryAddReal(summary, "dambreak_length", s->L));
  if (sim->dim == 3) PetscCall(HbsphSummaryAddReal(summary, "dambreak_width", s->W));
  PetscCall(HbsphSummaryAddReal(summary, "T_final", sim->t * Ts));
  PetscCall(HbsphSummaryAddReal(summary, "front_x", xf));
  PetscCall(HbsphSummaryAddReal(summary, "front_Z", xf / s->a));
  PetscCall(HbsphSummaryAddBool(summary, "front_reached_end", (PetscBool)(xf >= s->L - 0.5 * sim->dx)));
  if (s->nref) {
    PetscInt  m = 0;
    PetscReal mx = 0.0, rms, T0, rms_shifted;
    FILE     *fp = NULL;
    (void)ShiftedRMS(s, Ts, 0.0, &m, &rms);
    BestShift(s, Ts, &T0, &rms_shifted);
    if (sim->rank == 0) {
      PetscCall(HbsphReportOpen(sim, "reference.csv", &fp));
      fprintf(fp, "T,Z_reference,Z,deviation,Z_shifted,deviation_shifted\n");
    }
    for (PetscInt q = 0; q < s->nref; q++) {
      PetscReal Z, Zs;
      if (!FrontAt(s, Ts, s->ref_T[q], &Z)) continue; /* beyond the run */
      mx = PetscMax(mx, PetscAbsReal(Z - s->ref_Z[q]));
      Zs = Z;
      (void)FrontAt(s, Ts, s->ref_T[q] - T0, &Zs); /* reached: BestShift keeps every point the run reached */
      if (fp) fprintf(fp, "%.6g,%.6g,%.6g,%.4e,%.6g,%.4e\n", (double)s->ref_T[q], (double)s->ref_Z[q], (double)Z, (double)(Z - s->ref_Z[q]), (double)Zs, (double)(Zs - s->ref_Z[q]));
    }
    if (sim->rank == 0) PetscCall(HbsphReportClose(sim, "reference.csv", fp));
    PetscCall(HbsphSummaryAddString(summary, "reference", s->reference));
    PetscCall(HbsphSummaryAddInt(summary, "reference_points", m));
    PetscCall(HbsphSummaryAddReal(summary, "reference_rms", rms));
    PetscCall(HbsphSummaryAddReal(summary, "reference_max", m ? mx : PETSC_MAX_REAL));
    /* the comparison with the run's clock offset by the T0 that fits best (BestShift) */
    PetscCall(HbsphSummaryAddReal(summary, "reference_shift_T", T0));
    PetscCall(HbsphSummaryAddReal(summary, "reference_rms_shifted", rms_shifted));
  }
  PetscFunctionReturn(0);
}

/* A row of the reference file, T,Z (Martin & Moyce's points). */
static int ReferenceRow(char *f[], int nf, PetscReal *row)
{
  double T, Z;

  if (nf != 2 || sscanf(f[0], "%lf", &T) != 1 || sscanf(f[1], "%lf", &Z) != 1 || !(T >= 0.0 && T < PETSC_MAX_REAL) || PetscIsInfOrNanReal(Z)) return -1;
  row[0] = T;
  row[1] = Z;
  return 1;
}

static PetscErrorCode ReadReference(HbsphSim sim, Dambreak *s)
{
  PetscReal *buf;
  PetscInt   n;

  PetscFunctionBeginUser;
  PetscCall(HbsphReferenceRead(sim, "-dambreak_reference", s->reference, "T,Z", "'T,Z' with finite numbers, T >= 0", 2, ReferenceRow, &n, &buf));
  s->nref = n;
  PetscCall(PetscMalloc2(n, &s->ref_T, n, &s->ref_Z));
  for (PetscInt q = 0; q < n; q++) {
    s->ref_T[q] = buf[2 * q];
    s->ref_Z[q] = buf[2 * q + 1];
  }
  PetscCall(PetscFree(buf));
  PetscFunctionReturn(0);
}

/* Once g is known: c0's velocity scale sqrt(2 g H) (PHYSICS.md: the front reaches about 2 sqrt(g H)) and,
   unless given, the time to run: T = 3.5, past the last of Martin & Moyce's points (3.33). */
static PetscErrorCode Configure(HbsphSim sim)
{
  Dambreak *s = (Dambreak *)sim->scene.ctx;
  PetscBool set;

  PetscFunctionBeginUser;
  sim->scene.u_ref = PetscSqrtReal(2.0 * sim->gravity * s->H);
  PetscCall(PetscOptionsHasName(NULL, NULL, "-t_final", &set));
  if (!set) sim->t_final = 3.5 / TimeScale(sim);
  PetscFunctionReturn(0);
}

static PetscErrorCode Destroy(HbsphSim sim)
{
  Dambreak *s = (Dambreak *)sim->scene.ctx;

  PetscFunctionBeginUser;
  if (!s) PetscFunctionReturn(0);
  PetscCall(PetscFree2(s->ref_T, s->ref_Z));
  PetscCall(PetscFree(s->rec));
  PetscFunctionReturn(0);
}

PETSC_EXTERN PetscErrorCode HbsphSceneCreate_Dambreak(HbsphSim sim, HbsphScene *scene)
{
  Dambreak  *s;
  HbsphTank *t;
  char       why[256];

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&s));
  scene->ctx     = s;
  scene->destroy = Destroy;
  PetscOptionsBegin(sim->comm, NULL, "Scene dambreak: collapse of a fluid column in a tank (Martin & Moyce 1952)", "hbsph");
  s->a = 0.1;
  PetscCall(PetscOptionsReal("-dambreak_a", "Width a of the column (m)", "", s->a, &s->a, NULL));
  PetscCheck(s->a > 0.0 && s->a < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_a %g is out of range: allowed > 0", (double)s->a);
  s->n = 20;
  PetscCall(PetscOptionsInt("-dambreak_n", "Particles across the column's width a (dx = a/N)", "", s->n, &s->n, NULL));
  PetscCheck(s->n >= 4, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_n %" PetscInt_FMT " is out of range: allowed >= 4", s->n);
  s->H = 2.0 * s->a;
  PetscCall(PetscOptionsReal("-dambreak_height", "Height H of the column (m), rounded to whole spacings; default 2 a (Martin & Moyce's n^2 = 2)", "", s->H, &s->H, NULL));
  PetscCheck(s->H > 0.0 && s->H < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_height %g is out of range: allowed > 0", (double)s->H);
  s->L = 6.0 * s->a;
  PetscCall(PetscOptionsReal("-dambreak_length", "Length L of the tank from the wall behind the column (m), rounded to whole spacings; default 6 a", "", s->L, &s->L, NULL));
  PetscCheck(s->L > 0.0 && s->L < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_length %g is out of range: allowed > 0", (double)s->L);
  s->W = s->a;
  PetscCall(PetscOptionsReal("-dambreak_width", "3D: width W of the tank along z, which the column fills (m); default a", "", s->W, &s->W, NULL));
  PetscCheck(s->W > 0.0 && s->W < PETSC_MAX_REAL, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_width %g is out of range: allowed > 0", (double)s->W);
  s->reference[0] = 0;
  PetscCall(PetscOptionsString("-dambreak_reference", "CSV of measured front positions (header T,Z), e.g. tests/data/martin_moyce_1952_n2.csv: deviation at each point in reference.csv and summary.json", "", s->reference, s->reference, sizeof(s->reference), NULL));
  PetscOptionsEnd();
  sim->dx = s->a / s->n;
  {
    const PetscInt nh = (PetscInt)PetscFloorReal(s->H / sim->dx + 0.5), nl = (PetscInt)PetscFloorReal(s->L / sim->dx + 0.5), nw = (PetscInt)PetscFloorReal(s->W / sim->dx + 0.5);
    PetscCheck(nh >= 1, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_height %g is out of range: allowed >= a/N = %g", (double)s->H, (double)sim->dx);
    PetscCheck(sim->dim == 2 || nw >= 4, sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_width %g is out of range: allowed >= 4 a/N = %g", (double)s->W, (double)(4 * sim->dx));
    s->H = nh * sim->dx;
    s->L = nl * sim->dx;
    s->W = nw * sim->dx;
  }
  t         = &s->tank;
  t->dim    = sim->dim;
  t->layers = sim->wall_layers;
  t->dx     = sim->dx;
  t->shape  = HBSPH_BLOCK_BOX;
  t->lo[0]  = 0.0;
  t->hi[0]  = s->L;
  t->lo[2]  = 0.0;
  t->hi[2]  = s->W;
  t->blo[0] = t->blo[1] = t->blo[2] = 0.0;
  t->bhi[0]   = s->a;
  t->bhi[1]   = s->H;
  t->bhi[2]   = s->W;
  t->wall_top = 1.5 * s->H;
  PetscCheck(HbsphTankBlockFits(t, why, sizeof(why)), sim->comm, PETSC_ERR_USER_INPUT, "-dambreak_length %g is out of range: the column of width -dambreak_a %g does not fit in the tank (%s): allowed >= a", (double)s->L, (double)s->a, why);
  if (s->reference[0]) PetscCall(ReadReference(sim, s));

  PetscCall(PetscStrncpy(scene->name, "dambreak", sizeof(scene->name)));
  HbsphTankDomain(t, t->wall_top, scene->lo, scene->hi);
  PetscCall(HbsphTankSceneSetUp(sim, scene));
  scene->monitor          = Monitor;
  scene->view             = View;
  scene->report           = Report;
  scene->configure        = Configure;
  scene->ke_stop          = 0.0; /* a Newtonian surge runs on; -ke_stop for a yield-stress fluid */
  PetscFunctionReturn(0);
}
