#pragma once
// Portable, seedable random numbers: the same seed gives the same stream with any compiler or
// standard library (std:: distributions are implementation-defined, so we do not use them).
#include <cmath>
#include <cstdint>
#include <vector>

namespace ne {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }
  void reseed(std::uint64_t seed);
  std::uint64_t next_u64();                        // xoshiro256**
  double uniform() { return (next_u64() >> 11) * 0x1.0p-53; }   // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  std::int64_t randint(std::int64_t n);             // uniform in [0, n), unbiased
  double normal();                                  // standard normal (Box-Muller)
  template <class T>
  void shuffle(std::vector<T>& v) {
    for (std::int64_t i = static_cast<std::int64_t>(v.size()) - 1; i > 0; --i) std::swap(v[i], v[randint(i + 1)]);
  }
  // Internal state, for exact resume.
  std::vector<std::uint64_t> state() const { return {s_[0], s_[1], s_[2], s_[3]}; }
  void set_state(const std::vector<std::uint64_t>& s);

 private:
  std::uint64_t s_[4];
};

// Derives independent seeds for different purposes (noise, init, shuffling) from one seed.
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream);

}  // namespace ne
