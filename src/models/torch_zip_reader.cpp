#include "models/torch_zip_reader.h"

#include <zip.h>

#include <cstring>
#include <functional>
#include <memory>

#include <fmt/format.h>

#include "common/error.h"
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

// ---- pickle values: owned by the unpickler's arena (a pickle can make cycles through its memo) --
struct Obj {
  enum Kind { none, boolean, integer, real, str, tuple, list, dict, global, tensor, storage, mark } kind = none;
  std::int64_t i = 0;
  double d = 0;
  std::string s;                          // str value, "module.name" of a global, or storage key
  std::vector<Obj*> items;                // tuple / list
  std::vector<std::pair<Obj*, Obj*>> pairs;  // dict (ordered)
  DType dtype = DType::f32;               // storage
  TensorRef ref;                          // tensor
};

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

class Unpickler {
 public:
  // load_storage(key, dtype, numel): makes sure the storage's bytes are read and match numel.
  Unpickler(const std::string& data, std::function<void(const std::string&, DType, std::int64_t)> load_storage,
            std::string what)
      : d_(data), load_(std::move(load_storage)), what_(std::move(what)) {}

  Obj* run() {
    for (;;) {
      std::uint8_t op = u8();
      switch (op) {
        case 0x80: u8(); break;                                       // PROTO
        case '.': return pop();                                       // STOP
        case '(': push(make(Obj::mark)); break;                       // MARK
        case '}': push(make(Obj::dict)); break;                       // EMPTY_DICT
        case ']': push(make(Obj::list)); break;                       // EMPTY_LIST
        case ')': push(make(Obj::tuple)); break;                      // EMPTY_TUPLE
        case 'N': push(make(Obj::none)); break;                       // NONE
        case 0x88: case 0x89: { auto* b = make(Obj::boolean); b->i = op == 0x88; push(b); break; }
        case 'K': push_int(u8()); break;                              // BININT1
        case 'M': { int lo = u8(); int hi = u8(); push_int(lo | (hi << 8)); break; }  // BININT2
        case 'J': { std::int32_t v; raw(&v, 4); push_int(v); break; }  // BININT
        case 0x8a: {                                                  // LONG1
          const int n = u8();
          check(n <= 8, "LONG1 integer wider than 64 bits");
          std::uint64_t v = 0;
          for (int k = 0; k < n; ++k) v |= static_cast<std::uint64_t>(u8()) << (8 * k);
          if (n > 0 && n < 8 && ((v >> (8 * n - 1)) & 1)) v |= ~std::uint64_t{0} << (8 * n);  // sign-extend
          std::int64_t sv;
          std::memcpy(&sv, &v, 8);
          push_int(sv);
          break;
        }
        case 'G': {                                                   // BINFLOAT (big endian)
          std::uint8_t b[8];
          raw(b, 8);
          std::uint64_t u = 0;
          for (int k = 0; k < 8; ++k) u = (u << 8) | b[k];
          auto* r = make(Obj::real);
          std::memcpy(&r->d, &u, 8);
          push(r);
          break;
        }
        case 'X': case 'T': { std::uint32_t n; raw(&n, 4); push_str(bytes(n)); break; }  // BINUNICODE, BINSTRING
        case 'U': push_str(bytes(u8())); break;                                       // SHORT_BINSTRING
        case 'c': {                                                                    // GLOBAL
          auto* g = make(Obj::global);
          std::string mod = line(), name = line();
          g->s = mod + "." + name;
          push(g);
          break;
        }
        case 'q': memo_[u8()] = top(); break;                              // BINPUT
        case 'r': { std::uint32_t k; raw(&k, 4); memo_[k] = top(); break; }  // LONG_BINPUT
        case 'h': push(memo(u8())); break;                                 // BINGET
        case 'j': { std::uint32_t k; raw(&k, 4); push(memo(k)); break; }   // LONG_BINGET
        case 't': { auto* t = make(Obj::tuple); t->items = pop_mark(); push(t); break; }  // TUPLE
        case 0x85: case 0x86: case 0x87: {                                 // TUPLE1..3
          const int n = op - 0x84;
          auto* t = make(Obj::tuple);
          t->items.resize(n);
          for (int k = n - 1; k >= 0; --k) t->items[k] = pop();
          push(t);
          break;
        }
        case 'e': { auto items = pop_mark(); auto* l = top(); l->items.insert(l->items.end(), items.begin(), items.end()); break; }  // APPENDS
        case 'a': { auto* v = pop(); top()->items.push_back(v); break; }  // APPEND
        case 's': { auto* v = pop(); auto* k = pop(); top()->pairs.emplace_back(k, v); break; }  // SETITEM
        case 'u': {                                                        // SETITEMS
          auto items = pop_mark();
          check(items.size() % 2 == 0, "SETITEMS with an odd number of items");
          auto* d = top();
          for (std::size_t k = 0; k + 1 < items.size(); k += 2) d->pairs.emplace_back(items[k], items[k + 1]);
          break;
        }
        case 'Q': push(persistent(pop())); break;                         // BINPERSID
        case 'R': case 0x81: {                                             // REDUCE, NEWOBJ
          auto* args = pop();
          auto* fn = pop();
          push(reduce(*fn, *args));
          break;
        }
        case 'b': pop(); break;                                            // BUILD: state (e.g. _metadata) ignored
        default:
          throw CheckpointError(fmt::format("{}: unsupported pickle opcode 0x{:02x} at byte {}", what_, op, pos_ - 1));
      }
    }
  }

