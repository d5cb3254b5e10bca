/* Partition of the cells over the ranks, weighted by particle count, computed where the cells are: no rank
   gathers the global graph or any array of the global number of cells or ranks.
     sfc, slab: the cells in curve order (Morton, or the slab axis slowest) cut into contiguous pieces of
       equal particle count. The map before (home blocks, or an earlier curve partition) is contiguous
       along the curve in rank order, so a cell's global rank of particle count is this rank's exclusive
       prefix sum (one MPI_Exscan) plus the count before it here: the cell goes to the rank its midpoint
       falls in. A rank's load is then within one cell's count of the mean.
     graph: PETSc's MatPartitioning (PT-Scotch in Debian's PETSc, ParMETIS where PETSc has it; type with
       -partition_mat_partitioning_type) on the distributed cell graph (MATMPIADJ, 3^dim stencil, the
       rows of a rank being its own cells, vertex weights the particle counts).
     metis: the same graph partitioned by serial METIS (METIS_PartGraphKway) on rank 0. The exception to
       the rule above: the graph is gathered on rank 0 for the call (O(cells) there, for the call only),
       so it is for runs whose cell graph fits one process; sfc, slab and graph scale past that.
   The new owners then go to the directory (HbsphCellMapSetOwners) and the particles follow them. */
#include <petscmat.h>
#include <metis.h>
#include <hbsph/domain.h>
#include <hbsph/log_events.h>

/* Particles per own cell (every owned particle is in an own cell: called after a migration). */
static PetscErrorCode CountPerCell(HbsphDomain *D, HbsphParticles *P, PetscInt *w)
{
  PetscFunctionBeginUser;
  PetscCall(PetscArrayzero(w, D->nown));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    const PetscInt k = HbsphCellOwnIndex(D, HbsphDomainCellOf(D, &P->x[i * P->dim]));
    PetscCheck(k >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Owned particle %" PetscInt_FMT " outside the own cells", i);
    w[k]++;
  }
  PetscFunctionReturn(0);
}

/* Is the current map contiguous along the curve, ranks in order? (It is unless it came from a graph
   partition, e.g. a checkpoint of another -partition.) */
static PetscErrorCode CurveContiguous(HbsphDomain *D, const PetscInt *inv, PetscBool *ok)
{
  PetscInt64 first = D->nown ? HbsphCellCurveIndex(D, D->own[inv[0]]) : -1, last = D->nown ? HbsphCellCurveIndex(D, D->own[inv[D->nown - 1]]) : -1, prev = -1;
  PetscInt   bad;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Exscan(&last, &prev, 1, MPIU_INT64, MPI_MAX, D->comm));
  if (D->rank == 0) prev = -1;
  bad = (D->nown && (last - first + 1 != D->nown || first <= prev)) ? 1 : 0;
  /* an empty rank passes on the last index before it */
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPIU_INT, MPI_MAX, D->comm));
  *ok = bad ? PETSC_FALSE : PETSC_TRUE;
  PetscFunctionReturn(0);
}

static PetscErrorCode PartitionCurve(HbsphDomain *D, const PetscInt *w, const PetscInt *inv, PetscMPIInt *newowner)
{
  PetscInt64 loc[2] = {0, D->nown}, before[2] = {0, 0}, W = 0;

  PetscFunctionBeginUser;
  for (PetscInt k = 0; k < D->nown; k++) loc[0] += w[k];
  PetscCallMPI(MPI_Exscan(loc, before, 2, MPIU_INT64, MPI_SUM, D->comm));
  if (D->rank == 0) before[0] = before[1] = 0;
  PetscCallMPI(MPI_Allreduce(&loc[0], &W, 1, MPIU_INT64, MPI_SUM, D->comm));
  for (PetscInt q = 0, cum = 0; q < D->nown; q++) {
    const PetscInt k   = inv[q];
    const double   mid = W > 0 ? ((double)before[0] + cum + 0.5 * w[k]) / (double)W : ((double)before[1] + q + 0.5) / (double)D->ncells;
    newowner[k]        = (PetscMPIInt)PetscMin(D->size - 1, (PetscInt)(mid * D->size));
    cum += w[k];
  }
  PetscFunctionReturn(0);
}

