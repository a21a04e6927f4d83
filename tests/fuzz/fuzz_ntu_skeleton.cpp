// libFuzzer target: NTU RGB+D .skeleton text through parse_ntu_skeleton, then the reference
// denoising, centring and padding into a 300-frame sample, as `prepare ntu` does.
#include <cstdint>
#include <string_view>
#include <vector>

#include "common/error.h"
#include "data/importers/ntu_denoise.h"
#include "data/importers/ntu_skeleton.h"
#include "fuzz_util.h"

using namespace ne;
namespace imp = ne::data::import;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    auto s = imp::parse_ntu_skeleton(text, "S001C001P001R001A001", "fuzz.skeleton");
    for (const auto& b : s.bodies) imp::ntu_motion(b);
    auto a = imp::ntu_denoise(s, "fuzz.skeleton");
    imp::ntu_center(a, "fuzz.skeleton");
    constexpr int T = 300;
    static std::vector<float> out(3 * T * 25 * 2);
    imp::ntu_to_sample(a, T, s.valid_frames % 2 ? imp::NtuPad::copy : imp::NtuPad::zeros, out.data(),
                       "fuzz.skeleton");
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
