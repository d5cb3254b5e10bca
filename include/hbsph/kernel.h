/* Quintic Wendland (C2) kernel, PHYSICS.md "Kernel": support 2h, h = 1.5 dx, q = r/h in [0, 2]. */
#pragma once
#include <petscsys.h>
#include <hbsph/inline.h>

#define HBSPH_MAX_DIM 3

/* The pair loops are written once over a dimension argument d and instantiated for d = 2 and d = 3 by
   HBSPH_DIM_DISPATCH(dim, fn, args...) -> fn(2, args...) or fn(3, args...): with d a constant after
   inlining, the compiler unrolls the component loops (measured: see scripts/bench_phases.sh). */
#define HBSPH_DIM_DISPATCH(dim, fn, ...) \
  do { \
    if ((dim) == 2) fn(2, __VA_ARGS__); \
    else fn(3, __VA_ARGS__); \
  } while (0)

typedef struct {
  PetscInt  dim;
  PetscReal h;       /* smoothing length */
  PetscReal support; /* 2 h */
  PetscReal alpha;   /* a_d, normalisation */
} HbsphKernel;

static inline PetscReal HbsphKernelNormalisation(PetscInt dim, PetscReal h)
{
  return dim == 2 ? 7.0 / (4.0 * PETSC_PI * h * h) : (dim == 3 ? 21.0 / (16.0 * PETSC_PI * h * h * h) : 0.0);
}

static inline HbsphKernel HbsphKernelCreate(PetscInt dim, PetscReal h)
{
  HbsphKernel k;
  k.dim     = dim;
  k.h       = h;
  k.support = 2.0 * h;
  k.alpha   = HbsphKernelNormalisation(dim, h);
  return k;
}

/* W(r) = a_d (1 - q/2)^4 (2q + 1) */
static inline PetscReal HbsphKernelW(const HbsphKernel *k, PetscReal r)
{
  const PetscReal q = r / k->h;
  if (q >= 2.0) return 0.0;
  const PetscReal t = 1.0 - 0.5 * q, t2 = t * t;
  return k->alpha * t2 * t2 * (2.0 * q + 1.0);
}

/* F(r) = (dW/dr) / r = -(5 a_d / h^2) (1 - q/2)^3, so that grad_i W_ij = F(r) r_ij; finite at r = 0. */
static inline PetscReal HbsphKernelF(const HbsphKernel *k, PetscReal r)
{
  const PetscReal q = r / k->h;
  if (q >= 2.0) return 0.0;
  const PetscReal t = 1.0 - 0.5 * q;
  return -5.0 * k->alpha / (k->h * k->h) * t * t * t;
}

/* dW/dr = -(5 a_d / h) q (1 - q/2)^3 */
static inline PetscReal HbsphKernelDWdr(const HbsphKernel *k, PetscReal r)
{
  return HbsphKernelF(k, r) * r;
}

/* r_ij = x_i - x_j (dim components) and its squared length. */
static inline PetscReal HbsphPairSeparation(PetscInt dim, const PetscReal *xi, const PetscReal *xj, PetscReal *rij)
{
  PetscReal r2 = 0.0;
  for (PetscInt d = 0; d < dim; d++) {
    rij[d] = xi[d] - xj[d];
    r2 += rij[d] * rij[d];
  }
  return r2;
}

/* Small vector helpers over dim components. */
static inline PetscReal HbsphDot(PetscInt dim, const PetscReal *a, const PetscReal *b)
{
  PetscReal s = 0.0;
  for (PetscInt d = 0; d < dim; d++) s += a[d] * b[d];
  return s;
}
