// noiseerasar prepare <ntu|ntu-npz|nw-ucla|generic|subset> ...: import a real dataset into the dataset
// folder format (docs/importers.md).
#include <cstdio>
#include <iostream>
#include <sstream>
#include <tuple>

#include "cli/command.h"
#include "common/error.h"
#include "data/importers/generic.h"
#include "data/importers/import_common.h"
#include "data/importers/kinetics_skeleton.h"
#include "data/importers/ntu_import.h"
#include "data/importers/ntu_npz.h"
#include "data/importers/nw_ucla.h"
#include "data/importers/openpose.h"
#include "data/importers/pyskl.h"
#include "data/importers/subset.h"

namespace ne::cli {
namespace {

namespace imp = ne::data::import;

std::string req(const cxxopts::ParseResult& r, const char* key) {
  NE_CHECK(r.count(key), ConfigError, "--{} is required", key);
  return r[key].as<std::string>();
}

int finish(const imp::Report& rep) {
  std::cout << rep.summary();
  return 0;
}

int run_nw_ucla(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare nw-ucla", "NW-UCLA all_sqe JSON -> cross-view dataset (train v1+v2, test v3)");
  opts.add_options()("raw", "folder with the aAA_sSS_eEE_vVV.json files", cxxopts::value<std::string>())(
      "out", "dataset folder to write", cxxopts::value<std::string>())(
      "skip-bad", "log and skip unreadable files instead of stopping");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::UclaOptions o;
  o.raw = req(r, "raw");
  o.out = req(r, "out");
  o.skip_bad = r.count("skip-bad") > 0;
  return finish(imp::import_nw_ucla(o));
}

int run_pyskl(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare pyskl",
                        "pyskl / mmaction2 skeleton annotation pickle -> dataset (first split train, second test)");
  opts.add_options()("ann", "the annotation .pkl (protocol 2-5)", cxxopts::value<std::string>())(
      "out", "dataset folder to write", cxxopts::value<std::string>())(
      "split", "pyskl split names, train first then test (e.g. xsub_train,xsub_val); default: all in train",
      cxxopts::value<std::vector<std::string>>())(
      "persons", "persons M kept (top M by mean keypoint_score)", cxxopts::value<int>()->default_value("2"))(
      "max-frames", "frames T stored (0: the longest sample)", cxxopts::value<int>()->default_value("0"))(
      "layout", "JSON with a 'skeleton' (joints/edges, as the generic manifest) for other joint counts",
      cxxopts::value<std::string>())("classes", "class names, one per line", cxxopts::value<std::string>())(
      "num-classes", "number of classes (default: the --classes count or the largest label + 1)",
      cxxopts::value<int>()->default_value("0"))("no-score", "drop keypoint_score (2D keeps it as a channel)")(
      "no-normalize-2d", "keep 2D pixels (default: pyskl's PreNormalize2D by img_shape)")(
      "skip-bad", "log and skip bad annotations instead of stopping");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::PysklOptions o;
  o.ann = req(r, "ann");
  o.out = req(r, "out");
  if (r.count("split")) o.splits = r["split"].as<std::vector<std::string>>();
  o.persons = r["persons"].as<int>();
  o.max_frames = r["max-frames"].as<int>();
  if (r.count("layout")) o.layout = r["layout"].as<std::string>();
  if (r.count("classes")) o.classes = r["classes"].as<std::string>();
  o.num_classes = r["num-classes"].as<int>();
  o.score = r.count("no-score") == 0;
  o.normalize_2d = r.count("no-normalize-2d") == 0;
  o.skip_bad = r.count("skip-bad") > 0;
  return finish(imp::import_pyskl(o));
}

int run_ntu(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare ntu",
                        "raw NTU RGB+D 60/120 .skeleton files -> DIR/xsub, DIR/xview (NTU-120: DIR/xsub, DIR/xset)");
  opts.add_options()("raw", "folder with the <name>.skeleton files", cxxopts::value<std::string>())(
      "stats", "statistics folder (skes_available_name.txt, label/performer/camera/setup/replication.txt)",
      cxxopts::value<std::string>())("out", "output folder (one dataset folder per benchmark)",
                                     cxxopts::value<std::string>())(
      "benchmarks", "comma-separated subset: xsub,xview (NTU-60) or xsub,xset (NTU-120); default all",
      cxxopts::value<std::vector<std::string>>())(
      "skip-bad", "log and skip corrupt files instead of stopping; the summary lists them")(
      "max-frames", "frames T of the output (pad at the end)", cxxopts::value<int>()->default_value("300"))(
      "pad", "second actor of one-actor sequences: auto (NTU-60 zeros, NTU-120 copy, as the official scripts), zeros, copy",
      cxxopts::value<std::string>()->default_value("auto"));
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::NtuOptions o;
  o.raw = req(r, "raw");
  o.stats = req(r, "stats");
  o.out = req(r, "out");
  if (r.count("benchmarks")) o.benchmarks = r["benchmarks"].as<std::vector<std::string>>();
  o.skip_bad = r.count("skip-bad") > 0;
  o.max_frames = r["max-frames"].as<int>();
  o.pad = r["pad"].as<std::string>();
  return finish(imp::import_ntu(o));
}

