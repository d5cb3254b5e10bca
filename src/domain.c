/* Background cell grid, partition of cells to ranks (space-filling curve, slab or a parallel graph
   partitioner), migration, the order of owned particles, and rebuilds. The cell -> rank map itself is
   distributed (src/cellmap.c): this module never holds data of the global number of cells or ranks, and
   every collective here reduces O(1) numbers. */
#include <petscmat.h>
#include <hbsph/domain.h>
#include <hbsph/log_events.h>

const char *const HbsphPartitionTypes[] = {"sfc", "slab", "graph", "metis", "HbsphPartitionType", "HBSPH_PARTITION_", NULL};

PetscErrorCode HbsphDomainCreate(MPI_Comm comm, PetscInt dim, const PetscReal lo[], const PetscReal hi[], const PetscBool periodic[], PetscReal reach, HbsphDomain **D)
{
  HbsphDomain *d;
  PetscInt64   ncells = 1;
  PetscBool    twosided_set;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&d));
  d->comm = comm;
  PetscCallMPI(MPI_Comm_rank(comm, &d->rank));
  PetscCallMPI(MPI_Comm_size(comm, &d->size));
  d->dim   = dim;
  d->reach = reach;
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    d->lo[k]       = k < dim ? lo[k] : 0.0;
    d->hi[k]       = k < dim ? hi[k] : 1.0;
    d->periodic[k] = k < dim ? periodic[k] : PETSC_FALSE;
    d->len[k]      = d->hi[k] - d->lo[k];
    PetscCheck(d->len[k] > 0.0, comm, PETSC_ERR_USER_INPUT, "Domain extent along axis %" PetscInt_FMT " must be positive", k);
    /* The halo makes the +-1 periodic images only: a shorter period would need more (and lose pairs). */
    PetscCheck(k >= dim || !d->periodic[k] || d->len[k] >= reach, comm, PETSC_ERR_USER_INPUT, "Periodic extent %g along axis %" PetscInt_FMT " is shorter than the interaction reach %g (kernel support + skin): make the box longer (e.g. -lx)", (double)d->len[k], k, (double)reach);
    d->ncell[k] = k < dim ? PetscMax(1, (PetscInt)PetscFloorReal(d->len[k] / reach)) : 1;
    d->cell[k]  = d->len[k] / d->ncell[k];
    ncells *= d->ncell[k];
  }
  PetscCheck(ncells <= PETSC_MAX_INT / 2, comm, PETSC_ERR_SUP, "The cell grid has %" PetscInt64_FMT " cells, more than 32-bit PetscInt indices allow: build PETSc with --with-64-bit-indices", ncells);
  d->ncells = (PetscInt)ncells;
  PetscCall(HbsphCellMapCreate(d));
  d->ptype         = HBSPH_PARTITION_SFC;
  d->imbalance_tol = 1.2;
  /* PETSc's rendezvous defaults to an Allreduce of the communicator's size below 1024 ranks; the NBX
     algorithm (MPI_Ibarrier) keeps every exchange's memory and traffic to the ranks that talk. */
  PetscCall(PetscOptionsHasName(NULL, NULL, "-build_twosided", &twosided_set));
  if (!twosided_set) PetscCall(PetscCommBuildTwoSidedSetType(comm, PETSC_BUILDTWOSIDED_IBARRIER));
  *D = d;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainSetFromOptions(HbsphDomain *D)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(D->comm, NULL, "Domain decomposition", "hbsph");
  D->ptype = HBSPH_PARTITION_SFC;
  PetscCall(PetscOptionsEnum("-partition", "How cells are assigned to ranks: Morton-curve segments (sfc), slabs along the longest axis (slab), a parallel graph partitioner (graph: PETSc's MatPartitioning, -partition_mat_partitioning_type), or serial METIS on rank 0 (metis: the cell graph gathered there; for graphs that fit one process)", "HbsphDomainPartition", HbsphPartitionTypes, (PetscEnum)D->ptype, (PetscEnum *)&D->ptype, NULL));
  D->imbalance_tol = 1.2;
  PetscCall(PetscOptionsReal("-partition_imbalance", "Repartition when (max owned particles)/(mean) exceeds this (>= 1)", "HbsphDomainRebuild", D->imbalance_tol, &D->imbalance_tol, NULL));
  PetscCheck(D->imbalance_tol >= 1.0, D->comm, PETSC_ERR_USER_INPUT, "-partition_imbalance %g is out of range: allowed >= 1", (double)D->imbalance_tol);
  PetscOptionsEnd();
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainDestroy(HbsphDomain **D)
{
  PetscFunctionBeginUser;
  if (!*D) PetscFunctionReturn(0);
  PetscCall(PetscSFDestroy(&(*D)->halo));
  for (PetscInt b = 0; b < 16; b++)
    if ((*D)->unit[b]) PetscCallMPI(MPI_Type_free(&(*D)->unit[b]));
  PetscCall(HbsphCellMapDestroy(*D));
  PetscCall(PetscFree(*D));
  PetscFunctionReturn(0);
}

