#pragma once
// A config struct's knobs, each declared once in a table (name, member, help, allowed values):
// the table reads and writes the struct's JSON (TOML files arrive as JSON), validates it, and
// gives motion-train its command-line flags, so adding a knob is one line.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/error.h"

namespace motion {

// The names of an enum's values in the order of the values (0, 1, ...), as configs spell them:
//   template <> struct Choices<Sampling> {
//     static constexpr std::array<const char*, 3> names{"frames", "labels", "trials"};
//   };
template <class E>
struct Choices;

template <class E>
const char* choice_name(E value) {
  return Choices<E>::names.at(static_cast<size_t>(value));
}

inline std::string join_names(const char* const* names, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) out += (i ? ", " : "") + std::string(names[i]);
  return out;
}

// Throws InvalidArgument "<what> '<text>' is not one of a, b, c".
template <class E>
E parse_choice(const std::string& text, const std::string& what) {
  const auto& names = Choices<E>::names;
  for (size_t i = 0; i < names.size(); ++i)
    if (text == names[i]) return static_cast<E>(i);
  throw InvalidArgument(what + " '" + text + "' is not one of " +
                        join_names(names.data(), names.size()));
}

// Run: the knob belongs to a run's weights or normaliser (data, model, seed), so --resume and
// --from refuse to change it. Stage: a resumed run may change it.
enum class KnobScope { kRun, kStage };

template <class C>
struct Knob {
  std::string section;  // the table it sits in once lifted into a bigger config ("data", ...)
  std::string name;     // its key in JSON and TOML
  std::string help;     // the command line's help text
  KnobScope scope = KnobScope::kStage;
  std::string flag;     // its command-line flag, "--" + name with '-' for '_' unless set
  std::function<nlohmann::json(const C&)> get;
  std::function<void(C&, const nlohmann::json&)> set;  // throws nlohmann or InvalidArgument
  std::function<nlohmann::json(const std::string&)> from_text;  // a flag's value as JSON
  std::function<std::string(const C&)> check;  // empty when the value is allowed, else why not

  Knob& run_scope() {
    scope = KnobScope::kRun;
    return *this;
  }
  Knob& with_flag(std::string f) {
    flag = std::move(f);
    return *this;
  }
  // Numbers: `bounds` "[]", "[)", "(]" or "()" say whether lo and hi are allowed.
  Knob& range(double lo, double hi, const char* bounds = "[]") {
    const std::string b = bounds, n = name;
    auto getter = get;
    check = [=](const C& c) {
      const double v = getter(c).template get<double>();
      const bool ok = (b[0] == '[' ? v >= lo : v > lo) && (b[1] == ']' ? v <= hi : v < hi);
      if (ok) return std::string();
      return n + " " + getter(c).dump() + " out of range " + b[0] + number(lo) + ", " + number(hi) + b[1];
    };
    return *this;
  }
  Knob& at_least(double lo) {
    const std::string n = name;
    auto getter = get;
    check = [=](const C& c) {
      const double v = getter(c).template get<double>();
      return v >= lo ? std::string() : n + " " + getter(c).dump() + " is below " + number(lo);
    };
    return *this;
  }
  // Strings that name a choice but stay strings (their users compare them).
  Knob& one_of(std::vector<const char*> names) {
    const std::string n = name;
    auto getter = get;
    check = [=](const C& c) {
      const std::string v = getter(c).template get<std::string>();
      for (const char* allowed : names)
        if (v == allowed) return std::string();
      return n + " '" + v + "' is not one of " + join_names(names.data(), names.size());
    };
    return *this;
  }

 private:
  static std::string number(double v) { return nlohmann::json(v).dump(); }
};

namespace knob_detail {

template <class T>
struct is_vector : std::false_type {};
template <class T>
struct is_vector<std::vector<T>> : std::true_type {};

template <class T>
T parse_number(const std::string& text) {
  size_t used = 0;
  T value{};
  try {
    if constexpr (std::is_floating_point_v<T>) {
      value = static_cast<T>(std::stod(text, &used));
    } else if constexpr (std::is_unsigned_v<T>) {
      if (!text.empty() && text[0] == '-') throw std::invalid_argument(text);
      value = static_cast<T>(std::stoull(text, &used));
    } else {
      value = static_cast<T>(std::stoll(text, &used));
    }
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size()) throw InvalidArgument("'" + text + "' is not a number");
  return value;
}

// A command-line value as the JSON the knob reads: lists are comma-separated.
template <class T>
nlohmann::json from_text(const std::string& text) {
  if constexpr (std::is_same_v<T, bool>) {
    if (text == "true" || text == "1") return true;
    if (text == "false" || text == "0") return false;
    throw InvalidArgument("'" + text + "' is not true or false");
  } else if constexpr (std::is_arithmetic_v<T>) {
    return parse_number<T>(text);
  } else if constexpr (is_vector<T>::value) {
    nlohmann::json list = nlohmann::json::array();
    size_t begin = 0;
    while (!text.empty() && begin <= text.size()) {
      const size_t end = std::min(text.find(',', begin), text.size());
      list.push_back(from_text<typename T::value_type>(text.substr(begin, end - begin)));
      begin = end + 1;
    }
    return list;
  } else {
    return text;  // strings and enums (parsed by the knob)
  }
}

inline std::string flag_of(const std::string& name) {
  std::string flag = "--" + name;
  for (char& ch : flag)
    if (ch == '_') ch = '-';
  return flag;
}

}  // namespace knob_detail

