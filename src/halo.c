/* The halo: which owned particles other ranks (and periodic images) need, and the PetscSF that
   refreshes any per-particle field of the ghosts from their owners. */
#include <hbsph/domain.h>
#include <hbsph/log_events.h>

typedef struct {
  PetscMPIInt rank;
  PetscInt    index;
  PetscInt    wrap[HBSPH_MAX_DIM]; /* -1, 0, +1 per axis: the ghost sits at x - wrap * len */
} GhostRequest;

/* For owned particle i, the (rank, wrap) pairs whose cells touch i's cell, without duplicates. */
static PetscInt GhostTargets(const HbsphDomain *D, const PetscReal *x, PetscMPIInt ranks[], PetscInt wraps[][HBSPH_MAX_DIM])
{
  PetscInt ic[HBSPH_MAX_DIM] = {0, 0, 0}, nnb = 1, n = 0;
  for (PetscInt k = 0; k < D->dim; k++) {
    nnb *= 3;
    ic[k] = (PetscInt)PetscFloorReal((x[k] - D->lo[k]) / D->cell[k]);
    if (D->periodic[k]) ic[k] = ((ic[k] % D->ncell[k]) + D->ncell[k]) % D->ncell[k];
    else ic[k] = PetscMin(PetscMax(ic[k], 0), D->ncell[k] - 1);
  }
  for (PetscInt o = 0; o < nnb; o++) {
    PetscInt  jc[HBSPH_MAX_DIM] = {0, 0, 0}, w[HBSPH_MAX_DIM] = {0, 0, 0}, oo = o;
    PetscBool ok = PETSC_TRUE, self_unshifted;
    for (PetscInt k = 0; k < D->dim; k++, oo /= 3) {
      PetscInt j = ic[k] + (oo % 3) - 1;
      if (D->periodic[k]) {
        if (j < 0) {
          j += D->ncell[k];
          w[k] = -1;
        } else if (j >= D->ncell[k]) {
          j -= D->ncell[k];
          w[k] = 1;
        }
      } else if (j < 0 || j >= D->ncell[k]) ok = PETSC_FALSE;
      jc[k] = j;
    }
    if (!ok) continue;
    const PetscMPIInt r = D->owner[jc[0] + D->ncell[0] * (jc[1] + D->ncell[1] * jc[2])];
    self_unshifted      = (PetscBool)(r == D->rank && !w[0] && !w[1] && !w[2]);
    if (self_unshifted) continue;
    PetscBool dup = PETSC_FALSE;
    for (PetscInt q = 0; q < n && !dup; q++) dup = (PetscBool)(ranks[q] == r && wraps[q][0] == w[0] && wraps[q][1] == w[1] && wraps[q][2] == w[2]);
    if (dup) continue;
    ranks[n] = r;
    for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) wraps[n][k] = w[k];
    n++;
  }
  return n;
}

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
  PetscInt       nreq = 0, capreq = P->n_owned + 16, nself = 0, nrecv, *count, nto = 0, *tocounts, *offset;
  PetscMPIInt   *toranks, *recvrank;
  PetscReal     *sendbuf, *recvbuf;
  PetscSFNode   *remote;
  PetscInt      *ilocal;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_HALO_BUILD, 0, 0, 0, 0));
  PetscCall(PetscMalloc1(capreq, &req));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    PetscMPIInt ranks[27];
    PetscInt    wraps[27][HBSPH_MAX_DIM];
    const PetscInt n = GhostTargets(D, &P->x[i * d], ranks, wraps);
    if (nreq + n > capreq) {
      capreq = 2 * (nreq + n);
      PetscCall(PetscRealloc(capreq * sizeof(GhostRequest), &req));
    }
    for (PetscInt q = 0; q < n; q++) {
      req[nreq].rank  = ranks[q];
      req[nreq].index = i;
      for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) req[nreq].wrap[k] = wraps[q][k];
      nreq++;
    }
  }
  /* Remote requests grouped by destination rank; self requests (periodic images) stay local. */
  PetscCall(PetscCalloc2(D->size, &count, D->size + 1, &offset));
  for (PetscInt q = 0; q < nreq; q++) {
    if (req[q].rank == D->rank) nself++;
    else count[req[q].rank]++;
  }
  PetscCall(HbsphExchangePlan(D->size, count, offset, &nto, &toranks, &tocounts));
  PetscCall(PetscMalloc1((nreq - nself) * rec, &sendbuf));
  for (PetscInt q = 0; q < nreq; q++) {
    if (req[q].rank == D->rank) continue;
    PetscReal *s = &sendbuf[(offset[req[q].rank]++) * rec];
    s[0]         = (PetscReal)req[q].index;
    for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) s[1 + k] = (PetscReal)req[q].wrap[k];
  }
  PetscCall(HbsphExchangeRecords(D->comm, rec, nto, toranks, tocounts, sendbuf, &nrecv, &recvbuf, &recvrank));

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
  PetscCall(PetscFree2(toranks, tocounts));
  PetscCall(PetscFree2(count, offset));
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