static inline void CellCoords(const HbsphDomain *D, const PetscReal *x, PetscInt c[])
{
  for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) {
    if (k >= D->dim) {
      c[k] = 0;
      continue;
    }
    PetscInt i = (PetscInt)PetscFloorReal((x[k] - D->lo[k]) / D->cell[k]);
    if (D->periodic[k]) {
      i %= D->ncell[k];
      if (i < 0) i += D->ncell[k];
    } else i = PetscMin(PetscMax(i, 0), D->ncell[k] - 1); /* scenes place walls inside the box; strays go to the edge cell */
    c[k] = i;
  }
}

PetscInt HbsphDomainCellOf(const HbsphDomain *D, const PetscReal *x)
{
  PetscInt c[HBSPH_MAX_DIM];
  CellCoords(D, x, c);
  return c[0] + D->ncell[0] * (c[1] + D->ncell[1] * c[2]);
}

/* (max owned) / (mean owned) over ranks; called after a migration, when every particle sits on the owner
   of its cell. Two numbers reduced. */
PetscErrorCode HbsphDomainImbalance(HbsphDomain *D, HbsphParticles *P, PetscReal *imbalance)
{
  PetscInt64 n = P->n_owned, nmax, nsum;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Allreduce(&n, &nmax, 1, MPIU_INT64, MPI_MAX, D->comm));
  PetscCallMPI(MPI_Allreduce(&n, &nsum, 1, MPIU_INT64, MPI_SUM, D->comm));
  *imbalance = nsum > 0 ? (PetscReal)nmax * D->size / (PetscReal)nsum : 1.0;
  PetscFunctionReturn(0);
}

/* Send every owned particle to the owner of its cell: known for own and ring cells (a particle moves less
   than a cell between rebuilds), asked of the cells' homes otherwise. Requires no ghosts. */
