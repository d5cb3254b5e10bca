/* The linearised implicit viscous step, PHYSICS.md "Viscous step": the scalar Picard matrix and the exact
   Jacobian (include/hbsph/viscous_linear.h),
     dF/du = A(mu) (x) I_d [+ N] + C S diag(d mu/d gd) E,
   N the free-slip walls' normal pair terms, d x d per fluid row (below, nslip).
   The Picard operator acts on every velocity component alike, so it is assembled once as a scalar matrix
   over the fluid particles, As (n_fluid x n_fluid), and applied to the interlaced velocity vector as the
   MAIJ matrix As (x) I_d: d times less assembly and d^2 times less matrix memory than the interlaced
   matrix, and the preconditioner (AMG) is built on As. As is created per layout from its CSR arrays (split
   into the diagonal and off-diagonal blocks, MatCreateMPIAIJWithSplitArrays), which this module keeps:
   every assembly writes the values of each pair straight into them (the slot of every pair found once per
   layout), so an assembly costs one pass over the pairs and no MatSetValues.
   The exact Jacobian is kept factored as coefficients per pair, in neighbour-list order: e_ij (the rows of
   E), c_ij (the columns of C) and the Shepard weights of the walls (S); a product with it is three light
   passes over the pairs with halo refreshes in between (E x, the wall average of S, C z) plus As x, and no
   residual evaluation. Its two-ring product is assembled on request (HbsphViscousJacobianGetAssembled) for
   tests and -snes_test_jacobian.
   The operator options with the pair shear rate (HbsphOperatorsHaveExactJacobian) have an exact Jacobian of
   their own: with frozen pair viscosities the residual is linear, its matrix the Picard matrix (ctest
   mpi_terms_accurate_*), and the pair viscosity adds
     dF_i = -theta dt w_i sum_j K_ij w_ij (d mu/d gd)_ij (d gd_ij/d G_ij : dG_ij) du_ij
            [+ theta dt w_i (d mu/d gd)_i (d gd_i/d G_i : dG_i) G_i s1_i, -visc_operator consistent],
   dG_ij the change of the pair's midpoint gradient, a linear function of the changes of u_i, u_j, G_i and
   G_j (HbsphViscousPairKinematics), dG_i = dS_i R_i of the change of u over i's neighbours: the two-ring
   stencil, applied as a product without assembling it. Kept per pair: K_ij w_ij (d mu/d gd)_ij; per
   particle the velocity and gradients of the linearisation point; a product is As x, one pass for the
   gradients of x, two halo refreshes (x and its gradients), and one pass over the pairs (no pow(), no
   residual); for a Newtonian fluid (every coefficient zero) As x alone. SNES asks for the Jacobian at the point
   of its last residual (after the line search), so each residual records its c_ij and K_ij w_ij (d mu/d gd)_ij
   (2 reals per pair, -visc_pair_record) and an assembly there reads them: no pair shear rates and no pow()
   of the rheology a second time, the same values bitwise (ctest run_pair_record_off_ny21). */
#include <hbsph/viscous_terms.h>
#include <hbsph/shear.h>
#include <hbsph/viscous_linear.h>

struct _n_HbsphViscousJacobian {
  HbsphSim  sim;
  PetscBool exact;  /* the exact Jacobian's coefficients are wanted */
  PetscInt  fstart; /* first global fluid row of this rank */
  /* As and its CSR arrays: diagonal block (ai, aj local columns, av) and off-diagonal block (oi, oj, ov) */
  Mat          As, A;
  PetscInt    *ai, *aj, *oi, *oj;
  PetscScalar *av, *ov;
  PetscInt    *slot;  /* per pair of a fluid row: its value's index in av (>= 0) or -1 - index in ov (walls: unused) */
  PetscInt64   slot_state; /* the neighbour lists' kernel_state the slots were found at (UpdateKernel reorders rows) */
  PetscInt    *sdiag; /* per fluid row: the index of its diagonal in av */
  /* the exact Jacobian's coefficients */
  PetscReal *e, *c;         /* d per pair of the fluid rows */
  PetscReal *eself, *cself; /* d per fluid particle: the coefficients of the particle itself */
  PetscReal *dmu;           /* per fluid particle */
  PetscReal *s;             /* per pair of the wall rows: Shepard weight of the fluid neighbour */
  PetscReal *xw, *zw;       /* work: a velocity direction (d per local particle) and the viscosity change it makes (1 per local particle) */
  /* the exact Jacobian of the operator options (ops): per pair of the fluid rows K_ij w_ij (d mu/d gd)_ij;
     per local particle the linearisation point's velocity and gradients, and the gradients of a direction */
  PetscBool  ops, ops_viscous; /* ops_viscous: some pair viscosity depends on the shear rate (on any rank) */
  PetscReal *gq, *ulin, *Glin, *dG;
  /* the residual's record of the operator options' pair terms (HbsphComputeViscousAccelerationRecord): per
     pair of the fluid rows within the support c_ij = K_ij w_ij mu_ij and K_ij w_ij (d mu/d gd)_ij; an
     assembly at the residual's point reads them instead of evaluating the pair shear rates and the rheology
     again (-visc_pair_record) */
  PetscBool  record;
  PetscReal *rc, *rgq;
  PetscInt   cap_pairs, cap_local;
  PetscBool  merged; /* some row lists a neighbour twice (two periodic images in reach): the product takes A x from As */
  /* free-slip walls (HBSPH_KIND_SLIP_WALL; a scene with them, sim->slip_walls): their pair terms -c_ij n n^T u_i are not
     scalar, so As leaves them out, and the Picard operator (a shell A + N, viscous_solver.c) and the exact
     Jacobian's product and assembly add N_i = theta dt w_i sum_slip c_ij n_j n_j^T (plus, with G-dependent
     residuals, their part of G_i tau'_i), d x d per fluid row (allocated only for such scenes) */
  PetscReal *nslip;
  PetscInt   cap_nslip;
};

/* Add the free-slip wall pair (c: its Picard coefficient theta dt w_i K_ij mu_ij) to N_i. */
static inline void SlipAdd(PetscInt d, HbsphViscousJacobian jac, PetscInt i, PetscInt j, PetscReal c)
{
  const PetscReal *n = &jac->sim->P->wnormal[j * d];
  for (PetscInt a = 0; a < d; a++)
    for (PetscInt b = 0; b < d; b++) jac->nslip[i * d * d + a * d + b] += c * n[a] * n[b];
}

/* y_i += N_i x_i over the fluid rows (x, y: d per fluid particle) */
static void SlipMult(PetscInt d, HbsphViscousJacobian jac, const PetscScalar *x, PetscScalar *y)
{
  if (!jac->nslip) return;
  for (PetscInt i = 0; i < jac->sim->P->n_fluid; i++)
    for (PetscInt a = 0; a < d; a++)
      for (PetscInt b = 0; b < d; b++) y[i * d + a] += jac->nslip[i * d * d + a * d + b] * x[i * d + b];
}

