#include <torch/torch.h>

#include "train/methods/ce.h"

namespace ne::train {

StepStats CeMethod::train_step(const data::Batch& b, int) {
  auto x = b.x.at(0).to(device_);
  auto y = b.y.to(device_);
  auto logits = nets_[0]->forward(x);
  auto loss = torch::nn::functional::cross_entropy(logits, y);
  StepStats s;
  s.skipped = !backward_and_step(loss, {opts_[0].get()});
  s.samples = y.size(0);
  s.loss = loss.item<double>() * s.samples;
  s.correct = logits.argmax(1).eq(y).sum().item<std::int64_t>();
  return s;
}

}  // namespace ne::train