int run_ntu_npz(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare ntu-npz", "CTR-GCN NTU npz (x_train, y_train, x_test, y_test) -> dataset");
  opts.add_options()("npz", "the .npz file (stored or deflated members)", cxxopts::value<std::string>())(
      "out", "dataset folder to write", cxxopts::value<std::string>())(
      "benchmark", "benchmark name (default from the file name: _CS/_CSub xsub, _CV xview, _CSet xset)",
      cxxopts::value<std::string>());
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::NpzOptions o;
  o.npz = req(r, "npz");
  o.out = req(r, "out");
  if (r.count("benchmark")) o.benchmark = r["benchmark"].as<std::string>();
  return finish(imp::import_ntu_npz(o));
}

int run_generic(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare generic",
                        "JSON manifest + one CSV per sequence -> dataset (format: docs/importers.md)");
  opts.add_options()("manifest", "manifest .json", cxxopts::value<std::string>())(
      "out", "dataset folder to write", cxxopts::value<std::string>())(
      "skip-bad", "log and skip unreadable sequence files instead of stopping")(
      "strict", "fail when a sample's split_by id matches no split (default: leave it out and report it)")(
      "dry-run", "read and check everything, print what would be imported, write nothing (--out optional)");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::GenericOptions o;
  o.manifest = req(r, "manifest");
  const bool dry = r.count("dry-run") > 0;
  if (!dry || r.count("out")) o.out = req(r, "out");
  o.skip_bad = r.count("skip-bad") > 0;
  o.strict = r.count("strict") > 0;
  if (dry) {
    std::cout << imp::dry_run_generic(o);
    return 0;
  }
  return finish(imp::import_generic(o));
}

int run_subset(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare subset",
                        "a dataset whose training split is a seeded per-class subset (or a listed subset) of another "
                        "dataset's; the other splits copied unchanged");
  opts.add_options()("from", "the parent dataset folder", cxxopts::value<std::string>())(
      "out", "dataset folder to write", cxxopts::value<std::string>())(
      "per-class", "keep N samples of every class (a seeded draw)", cxxopts::value<int>())(
      "names", "keep the samples listed in FILE (one name per line; a subset's train_names.txt reproduces it)",
      cxxopts::value<std::string>())(
      "seed", "--per-class: the draw's seed", cxxopts::value<std::uint64_t>()->default_value("1"))(
      "split", "the split to subsample", cxxopts::value<std::string>()->default_value("train"));
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::SubsetOptions o;
  o.from = req(r, "from");
  o.out = req(r, "out");
  if (r.count("per-class")) o.per_class = r["per-class"].as<int>();
  if (r.count("names")) o.names = r["names"].as<std::string>();
  NE_CHECK(!r.count("per-class") || o.per_class >= 1, ConfigError, "--per-class must be >= 1, got {}", o.per_class);
  o.seed = r["seed"].as<std::uint64_t>();
  o.split = r["split"].as<std::string>();
  return finish(imp::make_subset(o));
}

// --max-frames, --persons, --skip-bad of the pose importers (kinetics-skeleton, openpose)
void add_pose_options(cxxopts::Options& opts, const std::string& what) {
  opts.add_options()("max-frames", "frames T (a frame past T is an error)", cxxopts::value<int>()->default_value("300"))(
      "persons", "persons M kept per frame (top by summed score, 1..5)", cxxopts::value<int>()->default_value("2"))(
      "skip-bad", "log and skip bad " + what + " instead of stopping; the summary lists them");
  add_common(opts);
}

template <class PoseOptions>
void read_pose_options(const cxxopts::ParseResult& r, PoseOptions& o) {
  o.root = req(r, "root");
  o.out = req(r, "out");
  o.max_frames = r["max-frames"].as<int>();
  o.persons = r["persons"].as<int>();
  o.skip_bad = r.count("skip-bad") > 0;
}

int run_kinetics_skeleton(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare kinetics-skeleton",
                        "ST-GCN Kinetics-skeleton JSON (train/ or kinetics_train/ -> train, val/ or kinetics_val/ -> "
                        "test) -> dataset, as the official feeder_kinetics");
  opts.add_options()("root", "folder holding the split folders of <id>.json clips", cxxopts::value<std::string>())(
      "labels", "label index file kinetics_{train,val}_label.json (repeatable)",
      cxxopts::value<std::vector<std::string>>())("out", "dataset folder to write", cxxopts::value<std::string>())(
      "num-classes", "classes K", cxxopts::value<int>()->default_value("400"));
  add_pose_options(opts, "clips");
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::KineticsOptions o;
  read_pose_options(r, o);
  NE_CHECK(r.count("labels"), ConfigError, "--labels is required");
  for (const auto& l : r["labels"].as<std::vector<std::string>>()) o.labels.emplace_back(l);
  o.num_classes = r["num-classes"].as<int>();
  return finish(imp::import_kinetics_skeleton(o));
}

