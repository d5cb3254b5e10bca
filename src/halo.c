/* The halo: which owned particles other ranks (and periodic images) need, and the PetscSF that
   refreshes any per-particle field of the ghosts from their owners. */
#include <hbsph/domain.h>
#include <hbsph/log_events.h>

typedef struct {
  PetscMPIInt rank;
  PetscInt    index;
  PetscInt    wrap[HBSPH_MAX_DIM]; /* -1, 0, +1 per axis: the ghost sits at x - wrap * len */
} GhostRequest;

static PetscErrorCode GetUnit(HbsphDomain *D, PetscInt bs, MPI_Datatype *unit)
{
  PetscFunctionBeginUser;
  PetscCheck(bs >= 1 && bs < 16, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "Halo block size %" PetscInt_FMT " not supported", bs);
  if (bs == 1) {
    *unit = MPIU_REAL;
    PetscFunctionReturn(0);
  }
  if (!D->unit[bs]) {
    PetscCallMPI(MPI_Type_contiguous((PetscMPIInt)bs, MPIU_REAL, &D->unit[bs]));
    PetscCallMPI(MPI_Type_commit(&D->unit[bs]));
  }
  *unit = D->unit[bs];
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainBuildHalo(HbsphDomain *D, HbsphParticles *P)
{
  const PetscInt d = P->dim, rec = 1 + HBSPH_MAX_DIM;
  GhostRequest  *req;
  PetscInt       nreq = 0, capreq = P->n_owned + 16, nself = 0, nrecv, nto = 0, *tocounts, *order, nsend;
  PetscMPIInt   *toranks, *recvrank, *dest;
  PetscReal     *sendbuf, *recvbuf;
  PetscSFNode   *remote;
  PetscInt      *ilocal;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_HALO_BUILD, 0, 0, 0, 0));
  /* For owned particle i, the ghost targets of its cell: the (rank, wrap) pairs owning the cells next to it. */
  PetscCall(PetscMalloc1(capreq, &req));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    const PetscInt k = HbsphCellOwnIndex(D, HbsphDomainCellOf(D, &P->x[i * d]));
    PetscCheck(k >= 0, PETSC_COMM_SELF, PETSC_ERR_ARG_WRONGSTATE, "Owned particle %" PetscInt_FMT " is not in a cell of this rank: migrate first", i);
    const PetscInt n = D->tgt_off[k + 1] - D->tgt_off[k];
    if (nreq + n > capreq) {
      capreq = 2 * (nreq + n);
      PetscCall(PetscRealloc(capreq * sizeof(GhostRequest), &req));
    }
    for (PetscInt q = D->tgt_off[k]; q < D->tgt_off[k + 1]; q++) {
      req[nreq].rank  = D->tgt[q].rank;
      req[nreq].index = i;
      for (PetscInt c = 0; c < HBSPH_MAX_DIM; c++) req[nreq].wrap[c] = D->tgt[q].wrap[c];
      nreq++;
    }
  }
  /* Remote requests grouped by destination rank; self requests (periodic images) stay local. */
  PetscCall(PetscMalloc1(nreq + 1, &dest));
  for (PetscInt q = 0; q < nreq; q++) {
    dest[q] = req[q].rank;
    if (req[q].rank == D->rank) nself++;
  }
  PetscCall(HbsphExchangePlan(nreq, dest, D->rank, &nto, &toranks, &tocounts, &order));
  nsend = nreq - nself;
  PetscCall(PetscMalloc1(nsend * rec + 1, &sendbuf));
  for (PetscInt m = 0; m < nsend; m++) {
    const GhostRequest *r = &req[order[m]];
    PetscReal          *s = &sendbuf[m * rec];
    s[0]                  = (PetscReal)r->index;
    for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) s[1 + k] = (PetscReal)r->wrap[k];
  }
  PetscCall(HbsphExchangeRecords(D->comm, rec, nto, toranks, tocounts, sendbuf, &nrecv, &recvbuf, &recvrank));
  D->n_halo_ranks = 0;
  for (PetscInt l = 0; l < nrecv; l++)
    if (l == 0 || recvrank[l] != recvrank[l - 1]) D->n_halo_ranks++;

  /* Ghost order: remote ghosts from lower ranks, own periodic images, remote ghosts from higher ranks. */
  const PetscInt nghost = nrecv + nself;
  PetscInt       nlow   = 0;
  while (nlow < nrecv && recvrank[nlow] < D->rank) nlow++;
  P->n_ghost = 0;
  PetscCall(HbsphParticlesReserve(P, P->n_owned + nghost));
  PetscCall(PetscMalloc1(nghost, &remote));
  PetscCall(PetscMalloc1(nghost, &ilocal));
  for (PetscInt g = 0, l = 0, s = 0; g < nghost; g++) {
    PetscInt        src_index, wrap[HBSPH_MAX_DIM];
    PetscMPIInt     src_rank;
    const PetscBool from_self = (PetscBool)(g >= nlow && g < nlow + nself);
    if (from_self) {
      while (req[s].rank != D->rank) s++;
      src_rank  = D->rank;
      src_index = req[s].index;
      for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) wrap[k] = req[s].wrap[k];
      s++;
    } else {
      const PetscReal *r = &recvbuf[l * rec];
      src_rank           = recvrank[l];
      src_index          = (PetscInt)r[0];
      for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) wrap[k] = (PetscInt)r[1 + k];
      l++;
    }
    remote[g].rank  = src_rank;
    remote[g].index = src_index;
    ilocal[g]       = P->n_owned + g;
    for (PetscInt k = 0; k < d; k++) P->shift[(P->n_owned + g) * d + k] = -wrap[k] * D->len[k];
  }
  P->n_ghost       = nghost;
  D->n_halo_remote = nrecv;
  PetscCall(PetscSFDestroy(&D->halo));
  PetscCall(PetscSFCreate(D->comm, &D->halo));
  PetscCall(PetscSFSetGraph(D->halo, P->n_owned, nghost, ilocal, PETSC_OWN_POINTER, remote, PETSC_OWN_POINTER));
  PetscCall(PetscSFSetUp(D->halo));
  PetscCall(PetscFree(recvbuf));
  PetscCall(PetscFree(recvrank));
  PetscCall(PetscFree(sendbuf));
  PetscCall(PetscFree3(toranks, tocounts, order));
  PetscCall(PetscFree(dest));
  PetscCall(PetscFree(req));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_HALO_BUILD, 0, 0, 0, 0));

  /* Fill the ghosts with their owners' migrating fields. */
  PetscCall(HbsphHaloUpdatePositions(D, P));
  PetscCall(HbsphHaloUpdate(D, P, P->u, d));
  PetscCall(HbsphHaloUpdate(D, P, P->rho, 1));
  PetscCall(HbsphHaloUpdate(D, P, P->mass, 1));
  PetscCall(HbsphHaloUpdate(D, P, P->gid, 1));
  PetscCall(HbsphHaloUpdate(D, P, P->kind, 1));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphHaloUpdateBegin(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs)
{
  MPI_Datatype unit;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_HALO_UPDATE, 0, 0, 0, 0));
  PetscCall(GetUnit(D, bs, &unit));
  PetscCall(PetscSFBcastBegin(D->halo, unit, field, field, MPI_REPLACE));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_HALO_UPDATE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphHaloUpdateEnd(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs)
{
  MPI_Datatype unit;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_HALO_UPDATE, 0, 0, 0, 0));
  PetscCall(GetUnit(D, bs, &unit));
  PetscCall(PetscSFBcastEnd(D->halo, unit, field, field, MPI_REPLACE));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_HALO_UPDATE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphHaloUpdate(HbsphDomain *D, HbsphParticles *P, PetscReal *field, PetscInt bs)
{
  PetscFunctionBeginUser;
  PetscCall(HbsphHaloUpdateBegin(D, P, field, bs));
  PetscCall(HbsphHaloUpdateEnd(D, P, field, bs));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphHaloUpdatePositions(HbsphDomain *D, HbsphParticles *P)
{
  const PetscInt d = P->dim;

  PetscFunctionBeginUser;
  PetscCall(HbsphHaloUpdate(D, P, P->x, d));
  for (PetscInt g = P->n_owned; g < P->n_owned + P->n_ghost; g++)
    for (PetscInt k = 0; k < d; k++) P->x[g * d + k] += P->shift[g * d + k];
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphHaloUpdateInt(HbsphDomain *D, HbsphParticles *P, PetscInt *field)
{
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_HALO_UPDATE, 0, 0, 0, 0));
  PetscCall(PetscSFBcastBegin(D->halo, MPIU_INT, field, field, MPI_REPLACE));
  PetscCall(PetscSFBcastEnd(D->halo, MPIU_INT, field, field, MPI_REPLACE));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_HALO_UPDATE, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}