 private:
  // ('storage', torch.<T>Storage, key, location, numel)
  Obj* persistent(const Obj* pid) {
    check(pid->kind == Obj::tuple && pid->items.size() >= 5 && pid->items[1]->kind == Obj::global &&
              pid->items[2]->kind == Obj::str && pid->items[4]->kind == Obj::integer,
          "persistent id is not a storage tuple");
    auto* st = make(Obj::storage);
    st->dtype = storage_dtype(pid->items[1]->s, what_);
    st->s = pid->items[2]->s;
    st->i = pid->items[4]->i;
    check(st->i >= 0, "a storage with a negative element count");
    load_(st->s, st->dtype, st->i);
    return st;
  }

  std::vector<std::int64_t> int_tuple(const Obj* t, const char* name) {
    NE_CHECK(t->kind == Obj::tuple && t->items.size() <= static_cast<std::size_t>(kMaxDims), CheckpointError,
             "{}: tensor {} is not a tuple of at most {} integers", what_, name, kMaxDims);
    std::vector<std::int64_t> v;
    for (const auto* x : t->items) {
      NE_CHECK(x->kind == Obj::integer && x->i >= 0 && x->i <= (std::int64_t{1} << 40), CheckpointError,
               "{}: tensor {} holds a value that is not an integer in [0, 2^40]", what_, name);
      v.push_back(x->i);
    }
    return v;
  }

  Obj* rebuild_tensor(const Obj& args) {
    check(args.kind == Obj::tuple && args.items.size() >= 4 && args.items[0]->kind == Obj::storage &&
              args.items[1]->kind == Obj::integer,
          "bad _rebuild_tensor_v2 arguments");
    const auto& st = *args.items[0];
    auto* r = make(Obj::tensor);
    r->ref.storage = st.s;
    r->ref.dtype = st.dtype;
    r->ref.offset = args.items[1]->i;
    r->ref.size = int_tuple(args.items[2], "size");
    r->ref.stride = int_tuple(args.items[3], "stride");
    check(r->ref.size.size() == r->ref.stride.size(), "tensor size and stride differ in length");
    check(r->ref.offset >= 0 && r->ref.offset <= st.i, "tensor offset outside its storage");
    // every element of the view inside the storage (128-bit: sizes and strides are up to 2^40 each),
    // and no view larger than its storage or 2^24 elements (a stride-0 broadcast)
    __int128 last = r->ref.offset, numel = 1;
    for (std::size_t k = 0; k < r->ref.size.size(); ++k) {
      numel *= r->ref.size[k];
      if (numel > (__int128{1} << 62)) numel = __int128{1} << 62;
      if (r->ref.size[k] > 0) last += static_cast<__int128>(r->ref.size[k] - 1) * r->ref.stride[k];
    }
    if (numel > 0) {
      NE_CHECK(last < st.i, CheckpointError, "{}: a tensor view of storage {} reaches element {} of its {}", what_,
               st.s, static_cast<long long>(last), st.i);
      NE_CHECK(numel <= std::max<std::int64_t>(st.i, std::int64_t{1} << 24), CheckpointError,
               "{}: a tensor view of {} elements over a storage of {}", what_, static_cast<long long>(numel), st.i);
    }
    return r;
  }

