#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "common/enum_names.h"
#include "common/options_error.h"

namespace ratem {

// One component's options declared once: a table with one OptionSpec per
// config key, beside the options struct whose member initializers are the
// defaults. From the table are made the config binding
// (config/option_binding.h: type, default text, help, the range checked at
// each assignment), the range part of the component's Validate
// (RangeProblem), the key listing (--help, --print-keys, and through them the
// README's key table test) and the parameter list of the snapshot fingerprint
// (FingerprintOf). Checks across keys (a <= b) stay in Validate.

// A closed or open interval of numbers; a missing bound is infinite. Every
// value a range admits is finite.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  std::string_view unit;  // after the interval in messages and help: "metres"

  static constexpr Range Any() { return {}; }
  static constexpr Range Closed(double lo, double hi, std::string_view unit = {}) {
    return {lo, hi, false, false, unit};
  }
  static constexpr Range Open(double lo, double hi, std::string_view unit = {}) {
    return {lo, hi, true, true, unit};
  }
  static constexpr Range OpenClosed(double lo, double hi, std::string_view unit = {}) {
    return {lo, hi, true, false, unit};
  }
  static constexpr Range ClosedOpen(double lo, double hi, std::string_view unit = {}) {
    return {lo, hi, false, true, unit};
  }
  static constexpr Range Above(double lo, std::string_view unit = {}) {
    return {lo, std::numeric_limits<double>::infinity(), true, false, unit};
  }
  static constexpr Range AtLeast(double lo, std::string_view unit = {}) {
    return {lo, std::numeric_limits<double>::infinity(), false, false, unit};
  }

  bool bounded() const { return std::isfinite(lo) || std::isfinite(hi); }
  bool Contains(double v) const {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
};

// A number in shortest round-trip form ("0.1", "180", "1e-06").
inline std::string ShortestText(double value) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return ec == std::errc() ? std::string(buffer, end) : std::string("?");
}

// "(0, 1]", "> 0", ">= 16", "[0, 1) metres"; "" for Range::Any().
inline std::string RangeText(const Range& r) {
  std::string text;
  if (std::isfinite(r.lo) && std::isfinite(r.hi)) {
    text = std::string(r.lo_open ? "(" : "[") + ShortestText(r.lo) + ", " + ShortestText(r.hi) +
           (r.hi_open ? ")" : "]");
  } else if (std::isfinite(r.lo)) {
    text = std::string(r.lo_open ? "> " : ">= ") + ShortestText(r.lo);
  } else if (std::isfinite(r.hi)) {
    text = std::string(r.hi_open ? "< " : "<= ") + ShortestText(r.hi);
  } else {
    return "";
  }
  if (!r.unit.empty()) {
    text += ' ';
    text += r.unit;
  }
  return text;
}

// The fields an OptionSpec can name. O is the options struct.
template <class O>
struct FloatField {
  double O::*member;
};
template <class O>
struct IntField {
  int O::*member;
};
// An unsigned integer: a seed or a count (std::size_t is std::uint64_t here,
// as Schema::Bind assumes).
template <class O>
struct Uint64Field {
  std::uint64_t O::*member;
};
template <class O>
struct BoolField {
  bool O::*member;
};
template <class O>
struct StringField {
  std::string O::*member;
};
// A list of strings: a file value replaces it, command-line values append
// after the first (Schema::Bind).
template <class O>
struct StringListField {
  std::vector<std::string> O::*member;
};
// An enum spelled by names: `name` spells the field's value (nullptr for a
// value no name has), `parse` sets it from a name and says whether it knew
// the name, `choices` lists the names for messages.
template <class O>
struct ChoiceField {
  const char* (*name)(const O&);
  bool (*parse)(O&, std::string_view);
  std::string (*choices)();
};
// A number, or "auto" (which sets `automatic`; a number clears it).
template <class O>
struct FloatOrAutoField {
  double O::*number;
  bool O::*automatic;
};
// A number or unset (NaN, the default; no config value unsets it).
template <class O>
struct OptionalFloatField {
  double O::*member;
};

template <class O>
using OptionField =
    std::variant<FloatField<O>, IntField<O>, BoolField<O>, StringField<O>, StringListField<O>,
                 ChoiceField<O>, FloatOrAutoField<O>, OptionalFloatField<O>, Uint64Field<O>>;

// How a parameter enters the snapshot fingerprint under some options.
enum class Enters {
  kNo,       // not listed (a budget, or a key those options do not use)
  kYes,      // listed and hashed
  kImplied,  // listed so that a refusal can name it, not hashed
};

// Whether and how the parameter enters the fingerprint of a snapshot of
// `format` learned under `options`; a null rule: never (it changes nothing a
// snapshot holds).
template <class O>
using FingerprintRule = Enters (*)(const O& options, std::uint32_t format);

template <class O>
constexpr Enters Always(const O&, std::uint32_t) {
  return Enters::kYes;
}

// Listed from snapshot format `kFormat` on: older formats did not know it.
template <class O, std::uint32_t kFormat>
constexpr Enters Since(const O&, std::uint32_t format) {
  return format >= kFormat ? Enters::kYes : Enters::kNo;
}

template <class O>
struct OptionSpec {
  std::string_view key;  // "section.name", exactly as in a config file
  OptionField<O> field;
  Range range;                               // Range::Any() for bools and choices
  std::string_view help;                     // one line, without the range (which RangeText adds)
  FingerprintRule<O> fingerprint = nullptr;  // null: never enters (FingerprintRule)
};