static PetscErrorCode SlipZero(HbsphViscousJacobian jac)
{
  PetscFunctionBeginUser;
  if (jac->nslip) PetscCall(PetscArrayzero(jac->nslip, jac->sim->P->dim * jac->sim->P->dim * jac->sim->P->n_fluid));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousJacobianCreate(HbsphSim sim, PetscBool exact, HbsphViscousJacobian *jac)
{
  PetscFunctionBeginUser;
  PetscCall(PetscNew(jac));
  (*jac)->sim   = sim;
  (*jac)->exact = exact;
  (*jac)->ops   = (PetscBool)(exact && !HbsphOperatorsArePaper(sim));
  PetscFunctionReturn(0);
}

/* Keep the residual's pair terms for an assembly at its point (the operator options' exact Jacobian only:
   2 reals per pair); before HbsphViscousJacobianSetUp. */
PetscErrorCode HbsphViscousJacobianSetRecord(HbsphViscousJacobian jac, PetscBool record)
{
  PetscFunctionBeginUser;
  PetscCheck(!jac->cap_pairs, jac->sim->comm, PETSC_ERR_ORDER, "HbsphViscousJacobianSetRecord() must come before HbsphViscousJacobianSetUp()");
  jac->record = (PetscBool)(record && jac->ops);
  PetscFunctionReturn(0);
}

/* Is the residual's record kept (the operator options' exact Jacobian with HbsphViscousJacobianSetRecord)? */
PetscErrorCode HbsphViscousJacobianGetRecord(HbsphViscousJacobian jac, PetscBool *record)
{
  PetscFunctionBeginUser;
  *record = jac->record;
  PetscFunctionReturn(0);
}

/* The arrays a residual records c_ij and K_ij w_ij (d mu/d gd)_ij into, per pair of the fluid rows within the
   support (NULL, NULL: no record kept). Whether they hold the particles' present state is the caller's to
   know (the viscous solver's loaded velocity), and it says so to HbsphViscousJacobianAssembleExact. */
PetscErrorCode HbsphViscousJacobianGetRecordArrays(HbsphViscousJacobian jac, PetscReal **c, PetscReal **gq)
{
  PetscFunctionBeginUser;
  *c  = jac->record ? jac->rc : NULL;
  *gq = jac->record ? jac->rgq : NULL;
  PetscFunctionReturn(0);
}

static PetscErrorCode DestroyMatrices(HbsphViscousJacobian jac)
{
  PetscFunctionBeginUser;
  PetscCall(MatDestroy(&jac->A));
  PetscCall(MatDestroy(&jac->As)); /* before its arrays */
  PetscCall(PetscFree4(jac->ai, jac->aj, jac->oi, jac->oj));
  PetscCall(PetscFree2(jac->av, jac->ov));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousJacobianDestroy(HbsphViscousJacobian *jac)
{
  HbsphViscousJacobian J = *jac;

  PetscFunctionBeginUser;
  if (!J) PetscFunctionReturn(0);
  PetscCall(DestroyMatrices(J));
  PetscCall(PetscFree2(J->slot, J->sdiag));
  PetscCall(PetscFree3(J->e, J->c, J->s));
  PetscCall(PetscFree5(J->eself, J->cself, J->dmu, J->xw, J->zw));
  PetscCall(PetscFree4(J->gq, J->ulin, J->Glin, J->dG));
  PetscCall(PetscFree2(J->rc, J->rgq));
  PetscCall(PetscFree(J->nslip));
  PetscCall(PetscFree(*jac));
  PetscFunctionReturn(0);
}

/* The sorted, merged columns of fluid row i of As (its fluid neighbours and itself) with, per entry, the
   list position q of the pair (-1 for the diagonal); returns the number of distinct columns in *n. */
static PetscErrorCode PicardRow(HbsphViscousJacobian jac, PetscInt i, PetscInt col[], PetscInt pair[], PetscInt *n)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  PetscInt        m   = 0;

  PetscFunctionBeginUser;
  for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
    if (P->row[sim->N->idx[q]] < 0) continue;
    col[m]    = P->row[sim->N->idx[q]];
    pair[m++] = q;
  }
  col[m]    = jac->fstart + i;
  pair[m++] = -1;
  PetscCall(PetscSortIntWithArray(m, col, pair));
  *n = m;
  PetscFunctionReturn(0);
}

/* Numbering, the CSR arrays of As with the slot of every pair, and work space for the current lists. A
   neighbour listed twice in a row (seen through two periodic images) shares one slot. */
