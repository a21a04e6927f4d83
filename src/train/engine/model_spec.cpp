#include "train/engine/model_spec.h"

namespace ne::train {

models::ModelSpec model_spec(const TrainConfig& cfg, const data::DatasetMeta& meta, int in_channels) {
  models::ModelSpec s;
  s.backbone = cfg.model.backbone;
  s.in_channels = in_channels;
  s.num_classes = meta.num_classes;
  s.persons = meta.persons;
  s.base_channels = cfg.model.base_channels;
  s.dropout = cfg.model.dropout;
  s.layout = meta.layout;
  s.hdgcn_com = cfg.model.hdgcn_com;
  s.validate();
  return s;
}

}  // namespace ne::train
