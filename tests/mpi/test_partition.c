/* Partition balance and the repartition trigger on a non-uniform load: 80% of the particles in the
   corner [0, 1/2)^2 (25% of the unit box), 20% spread over the rest.

   - METIS: after the first rebuild, max/mean owned count <= 1.1. Why 1.1: METIS_PartGraphKway's
     default load-imbalance factor is ubvec = 1.03 (ufactor 30) on the vertex weights, which are the
     cells' particle counts; cells hold ~10 particles on average (at most a few tens in the corner),
     against thousands per part, so cell granularity adds well under 1% to the 3%.
   - slab: contiguous columns along x balanced by particle count, a column going to the rank its
     cumulative midpoint falls in; each internal cut is then within half a column of the ideal, so a
     rank's load is within max_column (max_column / 2 on 2 ranks) of the mean:
     imbalance <= 1 + c * max_column / mean with c = 1/2 on 2 ranks, 1 otherwise (checked, with the
     bound printed), and <= 1.1 here.
   - trigger (2+ ranks): move every particle (a reflection chosen so that, under the current map, the
     load would be imbalanced beyond D->imbalance_tol), rebuild, and check that D->n_partitions grew
     by one and the imbalance after the rebuild is back under the tolerance.
   - rank independence: after each rebuild the density summation of every owned particle equals the
     O(N^2) brute force over the global set (which is what the 1-rank run computes), to 1e-12.
   - -partition / -partition_imbalance are read by HbsphDomainSetFromOptions. */
#include <hbsph/hbsph.h>
#include "mpi_check.h"

#define NPART 8000
#define NCELL 28 /* cells per axis: ~10 particles per cell on average */
#define TOL 1e-12

static PetscMPIInt rank_g, size_g;

/* max/mean owned count if every particle were on the owner of its cell under the current map. */
static PetscErrorCode PredictedImbalance(HbsphDomain *D, HbsphParticles *P, PetscReal *imb)
{
  PetscInt64 *loc, *glob, mx = 0, tot = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc2(D->size, &loc, D->size, &glob));
  for (PetscInt i = 0; i < P->n_owned; i++) loc[D->owner[HbsphDomainCellOf(D, &P->x[i * P->dim])]]++;
  PetscCallMPI(MPI_Allreduce(loc, glob, D->size, MPIU_INT64, MPI_SUM, D->comm));
  for (PetscMPIInt r = 0; r < D->size; r++) {
    mx = PetscMax(mx, glob[r]);
    tot += glob[r];
  }
  *imb = tot ? (PetscReal)mx * D->size / (PetscReal)tot : 1.0;
  PetscCall(PetscFree2(loc, glob));
  PetscFunctionReturn(0);
}

/* Density summation through the neighbour lists against the brute force; returns the max rel. error. */
static PetscErrorCode CheckDensity(HbsphDomain *D, HbsphParticles *P, const HbsphKernel *kern, PetscInt n, const PetscReal *xg, const PetscReal *mass, const PetscReal *rho, const char *what, PetscReal *err)
{
  HbsphNeighbours *N;
  PetscReal e = 0.0;

  PetscFunctionBeginUser;
  PetscCall(HbsphNeighboursCreate(D->reach, &N));
  PetscCall(HbsphNeighboursBuild(N, P));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    const PetscInt g = (PetscInt)P->gid[i];
    PetscReal r      = P->mass[i] * HbsphKernelW(kern, 0.0);
    MpiCheckSums s;
    for (PetscInt q = N->offset[i]; q < N->offset[i + 1]; q++) {
      const PetscInt j = N->idx[q];
      PetscReal r2     = 0.0;
      for (PetscInt k = 0; k < P->dim; k++) r2 += (P->x[i * P->dim + k] - P->x[j * P->dim + k]) * (P->x[i * P->dim + k] - P->x[j * P->dim + k]);
      r += P->mass[j] * HbsphKernelW(kern, PetscSqrtReal(r2));
    }
    MpiCheckBruteForce(P->dim, D->len, D->periodic, kern, D->reach, n, xg, mass, rho, g, &P->x[i * P->dim], &s, NULL, 0);
    const PetscReal ei = PetscAbsReal(r - s.rho) / PetscAbsReal(s.rho);
    e                  = PetscMax(e, ei);
    MPI_CHECK(ei <= TOL, rank_g, "%s: density of gid %" PetscInt_FMT ": %.17g, brute force %.17g", what, g, (double)r, (double)s.rho);
  }
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &e, 1, MPIU_REAL, MPI_MAX, D->comm));
  *err = PetscMax(*err, e);
  PetscCall(HbsphNeighboursDestroy(&N));
  PetscFunctionReturn(0);
}