PetscErrorCode HbsphViscousJacobianSetUp(HbsphViscousJacobian jac)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d = P->dim, nf = P->n_fluid, no = P->n_owned, nloc = P->n_owned + P->n_ghost;
  const PetscInt *off    = sim->N->offset;
  const PetscInt  npairs = off[no];
  PetscInt        fend, maxrow = 0, nd = 0, nod = 0, *col, *pair;

  PetscFunctionBeginUser;
  PetscCall(DestroyMatrices(jac));
  PetscCallMPI(MPI_Scan(&nf, &fend, 1, MPIU_INT, MPI_SUM, sim->comm));
  jac->fstart = fend - nf;
  jac->merged = PETSC_FALSE;
  for (PetscInt i = 0; i < nloc; i++) P->row[i] = -1;
  for (PetscInt i = 0; i < nf; i++) P->row[i] = jac->fstart + i;
  PetscCall(HbsphHaloUpdateInt(sim->D, P, P->row));
  if (npairs > jac->cap_pairs || nloc > jac->cap_local) {
    /* an eighth of headroom (rebuilds change the counts by a few per cent; twice as much cost 1.4 KiB per
       particle of the exact Jacobian's pair arrays in 2D, bash scripts/bench_memory.sh) */
    jac->cap_pairs = PetscMax(jac->cap_pairs, npairs + npairs / 8 + 1);
    jac->cap_local = PetscMax(jac->cap_local, nloc + nloc / 8 + 1);
    PetscCall(PetscFree2(jac->slot, jac->sdiag));
    PetscCall(PetscFree3(jac->e, jac->c, jac->s));
    PetscCall(PetscFree5(jac->eself, jac->cself, jac->dmu, jac->xw, jac->zw));
    PetscCall(PetscFree4(jac->gq, jac->ulin, jac->Glin, jac->dG));
    PetscCall(PetscFree2(jac->rc, jac->rgq));
    PetscCall(PetscMalloc2(jac->cap_pairs, &jac->slot, jac->cap_local, &jac->sdiag));
    if (jac->ops) {
      PetscCall(PetscMalloc4(jac->cap_pairs, &jac->gq, d * jac->cap_local, &jac->ulin, d * d * jac->cap_local, &jac->Glin, d * d * jac->cap_local, &jac->dG));
      if (jac->record) PetscCall(PetscMalloc2(jac->cap_pairs, &jac->rc, jac->cap_pairs, &jac->rgq));
      PetscCall(PetscMalloc5(1, &jac->eself, 1, &jac->cself, jac->cap_local, &jac->dmu, d * jac->cap_local, &jac->xw, 1, &jac->zw));
    } else if (jac->exact) {
      PetscCall(PetscMalloc3(d * jac->cap_pairs, &jac->e, d * jac->cap_pairs, &jac->c, jac->cap_pairs, &jac->s));
      PetscCall(PetscMalloc5(d * jac->cap_local, &jac->eself, d * jac->cap_local, &jac->cself, jac->cap_local, &jac->dmu, d * jac->cap_local, &jac->xw, jac->cap_local, &jac->zw));
    }
  }
  if (sim->slip_walls && (!jac->nslip || nf > jac->cap_nslip)) {
    PetscCall(PetscFree(jac->nslip));
    jac->cap_nslip = nf + nf / 8 + 1;
    PetscCall(PetscCalloc1(d * d * jac->cap_nslip, &jac->nslip));
  }
  for (PetscInt i = 0; i < nf; i++) maxrow = PetscMax(maxrow, off[i + 1] - off[i]);
  PetscCall(PetscMalloc2(maxrow + 1, &col, maxrow + 1, &pair));
  for (PetscInt i = 0; i < nf; i++) {
    PetscInt n;
    PetscCall(PicardRow(jac, i, col, pair, &n));
    for (PetscInt m = 0; m < n; m++) {
      if (m && col[m] == col[m - 1]) {
        jac->merged = PETSC_TRUE;
        continue;
      }
      if (col[m] >= jac->fstart && col[m] < fend) nd++;
      else nod++;
    }
  }
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &jac->merged, 1, MPIU_BOOL, MPI_LOR, sim->comm));
  PetscCall(PetscMalloc4(nf + 1, &jac->ai, PetscMax(nd, 1), &jac->aj, nf + 1, &jac->oi, PetscMax(nod, 1), &jac->oj));
  PetscCall(PetscCalloc2(PetscMax(nd, 1), &jac->av, PetscMax(nod, 1), &jac->ov));
  for (PetscInt q = 0; q < npairs; q++) jac->slot[q] = PETSC_MIN_INT; /* walls, and the pairs of wall rows */
  jac->ai[0] = jac->oi[0] = 0;
  for (PetscInt i = 0; i < nf; i++) {
    PetscInt n, a = jac->ai[i], o = jac->oi[i], cur = 0;
    PetscCall(PicardRow(jac, i, col, pair, &n));
    for (PetscInt m = 0; m < n; m++) {
      if (!m || col[m] != col[m - 1]) {
        if (col[m] >= jac->fstart && col[m] < fend) {
          jac->aj[a] = col[m] - jac->fstart;
          cur        = a++;
        } else {
          jac->oj[o] = col[m];
          cur        = -1 - o++;
        }
      }
      if (pair[m] < 0) jac->sdiag[i] = cur;
      else jac->slot[pair[m]] = cur;
    }
    jac->ai[i + 1] = a;
    jac->oi[i + 1] = o;
  }
  PetscCall(PetscFree2(col, pair));
  jac->slot_state = sim->N->kernel_state;
  PetscCall(MatCreateMPIAIJWithSplitArrays(sim->comm, nf, nf, PETSC_DETERMINE, PETSC_DETERMINE, jac->ai, jac->aj, jac->av, jac->oi, jac->oj, jac->ov, &jac->As));
  /* w_i K_ij = w_j K_ji for equal masses, both means symmetric; not with a residual that depends on G_i */
  PetscCall(MatSetOption(jac->As, MAT_SYMMETRIC, HbsphViscousOperatorSymmetric(sim)));
  PetscCall(MatSetOption(jac->As, MAT_SYMMETRY_ETERNAL, PETSC_FALSE));
  PetscCall(MatSetOption(jac->As, MAT_NO_OFF_PROC_ENTRIES, PETSC_TRUE));
  PetscCall(MatSetOption(jac->As, MAT_NEW_NONZERO_LOCATION_ERR, PETSC_TRUE));
  PetscCall(MatCreateMAIJ(jac->As, d, &jac->A));
  PetscFunctionReturn(0);
}

/* A new state for a matrix whose values changed behind its back (As's arrays, and through them its MAIJ
   form, whose own state would not change): an assembly increases the state of any matrix. */
static PetscErrorCode BumpState(Mat M)
{
  PetscFunctionBeginUser;
  PetscCall(MatAssemblyBegin(M, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(M, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(0);
}

/* The pair coefficient of the Picard matrix, theta dt mu_ij w_i K_ij (PHYSICS.md "Viscous step"). */
static inline PetscReal PicardPair(HbsphSim sim, PetscInt i, PetscInt j, PetscReal F, PetscReal r2, PetscReal tdt_w)
{
  const HbsphParticles *P = sim->P;
  return tdt_w * HbsphPairViscosity(sim, i, j) * HbsphViscousK(P->mass[j], P->rho[i], P->rho[j], F, r2, sim->eta2);
}

/* The slots of the pairs anew after HbsphNeighboursUpdateKernel moved pairs within their rows (every step:
   the pairs within the support first): each fluid neighbour's column found in its row of As (the diagonal
   block's local columns and the off-diagonal block's, local into its sorted garray, are sorted). A neighbour listed twice
   finds the one entry. */
static PetscErrorCode RefreshSlots(HbsphViscousJacobian jac)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  nf  = P->n_fluid, fend = jac->fstart + nf;

  const PetscInt *garray;
  Mat             Ad, Ao;
  PetscInt        nga;

  PetscFunctionBeginUser;
  if (jac->slot_state == sim->N->kernel_state) PetscFunctionReturn(0);
  /* the off-diagonal block's columns are local indices into garray (sorted) once As is assembled */
  PetscCall(MatMPIAIJGetSeqAIJ(jac->As, &Ad, &Ao, &garray));
  PetscCall(MatGetSize(Ao, NULL, &nga));
  for (PetscInt i = 0; i < nf; i++) {
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt r = P->row[sim->N->idx[q]];
      PetscInt       loc;
      if (r < 0) {
        jac->slot[q] = PETSC_MIN_INT;
        continue;
      }
      if (r >= jac->fstart && r < fend) {
        PetscCall(PetscFindInt(r - jac->fstart, jac->ai[i + 1] - jac->ai[i], &jac->aj[jac->ai[i]], &loc));
        PetscCheck(loc >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Viscous Jacobian: column %" PetscInt_FMT " missing from row %" PetscInt_FMT, r, i);
        jac->slot[q] = jac->ai[i] + loc;
      } else {
        PetscInt lc;
        PetscCall(PetscFindInt(r, nga, garray, &lc));
        loc = -1;
        if (lc >= 0) PetscCall(PetscFindInt(lc, jac->oi[i + 1] - jac->oi[i], &jac->oj[jac->oi[i]], &loc));
        PetscCheck(loc >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Viscous Jacobian: column %" PetscInt_FMT " missing from row %" PetscInt_FMT, r, i);
        jac->slot[q] = -1 - (jac->oi[i] + loc);
      }
    }
  }
  jac->slot_state = sim->N->kernel_state;
  PetscFunctionReturn(0);
}

/* The scalar Picard matrix at the current viscosity (F(u) = (As (x) I + N) u - W b for frozen mu): row i,
   A_ii = w_i + theta dt sum_j mu_ij w_i K_ij beta_ij, A_ij = -theta dt mu_ij w_i K_ij (fluid j),
   beta_ij = 1 for fluid j and HbsphWallBeta for a no-slip wall; a free-slip wall's pair goes to N_i. */
HBSPH_INLINE void PicardLoop(const PetscInt d, HbsphViscousJacobian jac)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  const PetscReal tdt = sim->theta * sim->dt;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal w    = P->rho[i] / sim->eos.rho0;
    PetscReal       diag = w;
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt  j = sim->N->idx[q];
      PetscReal       rij[HBSPH_MAX_DIM];
      const PetscReal r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
      const PetscReal c  = PicardPair(sim, i, j, sim->N->F[q], r2, tdt * w);
      const PetscInt  sl = jac->slot[q];
      if (HbsphIsFluid(P, j)) {
        diag += c;
        if (sl >= 0) jac->av[sl] -= c;
        else jac->ov[-1 - sl] -= c;
      } else if (HbsphIsSlipWall(P, j)) SlipAdd(d, jac, i, j, c);
      else diag += c * HbsphWallBeta(sim, i, j);
    }
    jac->av[jac->sdiag[i]] += diag;
  }
}

