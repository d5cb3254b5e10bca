/* Viscous acceleration, PHYSICS.md "Viscous step" and docs/OPERATORS.md: a_v,i = sum_j mu_ij K_ij (u_j - u_i)
   with the pair coefficient of viscous_pair.h. A wall particle shows its prescribed velocity U_j (at rest or
   moving), or Morris's extrapolation of the fluid velocity relative to it, u_j - u_i = -beta (u_i - U_j)
   (HbsphWallBeta); its viscosity comes from the fluid next to it, not from its own one-sided shear rate
   (HbsphPairViscosity). The operator options of issue 14 (OptionsLoop):
     a_v,i = sum_j c_ij (u_j - u_i)  [ - mu_i G_i s1_i for -visc_operator consistent ],
   c_ij = K_ij w_ij mu_ij of viscous_terms.h (the pair weight of -visc_operator, the pair viscosity of
   -shear_rate), the wall velocity of -wall_velocity (operators.h): OptionsLoop, every pair from both rows
   (the implicit residual, optionally recording the pair terms), or OptionsHalfLoop, the symmetric pair
   terms once per pair of owned fluid particles (the explicit step). */
#include <hbsph/viscous_terms.h>

/* Over each row's pairs within the support, without per-pair branches: a_i += (c w_j) (u_j - u_i) with
   w_j = 1 for a fluid neighbour and beta for a wall (1 at rest or moving; HbsphWallBeta with -wall_velocity
   morris), which is bitwise c (u_j - u_i) and -(c beta) (u_i - U_j); the pair viscosity is selected, not
   branched on. A free-slip wall (slip: a scene that has them, sim->slip_walls; one branch per pair) adds
   its normal difference c du instead (HbsphSlipWallDifference). */
HBSPH_INLINE void ViscousLoop(const PetscInt d, const PetscBool morris, const PetscBool slip, HbsphSim sim, const PetscReal *u_, PetscReal *av)
{
  const HbsphParticles *P = sim->P;
  const PetscReal *restrict x = P->x, *restrict u = u_, *restrict mass = P->mass, *restrict rho = P->rho, *restrict mu = P->mu, *restrict kind = P->kind, *restrict F = sim->N->F;
  const PetscInt *restrict offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  const PetscInt            nf   = P->n_fluid;
  const PetscReal           eta2 = sim->eta2;
  const HbsphViscosityMean  mean = sim->visc_mean;
  const PetscBool           wall_pair = (PetscBool)(sim->wall_visc == HBSPH_WALL_VISC_PAIR);

  for (PetscInt i = 0; i < nf; i++) {
    PetscReal       a[HBSPH_MAX_DIM] = {0, 0, 0}, xi[HBSPH_MAX_DIM], ui[HBSPH_MAX_DIM];
    const PetscReal rhoi = rho[i], mui = mu[i];
    for (PetscInt k = 0; k < d; k++) {
      xi[k] = x[i * d + k];
      ui[k] = u[i * d + k];
    }
    for (PetscInt q = offset[i]; q < act[i]; q++) {
      const PetscInt j = idx[q];
      PetscReal      rij[HBSPH_MAX_DIM], r2 = 0.0;
      for (PetscInt k = 0; k < d; k++) {
        rij[k] = xi[k] - x[j * d + k];
        r2 += rij[k] * rij[k];
      }
      const PetscBool fluid   = (PetscBool)(kind[j] == (PetscReal)HBSPH_KIND_FLUID);
      const PetscReal mean_ij = HbsphViscosityPairMean(mean, mui, mu[j]);
      const PetscReal muij    = (!fluid && wall_pair) ? mui : mean_ij; /* HbsphPairViscosity */
      const PetscReal c       = muij * HbsphViscousK(mass[j], rhoi, rho[j], F[q], r2, eta2);
      if (slip && kind[j] == (PetscReal)HBSPH_KIND_SLIP_WALL) { /* its normal difference alone */
        PetscReal du[HBSPH_MAX_DIM];
        HbsphSlipWallDifference(d, &P->wnormal[j * d], ui, &u[j * d], du);
        for (PetscInt k = 0; k < d; k++) a[k] += c * du[k];
        continue;
      }
      const PetscReal wj = (fluid || !morris) ? 1.0 : HbsphWallBeta(sim, i, j);
      const PetscReal cw = c * wj; /* a wall: u_j - u_i = -beta (u_i - U_j) */
      for (PetscInt k = 0; k < d; k++) a[k] += cw * (u[j * d + k] - ui[k]);
    }
    for (PetscInt k = 0; k < d; k++) av[i * d + k] = a[k];
  }
}

