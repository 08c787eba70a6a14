// Scene neighbour structures for the likelihood (docs/likelihood.md, "Neighbour structures").
// Both are built once per frame over the scene and answer "the true nearest scene point within
// r" exactly, with the same tie-breaking rule, so they are interchangeable:
//   - DenseGrid: a dense array of cell offsets over the scene's bounding box (cell size >= r),
//     points sorted by cell (counting sort, stable), so that the three x-adjacent cells of a row
//     are one contiguous range: a query scans at most 9 ranges.
//   - HashGrid: a hashed uniform voxel grid (cell size r, open addressing), points sorted by
//     cell; a query looks up at most 27 cells. Needs no bounding-box sized memory.
// Rule: q is "within r" of p iff d2 <= r*r with d2 = dx*dx + dy*dy + dz*dz in float
// (dx = q.x - p.x); the nearest is the one with the smallest d2, ties to the smaller original
// scene index. Non-finite scene points are ignored.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace tpsc::lik {

enum class Structure { Dense, Hash };

inline const char* to_string(Structure s) { return s == Structure::Dense ? "dense" : "hash"; }
Structure parse_structure(const std::string& s);  // "dense" | "hash"; throws invalid_argument

struct GridPoint {
  float x, y, z;
  std::uint32_t index;  // into the scene cloud as given to build()
};

// Common part: points sorted by cell, the search radius and the grid geometry.
class SortedCells {
 public:
  // Sorted points (slot order). slot -> original index: points()[slot].index.
  const std::vector<GridPoint>& points() const { return pts_; }
  float radius() const { return r_; }
  float cell_size() const { return s_; }
  std::size_t memory_bytes() const { return mem_; }

 protected:
  std::vector<GridPoint> pts_;
  float r_ = 0.01f, r2_ = 1e-4f, rr_ = 0.01f;  // rr_: radius widened by a tiny margin for cell ranges
  float s_ = 0.01f, inv_s_ = 100.0f, eps_ = 1e-7f;
  float ox_ = 0, oy_ = 0, oz_ = 0;  // grid origin (lower corner)
  int nx_ = 0, ny_ = 0, nz_ = 0;
  float ext_[3] = {0, 0, 0};
  std::size_t mem_ = 0;

  // Scan slots [b, e) for a better candidate.
  static inline void scan(const GridPoint* p, std::uint32_t b, std::uint32_t e, float px, float py,
                          float pz, float& best, std::uint32_t& bidx, int& bslot) {
    for (std::uint32_t k = b; k < e; ++k) {
      const float dx = p[k].x - px, dy = p[k].y - py, dz = p[k].z - pz;
      const float d2 = dx * dx + dy * dy + dz * dz;
      if (d2 < best || (d2 == best && p[k].index < bidx)) {
        best = d2;
        bidx = p[k].index;
        bslot = static_cast<int>(k);
      }
    }
  }
  // Cell range [lo, hi] along one axis that covers [c - rr, c + rr]; false if empty or NaN.
  static inline bool axis_range(float c, float o, float inv_s, float rr, int n, int& lo, int& hi) {
    const float f0 = (c - rr - o) * inv_s, f1 = (c + rr - o) * inv_s;
    if (!(f0 < static_cast<float>(n)) || !(f1 >= 0.0f)) return false;
    lo = f0 > 0.0f ? static_cast<int>(f0) : 0;
    hi = static_cast<int>(f1);
    if (hi > n - 1) hi = n - 1;
    return lo <= hi;
  }
  // Squared distance from c to the cell interval [o + i s, o + (i + 1) s] along one axis.
  inline float gap2(float c, float o, int i) const {
    // widened by eps_ so that float rounding never prunes a cell that holds a candidate
    const float lo = o + static_cast<float>(i) * s_ - eps_, hi = lo + s_ + 2.0f * eps_;
    const float g = c < lo ? lo - c : (c > hi ? c - hi : 0.0f);
    return g * g;
  }
  // Bounding box of the finite points; false when there is none. Sets radius fields.
  bool setup(const float* xyz, std::size_t n, float r, float min_cell);
};

