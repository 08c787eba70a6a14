// Device-side nearest-neighbour query on the hashed uniform grid (SceneGrid). The rule is the CPU
// one (plugins/likelihood neighbours.h): q is within r of p iff d2 <= r*r, d2 = dx*dx + dy*dy +
// dz*dz in float with dx = q.x - p.x; the nearest has the smallest d2, ties to the smaller
// original index. Compiled with -fmad=false so that d2 rounds exactly as on the CPU.
#pragma once

#include "internal.h"

namespace tpsc::cuda {

// Squared distance from c to cell i's interval along one axis, the interval widened a little so
// that float rounding of the cell assignment never prunes a cell that holds a candidate.
__device__ __forceinline__ float cell_gap2(float c, int i, float cell) {
  const float eps = 4e-7f * (fabsf(c) + cell) + 1e-9f;
  const float lo = static_cast<float>(i) * cell - eps, hi = lo + cell + 2.0f * eps;
  const float g = c < lo ? lo - c : (c > hi ? c - hi : 0.0f);
  return g * g;
}

__device__ __forceinline__ void scan_slots(const GridView& g, unsigned b, unsigned e, float px,
                                           float py, float pz, float& best, int& bslot) {
  for (unsigned k = b; k < e; ++k) {
    const float4 P = __ldg(&g.pos[k]);
    const float dx = P.x - px, dy = P.y - py, dz = P.z - pz;
    const float d2 = dx * dx + dy * dy + dz * dz;
    if (d2 < best || (d2 == best && (bslot < 0 || __ldg(&g.orig[k]) < __ldg(&g.orig[bslot])))) {
      best = d2;
      bslot = static_cast<int>(k);
    }
  }
}

// Slot of the nearest scene point within sqrt(r2) of p, or -1; *d2 gets its squared distance.
// rr is the radius widened for the cell ranges (r * 1.001 + 1e-7).
__device__ __forceinline__ int grid_nearest(const GridView& g, float px, float py, float pz,
                                            float r2, float rr, float* d2) {
  const float ic = g.inv_cell, cell = g.cell;
  const int y0 = __float2int_rd((py - rr) * ic), y1 = __float2int_rd((py + rr) * ic);
  const int z0 = __float2int_rd((pz - rr) * ic), z1 = __float2int_rd((pz + rr) * ic);
  float best = r2;
  int bslot = -1;
  const unsigned mask = g.mask;
  for (int iz = z0; iz <= z1; ++iz) {
    const float gz = cell_gap2(pz, iz, cell);
    if (gz > best) continue;
    for (int iy = y0; iy <= y1; ++iy) {
      const float gy = cell_gap2(py, iy, cell);
      const float rem = best - gz - gy;
      if (rem < 0.0f) continue;
      const float rx = sqrtf(rem) * 1.001f + 1e-7f;
      const int x0 = __float2int_rd((px - rx) * ic), x1 = __float2int_rd((px + rx) * ic);
      const unsigned base = static_cast<unsigned>(iy) * kHashY + static_cast<unsigned>(iz) * kHashZ;
      const unsigned a = (base + static_cast<unsigned>(x0)) & mask;
      const unsigned last = a + static_cast<unsigned>(x1 - x0);
      if (last <= mask) {
        scan_slots(g, __ldg(&g.begin[a]), __ldg(&g.begin[last + 1]), px, py, pz, best, bslot);
      } else {  // the row wraps around the end of the table
        scan_slots(g, __ldg(&g.begin[a]), __ldg(&g.begin[mask + 1]), px, py, pz, best, bslot);
        scan_slots(g, __ldg(&g.begin[0]), __ldg(&g.begin[(last & mask) + 1]), px, py, pz, best,
                   bslot);
      }
    }
  }
  *d2 = best;
  return bslot;
}

}  // namespace tpsc::cuda
