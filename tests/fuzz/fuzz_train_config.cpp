// libFuzzer target: a training config (the `train` section of every run config, `train --config`)
// through TrainConfig::merge_json and validate(); a config that validates must survive
// to_json -> merge_json unchanged.
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "fuzz_util.h"
#include "train/config.h"

using namespace ne;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;  // not JSON: json::read_file's error, fuzzed by the meta target
  try {
    train::TrainConfig c;
    c.merge_json(j, "fuzz.json");
    c.validate();
    const auto out = c.to_json();
    train::TrainConfig d;
    d.merge_json(out, "round trip");
    if (d.to_json() != out) std::abort();
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