class DenseGrid : public SortedCells {
 public:
  // Cell size is max(r, what keeps the cell array under max_cells entries).
  void build(const float* xyz, std::size_t n, float r, std::size_t max_cells = 1u << 24);
  // Slot of the nearest point within r, or -1; d2 receives its squared distance.
  inline int nearest(float px, float py, float pz, float& d2) const {
    int x0, x1, y0, y1, z0, z1;
    if (!axis_range(px, ox_, inv_s_, rr_, nx_, x0, x1) ||
        !axis_range(py, oy_, inv_s_, rr_, ny_, y0, y1) ||
        !axis_range(pz, oz_, inv_s_, rr_, nz_, z0, z1))
      return -1;
    float best = r2_;
    std::uint32_t bidx = std::numeric_limits<std::uint32_t>::max();
    int bslot = -1;
    const GridPoint* p = pts_.data();
    const std::uint32_t* st = start_.data();
    for (int iz = z0; iz <= z1; ++iz) {
      const float gz = gap2(pz, oz_, iz);
      if (gz > best) continue;
      for (int iy = y0; iy <= y1; ++iy) {
        const float gy = gap2(py, oy_, iy);
        if (gz + gy > best) continue;
        const std::size_t row = (static_cast<std::size_t>(iz) * ny_ + iy) * nx_;
        scan(p, st[row + x0], st[row + x1 + 1], px, py, pz, best, bidx, bslot);
      }
    }
    d2 = best;
    return bslot;
  }

 private:
  std::vector<std::uint32_t> start_;  // ncells + 1 offsets into pts_
};

class HashGrid : public SortedCells {
 public:
  void build(const float* xyz, std::size_t n, float r);
  inline int nearest(float px, float py, float pz, float& d2) const {
    int x0, x1, y0, y1, z0, z1;
    if (!axis_range(px, ox_, inv_s_, rr_, nx_, x0, x1) ||
        !axis_range(py, oy_, inv_s_, rr_, ny_, y0, y1) ||
        !axis_range(pz, oz_, inv_s_, rr_, nz_, z0, z1))
      return -1;
    float best = r2_;
    std::uint32_t bidx = std::numeric_limits<std::uint32_t>::max();
    int bslot = -1;
    const GridPoint* p = pts_.data();
    for (int iz = z0; iz <= z1; ++iz) {
      const float gz = gap2(pz, oz_, iz);
      if (gz > best) continue;
      for (int iy = y0; iy <= y1; ++iy) {
        const float gy = gap2(py, oy_, iy);
        if (gz + gy > best) continue;
        for (int ix = x0; ix <= x1; ++ix) {
          const float gx = gap2(px, ox_, ix);
          if (gz + gy + gx > best) continue;
          const Entry* en = find(key(ix, iy, iz));
          if (en) scan(p, en->start, en->end, px, py, pz, best, bidx, bslot);
        }
      }
    }
    d2 = best;
    return bslot;
  }

 private:
  struct Entry {
    std::uint64_t key;  // kEmpty when unused
    std::uint32_t start, end;
  };
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  static inline std::uint64_t key(int ix, int iy, int iz) {
    return static_cast<std::uint64_t>(ix) | (static_cast<std::uint64_t>(iy) << 21) |
           (static_cast<std::uint64_t>(iz) << 42);
  }
  inline std::size_t slot_of(std::uint64_t k) const {
    return static_cast<std::size_t>((k * 0x9E3779B97F4A7C15ull) >> shift_);
  }
  inline const Entry* find(std::uint64_t k) const {
    std::size_t i = slot_of(k);
    for (;;) {
      const Entry& e = table_[i];
      if (e.key == k) return &e;
      if (e.key == kEmpty) return nullptr;
      i = (i + 1) & mask_;
    }
  }
  std::vector<Entry> table_;
  std::size_t mask_ = 0;
  int shift_ = 63;
};

// Brute force reference with the same rule (tests).
int brute_force_nearest(const float* xyz, std::size_t n, float r, float px, float py, float pz,
                        float& d2);

}  // namespace tpsc::lik
