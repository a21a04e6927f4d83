#include "train/pretrain_config.h"

#include "common/error.h"

namespace ne::train {

void PretrainConfig::validate() const {
  NE_CHECK(queue >= 0, ConfigError, "pretrain.queue must be >= 0 (0 = in-batch negatives), got {}", queue);
  NE_CHECK(momentum >= 0 && momentum < 1, ConfigError, "pretrain.momentum must be in [0, 1), got {}", momentum);
  NE_CHECK(temperature > 0, ConfigError, "pretrain.temperature must be > 0, got {}", temperature);
  NE_CHECK(proj_hidden >= 1 && proj_out >= 1, ConfigError, "pretrain.proj_hidden and pretrain.proj_out must be >= 1");
  NE_CHECK(shear >= 0 && rot_theta >= 0, ConfigError, "pretrain.shear and pretrain.rot_theta must be >= 0");
  NE_CHECK(temporal_pad >= 0, ConfigError, "pretrain.temporal_pad must be >= 0 (0 = off), got {}", temporal_pad);
  NE_CHECK(joint_mask >= 0 && joint_mask < 1 && axis_mask >= 0 && axis_mask <= 1, ConfigError,
           "pretrain.joint_mask must be in [0, 1) and pretrain.axis_mask in [0, 1]");
  NE_CHECK(knn_k >= 1 && knn_every >= 0, ConfigError, "pretrain.knn_k must be >= 1 and pretrain.knn_every >= 0");
}

}  // namespace ne::train