/* Add v to the entry of As in slot sl (jac->slot: >= 0 the diagonal block, else -1 - the off-diagonal one). */
static inline void PicardSlotAdd(HbsphViscousJacobian jac, PetscInt sl, PetscReal v)
{
  if (sl >= 0) jac->av[sl] += v;
  else jac->ov[-1 - sl] += v;
}

/* The Picard matrix of the operator options of issue 14 (docs/OPERATORS.md; any set but the paper's):
   with c_ij = theta dt w_i K_ij w_ij mu_ij of HbsphViscousPair (viscous_terms.h, shared with the residual),
     A_ii = w_i + sum_j c_ij [fluid j] + sum_j c_ij f_ij [wall j],   A_ij = -c_ij (fluid j),
   plus, for quadratic walls and the consistent operator, the dependence of the residual on G_i = S_i R_i:
   the residual holds G_i tau'_i, tau'_i = -sum_walls c_ij v_ij + theta dt w_i mu_i s1_i, which is
   sum_j du0_ij V_j (grad_i W_ij . R_i tau'_i) with du0 the differences without the G_i v terms. With frozen
   viscosities the residual is then exactly F(u) = (As (x) I) u - W b - g (ctest mpi_terms_accurate_*). */
HBSPH_INLINE void PicardLoopOperators(const PetscInt d, HbsphViscousJacobian jac, PetscReal *gq, const PetscReal *rc)
{
  HbsphSim        sim  = jac->sim;
  HbsphParticles *P    = sim->P;
  const PetscReal tdt  = sim->theta * sim->dt;
  const PetscBool grad = (PetscBool)(sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC || sim->visc_op == HBSPH_VISC_OP_CONSISTENT);

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal w    = P->rho[i] / sim->eos.rho0;
    PetscReal       diag = w, tau[HBSPH_MAX_DIM] = {0, 0, 0};
    /* rc: c_ij from the residual's record, gq already its K w dmu (the pairs within the support; the skin's
       F = 0 gives exact zeros, which change no entry); else the pair term evaluated here */
    for (PetscInt q = sim->N->offset[i]; q < (rc ? sim->N->act[i] : sim->N->offset[i + 1]); q++) {
      HbsphViscousPairTerm t;
      if (rc) {
        const PetscInt j = sim->N->idx[q];
        t.fluid          = HbsphIsFluid(P, j);
        t.quadratic      = PETSC_FALSE;
        t.slip           = PETSC_FALSE;
        t.c              = rc[q];
        if (!t.fluid) { /* the wall's geometry: fdiag and v */
          PetscReal       rij[HBSPH_MAX_DIM];
          const PetscReal r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
          HbsphViscousPairKinematics(d, sim, i, j, rij, r2, P->u, P->G, NULL, &t, NULL);
        }
        t.fdiag = HbsphViscousPairFdiag(&t);
      } else {
        HbsphViscousPair(d, sim, i, q, P->u, &t);
        if (gq) gq[q] = t.kw * t.dmu;
      }
      const PetscReal c = tdt * w * t.c;
      if (t.fluid) {
        diag += c;
        PicardSlotAdd(jac, jac->slot[q], -c);
      } else {
        diag += c * t.fdiag;
        if (t.slip) SlipAdd(d, jac, i, sim->N->idx[q], c);
        if (t.quadratic)
          for (PetscInt a = 0; a < d; a++) tau[a] -= c * t.v[a];
      }
    }
    if (grad && sim->visc_op == HBSPH_VISC_OP_CONSISTENT)
      for (PetscInt a = 0; a < d; a++) tau[a] += tdt * w * P->mu[i] * P->s1[i * d + a];
    /* tau'_i = 0 (a row without wall neighbours, quadratic walls and the normalised operator): every entry of
       the pass below would be +-0, which changes none (the entries are never -0) */
    if (grad && (tau[0] != 0.0 || tau[1] != 0.0 || tau[2] != 0.0)) {
      PetscReal Rt[HBSPH_MAX_DIM] = {0, 0, 0};
      for (PetscInt a = 0; a < d; a++)
        for (PetscInt b = 0; b < d; b++) Rt[a] += (sim->need_R ? P->R[i * d * d + a * d + b] : (PetscReal)(a == b)) * tau[b];
      for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
        const PetscInt  j = sim->N->idx[q];
        PetscReal       rij[HBSPH_MAX_DIM];
        (void)HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
        const PetscReal g = P->vol[j] * sim->N->F[q] * HbsphDot(d, rij, Rt); /* V_j grad_i W_ij . R_i tau'_i */
        if (HbsphIsFluid(P, j)) {
          PicardSlotAdd(jac, jac->slot[q], g);
          diag -= g;
        } else if (HbsphIsSlipWall(P, j)) SlipAdd(d, jac, i, j, -g); /* du_ij = -n n^T u_i: not scalar */
        else diag -= g * HbsphWallFactor(sim, i, j);
      }
    }
    jac->av[jac->sdiag[i]] += diag;
  }
}

