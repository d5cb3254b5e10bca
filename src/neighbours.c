/* Cell-linked lists over the local particles (owned + ghosts), cells of width `reach`. */
#include <hbsph/neighbours.h>
#include <hbsph/log_events.h>

PetscErrorCode HbsphNeighboursCreate(PetscReal reach, HbsphNeighbours **N)
{
  PetscFunctionBeginUser;
  PetscCall(PetscNew(N));
  (*N)->reach = reach;
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphNeighboursDestroy(HbsphNeighbours **N)
{
  PetscFunctionBeginUser;
  if (!*N) PetscFunctionReturn(0);
  PetscCall(PetscFree((*N)->offset));
  PetscCall(PetscFree((*N)->idx));
  PetscCall(PetscFree((*N)->F));
  PetscCall(PetscFree((*N)->act));
  PetscCall(PetscFree2((*N)->scratch, (*N)->scratch_cell));
  PetscCall(PetscFree((*N)->cell));
  PetscCall(PetscFree((*N)->cell_start));
  PetscCall(PetscFree((*N)->cell_particles));
  PetscCall(PetscFree(*N));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphNeighboursBuild(HbsphNeighbours *N, const HbsphParticles *P)
{
  const PetscInt  d = P->dim, nloc = P->n_owned + P->n_ghost;
  const PetscReal r2max = N->reach * N->reach;
  PetscReal       lo[HBSPH_MAX_DIM] = {0, 0, 0}, hi[HBSPH_MAX_DIM] = {0, 0, 0}, w;
  PetscInt        nc[HBSPH_MAX_DIM] = {1, 1, 1}, ncells = 1, *cellof, nnb = 1;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_NEIGHBOURS, 0, 0, 0, 0));
  for (PetscInt k = 0; k < d; k++) {
    lo[k] = PETSC_MAX_REAL;
    hi[k] = PETSC_MIN_REAL;
    nnb *= 3;
  }
  for (PetscInt i = 0; i < nloc; i++)
    for (PetscInt k = 0; k < d; k++) {
      lo[k] = PetscMin(lo[k], P->x[i * d + k]);
      hi[k] = PetscMax(hi[k], P->x[i * d + k]);
    }
  /* Cells of width >= reach; widen them if a stray particle would make the grid huge. */
  w = N->reach;
  for (;;) {
    ncells = 1;
    for (PetscInt k = 0; k < d; k++) {
      nc[k] = nloc ? (PetscInt)PetscFloorReal((hi[k] - lo[k]) / w) + 1 : 1;
      ncells *= nc[k];
    }
    if (ncells <= 4 * nloc + 64) break;
    w *= 2.0;
  }
  if (ncells + 1 > N->ncap_cells) {
    PetscCall(PetscFree(N->cell_start));
    N->ncap_cells = 2 * (ncells + 1);
    PetscCall(PetscMalloc1(N->ncap_cells, &N->cell_start));
  }
  if (nloc > N->npart_cap) {
    PetscCall(PetscFree(N->cell_particles));
    N->npart_cap = 2 * nloc;
    PetscCall(PetscMalloc1(N->npart_cap, &N->cell_particles));
  }
  PetscCall(PetscMalloc1(nloc, &cellof));
  PetscCall(PetscArrayzero(N->cell_start, ncells + 1));
  for (PetscInt i = 0; i < nloc; i++) {
    PetscInt c = 0;
    for (PetscInt k = d - 1; k >= 0; k--) c = c * nc[k] + PetscMin(nc[k] - 1, (PetscInt)((P->x[i * d + k] - lo[k]) / w));
    cellof[i] = c;
    N->cell_start[c + 1]++;
  }
  for (PetscInt c = 0; c < ncells; c++) N->cell_start[c + 1] += N->cell_start[c];
  for (PetscInt i = 0; i < nloc; i++) N->cell_particles[N->cell_start[cellof[i]]++] = i;
  for (PetscInt c = ncells; c > 0; c--) N->cell_start[c] = N->cell_start[c - 1];
  N->cell_start[0] = 0;

  /* Rows for owned particles, in index order; columns in cell order. */
  if (P->n_owned + 1 > N->n + 1 || !N->offset) {
    PetscCall(PetscFree(N->offset));
    PetscCall(PetscFree(N->act));
    PetscCall(PetscMalloc1(P->n_owned + 1, &N->offset));
    PetscCall(PetscMalloc1(P->n_owned + 1, &N->act));
  }
  N->n         = P->n_owned;
  N->offset[0] = 0;
  for (PetscInt i = 0; i < P->n_owned; i++) {
    PetscInt ic[HBSPH_MAX_DIM] = {0, 0, 0}, c = cellof[i];
    for (PetscInt k = 0; k < d; k++) {
      ic[k] = c % nc[k];
      c /= nc[k];
    }
    const PetscReal *xi = &P->x[i * d];
    PetscInt         cnt = N->offset[i];
    const PetscBool  wall_row = (PetscBool)!HbsphIsFluid(P, i); /* a wall's row lists its fluid neighbours only */
    for (PetscInt o = 0; o < nnb; o++) {
      PetscInt  jc = 0, oo = o, mult = 1;
      PetscBool ok = PETSC_TRUE;
      for (PetscInt k = 0; k < d; k++, oo /= 3) {
        const PetscInt j = ic[k] + (oo % 3) - 1;
        if (j < 0 || j >= nc[k]) ok = PETSC_FALSE;
        jc += j * mult;
        mult *= nc[k];
      }
      if (!ok) continue;
      for (PetscInt q = N->cell_start[jc]; q < N->cell_start[jc + 1]; q++) {
        const PetscInt   j  = N->cell_particles[q];
        const PetscReal *xj = &P->x[j * d];
        PetscReal        r2 = 0.0;
        if (j == i || (wall_row && !HbsphIsFluid(P, j))) continue;
        for (PetscInt k = 0; k < d; k++) r2 += (xi[k] - xj[k]) * (xi[k] - xj[k]);
        if (r2 >= r2max) continue;
        if (cnt >= N->capacity) {
          N->capacity = PetscMax(2 * N->capacity, 1024);
          PetscCall(PetscRealloc(N->capacity * sizeof(PetscInt), &N->idx));
          PetscCall(PetscRealloc(N->capacity * sizeof(unsigned char), &N->cell));
        }
        N->cell[cnt]  = (unsigned char)o;
        N->idx[cnt++] = j;
      }
    }
    N->offset[i + 1] = cnt;
    N->act[i]        = cnt; /* until UpdateKernel partitions the row */
  }
  PetscCall(PetscFree(cellof));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_NEIGHBOURS, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* F(r_ij) for every pair at the current positions: positions change once per step, while the pair loops
   (density gradient, continuity, pressure, shear rate, viscous term, every residual of the implicit
   solve) run many times, so the square root and the kernel polynomial are evaluated once per step. Each
   row is partitioned at the same time, pairs within the support first (act[i]), branch-free: every pair
   is written to both places and the counters advance by the test's outcome. That pass runs only on the
   rows where a pair entered or left the support since the last call, with the F of a first pass over the
   row; on the others (nearly all, most
   steps) F is written in place and the partition stands (callgrind, 81 rows, 30 explicit steps: the kernel
   update's instructions 708 M -> 500 M; 3D, 21 rows, 20 steps: -4%). */
/* A row's pairs within the support back in the order of the build (neighbour cell, then index), F along:
   insertion sort, after a change of the row's support in which the pairs kept are in order and those that
   entered follow in order, so it is a merge. */
static inline void SortPairs(PetscInt *restrict idx, unsigned char *restrict cell, PetscReal *restrict F, PetscInt n)
{
  for (PetscInt a = 1; a < n; a++) {
    const PetscInt      j = idx[a];
    const unsigned char o = cell[a];
    const PetscReal     f = F[a];
    PetscInt            b = a;
    for (; b > 0 && (cell[b - 1] > o || (cell[b - 1] == o && idx[b - 1] > j)); b--) {
      idx[b]  = idx[b - 1];
      cell[b] = cell[b - 1];
      F[b]    = F[b - 1];
    }
    idx[b]  = j;
    cell[b] = o;
    F[b]    = f;
  }
}

HBSPH_INLINE void UpdateKernelLoop(const PetscInt d, HbsphNeighbours *N, const HbsphParticles *P, const HbsphKernel *kernel)
{
  /* HbsphKernelF without its branch (1 - q/2 clipped at 0 beyond the support) and with the constants and
     pointers in locals: the stores to F could otherwise alias them and force reloads every pair */
  const PetscReal *restrict x      = P->x;
  PetscInt *restrict        idx    = N->idx;
  const PetscInt *restrict  offset = N->offset;
  PetscReal *restrict       F      = N->F;
  PetscInt *restrict        act    = N->act;
  PetscInt *restrict        out    = N->scratch;
  unsigned char *restrict   cell   = N->cell, *restrict outc = N->scratch_cell;
  const PetscReal           half_invh = 0.5 / kernel->h, c = -5.0 * kernel->alpha / (kernel->h * kernel->h);
  const PetscInt            n         = N->n;

  for (PetscInt i = 0; i < n; i++) {
    PetscReal      xi[HBSPH_MAX_DIM];
    const PetscInt start = offset[i], end = offset[i + 1], aprev = act[i];
    PetscInt       w     = start; /* pairs within the support so far; q - w outside */
    PetscInt       flips = 0;     /* pairs that entered or left the support since the last call */
    for (PetscInt k = 0; k < d; k++) xi[k] = x[i * d + k];
    /* First F in place, counting the pairs whose side of the support changed: none (most rows, most
       steps), and the row's partition stands as it is, F included (beyond act[i] c t^3 = -0 as below) */
    for (PetscInt q = start; q < end; q++) {
      const PetscReal *xj = &x[idx[q] * d];
      PetscReal        r2 = 0.0;
      for (PetscInt k = 0; k < d; k++) r2 += (xi[k] - xj[k]) * (xi[k] - xj[k]);
      const PetscReal t = PetscMax(1.0 - half_invh * PetscSqrtReal(r2), 0.0);
      F[q]              = c * t * t * t;
      flips += (t > 0.0) != (q < aprev);
    }
    if (!flips) continue;
    /* the partition, moving each pair's F of the pass above along with it (within the support: F != 0, i.e.
       t > 0 unless c t^3 underflows, act[i]'s meaning) */
    for (PetscInt q = start; q < end; q++) {
      const PetscInt      j = idx[q];
      const unsigned char o = cell[q];
      const PetscReal     f = F[q];
      idx[w]      = j; /* w <= q: this slot has been read */
      cell[w]     = o;
      F[w]        = f;
      out[q - w]  = j;
      outc[q - w] = o;
      w += f != 0.0;
    }
    act[i] = w;
    for (PetscInt k = 0; k < end - w; k++) {
      idx[w + k]  = out[k];
      cell[w + k] = outc[k];
      F[w + k]    = c * 0.0; /* as computed: -0 */
    }
    SortPairs(&idx[start], &cell[start], &F[start], w - start);
  }
}

PetscErrorCode HbsphNeighboursUpdateKernel(HbsphNeighbours *N, const HbsphParticles *P, const HbsphKernel *kernel)
{
  const PetscInt npairs = N->offset[N->n];
  PetscInt       maxrow = 0;

  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_NEIGHBOURS, 0, 0, 0, 0));
  if (npairs > N->capF) {
    PetscCall(PetscFree(N->F));
    N->capF = PetscMax(npairs, N->capacity);
    PetscCall(PetscMalloc1(N->capF, &N->F));
  }
  for (PetscInt i = 0; i < N->n; i++) maxrow = PetscMax(maxrow, N->offset[i + 1] - N->offset[i]);
  if (maxrow + 1 > N->capscratch) {
    PetscCall(PetscFree2(N->scratch, N->scratch_cell));
    N->capscratch = 2 * (maxrow + 1);
    PetscCall(PetscMalloc2(N->capscratch, &N->scratch, N->capscratch, &N->scratch_cell));
  }
  HBSPH_DIM_DISPATCH(P->dim, UpdateKernelLoop, N, P, kernel);
  N->kernel_state++;
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_NEIGHBOURS, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphNeighboursCountPairs(const HbsphNeighbours *N, const HbsphParticles *P, MPI_Comm comm, PetscInt64 pairs[2])
{
  PetscInt64 loc[2] = {N->offset ? N->offset[N->n] : 0, N->offset ? N->offset[PetscMin(P->n_fluid, N->n)] : 0};

  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Allreduce(loc, pairs, 2, MPIU_INT64, MPI_SUM, comm));
  PetscFunctionReturn(0);
}
