/* Generalised-Newtonian rheology models, PHYSICS.md "Rheology". Each returns the effective viscosity
   mu_eff(gd) and its derivative d mu_eff / d gd (Newton needs it). All but Newtonian, Papanastasiou's
   yield term and Bercovier-Engelman are regularised as a bi-viscosity model (Tanner & Milthorpe): below gd0 the viscosity is
   held at its value at gd0, so mu is continuous there and d mu / d gd = 0 below. The laws are inline
   definitions with external linkage (HBSPH_INLINE_EXTERN; the external definitions are in rheology.c):
   inlined where called, and one address each, the registry's, so that HBSPH_RHEOLOGY_DISPATCH can tell
   them by pointer. */
#pragma once
#include <petscsys.h>
#include <hbsph/inline.h>

typedef struct {
  PetscReal k;      /* consistency (Pa s^n); the viscosity for Newtonian */
  PetscReal n;      /* flow index */
  PetscReal tau0;   /* yield stress (Pa) */
  PetscReal gamma0; /* regularisation shear rate gd0 (1/s) */
  PetscReal m;      /* Papanastasiou exponent (s) */
} HbsphRheologyParams;

typedef void (*HbsphRheologyFn)(const HbsphRheologyParams *, PetscReal gd, PetscReal *mu, PetscReal *dmu);

/* g^(n-1), the power-law factor, for g > 0: the flow indices of the common cases without pow() (about 160
   instructions a call; with the pair shear rate it is evaluated once per pair and step): n = 1/2
   (1/sqrt(g): the benchmark's, Park & Zohdi 2019), 3/2 (sqrt(g)) and 2 (g), each within an ulp of pow()
   (the square root and the division are correctly rounded); pow() for any other n. */
HBSPH_INLINE_EXTERN PetscReal HbsphFlowPower(PetscReal g, PetscReal n)
{
  if (n == 0.5) return 1.0 / PetscSqrtReal(g);
  if (n == 1.5) return PetscSqrtReal(g);
  if (n == 2.0) return g;
  return PetscPowReal(g, n - 1.0);
}

HBSPH_INLINE_EXTERN void HbsphRheologyNewtonian(const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  (void)gd;
  *mu  = p->k;
  *dmu = 0.0;
}

/* Herschel-Bulkley: mu = k gd^(n-1) + tau0 / gd for gd >= gd0, constant below. */
HBSPH_INLINE_EXTERN void HbsphRheologyHerschelBulkley(const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  const PetscReal g   = gd >= p->gamma0 ? gd : p->gamma0;
  const PetscReal pw  = p->n == 1.0 ? p->k : p->k * HbsphFlowPower(g, p->n);
  *mu                 = pw + p->tau0 / g;
  *dmu                = gd >= p->gamma0 ? ((p->n - 1.0) * pw - p->tau0 / g) / g : 0.0;
}

/* Bingham: Herschel-Bulkley with n = 1. */
HBSPH_INLINE_EXTERN void HbsphRheologyBingham(const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  HbsphRheologyParams q = *p;
  q.n                   = 1.0;
  HbsphRheologyHerschelBulkley(&q, gd, mu, dmu);
}

/* Power law: Herschel-Bulkley with tau0 = 0. */
HBSPH_INLINE_EXTERN void HbsphRheologyPowerLaw(const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  HbsphRheologyParams q = *p;
  q.tau0                = 0.0;
  HbsphRheologyHerschelBulkley(&q, gd, mu, dmu);
}

/* Herschel-Bulkley-Papanastasiou: mu = k gd^(n-1) + tau0 (1 - exp(-m gd)) / gd; the power-law part is
   regularised at gd0 as above, the yield part is smooth (it tends to tau0 m as gd -> 0). */
HBSPH_INLINE_EXTERN void HbsphRheologyPapanastasiou(const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  const PetscReal g  = gd >= p->gamma0 ? gd : p->gamma0;
  const PetscReal pw = p->n == 1.0 ? p->k : p->k * HbsphFlowPower(g, p->n);
  const PetscReal x  = p->m * gd;
  PetscReal       f, df; /* f(x) = (1 - e^-x) / x and f'(x) */
  if (x < 1e-4) {
    f  = 1.0 - x / 2.0 + x * x / 6.0 - x * x * x / 24.0;
    df = -0.5 + x / 3.0 - x * x / 8.0;
  } else {
    const PetscReal e = PetscExpReal(-x), omx = -expm1(-x);
    f  = omx / x;
    df = (x * e - omx) / (x * x);
  }
  *mu  = pw + p->tau0 * p->m * f;
  *dmu = (gd >= p->gamma0 ? (p->n - 1.0) * pw / g : 0.0) + p->tau0 * p->m * p->m * df;
}

