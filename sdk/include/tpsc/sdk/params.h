// Parameter schema and values. One schema per component drives YAML validation, `--set`,
// `tpsc inspect` and the generated YAML reference, so the three can never drift apart.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace tpsc::sdk {

enum class ParamType { Bool, Int, Double, String, DoubleList, Component, StringList };

inline const char* to_string(ParamType t) {
  switch (t) {
    case ParamType::Bool:
      return "bool";
    case ParamType::Int:
      return "int";
    case ParamType::Double:
      return "double";
    case ParamType::String:
      return "string";
    case ParamType::DoubleList:
      return "list of double";
    case ParamType::Component:
      return "component";
    case ParamType::StringList:
      return "list of string";
  }
  return "?";
}

using ParamValue = std::variant<bool, std::int64_t, double, std::string, std::vector<double>,
                                std::vector<std::string>>;

struct ParamSpec {
  std::string key;
  ParamType type = ParamType::Double;
  std::optional<ParamValue> default_value;  // none: required, or optional without default
  bool required = false;
  std::optional<double> min, max;  // Int, Double, and each element of DoubleList
  std::vector<std::string>
      choices;                 // String, each element of StringList: allowed values (empty = any)
  int list_size = -1;          // DoubleList, StringList: exact length, -1 = any
  std::string component_kind;  // Component: the ComponentKind name it must have
  std::string description;

  // Fluent constructors, e.g. ParamSpec::real("leaf", 0.005, "leaf size [m]").range(1e-4, 1)
  static ParamSpec boolean(std::string k, bool def, std::string desc) {
    return make(std::move(k), ParamType::Bool, ParamValue{def}, std::move(desc));
  }
  static ParamSpec integer(std::string k, std::int64_t def, std::string desc) {
    return make(std::move(k), ParamType::Int, ParamValue{def}, std::move(desc));
  }
  static ParamSpec real(std::string k, double def, std::string desc) {
    return make(std::move(k), ParamType::Double, ParamValue{def}, std::move(desc));
  }
  static ParamSpec string(std::string k, std::string def, std::string desc) {
    return make(std::move(k), ParamType::String, ParamValue{std::move(def)}, std::move(desc));
  }
  static ParamSpec list(std::string k, std::vector<double> def, std::string desc) {
    return make(std::move(k), ParamType::DoubleList, ParamValue{std::move(def)}, std::move(desc));
  }
  // YAML `[a, b]` (a single string is not a list: `[a]`).
  static ParamSpec strings(std::string k, std::vector<std::string> def, std::string desc) {
    return make(std::move(k), ParamType::StringList, ParamValue{std::move(def)}, std::move(desc));
  }
  // A reference to another component (e.g. the filter's likelihood model), given in YAML as a type
  // name or as {type: ..., params: {...}}.
  static ParamSpec component(std::string k, std::string kind, std::string def_type,
                             std::string desc) {
    ParamSpec s =
        make(std::move(k), ParamType::Component, ParamValue{std::move(def_type)}, std::move(desc));
    s.component_kind = std::move(kind);
    return s;
  }
  ParamSpec& range(double lo, double hi) {
    min = lo;
    max = hi;
    return *this;
  }
  ParamSpec& at_least(double lo) {
    min = lo;
    return *this;
  }
  ParamSpec& one_of(std::vector<std::string> c) {
    choices = std::move(c);
    return *this;
  }
  ParamSpec& size(int n) {
    list_size = n;
    return *this;
  }
  ParamSpec& mandatory() {
    required = true;
    default_value.reset();
    return *this;
  }
  ParamSpec& no_default() {
    default_value.reset();
    return *this;
  }

 private:
  static ParamSpec make(std::string k, ParamType t, ParamValue def, std::string desc) {
    ParamSpec s;
    s.key = std::move(k);
    s.type = t;
    s.default_value = std::move(def);
    s.description = std::move(desc);
    return s;
  }
};

// A combination of parameter values that the per-parameter ranges cannot rule out (min_particles >
// max_particles), thrown by a ComponentInfo::check. The host reports it at the first of `keys`
// written in the YAML (else at the node), so `tpsc validate` names file, line and key.
class ParamError : public std::invalid_argument {
 public:
  ParamError(std::vector<std::string> keys, const std::string& message)
      : std::invalid_argument(message), keys_(std::move(keys)) {}
  const std::vector<std::string>& keys() const { return keys_; }

 private:
  std::vector<std::string> keys_;
};

// Validated values of one node or component: every key of the schema that has a value (given or
// default). Getters throw std::out_of_range naming the key when it is absent.
class Params {
 public:
  void set(const std::string& key, ParamValue v) { values_[key] = std::move(v); }
  bool has(const std::string& key) const { return values_.count(key) != 0; }
  const std::map<std::string, ParamValue>& values() const { return values_; }

  bool get_bool(const std::string& key) const { return std::get<bool>(at(key)); }
  std::int64_t get_int(const std::string& key) const { return std::get<std::int64_t>(at(key)); }
  double get_double(const std::string& key) const {
    const ParamValue& v = at(key);
    if (auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
    return std::get<double>(v);
  }
  const std::string& get_string(const std::string& key) const {
    return std::get<std::string>(at(key));
  }
  const std::vector<double>& get_list(const std::string& key) const {
    return std::get<std::vector<double>>(at(key));
  }
  const std::vector<std::string>& get_strings(const std::string& key) const {
    return std::get<std::vector<std::string>>(at(key));
  }

 private:
  const ParamValue& at(const std::string& key) const {
    auto it = values_.find(key);
    if (it == values_.end()) throw std::out_of_range("parameter '" + key + "' has no value");
    return it->second;
  }
  std::map<std::string, ParamValue> values_;
};

}  // namespace tpsc::sdk
