/* Sparse, sender-driven exchange of fixed-size records: PetscCommBuildTwoSided tells each receiver who
   sends how many records and from which offset, and a temporary PetscSF moves them. Memory and traffic
   scale with the number of communicating neighbours, not with the number of ranks: nothing here holds an
   array of the communicator's size (HbsphDomainCreate selects PETSc's NBX rendezvous, whose default below
   1024 ranks is an Allreduce of that size). */
#include <hbsph/domain.h>

/* Group n items by destination: order[] lists the items with dest != self rank by rank (increasing rank,
   items in increasing index within a rank), toranks/tocounts the nto destinations. Sorting (rank, index)
   keys costs O(n log n) and no array of the communicator's size. Free with PetscFree3(toranks, tocounts,
   order). */
PetscErrorCode HbsphExchangePlan(PetscInt n, const PetscMPIInt dest[], PetscMPIInt self, PetscInt *nto, PetscMPIInt **toranks, PetscInt **tocounts, PetscInt **order)
{
  PetscInt64 *key;
  PetscInt    m = 0, ng = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(n, &key));
  for (PetscInt i = 0; i < n; i++)
    if (dest[i] != self) key[m++] = (PetscInt64)dest[i] * (PetscInt64)n + i;
  PetscCall(PetscSortInt64(m, key));
  for (PetscInt k = 0; k < m; k++)
    if (k == 0 || key[k] / n != key[k - 1] / n) ng++;
  PetscCall(PetscMalloc3(ng, toranks, ng, tocounts, m, order));
  ng = 0;
  for (PetscInt k = 0; k < m; k++) {
    const PetscMPIInt r = (PetscMPIInt)(key[k] / n);
    if (k == 0 || r != (*toranks)[ng - 1]) {
      (*toranks)[ng]  = r;
      (*tocounts)[ng] = 0;
      ng++;
    }
    (*tocounts)[ng - 1]++;
    (*order)[k] = (PetscInt)(key[k] % n);
  }
  *nto = ng;
  PetscCall(PetscFree(key));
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

/* Records of `rec` reals, record i going to dest[i] (dest[i] == self: not sent): the plan and the exchange in
   one call. */
PetscErrorCode HbsphExchangeSend(MPI_Comm comm, PetscMPIInt self, PetscInt n, const PetscMPIInt dest[], PetscInt rec, const PetscReal *records, PetscInt *nrecv, PetscReal **recvbuf, PetscMPIInt **recvrank)
{
  PetscInt     nto, *tocounts, *order;
  PetscMPIInt *toranks;
  PetscReal   *sendbuf;
  PetscInt     nsend = 0;

  PetscFunctionBeginUser;
  PetscCall(HbsphExchangePlan(n, dest, self, &nto, &toranks, &tocounts, &order));
  for (PetscInt r = 0; r < nto; r++) nsend += tocounts[r];
  PetscCall(PetscMalloc1(nsend * rec + 1, &sendbuf));
  for (PetscInt k = 0; k < nsend; k++) PetscCall(PetscArraycpy(&sendbuf[k * rec], &records[order[k] * rec], rec));
  PetscCall(HbsphExchangeRecords(comm, rec, nto, toranks, tocounts, sendbuf, nrecv, recvbuf, recvrank));
  PetscCall(PetscFree(sendbuf));
  PetscCall(PetscFree3(toranks, tocounts, order));
  PetscFunctionReturn(0);
}