/* The largest particle count of a column of cells along x (the slab axis here) and of one cell. */
static PetscErrorCode MaxColumnAndCell(HbsphDomain *D, PetscInt n, const PetscReal *xg, PetscInt *maxcol, PetscInt *maxcell)
{
  PetscInt *col, *cell;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc2(D->ncell[0], &col, D->ncells, &cell));
  for (PetscInt g = 0; g < n; g++) {
    const PetscInt c = HbsphDomainCellOf(D, &xg[g * D->dim]);
    cell[c]++;
    col[c % D->ncell[0]]++;
  }
  *maxcol = *maxcell = 0;
  for (PetscInt i = 0; i < D->ncell[0]; i++) *maxcol = PetscMax(*maxcol, col[i]);
  for (PetscInt c = 0; c < D->ncells; c++) *maxcell = PetscMax(*maxcell, cell[c]);
  PetscCall(PetscFree2(col, cell));
  PetscFunctionReturn(0);
}

/* Move t of the unit box, an involution: 0 x -> 1-x, 1 y -> 1-y, 2 both, 3 (x, y) -> (y, x). Owned particles
   and the reference set undergo the same operations, so they stay bitwise equal. (1 - x may be 1 = hi,
   which the closed box's cell map clamps into the edge cells.) */
static void Move(PetscInt t, PetscInt n, PetscReal *x)
{
  for (PetscInt i = 0; i < n; i++) {
    PetscReal *y = &x[2 * i], y0 = y[0], y1 = y[1];
    if (t == 0 || t == 2) y0 = 1.0 - y[0];
    if (t == 1 || t == 2) y1 = 1.0 - y[1];
    if (t == 3) {
      y0 = y[1];
      y1 = y[0];
    }
    y[0] = y0;
    y[1] = y1;
  }
}

