// `mmst average`: two checkpoints of one network averaged weight by weight (model/checkpoint/average.h).
#include <iostream>
#include <memory>
#include <string>

#include "model/checkpoint/average.h"
#include "model/checkpoint/checkpoint.h"
#include "tools/commands.h"

namespace mmst::tools {
namespace {

struct AverageFlags {
  std::string a, b, out;
  double weight = 0.5;
};

int RunAverage(const AverageFlags& f) {
  auto averaged = AverageCheckpoints(f.a, f.b, f.weight);
  if (!averaged.ok()) {
    std::cerr << "mmst average: " << averaged.status().message() << "\n";
    return 1;
  }
  if (auto s = SaveCheckpoint(f.out, averaged->model, averaged->metadata); !s.ok()) {
    std::cerr << "mmst average: " << s.message() << "\n";
    return 1;
  }
  std::cout << "wrote " << f.out << ": " << 1.0 - f.weight << " x " << f.a << " + " << f.weight << " x " << f.b
            << " (its modes uncalibrated: mmst calibrate)\n";
  return 0;
}

}  // namespace

void RegisterAverage(CLI::App& app) {
  auto f = std::make_shared<AverageFlags>();
  auto* cmd = app.add_subcommand(
      "average", "Average two checkpoints of one network weight by weight (WiSE-FT); the result is to be calibrated");
  cmd->add_option("--model", f->a, "The first checkpoint (its config and metadata are kept)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--with", f->b, "The second checkpoint, of the same network")->required()->check(CLI::ExistingFile);
  cmd->add_option("--weight", f->weight, "The second checkpoint's share (0: the first alone, 1: the second)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--out", f->out, "Checkpoint to write")->required();
  cmd->callback([f] {
    if (int rc = RunAverage(*f); rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace mmst::tools
