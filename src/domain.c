/* Background cell grid, partition of cells to ranks (slab or METIS), migration, and rebuilds. */
#include <metis.h>
#include <hbsph/domain.h>
#include <hbsph/log_events.h>

const char *const HbsphPartitionTypes[] = {"slab", "metis", "HbsphPartitionType", "HBSPH_PARTITION_", NULL};

PetscErrorCode HbsphDomainCreate(MPI_Comm comm, PetscInt dim, const PetscReal lo[], const PetscReal hi[], const PetscBool periodic[], PetscReal reach, HbsphDomain **D)
{
  HbsphDomain *d;

  PetscFunctionBeginUser;
  PetscCall(PetscNew(&d));
  d->comm = comm;
  PetscCallMPI(MPI_Comm_rank(comm, &d->rank));
  PetscCallMPI(MPI_Comm_size(comm, &d->size));
  d->dim    = dim;
  d->reach  = reach;
  d->ncells = 1;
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
    d->ncells *= d->ncell[k];
  }
  PetscCall(PetscCalloc1(d->ncells, &d->owner));
  d->ptype         = HBSPH_PARTITION_METIS;
  d->imbalance_tol = 1.2;
  *D               = d;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainSetFromOptions(HbsphDomain *D)
{
  PetscFunctionBeginUser;
  PetscOptionsBegin(D->comm, NULL, "Domain decomposition", "hbsph");
  D->ptype = HBSPH_PARTITION_METIS;
  PetscCall(PetscOptionsEnum("-partition", "How cells are assigned to ranks", "HbsphDomainPartition", HbsphPartitionTypes, (PetscEnum)D->ptype, (PetscEnum *)&D->ptype, NULL));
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
  PetscCall(PetscFree((*D)->owner));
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

/* Contiguous slabs along the axis with the most cells, balanced by particle count. */
static PetscErrorCode PartitionSlab(HbsphDomain *D, const PetscInt64 *count)
{
  PetscInt    axis = 0, nc;
  PetscInt64 *col, total = 0, cum = 0;

  PetscFunctionBeginUser;
  for (PetscInt k = 1; k < D->dim; k++)
    if (D->ncell[k] > D->ncell[axis]) axis = k;
  nc = D->ncell[axis];
  PetscCall(PetscCalloc1(nc, &col));
  for (PetscInt c = 0; c < D->ncells; c++) {
    const PetscInt ic[3] = {c % D->ncell[0], (c / D->ncell[0]) % D->ncell[1], c / (D->ncell[0] * D->ncell[1])};
    col[ic[axis]] += count[c];
  }
  for (PetscInt i = 0; i < nc; i++) total += col[i];
  PetscMPIInt *colrank;
  PetscCall(PetscMalloc1(nc, &colrank));
  for (PetscInt i = 0; i < nc; i++) {
    const double mid = total > 0 ? (cum + 0.5 * col[i]) / (double)total : (i + 0.5) / nc;
    colrank[i]       = (PetscMPIInt)PetscMin(D->size - 1, (PetscInt)(mid * D->size));
    cum += col[i];
  }
  for (PetscInt c = 0; c < D->ncells; c++) {
    const PetscInt ic[3] = {c % D->ncell[0], (c / D->ncell[0]) % D->ncell[1], c / (D->ncell[0] * D->ncell[1])};
    D->owner[c]          = colrank[ic[axis]];
  }
  PetscCall(PetscFree(colrank));
  PetscCall(PetscFree(col));
  PetscFunctionReturn(0);
}

/* METIS_PartGraphKway on the cell graph (3^d stencil, periodic wrap), vertices weighted by particle
   count; computed on rank 0 with a fixed seed and broadcast, so every rank holds the same map. */
static PetscErrorCode PartitionMetis(HbsphDomain *D, const PetscInt64 *count)
{
  PetscFunctionBeginUser;
  if (D->rank == 0) {
    idx_t  nv = (idx_t)D->ncells, ncon = 1, nparts = (idx_t)D->size, objval, options[METIS_NOPTIONS];
    idx_t *xadj, *adj, *vwgt, *part;
    PetscInt nnb = 1, e = 0;
    for (PetscInt k = 0; k < D->dim; k++) nnb *= 3;
    PetscCall(PetscMalloc4(nv + 1, &xadj, nv * nnb, &adj, nv, &vwgt, nv, &part));
    for (PetscInt c = 0; c < D->ncells; c++) {
      const PetscInt ic[3] = {c % D->ncell[0], (c / D->ncell[0]) % D->ncell[1], c / (D->ncell[0] * D->ncell[1])};
      xadj[c]              = (idx_t)e;
      vwgt[c]              = (idx_t)count[c];
      for (PetscInt o = 0; o < nnb; o++) {
        PetscInt  jc[3] = {0, 0, 0}, oo = o, nb;
        PetscBool ok    = PETSC_TRUE;
        for (PetscInt k = 0; k < D->dim; k++, oo /= 3) {
          PetscInt j = ic[k] + (oo % 3) - 1;
          if (D->periodic[k]) j = (j + D->ncell[k]) % D->ncell[k];
          else if (j < 0 || j >= D->ncell[k]) ok = PETSC_FALSE;
          jc[k] = j;
        }
        if (!ok) continue;
        nb = jc[0] + D->ncell[0] * (jc[1] + D->ncell[1] * jc[2]);
        if (nb == c) continue;
        PetscBool dup = PETSC_FALSE;
        for (PetscInt q = xadj[c]; q < e; q++) dup = (PetscBool)(dup || adj[q] == (idx_t)nb);
        if (!dup) adj[e++] = (idx_t)nb;
      }
    }
    xadj[nv] = (idx_t)e;
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_SEED]    = 7;
    options[METIS_OPTION_NUMBERING] = 0;
    const int ierr = METIS_PartGraphKway(&nv, &ncon, xadj, adj, vwgt, NULL, NULL, &nparts, NULL, NULL, options, &objval, part);
    PetscCheck(ierr == METIS_OK, PETSC_COMM_SELF, PETSC_ERR_LIB, "METIS_PartGraphKway failed with code %d", ierr);
    for (PetscInt c = 0; c < D->ncells; c++) D->owner[c] = (PetscMPIInt)part[c];
    PetscCall(PetscFree4(xadj, adj, vwgt, part));
  }
  PetscCallMPI(MPI_Bcast(D->owner, (PetscMPIInt)D->ncells, MPI_INT, 0, D->comm));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainPartition(HbsphDomain *D, HbsphParticles *P)
{
  PetscInt64 *loc, *count;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_PARTITION, 0, 0, 0, 0));
  if (D->size == 1) {
    for (PetscInt c = 0; c < D->ncells; c++) D->owner[c] = 0;
  } else {
    PetscCall(PetscCalloc2(D->ncells, &loc, D->ncells, &count));
    for (PetscInt i = 0; i < P->n_owned; i++) loc[HbsphDomainCellOf(D, &P->x[i * P->dim])]++;
    PetscCallMPI(MPI_Allreduce(loc, count, (PetscMPIInt)D->ncells, MPIU_INT64, MPI_SUM, D->comm));
    if (D->ptype == HBSPH_PARTITION_METIS && D->ncells > D->size) PetscCall(PartitionMetis(D, count));
    else PetscCall(PartitionSlab(D, count));
    PetscCall(PetscFree2(loc, count));
  }
  D->partitioned = PETSC_TRUE;
  D->n_partitions++;
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_PARTITION, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* (max owned) / (mean owned) over ranks, counted by the cells' owners: the load each rank holds once
   every particle sits on the owner of its cell. Before a rebuild's migration P->n_owned is still the
   previous distribution, so counting it would see particles that moved only one rebuild late. */
