/* The viscous operators of issue 14 as pure functions of one pair or one particle (PHYSICS.md "Viscous
   step", docs/OPERATORS.md): shared by the shear rate, the viscous residual, the Picard matrix and the
   unit tests, and modelled independently by scripts/lattice_reference.py (StripModel).

   Notation: fluid particle i, neighbour j, r_ij = x_i - x_j = -r_ji, grad_i W_ij = F r_ij, V_j = m_j/rho_j,
   K_ij the Morris pair coefficient of viscous_pair.h (a_v,i = sum_j mu_ij K_ij (u_j - u_i)), G[a*d+b] =
   d u_a / d x_b. A wall particle j with velocity U_w, at distance d_j behind the wall surface, seen from a
   fluid particle at distance d_i (wall normal n into the fluid, P = I - n n):

     deconvolved        the shear rate's gradient 2 G_i - <G>_i (one van Cittert step: the corrected gradient is the
                        kernel-smoothed gradient, W * grad u, to O(h^2); 2 G - W * G removes that smoothing to O(h^4)),
                        <f>_i = sum_j w_ij f_j over the fluid, j = i included, w_ij = V_j W_ij (1 + b_i . r_ji) / s_i,
                        b_i = -[sum_j V_j W_ij r_ji (x) r_ji]^-1 sum_j V_j W_ij r_ji (linear fields reproduced);
     velocity gradient  G_i = S_i R_i,  S_i = sum_j V_j du_ij (x) grad_i W_ij,
                        R_i = I (-shear_gradient sph) or M_i^-1 (corrected), M_i = sum_j V_j r_ji (x) grad_i W_ij;
     wall differences   du_ij = u_j - u_i = -f (u_i - U_w) [+ G_i v_ij], f = 1 (walls at rest), beta (Morris),
                        beta^2 (quadratic), beta = min(beta_max, 1 + d_j/d_i);
                        quadratic: the parabola through U_w on the surface, u_i and the normal derivative G_i n,
                        with the tangential derivative vanishing linearly towards the wall:
                        v_ij = beta d_j n - (beta - 1) P r_ji (exact for quadratic u with u = U_w on a plane
                        wall). G_i depends on these values and they on G_i; the fixed point is closed form:
                        G_i = S0_i (M_i - sum_walls V_j v_ij (x) grad_i W_ij)^-1 (S0: the sum without the G_i v
                        terms), i.e. the walls' extrapolation folds into the renormalisation matrix;
     pair shear rate    G_ij = Gm + (du_ij - Gm r_ji) (x) r_ji / r^2, the velocity gradient at the pair's midpoint:
                        Gm = (G_i + G_j)/2 for fluid pairs, and for wall pairs the gradient of the wall extrapolation
                        half-way (HbsphWallMidpointGradient); mu_ij = mu_eff(gd(G_ij)). Second-order at the
                        midpoint, and zero inside a plug whatever its neighbours do: the yield surface stays sharp;
     operators          morris:     a_i = sum_j mu_ij K_ij du_ij
                        normalised: the same with K_ij 2/(n_i + n_j) (walls: K_ij/n_i), n_i = rho_i sum_j K_ij r^2/(2d),
                                    the kernel's second moment on the particles (1 in the continuum, 0.99727 on
                                    the benchmark's lattice): exact Laplacian of quadratics on a lattice;
                        consistent: a_i = sum_j K_ij (A_i : e_ij e_ij) [mu_ij du_ij - mu_i G_i r_ji], A_i symmetric
                                    with rho_i sum_j K_ij (A_i : e e) r_ij (x) r_ij / 2 = I: exact for quadratic u on any
                                    particle set given an exact gradient (Fatehi & Manzari 2011 in a scalar-weight
                                    form); it carries grad mu . grad u through mu_ij. */
#pragma once
#include <petscsys.h>
#include <hbsph/kernel.h>
#include <hbsph/viscous_pair.h>

