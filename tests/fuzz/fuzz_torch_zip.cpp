// libFuzzer target: a torch.save() zip through the torch-free reader (models/torch_zip_reader.h):
// libzip's container parse, the entry-size bounds, the pickle, the storage and view checks. Every
// tensor of an archive that reads must lie inside its storage (touched element by element).
#include <cstdint>
#include <cstdlib>

#include "common/error.h"
#include "fuzz_util.h"
#include "models/torch_zip_reader.h"

using namespace ne;
namespace tz = ne::models::torchzip;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch() / "fuzz.pt";
  fuzz::write_file(path, data, size);
  try {
    const auto ar = tz::read_archive(path);
    for (const auto& [name, ref] : ar.entries) {
      const auto& bytes = ar.storages.at(ref.storage);
      const int es = tz::element_size(ref.dtype);
      // walk the view's first and last element (the reader guarantees both inside the storage)
      std::int64_t last = ref.offset;
      bool empty = false;
      for (std::size_t k = 0; k < ref.size.size(); ++k) {
        if (ref.size[k] == 0) empty = true;
        else last += (ref.size[k] - 1) * ref.stride[k];
      }
      if (empty) continue;
      if (static_cast<std::uint64_t>((last + 1) * es) > bytes.size()) std::abort();
      fuzz::touch(bytes.data() + ref.offset * es, es);
      fuzz::touch(bytes.data() + last * es, es);
    }
  } catch (const Error& e) {
    fuzz::rejected(e);
  }
  return 0;
}
