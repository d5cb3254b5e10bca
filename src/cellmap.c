/* The distributed cell -> rank map (include/hbsph/domain.h): own cells, ring, ghost targets and a block
   of the directory per rank, kept up to date by sparse exchanges only. Nothing here is of the size of the
   global number of cells or of ranks: the directory block of a rank holds ncells/size entries, the own
   cells and the ring scale with the particles a rank owns, and every message goes to a rank that owns,
   or is home to, a cell this rank touches.

   The curve: the Morton (Z-order) curve over the 2^levels-sided box that contains the grid, restricted
   to the grid's cells (a cell's position along it counts the grid cells of the Morton blocks before it,
   O(levels 2^dim) work), or, for slabs, the lexicographic order with the slab axis slowest. Home blocks
   are contiguous ranges of positions: rank r is home to positions [r N/P, (r+1) N/P). */
#include <hbsph/domain.h>

static inline void CellCoords(const HbsphDomain *D, PetscInt c, PetscInt ic[HBSPH_MAX_DIM])
{
  ic[0] = c % D->ncell[0];
  ic[1] = (c / D->ncell[0]) % D->ncell[1];
  ic[2] = c / (D->ncell[0] * D->ncell[1]);
}

static inline PetscInt CellId(const HbsphDomain *D, const PetscInt ic[HBSPH_MAX_DIM])
{
  return ic[0] + D->ncell[0] * (ic[1] + D->ncell[1] * ic[2]);
}

/* Grid cells in the Morton block at origin o with side s. */
static inline PetscInt64 BlockCount(const HbsphDomain *D, const PetscInt o[], PetscInt s)
{
  PetscInt64 n = 1;
  for (PetscInt k = 0; k < D->dim; k++) n *= PetscMax(0, PetscMin(D->ncell[k] - o[k], s));
  return n;
}

PetscInt HbsphCellCurveIndex(const HbsphDomain *D, PetscInt c)
{
  PetscInt   ic[HBSPH_MAX_DIM], o[HBSPH_MAX_DIM] = {0, 0, 0};
  PetscInt64 idx = 0;

  CellCoords(D, c, ic);
  if (D->curve_slab) {
    for (PetscInt t = 0; t < D->dim; t++) idx = idx * D->ncell[D->slab_order[t]] + ic[D->slab_order[t]];
    return (PetscInt)idx;
  }
  for (PetscInt l = D->levels - 1; l >= 0; l--) {
    const PetscInt s = (PetscInt)1 << l;
    PetscInt       mine = 0;
    for (PetscInt k = 0; k < D->dim; k++) mine |= ((ic[k] >> l) & 1) << k;
    for (PetscInt ch = 0; ch < mine; ch++) {
      PetscInt oc[HBSPH_MAX_DIM] = {o[0], o[1], o[2]};
      for (PetscInt k = 0; k < D->dim; k++) oc[k] += ((ch >> k) & 1) * s;
      idx += BlockCount(D, oc, s);
    }
    for (PetscInt k = 0; k < D->dim; k++) o[k] += ((mine >> k) & 1) * s;
  }
  return (PetscInt)idx;
}

/* The cells at curve positions [s0, s1) of the Morton block (o, s) whose first position is base, in curve order. */
static void MortonEnumerate(const HbsphDomain *D, const PetscInt o[], PetscInt s, PetscInt64 base, PetscInt64 s0, PetscInt64 s1, PetscInt *out, PetscInt *n)
{
  const PetscInt64 cnt = BlockCount(D, o, s);
  if (!cnt || base >= s1 || base + cnt <= s0) return;
  if (s == 1) {
    out[(*n)++] = CellId(D, o);
    return;
  }
  for (PetscInt ch = 0; ch < ((PetscInt)1 << D->dim); ch++) {
    PetscInt oc[HBSPH_MAX_DIM] = {o[0], o[1], o[2]};
    for (PetscInt k = 0; k < D->dim; k++) oc[k] += ((ch >> k) & 1) * (s / 2);
    MortonEnumerate(D, oc, s / 2, base, s0, s1, out, n);
    base += BlockCount(D, oc, s / 2);
  }
}

static PetscInt CurveStart(const HbsphDomain *D, PetscMPIInt r)
{
  return (PetscInt)((PetscInt64)r * D->ncells / D->size);
}

