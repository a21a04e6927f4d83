#include "models/torch_zip.h"

#include <torch/torch.h>
#include <zip.h>

#include <cstring>
#include <map>
#include <memory>

#include "common/error.h"
#include "common/fs.h"

namespace ne::models {
namespace {

// ---- pickle values -------------------------------------------------------------------------
struct Obj;
using P = std::shared_ptr<Obj>;
struct Obj {
  enum Kind { none, boolean, integer, real, str, tuple, list, dict, global, tensor, storage, mark } kind = none;
  int64_t i = 0;
  double d = 0;
  std::string s;  // str value, or "module.name" for a global, or storage key
  std::vector<P> items;                 // tuple / list
  std::vector<std::pair<P, P>> pairs;   // dict (ordered)
  torch::Tensor t;
  c10::ScalarType dtype = c10::kFloat;  // storage
  std::string location;
};
P make(Obj::Kind k) {
  auto p = std::make_shared<Obj>();
  p->kind = k;
  return p;
}

c10::ScalarType storage_dtype(const std::string& name, const std::string& what) {
  static const std::map<std::string, c10::ScalarType> m = {
      {"torch.FloatStorage", c10::kFloat}, {"torch.DoubleStorage", c10::kDouble}, {"torch.HalfStorage", c10::kHalf},
      {"torch.LongStorage", c10::kLong},   {"torch.IntStorage", c10::kInt},       {"torch.ShortStorage", c10::kShort},
      {"torch.CharStorage", c10::kChar},   {"torch.ByteStorage", c10::kByte},     {"torch.BoolStorage", c10::kBool},
      {"torch.BFloat16Storage", c10::kBFloat16}};
  auto it = m.find(name);
  NE_CHECK(it != m.end(), CheckpointError, "{}: unsupported storage type '{}'", what, name);
  return it->second;
}

class Unpickler {
 public:
  Unpickler(const std::string& data, std::function<torch::Tensor(const Obj&)> load_storage, std::string what)
      : d_(data), load_(std::move(load_storage)), what_(std::move(what)) {}