/* The operator options (any but the paper's): the pair term of HbsphViscousPair, shared with the Picard matrix;
   with rc and rgq its c_ij and K_ij w_ij (d mu/d gd)_ij recorded per pair (record; the exact Jacobian's
   assembly at this point reads them, viscous_jacobian.c). Instantiated per dimension, rheology law and
   record (OptionsDispatch), so that the law is inlined and a loop without the record computes no d mu / d gd. */
HBSPH_INLINE void OptionsLoop(const PetscInt d, const PetscBool record, HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *rc, PetscReal *rgq, HbsphRheologyFn law)
{
  HbsphParticles *P          = sim->P;
  const PetscBool consistent = (PetscBool)(sim->visc_op == HBSPH_VISC_OP_CONSISTENT);

  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal a[HBSPH_MAX_DIM] = {0, 0, 0};
    for (PetscInt q = sim->N->offset[i]; q < sim->N->act[i]; q++) { /* the pairs within the support */
      HbsphViscousPairTerm t;
      HbsphViscousPairLaw(d, sim, i, q, u, law, &t);
      for (PetscInt k = 0; k < d; k++) a[k] += t.c * t.du[k];
      if (record) {
        rc[q]  = t.c;
        rgq[q] = t.kw * t.dmu;
      }
    }
    if (consistent) {
      const PetscReal *G = &P->G[i * d * d], *s = &P->s1[i * d];
      for (PetscInt k = 0; k < d; k++)
        for (PetscInt b = 0; b < d; b++) a[k] -= P->mu[i] * G[k * d + b] * s[b];
    }
    for (PetscInt k = 0; k < d; k++) av[i * d + k] = a[k];
  }
}

/* OptionsLoop without the record, for the symmetric pair terms (not -visc_operator consistent, whose weight
   is A_i : e e): a pair of owned fluid particles is evaluated once, by the row of the lower index, and
   added to both rows, a_j += c_ji (u_i - u_j) with c_ji = K_ji w_ij mu_ij. The pair's midpoint gradient,
   shear rate, viscosity and weight are the same from either end, bitwise (HbsphPairGradient of (j, i) is
   that of (i, j): the sums commute and e_ji = -e_ij exactly; the means of -shear_rate particle commute,
   the harmonic one too since 2 mu_i is exact), and K_ji is HbsphViscousK from j's side, so every pair term
   is bitwise the one row j would compute; only the order in which row j sums them changes (round-off;
   ctest mpi_terms_*: TestHalfLoop). HbsphViscousPairLaw must stay symmetric in (i, j) but for K_ij. Pairs with a wall or a ghost are the row's alone (a ghost's own rank adds its
   side). Half the pair shear rates, viscosities and divisions of the full loop. */
