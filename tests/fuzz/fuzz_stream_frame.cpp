// libFuzzer target: the input of `noiseerasar stream` (src/stream/: frame_parser, window_buffer,
// session), the fuzzed bytes as the JSON-lines stream, against a 3-joint, xyz, 2-person model of
// 3 classes (a fake: the window's sum as a score) with a window of 4 and a hop of 2. Every line is
// parsed (ok, blank or bad with a reason, never an exception); every due window is copied out.
#include <cstdint>
#include <sstream>
#include <string>

#include "common/error.h"
#include "fuzz_util.h"
#include "stream/session.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  stream::SessionOptions o;
  o.shape = {3, 3, 2};
  o.plan = {4, 2, 0};
  o.class_names = {"a", "b"};
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  std::ostringstream out, err;
  auto model = [](const float* x, int window, int valid) {
    float s = 0;
    for (int i = 0; i < 3 * window * 3 * 2; ++i) s += x[i];
    fuzz::touch(x, sizeof(float) * 3 * window * 3 * 2);
    const float p = valid > 0 && s == s ? 0.25f : 0.5f;
    return stream::WindowScores{{s, 0, -s}, {p, 1 - 2 * p, p}};
  };
  try {
    stream::run_session(in, out, err, o, model);
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
