/* Tait equation of state, PHYSICS.md: p = B ((rho/rho0)^gamma - 1) + p_b, B = rho0 c0^2 / gamma. */
#pragma once
#include <petscsys.h>

typedef struct {
  PetscReal rho0, c0, gamma, p_background;
} HbsphEOS;

/* The default background pressure with operators other than the paper's in scenes without a free surface
   (sim.c): HBSPH_P_BACKGROUND_STRESSES times the scene's stress scale (HbsphScene.stress_ref), else
   HBSPH_P_BACKGROUND_FRACTION of rho0 c0^2. The window is measured on the 11-row benchmark
   (docs/OPERATORS.md "The cure"), in units of its wall stress G H/2 = 2.5 Pa: 0.46 only delays the wall
   rows' buckling, 2.3 holds them to t = 40 s, 20 makes them breathe, 230 (c0 ten times larger under
   rho0 c0^2 scaling) slows the start-up (error 0.082 at t = 1 s against 0.011), 2,300 (n = 0.2, whose
   c0 is 341 m/s) holds the fluid still. A pressure of the stresses, not of c0, which is a numerical
   parameter: the results must not depend on it. */
#define HBSPH_P_BACKGROUND_STRESSES 2.5
#define HBSPH_P_BACKGROUND_FRACTION 0.05

static inline PetscReal HbsphEOSB(const HbsphEOS *e)
{
  return e->rho0 * e->c0 * e->c0 / e->gamma;
}

static inline PetscReal HbsphEOSPressure(const HbsphEOS *e, PetscReal rho)
{
  const PetscReal x = rho / e->rho0;
  PetscReal       xg;
  if (e->gamma == 7.0) { /* the common case without pow() */
    const PetscReal x2 = x * x, x3 = x2 * x;
    xg = x3 * x3 * x;
  } else xg = PetscPowReal(x, e->gamma);
  return HbsphEOSB(e) * (xg - 1.0) + e->p_background;
}

/* Inverse: rho(p). Pressures below the EOS's tension limit (p_b - B) map to zero density. */
static inline PetscReal HbsphEOSDensity(const HbsphEOS *e, PetscReal p)
{
  const PetscReal base = (p - e->p_background) / HbsphEOSB(e) + 1.0;
  if (base <= 0.0) return 0.0;
  return e->rho0 * PetscPowReal(base, 1.0 / e->gamma);
}

/* Elastic energy per unit mass stored by the compression from rho0 to rho: the integral of
   (p(rho') - p_b)/rho'^2 from rho0 to rho, (B/rho0) [(x^(gamma-1) - 1)/(gamma - 1) + 1/x - 1] with x = rho/rho0,
   the first bracket as expm1((gamma - 1) ln x)/(gamma - 1), exact as gamma -> 1 (where it is ln x); about
   (p - p_b)^2/(2 rho0^2 c0^2) near rho0, >= 0 on both sides. */
static inline PetscReal HbsphEOSElasticEnergy(const HbsphEOS *e, PetscReal rho)
{
  const PetscReal x = rho / e->rho0, lx = PetscLogReal(x), g1 = e->gamma - 1.0;
  const PetscReal a = g1 == 0.0 ? lx : expm1(g1 * lx) / g1; /* C99 expm1 (petscmath.h includes math.h): PetscReal is double here */
  return HbsphEOSB(e) / e->rho0 * (a + 1.0 / x - 1.0);
}
/* Speed of sound at density rho: c^2 = dp/drho = c0^2 (rho/rho0)^(gamma-1). */
static inline PetscReal HbsphEOSSoundSpeed(const HbsphEOS *e, PetscReal rho)
{
  return e->c0 * PetscPowReal(rho / e->rho0, 0.5 * (e->gamma - 1.0));
}
