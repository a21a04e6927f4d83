#pragma once
// `run --branch-from RUN_DIR`: start a variant run from another run's finished stages. Every stage
// folder of this run's graph that RUN_DIR has and this run lacks is copied (file times kept, so the
// inputs-newer-than-outputs checks see what they saw there), with the other run's directory in its
// JSON files' paths replaced by this one's. Nothing is taken on trust: each copied stage is then
// checked like any other (stage_graph.h), so one whose configuration or inputs differ here reruns.
// A stage being written (its lock held, engine/run_lock.h) is refused; each copy is made under a
// temporary name and renamed, so an interrupted branch leaves no half-copied stage.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ne::train {

// `json` with every string that is `from` or starts with `from` + "/" starting with `to` instead.
nlohmann::json with_run_dir_replaced(nlohmann::json json, const std::string& from, const std::string& to);

// Copies the stages (names) `from` has and `to` lacks; returns the copied names, in order.
std::vector<std::string> branch_stages(const std::filesystem::path& from, const std::filesystem::path& to,
                                       const std::vector<std::string>& stages);

}  // namespace ne::train
