#include "data/importers/openpose.h"

#include <algorithm>
#include <map>
#include <set>

#include <fmt/format.h>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/skeleton_layout.h"
#include "data/dataset.h"
#include "data/importers/pose_frames.h"

namespace ne::data::import {
namespace sfs = std::filesystem;
using Json = nlohmann::json;

namespace {

constexpr int kBody25 = 75, kCoco18 = 54;
const std::string kSuffix = "_keypoints.json";

std::string body_model(int numbers) { return numbers == kBody25 ? "BODY_25" : "COCO-18"; }

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= line.size(); ++i)
    if (i == line.size() || line[i] == ',') {
      cells.push_back(trim(std::string_view(line).substr(start, i - start)));
      start = i + 1;
    }
  return cells;
}

// The CSV's rows with their raw label tokens (resolved by resolve_labels).
std::vector<std::pair<OpenposeSample, std::string>> read_rows(const sfs::path& csv) {
  const std::string what = csv.string();
  const auto lines = text_lines(csv);
  NE_CHECK(!lines.empty(), DataError, "{}: empty (expected a header sample,label[,split])", what);
  const auto header = split_csv(lines[0].second);
  NE_CHECK(header == std::vector<std::string>({"sample", "label"}) ||
               header == std::vector<std::string>({"sample", "label", "split"}),
           DataError, "{}:{}: header must be 'sample,label' or 'sample,label,split', got '{}'", what, lines[0].first,
           lines[0].second);
  std::vector<std::pair<OpenposeSample, std::string>> rows;
  std::set<std::string> seen;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto& [n, line] = lines[i];
    const auto cells = split_csv(line);
    NE_CHECK(cells.size() == header.size(), DataError, "{}:{}: {} fields, expected {}", what, n, cells.size(),
             header.size());
    OpenposeSample s{cells[0], cells.size() > 2 ? cells[2] : "train", 0, n};
    NE_CHECK(!s.name.empty() && s.name != "." && s.name != ".." && s.name.find('/') == std::string::npos, DataError,
             "{}:{}: sample '{}' is not a folder name", what, n, s.name);
    NE_CHECK(seen.insert(s.name).second, DataError, "{}:{}: sample '{}' listed twice", what, n, s.name);
    NE_CHECK(s.split == "train" || s.split == "test", DataError, "{}:{}: sample {}: split '{}' is not train or test",
             what, n, s.name, s.split);
    rows.emplace_back(s, cells[1]);
  }
  return rows;
}

// Labels against a class list: a name in the list, else an index into it.
void resolve_with(std::vector<std::pair<OpenposeSample, std::string>>& rows, const std::vector<std::string>& names,
                  const std::string& what, const std::string& list) {
  std::map<std::string, int> index;
  for (std::size_t k = 0; k < names.size(); ++k) index.emplace(names[k], static_cast<int>(k));
  for (auto& [s, tok] : rows) {
    std::int64_t k = -1;
    if (const auto it = index.find(tok); it != index.end()) {
      k = it->second;
    } else {
      NE_CHECK(parse_int64(tok, k), DataError, "{}:{}: sample {}: label '{}' is not in the class list ({})", what,
               s.line, s.name, tok, list);
      NE_CHECK(k >= 0 && k < static_cast<std::int64_t>(names.size()), DataError,
               "{}:{}: sample {}: label {} outside the class list (0..{}, {})", what, s.line, s.name, tok,
               names.size() - 1, list);
    }
    s.label = static_cast<int>(k);
  }
}

// The class list when no --classes is given: the sorted names, or class_0..class_<max index>.
std::vector<std::string> implied_classes(const std::vector<std::pair<OpenposeSample, std::string>>& rows,
                                         const std::string& what) {
  std::set<std::string> names;
  std::int64_t top = -1;
  const std::pair<OpenposeSample, std::string>* first_index = nullptr;
  for (const auto& r : rows) {
    std::int64_t k = 0;
    if (parse_int64(r.second, k)) {
      NE_CHECK(k >= 0 && k < DatasetMeta::kMaxClasses, DataError, "{}:{}: sample {}: label {} outside 0..{}", what,
               r.first.line, r.first.name, r.second, DatasetMeta::kMaxClasses - 1);
      top = std::max(top, k);
      if (!first_index) first_index = &r;
    } else {
      names.insert(r.second);
    }
  }
  NE_CHECK(names.empty() || !first_index, DataError,
           "{}:{}: sample {}: label {} is an index but other labels are names: give --classes", what,
           first_index ? first_index->first.line : 0, first_index ? first_index->first.name : "",
           first_index ? first_index->second : "");
  std::vector<std::string> out(names.begin(), names.end());
  for (std::int64_t k = 0; k <= top; ++k) out.push_back(fmt::format("class_{}", k));
  return out;
}