PetscErrorCode HbsphViscousJacobianAssemblePicard(HbsphViscousJacobian jac)
{
  PetscFunctionBeginUser;
  PetscCall(RefreshSlots(jac));
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  PetscCall(PetscArrayzero(jac->av, jac->ai[jac->sim->P->n_fluid]));
  PetscCall(PetscArrayzero(jac->ov, jac->oi[jac->sim->P->n_fluid]));
  PetscCall(SlipZero(jac));
  if (HbsphOperatorsArePaper(jac->sim)) HBSPH_DIM_DISPATCH(jac->sim->P->dim, PicardLoop, jac);
  else HBSPH_DIM_DISPATCH(jac->sim->P->dim, PicardLoopOperators, jac, NULL, NULL);
  PetscCall(BumpState(jac->As));
  PetscCall(BumpState(jac->A));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* The Picard matrix and the exact Jacobian's coefficients at the current velocity in one pass (P->u with its
   halo, the shear rates, viscosities and the velocity gradients G, d x d per owned fluid particle, of that
   velocity); PicardLoop's values, and
     E: gd_i through G_i = sum_j (u_j - u_i) (x) g_ij (a wall: -beta u_i (x) g_ij): e_ij = d gd_i/d u_j;
     C: a_v,i = sum_j mu_ij K_ij (u_j - u_i) through mu_ij = mean(mu_i, mu_j) (a wall j: mu_j its Shepard
        viscosity, or mu_ij = mu_i with -wall_viscosity pair): c_ij = -theta dt w_i K_ij dmean/dmu_j du_ij;
     S: mu_w = sum_f W_wf mu_f / sum_f W_wf for the owned walls (HbsphComputeShearRate's Shepard average). */
HBSPH_INLINE void ExactLoop(const PetscInt d, HbsphViscousJacobian jac, const PetscReal *G)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  const PetscReal tdt = sim->theta * sim->dt;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal w = P->rho[i] / sim->eos.rho0;
    PetscReal       dgd_dG[HBSPH_MAX_DIM * HBSPH_MAX_DIM], eself[HBSPH_MAX_DIM] = {0, 0, 0}, cself[HBSPH_MAX_DIM] = {0, 0, 0}, diag = w;

    HbsphShearRateDerivative(sim->shear_norm, d, &G[i * d * d], dgd_dG);
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt  j     = sim->N->idx[q];
      const PetscBool fluid = HbsphIsFluid(P, j);
      const PetscReal F     = sim->N->F[q];
      PetscReal       rij[HBSPH_MAX_DIM], g[HBSPH_MAX_DIM], e[HBSPH_MAX_DIM], dmi, dmj;
      const PetscReal r2   = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
      const PetscBool slip = HbsphIsSlipWall(P, j);
      const PetscReal beta = fluid ? 1.0 : (slip ? 0.0 : HbsphWallBeta(sim, i, j)); /* a free-slip wall: its normal difference sdu */
      const PetscReal K    = -tdt * w * HbsphViscousK(P->mass[j], P->rho[i], P->rho[j], F, r2, sim->eta2);
      const PetscReal c    = -K * HbsphPairViscosity(sim, i, j); /* the Picard pair coefficient */
      PetscReal       sdu[HBSPH_MAX_DIM] = {0, 0, 0};
      if (fluid) {
        const PetscInt sl = jac->slot[q];
        diag += c;
        if (sl >= 0) jac->av[sl] -= c;
        else jac->ov[-1 - sl] -= c;
      } else if (slip) {
        SlipAdd(d, jac, i, j, c);
        HbsphSlipWallDifference(d, &P->wnormal[j * d], &P->u[i * d], &P->u[j * d], sdu);
      } else diag += c * beta;
      HbsphVelocityGradientWeight(d, P->vol[j], F, rij, g);
      HbsphShearRateVelocityDerivative(d, dgd_dG, g, e);
      if (slip) { /* du = -n n^T (u_i - U_j): d gd_i/d u_i gains -(e . n) n */
        const PetscReal en = HbsphDot(d, e, &P->wnormal[j * d]);
        for (PetscInt a = 0; a < d; a++) eself[a] -= en * P->wnormal[j * d + a];
      }
      if (!fluid && sim->wall_visc == HBSPH_WALL_VISC_PAIR) {
        dmi = 1.0;
        dmj = 0.0;
      } else {
        dmi = HbsphViscosityPairMeanDerivative(sim->visc_mean, P->mu[i], P->mu[j]);
        dmj = HbsphViscosityPairMeanDerivative(sim->visc_mean, P->mu[j], P->mu[i]);
      }
      for (PetscInt a = 0; a < d; a++) {
        const PetscReal du = fluid ? P->u[j * d + a] - P->u[i * d + a] : (slip ? sdu[a] : -beta * (P->u[i * d + a] - P->u[j * d + a])); /* a wall: its velocity U_j */
        eself[a] -= beta * e[a];
        jac->e[q * d + a] = fluid ? e[a] : 0.0;
        cself[a] += K * dmi * du;
        jac->c[q * d + a] = K * dmj * du;
      }
    }
    jac->av[jac->sdiag[i]] += diag;
    for (PetscInt a = 0; a < d; a++) {
      jac->eself[i * d + a] = eself[a];
      jac->cself[i * d + a] = cself[a];
    }
  }
  for (PetscInt p = P->n_fluid; p < P->n_owned; p++) {
    PetscReal sw = 0.0, rwf[HBSPH_MAX_DIM];
    for (PetscInt q = sim->N->offset[p]; q < sim->N->offset[p + 1]; q++) {
      const PetscInt f = sim->N->idx[q];
      jac->s[q]        = 0.0;
      if (!sim->terms.walls || sim->wall_visc != HBSPH_WALL_VISC_SHEPARD || !HbsphIsFluid(P, f) || sim->N->F[q] == 0.0) continue;
      jac->s[q] = HbsphKernelW(&sim->kernel, PetscSqrtReal(HbsphPairSeparation(d, &P->x[p * d], &P->x[f * d], rwf)));
      sw += jac->s[q];
    }
    for (PetscInt q = sim->N->offset[p]; q < sim->N->offset[p + 1]; q++) jac->s[q] = sw > 0.0 ? jac->s[q] / sw : 0.0;
  }
}

/* The operator options' exact Jacobian at the current velocity (P->u with its halo, the gradients P->G and
   shear rates of that velocity): the Picard matrix with K_ij w_ij (d mu/d gd)_ij per pair in one pass, and
   the linearisation point kept (the residuals of a line search overwrite P). */