  P run() {
    for (;;) {
      uint8_t op = u8();
      switch (op) {
        case 0x80: u8(); break;                                       // PROTO
        case '.': return pop();                                       // STOP
        case '(': push(make(Obj::mark)); break;                       // MARK
        case '}': push(make(Obj::dict)); break;                       // EMPTY_DICT
        case ']': push(make(Obj::list)); break;                       // EMPTY_LIST
        case ')': push(make(Obj::tuple)); break;                      // EMPTY_TUPLE
        case 'N': push(make(Obj::none)); break;                       // NONE
        case 0x88: case 0x89: { auto b = make(Obj::boolean); b->i = op == 0x88; push(b); break; }
        case 'K': push_int(u8()); break;                              // BININT1
        case 'M': push_int(static_cast<uint16_t>(u8() | (u8() << 8))); break;  // BININT2
        case 'J': { int32_t v; raw(&v, 4); push_int(v); break; }      // BININT
        case 0x8a: {                                                  // LONG1
          int n = u8();
          int64_t v = 0;
          for (int k = 0; k < n; ++k) v |= static_cast<int64_t>(u8()) << (8 * k);
          if (n > 0 && n < 8 && (v >> (8 * n - 1)) & 1) v -= int64_t(1) << (8 * n);
          push_int(v);
          break;
        }
        case 'G': {                                                   // BINFLOAT (big endian)
          uint8_t b[8];
          raw(b, 8);
          uint64_t u = 0;
          for (int k = 0; k < 8; ++k) u = (u << 8) | b[k];
          auto r = make(Obj::real);
          std::memcpy(&r->d, &u, 8);
          push(r);
          break;
        }
        case 'X': { uint32_t n; raw(&n, 4); push_str(bytes(n)); break; }  // BINUNICODE
        case 'U': push_str(bytes(u8())); break;                           // SHORT_BINSTRING
        case 'T': { uint32_t n; raw(&n, 4); push_str(bytes(n)); break; }  // BINSTRING
        case 'c': {                                                        // GLOBAL
          auto g = make(Obj::global);
          std::string mod = line(), name = line();
          g->s = mod + "." + name;
          push(g);
          break;
        }
        case 'q': memo_[u8()] = top(); break;                              // BINPUT
        case 'r': { uint32_t k; raw(&k, 4); memo_[k] = top(); break; }     // LONG_BINPUT
        case 'h': push(memo_.at(u8())); break;                             // BINGET
        case 'j': { uint32_t k; raw(&k, 4); push(memo_.at(k)); break; }    // LONG_BINGET
        case 't': { auto t = make(Obj::tuple); t->items = pop_mark(); push(t); break; }  // TUPLE
        case 0x85: case 0x86: case 0x87: {                                 // TUPLE1..3
          int n = op - 0x84;
          auto t = make(Obj::tuple);
          t->items.resize(n);
          for (int k = n - 1; k >= 0; --k) t->items[k] = pop();
          push(t);
          break;
        }
        case 'e': { auto items = pop_mark(); top()->items.insert(top()->items.end(), items.begin(), items.end()); break; }  // APPENDS
        case 'a': { auto v = pop(); top()->items.push_back(v); break; }    // APPEND
        case 's': { auto v = pop(), k = pop(); top()->pairs.emplace_back(k, v); break; }  // SETITEM
        case 'u': {                                                         // SETITEMS
          auto items = pop_mark();
          for (size_t k = 0; k + 1 < items.size(); k += 2) top()->pairs.emplace_back(items[k], items[k + 1]);
          break;
        }
        case 'Q': {                                                         // BINPERSID
          auto pid = pop();
          check(pid->kind == Obj::tuple && pid->items.size() >= 5, "persistent id is not a storage tuple");
          auto st = make(Obj::storage);
          st->dtype = storage_dtype(pid->items[1]->s, what_);
          st->s = pid->items[2]->s;
          st->location = pid->items[3]->s;
          st->i = pid->items[4]->i;
          st->t = load_(*st);
          push(st);
          break;
        }
        case 'R': {                                                         // REDUCE
          auto args = pop(), fn = pop();
          push(reduce(*fn, *args));
          break;
        }
        case 0x81: {                                                        // NEWOBJ
          auto args = pop(), cls = pop();
          push(reduce(*cls, *args));
          break;
        }
        case 'b': pop(); break;                                             // BUILD: state (e.g. _metadata) ignored
        default:
          throw CheckpointError(fmt::format("{}: unsupported pickle opcode 0x{:02x} at byte {}", what_, op, pos_ - 1));
      }
    }
  }

