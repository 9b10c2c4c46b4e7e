/* The contact sums of grasp.GraspSimulator.measure in C, on the Python bindings' own mjData (its
 * _address), called through ctypes (grasp.py, native.py).
 *
 * Why: a grasp measures its forces ~6 times, and the Python loop over the dozen contacts (through
 * the bindings' contact views) costs ~15-25 us each time; here it is a microsecond. The same sums in
 * the same order as the Python loop, so the two give the same bits (compile with
 * -ffp-contract=off, setup.py); tests/test_native_kernels.py compares them.
 */
#include <math.h>

#include <mujoco/mujoco.h>

/* forces[slot[g]] += the normal force of every contact between geom `obj` and a geom g with
 * slot[g] >= 0, in contact order (forces has 7 entries, zeroed here); *deepest: the smallest
 * distance of the contacts that have a constraint row (INFINITY if none). */
void gripperopt_contact_forces(const mjData* d, int obj, const int* slot, double* forces, double* deepest) {
  double deep = INFINITY;
  for (int k = 0; k < 7; k++) forces[k] = 0.0;
  for (int i = 0; i < d->ncon; i++) {
    const mjContact* c = d->contact + i;
    int adr = c->efc_address;
    if (adr < 0) continue; /* beyond its margin: no constraint row, no force */
    if (c->dist < deep) deep = c->dist;
    int k;
    if (c->geom[0] == obj) {
      k = slot[c->geom[1]];
    } else if (c->geom[1] == obj) {
      k = slot[c->geom[0]];
    } else {
      continue;
    }
    if (k >= 0) forces[k] += d->efc_force[adr];
  }
  *deepest = deep;
}