static PetscErrorCode AssembleExactOperators(HbsphViscousJacobian jac, PetscBool from_record)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d = P->dim, nloc = P->n_owned + P->n_ghost;

  PetscFunctionBeginUser;
  PetscCall(RefreshSlots(jac));
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  PetscCall(PetscArrayzero(jac->av, jac->ai[P->n_fluid]));
  PetscCall(PetscArrayzero(jac->ov, jac->oi[P->n_fluid]));
  PetscCall(SlipZero(jac));
  if (from_record && jac->record) {
    /* the residual at this point recorded its pair terms: its K w dmu become gq (the skin's zero) */
    for (PetscInt i = 0; i < P->n_fluid; i++) {
      PetscCall(PetscArraycpy(&jac->gq[sim->N->offset[i]], &jac->rgq[sim->N->offset[i]], sim->N->act[i] - sim->N->offset[i]));
      PetscCall(PetscArrayzero(&jac->gq[sim->N->act[i]], sim->N->offset[i + 1] - sim->N->act[i]));
    }
    HBSPH_DIM_DISPATCH(d, PicardLoopOperators, jac, jac->gq, jac->rc);
  } else HBSPH_DIM_DISPATCH(d, PicardLoopOperators, jac, jac->gq, NULL);
  if (sim->visc_op == HBSPH_VISC_OP_CONSISTENT) {
    PetscReal mu;
    for (PetscInt i = 0; i < P->n_fluid; i++) sim->mu_fn(&sim->rheo, P->gd[i], &mu, &jac->dmu[i]);
  }
  {
    PetscBool any = PETSC_FALSE;
    for (PetscInt q = 0; q < sim->N->offset[P->n_fluid] && !any; q++) any = (PetscBool)(jac->gq[q] != 0.0);
    for (PetscInt i = 0; i < P->n_fluid && !any && sim->visc_op == HBSPH_VISC_OP_CONSISTENT; i++) any = (PetscBool)(jac->dmu[i] != 0.0);
    PetscCall(MPIU_Allreduce(&any, &jac->ops_viscous, 1, MPIU_BOOL, MPI_LOR, sim->comm));
  }
  PetscCall(PetscArraycpy(jac->ulin, P->u, nloc * d));
  PetscCall(PetscArraycpy(jac->Glin, P->G, nloc * d * d));
  PetscCall(BumpState(jac->As));
  PetscCall(BumpState(jac->A));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* The Picard matrix and the exact Jacobian's coefficients (replaces HbsphViscousJacobianAssemblePicard);
   from_record: the particles hold the point of the last residual, whose pair terms the operator options'
   assembly then reads (HbsphViscousJacobianGetRecordArrays; the same values bitwise). */
PetscErrorCode HbsphViscousJacobianAssembleExact(HbsphViscousJacobian jac, const PetscReal *G, PetscBool from_record)
{
  PetscFunctionBeginUser;
  PetscCheck(jac->exact, jac->sim->comm, PETSC_ERR_ARG_WRONGSTATE, "The exact Jacobian was not set up");
  if (jac->ops) {
    PetscCall(AssembleExactOperators(jac, from_record));
    PetscFunctionReturn(0);
  }
  PetscCall(RefreshSlots(jac));
  PetscCall(PetscLogEventBegin(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  {
    HbsphParticles *P = jac->sim->P;
    PetscReal       mu;
    for (PetscInt i = 0; i < P->n_fluid; i++) jac->sim->mu_fn(&jac->sim->rheo, P->gd[i], &mu, &jac->dmu[i]);
  }
  PetscCall(PetscArrayzero(jac->av, jac->ai[jac->sim->P->n_fluid]));
  PetscCall(PetscArrayzero(jac->ov, jac->oi[jac->sim->P->n_fluid]));
  PetscCall(SlipZero(jac));
  HBSPH_DIM_DISPATCH(jac->sim->P->dim, ExactLoop, jac, G);
  PetscCall(BumpState(jac->As));
  PetscCall(BumpState(jac->A));
  PetscCall(PetscLogEventEnd(HBSPH_EVENT_VISC_MATRIX, 0, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* zw_f = dmu_f (E x)_f for the owned fluid (xw holds x with its halo) */
HBSPH_INLINE void ShearRateChangeLoop(const PetscInt d, HbsphViscousJacobian jac)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal t = 0.0;
    for (PetscInt a = 0; a < d; a++) t += jac->eself[i * d + a] * jac->xw[i * d + a];
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscInt j = sim->N->idx[q];
      for (PetscInt a = 0; a < d; a++) t += jac->e[q * d + a] * jac->xw[j * d + a];
    }
    jac->zw[i] = jac->dmu[i] * t;
  }
}

/* y_i += (A x)_i + cself_i zw_i + sum_j c_ij zw_j, with x from xw (halo current); A x is left out when
   the product takes it from MatMult */
HBSPH_INLINE void ViscosityChangeLoop(const PetscInt d, HbsphViscousJacobian jac, PetscScalar *y)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal       t[HBSPH_MAX_DIM];
    const PetscReal zi = jac->zw[i];
    for (PetscInt a = 0; a < d; a++) t[a] = jac->cself[i * d + a] * zi;
    if (!jac->merged) { /* A x from As's arrays: a fluid neighbour's coefficient sits in its slot */
      const PetscReal diag = jac->av[jac->sdiag[i]];
      for (PetscInt a = 0; a < d; a++) t[a] += diag * jac->xw[i * d + a];
      for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
        const PetscInt sl = jac->slot[q];
        if (sl == PETSC_MIN_INT) continue;
        const PetscReal aij = sl >= 0 ? jac->av[sl] : jac->ov[-1 - sl];
        for (PetscInt a = 0; a < d; a++) t[a] += aij * jac->xw[sim->N->idx[q] * d + a];
      }
    }
    for (PetscInt q = sim->N->offset[i]; q < sim->N->offset[i + 1]; q++) {
      const PetscReal z = jac->zw[sim->N->idx[q]];
      for (PetscInt a = 0; a < d; a++) t[a] += jac->c[q * d + a] * z;
    }
    for (PetscInt a = 0; a < d; a++) y[i * d + a] += t[a];
  }
}

/* y += the pair viscosities' part of J x (the operator options; xw, dG: the direction and its gradients,
   halo current): -theta dt w_i [sum_j gq_ij (d gd_ij/d G_ij : dG_ij) du_ij - dmu_i (d gd_i/d G_i : dG_i) G_i s1_i]
   at the linearisation point (ulin, Glin). */