// The 12-digit frame number of "<anything>_<number>_keypoints.json"; -1 when the name has none.
std::int64_t frame_number(const std::string& name) {
  const std::size_t n = name.size(), d = kSuffix.size() + 12;
  if (n < d + 1 || name[n - d - 1] != '_') return -1;
  std::int64_t v = 0;
  for (std::size_t i = n - d; i < n - kSuffix.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return -1;
    v = v * 10 + (name[i] - '0');
  }
  return v;
}

// One import: the class list, the body model, the per-sample buffers and what was left out.
struct OpenposeRun {
  const OpenposeOptions& opt;
  OpenposeLabels labels;
  int numbers = 0;      // per person, from the first frame with a person
  sfs::path model_file;  // that frame
  Report rep;

  bool sample(DatasetWriter& w, const OpenposeSample& s, PoseBuffer& buf, std::vector<float>& out);
  void fill(const OpenposeFrame& f, const OpenposeFrameFile& file, const OpenposeSample& s, int t, PoseBuffer& buf);
  void detect();
  void write(const sfs::path& dir);
  void notes();
};

// The body model from the first frame holding a person (samples in CSV order); unreadable files
// are passed over here (the import names them).
void OpenposeRun::detect() {
  for (const auto& s : labels.samples) {
    std::vector<OpenposeFrameFile> frames;
    try {
      frames = list_openpose_frames(opt.root / s.name);
    } catch (const DataError&) {
      continue;
    }
    for (const auto& f : frames) {
      try {
        const auto fr = read_openpose_frame(f.path);
        if (fr.numbers == 0) continue;
        numbers = fr.numbers;
        model_file = f.path;
        return;
      } catch (const DataError&) {
      }
    }
  }
  throw DataError(fmt::format("{}: no frame of any sample has a person: cannot tell BODY_25 from COCO-18",
                              opt.root.string()));
}

void OpenposeRun::fill(const OpenposeFrame& f, const OpenposeFrameFile& file, const OpenposeSample& s, int t,
                       PoseBuffer& buf) {
  NE_CHECK(f.numbers == 0 || f.numbers == numbers, DataError,
           "{}: sample {}: {} numbers per person ({}), but {} has {} ({}): every frame of every sample must use one "
           "body model", file.path.string(), s.name, f.numbers, body_model(f.numbers), model_file.string(), numbers,
           body_model(numbers));
  const bool scale = opt.image_w > 0;
  const int P = std::min<int>(kPersonSlots, static_cast<int>(f.people.size()));
  for (int p = 0; p < P; ++p)
    for (int j = 0; j < buf.joints(); ++j) {
      const double* k = f.people[p].data() + 3 * j;
      double* q = buf.at(t, p, j);
      q[0] = scale ? k[0] / opt.image_w : k[0];
      q[1] = scale ? k[1] / opt.image_h : k[1];
      q[2] = k[2];
    }
}

bool OpenposeRun::sample(DatasetWriter& w, const OpenposeSample& s, PoseBuffer& buf, std::vector<float>& out) {
  try {
    const auto frames = list_openpose_frames(opt.root / s.name);
    buf.clear();
    for (const auto& f : frames) {
      const std::int64_t t = f.number - frames.front().number;
      NE_CHECK(t < buf.frames(), DataError, "{}: sample {}: frame {} (number {}) beyond --max-frames {}",
               f.path.string(), s.name, t, f.number, buf.frames());
      fill(read_openpose_frame(f.path), f, s, static_cast<int>(t), buf);
    }
    finish_poses(buf, opt.image_w > 0 ? 0.5 : 0.0, opt.persons, out.data());
    w.add(out.data(), s.label, s.name);
    return true;
  } catch (const DataError& e) {
    skip_or_rethrow(e, opt.skip_bad, "prepare openpose", rep);
    return false;
  }
}

