// `mmst`: the project's command-line tool. Thin main over the libraries.
#include <cstdlib>
#include <iostream>

#include <CLI/CLI.hpp>

#include "tools/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"MMST trajectory prediction: models, datasets, pictures"};
  app.require_subcommand(1);
  mmst::tools::RegisterInfo(app);
  mmst::tools::RegisterData(app);
  mmst::tools::RegisterViz(app);
  mmst::tools::RegisterTrain(app);
  mmst::tools::RegisterEval(app);
  mmst::tools::RegisterCalibrate(app);
  mmst::tools::RegisterAverage(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return EXIT_SUCCESS;
}