/* METIS_PartGraphKway on rank 0 of the distributed graph (rows: each rank's own cells, numbered vstart + k
   in rank order), gathered there for the call; the parts go back in the same order. Collective. */
static PetscErrorCode PartitionMetis(HbsphDomain *D, PetscInt nv, const PetscInt *ia, const PetscInt *ja, const PetscInt *vw, PetscMPIInt *newowner)
{
  PetscMPIInt  nloc[2] = {(PetscMPIInt)nv, (PetscMPIInt)ia[nv]}, *cnt = NULL, *dsp = NULL, *ecnt = NULL, *edsp = NULL;
  idx_t       *deg = NULL, *adj = NULL, *wgt = NULL, *part = NULL, *xadj = NULL, *mydeg, *myadj, *mywgt, *mypart;
  PetscInt     N = 0, E = 0;

  PetscFunctionBeginUser;
  PetscCheck(ia[nv] < PETSC_MPI_INT_MAX && nv < PETSC_MPI_INT_MAX, PETSC_COMM_SELF, PETSC_ERR_SUP, "-partition metis: this rank's cell graph is too large to gather; use -partition sfc");
  if (D->rank == 0) PetscCall(PetscMalloc4(D->size, &cnt, D->size, &dsp, D->size, &ecnt, D->size, &edsp));
  {
    PetscMPIInt *both = NULL;
    if (D->rank == 0) PetscCall(PetscMalloc1(2 * D->size, &both));
    PetscCallMPI(MPI_Gather(nloc, 2, MPI_INT, both, 2, MPI_INT, 0, D->comm));
    if (D->rank == 0) {
      for (PetscMPIInt r = 0; r < D->size; r++) {
        cnt[r]  = both[2 * r];
        ecnt[r] = both[2 * r + 1];
        dsp[r]  = (PetscMPIInt)N;
        edsp[r] = (PetscMPIInt)E;
        N += cnt[r];
        E += ecnt[r];
        PetscCheck(N < PETSC_MPI_INT_MAX && E < PETSC_MPI_INT_MAX, PETSC_COMM_SELF, PETSC_ERR_SUP, "-partition metis: the cell graph is too large to gather on one rank; use -partition sfc");
      }
      PetscCall(PetscFree(both));
    }
  }
  PetscCall(PetscMalloc4(nv + 1, &mydeg, ia[nv] + 1, &myadj, nv + 1, &mywgt, nv + 1, &mypart));
  for (PetscInt k = 0; k < nv; k++) {
    mydeg[k] = (idx_t)(ia[k + 1] - ia[k]);
    mywgt[k] = (idx_t)(vw[k] + 1); /* + 1: an empty cell still weighs (METIS wants every part non-empty) */
  }
  for (PetscInt q = 0; q < ia[nv]; q++) myadj[q] = (idx_t)ja[q];
  if (D->rank == 0) PetscCall(PetscMalloc5(N + 1, &deg, E + 1, &adj, N + 1, &wgt, N + 1, &part, N + 1, &xadj));
  PetscCallMPI(MPI_Gatherv(mydeg, nloc[0], IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, deg, cnt, dsp, IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, 0, D->comm));
  PetscCallMPI(MPI_Gatherv(mywgt, nloc[0], IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, wgt, cnt, dsp, IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, 0, D->comm));
  PetscCallMPI(MPI_Gatherv(myadj, nloc[1], IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, adj, ecnt, edsp, IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, 0, D->comm));
  if (D->rank == 0) {
    idx_t nvtx = (idx_t)N, ncon = 1, nparts = (idx_t)D->size, objval, options[METIS_NOPTIONS];
    int   ierr;
    xadj[0] = 0;
    for (PetscInt c = 0; c < N; c++) xadj[c + 1] = xadj[c] + deg[c];
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_SEED]      = 7; /* the same partition on every run */
    options[METIS_OPTION_NUMBERING] = 0;
    ierr = METIS_PartGraphKway(&nvtx, &ncon, xadj, adj, wgt, NULL, NULL, &nparts, NULL, NULL, options, &objval, part);
    PetscCheck(ierr == METIS_OK, PETSC_COMM_SELF, PETSC_ERR_LIB, "METIS_PartGraphKway failed with code %d", ierr);
  }
  PetscCallMPI(MPI_Scatterv(part, cnt, dsp, IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, mypart, nloc[0], IDXTYPEWIDTH == 32 ? MPI_INT32_T : MPI_INT64_T, 0, D->comm));
  for (PetscInt k = 0; k < nv; k++) newowner[k] = (PetscMPIInt)mypart[k];
  PetscCall(PetscFree4(mydeg, myadj, mywgt, mypart));
  if (D->rank == 0) {
    PetscCall(PetscFree5(deg, adj, wgt, part, xadj));
    PetscCall(PetscFree4(cnt, dsp, ecnt, edsp));
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode PartitionGraph(HbsphDomain *D, const PetscInt *w, PetscMPIInt *newowner)
{
  PetscInt        vstart = 0, nv = D->nown, N, *ia, *ja, *vw, nrecv, nback, nnz = 0, cap;
  PetscInt       *ringv;
  PetscReal      *rec, *recv, *ans, *back;
  PetscMPIInt    *recvrank;
  Mat             adj;
  MatPartitioning part;
  IS              is;
  const PetscInt *newrank;

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Exscan(&nv, &vstart, 1, MPIU_INT, MPI_SUM, D->comm));
  if (D->rank == 0) vstart = 0;
  PetscCallMPI(MPI_Allreduce(&nv, &N, 1, MPIU_INT, MPI_SUM, D->comm));
  /* the global vertex number of each ring cell, asked of its owner (a neighbour) */
  PetscCall(PetscMalloc2(D->nring + 1, &rec, D->nring + 1, &ringv));
  for (PetscInt k = 0; k < D->nring; k++) rec[k] = (PetscReal)D->ring[k];
  PetscCall(HbsphExchangeSend(D->comm, D->rank, D->nring, D->ring_owner, 1, rec, &nrecv, &recv, &recvrank));
  PetscCall(PetscMalloc1(2 * nrecv + 1, &ans));
  for (PetscInt q = 0; q < nrecv; q++) {
    const PetscInt k = HbsphCellOwnIndex(D, (PetscInt)recv[q]);
    PetscCheck(k >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Vertex number asked of a rank that does not own the cell");
    ans[2 * q]     = recv[q];
    ans[2 * q + 1] = (PetscReal)(vstart + k);
  }
  PetscCall(HbsphExchangeSend(D->comm, D->rank, nrecv, recvrank, 2, ans, &nback, &back, NULL));
  for (PetscInt q = 0; q < nback; q++) {
    PetscInt k;
    PetscCall(PetscFindInt((PetscInt)back[2 * q], D->nring, D->ring, &k));
    PetscCheck(k >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Vertex number of a cell not asked");
    ringv[k] = (PetscInt)back[2 * q + 1];
  }
  PetscCall(PetscFree(back));
  PetscCall(PetscFree(ans));
  PetscCall(PetscFree(recv));
  PetscCall(PetscFree(recvrank));

  /* the adjacency: rows are the own cells, columns the 3^dim - 1 neighbours (periodic wrap), no diagonal */
  cap = 8 * (nv + 1);
  PetscCall(PetscMalloc1(nv + 1, &ia));
  PetscCall(PetscMalloc1(cap, &ja));
  PetscCall(PetscMalloc1(nv + 1, &vw));
  ia[0] = 0;
  for (PetscInt k = 0; k < nv; k++) {
    PetscInt nb[27], wr[27][HBSPH_MAX_DIM], n = HbsphCellNeighbours(D, D->own[k], nb, wr), m = 0;
    if (nnz + n > cap) {
      cap = 2 * (nnz + n);
      PetscCall(PetscRealloc(cap * sizeof(PetscInt), &ja));
    }
    for (PetscInt q = 0; q < n; q++) {
      PetscInt v, o = HbsphCellOwnIndex(D, nb[q]);
      if (o == k) continue;
      if (o >= 0) v = vstart + o;
      else {
        PetscCall(PetscFindInt(nb[q], D->nring, D->ring, &o));
        v = ringv[o];
      }
      ja[nnz + m++] = v;
    }
    PetscCall(PetscSortRemoveDupsInt(&m, &ja[nnz]));
    nnz += m;
    ia[k + 1] = nnz;
    vw[k]     = w[k];
  }
  PetscCall(PetscFree2(rec, ringv));
  if (D->ptype == HBSPH_PARTITION_METIS) {
    PetscCall(PartitionMetis(D, nv, ia, ja, vw, newowner));
    PetscCall(PetscFree(ia));
    PetscCall(PetscFree(ja));
    PetscCall(PetscFree(vw));
    PetscFunctionReturn(0);
  }
  PetscCall(MatCreateMPIAdj(D->comm, nv, N, ia, ja, NULL, &adj));
  PetscCall(MatPartitioningCreate(D->comm, &part));
  PetscCall(PetscObjectSetOptionsPrefix((PetscObject)part, "partition_"));
  PetscCall(MatPartitioningSetAdjacency(part, adj));
  PetscCall(MatPartitioningSetNParts(part, D->size));
  PetscCall(MatPartitioningSetVertexWeights(part, vw)); /* takes vw */
#if defined(PETSC_HAVE_PTSCOTCH)
  PetscCall(MatPartitioningSetType(part, MATPARTITIONINGPTSCOTCH));
#elif defined(PETSC_HAVE_PARMETIS)
  PetscCall(MatPartitioningSetType(part, MATPARTITIONINGPARMETIS));
#else
  SETERRQ(D->comm, PETSC_ERR_SUP, "-partition graph needs PETSc with PT-Scotch or ParMETIS: use -partition sfc or slab");
#endif
  PetscCall(MatPartitioningSetFromOptions(part));
  PetscCall(MatPartitioningApply(part, &is));
  PetscCall(ISGetIndices(is, &newrank));
  for (PetscInt k = 0; k < nv; k++) newowner[k] = (PetscMPIInt)newrank[k];
  PetscCall(ISRestoreIndices(is, &newrank));
  PetscCall(ISDestroy(&is));
  PetscCall(MatPartitioningDestroy(&part));
  PetscCall(MatDestroy(&adj));
  PetscFunctionReturn(0);
}

/* A new partition from the particles' current cells (called after a migration), then the particles
   moved to it. */
PetscErrorCode HbsphDomainPartition(HbsphDomain *D, HbsphParticles *P)
{
  PetscInt    *w, *curve, *inv;
  PetscMPIInt *newowner;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_PARTITION, 0, 0, 0, 0));
  D->n_partitions++;
  if (D->size == 1) {
    PetscCall(PetscLogEventEnd(HBSPH_EVENT_PARTITION, 0, 0, 0, 0));
    PetscFunctionReturn(0);
  }
  if (D->ptype != HBSPH_PARTITION_GRAPH && D->ptype != HBSPH_PARTITION_METIS) {
    PetscBool ok;
    PetscCall(PetscMalloc2(D->nown + 1, &curve, D->nown + 1, &inv));
    for (PetscInt k = 0; k < D->nown; k++) inv[D->own_curve[k]] = k;
    PetscCall(CurveContiguous(D, inv, &ok));
    PetscCall(PetscFree2(curve, inv));
    if (!ok) { /* start from the home blocks, which are */
      PetscCall(HbsphCellMapSetHome(D));
      PetscCall(HbsphDomainMigrate(D, P));
    }
  }
  PetscCall(PetscMalloc3(D->nown + 1, &w, D->nown + 1, &newowner, D->nown + 1, &inv));
  PetscCall(CountPerCell(D, P, w));
  if (D->ptype == HBSPH_PARTITION_GRAPH || D->ptype == HBSPH_PARTITION_METIS) PetscCall(PartitionGraph(D, w, newowner));
  else {
    for (PetscInt k = 0; k < D->nown; k++) inv[D->own_curve[k]] = k;
    PetscCall(PartitionCurve(D, w, inv, newowner));
  }
  PetscCall(HbsphCellMapSetOwners(D, newowner));
  PetscCall(PetscFree3(w, newowner, inv));
  PetscCall(HbsphDomainMigrate(D, P));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_PARTITION, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
