/* The static solve of grasp.GraspSimulator.static_solve in C, on the Python bindings' own
 * mjModel / mjData (their _address), called through ctypes (native.py).
 *
 * Why: per grasp the solve's ~73 mj_forward calls cost ~12 us each in MuJoCo but the Python
 * loop around them ~1.9 ms. This is the same loop, the same arithmetic in the same order as the
 * Python path (grasp.py and linalg.py), so the two give the same bits: compile with -O2
 * -ffp-contract=off and never -ffast-math (setup.py). Change one only together with the other;
 * tests/test_native_static.py compares them.
 *
 * Not here: tendon friction (the residual then updates the tensions between two forward passes,
 * in Python); grasp.py keeps the Python path for it.
 */
#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define GO_MAXV 32 /* the largest nv (and basis width) the fixed work arrays take */
#define GO_JACOBI_TOL_ULPS 1.0
#define GO_JACOBI_MAX_SWEEPS 30
#define GO_EPS 2.220446049250313e-16

/* The MuJoCo the library was compiled against (its header's mjVERSION_HEADER), and the version
 * string of the libmujoco it is linked to: native.py refuses the library if either differs from
 * the bindings'. */
int gripperopt_mujoco_header_version(void) { return mjVERSION_HEADER; }
const char* gripperopt_mujoco_version_string(void) { return mj_versionString(); }
int gripperopt_max_nv(void) { return GO_MAXV; }
/* The calling convention native.py declares (native.ABI): raised where a signature changes, so
 * that a library built from older sources is refused instead of called with the wrong arguments.
 * 2: gripperopt_static_solve takes ``warm`` (2026-12-24). */
int gripperopt_abi(void) { return 2; }

/* max |x_i|, NaN if any is NaN (numpy's max) */
static double absmax(const double* x, int n) {
  double mx = fabs(x[0]);
  for (int i = 1; i < n; i++) {
    double a = fabs(x[i]);
    if (a > mx || isnan(a)) {
      mx = a;
      if (isnan(a)) return a;
    }
  }
  return mx;
}

/* grasp.GraspSimulator.residual without tendon friction */
static void residual(const mjModel* m, mjData* d, const double* q, double* r, long long* forwards) {
  int nv = m->nv;
  memcpy(d->qpos, q, sizeof(double) * nv);
  for (int i = 0; i < nv; i++) d->qvel[i] = 0.0;
  mj_forward(m, d);
  (*forwards)++;
  for (int i = 0; i < nv; i++) r[i] = d->qfrc_smooth[i] + d->qfrc_constraint[i];
}

/* linalg.pinv_rows: out (n x m, row-major) = pinv of a (m x n, row-major) */
void gripperopt_pinv(const double* a, int m, int n, double rcond, double* out) {
  double cols[GO_MAXV][GO_MAXV]; /* cols[j][i] = a[i][j], rotated */
  double v[GO_MAXV][GO_MAXV];    /* v[j][i]: column j of V */
  double sigma[GO_MAXV];
  double w[GO_MAXV];
  for (int j = 0; j < n; j++) {
    for (int i = 0; i < m; i++) cols[j][i] = a[i * n + j];
    for (int i = 0; i < n; i++) v[j][i] = (i == j) ? 1.0 : 0.0;
  }
  double tol = GO_JACOBI_TOL_ULPS * (double)m * GO_EPS;
  for (int sweep = 0; sweep < GO_JACOBI_MAX_SWEEPS; sweep++) {
    int rotated = 0;
    for (int p = 0; p < n - 1; p++) {
      for (int q = p + 1; q < n; q++) {
        double* ap = cols[p];
        double* aq = cols[q];
        double alpha = 0.0, beta = 0.0, gamma = 0.0;
        for (int i = 0; i < m; i++) {
          double x = ap[i], y = aq[i];
          alpha += x * x;
          beta += y * y;
          gamma += x * y;
        }
        if (!(fabs(gamma) > tol * (sqrt(alpha) * sqrt(beta)))) continue;
        rotated = 1;
        double zeta = (beta - alpha) / (2.0 * gamma);
        double t = copysign(1.0, zeta) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
        double c = 1.0 / sqrt(1.0 + t * t);
        double s = c * t;
        for (int i = 0; i < m; i++) {
          double x = ap[i], y = aq[i];
          ap[i] = c * x - s * y;
          aq[i] = s * x + c * y;
        }
        double* vp = v[p];
        double* vq = v[q];
        for (int i = 0; i < n; i++) {
          double x = vp[i], y = vq[i];
          vp[i] = c * x - s * y;
          vq[i] = s * x + c * y;
        }
      }
    }
    if (!rotated) break;
  }
  for (int j = 0; j < n; j++) {
    double ss = 0.0;
    for (int i = 0; i < m; i++) ss += cols[j][i] * cols[j][i];
    sigma[j] = sqrt(ss);
  }
  double smax = 0.0;
  for (int j = 0; j < n; j++)
    if (sigma[j] > smax) smax = sigma[j];
  double cutoff = rcond * smax;
  for (int k = 0; k < n * m; k++) out[k] = 0.0;
  for (int j = 0; j < n; j++) {
    double sj = sigma[j];
    if (!(sj > cutoff)) continue;
    double inv = 1.0 / sj;
    for (int i = 0; i < m; i++) w[i] = (cols[j][i] * inv) * inv;
    for (int k = 0; k < n; k++) {
      double vkj = v[j][k];
      for (int r = 0; r < m; r++) out[k * m + r] += vkj * w[r];
    }
  }
}