// "W,H" -> (W, H), both positive
std::pair<int, int> image_size(const std::string& s) {
  int w = 0, h = 0;
  char tail = 0;
  NE_CHECK(std::sscanf(s.c_str(), "%d,%d%c", &w, &h, &tail) == 2 && w > 0 && h > 0, ConfigError,
           "--image-size must be W,H in pixels (e.g. 1920,1080), got '{}'", s);
  return {w, h};
}

int run_openpose(int argc, char** argv) {
  cxxopts::Options opts("noiseerasar prepare openpose",
                        "OpenPose --write_json folders (one per sample; BODY_25 or COCO-18) + labels CSV -> dataset");
  opts.add_options()("root", "folder with one folder of *_<12-digit frame>_keypoints.json per sample",
                     cxxopts::value<std::string>())(
      "labels", "CSV with header sample,label[,split] (label: class name or index; split train|test, default train)",
      cxxopts::value<std::string>())("out", "dataset folder to write", cxxopts::value<std::string>())(
      "classes", "class names, one per line (default: the labels' sorted names, or class_<i>)",
      cxxopts::value<std::string>())(
      "image-size", "W,H: store x/W - 0.5, y/H - 0.5 (ST-GCN's normalisation); default raw pixels",
      cxxopts::value<std::string>());
  add_pose_options(opts, "samples");
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  imp::OpenposeOptions o;
  read_pose_options(r, o);
  o.labels = req(r, "labels");
  if (r.count("classes")) o.classes = r["classes"].as<std::string>();
  if (r.count("image-size")) std::tie(o.image_w, o.image_h) = image_size(r["image-size"].as<std::string>());
  return finish(imp::import_openpose(o));
}

const char* kUsage =
    "usage: noiseerasar prepare <kind> [options]   (noiseerasar prepare <kind> --help)\n"
    "kinds:\n"
    "  ntu       --raw SKELETON_DIR --stats STATISTICS_DIR --out DIR [--benchmarks xsub,xview] [--skip-bad]\n"
    "  ntu-npz   --npz FILE --out DIR [--benchmark NAME]\n"
    "  nw-ucla   --raw ALL_SQE_DIR --out DIR\n"
    "  pyskl     --ann FILE.pkl --out DIR [--split xsub_train,xsub_val] [--persons 2] [--layout FILE.json]\n"
    "  generic   --manifest FILE --out DIR [--skip-bad] [--strict] [--dry-run]\n"
    "  subset    --from DATASET --out DIR (--per-class N [--seed S] | --names FILE) [--split train]\n"
    "  kinetics-skeleton --root DIR --labels FILE.json [--labels FILE2.json] --out DIR [--num-classes 400]\n"
    "            [--max-frames 300] [--persons 2] [--skip-bad]\n"
    "  openpose  --root DIR --labels FILE.csv --out DIR [--image-size W,H] [--classes FILE] [--max-frames 300]\n"
    "            [--persons 2] [--skip-bad]\n";

int run_prepare(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string kind = argv[1];
  // Shift so that the kind's own parser sees "<prog> --opt ...".
  std::string prog = std::string(argv[0]) + " " + kind;
  argv[1] = prog.data();
  if (kind == "ntu") return run_ntu(argc - 1, argv + 1);
  if (kind == "ntu-npz") return run_ntu_npz(argc - 1, argv + 1);
  if (kind == "generic") return run_generic(argc - 1, argv + 1);
  if (kind == "nw-ucla") return run_nw_ucla(argc - 1, argv + 1);
  if (kind == "pyskl") return run_pyskl(argc - 1, argv + 1);
  if (kind == "subset") return run_subset(argc - 1, argv + 1);
  if (kind == "kinetics-skeleton") return run_kinetics_skeleton(argc - 1, argv + 1);
  if (kind == "openpose") return run_openpose(argc - 1, argv + 1);
  throw ConfigError(fmt::format("unknown kind '{}' (valid: ntu, ntu-npz, nw-ucla, generic, subset, kinetics-skeleton, openpose, pyskl)", kind));
}

NE_COMMAND("prepare", "import a dataset: ntu (raw .skeleton), ntu-npz, nw-ucla, generic, kinetics-skeleton, openpose, pyskl; subset (a per-class subset of one)", run_prepare);

}  // namespace
}  // namespace ne::cli