PetscMPIInt HbsphCellHome(const HbsphDomain *D, PetscInt c)
{
  const PetscInt64 s = HbsphCellCurveIndex(D, c);
  return (PetscMPIInt)(((s + 1) * D->size - 1) / D->ncells);
}

PetscInt HbsphCellIdBlockStart(const HbsphDomain *D, PetscMPIInt r)
{
  return (PetscInt)((PetscInt64)r * D->ncells / D->size);
}

static PetscMPIInt CellIdBlockRank(const HbsphDomain *D, PetscInt c)
{
  return (PetscMPIInt)((((PetscInt64)c + 1) * D->size - 1) / D->ncells);
}

/* Index of key in the sorted array a[n], or -1. */
static inline PetscInt FindSorted(PetscInt key, PetscInt n, const PetscInt *a)
{
  PetscInt lo = 0, hi = n;
  while (lo < hi) {
    const PetscInt mid = lo + (hi - lo) / 2;
    if (a[mid] < key) lo = mid + 1;
    else hi = mid;
  }
  return lo < n && a[lo] == key ? lo : -1;
}

PetscInt HbsphCellOwnIndex(const HbsphDomain *D, PetscInt c)
{
  return FindSorted(c, D->nown, D->own);
}

PetscMPIInt HbsphCellKnownOwner(const HbsphDomain *D, PetscInt c)
{
  PetscInt k;
  if (FindSorted(c, D->nown, D->own) >= 0) return D->rank;
  k = FindSorted(c, D->nring, D->ring);
  return k >= 0 ? D->ring_owner[k] : -1;
}