DatasetMeta openpose_meta(const OpenposeOptions& opt, const OpenposeLabels& labels, int numbers) {
  DatasetMeta meta;
  meta.name = "openpose";
  meta.num_classes = static_cast<int>(labels.class_names.size());
  meta.class_names = labels.class_names;
  meta.channels = 3;
  meta.max_frames = opt.max_frames;
  meta.persons = opt.persons;
  meta.units = opt.image_w > 0 ? "x/W - 0.5, y/H - 0.5; channel 3: OpenPose score" : "pixels; channel 3: OpenPose score";
  meta.coords = 2;  // the rotation augmentation turns x, y and leaves the score
  meta.benchmark = "csv";
  meta.layout = numbers == kBody25 ? body25_layout() : openpose18_layout();
  meta.provenance = {{"importer", "prepare openpose"},
                     {"source", sfs::absolute(opt.root).string()},
                     {"labels", sfs::absolute(opt.labels).string()},
                     {"body_model", body_model(numbers)},
                     {"image_size", opt.image_w > 0 ? Json::array({opt.image_w, opt.image_h}) : Json()},
                     {"order", "per split sorted by sample name"},
                     {"values", "ST-GCN json_pack + feeder_kinetics rules: 0 where score 0; per frame top persons by "
                                "summed score (stable: ties keep file order)"}};
  return meta;
}

void OpenposeRun::write(const sfs::path& dir) {
  DatasetWriter w(dir, openpose_meta(opt, labels, numbers));
  PoseBuffer buf(opt.max_frames, numbers / 3);
  std::vector<float> out(static_cast<std::size_t>(3) * opt.max_frames * (numbers / 3) * opt.persons);
  Report::Written written{opt.out, {}};
  for (const std::string split : {"train", "test"}) {
    std::vector<const OpenposeSample*> in;
    for (const auto& s : labels.samples)
      if (s.split == split) in.push_back(&s);
    std::sort(in.begin(), in.end(), [](auto* a, auto* b) { return a->name < b->name; });
    w.begin_split(split);
    std::int64_t n = 0;
    for (const auto* s : in) n += sample(w, *s, buf, out);
    w.end_split();
    written.splits.emplace_back(split, n);
    NE_LOG_INFO("[prepare openpose] {}: {} samples", split, n);
  }
  w.finish();
  rep.datasets.push_back(written);
}

void OpenposeRun::notes() {
  std::set<std::string> listed;
  for (const auto& s : labels.samples) listed.insert(s.name);
  std::vector<std::string> extra;
  for (const auto& e : sfs::directory_iterator(opt.root))
    if (e.is_directory() && !listed.count(e.path().filename().string())) extra.push_back(e.path().filename().string());
  std::sort(extra.begin(), extra.end());
  if (!extra.empty())
    rep.warnings.push_back(fmt::format("{} folders under --root are in no row of {}: left out: {}", extra.size(),
                                       opt.labels.string(), first_names(extra)));
  if (opt.image_w == 0)
    rep.warnings.push_back("no --image-size: x, y are raw pixels, not normalised or centred");
}

}  // namespace

OpenposeLabels read_openpose_labels(const sfs::path& csv, const sfs::path& classes) {
  auto rows = read_rows(csv);
  NE_CHECK(!rows.empty(), DataError, "{}: no samples", csv.string());
  OpenposeLabels out;
  if (!classes.empty()) {
    out.class_names = read_class_file(classes);
    resolve_with(rows, out.class_names, csv.string(), "--classes " + classes.string());
  } else {
    out.class_names = implied_classes(rows, csv.string());
    resolve_with(rows, out.class_names, csv.string(), "the labels' own");
  }
  NE_CHECK(out.class_names.size() >= 2, DataError, "{}: {} class(es): a dataset needs at least 2 (give --classes)",
           csv.string(), out.class_names.size());
  for (auto& r : rows) out.samples.push_back(r.first);
  return out;
}

