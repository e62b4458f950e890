#include "training/train_flags.h"

#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "model/util/choice_flag.h"
#include "model/util/option_json.h"

namespace mmst::training {

void AddTrainFlags(CLI::App& app, TrainConfig& config) {
  VisitOptions(config, [&](const std::string&, const char* flag, const char* help, auto& field) {
    using T = std::decay_t<decltype(field)>;
    const std::string name = std::string("--") + flag;
    if constexpr (std::is_same_v<T, bool>) {
      app.add_flag(name, field, help);
    } else if constexpr (kIsChoice<T>) {
      AddChoiceOption(app, name, field, help);
    } else {
      app.add_option(name, field, help);
    }
  });
}

absl::StatusOr<TrainConfig> MergeGivenFlags(const CLI::App& app, const TrainConfig& flags, const TrainConfig& base) {
  const nlohmann::json given = OptionsToJson(flags);
  nlohmann::json merged = OptionsToJson(base);
  VisitOptions(flags, [&](const std::string& key, const char* flag, const char*, const auto&) {
    if (app.count(std::string("--") + flag) > 0) OptionSlot(merged, key) = *FindOption(given, key);
  });
  return TrainConfigFromJson(merged);
}

}  // namespace mmst::training
