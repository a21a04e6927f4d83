#include "common/pickle.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

namespace ne::pickle {

const Value* Value::get(std::string_view key) const {
  if (kind != dict) return nullptr;
  for (const auto& [k, v] : pairs)
    if (k->kind == str && k->s == key) return v;
  return nullptr;
}

const char* Value::kind_name() const {
  static const char* names[] = {"None", "bool", "int",    "float",  "str",    "bytes", "tuple",
                                "list", "dict", "set",    "global", "object", "mark"};
  return names[kind];
}

struct Machine::Impl {
  Machine& m;
  std::string_view d;
  std::size_t pos = 0;
  Hooks hooks;
  Limits limits;
  std::vector<std::unique_ptr<Value>> arena;
  std::vector<Value*> stack;
  std::map<std::uint64_t, Value*> memo;

  std::uint8_t u8() {
    m.check(pos < d.size(), "truncated pickle");
    return static_cast<std::uint8_t>(d[pos++]);
  }
  std::uint64_t uint_le(int n) {
    m.check(static_cast<std::size_t>(n) <= d.size() - pos, "truncated pickle");
    std::uint64_t v = 0;
    for (int k = 0; k < n; ++k) v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(d[pos + k])) << (8 * k);
    pos += n;
    return v;
  }
  std::string_view take(std::uint64_t n) {
    m.check(n <= d.size() - pos, "truncated pickle");  // before anything of length n is made
    auto v = d.substr(pos, n);
    pos += n;
    return v;
  }
  std::string_view line() {
    auto e = d.find('\n', pos);
    m.check(e != std::string_view::npos, "truncated pickle");
    auto s = d.substr(pos, e - pos);
    pos = e + 1;
    return s;
  }
  void push(Value* p) {
    m.check(stack.size() < limits.max_depth, "pickle stack deeper than the limit");
    stack.push_back(p);
  }
  Value* top() {
    m.check(!stack.empty(), "pickle stack underflow");
    return stack.back();
  }
  Value* pop() {
    auto* p = top();
    m.check(p->kind != Value::mark, "pickle MARK where an object was expected");
    stack.pop_back();
    return p;
  }
  std::vector<Value*> pop_mark() {
    std::size_t k = stack.size();
    while (k > 0 && stack[k - 1]->kind != Value::mark) --k;
    m.check(k > 0, "pickle MARK not found");
    std::vector<Value*> items(stack.begin() + static_cast<std::ptrdiff_t>(k), stack.end());
    stack.resize(k - 1);
    return items;
  }
  void push_int(std::int64_t v) {
    auto* p = m.make(Value::integer);
    p->i = v;
    push(p);
  }
  void push_str(std::string_view s) {
    auto* p = m.make(Value::str);
    p->s = std::string(s);
    push(p);
  }
  void push_bytes(std::string_view s) {
    auto* p = m.make(Value::bytes);
    p->b = s;
    push(p);
  }
  void push_long(int n) {  // LONG1 / LONG4: little-endian two's complement, at most 64 bits here
    m.check(n <= 8, "pickled integer wider than 64 bits");
    std::uint64_t v = uint_le(n);
    if (n > 0 && n < 8 && ((v >> (8 * n - 1)) & 1)) v |= ~std::uint64_t{0} << (8 * n);  // sign-extend
    std::int64_t sv;
    std::memcpy(&sv, &v, 8);
    push_int(sv);
  }
  void push_float() {  // BINFLOAT: big-endian IEEE double
    auto b = take(8);
    std::uint64_t u = 0;
    for (int k = 0; k < 8; ++k) u = (u << 8) | static_cast<std::uint8_t>(b[k]);
    auto* r = m.make(Value::real);
    std::memcpy(&r->d, &u, 8);
    push(r);
  }
  void push_global(std::string mod, std::string_view name) {
    auto* g = m.make(Value::global);
    g->s = std::move(mod) + "." + std::string(name);
    push(g);
  }
  void memo_put(std::uint64_t k) { memo[k] = top(); }
  void memo_get(std::uint64_t k) {
    auto it = memo.find(k);
    if (it == memo.end()) m.error(fmt::format("pickle memo entry {} used before it was set", k));
    push(it->second);
  }
  void tuple_of(int n) {
    auto* t = m.make(Value::tuple);
    t->items.resize(n);
    for (int k = n - 1; k >= 0; --k) t->items[k] = pop();
    push(t);
  }
  void append(std::vector<Value*> items) {
    auto* l = top();
    m.check(l->kind == Value::list || l->kind == Value::set, "APPEND to something that is not a list");
    l->items.insert(l->items.end(), items.begin(), items.end());
  }
  void set_items(std::vector<Value*> items) {
    m.check(items.size() % 2 == 0, "SETITEMS with an odd number of items");
    auto* dct = top();
    m.check(dct->kind == Value::dict, "SETITEM on something that is not a dict");
    for (std::size_t k = 0; k + 1 < items.size(); k += 2) dct->pairs.emplace_back(items[k], items[k + 1]);
  }
  Value* latin1_bytes(const Value& args) {  // _codecs.encode(u'...', 'latin1'): code points < 256
    m.check(args.kind == Value::tuple && !args.items.empty() && args.items[0]->kind == Value::str,
            "bad _codecs.encode arguments");
    const std::string& u = args.items[0]->s;
    auto* out = m.make(Value::bytes);
    out->s.reserve(u.size());
    for (std::size_t k = 0; k < u.size(); ++k) {
      const auto c = static_cast<std::uint8_t>(u[k]);
      if (c < 0x80) {
        out->s.push_back(static_cast<char>(c));
      } else {
        m.check((c == 0xc2 || c == 0xc3) && k + 1 < u.size(), "_codecs.encode of a character outside latin-1");
        const auto c2 = static_cast<std::uint8_t>(u[++k]);
        out->s.push_back(static_cast<char>(((c & 0x03) << 6) | (c2 & 0x3f)));
      }
    }
    out->b = out->s;
    return out;
  }
  Value* reduce(Value* fn, Value* args) {
    m.check(fn->kind == Value::global, "REDUCE of something that is not a global");
    m.check(args->kind == Value::tuple, "REDUCE arguments are not a tuple");
    if (hooks.reduce)
      if (Value* r = hooks.reduce(m, *fn, *args)) return r;
    if (fn->s == "collections.OrderedDict" || fn->s == "builtins.dict") return m.make(Value::dict);
    if (fn->s == "_codecs.encode") return latin1_bytes(*args);
    auto* o = m.make(Value::object);
    o->s = fn->s;
    o->items = args->items;
    return o;
  }
  void build() {
    auto* st = pop();
    auto* obj = top();
    if (obj->kind == Value::object) obj->state = st;  // a dict's BUILD state (e.g. _metadata) is ignored
  }
  bool step();
  // The opcodes by kind, each true when it knew op: framing, stack and scalars; memo and
  // containers; globals, calls and persistent ids.
  bool scalar_op(std::uint8_t op);
  bool container_op(std::uint8_t op);
  bool object_op(std::uint8_t op);
};

