// A case knows what it needs, and the pose output does not hang on one sensor (issue 26, items 1-2).
//
// Expectations come from how the datasets are made, not from a run: `dvio sim` with a camera
// dropout window over the whole run writes a features stream with no rows (so a visual case has
// nothing to see), and one over the second half stops the frames at a known time; the poses after
// that time must then be spaced by 1 / output.rate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_fixture.hpp"

namespace {

using dvio::test::CliResult;
using dvio::test::slurp;
namespace fs = std::filesystem;

const std::string kConfigs = DVIO_SOURCE_DIR "/configs/";
const std::string kAkit = DVIO_SOURCE_DIR "/../shared/data/akit-snapir";

/// The stamps of a TUM file (comments left out).
std::vector<double> tumStamps(const std::string& path) {
  std::vector<double> t;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    t.push_back(std::stod(line.substr(0, line.find(' '))));
  }
  return t;
}

class CaseApplicability : public dvio::test::CliTest {
 protected:
  /// A 40 s simulated dataset (tracks, not images: fast) with the camera's dropout windows given.
  std::string simulate(const std::string& name, const std::string& camera_dropouts) {
    const std::string out = path(name);
    const CliResult r = run("sim --camera features --duration 40 --seed 3 --set 'dropouts.camera=" +
                            camera_dropouts + "' --out " + out);
    EXPECT_EQ(r.code, 0) << r.err;
    return out;
  }
};

TEST_F(CaseApplicability, AVisualCaseOnARecordingWithoutFramesIsNotRunAndSaysWhy) {
  const std::string data = simulate("noframes", "[[0, 1000]]");
  const std::string json = path("summary.json"), traj = path("case07.tum");
  const CliResult r = run("run " + kConfigs + "case07.yaml --data " + data + " --out " + traj + " --json " + json);
  // Exit 3 (docs/config.md "missing_streams"): neither a failure (1) nor a usage error (2).
  EXPECT_EQ(r.code, 3) << r.err;
  // One sentence naming the case, the plugin and the stream it lacks.
  EXPECT_NE(r.err.find("case07.yaml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("plugin 'visual_msckf'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'features'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("missing_streams: idle"), std::string::npos) << r.err;
  size_t errors = 0;
  for (size_t at = r.err.find("dvio: "); at != std::string::npos; at = r.err.find("dvio: ", at + 1)) ++errors;
  EXPECT_EQ(errors, 1u) << r.err;
  // Nothing ran, so nothing is left behind but the JSON that says why.
  EXPECT_FALSE(fs::exists(traj));
  EXPECT_FALSE(fs::exists(traj + ".partial"));
  const std::string j = slurp(json);
  EXPECT_NE(j.find("\"status\": \"n/a\""), std::string::npos) << j;
  EXPECT_NE(j.find("\"not_applicable\": \"no camera in noframes\""), std::string::npos) << j;
  EXPECT_NE(j.find("\"ok\": false"), std::string::npos) << j;

  // The case without a camera applies to the same recording and runs.
  const CliResult six = run("run " + kConfigs + "case06.yaml --data " + data + " --out " + path("case06.tum") + " -q");
  EXPECT_EQ(six.code, 0) << six.err;
}

TEST_F(CaseApplicability, MissingStreamsIdleRunsItWithPosesAtTheOutputRate) {
  // Asked for, the case runs with the visual plugin idle; with no frame ever, the poses come at
  // output.rate (10 Hz) instead of one at the start and one at the end.
  const std::string data = simulate("noframes", "[[0, 1000]]");
  const std::string traj = path("idle.tum");
  const CliResult r = run("run " + kConfigs + "case02.yaml --data " + data + " --out " + traj +
                          " --set missing_streams=idle --set output.rate=10 --no-eval");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("ok, with warnings"), std::string::npos) << r.out;
  const std::vector<double> t = tumStamps(traj);
  ASSERT_GT(t.size(), 2u);
  const double span = t.back() - t.front();
  EXPECT_GT(span, 30.0);
  // About span * 10 poses (the frame watch takes over after its 1 s threshold).
  EXPECT_GE(static_cast<double>(t.size()), 10.0 * (span - 1.5)) << t.size() << " poses over " << span << " s";

  // A misspelled value is an error naming the key.
  const CliResult bad = run("run " + kConfigs + "case02.yaml --data " + data + " --set missing_streams=idel");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("missing_streams"), std::string::npos) << bad.err;
}

TEST_F(CaseApplicability, WhenTheCameraStopsPosesGoOnAtTheOutputRateWithAWarningNamingTheTime) {
  const std::string data = simulate("halfframes", "[[20, 1000]]");
  const std::string traj = path("case02.tum");
  const CliResult r = run("run " + kConfigs + "case02.yaml --data " + data + " --out " + traj +
                          " --set output.rate=10 --no-eval");
  ASSERT_EQ(r.code, 0) << r.err;
  // The warning names the last frame's time: just before 20 s (the frames are at 15 Hz).
  const std::regex since("no camera frame since t = ([0-9.]+) s");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m, since)) << r.err;
  const double last_frame = std::stod(m[1]);
  EXPECT_NEAR(last_frame, 20.0, 0.2) << r.err;
  EXPECT_NE(r.out.find("ok, with warnings"), std::string::npos) << r.out;

  // Before 20 s: a pose per frame (15 Hz); after the watch's threshold: 10 Hz, evenly.
  const std::vector<double> t = tumStamps(traj);
  ASSERT_GT(t.size(), 100u);
  const double t0 = t.front();
  std::vector<double> after;
  for (double x : t)
    if (x - t0 > last_frame + 2.0) after.push_back(x);
  ASSERT_GT(after.size(), 100u) << "poses after the camera stopped: " << after.size();
  for (size_t i = 1; i < after.size(); ++i) EXPECT_NEAR(after[i] - after[i - 1], 0.1, 1e-6) << "at " << after[i];
  EXPECT_GT(t.back() - t0, 37.0);  // from the alignment (about 2 s) to the end
}

TEST_F(CaseApplicability, OnTheAkitSurveyTheVisualCasesAreNotApplicable) {
  if (!fs::exists(kAkit + "/seg2")) GTEST_SKIP() << "A-KIT survey not found at " << kAkit;
  for (const std::string c : {"case01", "case05", "case07", "case11"}) {
    const std::string json = path(c + ".json");
    const CliResult r = run("run " + kConfigs + c + ".yaml --data " + kAkit + "/seg2 --json " + json + " -q");
    EXPECT_EQ(r.code, 3) << c << ": " << r.err;
    EXPECT_NE(slurp(json).find("\"not_applicable\": \"no camera in seg2\""), std::string::npos) << slurp(json);
  }
}

}  // namespace
