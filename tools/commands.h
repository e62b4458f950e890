#pragma once
// Subcommands of the `mmst` tool. Each registers its options on the CLI11 app and runs when chosen;
// later issues add data, train, eval and viz here.

#include <CLI/CLI.hpp>

namespace mmst::tools {

/// `mmst info --preset NAME | --model FILE [--json]`: the config and a line `parameters: N`.
void RegisterInfo(CLI::App& app);

}  // namespace mmst::tools
