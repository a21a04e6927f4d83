#include "models/torch_zip.h"

#include "models/torch_zip_reader.h"

#include <torch/torch.h>
#include <zip.h>

#include <cstring>
#include <map>
#include <memory>

#include "common/error.h"
#include "common/fs.h"

namespace ne::models {

namespace {
c10::ScalarType scalar_type(torchzip::DType t) {
  using D = torchzip::DType;
  switch (t) {
    case D::f32: return c10::kFloat;
    case D::f64: return c10::kDouble;
    case D::f16: return c10::kHalf;
    case D::bf16: return c10::kBFloat16;
    case D::i64: return c10::kLong;
    case D::i32: return c10::kInt;
    case D::i16: return c10::kShort;
    case D::i8: return c10::kChar;
    case D::u8: return c10::kByte;
    case D::boolean: return c10::kBool;
  }
  return c10::kFloat;
}
}  // namespace

StateDict read_torch_state_dict(const std::filesystem::path& path) {
  auto ar = torchzip::read_archive(path);  // every size, stride and offset checked against its storage
  std::map<std::string, torch::Tensor> storages;
  StateDict sd;
  for (const auto& [name, ref] : ar.entries) {
    auto& st = storages[ref.storage];
    if (!st.defined()) {
      const auto& bytes = ar.storages.at(ref.storage);
      const auto n = static_cast<std::int64_t>(bytes.size()) / torchzip::element_size(ref.dtype);
      st = torch::empty({n}, torch::TensorOptions().dtype(scalar_type(ref.dtype)));
      if (!bytes.empty()) std::memcpy(st.data_ptr(), bytes.data(), bytes.size());
    }
    sd.emplace_back(name, st.as_strided(ref.size, ref.stride, ref.offset).clone());
  }
  return sd;
}

namespace {
class Pickler {
 public:
  std::string out;
  void op(char c) { out.push_back(c); }
  void global(const std::string& mod, const std::string& name) { out += "c" + mod + "\n" + name + "\n"; }
  void str(const std::string& s) {
    op('X');
    uint32_t n = static_cast<uint32_t>(s.size());
    out.append(reinterpret_cast<const char*>(&n), 4);
    out += s;
  }
  void integer(int64_t v) {
    if (v >= INT32_MIN && v <= INT32_MAX) {
      op('J');
      int32_t w = static_cast<int32_t>(v);
      out.append(reinterpret_cast<const char*>(&w), 4);
    } else {
      op(static_cast<char>(0x8a));
      out.push_back(8);
      out.append(reinterpret_cast<const char*>(&v), 8);
    }
  }
  void int_tuple(c10::IntArrayRef v) {
    if (v.empty()) return op(')');
    op('(');
    for (auto x : v) integer(x);
    op('t');
  }
  void empty_ordered_dict() {
    global("collections", "OrderedDict");
    op(')');
    op('R');
  }
};

const char* storage_name(c10::ScalarType t) {
  switch (t) {
    case c10::kFloat: return "FloatStorage";
    case c10::kDouble: return "DoubleStorage";
    case c10::kHalf: return "HalfStorage";
    case c10::kLong: return "LongStorage";
    case c10::kInt: return "IntStorage";
    case c10::kBool: return "BoolStorage";
    case c10::kByte: return "ByteStorage";
    default: throw CheckpointError(fmt::format("cannot export tensors of type {}", c10::toString(t)));
  }
}
}  // namespace

void write_torch_state_dict(const std::filesystem::path& path, const StateDict& sd) {
  const std::string what = path.string();
  Pickler p;
  p.op(static_cast<char>(0x80));
  p.op(2);
  p.empty_ordered_dict();
  p.op('(');
  std::vector<torch::Tensor> storages;
  for (const auto& [k, v] : sd) {
    auto t = v.detach().to(torch::kCPU).contiguous().clone();
    p.str(k);
    p.global("torch._utils", "_rebuild_tensor_v2");
    p.op('(');
    p.op('(');  // persistent id ('storage', torch.<T>Storage, key, 'cpu', numel)
    p.str("storage");
    p.global("torch", storage_name(t.scalar_type()));
    p.str(std::to_string(storages.size()));
    p.str("cpu");
    p.integer(t.numel());
    p.op('t');
    p.op('Q');
    p.integer(0);
    p.int_tuple(t.sizes());
    p.int_tuple(t.strides());
    p.op(static_cast<char>(0x89));  // requires_grad False
    p.empty_ordered_dict();         // backward hooks
    p.op('t');
    p.op('R');
    storages.push_back(t);
  }
  p.op('u');
  p.op('.');

  // written under a unique temporary name, fsynced and renamed into place (fs::write_atomic_with)
  fs::write_atomic_with(path, [&](const std::filesystem::path& tmp) {
    int err = 0;
    zip_t* z = zip_open(tmp.c_str(), ZIP_CREATE | ZIP_EXCL, &err);
    NE_CHECK(z != nullptr, CheckpointError, "{}: cannot create zip (libzip error {})", what, err);
    auto add = [&](const std::string& name, const void* data, size_t n) {
      zip_source_t* src = zip_source_buffer(z, data, n, 0);
      zip_int64_t idx = src ? zip_file_add(z, name.c_str(), src, ZIP_FL_OVERWRITE) : -1;
      if (idx < 0) {
        if (src) zip_source_free(src);
        zip_discard(z);
        throw CheckpointError(fmt::format("{}: cannot add '{}' to the zip", what, name));
      }
      zip_set_file_compression(z, idx, ZIP_CM_STORE, 0);
    };
    static const std::string version = "3\n", byteorder = "little";
    add("archive/data.pkl", p.out.data(), p.out.size());
    add("archive/byteorder", byteorder.data(), byteorder.size());
    for (size_t i = 0; i < storages.size(); ++i)
      add("archive/data/" + std::to_string(i), storages[i].data_ptr(), storages[i].numel() * storages[i].element_size());
    add("archive/version", version.data(), version.size());
    if (zip_close(z) != 0) {
      std::string msg = zip_strerror(z);
      zip_discard(z);
      throw CheckpointError(fmt::format("{}: cannot write zip: {}", what, msg));
    }
  });
}

}  // namespace ne::models