template <class O>
using OptionTable = std::span<const OptionSpec<O>>;

// The spec's value in `options` as the fingerprint lists it: shortest
// round-trip numbers, true/false, a choice's name, "auto", "unset".
template <class O>
std::string ValueText(const OptionSpec<O>& spec, const O& options) {
  struct Visitor {
    const O& o;
    std::string operator()(const FloatField<O>& f) const { return ShortestText(o.*f.member); }
    std::string operator()(const IntField<O>& f) const { return std::to_string(o.*f.member); }
    std::string operator()(const Uint64Field<O>& f) const { return std::to_string(o.*f.member); }
    std::string operator()(const BoolField<O>& f) const { return o.*f.member ? "true" : "false"; }
    std::string operator()(const StringField<O>& f) const { return o.*f.member; }
    std::string operator()(const StringListField<O>& f) const {
      std::string text;
      for (const std::string& item : o.*f.member)
        text += (text.empty() ? "" : ",") + item;
      return text;
    }
    std::string operator()(const ChoiceField<O>& f) const {
      const char* name = f.name(o);
      return name == nullptr ? "unknown" : name;
    }
    std::string operator()(const FloatOrAutoField<O>& f) const {
      return o.*f.automatic ? "auto" : ShortestText(o.*f.number);
    }
    std::string operator()(const OptionalFloatField<O>& f) const {
      return std::isnan(o.*f.member) ? "unset" : ShortestText(o.*f.member);
    }
  };
  return std::visit(Visitor{options}, spec.field);
}

// What is wrong with the spec's value in `options` on its own ("must be in
// (0, 1]", "must be > 0", "must be \"raw\" or ..."), or "" if nothing is. A
// FloatOrAuto's number is checked even under "auto"; an unset OptionalFloat
// is fine.
template <class O>
std::string RangeProblem(const OptionSpec<O>& spec, const O& options) {
  struct Visitor {
    const O& o;
    const Range& range;
    std::string Check(double v) const {
      if (range.Contains(v))
        return "";
      const std::string text = RangeText(range);
      return text[0] == '>' || text[0] == '<' ? "must be " + text : "must be in " + text;
    }
    std::string operator()(const FloatField<O>& f) const { return Check(o.*f.member); }
    std::string operator()(const IntField<O>& f) const {
      return Check(static_cast<double>(o.*f.member));
    }
    std::string operator()(const Uint64Field<O>& f) const {
      return Check(static_cast<double>(o.*f.member));
    }
    std::string operator()(const BoolField<O>&) const { return ""; }
    std::string operator()(const StringField<O>&) const { return ""; }
    std::string operator()(const StringListField<O>&) const { return ""; }
    std::string operator()(const ChoiceField<O>& f) const {
      O copy = o;
      const char* name = f.name(o);
      return name != nullptr && f.parse(copy, name) ? "" : "must be " + f.choices();
    }
    std::string operator()(const FloatOrAutoField<O>& f) const {
      const std::string problem = Check(o.*f.number);
      return problem.empty() ? "" : problem + " or \"auto\"";
    }
    std::string operator()(const OptionalFloatField<O>& f) const {
      return std::isnan(o.*f.member) ? "" : Check(o.*f.member);
    }
  };
  return std::visit(Visitor{options, spec.range}, spec.field);
}

// The value of the spec in `options` as a message's "(got ...)" shows it.
template <class O>
std::string GotText(const OptionSpec<O>& spec, const O& options) {
  if (std::holds_alternative<ChoiceField<O>>(spec.field)) {
    const char* name = std::get<ChoiceField<O>>(spec.field).name(options);
    if (name == nullptr)
      return "an unnamed value";
    std::string text(1, '"');  // appended: GCC 12's -Wrestrict misfires on "\"" + name
    text += name;
    text += '"';
    return text;
  }
  return ValueText(spec, options);
}

// One line of a snapshot fingerprint's parameter list.
struct FingerprintLine {
  std::string key;
  std::string value;
  bool implied = false;  // listed, not hashed
};

// Appends the parameters of `table` that enter the fingerprint of a `format`
// snapshot under `options`, in table order.
template <class O>
void FingerprintOf(OptionTable<O> table, const O& options, std::uint32_t format,
                   std::vector<FingerprintLine>& out) {
  for (const OptionSpec<O>& spec : table) {
    const Enters enters =
        spec.fingerprint == nullptr ? Enters::kNo : spec.fingerprint(options, format);
    if (enters != Enters::kNo)
      out.push_back({std::string(spec.key), ValueText(spec, options), enters == Enters::kImplied});
  }
}

// Throws OptionsError "key: problem (got value)" for the first spec of
// `table` whose value in `options` is out of its range (RangeProblem). With
// `name`, the parameter is `name(key)` instead: the name a program's own
// messages give the field ("--perturb-from", "duration_s").
template <class O>
void ValidateRanges(OptionTable<O> table, const O& options,
                    std::string (*name)(std::string_view key) = nullptr) {
  for (const OptionSpec<O>& spec : table) {
    if (std::string problem = RangeProblem(spec, options); !problem.empty())
      throw OptionsError(name == nullptr ? std::string(spec.key) : name(spec.key),
                         problem + " (got " + GotText(spec, options) + ")");
  }
}

}  // namespace ratem