  Obj* reduce(const Obj& fn, const Obj& args) {
    check(fn.kind == Obj::global, "REDUCE of something that is not a global");
    if (fn.s == "collections.OrderedDict" || fn.s == "builtins.dict") return make(Obj::dict);
    if (fn.s == "torch._utils._rebuild_tensor_v2" || fn.s == "torch._utils._rebuild_tensor") return rebuild_tensor(args);
    if (fn.s == "torch._utils._rebuild_parameter") {  // Parameter(tensor, requires_grad, hooks)
      check(args.kind == Obj::tuple && !args.items.empty() && args.items[0]->kind == Obj::tensor,
            "bad _rebuild_parameter arguments");
      return args.items[0];
    }
    throw CheckpointError(fmt::format("{}: unsupported pickled object '{}' (expected a state dict of tensors)", what_, fn.s));
  }

  void check(bool ok, const char* msg) const { NE_CHECK(ok, CheckpointError, "{}: {}", what_, msg); }
  Obj* make(Obj::Kind k) {
    check(arena_.size() < kMaxPickleObjects, "more pickle objects than a state dict can hold");
    arena_.push_back(std::make_unique<Obj>());
    arena_.back()->kind = k;
    return arena_.back().get();
  }
  std::uint8_t u8() {
    check(pos_ < d_.size(), "truncated pickle");
    return static_cast<std::uint8_t>(d_[pos_++]);
  }
  void raw(void* p, std::size_t n) {
    check(n <= d_.size() - pos_, "truncated pickle");
    std::memcpy(p, d_.data() + pos_, n);
    pos_ += n;
  }
  std::string bytes(std::size_t n) {
    check(n <= d_.size() - pos_, "truncated pickle");  // before allocating n bytes
    std::string s(d_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  std::string line() {
    auto e = d_.find('\n', pos_);
    check(e != std::string::npos, "truncated pickle");
    auto s = d_.substr(pos_, e - pos_);
    pos_ = e + 1;
    return s;
  }
  Obj* memo(std::uint32_t k) {
    auto it = memo_.find(k);
    NE_CHECK(it != memo_.end(), CheckpointError, "{}: pickle memo entry {} used before it was set", what_, k);
    return it->second;
  }
  void push(Obj* p) { stack_.push_back(p); }
  void push_int(std::int64_t v) { auto* p = make(Obj::integer); p->i = v; push(p); }
  void push_str(std::string s) { auto* p = make(Obj::str); p->s = std::move(s); push(p); }
  Obj* top() { check(!stack_.empty(), "pickle stack underflow"); return stack_.back(); }
  Obj* pop() { auto* p = top(); stack_.pop_back(); return p; }
  std::vector<Obj*> pop_mark() {
    std::vector<Obj*> items;
    while (!stack_.empty() && stack_.back()->kind != Obj::mark) items.push_back(pop());
    check(!stack_.empty(), "pickle MARK not found");
    stack_.pop_back();
    return {items.rbegin(), items.rend()};
  }

  const std::string& d_;
  std::size_t pos_ = 0;
  std::function<void(const std::string&, DType, std::int64_t)> load_;
  std::string what_;
  std::vector<std::unique_ptr<Obj>> arena_;
  std::vector<Obj*> stack_;
  std::map<std::uint32_t, Obj*> memo_;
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
  Unpickler up(
      pkl,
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
  Obj* root = up.run();
  NE_CHECK(root->kind == Obj::dict, CheckpointError, "{}: the pickled object is not a dict", what);
  // A training checkpoint may hold the state dict under a key.
  for (const char* key : {"state_dict", "model", "model_state_dict", "net"})
    for (auto& [k, v] : root->pairs)
      if (k->kind == Obj::str && k->s == key && v->kind == Obj::dict) {
        root = v;
        break;
      }
  for (auto& [k, v] : root->pairs) {
    NE_CHECK(k->kind == Obj::str, CheckpointError, "{}: a state-dict key is not a string", what);
    NE_CHECK(v->kind == Obj::tensor, CheckpointError, "{}: entry '{}' is not a tensor", what, k->s);
    ar.entries.emplace_back(k->s, v->ref);
  }
  return ar;
}

}  // namespace ne::models::torchzip
