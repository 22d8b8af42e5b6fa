// Every writer of several files stages through the io::Staging it is given, and nothing
// else: before commit none of its files exists, a set destroyed without commit leaves
// no file and no directory the writer made, and a file the command registered as an
// input is refused as any of the writer's outputs, naming it. A writer that wrote a
// file or made a directory on its own (a transaction of its own, fs::create_directories)
// fails these.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "traction_source_paths.hpp"
#include "traction/calib/calibration_file.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/io/plot.hpp"
#include "traction/sim/report.hpp"
#include "traction/sim/scenario.hpp"
#include "traction/sim/simulation.hpp"

namespace {

namespace fs = std::filesystem;
namespace io = traction::io;
namespace calib = traction::calib;
namespace sim = traction::sim;

const std::string kSource = TRACTION_SOURCE_DIR;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Writer {
  std::string name;
  std::string protected_file;  // one of the files it writes into its directory
  std::function<void(const fs::path& dir, const io::Staging& to)> write;
};

const calib::CalibrationResult& calibration() {
  static const calib::CalibrationResult r = calib::calibrate(calib::read_curves_csv(kSource + "/data/soils.csv"));
  return r;
}

const calib::CurveSet& curves() {
  static const calib::CurveSet set = calib::read_curves_csv(kSource + "/data/soils.csv");
  return set;
}

const sim::Study& study() {
  static const sim::Study s = [] {
    sim::Scenario sc = sim::default_scenario();
    sc.duration = 20.0;
    return sim::run_study(sc, calib::read_calibration_file(kSource + "/generated/traction_params.hpp").calibration);
  }();
  return s;
}

std::vector<Writer> writers() {
  const io::ImageFormats svg = {io::ImageFormat::kSvg};
  return {
      {"render", "fig.svg",
       [svg](const fs::path& dir, const io::Staging& to) {
         to.directory(dir);
         io::Figure fig{"f", io::axis::kSlip, io::axis::kKappa};
         fig.series.push_back({"k", {0.0, 10.0, 20.0}, {0.0, 0.3, 0.4}, io::Style::kLines});
         io::render(fig, dir / "fig", to, svg);
       }},
      {"write_calibration_plots", "fits.csv",
       [svg](const fs::path& dir, const io::Staging& to) {
         calib::write_calibration_plots(calibration(), curves(), dir, to, svg);
       }},
      {"write_outputs", "trace.csv",
       [svg](const fs::path& dir, const io::Staging& to) {
         sim::write_outputs(study(), dir, io::Provenance{"staging_test"}, to, svg);
       }},
      {"append_reference_curve", "curves.csv",
       [](const fs::path& dir, const io::Staging& to) {
         to.directory(dir);
         std::vector<double> slip, kappa_prime;
         for (int i = 0; i < 10; ++i) {
           slip.push_back(0.02 * i);
           kappa_prime.push_back(0.3 * (1.0 - std::exp(-10.0 * slip.back())));
         }
         calib::append_reference_curve((dir / "curves.csv").string(), "new", slip, kappa_prime, to);
       }},
  };
}

class StagingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("traction-staging-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(StagingTest, AWriterMakesNothingBeforeCommitAndARollbackLeavesNoDirectory) {
  for (const Writer& w : writers()) {
    SCOPED_TRACE(w.name);
    const fs::path top = dir_ / w.name;
    {
      io::OutputSet out;
      w.write(top / "sub", io::Staging(out, "diagnostics"));
      const std::vector<fs::path> targets = out.targets();
      ASSERT_FALSE(targets.empty());
      for (const fs::path& t : targets) EXPECT_FALSE(fs::exists(t)) << t << " written before commit";
    }
    EXPECT_FALSE(fs::exists(top)) << "a directory the writer made is left after a failed run";
    // Committed, the same files are there (the writer's outputs are all in the set).
    io::OutputSet out;
    w.write(top / "sub", io::Staging(out, "diagnostics"));
    const std::vector<fs::path> targets = out.targets();
    out.commit({"diagnostics"});
    for (const fs::path& t : targets) EXPECT_TRUE(fs::is_regular_file(t)) << t;
    EXPECT_TRUE(fs::is_regular_file(top / "sub" / w.protected_file));
    fs::remove_all(top);
  }
}

TEST_F(StagingTest, AnInputOfTheCommandIsRefusedAsAnOutputOfEveryWriter) {
  for (const Writer& w : writers()) {
    SCOPED_TRACE(w.name);
    const fs::path dir = dir_ / w.name;
    fs::create_directories(dir);
    const fs::path input = dir / w.protected_file;
    std::string kept = "curve,slip,kappa_prime\n";  // a curves file append_reference_curve accepts
    for (int i = 0; i < 10; ++i) kept += "kept," + std::to_string(0.02 * i) + "," + std::to_string(0.03 * i) + "\n";
    std::ofstream(input) << kept;
    io::OutputSet out;
    out.add_input(input);
    try {
      w.write(dir, io::Staging(out));
      out.commit();
      ADD_FAILURE() << "an input was given as an output and accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(input.string() + ": is also an input of this run"), std::string::npos)
          << e.what();
    }
    EXPECT_EQ(read(input), kept);
  }
}

}  // namespace