// One opcode; false at STOP.
bool Machine::Impl::step() {
  const std::uint8_t op = u8();
  if (op == '.') return false;  // STOP
  if (!scalar_op(op) && !container_op(op) && !object_op(op))
    m.error(fmt::format("unsupported pickle opcode 0x{:02x} at byte {} (protocols 2-5 are read)", op, pos - 1));
  return true;
}

bool Machine::Impl::scalar_op(std::uint8_t op) {
  switch (op) {
    case 0x80: u8(); break;                                   // PROTO
    case 0x95: uint_le(8); break;                             // FRAME (a length hint)
    case '(': push(m.make(Value::mark)); break;               // MARK
    case '0': pop(); break;                                   // POP
    case '1': pop_mark(); break;                              // POP_MARK
    case '2': push(top()); break;                             // DUP
    case 'N': push(m.make(Value::none)); break;               // NONE
    case 0x88: case 0x89: {                                   // NEWTRUE, NEWFALSE
      auto* b = m.make(Value::boolean);
      b->i = op == 0x88;
      push(b);
      break;
    }
    case 'K': push_int(u8()); break;                                               // BININT1
    case 'M': push_int(static_cast<std::int64_t>(uint_le(2))); break;               // BININT2
    case 'J': push_int(static_cast<std::int32_t>(static_cast<std::uint32_t>(uint_le(4)))); break;  // BININT
    case 0x8a: push_long(u8()); break;                                             // LONG1
    case 0x8b: push_long(static_cast<int>(std::min<std::uint64_t>(uint_le(4), 9))); break;  // LONG4
    case 'G': push_float(); break;                                                 // BINFLOAT
    case 'X': case 'T': push_str(take(uint_le(4))); break;     // BINUNICODE, BINSTRING
    case 0x8c: case 'U': push_str(take(u8())); break;          // SHORT_BINUNICODE, SHORT_BINSTRING
    case 0x8d: push_str(take(uint_le(8))); break;              // BINUNICODE8
    case 'B': push_bytes(take(uint_le(4))); break;             // BINBYTES
    case 'C': push_bytes(take(u8())); break;                   // SHORT_BINBYTES
    case 0x8e: case 0x96: push_bytes(take(uint_le(8))); break;  // BINBYTES8, BYTEARRAY8
    case 0x97: case 0x98: m.error("out-of-band pickle buffers (protocol 5 buffer_callback) are not supported");
    default: return false;
  }
  return true;
}