 private:
  P reduce(const Obj& fn, const Obj& args) {
    if (fn.s == "collections.OrderedDict" || fn.s == "builtins.dict") return make(Obj::dict);
    if (fn.s == "torch._utils._rebuild_tensor_v2" || fn.s == "torch._utils._rebuild_tensor") {
      check(args.items.size() >= 4 && args.items[0]->kind == Obj::storage, "bad _rebuild_tensor_v2 arguments");
      const auto& st = *args.items[0];
      std::vector<int64_t> size, stride;
      for (auto& v : args.items[2]->items) size.push_back(v->i);
      for (auto& v : args.items[3]->items) stride.push_back(v->i);
      auto r = make(Obj::tensor);
      r->t = st.t.as_strided(size, stride, args.items[1]->i).clone();
      return r;
    }
    if (fn.s == "torch._utils._rebuild_parameter") {  // Parameter(tensor, requires_grad, hooks)
      check(!args.items.empty() && args.items[0]->kind == Obj::tensor, "bad _rebuild_parameter arguments");
      return args.items[0];
    }
    throw CheckpointError(fmt::format("{}: unsupported pickled object '{}' (expected a state dict of tensors)", what_, fn.s));
  }
  void check(bool ok, const char* msg) const { NE_CHECK(ok, CheckpointError, "{}: {}", what_, msg); }
  uint8_t u8() {
    check(pos_ < d_.size(), "truncated pickle");
    return static_cast<uint8_t>(d_[pos_++]);
  }
  void raw(void* p, size_t n) {
    check(pos_ + n <= d_.size(), "truncated pickle");
    std::memcpy(p, d_.data() + pos_, n);
    pos_ += n;
  }
  std::string bytes(size_t n) {
    std::string s(n, '\0');
    if (n) raw(s.data(), n);
    return s;
  }
  std::string line() {
    auto e = d_.find('\n', pos_);
    check(e != std::string::npos, "truncated pickle");
    auto s = d_.substr(pos_, e - pos_);
    pos_ = e + 1;
    return s;
  }
  void push(P p) { stack_.push_back(std::move(p)); }
  void push_int(int64_t v) { auto p = make(Obj::integer); p->i = v; push(p); }
  void push_str(std::string s) { auto p = make(Obj::str); p->s = std::move(s); push(p); }
  P top() { check(!stack_.empty(), "pickle stack underflow"); return stack_.back(); }
  P pop() { auto p = top(); stack_.pop_back(); return p; }
  std::vector<P> pop_mark() {
    std::vector<P> items;
    while (!stack_.empty() && stack_.back()->kind != Obj::mark) items.push_back(pop());
    check(!stack_.empty(), "pickle MARK not found");
    stack_.pop_back();
    return {items.rbegin(), items.rend()};
  }
  const std::string& d_;
  size_t pos_ = 0;
  std::function<torch::Tensor(const Obj&)> load_;
  std::string what_;
  std::vector<P> stack_;
  std::map<uint32_t, P> memo_;
};

struct Zip {
  zip_t* z = nullptr;
  ~Zip() { if (z) zip_discard(z); }
};

std::string read_entry(zip_t* z, const std::string& name, const std::string& what) {
  zip_stat_t st;
  NE_CHECK(zip_stat(z, name.c_str(), 0, &st) == 0, CheckpointError, "{}: zip entry '{}' missing", what, name);
  std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> f(zip_fopen(z, name.c_str(), 0), zip_fclose);
  NE_CHECK(f != nullptr, CheckpointError, "{}: cannot open zip entry '{}'", what, name);
  std::string s(st.size, '\0');
  NE_CHECK(zip_fread(f.get(), s.data(), st.size) == static_cast<zip_int64_t>(st.size), CheckpointError,
           "{}: short read of zip entry '{}'", what, name);
  return s;
}

}  // namespace

StateDict read_torch_state_dict(const std::filesystem::path& path) {
  const std::string what = path.string();
  int err = 0;
  Zip zip;
  zip.z = zip_open(what.c_str(), ZIP_RDONLY, &err);
  NE_CHECK(zip.z != nullptr, CheckpointError,
           "{}: not a zip file (only the torch.save zip format of PyTorch >= 1.6 is read; re-save with "
           "_use_new_zipfile_serialization=True)",
           what);
  std::string prefix;
  for (zip_int64_t k = 0, n = zip_get_num_entries(zip.z, 0); k < n; ++k) {
    std::string name = zip_get_name(zip.z, k, 0);
    if (name.size() >= 8 && name.compare(name.size() - 8, 8, "data.pkl") == 0 && name.find('/') == name.size() - 9) {
      prefix = name.substr(0, name.size() - 8);
      break;
    }
  }
  NE_CHECK(!prefix.empty(), CheckpointError, "{}: no <archive>/data.pkl in the zip (not a torch.save file)", what);
  const std::string pkl = read_entry(zip.z, prefix + "data.pkl", what);
  Unpickler up(pkl, [&](const Obj& st) {
    auto bytes = read_entry(zip.z, prefix + "data/" + st.s, what);
    const int64_t esize = static_cast<int64_t>(c10::elementSize(st.dtype));
    NE_CHECK(static_cast<int64_t>(bytes.size()) == st.i * esize, CheckpointError,
             "{}: storage {} has {} bytes, expected {}", what, st.s, bytes.size(), st.i * esize);
    auto t = torch::empty({st.i}, torch::TensorOptions().dtype(st.dtype));
    if (!bytes.empty()) std::memcpy(t.data_ptr(), bytes.data(), bytes.size());
    return t;
  }, what);
  P root = up.run();
  NE_CHECK(root->kind == Obj::dict, CheckpointError, "{}: the pickled object is not a dict", what);
  // A training checkpoint may hold the state dict under a key.
  for (const char* key : {"state_dict", "model", "model_state_dict", "net"})
    for (auto& [k, v] : root->pairs)
      if (k->kind == Obj::str && k->s == key && v->kind == Obj::dict) root = v;
  StateDict sd;
  for (auto& [k, v] : root->pairs) {
    NE_CHECK(k->kind == Obj::str, CheckpointError, "{}: a state-dict key is not a string", what);
    NE_CHECK(v->kind == Obj::tensor, CheckpointError, "{}: entry '{}' is not a tensor", what, k->s);
    sd.emplace_back(k->s, v->t);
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
