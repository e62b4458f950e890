#pragma once
// A command-line option whose value is one of a choice's words (model/util/choice.h): the word
// parsed into the enum, a word it does not know refused by CLI11 naming the words, and the words
// shown as the option's type in --help. A std::optional field stays unset unless given.
// Header-only; the programs that include it link CLI11.

#include <CLI/CLI.hpp>

#include <optional>
#include <string>

#include "model/util/choice.h"

namespace mmst {

template <class E>
CLI::Option* AsChoice(CLI::Option* option) {
  return option->transform(CLI::CheckedTransformer(ChoiceMap<E>()).description(""))
      ->type_name("{" + ChoiceWords<E>() + "}");
}

template <class E>
CLI::Option* AddChoiceOption(CLI::App& app, const std::string& name, E& field, const std::string& help) {
  return AsChoice<E>(app.add_option(name, field, help));
}

template <class E>
CLI::Option* AddChoiceOption(CLI::App& app, const std::string& name, std::optional<E>& field, const std::string& help) {
  return AsChoice<E>(app.add_option(name, field, help));
}

}  // namespace mmst
