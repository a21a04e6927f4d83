#include "models/torch_zip_reader.h"

#include <zip.h>

#include <cstring>
#include <functional>
#include <memory>

#include <fmt/format.h>

#include "common/error.h"
#include "common/pickle.h"
#include "common/zip_bounds.h"

namespace ne::models::torchzip {

int element_size(DType t) {
  switch (t) {
    case DType::f64: case DType::i64: return 8;
    case DType::f32: case DType::i32: return 4;
    case DType::f16: case DType::bf16: case DType::i16: return 2;
    default: return 1;
  }
}

namespace {

DType storage_dtype(const std::string& name, const std::string& what) {
  static const std::map<std::string, DType> m = {
      {"torch.FloatStorage", DType::f32}, {"torch.DoubleStorage", DType::f64}, {"torch.HalfStorage", DType::f16},
      {"torch.LongStorage", DType::i64},  {"torch.IntStorage", DType::i32},    {"torch.ShortStorage", DType::i16},
      {"torch.CharStorage", DType::i8},   {"torch.ByteStorage", DType::u8},    {"torch.BoolStorage", DType::boolean},
      {"torch.BFloat16Storage", DType::bf16}};
  auto it = m.find(name);
  NE_CHECK(it != m.end(), CheckpointError, "{}: unsupported storage type '{}'", what, name);
  return it->second;
}

using pickle::Value;

// The state dict's pickle on the shared machine (common/pickle.h): persistent ids are storages
// (loaded and size-checked as they appear), REDUCE builds tensor views checked against them; any
// other callable is refused (a state dict holds nothing else). Storages and tensors are objects
// whose Value::i indexes the tables below.
class StateDictPickle {
 public:
  // load_storage(key, dtype, numel): makes sure the storage's bytes are read and match numel.
  StateDictPickle(std::function<void(const std::string&, DType, std::int64_t)> load_storage, std::string what)
      : load_(std::move(load_storage)), what_(std::move(what)) {}

  pickle::Machine::Hooks hooks() {
    return {[this](pickle::Machine& m, const Value& pid) { return persistent(m, pid); },
            [this](pickle::Machine& m, const Value& fn, const Value& args) { return reduce(m, fn, args); }};
  }
  const TensorRef& tensor(const Value& v) const { return tensors_[static_cast<std::size_t>(v.i)]; }
  bool is_tensor(const Value& v) const { return v.kind == Value::object && v.s == kTensor; }

 private:
  static constexpr const char* kTensor = "<tensor>";
  static constexpr const char* kStorage = "<storage>";
  struct Storage {
    std::string key;
    DType dtype;
    std::int64_t numel;
  };

  // ('storage', torch.<T>Storage, key, location, numel)
  Value* persistent(pickle::Machine& m, const Value& pid) {
    m.check(pid.kind == Value::tuple && pid.items.size() >= 5 && pid.items[1]->kind == Value::global &&
                pid.items[2]->kind == Value::str && pid.items[4]->kind == Value::integer,
            "persistent id is not a storage tuple");
    Storage st{pid.items[2]->s, storage_dtype(pid.items[1]->s, what_), pid.items[4]->i};
    m.check(st.numel >= 0, "a storage with a negative element count");
    load_(st.key, st.dtype, st.numel);
    return handle(m, kStorage, storages_, std::move(st));
  }

  template <class T>
  Value* handle(pickle::Machine& m, const char* tag, std::vector<T>& table, T item) {
    auto* v = m.make(Value::object);
    v->s = tag;
    v->i = static_cast<std::int64_t>(table.size());
    table.push_back(std::move(item));
    return v;
  }

  std::vector<std::int64_t> int_tuple(const Value* t, const char* name) {
    NE_CHECK(t->kind == Value::tuple && t->items.size() <= static_cast<std::size_t>(kMaxDims), CheckpointError,
             "{}: tensor {} is not a tuple of at most {} integers", what_, name, kMaxDims);
    std::vector<std::int64_t> v;
    for (const auto* x : t->items) {
      NE_CHECK(x->kind == Value::integer && x->i >= 0 && x->i <= (std::int64_t{1} << 40), CheckpointError,
               "{}: tensor {} holds a value that is not an integer in [0, 2^40]", what_, name);
      v.push_back(x->i);
    }
    return v;
  }