typedef enum { HBSPH_GRADIENT_SPH, HBSPH_GRADIENT_CORRECTED, HBSPH_GRADIENT_DECONVOLVED } HbsphShearGradient;
typedef enum { HBSPH_SHEAR_RATE_PARTICLE, HBSPH_SHEAR_RATE_PAIR } HbsphShearRateKind;
typedef enum { HBSPH_VISC_OP_MORRIS, HBSPH_VISC_OP_NORMALISED, HBSPH_VISC_OP_CONSISTENT } HbsphViscOperator;
typedef enum { HBSPH_WALL_VEL_ZERO, HBSPH_WALL_VEL_MORRIS, HBSPH_WALL_VEL_QUADRATIC } HbsphWallVelocity;

/* Inverse of a dim x dim matrix (row-major); PETSC_FALSE if it is (nearly) singular. */
static inline PetscBool HbsphInvertMatrix(PetscInt d, const PetscReal *M, PetscReal *Minv)
{
  if (d == 2) {
    const PetscReal det = M[0] * M[3] - M[1] * M[2];
    if (PetscAbsReal(det) < 1e-12 * (PetscAbsReal(M[0] * M[3]) + PetscAbsReal(M[1] * M[2]) + 1e-300)) return PETSC_FALSE;
    Minv[0] = M[3] / det;
    Minv[1] = -M[1] / det;
    Minv[2] = -M[2] / det;
    Minv[3] = M[0] / det;
    return PETSC_TRUE;
  }
  const PetscReal c00 = M[4] * M[8] - M[5] * M[7], c01 = M[5] * M[6] - M[3] * M[8], c02 = M[3] * M[7] - M[4] * M[6];
  const PetscReal det = M[0] * c00 + M[1] * c01 + M[2] * c02;
  PetscReal       scale = 0.0;
  for (PetscInt k = 0; k < 9; k++) scale = PetscMax(scale, PetscAbsReal(M[k]));
  if (scale == 0.0 || PetscAbsReal(det) < 1e-12 * scale * scale * scale) return PETSC_FALSE;
  Minv[0] = c00 / det;
  Minv[1] = (M[2] * M[7] - M[1] * M[8]) / det;
  Minv[2] = (M[1] * M[5] - M[2] * M[4]) / det;
  Minv[3] = c01 / det;
  Minv[4] = (M[0] * M[8] - M[2] * M[6]) / det;
  Minv[5] = (M[2] * M[3] - M[0] * M[5]) / det;
  Minv[6] = c02 / det;
  Minv[7] = (M[1] * M[6] - M[0] * M[7]) / det;
  Minv[8] = (M[0] * M[4] - M[1] * M[3]) / det;
  return PETSC_TRUE;
}

/* f of the wall difference du = -f (u_i - U_w): 1 at rest, beta Morris, beta^2 quadratic (beta of
   HbsphMorrisBeta, viscous_pair.h). */
static inline PetscReal HbsphWallDiffFactor(HbsphWallVelocity kind, PetscReal beta)
{
  return kind == HBSPH_WALL_VEL_ZERO ? 1.0 : (kind == HBSPH_WALL_VEL_MORRIS ? beta : beta * beta);
}

/* v_ij = beta d_j n - (beta - 1) (r_ji - (n . r_ji) n) of the quadratic wall: du_ij = -beta^2 (u_i - U_w) + G_i v_ij. */
static inline void HbsphQuadraticWallVector(PetscInt d, PetscReal beta, PetscReal d_j, const PetscReal *n, const PetscReal *rji, PetscReal *v)
{
  const PetscReal nr = HbsphDot(d, n, rji);
  for (PetscInt a = 0; a < d; a++) v[a] = beta * d_j * n[a] - (beta - 1.0) * (rji[a] - nr * n[a]);
}

/* One pair's part of the gradient matrix whose inverse is R_i: M[a*d+b] += V_j e_a (grad_i W_ij)_b,
   grad_i W_ij = F r_ij, with e = r_ji for the renormalisation (corrected gradient) and e = r_ji - v_ij
   (corrected) or -v_ij (SPH gradient, M starting from I) for a quadratic wall. */
