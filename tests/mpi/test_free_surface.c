/* Free-surface detection (src/free_surface.c) on a fluid block of a scene given on the command line (a dam
   break column against its wall and floor, a slump block on its floor), on 1 or 2 ranks:
   1. on the lattice, exactly the block's outer layer is flagged: the fluid particles with an empty lattice
      site next to them along an axis (neither fluid nor wall), none else;
   2. lambda, the class (surface, vicinity, interior) and the normal of every particle equal a brute-force
      evaluation of the same criterion over all particles of all ranks (O(N^2), no neighbour lists, no
      halo), on the lattice and after the fluid is disordered;
   3. the lattice values of lambda the thresholds rely on (free_surface.h): on a face (an empty site next to
      the particle along one axis only) between the thresholds 0.2 and 0.75 with a margin of 0.05 (0.50 on
      a flat face, up to 0.58 (2D) and 0.65 (3D) where it meets a wall), above 0.8 one row in.
   Tolerances: lambda and the normal are sums of ~30-100 terms in another order: 1e-12 (lambda ~ 1) and
   1e-9 (the normal, divided by the length of a sum that is small near the interior; classes with a
   normal in play have lambda <= 0.75, where that length is of order 1/dx). */
#include <hbsph/hbsph.h>
#include <hbsph/free_surface.h>

static PetscReal Hash01(PetscReal gid, PetscInt salt)
{
  unsigned long long z = (unsigned long long)gid * 0x9E3779B97F4A7C15ULL + (unsigned long long)salt * 0xBF58476D1CE4E5B9ULL;
  z                    = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z                    = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return (PetscReal)(z >> 11) / 9007199254740992.0;
}

static int failures = 0;
#define CHECK(cond, ...) \
  do { \
    if (!(cond)) { \
      failures++; \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "FAILED: " __VA_ARGS__)); \
      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "\n")); \
    } \
  } while (0)

/* every owned particle of every rank: x (dim), vol, kind */
typedef struct {
  PetscInt   n, d;
  PetscReal *x, *vol, *kind;
} All;

static PetscErrorCode Gather(HbsphSim sim, All *A)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim, w = d + 2;
  PetscMPIInt     n = (PetscMPIInt)(P->n_owned * w), *counts, *displs, total = 0;
  PetscReal      *mine, *all;

  PetscFunctionBeginUser;
  PetscCall(PetscMalloc3(P->n_owned * w + 1, &mine, sim->size, &counts, sim->size, &displs));
  for (PetscInt i = 0; i < P->n_owned; i++) {
    for (PetscInt k = 0; k < d; k++) mine[i * w + k] = P->x[i * d + k];
    mine[i * w + d]     = P->vol[i];
    mine[i * w + d + 1] = P->kind[i];
  }
  PetscCallMPI(MPI_Allgather(&n, 1, MPI_INT, counts, 1, MPI_INT, sim->comm));
  for (PetscMPIInt r = 0; r < sim->size; r++) {
    displs[r] = total;
    total += counts[r];
  }
  PetscCall(PetscMalloc1(total, &all));
  PetscCallMPI(MPI_Allgatherv(mine, n, MPIU_REAL, all, counts, displs, MPIU_REAL, sim->comm));
  A->n = total / w;
  A->d = d;
  PetscCall(PetscMalloc3(A->n * d, &A->x, A->n, &A->vol, A->n, &A->kind));
  for (PetscInt j = 0; j < A->n; j++) {
    for (PetscInt k = 0; k < d; k++) A->x[j * d + k] = all[j * w + k];
    A->vol[j]  = all[j * w + d];
    A->kind[j] = all[j * w + d + 1];
  }
  PetscCall(PetscFree(all));
  PetscCall(PetscFree3(mine, counts, displs));
  PetscFunctionReturn(0);
}