  Value* rebuild_tensor(pickle::Machine& m, const Value& args) {
    m.check(args.items.size() >= 4 && args.items[0]->kind == Value::object && args.items[0]->s == kStorage &&
                args.items[1]->kind == Value::integer,
            "bad _rebuild_tensor_v2 arguments");
    const Storage& st = storages_[static_cast<std::size_t>(args.items[0]->i)];
    TensorRef ref;
    ref.storage = st.key;
    ref.dtype = st.dtype;
    ref.offset = args.items[1]->i;
    ref.size = int_tuple(args.items[2], "size");
    ref.stride = int_tuple(args.items[3], "stride");
    m.check(ref.size.size() == ref.stride.size(), "tensor size and stride differ in length");
    m.check(ref.offset >= 0 && ref.offset <= st.numel, "tensor offset outside its storage");
    // every element of the view inside the storage (128-bit: sizes and strides are up to 2^40 each),
    // and no view larger than its storage or 2^24 elements (a stride-0 broadcast)
    __int128 last = ref.offset, numel = 1;
    for (std::size_t k = 0; k < ref.size.size(); ++k) {
      numel *= ref.size[k];
      if (numel > (__int128{1} << 62)) numel = __int128{1} << 62;
      if (ref.size[k] > 0) last += static_cast<__int128>(ref.size[k] - 1) * ref.stride[k];
    }
    if (numel > 0) {
      NE_CHECK(last < st.numel, CheckpointError, "{}: a tensor view of storage {} reaches element {} of its {}", what_,
               st.key, static_cast<long long>(last), st.numel);
      NE_CHECK(numel <= std::max<std::int64_t>(st.numel, std::int64_t{1} << 24), CheckpointError,
               "{}: a tensor view of {} elements over a storage of {}", what_, static_cast<long long>(numel), st.numel);
    }
    return handle(m, kTensor, tensors_, std::move(ref));
  }

  Value* reduce(pickle::Machine& m, const Value& fn, const Value& args) {
    if (fn.s == "collections.OrderedDict" || fn.s == "builtins.dict") return nullptr;  // the machine's dict
    if (fn.s == "torch._utils._rebuild_tensor_v2" || fn.s == "torch._utils._rebuild_tensor")
      return rebuild_tensor(m, args);
    if (fn.s == "torch._utils._rebuild_parameter") {  // Parameter(tensor, requires_grad, hooks)
      m.check(!args.items.empty() && is_tensor(*args.items[0]), "bad _rebuild_parameter arguments");
      return args.items[0];
    }
    throw CheckpointError(fmt::format("{}: unsupported pickled object '{}' (expected a state dict of tensors)", what_, fn.s));
  }

