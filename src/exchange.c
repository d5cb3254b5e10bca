/* Sparse, sender-driven exchange of fixed-size records: PetscCommBuildTwoSided tells each receiver who
   sends how many records and from which offset, and a temporary PetscSF moves them. Memory and traffic
   scale with the number of communicating neighbours, not with the number of ranks. */
#include <hbsph/domain.h>

PetscErrorCode HbsphExchangePlan(PetscMPIInt size, const PetscInt count[], PetscInt offset[], PetscInt *nto, PetscMPIInt **toranks, PetscInt **tocounts)
{
  PetscFunctionBeginUser;
  *nto      = 0;
  offset[0] = 0;
  for (PetscMPIInt r = 0; r < size; r++) {
    offset[r + 1] = offset[r] + count[r];
    if (count[r]) (*nto)++;
  }
  PetscCall(PetscMalloc2(*nto, toranks, *nto, tocounts));
  for (PetscMPIInt r = 0, k = 0; r < size; r++)
    if (count[r]) {
      (*toranks)[k]    = r;
      (*tocounts)[k++] = count[r];
    }
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphExchangeRecords(MPI_Comm comm, PetscInt rec, PetscInt nto, const PetscMPIInt toranks[], const PetscInt tocounts[], const PetscReal *sendbuf, PetscInt *nrecv, PetscReal **recvbuf, PetscMPIInt **recvrank)
{
  PetscMPIInt  nfrom, *fromranks, *order_ranks;
  PetscInt    *todata, *fromdata, nsend = 0, nleaves = 0, *perm;
  PetscSFNode *remote;
  PetscSF      sf;
  MPI_Datatype unit;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(2 * nto, &todata));
  for (PetscInt r = 0; r < nto; r++) {
    todata[2 * r]     = tocounts[r];
    todata[2 * r + 1] = nsend;
    nsend += tocounts[r];
  }
  PetscCall(PetscCommBuildTwoSided(comm, 2, MPIU_INT, (PetscMPIInt)nto, toranks, todata, &nfrom, &fromranks, &fromdata));
  /* Receive in increasing source rank, so the layout is reproducible run to run. */
  PetscCall(PetscMalloc2(nfrom, &perm, nfrom, &order_ranks));
  for (PetscMPIInt k = 0; k < nfrom; k++) {
    perm[k]        = k;
    order_ranks[k] = fromranks[k];
  }
  PetscCall(PetscSortMPIIntWithIntArray(nfrom, order_ranks, perm));
  for (PetscMPIInt k = 0; k < nfrom; k++) nleaves += fromdata[2 * k];
  PetscCall(PetscMalloc1(nleaves, &remote));
  PetscCall(PetscMalloc1(nleaves * rec, recvbuf));
  if (recvrank) PetscCall(PetscMalloc1(nleaves, recvrank));
  for (PetscInt k = 0, l = 0; k < nfrom; k++) {
    const PetscInt src = perm[k];
    for (PetscInt m = 0; m < fromdata[2 * src]; m++, l++) {
      remote[l].rank  = fromranks[src];
      remote[l].index = fromdata[2 * src + 1] + m;
      if (recvrank) (*recvrank)[l] = fromranks[src];
    }
  }
  PetscCall(PetscSFCreate(comm, &sf));
  PetscCall(PetscSFSetGraph(sf, nsend, nleaves, NULL, PETSC_OWN_POINTER, remote, PETSC_OWN_POINTER));
  PetscCall(PetscSFSetUp(sf));
  PetscCallMPI(MPI_Type_contiguous((PetscMPIInt)rec, MPIU_REAL, &unit));
  PetscCallMPI(MPI_Type_commit(&unit));
  PetscCall(PetscSFBcastBegin(sf, unit, sendbuf, *recvbuf, MPI_REPLACE));
  PetscCall(PetscSFBcastEnd(sf, unit, sendbuf, *recvbuf, MPI_REPLACE));
  PetscCallMPI(MPI_Type_free(&unit));
  PetscCall(PetscSFDestroy(&sf));
  *nrecv = nleaves;
  PetscCall(PetscFree2(perm, order_ranks));
  PetscCall(PetscFree(fromranks));
  PetscCall(PetscFree(fromdata));
  PetscCall(PetscFree(todata));
  PetscFunctionReturn(0);
}
