#pragma once
// The model side of `noiseerasar stream`: one window (C, window, V, M) with `valid` stream frames
// -> the evaluation input -> class probabilities. The input is what the Loader builds for an
// evaluation sample of `valid` frames (data/loader.cpp, augment off): the feeder's test-time view
// (ntu: the centre crop of test_p and the linear resize to `frames`; ucla: the min-max
// normalisation over the window and linspace sampling to `frames`), then the modality (bone,
// motion) computed from that view. A CM-MoE gets joint, bone and motion of the same view and
// gives the fused output of its evaluation (MoE::forward's logits), the probabilities their softmax.
#include <torch/torch.h>

#include <vector>

#include "data/kinds.h"
#include "models/factory.h"
#include "models/moe.h"
#include "stream/frame_parser.h"
#include "stream/session.h"

namespace ne::stream {

struct ViewOptions {
  data::Feeder feeder = data::Feeder::ntu;
  int frames = 64;      // T of the model input (the training config's data.window)
  double test_p = 0.95; // ntu feeder: the centre crop's fraction
};

// The feeder's evaluation view of one window: (1, C, o.frames, V, M).
torch::Tensor eval_view(const float* ctvm, int window, int valid, const FrameShape& s, const ViewOptions& o);

class StreamPredictor {
 public:
  StreamPredictor(models::ModelSpec spec, models::Classifier net, data::Modality modality, ViewOptions view);
  // spec: the experts' (channels, joints, persons, classes)
  StreamPredictor(models::ModelSpec spec, models::MoE moe, ViewOptions view);
  // The model's inputs for one window: one (1, C, T, V, M) tensor per modality it reads.
  std::vector<torch::Tensor> inputs(const float* ctvm, int window, int valid) const;
  torch::Tensor logits(const std::vector<torch::Tensor>& inputs);  // (1, K) fp32
  WindowScores scores(const float* ctvm, int window, int valid);  // the logits and their softmax
  FrameShape shape() const;
  int num_classes() const { return spec_.num_classes; }
  const ViewOptions& view() const { return view_; }
  bool is_moe() const { return !net_; }

 private:
  models::ModelSpec spec_;
  models::Classifier net_{nullptr};
  models::MoE moe_{nullptr};
  std::vector<data::Modality> modalities_;
  ViewOptions view_;
};

}  // namespace ne::stream