HBSPH_INLINE void OperatorsViscosityChangeLoop(const PetscInt d, HbsphViscousJacobian jac, PetscScalar *y)
{
  HbsphSim        sim        = jac->sim;
  HbsphParticles *P          = sim->P;
  const PetscReal tdt        = sim->theta * sim->dt;
  const PetscBool consistent = (PetscBool)(sim->visc_op == HBSPH_VISC_OP_CONSISTENT);

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    const PetscReal w             = P->rho[i] / sim->eos.rho0;
    PetscReal       t[HBSPH_MAX_DIM] = {0, 0, 0};
    for (PetscInt q = sim->N->offset[i]; q < sim->N->act[i]; q++) { /* the pairs within the support */
      const PetscInt j = sim->N->idx[q];
      if (jac->gq[q] == 0.0) continue; /* a Newtonian pair, or one on the regularisation's flat part */
      HbsphViscousPairTerm tl, tx;
      PetscReal            rij[HBSPH_MAX_DIM], Gq[HBSPH_MAX_DIM * HBSPH_MAX_DIM], dGq[HBSPH_MAX_DIM * HBSPH_MAX_DIM];
      const PetscReal      r2 = HbsphPairSeparation(d, &P->x[i * d], &P->x[j * d], rij);
      HbsphViscousPairKinematics(d, sim, i, j, rij, r2, jac->ulin, jac->Glin, jac->Glin, &tl, Gq);
      HbsphViscousPairKinematics(d, sim, i, j, rij, r2, jac->xw, jac->dG, jac->dG, &tx, dGq);
      const PetscReal g = jac->gq[q] * HbsphShearRateChange(sim->shear_norm, d, Gq, dGq);
      for (PetscInt a = 0; a < d; a++) t[a] += g * tl.du[a];
    }
    if (consistent) {
      const PetscReal *Gi = &jac->Glin[i * d * d], *s1 = &P->s1[i * d];
      const PetscReal  dgd = HbsphShearRateChange(sim->shear_norm, d, Gi, &jac->dG[i * d * d]);
      for (PetscInt a = 0; a < d; a++)
        for (PetscInt b = 0; b < d; b++) t[a] -= jac->dmu[i] * dgd * Gi[a * d + b] * s1[b];
    }
    for (PetscInt a = 0; a < d; a++) y[i * d + a] -= tdt * w * t[a];
  }
}

/* The operator options' J x = (As (x) I) x + the pair viscosities' part: the direction with its halo (the
   walls' entries zero: their velocity is prescribed), its gradients, one pass over the pairs. */
static PetscErrorCode OperatorsMult(HbsphViscousJacobian jac, Vec x, Vec y)
{
  HbsphSim           sim = jac->sim;
  HbsphParticles    *P   = sim->P;
  const PetscInt     d   = P->dim;
  const PetscScalar *xa;
  PetscScalar       *ya;

  PetscFunctionBeginUser;
  PetscCall(MatMult(jac->A, x, y));
  PetscCall(HbsphViscousJacobianSlipMultAdd(jac, x, y));
  if (!jac->ops_viscous) PetscFunctionReturn(0); /* a Newtonian fluid: the Picard matrix (with N) is the Jacobian */
  PetscCall(VecGetArrayRead(x, &xa));
  PetscCall(PetscArraycpy(jac->xw, xa, P->n_fluid * d));
  PetscCall(VecRestoreArrayRead(x, &xa));
  PetscCall(PetscArrayzero(&jac->xw[P->n_fluid * d], (P->n_owned - P->n_fluid) * d));
  PetscCall(HbsphHaloUpdate(sim->D, P, jac->xw, d));
  PetscCall(HbsphComputeVelocityGradient(sim, jac->xw, jac->dG));
  PetscCall(VecGetArray(y, &ya));
  HBSPH_DIM_DISPATCH(d, OperatorsViscosityChangeLoop, jac, ya);
  PetscCall(VecRestoreArray(y, &ya));
  PetscFunctionReturn(0);
}

/* y = J x = A x + C S diag(dmu) E x: three passes over the pairs, with a halo refresh before each */
PetscErrorCode HbsphViscousJacobianMult(HbsphViscousJacobian jac, Vec x, Vec y)
{
  HbsphSim           sim = jac->sim;
  HbsphParticles    *P   = sim->P;
  const PetscInt     d   = P->dim;
  const PetscBool    shepard = (PetscBool)(sim->terms.walls && sim->wall_visc == HBSPH_WALL_VISC_SHEPARD);
  const PetscScalar *xa;
  PetscScalar       *ya;

  PetscFunctionBeginUser;
  if (jac->ops) {
    PetscCall(OperatorsMult(jac, x, y));
    PetscFunctionReturn(0);
  }
  PetscCall(VecGetArrayRead(x, &xa));
  PetscCall(PetscArraycpy(jac->xw, xa, P->n_fluid * d));
  PetscCall(VecRestoreArrayRead(x, &xa));
  PetscCall(PetscArrayzero(&jac->xw[P->n_fluid * d], (P->n_owned - P->n_fluid) * d));
  PetscCall(HbsphHaloUpdate(sim->D, P, jac->xw, d));
  HBSPH_DIM_DISPATCH(d, ShearRateChangeLoop, jac);
  PetscCall(PetscArrayzero(&jac->zw[P->n_fluid], P->n_owned - P->n_fluid));
  PetscCall(HbsphHaloUpdate(sim->D, P, jac->zw, 1));
  if (shepard) {
    for (PetscInt p = P->n_fluid; p < P->n_owned; p++) {
      PetscReal t = 0.0;
      for (PetscInt q = sim->N->offset[p]; q < sim->N->offset[p + 1]; q++) t += jac->s[q] * jac->zw[sim->N->idx[q]];
      jac->zw[p] = t;
    }
    PetscCall(HbsphHaloUpdate(sim->D, P, jac->zw, 1)); /* the walls' change to their ghosts */
  }
  if (jac->merged) PetscCall(MatMult(jac->A, x, y));
  else PetscCall(VecZeroEntries(y));
  PetscCall(VecGetArray(y, &ya));
  HBSPH_DIM_DISPATCH(d, ViscosityChangeLoop, jac, ya);
  SlipMult(d, jac, jac->xw, ya); /* xw holds x */
  PetscCall(VecRestoreArray(y, &ya));
  PetscFunctionReturn(0);
}

/* An AIJ matrix with local sizes m x n, preallocated for up to nz entries in either block of a row. */
static PetscErrorCode CreateAIJ(MPI_Comm comm, PetscInt m, PetscInt n, PetscInt nz, Mat *M)
{
  PetscFunctionBeginUser;
  PetscCall(MatCreateAIJ(comm, m, n, PETSC_DETERMINE, PETSC_DETERMINE, nz, NULL, nz, NULL, M));
  PetscCall(MatSetOption(*M, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE));
  PetscFunctionReturn(0);
}

/* The exact Jacobian as one assembled AIJ matrix, A (x) I + C S diag(dmu) E, from the same coefficients as
   the product (its stencil reaches the neighbours' neighbours, and through the Shepard walls one ring
   further). The matrix belongs to the caller. */
