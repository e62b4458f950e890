#pragma once
// Config structs to and from JSON through one list of their options (a VisitOptions(config, v)
// that calls v(key, flag, help, field) for each): the writer, the reader and the command-line
// flags all come from that list, so an option is written down once. Keys may be dotted ("loss.n")
// for a nested object. Choices (model/util/choice.h) are their words. Plain C++.

#include <functional>
#include <set>
#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "model/util/choice.h"

namespace mmst {

/// The value at a dotted key of `j` ("loss.n": j["loss"]["n"]), made (null) where absent.
inline nlohmann::json& OptionSlot(nlohmann::json& j, const std::string& key) {
  nlohmann::json* at = &j;
  for (const auto part : absl::StrSplit(key, '.')) at = &(*at)[std::string(part)];
  return *at;
}

/// The value at a dotted key of `j`, or null where absent.
inline const nlohmann::json* FindOption(const nlohmann::json& j, const std::string& key) {
  const nlohmann::json* at = &j;
  for (const auto part : absl::StrSplit(key, '.')) {
    if (!at->is_object() || !at->contains(std::string(part))) return nullptr;
    at = &at->at(std::string(part));
  }
  return at;
}

/// A choice from its word in JSON; else "must be a or b, got X" (X as JSON: a non-string too).
template <class E>
absl::StatusOr<E> ChoiceFromJson(const nlohmann::json& word) {
  if (word.is_string()) return ParseChoice<E>(word.get<std::string>());
  return absl::InvalidArgumentError(absl::StrCat("must be ", ChoiceWords<E>(), ", got ", word.dump()));
}

/// The JSON object of every option `c` lists.
template <class C>
nlohmann::json OptionsToJson(const C& c) {
  nlohmann::json j = nlohmann::json::object();
  VisitOptions(c, [&](const std::string& key, const char*, const char*, const auto& field) {
    using T = std::decay_t<decltype(field)>;
    if constexpr (kIsChoice<T>) {
      OptionSlot(j, key) = ChoiceName(field);
    } else {
      OptionSlot(j, key) = field;
    }
  });
  return j;
}

/// Reads the options present in `j` into `c`. A key the list lacks is refused ("unknown WHAT
/// field 'k'"), as is a value of the wrong type or a word no choice has ("WHAT field 'k' ...").
template <class C>
absl::Status OptionsFromJson(const nlohmann::json& j, C& c, const std::string& what) {
  if (!j.is_object()) return absl::InvalidArgumentError(absl::StrCat(what, " config must be a JSON object"));
  std::set<std::string> keys, objects;
  absl::Status status;
  VisitOptions(c, [&](const std::string& key, const char*, const char*, auto& field) {
    keys.insert(key);
    for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1)) objects.insert(key.substr(0, dot));
    if (!status.ok()) return;
    const nlohmann::json* at = FindOption(j, key);
    if (at == nullptr) return;
    using T = std::decay_t<decltype(field)>;
    if constexpr (kIsChoice<T>) {
      auto choice = ChoiceFromJson<T>(*at);
      if (choice.ok()) {
        field = *choice;
      } else {
        status = absl::InvalidArgumentError(absl::StrCat(what, " field '", key, "' ", choice.status().message()));
      }
    } else {
      try {
        field = at->get<T>();
      } catch (const nlohmann::json::exception& e) {
        status = absl::InvalidArgumentError(absl::StrCat(what, " field '", key, "' has the wrong type: ", e.what()));
      }
    }
  });
  if (!status.ok()) return status;
  // Every key of the object is an option or an object of them.
  std::function<absl::Status(const nlohmann::json&, const std::string&)> known = [&](const nlohmann::json& o,
                                                                                    const std::string& prefix) {
    for (const auto& item : o.items()) {
      const std::string key = prefix + item.key();
      if (objects.count(key) && item.value().is_object()) {
        if (auto s = known(item.value(), key + "."); !s.ok()) return s;
      } else if (!keys.count(key)) {
        return absl::InvalidArgumentError(absl::StrCat("unknown ", what, " field '", key, "'"));
      }
    }
    return absl::OkStatus();
  };
  return known(j, "");
}

}  // namespace mmst