bool Machine::Impl::container_op(std::uint8_t op) {
  switch (op) {
    case 'q': memo_put(u8()); break;                           // BINPUT
    case 'r': memo_put(uint_le(4)); break;                     // LONG_BINPUT
    case 0x94: memo_put(memo.size()); break;                   // MEMOIZE
    case 'h': memo_get(u8()); break;                           // BINGET
    case 'j': memo_get(uint_le(4)); break;                     // LONG_BINGET
    case ')': push(m.make(Value::tuple)); break;               // EMPTY_TUPLE
    case 't': { auto* t = m.make(Value::tuple); t->items = pop_mark(); push(t); break; }  // TUPLE
    case 0x85: case 0x86: case 0x87: tuple_of(op - 0x84); break;  // TUPLE1..3
    case ']': push(m.make(Value::list)); break;                // EMPTY_LIST
    case 'l': { auto* l = m.make(Value::list); l->items = pop_mark(); push(l); break; }  // LIST
    case 'a': { auto* v = pop(); append({v}); break; }          // APPEND
    case 'e': append(pop_mark()); break;                       // APPENDS
    case 0x8f: push(m.make(Value::set)); break;                // EMPTY_SET
    case 0x90: append(pop_mark()); break;                      // ADDITEMS
    case 0x91: { auto* s = m.make(Value::set); s->items = pop_mark(); push(s); break; }  // FROZENSET
    case '}': push(m.make(Value::dict)); break;                // EMPTY_DICT
    case 'd': {                                                // DICT
      auto items = pop_mark();
      push(m.make(Value::dict));
      set_items(std::move(items));
      break;
    }
    case 's': { auto* v = pop(); auto* k = pop(); set_items({k, v}); break; }  // SETITEM
    case 'u': set_items(pop_mark()); break;                    // SETITEMS
    default: return false;
  }
  return true;
}

bool Machine::Impl::object_op(std::uint8_t op) {
  switch (op) {
    case 'c': {                                                // GLOBAL
      std::string mod(line());
      push_global(std::move(mod), line());
      break;
    }
    case 0x93: {                                               // STACK_GLOBAL
      auto* name = pop();
      auto* mod = pop();
      m.check(mod->kind == Value::str && name->kind == Value::str, "STACK_GLOBAL of non-strings");
      push_global(mod->s, name->s);
      break;
    }
    case 'R': case 0x81: {                                     // REDUCE, NEWOBJ
      auto* args = pop();
      auto* fn = pop();
      push(reduce(fn, args));
      break;
    }
    case 0x92: {                                               // NEWOBJ_EX (keyword arguments dropped)
      pop();
      auto* args = pop();
      auto* fn = pop();
      push(reduce(fn, args));
      break;
    }
    case 'b': build(); break;                                  // BUILD
    case 'Q': {                                                // BINPERSID
      auto* pid = pop();
      m.check(static_cast<bool>(hooks.persistent), "a persistent id where none is expected");
      push(hooks.persistent(m, *pid));
      break;
    }
    default: return false;
  }
  return true;
}

Machine::Machine(std::string_view data, std::string what, Fail fail, Hooks hooks, Limits limits)
    : impl_(new Impl{*this, data, 0, std::move(hooks), limits, {}, {}, {}}), what_(std::move(what)), fail_(fail) {}

Machine::~Machine() = default;

Value* Machine::run() {
  while (impl_->step()) {
  }
  return impl_->pop();
}

Value* Machine::make(Value::Kind k) {
  check(impl_->arena.size() < impl_->limits.max_objects, "more pickle objects than the limit");
  impl_->arena.push_back(std::make_unique<Value>());
  impl_->arena.back()->kind = k;
  return impl_->arena.back().get();
}

void Machine::error(const std::string& msg) const {
  fail_(fmt::format("{}: {}", what_, msg));
  std::abort();  // fail_ throws; never reached
}

}  // namespace ne::pickle