static inline void HbsphGradientMatrixAdd(PetscInt d, PetscReal Vj, PetscReal F, const PetscReal *rij, const PetscReal *e, PetscReal *M)
{
  for (PetscInt a = 0; a < d; a++)
    for (PetscInt b = 0; b < d; b++) M[a * d + b] += Vj * e[a] * F * rij[b];
}

/* One pair's part of the raw gradient sum, S[a*d+b] += V_j du_a (grad_i W_ij)_b; G = S R. */
static inline void HbsphGradientAdd(PetscInt d, PetscReal Vj, PetscReal F, const PetscReal *rij, const PetscReal *du, PetscReal *S)
{
  for (PetscInt a = 0; a < d; a++) {
    const PetscReal c = Vj * du[a] * F;
    for (PetscInt b = 0; b < d; b++) S[a * d + b] += c * rij[b];
  }
}

/* G = S R (R NULL: the identity, the SPH gradient). */
static inline void HbsphGradientApply(PetscInt d, const PetscReal *S, const PetscReal *R, PetscReal *G)
{
  for (PetscInt a = 0; a < d; a++)
    for (PetscInt b = 0; b < d; b++) {
      if (!R) {
        G[a * d + b] = S[a * d + b];
        continue;
      }
      PetscReal s = 0.0;
      for (PetscInt c = 0; c < d; c++) s += S[a * d + c] * R[c * d + b];
      G[a * d + b] = s;
    }
}

/* The velocity difference a wall particle j shows fluid particle i, per component:
   du = -f (u_i - U_w) + (G_i v for the quadratic wall; v NULL otherwise). */
static inline void HbsphWallDifference(PetscInt d, PetscReal f, const PetscReal *ui, const PetscReal *Uw, const PetscReal *Gi, const PetscReal *v, PetscReal *du)
{
  for (PetscInt a = 0; a < d; a++) {
    du[a] = -f * (ui[a] - Uw[a]);
    if (v)
      for (PetscInt b = 0; b < d; b++) du[a] += Gi[a * d + b] * v[b];
  }
}

/* The pair's midpoint gradient G_ij = Gm + (du - Gm r_ji) (x) r_ji / r^2 (Gm given). */
static inline void HbsphPairGradientCorrect(PetscInt d, const PetscReal *Gm, const PetscReal *du, const PetscReal *rji, PetscReal r2, PetscReal *Gq)
{
  for (PetscInt a = 0; a < d; a++) {
    PetscReal e = du[a];
    for (PetscInt b = 0; b < d; b++) e -= Gm[a * d + b] * rji[b];
    e /= r2;
    for (PetscInt b = 0; b < d; b++) Gq[a * d + b] = Gm[a * d + b] + e * rji[b];
  }
}

/* A fluid pair's midpoint gradient: Gm = (G_i + G_j)/2, then HbsphPairGradientCorrect. */
static inline void HbsphPairGradient(PetscInt d, const PetscReal *Gi, const PetscReal *Gj, const PetscReal *du, const PetscReal *rji, PetscReal r2, PetscReal *Gq)
{
  PetscReal Gm[HBSPH_MAX_DIM * HBSPH_MAX_DIM];
  for (PetscInt k = 0; k < d * d; k++) Gm[k] = 0.5 * (Gi[k] + Gj[k]);
  HbsphPairGradientCorrect(d, Gm, du, rji, r2, Gq);
}

/* A wall pair's midpoint gradient: Gm = G_i (walls at rest), or the gradient of the wall extrapolation
   half-way between i and j: Morris G_i + (s - G_i n) (x) n; quadratic G_i - beta (G_i n - s) (x) n - (beta/2) G_i P;
   with s = beta (u_i - U_w) / (d_i + d_j), the pair's secant along n ((u_i - U_w)/d_i when beta is not
   capped). Then HbsphPairGradientCorrect with the wall difference du. */