PetscErrorCode HbsphDomainImbalance(HbsphDomain *D, HbsphParticles *P, PetscReal *imbalance)
{
  PetscInt64 *load, nmax = 0, nsum = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscCalloc1(D->size, &load));
  for (PetscInt i = 0; i < P->n_owned; i++) load[D->owner[HbsphDomainCellOf(D, &P->x[i * P->dim])]]++;
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, load, (PetscMPIInt)D->size, MPIU_INT64, MPI_SUM, D->comm));
  for (PetscMPIInt r = 0; r < D->size; r++) {
    nmax = PetscMax(nmax, load[r]);
    nsum += load[r];
  }
  PetscCall(PetscFree(load));
  *imbalance = nsum > 0 ? (PetscReal)nmax * D->size / (PetscReal)nsum : 1.0;
  PetscFunctionReturn(0);
}

/* Send every owned particle to the owner of its cell. Requires no ghosts. */
PetscErrorCode HbsphDomainMigrate(HbsphDomain *D, HbsphParticles *P)
{
  PetscInt    rec, *dest, *count, nto = 0, nsend = 0, nkeep = 0, nrecv;
  PetscMPIInt *toranks;
  PetscInt    *tocounts, *offset;
  PetscReal   *sendbuf, *recvbuf;

  PetscFunctionBeginUser;
  PetscCheck(P->n_ghost == 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "Migrate requires no ghosts");
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_MIGRATE, 0, 0, 0, 0));
  PetscCall(HbsphParticlesRecordSize(P, &rec));
  PetscCall(PetscMalloc1(P->n_owned, &dest));
  PetscCall(PetscCalloc2(D->size, &count, D->size + 1, &offset));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    dest[i] = D->owner[HbsphDomainCellOf(D, &P->x[i * P->dim])];
    if (dest[i] != D->rank) {
      count[dest[i]]++;
      nsend++;
    }
  }
  PetscCall(HbsphExchangePlan(D->size, count, offset, &nto, &toranks, &tocounts));
  PetscCall(PetscMalloc1(nsend * rec, &sendbuf));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    if (dest[i] == D->rank) {
      if (nkeep != i) { /* compact kept particles in place */
        PetscReal tmp[HBSPH_PARTICLE_MAX_RECORD];
        PetscCall(HbsphParticlesPack(P, i, tmp));
        PetscCall(HbsphParticlesUnpack(P, nkeep, tmp));
      }
      nkeep++;
    } else PetscCall(HbsphParticlesPack(P, i, &sendbuf[(offset[dest[i]]++) * rec]));
  }
  PetscCall(HbsphExchangeRecords(D->comm, rec, nto, toranks, tocounts, sendbuf, &nrecv, &recvbuf, NULL));
  P->n_owned = nkeep;
  PetscCall(HbsphParticlesReserve(P, nkeep + nrecv));
  for (PetscInt k = 0; k < nrecv; k++) PetscCall(HbsphParticlesUnpack(P, nkeep + k, &recvbuf[k * rec]));
  P->n_owned = nkeep + nrecv;
  PetscCall(PetscFree(recvbuf));
  PetscCall(PetscFree(sendbuf));
  PetscCall(PetscFree2(toranks, tocounts));
  PetscCall(PetscFree2(count, offset));
  PetscCall(PetscFree(dest));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_MIGRATE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* Order owned particles fluid first, then by cell (memory locality, and a layout that does not depend
   on arrival order). Stable counting sort on key = kind * ncells + cell. */
