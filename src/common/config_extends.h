#pragma once
// A config that derives from another: {"extends": "configs/nw-ucla-cpu-pretrain-sym50.json", "noise":
// {"ratio": 0.2}} is that config with these keys merged over it (RFC 7386 merge patch, nlohmann's
// merge_patch: objects merge key by key, any other value replaces, null removes the key). The base
// may itself extend another, up to kMaxExtendsDepth levels. "extends" is a path like every other
// path in the config: relative to the extending file's root (ConfigRoot: its "root" key, else the
// working directory), so the shipped configs say "configs/....json" beside "root": "..". The base's
// keys are read as if written in the extending file: its "root" key is dropped for the extending
// file's (or none), and its relative paths resolve there. docs/configs.md. Torch-free.
#include <filesystem>

#include <nlohmann/json.hpp>

namespace ne {

inline constexpr int kMaxExtendsDepth = 16;

// Config file `file` with its "extends" chain applied and the key removed; a file without the key
// reads as json::read_file does. DataError for a file that is not JSON; ConfigError, naming the
// file and the base as written, for an "extends" that is not a string, a base that does not exist
// or is not a JSON object, a cycle (naming the chain), or a chain deeper than kMaxExtendsDepth.
nlohmann::json read_config(const std::filesystem::path& file);

}  // namespace ne
