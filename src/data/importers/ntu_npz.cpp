#include "data/importers/ntu_npz.h"

#include "common/error.h"
#include "common/log.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/import_common.h"
#include "data/importers/npz_reader.h"

namespace ne::data::import {
namespace {

bool ends_with(const std::string& s, const std::string& t) {
  return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
}

// One-hot rows -> class indices; every row must hold exactly one 1 and zeros elsewhere.
std::vector<std::int64_t> labels_of(NpzMember& y, std::int64_t N) {
  NE_CHECK(y.header().shape.size() == 2 && y.header().shape[0] == N && y.header().shape[1] >= 2, DataError,
           "{}: shape {} but one-hot labels need ({}, K)", y.what(), y.header().shape_str(), N);
  const auto dt = y.header().dtype;
  NE_CHECK(dt == npy::DType::f64 || dt == npy::DType::f32, DataError, "{}: dtype {} (one-hot labels need float64 or float32)",
           y.what(), npy::dtype_name(dt));
  const std::int64_t K = y.header().shape[1];
  std::vector<std::int64_t> out(static_cast<std::size_t>(N));
  std::vector<std::uint8_t> row(y.row_bytes());
  for (std::int64_t i = 0; i < N; ++i) {
    y.read_rows(row.data(), 1);
    std::int64_t hot = -1;
    for (std::int64_t k = 0; k < K; ++k) {
      double v = dt == npy::DType::f64 ? reinterpret_cast<const double*>(row.data())[k]
                                       : reinterpret_cast<const float*>(row.data())[k];
      if (v == 1.0 && hot < 0) {
        hot = k;
      } else {
        NE_CHECK(v == 0.0, DataError, "{}: row {} is not one-hot (value {} at column {})", y.what(), i, v, k);
      }
    }
    NE_CHECK(hot >= 0, DataError, "{}: row {} has no 1 (not one-hot)", y.what(), i);
    out[static_cast<std::size_t>(i)] = hot;
  }
  return out;
}

}  // namespace

std::string benchmark_from_npz_name(const std::string& stem) {
  if (ends_with(stem, "_CSub") || ends_with(stem, "_CS")) return "xsub";
  if (ends_with(stem, "_CV")) return "xview";
  if (ends_with(stem, "_CSet")) return "xset";
  return "";
}

Report import_ntu_npz(const NpzOptions& opt) {
  NpzReader z(opt.npz);
  for (const char* k : {"x_train", "y_train", "x_test", "y_test"})
    NE_CHECK(z.has(k), DataError, "{}: no member {}.npy (need x_train, y_train, x_test, y_test)", opt.npz.string(), k);
  // Check both splits' headers before writing anything.
  int T = 0;
  std::int64_t K = 0;
  for (const char* split : {"train", "test"}) {
    auto x = z.open(std::string("x_") + split);
    auto y = z.open(std::string("y_") + split);
    const auto& h = x->header();
    NE_CHECK(h.dtype == npy::DType::f32, DataError, "{}: dtype {} (need float32)", x->what(), npy::dtype_name(h.dtype));
    NE_CHECK(h.shape.size() == 3 && h.shape[2] == 150 && h.shape[1] >= 1 && h.shape[1] <= 100000, DataError,
             "{}: shape {} (need (N, T, 150): 2 persons x 25 joints x 3)", x->what(), h.shape_str());
    NE_CHECK(y->header().shape.size() == 2 && y->header().shape[0] == h.shape[0], DataError,
             "{}: shape {} does not match {} samples of x_{}", y->what(), y->header().shape_str(), h.shape[0], split);
    NE_CHECK(T == 0 || T == h.shape[1], DataError, "{}: {} frames but x_train has {}", x->what(), h.shape[1], T);
    NE_CHECK(K == 0 || K == y->header().shape[1], DataError, "{}: {} classes but y_train has {}", y->what(),
             y->header().shape[1], K);
    T = static_cast<int>(h.shape[1]);
    K = y->header().shape[1];
  }
  const std::string stem = opt.npz.stem().string();
  DatasetMeta meta;
  meta.name = K == 60 ? "ntu60" : K == 120 ? "ntu120" : stem;
  meta.num_classes = static_cast<int>(K);
  meta.channels = 3;
  meta.max_frames = T;
  meta.persons = 2;
  meta.benchmark = !opt.benchmark.empty() ? opt.benchmark : benchmark_from_npz_name(stem);
  if (meta.benchmark.empty()) meta.benchmark = "npz";
  meta.layout = ntu25_layout();
  meta.provenance = {{"importer", "prepare ntu-npz"}, {"source", std::filesystem::absolute(opt.npz).string()}};
  StagedDir staged(opt.out);  // written under a temp name, renamed into place at the end
  DatasetWriter w(staged.temp_path(), meta);
  Report rep;
  Report::Written written{opt.out, {}};
  std::vector<float> row(static_cast<std::size_t>(T) * 150), sample(row.size());
  for (const char* split : {"train", "test"}) {
    auto x = z.open(std::string("x_") + split);
    auto y = z.open(std::string("y_") + split);
    const std::int64_t N = x->rows();
    auto labels = labels_of(*y, N);
    w.begin_split(split, N);
    for (std::int64_t i = 0; i < N; ++i) {
      x->read_rows(row.data(), 1);
      tmvc_to_ctvm(row.data(), T, T, 25, 2, 3, sample.data());
      w.add(sample.data(), labels[static_cast<std::size_t>(i)]);
      if ((i + 1) % 5000 == 0) NE_LOG_INFO("[prepare ntu-npz] {}: {}/{} samples", split, i + 1, N);
    }
    w.end_split();
    written.splits.emplace_back(split, N);
    NE_LOG_INFO("[prepare ntu-npz] {}: {} samples", split, N);
  }
  w.finish();
  staged.commit();
  rep.datasets.push_back(written);
  return rep;
}

}  // namespace ne::data::import