static PetscErrorCode SortOwned(HbsphDomain *D, HbsphParticles *P)
{
  PetscInt   rec, nkeys = 2 * D->ncells, *start, *key;
  PetscReal *buf;

  PetscFunctionBeginUser;
  PetscCall(HbsphParticlesRecordSize(P, &rec));
  PetscCall(PetscCalloc1(nkeys + 1, &start));
  PetscCall(PetscMalloc1(P->n_owned, &key));
  PetscCall(PetscMalloc1(P->n_owned * rec, &buf));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    key[i] = (HbsphIsFluid(P, i) ? 0 : D->ncells) + HbsphDomainCellOf(D, &P->x[i * P->dim]);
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

/* Wrap periodic coordinates, repartition if needed, migrate, sort, rebuild the halo. */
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
    PetscCall(HbsphDomainPartition(D, P));
    PetscCall(HbsphDomainImbalance(D, P, &D->partition_imbalance));
  } else if (D->size > 1) {
    PetscCall(HbsphDomainImbalance(D, P, &D->last_imbalance));
    /* Repartition past the tolerance, unless the last partition could do no better (a tolerance tighter
       than the cell granularity allows would otherwise repartition at every rebuild). */
    if (D->last_imbalance > D->imbalance_tol && D->last_imbalance > 1.02 * D->partition_imbalance) {
      PetscCall(HbsphDomainPartition(D, P));
      PetscCall(HbsphDomainImbalance(D, P, &D->partition_imbalance));
    }
  }
  PetscCall(HbsphDomainMigrate(D, P));
  PetscCall(SortOwned(D, P));
  PetscCall(HbsphDomainBuildHalo(D, P));
  PetscCall(PetscArraycpy(P->xref, P->x, P->n_owned * d));
  D->n_rebuilds++;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainView(HbsphDomain *D, HbsphParticles *P, PetscViewer viewer)
{
  PetscInt64 ng = P->n_ghost, nr = D->n_halo_remote, ngt, nrt;
  PetscReal  imb;

  PetscFunctionBeginUser;
  PetscCall(HbsphDomainImbalance(D, P, &imb));
  PetscCallMPI(MPI_Allreduce(&ng, &ngt, 1, MPIU_INT64, MPI_SUM, D->comm));
  PetscCallMPI(MPI_Allreduce(&nr, &nrt, 1, MPIU_INT64, MPI_SUM, D->comm));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Decomposition: %d rank(s), %s partition of %" PetscInt_FMT " cells (%" PetscInt_FMT " x %" PetscInt_FMT " x %" PetscInt_FMT ", width >= %g), imbalance %.3f\n", D->size, HbsphPartitionTypes[D->ptype], D->ncells, D->ncell[0], D->ncell[1], D->ncell[2], (double)D->reach, (double)imb));
  PetscCall(PetscViewerASCIIPrintf(viewer, "Halo: %" PetscInt64_FMT " ghosts, %" PetscInt64_FMT " from other ranks%s\n", ngt, nrt, nrt ? "" : " (no MPI traffic)"));
  PetscFunctionReturn(0);
}
