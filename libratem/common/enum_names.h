#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

// Names of enum values, one table per enum. Which form to use:
//  - an enum that a config key parses (a ChoiceField of an option table)
//    specializes EnumNames<E> in the header that declares E, next to it, so
//    that binding, validation and the options' users spell it from one table
//    (clustering_options.h);
//  - an enum that is only spelled (status, logs, error texts) keeps its table
//    inside its one name function, FooName(E), and passes it to NameIn
//    (codec.cc DecodeErrorName): nothing outside that function reads it.

namespace ratem {

// One row of an enum's name table: the one list that spells, parses and lists
// the choices of a ChoiceField.
template <class E>
struct EnumName {
  E value;
  const char* name;
};
// The name of `value` in `names`, or "unknown" for a value no row has.
template <class E, std::size_t N>
const char* NameIn(const EnumName<E> (&names)[N], E value) {
  for (const EnumName<E>& row : names) {
    if (row.value == value)
      return row.name;
  }
  return "unknown";
}
// The value named `name` in `names`, or nothing for a name no row has.
template <class E, std::size_t N>
std::optional<E> ParseIn(const EnumName<E> (&names)[N], std::string_view name) {
  for (const EnumName<E>& row : names) {
    if (name == row.name)
      return row.value;
  }
  return std::nullopt;
}
// The names in `names`' order, quoted, for messages: "a", "b" or "c".
template <class E, std::size_t N>
std::string ChoicesIn(const EnumName<E> (&names)[N]) {
  std::string text;
  for (std::size_t i = 0; i < N; ++i) {
    text += i == 0 ? "" : i + 1 == N ? " or " : ", ";
    text += std::string("\"") + names[i].name + "\"";
  }
  return text;
}

// The config spellings of the enum E: a specialization declares
// `static constexpr EnumName<E> kNames[]`, one row per value, in the order
// that messages list them. The one table from which the templates below
// spell, parse and list E.
template <class E>
struct EnumNames;

// The spelling of `value`, or "unknown" for a value no row has.
template <class E>
const char* NameOf(E value) {
  return NameIn(EnumNames<E>::kNames, value);
}

// The value of E spelled `name`; nullopt for any other string.
template <class E>
std::optional<E> ParseName(std::string_view name) {
  return ParseIn(EnumNames<E>::kNames, name);
}

// Every spelling of E, quoted, for messages: "\"a\", \"b\" or \"c\"".
template <class E>
std::string ChoicesOf() {
  return ChoicesIn(EnumNames<E>::kNames);
}

template <class M>
struct MemberPointer;
template <class O, class E>
struct MemberPointer<E O::*> {
  using Object = O;
  using Value = E;
};

// The ChoiceField accessors of the enum member `kMember` (&O::member):
// its spelling, and setting it from a name (false, leaving it, for a name
// no row has).
template <auto kMember>
const char* MemberName(const typename MemberPointer<decltype(kMember)>::Object& o) {
  return NameOf(o.*kMember);
}
template <auto kMember>
bool SetMemberByName(typename MemberPointer<decltype(kMember)>::Object& o, std::string_view name) {
  const auto value = ParseName<typename MemberPointer<decltype(kMember)>::Value>(name);
  if (value)
    o.*kMember = *value;
  return value.has_value();
}

}  // namespace ratem