/* The criterion of free_surface.h for the point xi over all particles (itself excluded by r > 0). */
static void BruteForce(HbsphSim sim, const All *A, const PetscReal *xi, PetscReal *lambda, PetscReal *n, PetscReal *cls)
{
  const PetscInt  d = A->d;
  const PetscReal R = sim->kernel.support, hs = R / 3.0;
  PetscReal       B[9] = {0}, L[9], gc[3] = {0, 0, 0}, n2 = 0.0;

  for (PetscInt j = 0; j < A->n; j++) {
    PetscReal rji[3], r2 = 0.0;
    for (PetscInt k = 0; k < d; k++) {
      rji[k] = A->x[j * d + k] - xi[k];
      r2 += rji[k] * rji[k];
    }
    if (r2 == 0.0 || r2 >= R * R) continue;
    const PetscReal F = HbsphKernelF(&sim->kernel, PetscSqrtReal(r2));
    for (PetscInt a = 0; a < d; a++) {
      gc[a] -= F * rji[a] * A->vol[j];
      for (PetscInt b = 0; b < d; b++) B[a * d + b] -= F * rji[a] * A->vol[j] * rji[b];
    }
  }
  *lambda = HbsphRenormalisationInverse(d, B, HBSPH_FS_LAMBDA_FLOOR, L);
  for (PetscInt a = 0; a < d; a++) {
    n[a] = 0.0;
    for (PetscInt b = 0; b < d; b++) n[a] -= L[a * d + b] * gc[b];
    n2 += n[a] * n[a];
  }
  for (PetscInt a = 0; a < d && n2 > 0.0; a++) n[a] /= PetscSqrtReal(n2);
  if (*lambda <= HBSPH_FS_LAMBDA_SURFACE) *cls = HBSPH_FS_SURFACE;
  else if (*lambda > HBSPH_FS_LAMBDA_INTERIOR) *cls = HBSPH_FS_INTERIOR;
  else {
    PetscBool covered = PETSC_FALSE;
    for (PetscInt j = 0; j < A->n && !covered && n2 > 0.0; j++) {
      PetscReal rji[3], r2 = 0.0;
      for (PetscInt k = 0; k < d; k++) {
        rji[k] = A->x[j * d + k] - xi[k];
        r2 += rji[k] * rji[k];
      }
      if (r2 == 0.0 || r2 >= R * R) continue;
      covered = HbsphFreeSurfaceInScan(d, n, rji, hs);
    }
    *cls = covered ? HBSPH_FS_INTERIOR : HBSPH_FS_SURFACE;
  }
}

/* classes, lambda and normals of hbsph against the brute force; the vicinity: a surface particle of the
   brute force within the support */
static PetscErrorCode Compare(HbsphSim sim, const char *what)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  const PetscReal R = sim->kernel.support;
  All             A;
  PetscReal      *cls_all, loc[3] = {0, 0, 0};
  PetscInt        bad = 0, gbad, nsurf[2] = {0, 0};

  PetscFunctionBeginUser;
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphComputeFreeSurface(sim));
  PetscCall(Gather(sim, &A));
  PetscCall(PetscCalloc1(A.n, &cls_all));
  /* the brute-force class of every particle (walls interior), for the vicinity */
  for (PetscInt j = 0; j < A.n; j++) {
    PetscReal lam, n[3];
    if (A.kind[j] == (PetscReal)HBSPH_KIND_FLUID) BruteForce(sim, &A, &A.x[j * d], &lam, n, &cls_all[j]);
  }
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscReal lam, n[3], cls, nerr = 0.0;
    BruteForce(sim, &A, &P->x[i * d], &lam, n, &cls);
    if (cls != HBSPH_FS_SURFACE)
      for (PetscInt j = 0; j < A.n; j++) {
        PetscReal r2 = 0.0;
        for (PetscInt k = 0; k < d; k++) r2 += PetscSqr(A.x[j * d + k] - P->x[i * d + k]);
        if (r2 > 0.0 && r2 < R * R && cls_all[j] == HBSPH_FS_SURFACE) {
          cls = HBSPH_FS_VICINITY;
          break;
        }
      }
    for (PetscInt k = 0; k < d; k++) nerr = PetscMax(nerr, PetscAbsReal(n[k] - P->fsn[i * d + k]));
    loc[0] = PetscMax(loc[0], PetscAbsReal(lam - P->lambda[i]));
    if (P->lambda[i] <= HBSPH_FS_LAMBDA_INTERIOR) loc[1] = PetscMax(loc[1], nerr);
    if (cls != P->fs[i]) bad++;
    nsurf[0] += P->fs[i] == HBSPH_FS_SURFACE ? 1 : 0;
    nsurf[1] += P->fs[i] == HBSPH_FS_VICINITY ? 1 : 0;
  }
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, loc, 2, MPIU_REAL, MPIU_MAX, sim->comm));
  PetscCall(MPIU_Allreduce(&bad, &gbad, 1, MPIU_INT, MPI_SUM, sim->comm));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, nsurf, 2, MPIU_INT, MPI_SUM, sim->comm));
  CHECK(gbad == 0, "%s: %" PetscInt_FMT " particle(s) classed differently from the brute force", what, gbad);
  CHECK(loc[0] < 1e-12, "%s: lambda differs from the brute force by %g (tol 1e-12)", what, (double)loc[0]);
  CHECK(loc[1] < 1e-9, "%s: the normal differs from the brute force by %g (tol 1e-9)", what, (double)loc[1]);
  PetscCall(PetscPrintf(sim->comm, "%s: %" PetscInt_FMT " surface, %" PetscInt_FMT " vicinity; against the brute force: %" PetscInt_FMT " classes differ, lambda %.2e, normal %.2e\n", what, nsurf[0], nsurf[1], gbad, (double)loc[0], (double)loc[1]));
  PetscCall(PetscFree(cls_all));
  PetscCall(PetscFree3(A.x, A.vol, A.kind));
  PetscFunctionReturn(0);
}

/* On the lattice: flagged on the surface exactly where a lattice site next to the particle along an axis
   is empty; lambda of a flat surface's particles and of the row below them. */
