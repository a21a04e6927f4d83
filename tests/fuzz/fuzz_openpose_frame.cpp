// libFuzzer target: one OpenPose --write_json frame file through read_openpose_frame (written as
// x_000000000000_keypoints.json, so list_openpose_frames finds it too).
#include <cstdint>

#include "common/error.h"
#include "data/importers/openpose.h"
#include "fuzz_util.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto dir = fuzz::scratch() / "x";
  static const auto path = [] {
    std::filesystem::create_directories(dir);
    return dir / "x_000000000000_keypoints.json";
  }();
  fuzz::write_file(path, data, size);
  try {
    const auto frames = data::import::list_openpose_frames(dir);
    auto f = data::import::read_openpose_frame(frames.at(0).path);
    for (const auto& p : f.people) fuzz::touch(p.data(), p.size() * sizeof(double));
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
