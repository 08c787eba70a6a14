// Scene neighbour structures for the likelihood (docs/likelihood.md, "Neighbour structures").
// Both are built once per frame over the scene and answer "the true nearest scene point within
// r" exactly, with the same tie-breaking rule, so they are interchangeable:
//   - DenseGrid: a dense array of cell offsets over the scene's bounding box (cell size >= r),
//     points sorted by cell (counting sort, stable).
//   - HashGrid: a hashed uniform voxel grid (cell size r, open addressing), points sorted by
//     cell. Needs no bounding-box sized memory, pays a hash probe per visited cell.
// A query visits the 3x3x3 cells around it nearest-first (own cell, nearer neighbour, farther
// neighbour per axis) and stops along an axis as soon as the gap to the next cell exceeds the
// best squared distance found so far: on a surface sampled every few mm it visits ~2-4 cells.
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

enum class Structure { Dense, Hash, Field };

inline const char* to_string(Structure s) {
  return s == Structure::Dense ? "dense" : (s == Structure::Hash ? "hash" : "field");
}
// "dense" | "hash" | "field"; throws invalid_argument
Structure parse_structure(const std::string& s);

struct GridPoint {
  float x, y, z;
  std::uint32_t index;  // into the scene cloud as given to build()
};

// Near-first visiting order along one axis: the query's own cell, then the nearer neighbour,
// then the farther one, with the squared gap from the query to each (ascending), so that a
// search can stop as soon as a gap exceeds the best distance found so far.
struct AxisOrder {
  int cell[3];
  float gap2[3];
};

// Common part: points sorted by cell, the search radius and the grid geometry.
#ifdef TPSC_LIK_STATS
inline long stat_cells = 0, stat_points = 0;
#endif
class SortedCells {
 public:
  // Sorted points (slot order). slot -> original index: points()[slot].index.
  const std::vector<GridPoint>& points() const { return pts_; }
  float radius() const { return r_; }
  float cell_size() const { return s_; }
  std::size_t memory_bytes() const { return mem_; }

 protected:
  std::vector<GridPoint> pts_;
  float r_ = 0.01f, r2_ = 1e-4f;
  float s_ = 0.01f, inv_s_ = 100.0f, eps_ = 1e-7f;
  float ox_ = 0, oy_ = 0, oz_ = 0;  // grid origin (lower corner)
  int nx_ = 0, ny_ = 0, nz_ = 0;
  float ext_[3] = {0, 0, 0};
  std::size_t mem_ = 0;

