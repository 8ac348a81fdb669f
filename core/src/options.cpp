#include "fieldsense/options.h"

#include <sstream>

#include "fieldsense/error.h"

namespace fieldsense {

std::string number_text(double v) {
  std::ostringstream s;
  s.precision(15);
  s << v;
  return s.str();
}

std::string range_text(double lo, double hi, bool lo_open) {
  std::string r(lo_open ? "(" : "[");  // appended, not prepended: GCC 12's -Wrestrict misfires on "(" + string
  r += number_text(lo);
  r += ", ";
  r += number_text(hi);
  r += "]";
  return r;
}

std::string one_of(const std::set<std::string>& allowed) {
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  return "one of " + list;
}

void FieldCheck::fail(const std::string& key, const std::string& value, const std::string& expected) const {
  throw InputError(path(key) + " = " + value + ": must be " + expected);
}

void FieldCheck::field(const std::string& key, double v, double lo, double hi, bool lo_open) const {
  if (!in_range(v, lo, hi, lo_open)) fail(key, number_text(v), "finite and in " + range_text(lo, hi, lo_open));
}

void FieldCheck::field(const std::string& key, int v, int lo, int hi) const {
  if (v < lo || v > hi) fail(key, std::to_string(v), "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

void FieldCheck::field(const std::string& key, const std::string& v, const std::set<std::string>& allowed) const {
  if (!allowed.empty() && !allowed.count(v)) fail(key, "'" + v + "'", one_of(allowed));
}

void FieldCheck::field(const std::string& key, const std::vector<double>& v, double lo, double hi, bool lo_open) const {
  if (v.empty()) fail(key, "[]", "a non-empty list");
  for (size_t i = 0; i < v.size(); ++i)
    if (!in_range(v[i], lo, hi, lo_open))
      fail(key + "[" + std::to_string(i) + "]", number_text(v[i]), "finite and in " + range_text(lo, hi, lo_open));
}

}  // namespace fieldsense
