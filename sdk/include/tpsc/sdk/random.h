// Counter-based random numbers (Philox4x32-10, Salmon et al. 2011), identical on CPU and GPU:
// the draw for (seed, frame, particle, slot) does not depend on threads or on the device, so the
// same --seed gives the same trajectory and CPU/GPU filters can be compared draw for draw.
#pragma once

#include <cmath>
#include <cstdint>

#include "tpsc/sdk/geometry.h"  // TPSC_HD

namespace tpsc::sdk::rng {

struct U4 {
  std::uint32_t v[4];
};

TPSC_HD std::uint32_t mulhilo(std::uint32_t a, std::uint32_t b, std::uint32_t* hi) {
  const std::uint64_t p = static_cast<std::uint64_t>(a) * b;
  *hi = static_cast<std::uint32_t>(p >> 32);
  return static_cast<std::uint32_t>(p);
}

// counter (c0..c3), key (k0, k1) -> 4 random 32-bit words.
TPSC_HD U4 philox4x32(U4 c, std::uint32_t k0, std::uint32_t k1) {
  for (int round = 0; round < 10; ++round) {
    std::uint32_t hi0, hi1;
    const std::uint32_t lo0 = mulhilo(0xD2511F53u, c.v[0], &hi0);
    const std::uint32_t lo1 = mulhilo(0xCD9E8D57u, c.v[2], &hi1);
    c = U4{{hi1 ^ c.v[1] ^ k0, lo1, hi0 ^ c.v[3] ^ k1, lo0}};
    k0 += 0x9E3779B9u;
    k1 += 0xBB67AE85u;
  }
  return c;
}

TPSC_HD float to_unit_open(std::uint32_t x) {  // (0, 1]
  return (static_cast<float>(x >> 8) + 1.0f) * (1.0f / 16777216.0f);
}

// Four standard normal draws for (seed, stream, index, slot). `stream` separates uses (e.g. the
// frame number), `index` the particle, `slot` several quadruples for one particle.
TPSC_HD void normal4(std::uint64_t seed, std::uint32_t stream, std::uint32_t index,
                     std::uint32_t slot, float out[4]) {
  const U4 r = philox4x32(U4{{index, slot, stream, 0x7470u}}, static_cast<std::uint32_t>(seed),
                          static_cast<std::uint32_t>(seed >> 32));
  for (int i = 0; i < 2; ++i) {
    const float u1 = to_unit_open(r.v[2 * i]);
    const float u2 = to_unit_open(r.v[2 * i + 1]);
    const float rad = std::sqrt(-2.0f * std::log(u1));
    const float th = 6.28318530717958647692f * u2;
    out[2 * i] = rad * std::cos(th);
    out[2 * i + 1] = rad * std::sin(th);
  }
}

// One uniform draw in [0, 1) for (seed, stream, index).
TPSC_HD float uniform(std::uint64_t seed, std::uint32_t stream, std::uint32_t index) {
  const U4 r = philox4x32(U4{{index, 0xFFFFFFFFu, stream, 0x7571u}},
                          static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32));
  return static_cast<float>(r.v[0] >> 8) * (1.0f / 16777216.0f);
}

// Four uniform draws in [0, 1) for (seed, stream, index, slot), independent of normal4's.
TPSC_HD void uniform4(std::uint64_t seed, std::uint32_t stream, std::uint32_t index,
                      std::uint32_t slot, float out[4]) {
  const U4 r = philox4x32(U4{{index, slot, stream, 0x7572u}}, static_cast<std::uint32_t>(seed),
                          static_cast<std::uint32_t>(seed >> 32));
  for (int i = 0; i < 4; ++i) out[i] = static_cast<float>(r.v[i] >> 8) * (1.0f / 16777216.0f);
}

}  // namespace tpsc::sdk::rng
