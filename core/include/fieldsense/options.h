// Options structs list their keys once. Each has a static
//
//   template <typename V, typename O> static void fields(V& v, O& o);
//
// that calls v.field(key, o.member, range...) for every member a user sets
// (and v.begin_section / v.end_section around a nested struct), in the
// order a config file lists them. A visitor reads them (the runner's YAML
// reader), writes them, lists them (docs/config.md is checked against the
// list) or checks them: FieldCheck, which is what every validate() runs
// before its cross-field rules (Ceres' Solver::Options::IsValid is the
// model). So a key's default is the member's initializer and its range is
// written once, in fields().
//
// The field overloads a visitor provides:
//   field(key, double, lo = -inf, hi = inf, lo_open = false)   lo ≤ v ≤ hi (lo < v)
//   field(key, int, lo = INT_MIN, hi = INT_MAX)
//   field(key, bool)
//   field(key, std::string, allowed = {})                      empty: any text
//   field(key, std::vector<double>, lo, hi, lo_open)           a non-empty list
//   field(key, Enum, const EnumNames<Enum>&)                   an enum by name
#pragma once

#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace fieldsense {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// An enum's values with the names a config gives them.
template <typename E>
using EnumNames = std::vector<std::pair<E, std::string>>;

/// The name of `value` in `names` ("?" if it has none).
template <typename E>
std::string enum_name(const EnumNames<E>& names, E value) {
  for (const auto& [e, name] : names)
    if (e == value) return name;
  return "?";
}
/// The names, in order.
template <typename E>
std::set<std::string> enum_names(const EnumNames<E>& names) {
  std::set<std::string> s;
  for (const auto& n : names) s.insert(n.second);
  return s;
}

/// A number as the messages show it (15 significant digits).
std::string number_text(double v);
/// "[lo, hi]", or "(lo, hi]" when lo_open.
std::string range_text(double lo, double hi, bool lo_open);
/// v finite and in the range.
inline bool in_range(double v, double lo, double hi, bool lo_open) {
  return v == v && v > -kInf && v < kInf && v >= lo && v <= hi && !(lo_open && v == lo);
}
/// "one of a, b, c".
std::string one_of(const std::set<std::string>& allowed);

/// The visitor behind validate(): throws InputError "<prefix>.<key> = v:
/// must be finite and in [lo, hi]" for the first member out of its range.
class FieldCheck {
 public:
  explicit FieldCheck(std::string prefix) { path_.push_back(std::move(prefix)); }
  void field(const std::string& key, double v, double lo = -kInf, double hi = kInf, bool lo_open = false) const;
  void field(const std::string& key, int v, int lo = std::numeric_limits<int>::min(), int hi = std::numeric_limits<int>::max()) const;
  void field(const std::string&, bool) const {}
  void field(const std::string& key, const std::string& v, const std::set<std::string>& allowed = {}) const;
  void field(const std::string& key, const std::vector<double>& v, double lo = -kInf, double hi = kInf, bool lo_open = false) const;
  template <typename E>
  void field(const std::string& key, E v, const EnumNames<E>& names) const {
    if (enum_name(names, v) == "?") fail(key, "(an unnamed value)", one_of(enum_names(names)));
  }
  void begin_section(const std::string& key) { path_.push_back(path(key)); }
  void end_section() { path_.pop_back(); }
  void finish() const {}

 private:
  std::vector<std::string> path_;
  std::string path(const std::string& key) const { return path_.back().empty() ? key : path_.back() + "." + key; }
  [[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& expected) const;
};

/// Checks every member `Options::fields` lists against its range; messages
/// name the key under `prefix` ("model" → "model.dt = 0: ...").
template <typename Options>
void check_fields(const std::string& prefix, const Options& o) {
  FieldCheck check(prefix);
  Options::fields(check, o);
}

}  // namespace fieldsense
