#pragma once
// Named choices: an enum in C++, the same words in JSON, on the command line and in logs. A choice
// E names its words once, beside the enum: a function ChoiceNames(E) in E's own namespace (found
// by argument-dependent lookup) returning them as a ChoiceList; parsing refuses anything else,
// naming the words it takes. Plain C++ (configs, flags and checkpoints share it without LibTorch).
//   enum class Head { kA, kB };
//   constexpr ChoiceList<Head, 2> ChoiceNames(Head) { return {{{Head::kA, "a"}, {Head::kB, "b"}}}; }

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

/// Each value of a choice with its word, in the order help texts list them.
template <class E, size_t N>
using ChoiceList = std::array<std::pair<E, const char*>, N>;

/// The words of choice E (its ChoiceNames, by argument-dependent lookup).
template <class E>
constexpr auto ChoiceNamesOf() {
  return ChoiceNames(E{});
}

template <class E, class = void>
struct IsChoice : std::false_type {};
template <class E>
struct IsChoice<E, std::void_t<decltype(ChoiceNames(std::declval<E>()))>> : std::true_type {};
template <class E>
inline constexpr bool kIsChoice = IsChoice<E>::value;

template <class E>
std::string ChoiceName(E value) {
  for (const auto& [e, name] : ChoiceNamesOf<E>())
    if (e == value) return name;
  return "?";
}

/// "a or b", "a, b or c".
template <class E>
std::string ChoiceWords() {
  std::string out;
  constexpr auto names = ChoiceNamesOf<E>();
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i].second;
  }
  return out;
}

/// The choice named `word`; else InvalidArgument "must be a or b, got 'word'".
template <class E>
absl::StatusOr<E> ParseChoice(std::string_view word) {
  for (const auto& [e, name] : ChoiceNamesOf<E>())
    if (word == name) return e;
  return absl::InvalidArgumentError(absl::StrCat("must be ", ChoiceWords<E>(), ", got '", std::string(word), "'"));
}

/// word -> choice, for a command-line transformer (CLI::CheckedTransformer; tools show the words
/// with ChoiceWords as the option's type name).
template <class E>
std::map<std::string, E> ChoiceMap() {
  std::map<std::string, E> out;
  for (const auto& [e, name] : ChoiceNamesOf<E>()) out.emplace(name, e);
  return out;
}

/// A choice prints as its word (logs, test failures).
template <class E, class = std::enable_if_t<kIsChoice<E>>>
std::ostream& operator<<(std::ostream& os, E value) {
  return os << ChoiceName(value);
}

}  // namespace mmst
