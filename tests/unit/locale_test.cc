// Numbers are read and written the same whatever C locale a host program chooses: this
// test is such a host. It switches to a comma-decimal locale with setlocale(LC_ALL, "")
// (de_DE.UTF-8, made with localedef into a private directory when the system has none)
// and compares what the readers and writers give there with the "C" locale.

#include <gtest/gtest.h>
#include <unistd.h>

#include <clocale>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "traction_source_paths.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/number.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/sim/scenario.hpp"

namespace {

namespace fs = std::filesystem;
using namespace traction;

// Switches this process to de_DE.UTF-8 through the environment, as a host program's
// user would, and back to "C" at the end.
class CommaLocale {
 public:
  CommaLocale() {
    dir_ = fs::temp_directory_path() / ("traction-locale-" + std::to_string(::getpid()));
    ::setenv("LC_ALL", "de_DE.UTF-8", 1);
    if (std::setlocale(LC_ALL, "") == nullptr) {
      fs::create_directories(dir_);
      const std::string cmd = "localedef -i de_DE -f UTF-8 '" + (dir_ / "de_DE.UTF-8").string() + "' 2>/dev/null";
      if (std::system(cmd.c_str()) == 0) ::setenv("LOCPATH", dir_.c_str(), 1);
    }
    ok_ = std::setlocale(LC_ALL, "") != nullptr;
  }
  ~CommaLocale() {
    std::setlocale(LC_ALL, "C");
    ::unsetenv("LC_ALL");
    ::unsetenv("LOCPATH");
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  bool ok() const { return ok_; }

 private:
  fs::path dir_;
  bool ok_ = false;
};

TEST(Locale, ReadersAndWritersIgnoreACommaDecimalLocale) {
  const std::string soils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";
  const calib::CurveSet set_c = calib::read_curves_csv(soils);
  const std::string header_c = calib::generate_header(calib::calibrate(set_c));
  const std::string reference_c = calib::brixius_reference_csv({7.5, 10}, 20);
  const std::string scenario_text = R"({"base": "paper", "duration": 2.5, "time_step": 0.0005,
                                          "vehicle": {"mass": 6400.5},
                                          "soil_schedule": [{"time": 0, "soil": "I"}, {"time": 1.5, "soil": "II"}]})";
  const sim::Scenario sc_c = sim::parse_scenario(scenario_text, "s.json");

  const CommaLocale de;
  ASSERT_TRUE(de.ok()) << "no de_DE.UTF-8 locale and localedef could not make one (Debian package locales)";
  // The hazard is real in this process: the C library now reads "0.5" as 0.
  ASSERT_STREQ(std::localeconv()->decimal_point, ",");
  ASSERT_EQ(std::strtod("0.5", nullptr), 0.0);

  EXPECT_EQ(io::parse_number("0.15"), 0.15);
  EXPECT_EQ(io::parse_number("-1.5e-3"), -1.5e-3);
  EXPECT_FALSE(io::parse_number("0,15"));

  const calib::CurveSet set = calib::read_curves_csv(soils);
  ASSERT_EQ(set.curves.size(), set_c.curves.size());
  for (std::size_t i = 0; i < set.curves.size(); ++i) {
    EXPECT_EQ(set.curves[i].slip, set_c.curves[i].slip);
    EXPECT_EQ(set.curves[i].kappa_prime, set_c.curves[i].kappa_prime);
  }
  EXPECT_EQ(calib::generate_header(calib::calibrate(set)), header_c);
  EXPECT_EQ(calib::brixius_reference_csv({7.5, 10}, 20), reference_c);
  const sim::Scenario sc = sim::parse_scenario(scenario_text, "s.json");
  EXPECT_EQ(sc.duration, sc_c.duration);
  EXPECT_EQ(sc.time_step, sc_c.time_step);
  EXPECT_EQ(sim::scenario_json(sc).dump(), sim::scenario_json(sc_c).dump());
}

}  // namespace
