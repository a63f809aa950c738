#pragma once

#include <stdexcept>
#include <string>

#include "common/option_table.h"
#include "config/schema.h"

namespace ratem::config {

// A default as the key listing shows it: shortest round trip, with ".0" on a
// whole number ("1.0", "0.15", "1e-06").
inline std::string DefaultNumberText(double value) {
  std::string text = ShortestText(value);
  if (text.find_first_of(".eEn") == std::string::npos)
    text += ".0";
  return text;
}

// The help line of `spec` as the key listing shows it: its help, then its
// range.
template <class O>
std::string HelpText(const OptionSpec<O>& spec) {
  std::string help(spec.help);
  if (spec.range.bounded())
    help += ", " + RangeText(spec.range);
  return help;
}

// Binds every key of `table` to its field of `*options` (which must outlive
// the schema), in table order: floats, integers (int and unsigned), bools,
// strings and string lists as Schema::Bind does, a choice as a string of its
// names, a FloatOrAuto as a number or "auto", an OptionalFloat as a number
// (default shown "unset"). Each value is checked against its range as it is
// assigned, so that a bad one is reported as "file:line: key 'x.y': must be
// in (0, 1] (got 2)".
template <class O>
void BindOptions(Schema& schema, OptionTable<O> table, O* options) {
  for (const OptionSpec<O>& spec : table) {
    const std::string key(spec.key);
    const std::string help = HelpText(spec);
    struct Visitor {
      Schema& s;
      O* o;
      const std::string& key;
      const std::string& help;
      void operator()(const FloatField<O>& f) const { s.Bind(key, &(o->*f.member), help); }
      void operator()(const IntField<O>& f) const { s.Bind(key, &(o->*f.member), help); }
      void operator()(const Uint64Field<O>& f) const { s.Bind(key, &(o->*f.member), help); }
      void operator()(const BoolField<O>& f) const { s.Bind(key, &(o->*f.member), help); }
      void operator()(const StringField<O>& f) const { s.Bind(key, &(o->*f.member), help); }
      void operator()(const StringListField<O>& f) const { s.Bind(key, &(o->*f.member), help); }
      void operator()(const ChoiceField<O>& f) const {
        O* target = o;
        s.BindCustom(
            key,
            [target, f](const Value& v) {
              if (v.kind != Value::Kind::kString || !f.parse(*target, v.string))
                throw std::invalid_argument("must be " + f.choices() + " (got " + Describe(v) +
                                            ")");
            },
            help, "string", "\"" + std::string(f.name(*o)) + "\"");
      }
      void operator()(const FloatOrAutoField<O>& f) const {
        double* number = &(o->*f.number);
        bool* automatic = &(o->*f.automatic);
        s.BindCustom(
            key,
            [number, automatic](const Value& v) {
              if (v.kind == Value::Kind::kString && v.string == "auto") {
                *automatic = true;
              } else if (v.kind == Value::Kind::kFloat || v.kind == Value::Kind::kInteger) {
                *number = v.kind == Value::Kind::kFloat ? v.number : static_cast<double>(v.integer);
                *automatic = false;
              } else {
                throw std::invalid_argument("must be a number or \"auto\" (got " + Describe(v) +
                                            ")");
              }
            },
            help, "float or \"auto\"",
            *automatic ? std::string("\"auto\"") : DefaultNumberText(*number));
      }
      void operator()(const OptionalFloatField<O>& f) const {
        double* target = &(o->*f.member);
        s.BindCustom(
            key,
            [target](const Value& v) {
              if (v.kind == Value::Kind::kFloat)
                *target = v.number;
              else if (v.kind == Value::Kind::kInteger)
                *target = static_cast<double>(v.integer);
              else
                throw std::invalid_argument("must be a number (got " + Describe(v) + ")");
            },
            help, "float", std::isnan(*target) ? "unset" : DefaultNumberText(*target));
      }
    };
    std::visit(Visitor{schema, options, key, help}, spec.field);
    if (spec.range.bounded()) {
      const OptionSpec<O>* checked = &spec;
      schema.SetCheck(key, [checked, options] {
        if (std::string problem = RangeProblem(*checked, *options); !problem.empty())
          throw std::invalid_argument(problem + " (got " + GotText(*checked, *options) + ")");
      });
    }
  }
}

}  // namespace ratem::config