PetscInt HbsphCellNeighbours(const HbsphDomain *D, PetscInt c, PetscInt nb[], PetscInt wrap[][HBSPH_MAX_DIM])
{
  PetscInt ic[HBSPH_MAX_DIM], nnb = 1, n = 0;

  CellCoords(D, c, ic);
  for (PetscInt k = 0; k < D->dim; k++) nnb *= 3;
  for (PetscInt o = 0; o < nnb; o++) {
    PetscInt  jc[HBSPH_MAX_DIM] = {0, 0, 0}, w[HBSPH_MAX_DIM] = {0, 0, 0}, oo = o;
    PetscBool ok = PETSC_TRUE, center = PETSC_TRUE;
    for (PetscInt k = 0; k < D->dim; k++, oo /= 3) {
      PetscInt j = ic[k] + (oo % 3) - 1;
      if (oo % 3 != 1) center = PETSC_FALSE;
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
    if (!ok || center) continue;
    nb[n] = CellId(D, jc);
    for (PetscInt k = 0; k < HBSPH_MAX_DIM; k++) wrap[n][k] = w[k];
    n++;
  }
  return n;
}

PetscErrorCode HbsphCellMapCreate(HbsphDomain *D)
{
  PetscInt nmax = 1, axis = 0, t = 1;

  PetscFunctionBeginUser;
  for (PetscInt k = 0; k < D->dim; k++) nmax = PetscMax(nmax, D->ncell[k]);
  D->levels = 0;
  while (((PetscInt64)1 << D->levels) < nmax) D->levels++;
  PetscCheck(D->levels * D->dim <= 62, D->comm, PETSC_ERR_SUP, "Cell grid %" PetscInt_FMT " x %" PetscInt_FMT " x %" PetscInt_FMT " is too fine for the Morton curve", D->ncell[0], D->ncell[1], D->ncell[2]);
  for (PetscInt k = 1; k < D->dim; k++)
    if (D->ncell[k] > D->ncell[axis]) axis = k;
  D->slab_order[0] = axis;
  for (PetscInt k = 0; k < D->dim; k++)
    if (k != axis) D->slab_order[t++] = k;
  PetscFunctionReturn(0);
}

static PetscErrorCode FreeLocalMap(HbsphDomain *D)
{
  PetscFunctionBeginUser;
  PetscCall(PetscFree3(D->own, D->own_curve, D->own_count));
  PetscCall(PetscFree2(D->ring, D->ring_owner));
  PetscCall(PetscFree(D->tgt_off));
  PetscCall(PetscFree(D->tgt));
  D->nown = D->nring = D->nnbr = 0;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCellMapDestroy(HbsphDomain *D)
{
  PetscFunctionBeginUser;
  PetscCall(FreeLocalMap(D));
  PetscCall(PetscFree2(D->dir_cell, D->dir_owner));
  PetscFunctionReturn(0);
}

/* The home block of the directory: its cells in curve order. The curve is fixed here, from D->ptype. */
static PetscErrorCode DirectorySetUp(HbsphDomain *D)
{
  PetscFunctionBeginUser;
  if (D->dir_cell) PetscFunctionReturn(0);
  D->curve_slab = (PetscBool)(D->ptype == HBSPH_PARTITION_SLAB);
  D->dir_start  = CurveStart(D, D->rank);
  D->ndir       = CurveStart(D, D->rank + 1) - D->dir_start;
  PetscCall(PetscMalloc2(D->ndir + 1, &D->dir_cell, D->ndir + 1, &D->dir_owner));
  if (D->curve_slab) {
    for (PetscInt s = 0; s < D->ndir; s++) {
      PetscInt idx = D->dir_start + s, ic[HBSPH_MAX_DIM] = {0, 0, 0};
      for (PetscInt t = D->dim - 1; t >= 0; t--) {
        const PetscInt k = D->slab_order[t];
        ic[k]            = idx % D->ncell[k];
        idx /= D->ncell[k];
      }
      D->dir_cell[s] = CellId(D, ic);
    }
  } else {
    const PetscInt o[HBSPH_MAX_DIM] = {0, 0, 0};
    PetscInt       n                = 0;
    MortonEnumerate(D, o, (PetscInt)1 << D->levels, 0, D->dir_start, D->dir_start + D->ndir, D->dir_cell, &n);
    PetscCheck(n == D->ndir, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Morton enumeration gave %" PetscInt_FMT " cells for a home block of %" PetscInt_FMT, n, D->ndir);
  }
  for (PetscInt s = 0; s < D->ndir; s++) D->dir_owner[s] = -1;
  PetscFunctionReturn(0);
}

static inline PetscInt DirectoryIndex(const HbsphDomain *D, PetscInt c)
{
  return HbsphCellCurveIndex(D, c) - D->dir_start;
}

PetscErrorCode HbsphCellMapLookup(HbsphDomain *D, PetscInt n, const PetscInt cells[], PetscMPIInt owner[])
{
  PetscInt    *u, nu = 0, nrecv, nback;
  PetscMPIInt *uowner, *dest, *recvrank;
  PetscReal   *rec, *recv, *ans, *back;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(n + 1, &u));
  for (PetscInt i = 0; i < n; i++) {
    owner[i] = HbsphCellKnownOwner(D, cells[i]);
    if (owner[i] < 0) u[nu++] = cells[i];
  }
  PetscCall(PetscSortRemoveDupsInt(&nu, u));
  D->n_queries += nu;
  PetscCall(PetscMalloc3(nu + 1, &uowner, nu + 1, &dest, nu + 1, &rec));
  for (PetscInt k = 0; k < nu; k++) {
    dest[k]   = HbsphCellHome(D, u[k]);
    rec[k]    = (PetscReal)u[k];
    uowner[k] = dest[k] == D->rank ? D->dir_owner[DirectoryIndex(D, u[k])] : -1;
  }
  PetscCall(HbsphExchangeSend(D->comm, D->rank, nu, dest, 1, rec, &nrecv, &recv, &recvrank));
  PetscCall(PetscMalloc1(2 * nrecv + 1, &ans));
  for (PetscInt q = 0; q < nrecv; q++) {
    const PetscInt c = (PetscInt)recv[q], s = DirectoryIndex(D, c);
    PetscCheck(s >= 0 && s < D->ndir, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Cell %" PetscInt_FMT " asked of a rank that is not its home", c);
    ans[2 * q]     = (PetscReal)c;
    ans[2 * q + 1] = (PetscReal)D->dir_owner[s];
  }
  PetscCall(HbsphExchangeSend(D->comm, D->rank, nrecv, recvrank, 2, ans, &nback, &back, NULL));
  for (PetscInt q = 0; q < nback; q++) {
    PetscInt k;
    PetscCall(PetscFindInt((PetscInt)back[2 * q], nu, u, &k));
    PetscCheck(k >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Directory answer for a cell not asked");
    uowner[k] = (PetscMPIInt)back[2 * q + 1];
  }
  for (PetscInt i = 0; i < n; i++)
    if (owner[i] < 0) {
      PetscInt k;
      PetscCall(PetscFindInt(cells[i], nu, u, &k));
      owner[i] = uowner[k];
      PetscCheck(owner[i] >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Cell %" PetscInt_FMT " has no owner in the directory", cells[i]);
    }
  PetscCall(PetscFree(back));
  PetscCall(PetscFree(ans));
  PetscCall(PetscFree(recv));
  PetscCall(PetscFree(recvrank));
  PetscCall(PetscFree3(uowner, dest, rec));
  PetscCall(PetscFree(u));
  PetscFunctionReturn(0);
}

/* Own cells, ring, curve order and ghost targets from the directory (collective). */
static PetscErrorCode Establish(HbsphDomain *D)
{
  PetscInt     nrecv, nkeep = 0, ncand = 0, capc, *cand, *curve, *perm, capt, nt = 0;
  PetscReal   *rec, *recv;
  PetscMPIInt *ranks;

  PetscFunctionBeginUser;
  PetscCall(FreeLocalMap(D));
  /* own cells: each home tells the owners of its block's cells */
  PetscCall(PetscMalloc1(D->ndir + 1, &rec));
  for (PetscInt s = 0; s < D->ndir; s++) {
    rec[s] = (PetscReal)D->dir_cell[s];
    if (D->dir_owner[s] == D->rank) nkeep++;
  }
  PetscCall(HbsphExchangeSend(D->comm, D->rank, D->ndir, D->dir_owner, 1, rec, &nrecv, &recv, NULL));
  D->nown = nkeep + nrecv;
  PetscCall(PetscMalloc3(D->nown + 1, &D->own, D->nown + 1, &D->own_curve, D->nown + 1, &D->own_count));
  nkeep = 0;
  for (PetscInt s = 0; s < D->ndir; s++)
    if (D->dir_owner[s] == D->rank) D->own[nkeep++] = D->dir_cell[s];
  for (PetscInt q = 0; q < nrecv; q++) D->own[nkeep + q] = (PetscInt)recv[q];
  PetscCall(PetscSortInt(D->nown, D->own));
  PetscCall(PetscArrayzero(D->own_count, D->nown));
  PetscCall(PetscFree(recv));
  PetscCall(PetscFree(rec));

  /* ring: the neighbours of own cells that are not own, and their owners from the directory */
  capc = 8 * (D->nown + 1);
  PetscCall(PetscMalloc1(capc, &cand));
  for (PetscInt k = 0; k < D->nown; k++) {
    PetscInt nb[27], w[27][HBSPH_MAX_DIM];
    const PetscInt n = HbsphCellNeighbours(D, D->own[k], nb, w);
    for (PetscInt q = 0; q < n; q++) {
      if (HbsphCellOwnIndex(D, nb[q]) >= 0) continue;
      if (ncand == capc) {
        capc *= 2;
        PetscCall(PetscRealloc(capc * sizeof(PetscInt), &cand));
      }
      cand[ncand++] = nb[q];
    }
  }
  PetscCall(PetscSortRemoveDupsInt(&ncand, cand));
  PetscCall(PetscMalloc2(ncand + 1, &D->ring, ncand + 1, &D->ring_owner));
  PetscCall(PetscArraycpy(D->ring, cand, ncand));
  PetscCall(PetscFree(cand));
  PetscCall(HbsphCellMapLookup(D, ncand, D->ring, D->ring_owner)); /* nring is still 0: every ring cell is asked of its home */
  D->nring = ncand;

  /* curve order of the own cells */
  PetscCall(PetscMalloc2(D->nown + 1, &curve, D->nown + 1, &perm));
  for (PetscInt k = 0; k < D->nown; k++) {
    curve[k] = HbsphCellCurveIndex(D, D->own[k]);
    perm[k]  = k;
  }
  PetscCall(PetscSortIntWithArray(D->nown, curve, perm));
  for (PetscInt q = 0; q < D->nown; q++) D->own_curve[perm[q]] = q;
  PetscCall(PetscFree2(curve, perm));

  /* ghost targets of each own cell: the (rank, image) pairs owning its neighbours, but not this rank unshifted */
  capt = D->nown + 16;
  PetscCall(PetscMalloc1(D->nown + 1, &D->tgt_off));
  PetscCall(PetscMalloc1(capt, &D->tgt));
  D->tgt_off[0] = 0;
  for (PetscInt k = 0; k < D->nown; k++) {
    PetscInt nb[27], w[27][HBSPH_MAX_DIM];
    const PetscInt n = HbsphCellNeighbours(D, D->own[k], nb, w);
    for (PetscInt q = 0; q < n; q++) {
      const PetscMPIInt r   = HbsphCellKnownOwner(D, nb[q]);
      PetscBool         dup = PETSC_FALSE;
      PetscCheck(r >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Ring cell %" PetscInt_FMT " without owner", nb[q]);
      if (r == D->rank && !w[q][0] && !w[q][1] && !w[q][2]) continue;
      for (PetscInt t = D->tgt_off[k]; t < nt && !dup; t++) dup = (PetscBool)(D->tgt[t].rank == r && D->tgt[t].wrap[0] == w[q][0] && D->tgt[t].wrap[1] == w[q][1] && D->tgt[t].wrap[2] == w[q][2]);
      if (dup) continue;
      if (nt == capt) {
        capt *= 2;
        PetscCall(PetscRealloc(capt * sizeof(HbsphGhostTarget), &D->tgt));
      }
      D->tgt[nt].rank = r;
      for (PetscInt c = 0; c < HBSPH_MAX_DIM; c++) D->tgt[nt].wrap[c] = w[q][c];
      nt++;
    }
    D->tgt_off[k + 1] = nt;
  }

  /* neighbour ranks */
  PetscCall(PetscMalloc1(D->nring + 1, &ranks));
  PetscCall(PetscArraycpy(ranks, D->ring_owner, D->nring));
  PetscCall(PetscSortMPIInt(D->nring, ranks));
  D->nnbr = 0;
  for (PetscInt k = 0; k < D->nring; k++)
    if (k == 0 || ranks[k] != ranks[k - 1]) D->nnbr++;
  PetscCall(PetscFree(ranks));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCellMapSetHome(HbsphDomain *D)
{
  PetscFunctionBeginUser;
  PetscCall(DirectorySetUp(D));
  for (PetscInt s = 0; s < D->ndir; s++) D->dir_owner[s] = D->rank;
  PetscCall(Establish(D));
  PetscFunctionReturn(0);
}

/* Directory entries (cell, owner) sent to the cells' homes and entered there. */
static PetscErrorCode DirectoryUpdate(HbsphDomain *D, PetscInt n, const PetscInt cells[], const PetscMPIInt owner[])
{
  PetscMPIInt *dest;
  PetscReal   *rec, *recv;
  PetscInt     nrecv;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc2(n + 1, &dest, 2 * n + 1, &rec));
  for (PetscInt i = 0; i < n; i++) {
    dest[i]        = HbsphCellHome(D, cells[i]);
    rec[2 * i]     = (PetscReal)cells[i];
    rec[2 * i + 1] = (PetscReal)owner[i];
    if (dest[i] == D->rank) D->dir_owner[DirectoryIndex(D, cells[i])] = owner[i];
  }
  PetscCall(HbsphExchangeSend(D->comm, D->rank, n, dest, 2, rec, &nrecv, &recv, NULL));
  for (PetscInt q = 0; q < nrecv; q++) {
    const PetscInt s = DirectoryIndex(D, (PetscInt)recv[2 * q]);
    PetscCheck(s >= 0 && s < D->ndir, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Directory entry sent to a rank that is not its home");
    D->dir_owner[s] = (PetscMPIInt)recv[2 * q + 1];
  }
  PetscCall(PetscFree(recv));
  PetscCall(PetscFree2(dest, rec));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCellMapSetOwners(HbsphDomain *D, const PetscMPIInt newowner[])
{
  PetscInt *cells;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc1(D->nown + 1, &cells));
  PetscCall(PetscArraycpy(cells, D->own, D->nown));
  PetscCall(DirectoryUpdate(D, D->nown, cells, newowner));
  PetscCall(PetscFree(cells));
  PetscCall(Establish(D));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCellMapGetOwnerVec(HbsphDomain *D, Vec *owner)
{
  const PetscInt rstart = HbsphCellIdBlockStart(D, D->rank), nloc = HbsphCellIdBlockStart(D, D->rank + 1) - rstart;
  PetscMPIInt   *dest;
  PetscReal     *rec, *recv;
  PetscScalar   *a;
  PetscInt       nrecv;

  PetscFunctionBeginUser;
  PetscCall(VecCreateMPI(D->comm, nloc, D->ncells, owner));
  PetscCall(VecGetArray(*owner, &a));
  PetscCall(PetscMalloc2(D->ndir + 1, &dest, 2 * D->ndir + 1, &rec));
  for (PetscInt s = 0; s < D->ndir; s++) {
    dest[s]        = CellIdBlockRank(D, D->dir_cell[s]);
    rec[2 * s]     = (PetscReal)D->dir_cell[s];
    rec[2 * s + 1] = (PetscReal)D->dir_owner[s];
    if (dest[s] == D->rank) a[D->dir_cell[s] - rstart] = (PetscScalar)D->dir_owner[s];
  }
  PetscCall(HbsphExchangeSend(D->comm, D->rank, D->ndir, dest, 2, rec, &nrecv, &recv, NULL));
  for (PetscInt q = 0; q < nrecv; q++) a[(PetscInt)recv[2 * q] - rstart] = recv[2 * q + 1];
  PetscCall(VecRestoreArray(*owner, &a));
  PetscCall(PetscFree(recv));
  PetscCall(PetscFree2(dest, rec));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphCellMapSetFromOwnerVec(HbsphDomain *D, Vec owner)
{
  const PetscScalar *a;
  PetscInt           rstart, rend, n, bad = 0;
  PetscInt          *cells;
  PetscMPIInt       *own;

  PetscFunctionBeginUser;
  PetscCall(VecGetSize(owner, &n));
  PetscCheck(n == D->ncells, D->comm, PETSC_ERR_USER_INPUT, "The cell map holds %" PetscInt_FMT " cells, this run's grid has %" PetscInt_FMT, n, D->ncells);
  PetscCall(DirectorySetUp(D));
  PetscCall(VecGetOwnershipRange(owner, &rstart, &rend));
  PetscCall(VecGetArrayRead(owner, &a));
  PetscCall(PetscMalloc2(rend - rstart + 1, &cells, rend - rstart + 1, &own));
  for (PetscInt c = rstart; c < rend; c++) {
    const PetscReal v  = PetscRealPart(a[c - rstart]);
    const PetscBool ok = (PetscBool)(v >= 0 && v < D->size && v == PetscFloorReal(v));
    if (!ok) bad++;
    cells[c - rstart] = c;
    own[c - rstart]   = ok ? (PetscMPIInt)v : 0;
  }
  PetscCall(VecRestoreArrayRead(owner, &a));
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPIU_INT, MPI_SUM, D->comm));
  PetscCheck(!bad, D->comm, PETSC_ERR_USER_INPUT, "The cell map (/owner) names %" PetscInt_FMT " owner(s) outside the ranks [0, %d) of this run", bad, D->size);
  PetscCall(DirectoryUpdate(D, rend - rstart, cells, own));
  PetscCall(PetscFree2(cells, own));
  for (PetscInt s = 0; s < D->ndir; s++) PetscCheck(D->dir_owner[s] >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Cell %" PetscInt_FMT " received no owner", D->dir_cell[s]);
  PetscCall(Establish(D));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphDomainMapBytes(const HbsphDomain *D, PetscInt64 *bytes)
{
  PetscFunctionBeginUser;
  *bytes = (PetscInt64)D->nown * (3 * sizeof(PetscInt)) + (PetscInt64)D->nring * (sizeof(PetscInt) + sizeof(PetscMPIInt)) + (PetscInt64)(D->nown + 1) * sizeof(PetscInt) +
           (PetscInt64)(D->nown ? D->tgt_off[D->nown] : 0) * sizeof(HbsphGhostTarget) + (PetscInt64)D->ndir * (sizeof(PetscInt) + sizeof(PetscMPIInt));
  PetscFunctionReturn(0);
}
