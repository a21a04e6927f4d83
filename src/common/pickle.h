#pragma once
// A bounded reader of Python pickles (protocols 2-5), torch-free. It never executes anything: a
// global is a name, REDUCE / NEWOBJ / BUILD build inert records (Value::object: the callable's
// name, its arguments and its BUILD state) that the caller interprets (the PyTorch checkpoint reader,
// models/torch_zip_reader.cpp; numpy arrays, common/pickle_numpy.h). Every length, memo index and
// stack access is checked before use and every failure is an error of the caller's type naming the
// file (fuzzed: tests/fuzz/fuzz_torch_zip, fuzz_pickle).
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ne::pickle {

struct Value {
  enum Kind { none, boolean, integer, real, str, bytes, tuple, list, dict, set, global, object, mark };
  Kind kind = none;
  std::int64_t i = 0;  // integer, boolean; object: a handle the caller's reduce hook may set
  double d = 0;        // real
  std::string s;       // str (UTF-8), global / object: "module.name", bytes when converted
  std::string_view b;  // bytes: in place in the pickle's buffer, or over s
  std::vector<Value*> items;                       // tuple, list, set; object: its arguments
  std::vector<std::pair<Value*, Value*>> pairs;    // dict, in insertion order
  Value* state = nullptr;                          // object: BUILD's state

  // dict lookup of a str key; nullptr when absent or not a dict
  const Value* get(std::string_view key) const;
  const char* kind_name() const;
};

// A caller-chosen error type: fail("file: message") throws it.
using Fail = void (*)(const std::string& message);
template <class E>
[[noreturn]] void fail_as(const std::string& m) {
  throw E(m);
}

struct Limits {
  std::size_t max_objects = std::size_t{1} << 24;
  std::size_t max_depth = 1 << 20;  // stack entries
};

class Machine {
 public:
  // persistent(machine, pid): BINPERSID's object (absent: persistent ids are an error).
  // reduce(machine, callable, args): REDUCE / NEWOBJ's result, or nullptr for the default (an
  // empty dict for collections.OrderedDict / builtins.dict, bytes for _codecs.encode(str, 'latin1')
  // - protocol 2's way to pickle bytes - and an inert object otherwise).
  struct Hooks {
    std::function<Value*(Machine&, const Value&)> persistent;
    std::function<Value*(Machine&, const Value&, const Value&)> reduce;
  };
  // `data` must outlive the machine and every Value it returns (bytes are views into it).
  Machine(std::string_view data, std::string what, Fail fail, Hooks hooks = {}, Limits limits = {});
  ~Machine();
  Machine(const Machine&) = delete;
  Machine& operator=(const Machine&) = delete;

  Value* run();  // the pickled object (STOP's value)
  Value* make(Value::Kind k);
  [[noreturn]] void error(const std::string& msg) const;
  void check(bool ok, const char* msg) const {
    if (!ok) error(msg);
  }
  const std::string& what() const { return what_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string what_;
  Fail fail_;
};

}  // namespace ne::pickle