  std::function<void(const std::string&, DType, std::int64_t)> load_;
  std::string what_;
  std::vector<Storage> storages_;
  std::vector<TensorRef> tensors_;
};

struct Zip {
  zip_t* z = nullptr;
  ~Zip() { if (z) zip_discard(z); }
};

std::string read_entry(zip_t* z, std::uint64_t archive_bytes, const std::string& name, const std::string& what) {
  zip_stat_t st;
  zip_stat_init(&st);
  NE_CHECK(zip_stat(z, name.c_str(), 0, &st) == 0, CheckpointError, "{}: zip entry '{}' missing", what, name);
  NE_CHECK((st.valid & ZIP_STAT_SIZE) && (st.valid & ZIP_STAT_COMP_SIZE) && (st.valid & ZIP_STAT_COMP_METHOD),
           CheckpointError, "{}: zip entry '{}': sizes unknown", what, name);
  NE_CHECK(st.comp_method == ZIP_CM_STORE || st.comp_method == ZIP_CM_DEFLATE, CheckpointError,
           "{}: zip entry '{}': compression method {} is not supported (stored or deflated only)", what, name,
           st.comp_method);
  const auto problem = zip_member_size_problem(st.comp_method == ZIP_CM_STORE, st.comp_size, st.size, archive_bytes);
  NE_CHECK(problem.empty(), CheckpointError, "{}: zip entry '{}': {}", what, name, problem);
  std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> f(zip_fopen(z, name.c_str(), 0), zip_fclose);
  NE_CHECK(f != nullptr, CheckpointError, "{}: cannot open zip entry '{}': {}", what, name, zip_strerror(z));
  std::string s(st.size, '\0');
  NE_CHECK(zip_fread(f.get(), s.data(), st.size) == static_cast<zip_int64_t>(st.size), CheckpointError,
           "{}: short read of zip entry '{}'", what, name);
  return s;
}

}  // namespace

Archive read_archive(const std::filesystem::path& path) {
  const std::string what = path.string();
  std::error_code ec;
  const std::uint64_t archive_bytes = std::filesystem::file_size(path, ec);
  NE_CHECK(!ec, CheckpointError, "{}: cannot open: {}", what, ec.message());
  int err = 0;
  Zip zip;
  zip.z = zip_open(what.c_str(), ZIP_RDONLY, &err);
  NE_CHECK(zip.z != nullptr, CheckpointError,
           "{}: not a zip file (only the torch.save zip format of PyTorch >= 1.6 is read; re-save with "
           "_use_new_zipfile_serialization=True)",
           what);
  std::string prefix;
  for (zip_int64_t k = 0, n = zip_get_num_entries(zip.z, 0); k < n; ++k) {
    const char* raw_name = zip_get_name(zip.z, static_cast<zip_uint64_t>(k), 0);
    if (!raw_name) continue;
    const std::string name = raw_name;
    if (name.size() >= 9 && name.compare(name.size() - 8, 8, "data.pkl") == 0 && name.find('/') == name.size() - 9) {
      prefix = name.substr(0, name.size() - 8);
      break;
    }
  }
  NE_CHECK(!prefix.empty(), CheckpointError, "{}: no <archive>/data.pkl in the zip (not a torch.save file)", what);
  const std::string pkl = read_entry(zip.z, archive_bytes, prefix + "data.pkl", what);
  Archive ar;
  std::map<std::string, std::pair<DType, std::int64_t>> declared;
  StateDictPickle sd(
      [&](const std::string& key, DType dtype, std::int64_t numel) {
        auto [it, fresh] = declared.emplace(key, std::make_pair(dtype, numel));
        NE_CHECK(it->second == std::make_pair(dtype, numel), CheckpointError,
                 "{}: storage {} is declared twice with different types or sizes", what, key);
        if (!fresh) return;
        auto bytes = read_entry(zip.z, archive_bytes, prefix + "data/" + key, what);
        NE_CHECK(numel <= (std::int64_t{1} << 60) / 8 &&
                     static_cast<std::int64_t>(bytes.size()) == numel * element_size(dtype),
                 CheckpointError, "{}: storage {} has {} bytes, expected {} elements of {} bytes", what, key,
                 bytes.size(), numel, element_size(dtype));
        ar.storages.emplace(key, std::move(bytes));
      },
      what);
  pickle::Limits limits;
  limits.max_objects = kMaxPickleObjects;
  pickle::Machine machine(pkl, what, pickle::fail_as<CheckpointError>, sd.hooks(), limits);
  const Value* root = machine.run();
  NE_CHECK(root->kind == Value::dict, CheckpointError, "{}: the pickled object is not a dict", what);
  // A training checkpoint may hold the state dict under a key.
  for (const char* key : {"state_dict", "model", "model_state_dict", "net"})
    if (const Value* v = root->get(key); v && v->kind == Value::dict) {
      root = v;
      break;
    }
  for (const auto& [k, v] : root->pairs) {
    NE_CHECK(k->kind == Value::str, CheckpointError, "{}: a state-dict key is not a string", what);
    NE_CHECK(sd.is_tensor(*v), CheckpointError, "{}: entry '{}' is not a tensor", what, k->s);
    ar.entries.emplace_back(k->s, sd.tensor(*v));
  }
  return ar;
}

}  // namespace ne::models::torchzip