static inline void HbsphWallPairGradient(PetscInt d, HbsphWallVelocity kind, PetscReal beta, PetscReal d_i, PetscReal d_j, const PetscReal *n, const PetscReal *Gi, const PetscReal *ui, const PetscReal *Uw, const PetscReal *du, const PetscReal *rji, PetscReal r2, PetscReal *Gq)
{
  PetscReal Gm[HBSPH_MAX_DIM * HBSPH_MAX_DIM];
  for (PetscInt k = 0; k < d * d; k++) Gm[k] = Gi[k];
  if (kind != HBSPH_WALL_VEL_ZERO) {
    const PetscReal dd = d_i + d_j;
    for (PetscInt a = 0; a < d; a++) {
      PetscReal gn = 0.0, s = dd > 0.0 ? beta * (ui[a] - Uw[a]) / dd : 0.0;
      for (PetscInt b = 0; b < d; b++) gn += Gi[a * d + b] * n[b];
      if (kind == HBSPH_WALL_VEL_MORRIS) {
        for (PetscInt b = 0; b < d; b++) Gm[a * d + b] += (s - gn) * n[b];
      } else {
        for (PetscInt b = 0; b < d; b++) {
          /* (G_i P)_ab = G_ab - gn_a n_b */
          Gm[a * d + b] += -beta * (gn - s) * n[b] - 0.5 * beta * (Gi[a * d + b] - gn * n[b]);
        }
      }
    }
  }
  HbsphPairGradientCorrect(d, Gm, du, rji, r2, Gq);
}

/* The normalised operator: n_i += K_ij r^2 / (2d) over all neighbours. */
static inline PetscReal HbsphLaplacianMoment(PetscInt d, PetscReal K, PetscReal r2)
{
  return K * r2 / (2.0 * d);
}

/* Pair weight of the normalised operator: 2/(n_i + n_j) (fluid j), 1/n_i (wall j: n_j < 0 passed). */
static inline PetscReal HbsphNormalisedWeight(PetscReal n_i, PetscReal n_j)
{
  return n_j < 0.0 ? 1.0 / n_i : 2.0 / (n_i + n_j);
}

/* The consistent operator's A_i, stored as its d(d+1)/2 independent entries: 2D (A_xx, A_yy, A_xy),
   3D (A_xx, A_yy, A_zz, A_xy, A_xz, A_yz). HbsphConsistentIndex gives the pair (a, b) of entry k. */
#define HBSPH_SYM_MAX 6
static inline PetscInt HbsphSymSize(PetscInt d)
{
  return d * (d + 1) / 2;
}

