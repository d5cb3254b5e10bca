/* Throughput of the neighbour search and of one density summation (scripts/bench_neighbours.sh).
   2D perturbed lattice (0.4 dx), periodic box, h = 1.5 dx, reach = 2h (+ -skin, in dx). Every phase is
   timed with MPI_Wtime between barriers, as the slowest rank's time, over -repeat runs after one
   warm-up; the median and the best are reported. Options: -n (global particles, default 1e5),
   -repeat (default 5), -skin (default 0). Not a ctest test. */
#include <hbsph/hbsph.h>
#include "mpi_check.h"

static int CompareReal(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : (x > y ? 1 : 0);
}

/* median and minimum of t[0..n) (sorts t) */
static void Stats(PetscInt n, double *t, double *median, double *best)
{
  qsort(t, (size_t)n, sizeof(double), CompareReal);
  *best   = t[0];
  *median = n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

static double Elapsed(MPI_Comm comm, double t0)
{
  double t = MPI_Wtime() - t0, tmax;
  MPI_Allreduce(&t, &tmax, 1, MPI_DOUBLE, MPI_MAX, comm);
  return tmax;
}

static PetscErrorCode DensitySum(const HbsphNeighbours *N, const HbsphParticles *P, const HbsphKernel *kern, PetscReal *out)
{
  const PetscInt d   = P->dim;
  const PetscReal w0 = HbsphKernelW(kern, 0.0);

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < P->n_owned; i++) {
    const PetscReal *xi = &P->x[i * d];
    PetscReal r         = P->mass[i] * w0;
    for (PetscInt q = N->offset[i]; q < N->offset[i + 1]; q++) {
      const PetscInt j    = N->idx[q];
      const PetscReal *xj = &P->x[j * d];
      PetscReal r2        = 0.0;
      for (PetscInt k = 0; k < d; k++) r2 += (xi[k] - xj[k]) * (xi[k] - xj[k]);
      r += P->mass[j] * HbsphKernelW(kern, PetscSqrtReal(r2));
    }
    out[i] = r;
  }
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  MPI_Comm comm;
  PetscMPIInt rank, size;
  PetscInt n_req = 100000, repeat = 5, side, n;
  PetscReal skin = 0.0, lo[2] = {0, 0}, hi[2], *rho_sum;
  const PetscBool periodic[2] = {PETSC_TRUE, PETSC_TRUE};
  const PetscReal dx          = 1.0;
  HbsphParticles *P;
  HbsphDomain *D;
  HbsphNeighbours *N;
  double *t_reb, *t_halo, *t_nb, *t_rho, t_first, med[4], best[4], t0;
  PetscInt64 loc[3], glob[3]; /* pairs in the lists, ghosts, owned */

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  comm = PETSC_COMM_WORLD;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(HbsphLogEventsRegister());
  PetscCall(PetscOptionsGetInt(NULL, NULL, "-n", &n_req, NULL));
  PetscCall(PetscOptionsGetInt(NULL, NULL, "-repeat", &repeat, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-skin", &skin, NULL));
  PetscCheck(n_req >= 100 && repeat >= 1 && skin >= 0.0, comm, PETSC_ERR_USER_INPUT, "-n must be >= 100, -repeat >= 1, -skin >= 0");
  side  = (PetscInt)PetscFloorReal(PetscSqrtReal((PetscReal)n_req) + 0.5);
  n     = side * side;
  hi[0] = hi[1]          = side * dx;
  const HbsphKernel kern = HbsphKernelCreate(2, 1.5 * dx);
  const PetscReal reach  = kern.support + skin * dx;

  PetscCall(HbsphParticlesCreate(2, &P));
  PetscCall(HbsphParticlesReserve(P, (PetscInt)(1.3 * n / size) + 1024));
  for (PetscInt g = rank; g < n; g += size) {
    PetscReal x[2];
    for (PetscInt k = 0; k < 2; k++) {
      const PetscInt i = k ? g / side : g % side;
      x[k]             = (i + 0.5) * dx + 0.4 * dx * (2.0 * MpiCheckUniform(42, (uint64_t)g, (uint64_t)k) - 1.0);
      if (x[k] < 0) x[k] += hi[k];
      if (x[k] >= hi[k]) x[k] -= hi[k];
    }
    PetscCall(HbsphParticlesAppend(P, x, NULL, 1.0, dx * dx, g, HBSPH_KIND_FLUID));
  }
  PetscCall(HbsphDomainCreate(comm, 2, lo, hi, periodic, reach, &D));
  PetscCall(HbsphNeighboursCreate(reach, &N));
  PetscCall(PetscMalloc4(repeat, &t_reb, repeat, &t_halo, repeat, &t_nb, repeat, &t_rho));

  PetscCallMPI(MPI_Barrier(comm));
  t0 = MPI_Wtime();
  PetscCall(HbsphDomainRebuild(D, P)); /* first: partition + migration of (size-1)/size of the particles */
  t_first = Elapsed(comm, t0);
  PetscCall(PetscMalloc1(P->n_owned, &rho_sum));
  PetscCall(HbsphNeighboursBuild(N, P)); /* warm-up: allocations */
  PetscCall(DensitySum(N, P, &kern, rho_sum));
  for (PetscInt r = 0; r < repeat; r++) {
    PetscCallMPI(MPI_Barrier(comm));
    t0 = MPI_Wtime();
    PetscCall(HbsphDomainRebuild(D, P)); /* steady: no motion, so no migration traffic */
    t_reb[r] = Elapsed(comm, t0);
    PetscCallMPI(MPI_Barrier(comm));
    t0 = MPI_Wtime();
    PetscCall(HbsphHaloUpdate(D, P, P->rho, 1));
    t_halo[r] = Elapsed(comm, t0);
    PetscCallMPI(MPI_Barrier(comm));
    t0 = MPI_Wtime();
    PetscCall(HbsphNeighboursBuild(N, P));
    t_nb[r] = Elapsed(comm, t0);
    PetscCallMPI(MPI_Barrier(comm));
    t0 = MPI_Wtime();
    PetscCall(DensitySum(N, P, &kern, rho_sum));
    t_rho[r] = Elapsed(comm, t0);
  }
  loc[0] = N->offset[P->n_owned];
  loc[1] = P->n_ghost;
  loc[2] = P->n_owned;
  PetscCallMPI(MPI_Allreduce(loc, glob, 3, MPIU_INT64, MPI_SUM, comm));
  Stats(repeat, t_reb, &med[0], &best[0]);
  Stats(repeat, t_halo, &med[1], &best[1]);
  Stats(repeat, t_nb, &med[2], &best[2]);
  Stats(repeat, t_rho, &med[3], &best[3]);
  {
    /* a sanity value: the mean density summation (about 1 on a lattice of spacing dx and mass dx^2) */
    PetscReal s = 0.0;
    for (PetscInt i = 0; i < P->n_owned; i++) s += rho_sum[i];
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPIU_REAL, MPI_SUM, comm));
    PetscCall(PetscPrintf(comm,
                          "bench_neighbours: N %" PetscInt_FMT " (%" PetscInt_FMT "^2 lattice, periodic 2D, h 1.5 dx, reach %.2f dx), %d rank(s), %" PetscInt_FMT " repeats; %" PetscInt64_FMT " ghosts, %" PetscInt64_FMT
                          " pairs in the lists (%.1f per particle), mean summed density %.6f\n",
                          n, side, (double)(reach / dx), size, repeat, glob[1], glob[0], (double)glob[0] / n, (double)(s / n)));
  }
  PetscCall(PetscPrintf(comm, "  %-34s %10.4f s\n", "HbsphDomainRebuild (first)", t_first));
  PetscCall(PetscPrintf(comm, "  %-34s %10.4f s    best %10.4f s   %.3e particles/s\n", "HbsphDomainRebuild (no motion)", med[0], best[0], n / med[0]));
  PetscCall(PetscPrintf(comm, "  %-34s %10.3f ms   best %10.3f ms\n", "HbsphHaloUpdate (1 real)", 1e3 * med[1], 1e3 * best[1]));
  PetscCall(PetscPrintf(comm, "  %-34s %10.4f s    best %10.4f s   %.3e particles/s  %.3e pairs/s/core\n", "HbsphNeighboursBuild", med[2], best[2], n / med[2], glob[0] / med[2] / size));
  PetscCall(PetscPrintf(comm, "  %-34s %10.4f s    best %10.4f s   %.3e particles/s  %.3e pairs/s/core\n", "density summation", med[3], best[3], n / med[3], glob[0] / med[3] / size));
  PetscCall(PetscFree(rho_sum));
  PetscCall(PetscFree4(t_reb, t_halo, t_nb, t_rho));
  PetscCall(HbsphNeighboursDestroy(&N));
  PetscCall(HbsphDomainDestroy(&D));
  PetscCall(HbsphParticlesDestroy(&P));
  PetscCall(PetscFinalize());
  return 0;
}
