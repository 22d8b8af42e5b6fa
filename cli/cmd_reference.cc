// calibrate reference --bn ...: the shipped reference curves, reproducible by the tool.

#include <cstdio>
#include <stdexcept>

#include "commands.hpp"
#include "traction/calib/brixius.hpp"

namespace traction::cli {

int run_reference(const ReferenceArgs& args) {
  try {
    const std::string csv = calib::brixius_reference_csv(args.bn, args.points);
    std::fwrite(csv.data(), 1, csv.size(), stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace traction::cli