// A knob of member `member` of C; enums (with Choices<E>) are read and written by name.
template <class C, class T>
Knob<C> knob(std::string name, T C::*member, std::string help) {
  Knob<C> k;
  k.name = name;
  k.help = std::move(help);
  k.flag = knob_detail::flag_of(name);
  if constexpr (std::is_enum_v<T>) {
    k.get = [member](const C& c) { return nlohmann::json(choice_name(c.*member)); };
    k.set = [member, name](C& c, const nlohmann::json& j) {
      c.*member = parse_choice<T>(j.get<std::string>(), name);
    };
  } else {
    k.get = [member](const C& c) { return nlohmann::json(c.*member); };
    k.set = [member](C& c, const nlohmann::json& j) { j.get_to(c.*member); };
  }
  k.from_text = [](const std::string& text) { return knob_detail::from_text<T>(text); };
  return k;
}

// `inner`, a knob of the part `part` of Outer, as a knob of Outer in table `section`.
template <class Outer, class Inner>
Knob<Outer> nested(const std::string& section, Inner Outer::*part, const Knob<Inner>& inner) {
  Knob<Outer> k;
  k.section = section;
  k.name = inner.name;
  k.help = inner.help;
  k.scope = inner.scope;
  k.flag = inner.flag;
  k.get = [part, g = inner.get](const Outer& o) { return g(o.*part); };
  k.set = [part, s = inner.set](Outer& o, const nlohmann::json& j) { s(o.*part, j); };
  k.from_text = inner.from_text;
  if (inner.check) k.check = [part, check = inner.check](const Outer& o) { return check(o.*part); };
  return k;
}

// A knob that measured worse and was deleted (docs/MODEL.md, "Removed knobs"): configs and
// manifests written before may still carry it at its old default, which changes nothing.
struct RemovedKnob {
  std::string name;
  nlohmann::json old_default;
};

template <class C>
nlohmann::json knobs_to_json(const std::vector<Knob<C>>& table, const C& c) {
  nlohmann::json j = nlohmann::json::object();
  for (const Knob<C>& k : table) j[k.name] = k.get(c);
  return j;
}

// Reads the keys of `j` into `c` (missing keys keep their values). `where` names the table in
// errors ("train"); an unknown key, a removed knob at any value but its old default and a value
// of the wrong type are InvalidArgument naming the key.
template <class C>
void knobs_from_json(const std::vector<Knob<C>>& table, const nlohmann::json& j, C& c,
                     const std::string& where, const std::vector<RemovedKnob>& removed = {}) {
  if (!j.is_object()) throw InvalidArgument(where + ": not a table");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = where + "." + it.key();
    const Knob<C>* found = nullptr;
    for (const Knob<C>& k : table)
      if (k.name == it.key()) found = &k;
    if (found) {
      try {
        found->set(c, *it);
      } catch (const nlohmann::json::exception& e) {
        throw InvalidArgument(key + ": " + e.what());
      } catch (const InvalidArgument& e) {
        throw InvalidArgument(where + "." + e.what());
      }
      continue;
    }
    bool was_removed = false;
    for (const RemovedKnob& r : removed) {
      if (r.name != it.key()) continue;
      if (*it != r.old_default)
        throw InvalidArgument(key + " was removed (it measured worse: docs/MODEL.md, \"Removed "
                              "knobs\"); only its old default " + r.old_default.dump() +
                              " is accepted, not " + it->dump());
      was_removed = true;
    }
    if (!was_removed) throw InvalidArgument("unknown key '" + key + "'");
  }
}

// The first knob whose value is not allowed, as "name value out of range ...", or empty.
template <class C>
std::string check_knobs(const std::vector<Knob<C>>& table, const C& c) {
  for (const Knob<C>& k : table)
    if (k.check)
      if (std::string why = k.check(c); !why.empty())
        return k.section.empty() ? why : k.section + "." + why;
  return {};
}

}  // namespace motion
