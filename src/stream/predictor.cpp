#include <torch/torch.h>

#include "stream/predictor.h"

#include "common/error.h"
#include "common/rng.h"
#include "data/augment.h"
#include "data/features.h"
#include "data/ucla_feeder.h"

namespace ne::stream {

torch::Tensor eval_view(const float* ctvm, int window, int valid, const FrameShape& s, const ViewOptions& o) {
  NE_CHECK(valid >= 1 && valid <= window, Error, "stream: a window of {} frames with {} valid", window, valid);
  const int C = s.channels, V = s.joints, M = s.persons;
  // const_cast: from_blob wants a mutable pointer; nothing below writes to x
  auto x = torch::from_blob(const_cast<float*>(ctvm), {1, C, window, V, M}, torch::kFloat);
  if (o.feeder == data::Feeder::ucla) {
    NE_CHECK(C == 3, ConfigError, "the ucla feeder needs 3 channels, the model takes {}", C);
    auto out = torch::empty({1, C, o.frames, V, M}, torch::kFloat);
    Rng unused(0);  // the test-time view draws nothing
    data::ucla_transform(ctvm, window, V, M, valid, false, o.frames, unused, out.data_ptr<float>());
    return out;
  }
  Rng unused(0);
  const auto plan = data::plan_crop({valid}, false, 0.5, 1.0, o.test_p, 0, unused);
  return data::crop_resize(x, plan, o.frames);
}

StreamPredictor::StreamPredictor(models::ModelSpec spec, models::Classifier net, data::Modality modality, ViewOptions view)
    : spec_(std::move(spec)), net_(std::move(net)), modalities_{modality}, view_(view) {
  net_->eval();
}

StreamPredictor::StreamPredictor(models::ModelSpec spec, models::MoE moe, ViewOptions view)
    : spec_(std::move(spec)),
      moe_(std::move(moe)),
      view_(view) {
  for (const auto& name : moe_->names) modalities_.push_back(data::parse_modality(name));
  moe_->train(false);
}

FrameShape StreamPredictor::shape() const { return {spec_.layout.num_joints, spec_.in_channels, spec_.persons}; }

std::vector<torch::Tensor> StreamPredictor::inputs(const float* ctvm, int window, int valid) const {
  torch::InferenceMode guard;
  const auto joints = eval_view(ctvm, window, valid, shape(), view_);
  std::vector<torch::Tensor> xs;
  for (auto m : modalities_) xs.push_back(data::make_modality(joints, m, spec_.layout).contiguous());
  return xs;
}

torch::Tensor StreamPredictor::logits(const std::vector<torch::Tensor>& x) {
  torch::InferenceMode guard;
  if (net_) return net_->forward(x.at(0));
  return moe_->forward(x).logits;
}

WindowScores StreamPredictor::scores(const float* ctvm, int window, int valid) {
  torch::InferenceMode guard;
  const auto y = logits(inputs(ctvm, window, valid)).to(torch::kFloat).contiguous();
  const auto p = torch::softmax(y, 1).contiguous();
  return {{y.data_ptr<float>(), y.data_ptr<float>() + y.numel()}, {p.data_ptr<float>(), p.data_ptr<float>() + p.numel()}};
}

}  // namespace ne::stream
