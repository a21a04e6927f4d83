#pragma once
// Model flags shared by the model subcommands (import-weights, info --backbone, bench):
// --backbone --classes --layout --persons --in-channels --width --com.
#include <cxxopts.hpp>

#include "models/factory.h"

namespace ne::cli {

inline void add_model_options(cxxopts::Options& o) {
  o.add_options("model")("backbone", "ctrgcn | stgcn | hdgcn", cxxopts::value<std::string>()->default_value("ctrgcn"))(
      "classes", "number of classes K", cxxopts::value<int>()->default_value("60"))(
      "layout", "skeleton graph: ntu25 | ucla20 | openpose18 | body25", cxxopts::value<std::string>()->default_value("ntu25"))(
      "persons", "persons M", cxxopts::value<int>()->default_value("2"))(
      "in-channels", "input channels C", cxxopts::value<int>()->default_value("3"))(
      "width", "base channel width (64 = the official model)", cxxopts::value<int>()->default_value("64"))(
      "com", "HD-GCN centre of mass, 1-based (ntu25: 1, 2, 21; 0 = default)", cxxopts::value<int>()->default_value("0"));
}

inline models::ModelSpec model_spec_from(const cxxopts::ParseResult& r) {
  models::ModelSpec s;
  s.backbone = models::parse_backbone(r["backbone"].as<std::string>());
  s.num_classes = r["classes"].as<int>();
  s.layout = layout_by_name(r["layout"].as<std::string>());
  s.persons = r["persons"].as<int>();
  s.in_channels = r["in-channels"].as<int>();
  s.base_channels = r["width"].as<int>();
  s.hdgcn_com = r["com"].as<int>();
  s.validate();
  return s;
}

}  // namespace ne::cli
