#pragma once
// The ST-GCN Kinetics feeder's per-frame person rules (mmskeleton origin_stgcn_repo
// feeder/feeder_kinetics.py), shared by `prepare kinetics-skeleton` and `prepare openpose`:
//   a sample holds T frames x kPersonSlots person slots x V joints x (x, y, score) in double (the
//   feeder's float64 array); slots a frame does not fill stay zero. finish_poses() then
//   - subtracts `offset` from x and y (the feeder's centring: 0.5) and sets x, y to 0 where the
//     score is 0;
//   - per frame, orders the slots by their score summed over the joints (in joint order, in
//     double), descending, with a stable sort: equal sums keep the lower slot (the earlier person
//     in the file) first;
//   - writes the first M slots as one float32 (C = 3, T, V, M) sample.
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "data/importers/import_common.h"

namespace ne::data::import {

constexpr int kPersonSlots = 5;  // the feeder's num_person_in: persons beyond the 5th of a frame are dropped

class PoseBuffer {
 public:
  PoseBuffer(int frames, int joints) : T_(frames), V_(joints), v_(static_cast<std::size_t>(frames) * kPersonSlots * joints * 3, 0.0) {}
  int frames() const { return T_; }
  int joints() const { return V_; }
  void clear();
  // joint j of slot p in frame t: [x, y, score]
  double* at(int t, int p, int j) { return v_.data() + ((static_cast<std::size_t>(t) * kPersonSlots + p) * V_ + j) * 3; }

 private:
  int T_, V_;
  std::vector<double> v_;
};

// The rules above; `out` holds 3 * T * V * M floats. M in 1..kPersonSlots.
void finish_poses(PoseBuffer& b, double offset, int M, float* out);

// A JSON number that is finite; DataError "<where>: ..." otherwise.
double finite_number(const nlohmann::json& v, const std::string& where);
// Called in a catch block: under --skip-bad logs e ("[<importer>] skipping ...") and lists it in
// rep.skipped; otherwise rethrows it.
void skip_or_rethrow(const DataError& e, bool skip_bad, const char* importer, Report& rep);
// "a, b, c" of at most 10 names, then ", ..." (report lines).
std::string first_names(const std::vector<std::string>& names);

}  // namespace ne::data::import