static PetscErrorCode TestOuterLayer(HbsphSim sim)
{
  HbsphParticles *P = sim->P;
  const PetscInt  d = P->dim;
  All             A;
  PetscInt        c[4] = {0, 0, 0, 0}; /* outer not flagged, flagged not outer, outer, flagged */
  PetscReal       lam[2] = {PETSC_MAX_REAL, PETSC_MIN_REAL}, inner = PETSC_MAX_REAL;

  PetscFunctionBeginUser;
  HbsphParticlesComputeVolumes(P, PETSC_FALSE);
  PetscCall(HbsphComputeFreeSurface(sim));
  PetscCall(Gather(sim, &A));
  for (PetscInt i = 0; i < P->n_fluid; i++) {
    PetscInt  empty = 0;
    PetscBool outer, flagged = (PetscBool)(P->fs[i] == HBSPH_FS_SURFACE);
    for (PetscInt k = 0; k < d; k++)
      for (PetscInt sgn = -1; sgn <= 1; sgn += 2) {
        PetscBool found = PETSC_FALSE;
        for (PetscInt j = 0; j < A.n && !found; j++) {
          PetscReal r2 = 0.0;
          for (PetscInt a = 0; a < d; a++) r2 += PetscSqr(A.x[j * d + a] - P->x[i * d + a] - (a == k ? sgn * sim->dx : 0.0));
          found = (PetscBool)(r2 < 1e-12 * sim->dx * sim->dx);
        }
        empty += found ? 0 : 1;
      }
    outer = (PetscBool)(empty > 0);
    c[0] += outer && !flagged;
    c[1] += flagged && !outer;
    c[2] += outer;
    c[3] += flagged;
    if (outer && empty == 1) { /* on a face, away from edges and corners */
      lam[0] = PetscMin(lam[0], P->lambda[i]);
      lam[1] = PetscMax(lam[1], P->lambda[i]);
    }
    if (!outer) inner = PetscMin(inner, P->lambda[i]);
  }
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, c, 4, MPIU_INT, MPI_SUM, sim->comm));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &lam[0], 1, MPIU_REAL, MPIU_MIN, sim->comm));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &lam[1], 1, MPIU_REAL, MPIU_MAX, sim->comm));
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &inner, 1, MPIU_REAL, MPIU_MIN, sim->comm));
  CHECK(c[0] == 0 && c[1] == 0 && c[2] > 0, "lattice: %" PetscInt_FMT " outer-layer particles not flagged, %" PetscInt_FMT " flagged not in it (of %" PetscInt_FMT " outer)", c[0], c[1], c[2]);
  /* the lattice values of free_surface.h, with the margins the thresholds leave (>= 0.05) */
  CHECK(lam[0] > HBSPH_FS_LAMBDA_SURFACE + 0.05 && lam[1] < HBSPH_FS_LAMBDA_INTERIOR - 0.05, "lattice: lambda on a face %g .. %g, expected within (0.25, 0.7)", (double)lam[0], (double)lam[1]);
  CHECK(inner > HBSPH_FS_LAMBDA_INTERIOR + 0.05, "lattice: smallest lambda inside the outer layer %g, expected > 0.8", (double)inner);
  PetscCall(PetscPrintf(sim->comm, "lattice: %" PetscInt_FMT " in the outer layer, %" PetscInt_FMT " flagged, %" PetscInt_FMT " + %" PetscInt_FMT " mismatches; lambda on a face %.4f .. %.4f, inside >= %.4f\n", c[2], c[3], c[0], c[1], (double)lam[0], (double)lam[1], (double)inner));
  PetscCall(PetscFree3(A.x, A.vol, A.kind));
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  HbsphSim sim;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(PetscOptionsInsertString(NULL, "-allow_unused_options"));
  PetscCall(HbsphSimCreate(PETSC_COMM_WORLD, &sim));
  PetscCall(HbsphSimSetFromOptions(sim));
  PetscCall(HbsphSimSetUp(sim));
  PetscCheck(sim->terms.free_surface, PETSC_COMM_WORLD, PETSC_ERR_USER_INPUT, "give a scene with a free surface (-scene dambreak, slump, ...)");
  PetscCall(TestOuterLayer(sim));
  PetscCall(Compare(sim, "lattice"));
  {
    HbsphParticles *P = sim->P;
    const PetscInt  d = P->dim;
    for (PetscInt i = 0; i < P->n_fluid; i++)
      for (PetscInt k = 0; k < d; k++) P->x[i * d + k] += 0.4 * sim->dx * (Hash01(P->gid[i], 1 + k) - 0.5);
    PetscCall(HbsphSimRebuild(sim));
  }
  PetscCall(Compare(sim, "disordered"));
  PetscCall(HbsphSimDestroy(&sim));
  PetscCall(HbsphSceneFinalizePackage());
  PetscCall(HbsphRheologyFinalizePackage());
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%d failure(s)\n", failures));
  PetscCall(PetscFinalize());
  return failures ? 1 : 0;
}
