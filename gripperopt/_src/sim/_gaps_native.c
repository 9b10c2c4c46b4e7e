/* The object-to-open-hand gaps of geometry.circle_quads_gaps and geometry.quad_quads_gaps in C,
 * called through ctypes (native.py) by scenes.start_height's scans.
 *
 * Why: a scene load runs up to three gap scans (the start height: one height, 601, then 500), and
 * in numpy each costs ~70-280 us of per-call overhead (a few dozen small array operations), ~8 %
 * of a run's evaluation time; here each is a few microseconds. The arithmetic is numpy's,
 * element by element in the same order (every numpy operation there is elementwise, no BLAS), so
 * the two give the same bits: compile with -ffp-contract=off and never -ffast-math (setup.py).
 * Change one only together with the other; tests/test_native_kernels.py compares them.
 */
#include <math.h>

/* numpy's maximum / minimum / clip on numbers that are not NaN */
static double go_max(double a, double b) { return a >= b ? a : b; }
static double go_min(double a, double b) { return a <= b ? a : b; }
static double go_clip(double x, double lo, double hi) { return go_min(go_max(x, lo), hi); }

/* Smallest gap from circles of `radius` centred at centres (K, 2) to any of the R convex quads
 * `quads` (R, 4, 2, corners in order): out (K,). geometry.circle_quads_gaps. */
void gripperopt_circle_quads_gaps(const double* centres, int K, double radius, const double* quads, int R,
                                  double* out) {
  for (int k = 0; k < K; k++) out[k] = INFINITY;
  for (int r = 0; r < R; r++) {
    const double* q = quads + 8 * r;
    double ox = q[0], oz = q[1];
    double e1x = q[2] - ox, e1z = q[3] - oz, e3x = q[6] - ox, e3z = q[7] - oz;
    double l1 = sqrt(e1x * e1x + e1z * e1z), l3 = sqrt(e3x * e3x + e3z * e3z);
    double a1x = e1x / l1, a1z = e1z / l1, a3x = e3x / l3, a3z = e3z / l3;
    for (int k = 0; k < K; k++) {
      double px = centres[2 * k] - ox, pz = centres[2 * k + 1] - oz;
      double s_raw = px * a1x + pz * a1z, t_raw = px * a3x + pz * a3z;
      double s = go_clip(s_raw, 0.0, l1), t = go_clip(t_raw, 0.0, l3);
      double dx = px - s * a1x - t * a3x, dz = pz - s * a1z - t * a3z;
      double dist = sqrt(dx * dx + dz * dz);
      int inside = s_raw > 0 && s_raw < l1 && t_raw > 0 && t_raw < l3;
      double v = inside ? -dist - radius : dist - radius;
      if (r == 0 || v < out[k]) out[k] = v;
    }
  }
}

static void go_unit(double x, double z, double* u) {
  double n = sqrt(x * x + z * z);
  u[0] = x / n;
  u[1] = z / n;
}

/* Smallest separating-axis gap between quad `a` (4, 2) moved by each row of shifts (K, 2) and
 * any of the R quads `quads` (R, 4, 2): out (K,). geometry.quad_quads_gaps. */
void gripperopt_quad_quads_gaps(const double* a, const double* shifts, int K, const double* quads, int R,
                                double* out) {
  double own[2][2];
  go_unit(a[2] - a[0], a[3] - a[1], own[0]);
  go_unit(a[4] - a[2], a[5] - a[3], own[1]);
  for (int k = 0; k < K; k++) out[k] = INFINITY;
  for (int r = 0; r < R; r++) {
    const double* q = quads + 8 * r;
    double axes[4][2];
    axes[0][0] = own[0][0], axes[0][1] = own[0][1], axes[1][0] = own[1][0], axes[1][1] = own[1][1];
    go_unit(q[2] - q[0], q[3] - q[1], axes[2]);
    go_unit(q[4] - q[2], q[5] - q[3], axes[3]);
    double pa_min[4], pa_max[4], pb_min[4], pb_max[4];
    for (int i = 0; i < 4; i++) {
      for (int j = 0; j < 4; j++) {
        double pa = a[2 * j] * axes[i][0] + a[2 * j + 1] * axes[i][1];
        double pb = q[2 * j] * axes[i][0] + q[2 * j + 1] * axes[i][1];
        pa_min[i] = j == 0 ? pa : go_min(pa_min[i], pa);
        pa_max[i] = j == 0 ? pa : go_max(pa_max[i], pa);
        pb_min[i] = j == 0 ? pb : go_min(pb_min[i], pb);
        pb_max[i] = j == 0 ? pb : go_max(pb_max[i], pb);
      }
    }
    for (int k = 0; k < K; k++) {
      double g = 0.0;
      for (int i = 0; i < 4; i++) {
        double off = shifts[2 * k] * axes[i][0] + shifts[2 * k + 1] * axes[i][1];
        double gi = go_max(pb_min[i] - (pa_max[i] + off), (pa_min[i] + off) - pb_max[i]);
        g = i == 0 ? gi : go_max(g, gi);
      }
      if (r == 0 || g < out[k]) out[k] = g;
    }
  }
}