static PetscErrorCode RunPartition(MPI_Comm comm, HbsphPartitionType ptype, PetscReal *err_rho)
{
  const PetscInt dim = 2, n = NPART;
  const PetscReal lo[2] = {0, 0}, hi[2] = {1, 1}, reach = 1.0 / NCELL;
  const PetscBool periodic[2] = {PETSC_FALSE, PETSC_FALSE};
  const HbsphKernel kern      = HbsphKernelCreate(dim, 0.5 * reach);
  PetscReal *xg, *mass, *rho, imb, bound, limit;
  PetscInt maxcol = 0, maxcell = 0;
  HbsphParticles *P;
  HbsphDomain *D;
  char what[64];

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc3(n * dim, &xg, n, &mass, n, &rho));
  for (PetscInt g = 0; g < n; g++) {
    if (g < (4 * n) / 5) { /* the dense corner */
      for (PetscInt k = 0; k < dim; k++) xg[g * dim + k] = 0.5 * MpiCheckUniform(7, (uint64_t)g, (uint64_t)k);
    } else { /* the rest of the box, by rejection */
      for (uint64_t t = 0;; t++) {
        for (PetscInt k = 0; k < dim; k++) xg[g * dim + k] = MpiCheckUniform(8 + t, (uint64_t)g, (uint64_t)k);
        if (xg[g * dim] >= 0.5 || xg[g * dim + 1] >= 0.5) break;
      }
    }
    mass[g] = (1.0 + 0.1 * MpiCheckUniform(9, (uint64_t)g, 0)) / n;
    rho[g]  = 1.0;
  }
  PetscCall(HbsphParticlesCreate(dim, &P));
  for (PetscInt g = 0; g < n; g++)
    if (g % size_g == rank_g) PetscCall(HbsphParticlesAppend(P, &xg[g * dim], NULL, rho[g], mass[g], g, HBSPH_KIND_FLUID));
  PetscCall(HbsphDomainCreate(comm, dim, lo, hi, periodic, reach, &D));
  D->ptype = ptype;
  PetscCall(HbsphDomainRebuild(D, P));
  PetscCall(HbsphDomainImbalance(D, P, &imb));
  PetscCall(MaxColumnAndCell(D, n, xg, &maxcol, &maxcell));
  if (ptype == HBSPH_PARTITION_METIS) {
    bound = 1.1;
    limit = 1.1;
  } else {
    bound = 1.0 + (size_g == 2 ? 0.5 : 1.0) * maxcol / ((PetscReal)n / size_g);
    limit = 1.1;
  }
  if (size_g == 1) bound = limit = 1.0;
  PetscCall(PetscPrintf(comm,
                        "%-5s: %" PetscInt_FMT " particles, 80%% in 25%% of the box, %" PetscInt_FMT "x%" PetscInt_FMT " cells (mean %.1f, max %" PetscInt_FMT " per cell; max column %" PetscInt_FMT "), imbalance %.4f (bound %.4f, limit %.2f)\n",
                        HbsphPartitionTypes[ptype], n, D->ncell[0], D->ncell[1], (double)n / D->ncells, maxcell, maxcol, (double)imb, (double)bound, (double)limit));
  MPI_CHECK(imb <= bound + 1e-12 && imb <= limit + 1e-12, rank_g, "%s partition: imbalance %.4f exceeds bound %.4f / limit %.2f", HbsphPartitionTypes[ptype], (double)imb, (double)bound, (double)limit);
  MPI_CHECK(D->n_partitions == 1, rank_g, "%" PetscInt_FMT " partitions after the first rebuild", D->n_partitions);
  PetscCall(PetscSNPrintf(what, sizeof(what), "%s initial", HbsphPartitionTypes[ptype]));
  PetscCall(CheckDensity(D, P, &kern, n, xg, mass, rho, what, err_rho));

  /* the trigger: the first reflection that would unbalance the current map beyond the tolerance */
  {
    const char *const names[] = {"x -> 1-x", "y -> 1-y", "(x, y) -> (1-x, 1-y)", "(x, y) -> (y, x)"};
    PetscReal pred            = 1.0, imb_after;
    PetscInt t, nparts_before = D->n_partitions;
    for (t = 0; t < 4; t++) {
      Move(t, P->n_owned, P->x);
      Move(t, n, xg);
      PetscCall(PredictedImbalance(D, P, &pred));
      if (size_g == 1 || pred > D->imbalance_tol + 0.05) break;
      Move(t, P->n_owned, P->x); /* undo: every move is an involution */
      Move(t, n, xg);
    }
    MPI_CHECK(t < 4, rank_g, "%s: no move unbalances the map (test set-up)", HbsphPartitionTypes[ptype]);
    PetscCall(HbsphDomainRebuild(D, P));
    PetscCall(HbsphDomainImbalance(D, P, &imb_after));
    PetscCall(PetscPrintf(comm, "%-5s: moved %s: imbalance under the old map would be %.4f (tol %.2f); after rebuild %" PetscInt_FMT " -> %" PetscInt_FMT " partitions, imbalance %.4f\n", HbsphPartitionTypes[ptype], names[PetscMin(t, 3)],
                          (double)pred, (double)D->imbalance_tol, nparts_before, D->n_partitions, (double)imb_after));
    if (size_g > 1) {
      MPI_CHECK(D->n_partitions == nparts_before + 1, rank_g, "%s: the rebuild after the move did not repartition (%" PetscInt_FMT " -> %" PetscInt_FMT " partitions) although the load under the old map was %.4f > tol %.2f",
                HbsphPartitionTypes[ptype], nparts_before, D->n_partitions, (double)pred, (double)D->imbalance_tol);
      MPI_CHECK(imb_after <= D->imbalance_tol && imb_after <= limit + 1e-12, rank_g, "%s: imbalance %.4f after the triggered repartition (tol %.2f, limit %.2f)", HbsphPartitionTypes[ptype], (double)imb_after, (double)D->imbalance_tol, (double)limit);
    } else
      MPI_CHECK(D->n_partitions == 1 && imb_after == 1.0, rank_g, "1 rank: %" PetscInt_FMT " partitions, imbalance %g", D->n_partitions, (double)imb_after);
    PetscCall(PetscSNPrintf(what, sizeof(what), "%s after the move", HbsphPartitionTypes[ptype]));
    PetscCall(CheckDensity(D, P, &kern, n, xg, mass, rho, what, err_rho));
    /* a second rebuild without motion must not repartition again */
    PetscCall(HbsphDomainRebuild(D, P));
    MPI_CHECK(D->n_partitions == nparts_before + (size_g > 1 ? 1 : 0), rank_g, "%s: a rebuild without motion repartitioned (%" PetscInt_FMT " partitions)", HbsphPartitionTypes[ptype], D->n_partitions);
  }
  PetscCall(HbsphDomainDestroy(&D));
  PetscCall(HbsphParticlesDestroy(&P));
  PetscCall(PetscFree3(xg, mass, rho));
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  MPI_Comm comm;
  PetscReal err_rho = 0.0;
  int failures;
  HbsphDomain *D;
  const PetscReal lo[2] = {0, 0}, hi[2] = {1, 1};
  const PetscBool periodic[2] = {PETSC_TRUE, PETSC_FALSE};

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  comm = PETSC_COMM_WORLD;
  PetscCallMPI(MPI_Comm_rank(comm, &rank_g));
  PetscCallMPI(MPI_Comm_size(comm, &size_g));
  PetscCall(HbsphLogEventsRegister());

  PetscCall(RunPartition(comm, HBSPH_PARTITION_METIS, &err_rho));
  PetscCall(RunPartition(comm, HBSPH_PARTITION_SLAB, &err_rho));

  /* options */
  PetscCall(HbsphDomainCreate(comm, 2, lo, hi, periodic, 0.1, &D));
  PetscCall(PetscOptionsSetValue(NULL, "-partition", "slab"));
  PetscCall(PetscOptionsSetValue(NULL, "-partition_imbalance", "1.35"));
  PetscCall(HbsphDomainSetFromOptions(D));
  MPI_CHECK(D->ptype == HBSPH_PARTITION_SLAB && D->imbalance_tol == 1.35, rank_g, "-partition slab -partition_imbalance 1.35 read as %s, %g", HbsphPartitionTypes[D->ptype], (double)D->imbalance_tol);
  PetscCall(PetscOptionsClearValue(NULL, "-partition"));
  PetscCall(PetscOptionsClearValue(NULL, "-partition_imbalance"));
  PetscCall(HbsphDomainDestroy(&D));

  PetscCall(MpiCheckGlobalFailures(comm, &failures));
  PetscCall(PetscPrintf(comm, "Partition on %d rank(s): density summation vs brute force after every rebuild: max rel. error %.3e (tol %.0e); %d failed checks: %s\n", size_g, (double)err_rho, TOL, failures, failures ? "FAIL" : "PASS"));
  PetscCall(PetscFinalize());
  return failures ? 1 : 0;
}
