#pragma once
// Shared by the two generic-importer fuzz targets: the dry run of a manifest, which must write
// nothing.
#include <cstdlib>
#include <filesystem>

#include "common/error.h"
#include "data/importers/generic.h"
#include "fuzz_util.h"

namespace ne::fuzz {

inline void generic_dry_run(const std::filesystem::path& manifest) {
  data::import::GenericOptions o;
  o.manifest = manifest;
  o.out = manifest.parent_path() / "never-written";
  try {
    const auto summary = data::import::dry_run_generic(o);
    touch(summary.data(), summary.size());
  } catch (const Error& e) {
    rejected(e);
  }
  if (std::filesystem::exists(o.out)) std::abort();  // a dry run writes nothing
}

}  // namespace ne::fuzz
