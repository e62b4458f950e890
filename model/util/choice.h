#pragma once
// Named choices: an enum in C++, the same words in JSON, on the command line and in logs. A choice
// E names its words once, in a specialisation of Choices<E>; parsing refuses anything else, naming
// the words it takes. Plain C++ (configs, flags and checkpoints share it without LibTorch).

#include <array>
#include <map>
#include <ostream>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace mmst {

/// Specialise with `static constexpr std::array<std::pair<E, const char*>, N> names`.
template <class E>
struct Choices;

template <class E, class = void>
struct IsChoice : std::false_type {};
template <class E>
struct IsChoice<E, std::void_t<decltype(Choices<E>::names)>> : std::true_type {};
template <class E>
inline constexpr bool kIsChoice = IsChoice<E>::value;

template <class E>
std::string ChoiceName(E value) {
  for (const auto& [e, name] : Choices<E>::names)
    if (e == value) return name;
  return "?";
}

/// "a or b", "a, b or c".
template <class E>
std::string ChoiceWords() {
  std::string out;
  const auto& names = Choices<E>::names;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i].second;
  }
  return out;
}

/// The choice named `word`; else InvalidArgument "must be a or b, got 'word'".
template <class E>
absl::StatusOr<E> ParseChoice(std::string_view word) {
  for (const auto& [e, name] : Choices<E>::names)
    if (word == name) return e;
  return absl::InvalidArgumentError(absl::StrCat("must be ", ChoiceWords<E>(), ", got '", std::string(word), "'"));
}

/// word -> choice, for a command-line transformer (CLI::CheckedTransformer; tools show the words
/// with ChoiceWords as the option's type name).
template <class E>
std::map<std::string, E> ChoiceMap() {
  std::map<std::string, E> out;
  for (const auto& [e, name] : Choices<E>::names) out.emplace(name, e);
  return out;
}

/// A choice prints as its word (logs, test failures).
template <class E, class = std::enable_if_t<kIsChoice<E>>>
std::ostream& operator<<(std::ostream& os, E value) {
  return os << ChoiceName(value);
}

}  // namespace mmst
