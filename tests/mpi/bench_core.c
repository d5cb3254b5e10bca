/* This core's limits, with the compiler flags of the build (a benchmark, not a test; run by
   scripts/bench_phases.sh): the best of REPEAT runs of
     - dense floating point: independent multiply-add chains over a small array (vectorisable),
     - stream triad a = b + s c out of the caches (3 x 256 MB) and in L1/L2 (3 x 32 KB),
     - indexed accesses to a neighbour's fields through a neighbour list (a 2D lattice of 1e5 points in
       row order, 28 neighbours each; per neighbour its position, one access of 2 reals, and two scalar
       fields): the rate at which a pair loop can read neighbour data from the caches,
     - square roots of a stream.
   Prints one line per figure: "core <name> <value> <unit>". */
#include <petscsys.h>
#include <petsctime.h>

static double Now(void)
{
  PetscLogDouble t;
  PetscTime(&t);
  return (double)t;
}

#define NCHAIN 32

int main(int argc, char **argv)
{
  PetscInt repeat = 5;
  double   best_flops = 0, best_dram = 0, best_l1 = 0, best_gather = 0, best_sqrt = 0, sink = 0;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(PetscOptionsGetInt(NULL, NULL, "-repeat", &repeat, NULL));
  {
    const size_t n = (size_t)32 << 20; /* 256 MB per array */
    double      *a, *b, *c;
    PetscCall(PetscMalloc3(n, &a, n, &b, n, &c));
    for (size_t i = 0; i < n; i++) {
      a[i] = 0;
      b[i] = 1.0 + 1e-9 * (double)i;
      c[i] = 2.0;
    }
    for (PetscInt r = 0; r < repeat; r++) {
      const double t0 = Now();
      for (size_t i = 0; i < n; i++) a[i] = b[i] + 0.5 * c[i];
      const double t = Now() - t0;
      best_dram      = PetscMax(best_dram, 3.0 * 8.0 * (double)n / t);
      sink += a[n / 2];
    }
    {
      const size_t m = 4096; /* 3 x 32 KB */
      for (PetscInt r = 0; r < repeat; r++) {
        const size_t reps = 20000;
        const double t0   = Now();
        for (size_t k = 0; k < reps; k++) {
          for (size_t i = 0; i < m; i++) a[i] = b[i] + 0.5 * c[i];
          b[k % m] += 1e-300 * a[(k * 7) % m]; /* keep the loop from being hoisted */
        }
        const double t = Now() - t0;
        best_l1        = PetscMax(best_l1, 3.0 * 8.0 * (double)m * reps / t);
        sink += a[1];
      }
    }
    for (PetscInt r = 0; r < repeat; r++) {
      const size_t m  = (size_t)4 << 20;
      const double t0 = Now();
      for (size_t i = 0; i < m; i++) a[i] = PetscSqrtReal(b[i]);
      const double t = Now() - t0;
      best_sqrt      = PetscMax(best_sqrt, (double)m / t);
      sink += a[3];
    }
    PetscCall(PetscFree3(a, b, c));
  }
  {
    double acc[NCHAIN], mul = 0.999999, add = 1e-7;
    for (PetscInt k = 0; k < NCHAIN; k++) acc[k] = 1.0 + k;
    for (PetscInt r = 0; r < repeat; r++) {
      const long   iters = 4000000;
      const double t0    = Now();
      for (long it = 0; it < iters; it++)
        for (PetscInt k = 0; k < NCHAIN; k++) acc[k] = acc[k] * mul + add;
      const double t = Now() - t0;
      best_flops     = PetscMax(best_flops, 2.0 * NCHAIN * (double)iters / t);
      sink += acc[5];
    }
  }
  {
    /* neighbour-list gathers: a 316 x 316 lattice in row order, the 28 neighbours within 3 spacings */
    const PetscInt side = 316, np = side * side;
    PetscInt      *idx, nq = 0;
    double        *x, *m, *xy;
    PetscCall(PetscMalloc1((size_t)np * 29, &idx));
    PetscCall(PetscMalloc3(np, &x, np, &m, 2 * np, &xy));
    for (PetscInt i = 0; i < np; i++) x[i] = m[i] = xy[2 * i] = xy[2 * i + 1] = 1.0 + 1e-6 * i;
    for (PetscInt i = 0; i < np; i++) {
      const PetscInt ix = i % side, iy = i / side;
      for (PetscInt dy = -3; dy <= 3; dy++)
        for (PetscInt dx = -3; dx <= 3; dx++) {
          const PetscInt jx = ix + dx, jy = iy + dy;
          if ((dx || dy) && dx * dx + dy * dy < 9 && jx >= 0 && jx < side && jy >= 0 && jy < side) idx[nq++] = jy * side + jx;
        }
    }
    /* per neighbour: its position (2 reals, one access) and two scalar fields, as a pair loop reads them */
    for (PetscInt r = 0; r < repeat; r++) {
      double       s[8] = {0};
      const double t0   = Now();
      for (PetscInt rep = 0; rep < 10; rep++) {
        for (PetscInt q = 0; q + 2 <= nq; q += 2) {
          const PetscInt j = idx[q], k = idx[q + 1];
          s[0] += xy[2 * j];
          s[1] += xy[2 * j + 1];
          s[2] += x[j];
          s[3] += m[j];
          s[4] += xy[2 * k];
          s[5] += xy[2 * k + 1];
          s[6] += x[k];
          s[7] += m[k];
        }
      }
      const double t = Now() - t0;
      best_gather    = PetscMax(best_gather, 3.0 * 10.0 * (nq - nq % 2) / t);
      for (PetscInt k = 0; k < 8; k++) sink += s[k];
    }
    PetscCall(PetscFree(idx));
    PetscCall(PetscFree3(x, m, xy));
  }
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "core flops_per_s %.4g flop/s (independent multiply-add chains, this build's flags)\n", best_flops));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "core triad_dram_bytes_per_s %.4g B/s (3 x 256 MB)\n", best_dram));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "core triad_l1_bytes_per_s %.4g B/s (3 x 32 KB)\n", best_l1));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "core gathers_per_s %.4g 1/s (indexed accesses to a neighbour field, 1e5 points in row order)\n", best_gather));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "core sqrt_per_s %.4g 1/s\n", best_sqrt));
  PetscCall(PetscPrintf(PETSC_COMM_SELF, "%s", sink == 12345.678 ? " " : ""));
  PetscCall(PetscFinalize());
  return 0;
}