/* grasp.GraspSimulator.static_solve without tendon friction, from d's qpos.
 *
 * basis: nv x nb, row-major (the finite-difference directions). jpinv: nv x nv out, the last
 * operator basis @ pinv(J) used (warm != 0: in too, the operator to start from, kept like a chord
 * step's: rebuilt where it stops the residual falling fast); *have_jpinv: 1 if one was built (or the
 * warm one used to converge). *forwards: mj_forward calls
 * added. Returns 1 converged, 0 not converged, -1 a non-finite residual (the Python path raises
 * "simulation unstable"), -2 nv or nb out of range (nothing done). */
int gripperopt_static_solve(const mjModel* m, mjData* d, const double* basis, int nb, int max_iter,
                            double tol, double fd_eps, double rcond, double* jpinv, int warm,
                            int* have_jpinv, long long* forwards) {
  int nv = m->nv;
  *have_jpinv = 0;
  if (nv < 1 || nv > GO_MAXV || nb < 1 || nb > nv || m->nq != nv) return -2;
  double q[GO_MAXV], r[GO_MAXV], qk[GO_MAXV], rk[GO_MAXV], dq[GO_MAXV];
  double q_new[GO_MAXV], r_new[GO_MAXV];
  double J[GO_MAXV * GO_MAXV], P[GO_MAXV * GO_MAXV];
  memcpy(q, d->qpos, sizeof(double) * nv);
  residual(m, d, q, r, forwards);
  int fresh = 0, have_J = warm != 0, built = warm != 0;
  for (int it = 0; it < max_iter; it++) {
    double rn = absmax(r, nv);
    if (!isfinite(rn)) return -1;
    if (rn < tol) {
      *have_jpinv = built;
      return 1;
    }
    if (!have_J) {
      for (int k = 0; k < nb; k++) {
        for (int i = 0; i < nv; i++) qk[i] = q[i] + fd_eps * basis[i * nb + k];
        residual(m, d, qk, rk, forwards);
        for (int i = 0; i < nv; i++) J[i * nb + k] = (rk[i] - r[i]) / fd_eps;
      }
      gripperopt_pinv(J, nv, nb, rcond, P); /* nb x nv */
      for (int i = 0; i < nv; i++) {        /* linalg.matmul_rows(basis, P) */
        for (int c = 0; c < nv; c++) jpinv[i * nv + c] = 0.0;
        for (int k = 0; k < nb; k++) {
          double bik = basis[i * nb + k];
          for (int c = 0; c < nv; c++) jpinv[i * nv + c] += bik * P[k * nv + c];
        }
      }
      have_J = fresh = built = 1;
    }
    for (int i = 0; i < nv; i++) { /* linalg.neg_matvec */
      double s = 0.0;
      for (int c = 0; c < nv; c++) s += jpinv[i * nv + c] * r[c];
      dq[i] = -s;
    }
    double step = 1.0;
    double rn_new = 0.0;
    int ok = 0;
    for (int ls = 0; ls < 8; ls++) {
      for (int i = 0; i < nv; i++) q_new[i] = q[i] + step * dq[i];
      residual(m, d, q_new, r_new, forwards);
      rn_new = absmax(r_new, nv);
      if (rn_new < rn) {
        ok = 1;
        break;
      }
      step *= 0.5;
    }
    if (!ok) {
      if (fresh) {
        residual(m, d, q, rk, forwards);
        return 0;
      }
      have_J = 0; /* a stale Jacobian: rebuild it and try again from q */
      residual(m, d, q, rk, forwards);
      continue;
    }
    if (rn_new > 0.25 * rn) have_J = 0;
    fresh = 0;
    memcpy(q, q_new, sizeof(double) * nv);
    memcpy(r, r_new, sizeof(double) * nv);
  }
  int converged = absmax(r, nv) < tol;
  if (converged) *have_jpinv = built;
  return converged;
}