static inline void HbsphSymIndex(PetscInt d, PetscInt k, PetscInt *a, PetscInt *b)
{
  static const PetscInt i2[3][2] = {{0, 0}, {1, 1}, {0, 1}}, i3[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  *a = d == 2 ? i2[k][0] : i3[k][0];
  *b = d == 2 ? i2[k][1] : i3[k][1];
}

/* A : e e for the unit vector e = r_ij / r, A given by its independent entries. */
static inline PetscReal HbsphConsistentWeight(PetscInt d, const PetscReal *A, const PetscReal *rij, PetscReal r2)
{
  PetscReal w = 0.0;
  for (PetscInt k = 0; k < HbsphSymSize(d); k++) {
    PetscInt a, b;
    HbsphSymIndex(d, k, &a, &b);
    w += (a == b ? 1.0 : 2.0) * A[k] * rij[a] * rij[b];
  }
  return w / r2;
}

/* One pair's part of the system for A_i: Mc[k*ns+l] += K (r_a r_b / 2) (coefficient of A_l in A : e e),
   row k = the entry (a, b) of sum_j K (A : e e) r r / 2, column l = the unknown A_l. */
static inline void HbsphConsistentMatrixAdd(PetscInt d, PetscReal K, const PetscReal *rij, PetscReal r2, PetscReal *Mc)
{
  const PetscInt ns = HbsphSymSize(d);
  for (PetscInt k = 0; k < ns; k++) {
    PetscInt a, b;
    HbsphSymIndex(d, k, &a, &b);
    const PetscReal rr = 0.5 * K * rij[a] * rij[b];
    for (PetscInt l = 0; l < ns; l++) {
      PetscInt c, e;
      HbsphSymIndex(d, l, &c, &e);
      Mc[k * ns + l] += rr * (c == e ? 1.0 : 2.0) * rij[c] * rij[e] / r2;
    }
  }
}

/* Solve Mc A = (identity's entries) by Gaussian elimination with partial pivoting; PETSC_FALSE if singular. */
static inline PetscBool HbsphConsistentSolve(PetscInt d, const PetscReal *Mc, PetscReal *A)
{
  const PetscInt ns = HbsphSymSize(d);
  PetscReal      M[HBSPH_SYM_MAX * HBSPH_SYM_MAX], rhs[HBSPH_SYM_MAX], scale = 0.0;
  for (PetscInt k = 0; k < ns * ns; k++) {
    M[k]  = Mc[k];
    scale = PetscMax(scale, PetscAbsReal(M[k]));
  }
  for (PetscInt k = 0; k < ns; k++) {
    PetscInt a, b;
    HbsphSymIndex(d, k, &a, &b);
    rhs[k] = a == b ? 1.0 : 0.0;
  }
  if (scale == 0.0) return PETSC_FALSE;
  for (PetscInt c = 0; c < ns; c++) {
    PetscInt p = c;
    for (PetscInt r = c + 1; r < ns; r++)
      if (PetscAbsReal(M[r * ns + c]) > PetscAbsReal(M[p * ns + c])) p = r;
    if (PetscAbsReal(M[p * ns + c]) < 1e-12 * scale) return PETSC_FALSE;
    if (p != c) {
      for (PetscInt k = 0; k < ns; k++) {
        const PetscReal t = M[c * ns + k];
        M[c * ns + k]     = M[p * ns + k];
        M[p * ns + k]     = t;
      }
      const PetscReal t = rhs[c];
      rhs[c]            = rhs[p];
      rhs[p]            = t;
    }
    for (PetscInt r = c + 1; r < ns; r++) {
      const PetscReal f = M[r * ns + c] / M[c * ns + c];
      for (PetscInt k = c; k < ns; k++) M[r * ns + k] -= f * M[c * ns + k];
      rhs[r] -= f * rhs[c];
    }
  }
  for (PetscInt c = ns - 1; c >= 0; c--) {
    PetscReal s = rhs[c];
    for (PetscInt k = c + 1; k < ns; k++) s -= M[c * ns + k] * A[k];
    A[c] = s / M[c * ns + c];
  }
  return PETSC_TRUE;
}

/* The linear-consistent kernel interpolation of -shear_gradient deconvolved: one fluid pair's part of the
   moments M1 += V_j W_ij r_ji, M2 += V_j W_ij r_ji (x) r_ji. */
static inline void HbsphInterpolationMomentsAdd(PetscInt d, PetscReal Vj, PetscReal W, const PetscReal *rji, PetscReal *M1, PetscReal *M2)
{
  for (PetscInt a = 0; a < d; a++) {
    M1[a] += Vj * W * rji[a];
    for (PetscInt b = 0; b < d; b++) M2[a * d + b] += Vj * W * rji[a] * rji[b];
  }
}

/* b = -M2^-1 M1 (zero if M2 is singular: the Shepard interpolation). */
static inline void HbsphInterpolationCorrection(PetscInt d, const PetscReal *M1, const PetscReal *M2, PetscReal *b)
{
  PetscReal M2inv[HBSPH_MAX_DIM * HBSPH_MAX_DIM];
  for (PetscInt a = 0; a < d; a++) b[a] = 0.0;
  if (!HbsphInvertMatrix(d, M2, M2inv)) return;
  for (PetscInt a = 0; a < d; a++)
    for (PetscInt c = 0; c < d; c++) b[a] -= M2inv[a * d + c] * M1[c];
}

/* The unnormalised weight V_j W_ij (1 + b_i . r_ji) (the self term: V_i W(0)). */
static inline PetscReal HbsphInterpolationWeight(PetscInt d, PetscReal Vj, PetscReal W, const PetscReal *b, const PetscReal *rji)
{
  return Vj * W * (1.0 + HbsphDot(d, b, rji));
}