HBSPH_INLINE void OptionsHalfLoop(const PetscInt d, HbsphSim sim, const PetscReal *u, PetscReal *av, HbsphRheologyFn law)
{
  HbsphParticles *P  = sim->P;
  const PetscInt  nf = P->n_fluid;
  const PetscReal *restrict mass = P->mass, *restrict rho = P->rho, *restrict Fq = sim->N->F;
  const PetscInt *restrict  offset = sim->N->offset, *restrict act = sim->N->act, *restrict idx = sim->N->idx;
  const PetscReal           eta2 = sim->eta2;

  for (PetscInt k = 0; k < nf * d; k++) av[k] = 0.0;
  for (PetscInt i = 0; i < nf; i++) {
    PetscReal a[HBSPH_MAX_DIM] = {0, 0, 0};
    for (PetscInt q = offset[i]; q < act[i]; q++) { /* the pairs within the support */
      const PetscInt j = idx[q];
      if (j < i) continue; /* an owned fluid particle whose row came first: it added this pair here */
      HbsphViscousPairTerm t;
      HbsphViscousPairLaw(d, sim, i, q, u, law, &t);
      for (PetscInt k = 0; k < d; k++) a[k] += t.c * t.du[k];
      if (j < nf) {
        const PetscReal cji = HbsphViscousK(mass[i], rho[j], rho[i], Fq[q], t.r2, eta2) * t.w * t.mu;
        for (PetscInt k = 0; k < d; k++) av[j * d + k] += cji * (-t.du[k]);
      }
    }
    for (PetscInt k = 0; k < d; k++) av[i * d + k] += a[k];
  }
}

/* half: the operator options' symmetric terms by OptionsHalfLoop (the explicit step); the implicit solve's
   residual keeps the full loop, recording or not, so that its values do not depend on -visc_pair_record
   (ctest run_pair_record_off_ny21: bitwise) */
HBSPH_INLINE void OptionsDispatch(HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *rc, PetscReal *rgq, PetscBool half, HbsphRheologyFn law)
{
  if (rc) HBSPH_DIM_DISPATCH(sim->P->dim, OptionsLoop, PETSC_TRUE, sim, u, av, rc, rgq, law);
  else if (half && sim->visc_op != HBSPH_VISC_OP_CONSISTENT) HBSPH_DIM_DISPATCH(sim->P->dim, OptionsHalfLoop, sim, u, av, law);
  else HBSPH_DIM_DISPATCH(sim->P->dim, OptionsLoop, PETSC_FALSE, sim, u, av, NULL, NULL, law);
}

static PetscErrorCode ViscousAcceleration(HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *c, PetscReal *gq, PetscBool half)
{
  const PetscBool options = (PetscBool)(sim->shear_rate != HBSPH_SHEAR_RATE_PARTICLE || sim->visc_op != HBSPH_VISC_OP_MORRIS || sim->wall_vel == HBSPH_WALL_VEL_QUADRATIC);

  PetscFunctionBeginUser;
  PetscCheck(options || !c, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Only the operator options' pair terms are recorded");
  if (options) HBSPH_RHEOLOGY_DISPATCH(sim->mu_fn, OptionsDispatch, sim, u, av, c, gq, half);
  else if (sim->slip_walls) {
    if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_TRUE, PETSC_TRUE, sim, u, av);
    else HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_FALSE, PETSC_TRUE, sim, u, av);
  } else if (sim->wall_vel == HBSPH_WALL_VEL_MORRIS) HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_TRUE, PETSC_FALSE, sim, u, av);
  else HBSPH_DIM_DISPATCH(sim->P->dim, ViscousLoop, PETSC_FALSE, PETSC_FALSE, sim, u, av);
  PetscFunctionReturn(0);
}

/* The explicit step's viscous acceleration (and theta < 1's explicit part): the operator options' symmetric
   pair terms evaluated once per pair of owned fluid particles (OptionsHalfLoop). */
PetscErrorCode HbsphComputeViscousAcceleration(HbsphSim sim, const PetscReal *u, PetscReal *av)
{
  PetscFunctionBeginUser;
  PetscCall(ViscousAcceleration(sim, u, av, NULL, NULL, PETSC_TRUE));
  PetscFunctionReturn(0);
}

/* The implicit solve's residual: every pair from both rows; with c and gq the operator options' pair terms
   recorded there (per pair of the fluid rows within the support; NULL: none) */
PetscErrorCode HbsphComputeViscousAccelerationRecord(HbsphSim sim, const PetscReal *u, PetscReal *av, PetscReal *c, PetscReal *gq)
{
  PetscFunctionBeginUser;
  PetscCall(ViscousAcceleration(sim, u, av, c, gq, PETSC_FALSE));
  PetscFunctionReturn(0);
}
