/* Exact steady plane Poiseuille profile of a Herschel-Bulkley fluid, PHYSICS.md "The benchmark":
   walls at y = 0 and y = H, pressure-gradient magnitude G, plug half-width y0 = tau0 / G, s = |y - H/2|,
     u(s) = n/(n+1) (G/k)^(1/n) [ (H/2 - y0)^((n+1)/n) - (s - y0)^((n+1)/n) ]   for s >= y0,
   flat for s < y0, and zero everywhere when y0 >= H/2. Newtonian: n = 1, tau0 = 0. */
#pragma once
#include <petscsys.h>

static inline PetscReal HbsphPoiseuilleExact(PetscReal y, PetscReal H, PetscReal G, PetscReal k, PetscReal n, PetscReal tau0)
{
  const PetscReal y0 = tau0 / G, half = 0.5 * H;
  if (y0 >= half || y <= 0.0 || y >= H) return 0.0;
  const PetscReal e = (n + 1.0) / n, c = n / (n + 1.0) * PetscPowReal(G / k, 1.0 / n);
  const PetscReal s = PetscAbsReal(y - half);
  const PetscReal top = PetscPowReal(half - y0, e);
  return s < y0 ? c * top : c * (top - PetscPowReal(s - y0, e));
}
