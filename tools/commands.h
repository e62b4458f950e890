#pragma once
// Subcommands of the `mmst` tool. Each registers its options on the CLI11 app and runs when chosen.

#include <CLI/CLI.hpp>

namespace mmst::tools {

/// `mmst info --preset NAME | --model FILE [--json]`: the config and a line `parameters: N`.
void RegisterInfo(CLI::App& app);
/// `mmst data sumo ... | nuscenes ...`: build a dataset directory.
void RegisterData(CLI::App& app);
/// `mmst viz --data DIR --index I --out FILE.png`: draw one sample.
void RegisterViz(CLI::App& app);
/// `mmst train --data DIR --preset NAME --out FILE [--epochs N] [--resume] ...`.
void RegisterTrain(CLI::App& app);
/// `mmst eval (--model FILE | --baseline cv|oracle) --data DIR --k 1,5,10 --json OUT`.
void RegisterEval(CLI::App& app);
/// `mmst calibrate --model IN --data VAL --out OUT`: fit the modes' probability temperature.
void RegisterCalibrate(CLI::App& app);
/// `mmst average --model A --with B [--weight W] --out C`: (1 - W) A + W B, weight by weight.
void RegisterAverage(CLI::App& app);

}  // namespace mmst::tools