PetscErrorCode HbsphViscousJacobianGetAssembled(HbsphViscousJacobian jac, Mat *J)
{
  HbsphSim        sim = jac->sim;
  HbsphParticles *P   = sim->P;
  const PetscInt  d = P->dim, nf = P->n_fluid, no = P->n_owned, nloc = P->n_owned + P->n_ghost;
  const PetscInt *off = sim->N->offset, *idx = sim->N->idx;
  PetscInt        pend, pstart, maxrow = 0, *prow, *cols;
  PetscScalar    *vals;
  Mat             E, S, C, CS, Aaij;
  Vec             dmu;

  PetscFunctionBeginUser;
  PetscCheck(!jac->ops, jac->sim->comm, PETSC_ERR_SUP, "The assembled exact Jacobian is that of the paper's operators (-visc_jacobian assembled -operators paper)");
  PetscCheck(jac->exact, sim->comm, PETSC_ERR_ARG_WRONGSTATE, "The exact Jacobian was not set up");
  PetscCallMPI(MPI_Scan(&no, &pend, 1, MPIU_INT, MPI_SUM, sim->comm));
  pstart = pend - no;
  PetscCall(PetscMalloc1(nloc, &prow));
  for (PetscInt i = 0; i < no; i++) prow[i] = pstart + i;
  PetscCall(HbsphHaloUpdateInt(sim->D, P, prow));
  for (PetscInt i = 0; i < no; i++) maxrow = PetscMax(maxrow, off[i + 1] - off[i]);
  PetscCall(PetscMalloc2(d * (maxrow + 1), &cols, d * (maxrow + 1), &vals));
  PetscCall(CreateAIJ(sim->comm, nf, nf * d, d * (maxrow + 1), &E));
  PetscCall(CreateAIJ(sim->comm, no, nf, maxrow + 1, &S));
  PetscCall(CreateAIJ(sim->comm, nf * d, no, maxrow + 1, &C));
  for (PetscInt i = 0; i < nf; i++) {
    const PetscInt row = jac->fstart + i;
    PetscInt       n   = 0;
    for (PetscInt q = off[i]; q < off[i + 1]; q++)
      if (HbsphIsFluid(P, idx[q]))
        for (PetscInt a = 0; a < d; a++) {
          cols[n]   = P->row[idx[q]] * d + a;
          vals[n++] = jac->e[q * d + a];
        }
    for (PetscInt a = 0; a < d; a++) {
      cols[n]   = row * d + a;
      vals[n++] = jac->eself[i * d + a];
    }
    PetscCall(MatSetValues(E, 1, &row, n, cols, vals, ADD_VALUES));
    for (PetscInt k = 0; k < d; k++) {
      const PetscInt crow = row * d + k;
      n                   = 0;
      for (PetscInt q = off[i]; q < off[i + 1]; q++) {
        cols[n]   = prow[idx[q]];
        vals[n++] = jac->c[q * d + k];
      }
      cols[n]   = prow[i];
      vals[n++] = jac->cself[i * d + k];
      PetscCall(MatSetValues(C, 1, &crow, n, cols, vals, ADD_VALUES));
    }
  }
  for (PetscInt p = 0; p < no; p++) {
    const PetscInt row = pstart + p;
    PetscInt       n   = 0;
    if (p < nf) {
      cols[n]   = jac->fstart + p;
      vals[n++] = 1.0;
    } else
      for (PetscInt q = off[p]; q < off[p + 1]; q++)
        if (jac->s[q] != 0.0) {
          cols[n]   = P->row[idx[q]];
          vals[n++] = jac->s[q];
        }
    if (n) PetscCall(MatSetValues(S, 1, &row, n, cols, vals, ADD_VALUES));
  }
  for (Mat *M = (Mat[]){E, S, C}, *end = M + 3; M < end; M++) {
    PetscCall(MatAssemblyBegin(*M, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(*M, MAT_FINAL_ASSEMBLY));
  }
  PetscCall(PetscFree2(cols, vals));
  PetscCall(PetscFree(prow));
  PetscCall(VecCreateMPIWithArray(sim->comm, 1, nf, PETSC_DETERMINE, jac->dmu, &dmu));
  PetscCall(MatMatMult(C, S, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &CS));
  PetscCall(MatDiagonalScale(CS, NULL, dmu));
  PetscCall(MatMatMult(CS, E, MAT_INITIAL_MATRIX, PETSC_DEFAULT, J));
  PetscCall(MatConvert(jac->A, MATAIJ, MAT_INITIAL_MATRIX, &Aaij));
  PetscCall(MatAXPY(*J, 1.0, Aaij, DIFFERENT_NONZERO_PATTERN));
  PetscCall(MatDestroy(&Aaij));
  if (sim->slip_walls) {
    /* the free-slip walls' N_i, d x d on the diagonal */
    Mat Ns;
    PetscCall(CreateAIJ(sim->comm, nf * d, nf * d, d, &Ns));
    for (PetscInt i = 0; i < nf; i++)
      for (PetscInt a = 0; a < d; a++) {
        PetscInt r = (jac->fstart + i) * d + a, cl[HBSPH_MAX_DIM];
        for (PetscInt b = 0; b < d; b++) cl[b] = (jac->fstart + i) * d + b;
        PetscCall(MatSetValues(Ns, 1, &r, d, cl, &jac->nslip[i * d * d + a * d], ADD_VALUES));
      }
    PetscCall(MatAssemblyBegin(Ns, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(Ns, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAXPY(*J, 1.0, Ns, DIFFERENT_NONZERO_PATTERN));
    PetscCall(MatDestroy(&Ns));
  }
  PetscCall(MatDestroy(&CS));
  PetscCall(MatDestroy(&E));
  PetscCall(MatDestroy(&S));
  PetscCall(MatDestroy(&C));
  PetscCall(VecDestroy(&dmu));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousJacobianSlipMultAdd(HbsphViscousJacobian jac, Vec x, Vec y)
{
  const PetscScalar *xa;
  PetscScalar       *ya;

  PetscFunctionBeginUser;
  if (!jac->nslip) PetscFunctionReturn(0);
  PetscCall(VecGetArrayRead(x, &xa));
  PetscCall(VecGetArray(y, &ya));
  SlipMult(jac->sim->P->dim, jac, xa, ya);
  PetscCall(VecRestoreArray(y, &ya));
  PetscCall(VecRestoreArrayRead(x, &xa));
  PetscFunctionReturn(0);
}

PetscErrorCode HbsphViscousJacobianGetPicard(HbsphViscousJacobian jac, Mat *As, Mat *A)
{
  PetscFunctionBeginUser;
  if (As) *As = jac->As;
  if (A) *A = jac->A;
  PetscFunctionReturn(0);
}