  // Scan slots [b, e) for a better candidate.
  static inline void scan(const GridPoint* p, std::uint32_t b, std::uint32_t e, float px, float py,
                          float pz, float& best, std::uint32_t& bidx, int& bslot) {
#ifdef TPSC_LIK_STATS
    ++stat_cells;
    stat_points += e - b;
#endif
    // Branch-free selects: which candidate wins is unpredictable, a branch would mispredict.
    for (std::uint32_t k = b; k < e; ++k) {
      const float dx = p[k].x - px, dy = p[k].y - py, dz = p[k].z - pz;
      const float d2 = dx * dx + dy * dy + dz * dz;
      const bool better = (d2 < best) | ((d2 == best) & (p[k].index < bidx));
      best = better ? d2 : best;
      bidx = better ? p[k].index : bidx;
      bslot = better ? static_cast<int>(k) : bslot;
    }
  }
  // Visiting order of the cells along one axis for a query at c (see AxisOrder). False when
  // the query is farther than the cell size (>= r) outside the grid, or NaN. The gaps are
  // shrunk by eps_ so that float rounding never skips a cell that holds a candidate.
  inline bool axis_order(float c, float o, int n, AxisOrder& a) const {
    const float u = (c - o) * inv_s_;
    if (!(u > -1.0f - 1e-3f && u < static_cast<float>(n) + 1.0f + 1e-3f)) return false;
    const int i = static_cast<int>(u + 2.0f) - 2;  // floor, u > -2
    const float f = u - static_cast<float>(i);     // in [0, 1)
    const bool up = f >= 0.5f;
    a.cell[0] = i;
    a.cell[1] = up ? i + 1 : i - 1;
    a.cell[2] = up ? i - 1 : i + 1;
    float near = (up ? 1.0f - f : f) * s_ - eps_;
    float far = (up ? f : 1.0f - f) * s_ - eps_;
    near = near > 0.0f ? near : 0.0f;
    far = far > 0.0f ? far : 0.0f;
    a.gap2[0] = 0.0f;
    a.gap2[1] = near * near;
    a.gap2[2] = far * far;
    return true;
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
    AxisOrder ax, ay, az;
    if (!axis_order(px, ox_, nx_, ax) || !axis_order(py, oy_, ny_, ay) ||
        !axis_order(pz, oz_, nz_, az))
      return -1;
    // Own cell inside the grid and no point in its 3x3x3 neighbourhood: nothing within r.
    if (static_cast<unsigned>(ax.cell[0]) < static_cast<unsigned>(nx_) &&
        static_cast<unsigned>(ay.cell[0]) < static_cast<unsigned>(ny_) &&
        static_cast<unsigned>(az.cell[0]) < static_cast<unsigned>(nz_) &&
        !near_[(static_cast<std::size_t>(az.cell[0]) * ny_ + ay.cell[0]) * nx_ + ax.cell[0]])
      return -1;
    float best = r2_;
    std::uint32_t bidx = std::numeric_limits<std::uint32_t>::max();
    int bslot = -1;
    const GridPoint* p = pts_.data();
    const std::uint32_t* st = start_.data();
    for (int a = 0; a < 3; ++a) {
      const float gz = az.gap2[a];
      if (gz > best) break;
      const int iz = az.cell[a];
      if (static_cast<unsigned>(iz) >= static_cast<unsigned>(nz_)) continue;
      for (int b = 0; b < 3; ++b) {
        const float gzy = gz + ay.gap2[b];
        if (gzy > best) break;
        const int iy = ay.cell[b];
        if (static_cast<unsigned>(iy) >= static_cast<unsigned>(ny_)) continue;
        const std::size_t row = (static_cast<std::size_t>(iz) * ny_ + iy) * nx_;
        for (int c = 0; c < 3; ++c) {
          if (gzy + ax.gap2[c] > best) break;
          const int ix = ax.cell[c];
          if (static_cast<unsigned>(ix) >= static_cast<unsigned>(nx_)) continue;
          scan(p, st[row + ix], st[row + ix + 1], px, py, pz, best, bidx, bslot);
        }
      }
    }
    d2 = best;
    return bslot;
  }

 private:
  std::vector<std::uint32_t> start_;  // ncells + 1 offsets into pts_
  std::vector<std::uint8_t> near_;    // per cell: 1 if its 3x3x3 neighbourhood holds a point
};