std::vector<OpenposeFrameFile> list_openpose_frames(const sfs::path& dir) {
  NE_CHECK(sfs::is_directory(dir), DataError, "{}: sample folder missing", dir.string());
  std::vector<OpenposeFrameFile> out;
  for (const auto& e : sfs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file() || name.size() < kSuffix.size() ||
        name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0)
      continue;
    const std::int64_t n = frame_number(name);
    NE_CHECK(n >= 0, DataError, "{}: no 12-digit frame number before _keypoints.json", e.path().string());
    out.push_back({e.path(), n});
  }
  NE_CHECK(!out.empty(), DataError, "{}: sample folder with no *_keypoints.json frames", dir.string());
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.number < b.number; });
  for (std::size_t i = 1; i < out.size(); ++i)
    NE_CHECK(out[i].number != out[i - 1].number, DataError, "{}: frame number {} also in {}", out[i].path.string(),
             out[i].number, out[i - 1].path.string());
  return out;
}

OpenposeFrame read_openpose_frame(const sfs::path& file) {
  const std::string what = file.string();
  const auto j = json::read_file(file);
  NE_CHECK(j.is_object(), DataError, "{}: expected an object with 'people'", what);
  const auto people = j.find("people");
  NE_CHECK(people != j.end() && people->is_array(), DataError, "{}: 'people' missing or not a list", what);
  NE_CHECK(people->size() <= 10000, DataError, "{}: absurd people count {}", what, people->size());
  OpenposeFrame f;
  for (std::size_t p = 0; p < people->size(); ++p) {
    const auto& person = (*people)[p];
    const std::string where = fmt::format("{}: person {}", what, p);
    const auto k = person.is_object() ? person.find("pose_keypoints_2d") : person.end();
    NE_CHECK(person.is_object() && k != person.end() && k->is_array(), DataError,
             "{}: 'pose_keypoints_2d' missing or not a list", where);
    const int n = static_cast<int>(k->size());
    NE_CHECK(n == kBody25 || n == kCoco18, DataError,
             "{}: pose_keypoints_2d has {} numbers, expected 75 (BODY_25) or 54 (COCO-18)", where, n);
    NE_CHECK(f.numbers == 0 || n == f.numbers, DataError, "{}: {} numbers but person 0 has {}", where, n, f.numbers);
    f.numbers = n;
    std::vector<double> v(n);
    for (int i = 0; i < n; ++i) v[i] = finite_number((*k)[i], fmt::format("{} number {}", where, i));
    f.people.push_back(std::move(v));
  }
  return f;
}

Report import_openpose(const OpenposeOptions& opt) {
  NE_CHECK(sfs::is_directory(opt.root), ConfigError, "--root {}: not a folder", opt.root.string());
  NE_CHECK(sfs::is_regular_file(opt.labels), ConfigError, "--labels {}: no such file", opt.labels.string());
  NE_CHECK(opt.classes.empty() || sfs::is_regular_file(opt.classes), ConfigError, "--classes {}: no such file",
           opt.classes.string());
  NE_CHECK(opt.max_frames >= 1 && opt.max_frames <= DatasetMeta::kMaxFrames, ConfigError,
           "--max-frames must be in 1..{}, got {}", DatasetMeta::kMaxFrames, opt.max_frames);
  NE_CHECK(opt.persons >= 1 && opt.persons <= kPersonSlots, ConfigError, "--persons must be in 1..{}, got {}",
           kPersonSlots, opt.persons);
  NE_CHECK((opt.image_w > 0) == (opt.image_h > 0) && opt.image_w >= 0 && opt.image_h >= 0, ConfigError,
           "--image-size: W and H must both be positive");
  OpenposeRun run{opt, read_openpose_labels(opt.labels, opt.classes), 0, {}, {}};
  run.detect();
  NE_LOG_INFO("[prepare openpose] {} samples, {} (from {})", run.labels.samples.size(), body_model(run.numbers),
              run.model_file.string());
  StagedDir staged(opt.out);  // written under a temp name, renamed into place at the end
  run.write(staged.temp_path());
  staged.commit();
  run.notes();
  return run.rep;
}

}  // namespace ne::data::import