PetscErrorCode HbsphDomainMigrate(HbsphDomain *D, HbsphParticles *P)
{
  PetscInt     rec, *cell, nto = 0, nsend = 0, nkeep = 0, nrecv, nunknown = 0, *tocounts, *order;
  PetscMPIInt *dest, *toranks, any;
  PetscReal   *sendbuf, *recvbuf;

  PetscFunctionBeginUser;
  PetscCheck(P->n_ghost == 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "Migrate requires no ghosts");
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_MIGRATE, 0, 0, 0, 0));
  PetscCall(HbsphParticlesRecordSize(P, &rec));
  PetscCall(PetscMalloc2(P->n_owned + 1, &dest, P->n_owned + 1, &cell));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    cell[i] = HbsphDomainCellOf(D, &P->x[i * P->dim]);
    dest[i] = HbsphCellKnownOwner(D, cell[i]);
    if (dest[i] < 0) nunknown++;
  }
  any = nunknown ? 1 : 0;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPI_INT, MPI_MAX, D->comm));
  if (any) PetscCall(HbsphCellMapLookup(D, P->n_owned, cell, dest));
  PetscCall(HbsphExchangePlan(P->n_owned, dest, D->rank, &nto, &toranks, &tocounts, &order));
  for (PetscInt r = 0; r < nto; r++) nsend += tocounts[r];
  PetscCall(PetscMalloc1(nsend * rec + 1, &sendbuf));
  for (PetscInt k = 0; k < nsend; k++) PetscCall(HbsphParticlesPack(P, order[k], &sendbuf[k * rec]));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    if (dest[i] != D->rank) continue;
    if (nkeep != i) { /* compact kept particles in place */
      PetscReal tmp[HBSPH_PARTICLE_MAX_RECORD];
      PetscCall(HbsphParticlesPack(P, i, tmp));
      PetscCall(HbsphParticlesUnpack(P, nkeep, tmp));
    }
    nkeep++;
  }
  PetscCall(HbsphExchangeRecords(D->comm, rec, nto, toranks, tocounts, sendbuf, &nrecv, &recvbuf, NULL));
  P->n_owned = nkeep;
  PetscCall(HbsphParticlesReserve(P, nkeep + nrecv));
  for (PetscInt k = 0; k < nrecv; k++) PetscCall(HbsphParticlesUnpack(P, nkeep + k, &recvbuf[k * rec]));
  P->n_owned = nkeep + nrecv;
  PetscCall(PetscFree(recvbuf));
  PetscCall(PetscFree(sendbuf));
  PetscCall(PetscFree3(toranks, tocounts, order));
  PetscCall(PetscFree2(dest, cell));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_MIGRATE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* Order owned particles fluid first, then by the position of their cell along the curve (cells that are
   near in space are near in memory, for the neighbour search and the pair loops; and a layout that does
   not depend on arrival order). Stable counting sort on key = kind * nown + curve position; also counts
   the particles per own cell (the partition's weights). */
static PetscErrorCode SortOwned(HbsphDomain *D, HbsphParticles *P)
{
  PetscInt   rec, nkeys = 2 * D->nown, *start, *key;
  PetscReal *buf;

  PetscFunctionBeginUser;
  PetscCall(HbsphParticlesRecordSize(P, &rec));
  PetscCall(PetscCalloc1(nkeys + 1, &start));
  PetscCall(PetscMalloc1(P->n_owned + 1, &key));
  PetscCall(PetscMalloc1(P->n_owned * rec + 1, &buf));
  PetscCall(PetscArrayzero(D->own_count, D->nown));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    const PetscInt k = HbsphCellOwnIndex(D, HbsphDomainCellOf(D, &P->x[i * P->dim]));
    PetscCheck(k >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Owned particle %" PetscInt_FMT " is not in a cell of this rank after migration", i);
    D->own_count[k]++;
    key[i] = (HbsphIsFluid(P, i) ? 0 : D->nown) + D->own_curve[k];
    start[key[i] + 1]++;
  }
  for (PetscInt k = 0; k < nkeys; k++) start[k + 1] += start[k];
  for (PetscInt i = 0; i < P->n_owned; i++) PetscCall(HbsphParticlesPack(P, i, &buf[(start[key[i]]++) * rec]));
  for (PetscInt i = 0; i < P->n_owned; i++) PetscCall(HbsphParticlesUnpack(P, i, &buf[i * rec]));
  PetscCall(PetscFree(buf));
  PetscCall(PetscFree(key));
  PetscCall(PetscFree(start));
  PetscCall(HbsphParticlesCountFluid(P));
  PetscFunctionReturn(0);
}

/* Wrap periodic coordinates, migrate, repartition if needed (then migrate again), sort, rebuild the halo. */
PetscErrorCode HbsphDomainRebuild(HbsphDomain *D, HbsphParticles *P)
{
  const PetscInt d = P->dim;

  PetscFunctionBeginUser;
  P->n_ghost = 0;
  for (PetscInt i = 0; i < P->n_owned; i++)
    for (PetscInt k = 0; k < d; k++)
      if (D->periodic[k]) {
        PetscReal *x = &P->x[i * d + k];
        while (*x < D->lo[k]) *x += D->len[k];
        while (*x >= D->hi[k]) *x -= D->len[k];
      }
  if (!D->partitioned) {
    if (!D->dir_cell) PetscCall(HbsphCellMapSetHome(D)); /* else the map came from a checkpoint */
    PetscCall(HbsphDomainMigrate(D, P));
    PetscCall(HbsphDomainPartition(D, P));
    PetscCall(HbsphDomainImbalance(D, P, &D->partition_imbalance));
    D->partitioned = PETSC_TRUE;
  } else {
    PetscCall(HbsphDomainMigrate(D, P));
    if (D->size > 1) {
      PetscCall(HbsphDomainImbalance(D, P, &D->last_imbalance));
      /* Repartition past the tolerance, unless the last partition could do no better (a tolerance tighter
         than the cell granularity allows would otherwise repartition at every rebuild). */
      if (D->last_imbalance > D->imbalance_tol && D->last_imbalance > 1.02 * D->partition_imbalance) {
        PetscCall(HbsphDomainPartition(D, P));
        PetscCall(HbsphDomainImbalance(D, P, &D->partition_imbalance));
      }
    }
  }
  PetscCall(SortOwned(D, P));
  PetscCall(HbsphDomainBuildHalo(D, P));
  PetscCall(PetscArraycpy(P->xref, P->x, P->n_owned * d));
  D->n_rebuilds++;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainView(HbsphDomain *D, HbsphParticles *P, PetscViewer viewer)
{
  PetscInt64 loc[5] = {P->n_ghost, D->n_halo_remote, 0, 0, 0}, sum[2], mx[3];
  PetscReal  imb;

  PetscFunctionBeginUser;
  PetscCall(HbsphDomainImbalance(D, P, &imb));
  PetscCall(HbsphDomainMapBytes(D, &loc[2]));
  loc[3] = D->nnbr;
  loc[4] = D->nown + D->nring;
  PetscCallMPI(MPI_Allreduce(loc, sum, 2, MPIU_INT64, MPI_SUM, D->comm));
  PetscCallMPI(MPI_Allreduce(&loc[2], mx, 3, MPIU_INT64, MPI_MAX, D->comm));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Decomposition: %d rank(s), %s partition of %" PetscInt_FMT " cells (%" PetscInt_FMT " x %" PetscInt_FMT " x %" PetscInt_FMT ", width >= %g), imbalance %.3f\n", D->size, HbsphPartitionTypes[D->ptype], D->ncells, D->ncell[0], D->ncell[1], D->ncell[2], (double)D->reach, (double)imb));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Cell map per rank (max): %" PetscInt64_FMT " own + ring cells, %" PetscInt64_FMT " neighbour rank(s), %" PetscInt64_FMT " bytes\n", mx[2], mx[1], mx[0]));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Halo: %" PetscInt64_FMT " ghosts, %" PetscInt64_FMT " from other ranks%s\n", sum[0], sum[1], sum[1] ? "" : " (no MPI traffic)"));
  PetscFunctionReturn(0);
}
