// The field-data reader (points and sensor logs through the estimator) on arbitrary
// bytes. The first byte picks the format; the rest is the file. A log is read with the
// vehicle of tests/data/field/vehicle.json. Bad input must end in an InputError, never
// in a crash, a hang, a leak or undefined behaviour; what is read must be finite.

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "traction_source_paths.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/field_data.hpp"
#include "traction/calib/vehicle.hpp"

namespace {

const std::string& scratch_path() {
  static const std::string path = "/tmp/traction-fuzz-field-" + std::to_string(::getpid()) + ".csv";
  return path;
}

const traction::runtime::EstimatorConfig<double>& vehicle() {
  static const auto v =
      traction::calib::read_vehicle_json(std::string(TRACTION_SOURCE_DIR) + "/tests/data/field/vehicle.json", 0.04);
  return v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace traction::calib;
  using namespace traction::io;
  if (size == 0) return 0;
  const FieldFormat format = data[0] % 3 == 0 ? FieldFormat::kAuto : data[0] % 3 == 1 ? FieldFormat::kPoints : FieldFormat::kLog;
  std::FILE* f = std::fopen(scratch_path().c_str(), "wb");
  if (f == nullptr) std::abort();
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  try {
    const FieldData d = read_field_data(scratch_path(), format, &vehicle());
    if (d.slip.size() != d.kappa.size()) std::abort();
    for (std::size_t j = 0; j < d.slip.size(); ++j) {
      if (!std::isfinite(d.slip[j]) || !std::isfinite(d.kappa[j])) std::abort();
    }
  } catch (const InputError&) {
  }
  std::remove(scratch_path().c_str());
  return 0;
}