class HashGrid : public SortedCells {
 public:
  void build(const float* xyz, std::size_t n, float r);
  inline int nearest(float px, float py, float pz, float& d2) const {
    AxisOrder ax, ay, az;
    if (!axis_order(px, ox_, nx_, ax) || !axis_order(py, oy_, ny_, ay) ||
        !axis_order(pz, oz_, nz_, az))
      return -1;
    float best = r2_;
    std::uint32_t bidx = std::numeric_limits<std::uint32_t>::max();
    int bslot = -1;
    const GridPoint* p = pts_.data();
    for (int a = 0; a < 3; ++a) {
      const float gz = az.gap2[a];
      if (gz > best) break;
      const int iz = az.cell[a];
      if (static_cast<unsigned>(iz) >= static_cast<unsigned>(nz_)) continue;
      for (int b = 0; b < 3; ++b) {
        const float gzy = gz + ay.gap2[b];
        if (gzy > best) break;
        const int iy = ay.cell[b];
        if (static_cast<unsigned>(iy) >= static_cast<unsigned>(ny_)) continue;
        for (int c = 0; c < 3; ++c) {
          if (gzy + ax.gap2[c] > best) break;
          const int ix = ax.cell[c];
          if (static_cast<unsigned>(ix) >= static_cast<unsigned>(nx_)) continue;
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

// Approximate "nearest candidate" field (docs/likelihood.md, "field"): a dense voxel array of
// cell size h over the scene's bounding box padded by r + h, storing per cell the slot of the
// scene point nearest to the cell centre among the points within R = r + h*sqrt(3)/2 of it
// (ties to the smaller slot), or kNone. Slots number the finite scene points in input order.
// A query reads its cell's candidate; the caller computes the exact distance to it. Guarantee:
// if the true nearest point within r is at distance d*, the candidate exists and is at distance
// <= d* + h*sqrt(3) (triangle inequality through the cell centre).
// Build: each point is splatted, in slot order, into the cells of the ball of radius R around
// it (replacing only at a strictly smaller d2); threads own z slabs, so the result does not
// depend on the thread count.
class FieldGrid {
 public:
  static constexpr std::uint32_t kNone = ~0u;
  // xyz: n points; slot_of_point receives, per input point, its slot or kNone (non-finite).
  // When the field at cell size h would exceed max_bytes: with grow, the cell size is grown
  // until it fits (grown() true); without, nothing is built and build() returns false.
  // avx2: splat 8 cells at a time where the CPU has AVX2 (the same field either way).
  bool build(const float* xyz, std::size_t n, float r, float h, std::size_t max_bytes, int threads,
             bool grow = true, bool avx2 = true);
  // Candidate slot of the cell holding (px, py, pz), kNone outside the field or none.
  inline std::uint32_t candidate(float px, float py, float pz) const {
    const float u = (px - ox_) * inv_h_, v = (py - oy_) * inv_h_, w = (pz - oz_) * inv_h_;
    // NaN and far-outside queries fail these tests (the casts below are then not reached).
    if (!(u >= 0.0f && v >= 0.0f && w >= 0.0f && u < fx_ && v < fy_ && w < fz_)) return kNone;
    const std::size_t c =
        (static_cast<std::size_t>(static_cast<int>(w)) * ny_ + static_cast<int>(v)) * nx_ +
        static_cast<int>(u);
    return cell_[c];
  }
  const std::uint32_t* cells() const { return cell_.data(); }
  float ox() const { return ox_; }
  float oy() const { return oy_; }
  float oz() const { return oz_; }
  float inv_h() const { return inv_h_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }
  float cell_size() const { return h_; }
  float requested_cell_size() const { return h_req_; }
  bool grown() const { return h_ > h_req_; }
  std::size_t slots() const { return slots_; }
  std::size_t memory_bytes() const {
    return cell_.size() * sizeof(std::uint32_t) + best_.size() * sizeof(float);
  }
  const std::vector<std::uint32_t>& slot_of_point() const { return slot_of_point_; }

 private:
  void gather(const float* xyz, std::size_t n, float lo[3], float hi[3]);
  bool size_grid(const float lo[3], const float hi[3], float r, std::size_t max_bytes, bool grow);
  int split_slabs(int threads, float rr);

  std::vector<std::uint32_t> cell_;
  std::vector<float> best_;  // build scratch (d2 per cell), kept to avoid reallocation
  std::vector<std::uint32_t> slot_of_point_;
  std::vector<float> sxyz_;             // finite points, slot order
  std::vector<int> slab_, plane_work_;  // build: z slab bounds per thread, work per z plane
  float h_ = 0.005f, h_req_ = 0.005f, inv_h_ = 200.0f;
  float ox_ = 0, oy_ = 0, oz_ = 0;
  float fx_ = 0, fy_ = 0, fz_ = 0;  // nx_, ny_, nz_ as floats
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::size_t slots_ = 0;
};

// Brute force reference with the same rule (tests).
int brute_force_nearest(const float* xyz, std::size_t n, float r, float px, float py, float pz,
                        float& d2);

}  // namespace tpsc::lik