/* Herschel-Bulkley regularised after Bercovier & Engelman (1980, J. Comput. Phys. 36:313):
   mu = k s^(n-1) + tau0 / s with s = sqrt(gd^2 + gd0^2). mu is a smooth function of gd^2, so the stress
   mu(gd) D is a smooth function of the velocity gradient everywhere, D = 0 included: d mu / d gd = gd f(s)
   vanishes linearly at gd = 0 and (d mu / d gd) (d gd / d G) = f(s) 2 D is smooth. The bi-viscosity cap
   has a kink at gd = gd0 and Papanastasiou's tau0 (1 - e^(-m gd)) / gd a cone at D = 0 (its d mu / d gd
   tends to -tau0 m^2 / 2 there), where Newton's linear model is wrong a step away. mu(0) is the cap's
   value, and mu tends to the unregularised model as gd / gd0 grows (relative difference O((gd0/gd)^2)).
   Its stress mu gd reaches tau0 only asymptotically, so the yield test below (mu gd > tau0) puts its
   threshold near (tau0 gd0^2 / (2 k))^(1/3) for n = 1, not at gd0: its unyielded fractions are not
   comparable with the cap's. */
HBSPH_INLINE_EXTERN void HbsphRheologyBercovierEngelman(const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  const PetscReal s2 = gd * gd + p->gamma0 * p->gamma0, s = PetscSqrtReal(s2);
  const PetscReal pw = p->n == 1.0 ? p->k : p->k * HbsphFlowPower(s, p->n), yd = p->tau0 / s;
  *mu                = pw + yd;
  *dmu               = gd * ((p->n - 1.0) * pw - yd) / s2;
}

/* Yielded where the von Mises stress mu_eff gd exceeds the yield stress tau0 (always, without one). For
   the bi-viscosity regularisation this is gd > gd0 tau0 / (tau0 + k gd0^n), within k gd0^n / tau0 of gd0. */
static inline PetscBool HbsphYielded(PetscReal tau0, PetscReal mu, PetscReal gd)
{
  return (PetscBool)(tau0 <= 0.0 || mu * gd > tau0);
}

/* The flow index and yield stress the law stands for, from its parameters: Newtonian n = 1 and tau0 = 0,
   Bingham n = 1, power law tau0 = 0, the others their own (the scenes' exact solutions and stress scales,
   the yield stress of the unyielded fraction). By pointer, the registry's (each law has one address). */
static inline void HbsphRheologyEffective(HbsphRheologyFn law, const HbsphRheologyParams *p, PetscReal *n, PetscReal *tau0)
{
  const PetscBool newtonian = (PetscBool)(law == HbsphRheologyNewtonian);
  if (n) *n = newtonian || law == HbsphRheologyBingham ? 1.0 : p->n;
  if (tau0) *tau0 = newtonian || law == HbsphRheologyPowerLaw ? 0.0 : p->tau0;
}

/* fn(args..., law) with the rheology law mu_fn (the registry's pointer, sim->mu_fn) as a constant for the
   common models, so that a pair loop inlines it through HbsphRheologyCall; through the pointer for the others. */
#define HBSPH_RHEOLOGY_DISPATCH(mu_fn, fn, ...) \
  do { \
    if ((mu_fn) == HbsphRheologyHerschelBulkley) fn(__VA_ARGS__, HbsphRheologyHerschelBulkley); \
    else if ((mu_fn) == HbsphRheologyBingham) fn(__VA_ARGS__, HbsphRheologyBingham); \
    else if ((mu_fn) == HbsphRheologyNewtonian) fn(__VA_ARGS__, HbsphRheologyNewtonian); \
    else fn(__VA_ARGS__, (mu_fn)); \
  } while (0)

/* law(p, gd, mu, dmu), as direct calls for the models of HBSPH_RHEOLOGY_DISPATCH: with law one of them as a
   constant the tests fold and the model is inlined (a call through a constant pointer was not). */
HBSPH_INLINE void HbsphRheologyCall(HbsphRheologyFn law, const HbsphRheologyParams *p, PetscReal gd, PetscReal *mu, PetscReal *dmu)
{
  if (law == HbsphRheologyHerschelBulkley) HbsphRheologyHerschelBulkley(p, gd, mu, dmu);
  else if (law == HbsphRheologyBingham) HbsphRheologyBingham(p, gd, mu, dmu);
  else if (law == HbsphRheologyNewtonian) HbsphRheologyNewtonian(p, gd, mu, dmu);
  else law(p, gd, mu, dmu);
}
