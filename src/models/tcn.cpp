#include "models/tcn.h"

#include <torch/torch.h>

#include <limits>

#include "common/error.h"
#include "models/init.h"
#include "models/macs.h"

namespace ne::models {

UnitTcnImpl::UnitTcnImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride_)
    : stride(stride_), pad((kernel - 1) / 2) {
  conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, {kernel, 1})
                                                        .padding({pad, 0})
                                                        .stride({stride, 1})));
  bn = register_module("bn", BatchNorm2d(out));
  conv_init(conv);
  bn_init(bn, 1.0);
}

torch::Tensor UnitTcnImpl::forward(torch::Tensor x) {
  if (!is_training()) {
    auto [w, b] = fold_bn(conv->weight, conv->bias, *bn);
    return torch::conv2d(x, w, b, {stride, 1}, {pad, 0});
  }
  return bn(conv(x));
}

TemporalConvImpl::TemporalConvImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride_, int64_t dilation_,
                                   bool separate_bias)
    : stride(stride_), pad((kernel + (kernel - 1) * (dilation_ - 1) - 1) / 2), dilation(dilation_) {
  conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, {kernel, 1})
                                                        .padding({pad, 0})
                                                        .stride({stride, 1})
                                                        .dilation({dilation, 1})
                                                        .bias(!separate_bias)));
  if (separate_bias) bias = register_parameter("bias", torch::zeros({1, out, 1, 1}));
  bn = register_module("bn", BatchNorm2d(out));
}

torch::Tensor TemporalConvImpl::forward(torch::Tensor x) {
  auto y = conv(x);
  if (bias.defined()) y = y + bias;
  return bn(y);
}

torch::Tensor TemporalConvImpl::forward_folded(const torch::Tensor& x) {
  auto b = bias.defined() ? bias.view({-1}) : conv->bias;
  auto [w2, b2] = fold_bn(conv->weight, b, *bn);
  return torch::conv2d(x, w2, b2, {stride, 1}, {pad, 0}, {dilation, 1});
}

namespace {
// max_pool2d with kernel (3, 1), stride (s, 1), padding (1, 0), as the max of three shifted strided
// views: identical values (the padding never wins: it is -inf), without the index tensor that
// LibTorch's CPU max_pool2d computes and discards. Inference only (no pooling indices to route
// gradients through).
torch::Tensor max3_time(const torch::Tensor& x, int64_t s) {
  const int64_t t = x.size(2), to = (t - 1) / s + 1;
  auto xp = torch::constant_pad_nd(x, {0, 0, 1, 1}, -std::numeric_limits<double>::infinity());  // (N, C, T+2, V)
  auto view = [&](int64_t off) { return xp.slice(2, off, off + (to - 1) * s + 1, s); };
  return torch::maximum(torch::maximum(view(0), view(1)), view(2));
}
}  // namespace

MsTcnImpl::MsTcnImpl(int64_t channels_, int64_t stride_, bool separate_bias)
    : channels(channels_), branch_channels(channels_ / 4), stride(stride_) {
  NE_CHECK(channels % 4 == 0, ConfigError, "MSTCN: channels ({}) must be a multiple of 4", channels);
  const int64_t bc = branch_channels;
  const int64_t dil[2] = {1, 2};
  for (int64_t d : dil) {
    torch::nn::Sequential s(torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, bc, 1)), BatchNorm2d(bc),
                            torch::nn::ReLU(), TemporalConv(bc, bc, 5, stride, d, separate_bias));
    branches->push_back(s);
  }
  branches->push_back(torch::nn::Sequential(
      torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, bc, 1)), BatchNorm2d(bc), torch::nn::ReLU(),
      torch::nn::MaxPool2d(torch::nn::MaxPool2dOptions({3, 1}).stride({stride, 1}).padding({1, 0})),
      BatchNorm2d(bc)));
  branches->push_back(torch::nn::Sequential(
      torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, bc, 1).stride({stride, 1})), BatchNorm2d(bc)));
  register_module("branches", branches);
  mstcn_weights_init(*this);
}

torch::Tensor MsTcnImpl::forward_reference(torch::Tensor x) {
  std::vector<torch::Tensor> outs;
  for (auto& b : *branches) outs.push_back(b->as<torch::nn::SequentialImpl>()->forward(x));
  return torch::cat(outs, 1);
}

torch::Tensor MsTcnImpl::forward(torch::Tensor x) {
  // One fused 1x1 conv for the four branch entries (they all read x), then the branch tails.
  // In eval mode the BatchNorms that follow a conv are folded into it.
  const bool fold = !is_training();
  const int64_t bc = branch_channels;
  std::vector<torch::Tensor> ws, bs;
  std::vector<BatchNorm2dImpl*> bn1(4);
  for (size_t i = 0; i < 4; ++i) {
    auto* seq = branches[i]->as<torch::nn::SequentialImpl>();
    auto* c = seq->ptr(0)->as<torch::nn::Conv2dImpl>();
    bn1[i] = seq->ptr(1)->as<BatchNorm2dImpl>();
    if (fold) {
      auto [w, b] = fold_bn(c->weight, c->bias, *bn1[i]);
      ws.push_back(w);
      bs.push_back(b);
    } else {
      ws.push_back(c->weight);
      bs.push_back(c->bias);
    }
  }
  auto y = torch::conv2d(x, torch::cat(ws), torch::cat(bs));
  {
    const int64_t n = x.size(0), t = x.size(2), v = x.size(3), to = (t - 1) / stride + 1;
    add_macs(n * v * (3 * bc * channels * t + bc * channels * to + 2 * bc * bc * 5 * to));
  }
  std::vector<torch::Tensor> outs(4);
  for (size_t i = 0; i < 3; ++i) {
    auto* seq = branches[i]->as<torch::nn::SequentialImpl>();
    auto yb = y.narrow(1, static_cast<int64_t>(i) * bc, bc);
    yb = fold ? torch::relu(yb) : bn1[i]->forward(yb).relu_();
    if (i < 2) {
      auto* tc = seq->ptr(3)->as<TemporalConvImpl>();
      outs[i] = fold ? tc->forward_folded(yb) : tc->forward(yb);
    } else {
      yb = fold ? max3_time(yb, stride) : torch::max_pool2d(yb, {3, 1}, {stride, 1}, {1, 0});
      outs[i] = seq->ptr(4)->as<BatchNorm2dImpl>()->forward(yb);
    }
  }
  auto y3 = y.narrow(1, 3 * bc, bc);
  if (stride > 1) y3 = y3.slice(2, 0, c10::nullopt, stride);
  outs[3] = fold ? y3 : bn1[3]->forward(y3);
  return torch::cat(outs, 1);
}

}  // namespace ne::models
