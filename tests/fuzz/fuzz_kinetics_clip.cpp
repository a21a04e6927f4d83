// libFuzzer target: one Kinetics-skeleton clip (ST-GCN JSON) through read_kinetics_clip into a
// (300 frames, 5 slots, 18 joints) buffer, then the feeder's person rules (finish_poses, M = 2).
#include <cstdint>
#include <vector>

#include "common/error.h"
#include "data/importers/kinetics_skeleton.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch() / "clip.json";
  static data::import::PoseBuffer buf(300, 18);
  static std::vector<float> out(3 * 300 * 18 * 2);
  fuzz::write_file(path, data, size);
  try {
    auto c = data::import::read_kinetics_clip(path, buf);
    data::import::finish_poses(buf, 0.5, 2, out.data());
    fuzz::touch(out.data(), out.size() * sizeof(float));
    fuzz::touch(c.label.data(), c.label.size());
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
