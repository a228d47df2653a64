// `dvio matrix` and `dvio sweep` end to end, on the built binary and the real plugins, with short
// synthetic scenarios (features mode):
//  - the matrix writes its four files and its numbers are those `dvio eval` gives for the same
//    trajectory and ground truth;
//  - a broken, a diverging, a missing and a timed-out config are failed rows, the others complete;
//  - an interrupted (killed) or pre-seeded sweep reruns only the missing runs;
//  - the emitted sbatch script passes `bash -n`, its tasks run with SLURM_ARRAY_TASK_ID reproduce the
//    local results, and so does a real single-node Slurm when one can be started here.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "cli_test_fixture.hpp"
#include "dvio/runtime/trajectory_io.hpp"

namespace fs = std::filesystem;

namespace {

using dvio::test::kDvio;
using dvio::test::slurp;
using Result = dvio::test::CliResult;

/// RFC 4180 split of one line (the matrix quotes messages holding commas).
std::vector<std::string> csvSplit(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool q = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (q && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
      cur += '"';
      ++i;
    } else if (c == '"') {
      q = !q;
    } else if (c == ',' && !q) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

/// A CSV file as rows of column -> value.
std::vector<std::map<std::string, std::string>> readCsv(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(f, line)) {
    const auto cells = csvSplit(line);
    if (header.empty()) {
      header = cells;
      continue;
    }
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

/// The configs the project ships (configs/caseNN.yaml), however many exist yet.
std::vector<std::string> projectCases() {
  std::vector<std::string> out;
  const fs::path dir = fs::path(DVIO_SOURCE_DIR) / "configs";
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (std::regex_match(e.path().filename().string(), std::regex(R"(case\d\d\.yaml)")))
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Fixture cases: dead reckoning (the paper's case 6: DVL + IMU + pressure) and the same with the
// visual MSCKF.  They use only plugins that exist today.
const char* kDeadReckoning = "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n";
const char* kVisual = "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {}, visual_msckf: {} }\n";

class MatrixCli : public dvio::test::CliTest {};

/// The sweep every sweep test uses: 2 x 2 grid (one axis toggles a plugin) on one seed = 4 runs.
const std::string kGrid =
    "--grid 'plugins.dvl_velocity.sigma=[0.05,0.05,0.05],[0.2,0.2,0.2]' --grid 'plugins.pressure=~,{}' --seeds 1 "
    "--duration 25 "
    "--camera features";

/// The columns of results.csv that must agree between two executions of the same runs.
std::vector<std::string> resultKey(const std::map<std::string, std::string>& row) {
  return {row.at("task"),     row.at("key"),      row.at("seed"),       row.at("status"),
          row.at("rmse_x_m"), row.at("rmse_y_m"), row.at("xy_paper_m"), row.at("rmse_planar_m")};
}

void expectSameResults(const fs::path& a, const fs::path& b) {
  const auto ra = readCsv(a), rb = readCsv(b);
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    EXPECT_EQ(resultKey(ra[i]), resultKey(rb[i])) << "row " << i;
    EXPECT_EQ(ra[i].at("status"), "ok") << ra[i].at("message");
    EXPECT_FALSE(ra[i].at("xy_paper_m").empty());
  }
}

std::size_t countStatusFiles(const fs::path& sweep) {
  std::size_t n = 0;
  if (!fs::is_directory(sweep / "runs")) return 0;
  for (const auto& e : fs::directory_iterator(sweep / "runs")) n += fs::exists(e.path() / "status") ? 1 : 0;
  return n;
}

}  // namespace

TEST_F(MatrixCli, WritesAllFourFilesAndItsNumbersEqualDvioEval) {
  std::vector<std::string> configs = {write("dr.yaml", kDeadReckoning), write("vis.yaml", kVisual)};
  for (const auto& c : projectCases()) configs.push_back(c);
  std::string args;
  for (const auto& c : configs) args += " " + c;
  const Result r =
      run("matrix" + args + " --seeds 1-2 --duration 40 --camera features --jobs 2 --timeout 240 --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  for (const char* f : {"table.md", "table.csv", "trajectories.png", "errors.png"})
    EXPECT_TRUE(fs::is_regular_file(dir_ / "m" / f)) << f;
  for (const char* f : {"trajectories.png", "errors.png"}) {
    const cv::Mat img = cv::imread(path("m/") + f);
    ASSERT_FALSE(img.empty()) << f;
    EXPECT_EQ(img.cols, 1200) << f;
  }
  // The Table II part is printed on stdout too, and the RPE table beside it (in table.md too).
  EXPECT_NE(r.out.find("| RMSE(X) |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| translational drift (%), KITTI segments |"), std::string::npos) << r.out;
  EXPECT_NE(slurp(dir_ / "m" / "table.md").find("## Relative pose error"), std::string::npos);

  const auto rows = readCsv(dir_ / "m" / "table.csv");
  ASSERT_EQ(rows.size(), configs.size() * 2);
  int evaluated = 0;
  for (const auto& row : rows) {
    if (row.at("status") != "ok") {
      EXPECT_EQ(row.at("message").rfind("failed", 0), 0u) << row.at("message");
      continue;
    }
    // The same trajectory and ground truth through `dvio eval` give the same figures.
    const Result e = run("eval --gt " + row.at("groundtruth") + " --est " + row.at("trajectory") +
                         " --align se3 --align-window 90 --json -");
    ASSERT_EQ(e.code, 0) << e.err;
    const YAML::Node j = YAML::Load(e.out);
    for (const char* k : {"rmse_x_m", "rmse_y_m", "xy_paper_m", "rmse_planar_m", "rmse_3d_m", "path_length_m"}) {
      const double a = std::stod(row.at(k)), b = j[k].as<double>();
      EXPECT_NEAR(a, b, 1e-8 * std::max(1.0, std::abs(b))) << row.at("case") << " " << row.at("dataset") << " " << k;
    }
    EXPECT_EQ(std::stoul(row.at("poses")), j["poses"]["associated"].as<unsigned long>());
    // The run's evaluation is kept beside it: `dvio eval --compare` gives the same figures and
    // the RPE / segment drift of `dvio eval --rpe` (issue 15).
    const std::string saved = (fs::path(row.at("trajectory")).parent_path() / "eval").string();
    const Result c = run("eval --compare " + saved + " --json -");
    ASSERT_EQ(c.code, 0) << c.err;
    const YAML::Node cj = YAML::Load(c.out);
    const Result fresh = run("eval --gt " + row.at("groundtruth") + " --est " + row.at("trajectory") +
                             " --align se3 --align-window 90 --rpe --json -");
    ASSERT_EQ(fresh.code, 0) << fresh.err;
    const YAML::Node fj = YAML::Load(fresh.out);
    for (const char* k : {"rmse_x_m", "rmse_y_m", "xy_paper_m", "rmse_planar_m", "rmse_3d_m", "path_length_m"})
      EXPECT_NEAR(cj[k].as<double>(), j[k].as<double>(), 1e-8 * std::max(1.0, std::abs(j[k].as<double>()))) << k;
    const double kitti = fj["rpe"]["kitti_translation_percent"].IsNull()
                             ? -1.0
                             : fj["rpe"]["kitti_translation_percent"].as<double>();
    const double kept =
        cj["rpe"]["kitti_translation_percent"].IsNull() ? -1.0 : cj["rpe"]["kitti_translation_percent"].as<double>();
    EXPECT_NEAR(kept, kitti, 1e-8 * std::max(1.0, std::abs(kitti)));
    EXPECT_EQ(cj["rpe"]["pairs"].as<unsigned long>(), fj["rpe"]["pairs"].as<unsigned long>());
    ++evaluated;
  }
  EXPECT_GE(evaluated, 4);  // both fixture cases on both seeds at least

  // Table II's dead-reckoning column is the mean ± sample std of its two seeds' XY (paper) RMSE.
  std::vector<double> xy;
  for (const auto& row : rows)
    if (row.at("case") == "dr") xy.push_back(std::stod(row.at("xy_paper_m")));
  ASSERT_EQ(xy.size(), 2u);
  const double mean = 0.5 * (xy[0] + xy[1]), sd = std::abs(xy[0] - xy[1]) / std::sqrt(2.0);
  char want[64];
  std::snprintf(want, sizeof(want), "%.3f ± %.3f", mean, sd);
  const std::string md = slurp(dir_ / "m" / "table.md");
  std::stringstream ss(md);
  std::string line, header;
  int dr_col = -1;
  bool checked = false;
  while (std::getline(ss, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, '|')) cells.push_back(cell);
    if (line.rfind("| ATE (m) |", 0) == 0)
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == " dr ") dr_col = static_cast<int>(i);
    if (line.rfind("| RMSE(X-Y)", 0) == 0 && dr_col > 0) {
      EXPECT_EQ(cells.at(dr_col), std::string(" ") + want + " ") << line;
      checked = true;
      break;
    }
  }
  EXPECT_TRUE(checked) << md;
}

TEST_F(MatrixCli, FailedCasesAreRowsAndTheOthersComplete) {
  const std::string dr = write("dr.yaml", kDeadReckoning);
  const std::string broken =
      write("broken.yaml", "init: { type: dvl_imu_init }\nplugins:\n  dvl_velocity:\n    sigmaa: [1, 1, 1]\n");
  // A divergence guard far below the vehicle's speed: the filter itself reports when it failed.
  const std::string diverge = write(
      "diverge.yaml", "init: { type: dvl_imu_init }\nfilter: { max_velocity: 0.05 }\nplugins: { dvl_velocity: {} }\n");
  const std::string missing = path("missing.yaml");
  const Result r = run("matrix " + dr + " " + broken + " " + diverge + " " + missing +
                       " --seeds 1 --duration 30 --camera features --jobs 2 --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  std::map<std::string, std::map<std::string, std::string>> by_case;
  for (const auto& row : readCsv(dir_ / "m" / "table.csv")) by_case[row.at("case")] = row;
  ASSERT_EQ(by_case.size(), 4u);
  EXPECT_EQ(by_case["dr"]["status"], "ok");
  EXPECT_FALSE(by_case["dr"]["xy_paper_m"].empty());

  EXPECT_EQ(by_case["broken"]["status"], "failed");
  EXPECT_NE(by_case["broken"]["message"].find("broken.yaml:4: unknown key 'plugins.dvl_velocity.sigmaa'"),
            std::string::npos)
      << by_case["broken"]["message"];
  EXPECT_TRUE(by_case["broken"]["xy_paper_m"].empty());

  const std::string& dm = by_case["diverge"]["message"];
  EXPECT_TRUE(std::regex_search(dm, std::regex(R"(^failed at t = \d+\.\d\d s: diverged)"))) << dm;
  EXPECT_GT(std::stod(by_case["diverge"]["fail_time_s"]), 0.0);
  EXPECT_NE(by_case["missing"]["message"].find("config file not found"), std::string::npos)
      << by_case["missing"]["message"];

  // table.md: Table II says "failed" for those columns; the run list has the reasons.
  const std::string md = slurp(dir_ / "m" / "table.md");
  EXPECT_NE(md.find("| diverge | seed 1 | failed at t = "), std::string::npos) << md;
  EXPECT_NE(md.find("| broken | seed 1 | failed: "), std::string::npos) << md;
  EXPECT_NE(md.find("| runs ok | 1/1 | 0/1 | 0/1 | 0/1 |"), std::string::npos) << md;

  // A run over its time limit is killed and is a failed row too.
  const Result t = run("matrix " + write("vis.yaml", kVisual) + " " + dr +
                       " --seeds 1 --camera features --timeout 0.5 --out " + path("t"));
  ASSERT_EQ(t.code, 0) << t.out << t.err;
  for (const auto& row : readCsv(dir_ / "t" / "table.csv"))
    EXPECT_EQ(row.at("message"), "failed: timed out after 0.5 s (killed)") << row.at("case");
}

TEST_F(MatrixCli, EveryCaseFailingOnTheFirstDatasetIsDrawnWithTheGroundTruth) {
  // Two cases whose divergence guard is below the vehicle's speed: both fail within 40 s, on
  // both seeds, after having written some poses.
  const std::string early = write("early.yaml",
                                  "init: { type: dvl_imu_init }\nfilter: { max_velocity: 0.05 }\nplugins: { dvl_velocity: {}, "
                                  "pressure: {} }\n");
  const std::string late = write("late.yaml",
                                 "init: { type: dvl_imu_init }\nfilter: { max_velocity: 0.1 }\nplugins: { dvl_velocity: {}, "
                                 "pressure: {} }\n");
  const Result r =
      run("matrix " + early + " " + late + " --seeds 1-2 --duration 40 --camera features --jobs 2 --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  std::map<std::string, std::map<std::string, std::string>> seed1;
  for (const auto& row : readCsv(dir_ / "m" / "table.csv"))
    if (row.at("dataset") == "seed 1") seed1[row.at("case")] = row;
  ASSERT_EQ(seed1.size(), 2u);
  for (const auto& [c, row] : seed1) ASSERT_EQ(row.at("status"), "failed") << c << ": " << row.at("message");

  // What trajectories.png draws, from its data: the ground truth of seed 1 end to end, and each
  // failed run up to its last pose, marked, its failure time in the legend.
  const auto gt = dvio::readTum(seed1["early"].at("groundtruth"));
  ASSERT_FALSE(gt.empty());
  const auto top = readCsv(dir_ / "m" / "trajectories.csv");
  std::map<std::string, std::vector<std::map<std::string, std::string>>> series;
  for (const auto& row : top) series[row.at("label")].push_back(row);
  ASSERT_TRUE(series.count("ground truth")) << "no ground truth drawn";
  const auto& g = series["ground truth"];
  EXPECT_EQ(g.front().at("kind"), "ground truth");
  EXPECT_NEAR(std::stod(g.front().at("x_m")), gt.front().p.x(), 1e-6);
  EXPECT_NEAR(std::stod(g.back().at("y_m")), gt.back().p.y(), 1e-6);
  for (const char* c : {"early", "late"}) {
    char label[96];
    std::snprintf(label, sizeof label, "%s: failed at t = %.2f s", c, std::stod(seed1[c].at("fail_time_s")));
    ASSERT_TRUE(series.count(label)) << label << " not drawn; " << slurp(dir_ / "m" / "trajectories.csv").substr(0, 300);
    const auto& s = series[label];
    EXPECT_EQ(s.back().at("kind"), "failed");
    EXPECT_EQ(s.back().at("failure"), "1");
    std::size_t marks = 0;
    for (const auto& row : s) marks += row.at("failure") == "1";
    EXPECT_EQ(marks, 1u);
    // The last drawn point is the run's last pose, aligned as `dvio eval` aligns it.
    const std::string traj = seed1[c].at("trajectory");
    const auto poses = dvio::readTum(traj);
    EXPECT_EQ(s.size(), poses.size()) << c;
    ASSERT_EQ(run("eval --gt " + seed1[c].at("groundtruth") + " --est " + traj + " --save " + path(c)).code, 0);
    const auto saved = readCsv(path(c) + "/poses.csv");
    EXPECT_NEAR(std::stod(s.back().at("x_m")), std::stod(saved.back().at("est_x")), 1e-6) << c;
    EXPECT_NEAR(std::stod(s.back().at("y_m")), std::stod(saved.back().at("est_y")), 1e-6) << c;
  }
  // errors.png: the same runs, time counted from the ground truth's first pose.
  const auto err = readCsv(dir_ / "m" / "errors.csv");
  std::size_t failed_points = 0;
  for (const auto& row : err) failed_points += row.at("kind") == "failed";
  EXPECT_GT(failed_points, 20u);
  // Drawn pixels: the ground truth's grey and both runs' colours fill more than a legend sample.
  const cv::Mat img = cv::imread(path("m/trajectories.png"));
  ASSERT_FALSE(img.empty());
  auto pixels = [&img](const cv::Scalar& c) {
    cv::Mat mask;
    cv::inRange(img, c - cv::Scalar(12, 12, 12), c + cv::Scalar(12, 12, 12), mask);
    return cv::countNonZero(mask);
  };
  EXPECT_GT(pixels(cv::Scalar(40, 40, 40)), 1500);    // eval::kGtColor
  // (A legend sample is about 100 pixels; the early run's 4 s of track some 350.)
  EXPECT_GT(pixels(cv::Scalar(180, 119, 31)), 200);  // eval::seriesColor(0)
  EXPECT_GT(pixels(cv::Scalar(14, 127, 255)), 200);  // eval::seriesColor(1)
  // Every dataset's figures, and one named dataset's alone.
  for (const char* d : {"seed1", "seed2"})
    for (const char* f : {"trajectories.png", "errors.png", "trajectories.csv", "errors.csv"})
      EXPECT_TRUE(fs::is_regular_file(dir_ / "m" / "plots" / d / f)) << d << "/" << f;
  const Result named = run("matrix " + early + " --seeds 1-2 --duration 40 --camera features --plot-dataset 'seed 2' "
                           "--out " + path("n"));
  ASSERT_EQ(named.code, 0) << named.err;
  EXPECT_FALSE(fs::exists(dir_ / "n" / "plots"));
  EXPECT_NE(slurp(dir_ / "n" / "trajectories.csv").find("early: failed"), std::string::npos);
  const Result bad = run("matrix " + early + " --seeds 1 --duration 40 --plot-dataset seg9 --out " + path("b"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--plot-dataset seg9: no such dataset in this matrix (it has: seed 1)"), std::string::npos)
      << bad.err;
}

TEST_F(MatrixCli, TheAssociationOptionsReachEveryRun) {
  const std::string dr = write("dr.yaml", kDeadReckoning);
  const Result m = run("matrix " + dr + " --seeds 1 --duration 30 --camera features --t_max_diff 0.005 "
                       "--max-interpolation-gap 0 --out " + path("m"));
  ASSERT_EQ(m.code, 0) << m.err;
  const auto rows = readCsv(dir_ / "m" / "table.csv");
  ASSERT_EQ(rows.size(), 1u);
  const fs::path run_dir = fs::path(rows[0].at("trajectory")).parent_path();
  // The run's own evaluation (dvio run) and the matrix's (saved in eval/) used them.
  for (const fs::path& f : {run_dir / "run.json", run_dir / "eval" / "summary.json"}) {
    const YAML::Node j = YAML::LoadFile(f.string());
    const YAML::Node a = j["ate"];
    ASSERT_TRUE(a && a.IsMap()) << f;
    EXPECT_DOUBLE_EQ(a["max_dt_s"].as<double>(), 0.005) << f;
    EXPECT_DOUBLE_EQ(a["max_interpolation_gap"].as<double>(), 0.0) << f;
  }
  const Result s = run("sweep --base " + dr + " --seeds 1 --duration 30 --camera features --t-max-diff 0.005 --out " +
                       path("s"));
  ASSERT_EQ(s.code, 0) << s.err;
  const auto sr = readCsv(dir_ / "s" / "results.csv");
  ASSERT_EQ(sr.size(), 1u);
  EXPECT_DOUBLE_EQ(YAML::LoadFile(path("s/runs/" + sr[0].at("key") + "/run.json"))["ate"]["max_dt_s"].as<double>(),
                   0.005);
  EXPECT_EQ(run("run " + dr + " --max-interpolation-gap -1 --no-eval").code, 2);
}

TEST_F(MatrixCli, CaseSixOnTheOneHertzReferenceOfSeg1IsScoredAtNearlyEveryPose) {
  // ../shared/data beside the source tree, as the other real-data tests; DVIO_SHARED_DATA names
  // it for a tree elsewhere (a git worktree).
  const char* shared = std::getenv("DVIO_SHARED_DATA");
  const fs::path seg1 = (shared ? fs::path(shared) : fs::path(DVIO_SOURCE_DIR) / ".." / "shared" / "data") /
                        "akit-snapir" / "seg1";
  if (!fs::is_regular_file(seg1 / "imu.csv")) GTEST_SKIP() << "A-KIT survey not found at " << seg1;
  const Result r = run("matrix " + std::string(DVIO_SOURCE_DIR) + "/configs/case06.yaml --data " + seg1.string() +
                       " --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto rows = readCsv(dir_ / "m" / "table.csv");
  ASSERT_EQ(rows.size(), 1u);
  ASSERT_EQ(rows[0].at("status"), "ok") << rows[0].at("message");
  // The reference poses inside the estimate's span, counted here from the two files.
  const auto gt = dvio::readTum(rows[0].at("groundtruth"));
  const auto est = dvio::readTum(rows[0].at("trajectory"));
  ASSERT_GT(est.size(), 100u);
  std::size_t inside = 0;
  for (const auto& p : gt) inside += p.t >= est.front().t && p.t <= est.back().t;
  ASSERT_GT(inside, 300u);  // a 1 Hz reference over some 380 s
  const std::size_t scored = std::stoul(rows[0].at("poses"));
  EXPECT_GE(scored, static_cast<std::size_t>(std::ceil(0.95 * inside))) << scored << " of " << inside;
  EXPECT_LE(scored, inside);
}

TEST_F(MatrixCli, MatrixUsageErrors) {
  const std::string dr = write("dr.yaml", kDeadReckoning);
  EXPECT_EQ(run("matrix " + dr).code, 2);  // --out is required
  Result r = run("matrix " + dr + " " + write("other/dr.yaml", kDeadReckoning) + " --out " + path("m"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("two configs are named 'dr'"), std::string::npos) << r.err;
  r = run("matrix " + dr + " --seeds 3-1 --out " + path("m"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--seeds '3-1'"), std::string::npos) << r.err;
  EXPECT_EQ(run("matrix " + dr + " --seeds 1 --data " + path("x") + " --out " + path("m")).code, 2);
}

TEST_F(MatrixCli, DataTakesARecordingFileAndNamesAMissingOne) {
  // --data follows the sources' one rule (uriScheme, openSource): an existing file is a recording
  // (a bag here), a scheme a URI, and anything else is named as missing; before, matrix and sweep
  // took only folders and refused every bag.
  const std::string dr = write("dr.yaml", kDeadReckoning);
  ASSERT_EQ(run("sim --duration 40 --camera none --seed 2 -q --out " + path("ds")).code, 0);
  ASSERT_EQ(run("convert " + path("ds") + " --to bag --out " + path("rec.bag")).code, 0);
  Result r = run("matrix " + dr + " --data " + path("rec.bag") + " --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = readCsv(dir_ / "m" / "table.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].at("dataset"), "rec.bag");
  EXPECT_EQ(rows[0].at("status"), "ok") << rows[0].at("message");
  for (const char* cmd : {"matrix ", "sweep --base "}) {
    r = run(std::string(cmd) + dr + " --data " + path("nosuch.bag") + " --out " + path("n"));
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_NE(r.err.find("--data " + path("nosuch.bag") + ": no such file or directory"), std::string::npos) << r.err;
  }
}

TEST_F(MatrixCli, SweepCountsWarningsApartBroadcastsAScalarSigmaAndKeepsEarlierResults) {
  const std::string base = write("dr.yaml", kDeadReckoning);
  // A scalar for the per-axis DVL sigma: 0.02 m/s is too small for this DVL (most updates are
  // rejected: "ok, with warnings"), 0.05 m/s runs clean.
  const std::string grid = " --grid plugins.dvl_velocity.sigma=0.02,0.05 --seeds 1 --duration 60 --camera features";
  const Result r = run("sweep --base " + base + grid + " --jobs 2 --out " + path("s"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto rows = readCsv(dir_ / "s" / "results.csv");
  ASSERT_EQ(rows.size(), 2u);
  std::size_t ok = 0, warned = 0;
  for (const auto& row : rows) {
    // The status follows the run's own health warnings.
    const YAML::Node j = YAML::LoadFile(path("s/runs/" + row.at("key") + "/run.json"));
    ASSERT_TRUE(j["ok"].as<bool>()) << row.at("message");
    EXPECT_EQ(row.at("status"), j["warnings"].size() > 0 ? "ok, with warnings" : "ok") << row.at("message");
    ok += row.at("status") == "ok";
    warned += row.at("status") == "ok, with warnings";
    // The scalar was broadcast in the run's config, and the value prints as given.
    const YAML::Node cfg = YAML::LoadFile(path("s/runs/" + row.at("key") + "/config.yaml"));
    const YAML::Node sigma = cfg["plugins"]["dvl_velocity"]["sigma"];
    ASSERT_TRUE(sigma.IsSequence());
    EXPECT_EQ(sigma[0].as<double>(), std::stod(row.at("plugins.dvl_velocity.sigma")));
    EXPECT_FALSE(row.at("rmse_3d_m").empty());
    EXPECT_FALSE(row.at("drift_percent").empty());
    EXPECT_FALSE(row.at("nees_position").empty());
  }
  EXPECT_EQ(ok, 1u);
  EXPECT_EQ(warned, 1u);
  const std::string md = slurp(dir_ / "s" / "summary.md");
  EXPECT_NE(md.find("| plugins.dvl_velocity.sigma | ok | ok, with warnings | failed | n/a | "), std::string::npos) << md;
  EXPECT_NE(md.find("| RMSE 3D (m) | final drift (%) | NEES position |"), std::string::npos) << md;
  EXPECT_NE(md.find("\n| 0.02 | 0 | 1 | 0 | 0 | "), std::string::npos) << md;
  EXPECT_NE(md.find("\n| 0.05 | 1 | 0 | 0 | 0 | "), std::string::npos) << md;
  EXPECT_NE(r.out.find("2 runs: 1 ok, 1 ok with warnings, 0 failed, 0 not applicable, 0 not finished"),
            std::string::npos)
      << r.out;

  // A rerun with a smaller grid keeps the earlier result; --fresh starts over.
  const Result again = run("sweep --base " + base + " --grid plugins.dvl_velocity.sigma=0.05 --seeds 1 --duration 60 "
                           "--camera features --out " + path("s"));
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("1 finished run(s) of an earlier grid"), std::string::npos) << again.out;
  EXPECT_EQ(readCsv(dir_ / "s" / "results.csv").size(), 2u);
  const Result fresh = run("sweep --base " + base + " --grid plugins.dvl_velocity.sigma=0.05 --seeds 1 --duration 60 "
                           "--camera features --fresh --out " + path("s"));
  ASSERT_EQ(fresh.code, 0) << fresh.err;
  EXPECT_EQ(readCsv(dir_ / "s" / "results.csv").size(), 1u);
  EXPECT_EQ(countStatusFiles(dir_ / "s"), 1u);
}

TEST_F(MatrixCli, PreseededSweepRunsOnlyTheMissingRuns) {
  const std::string base = write("dr.yaml", kDeadReckoning);
  const Result a = run("sweep --base " + base + " " + kGrid + " --jobs 2 --out " + path("a"));
  ASSERT_EQ(a.code, 0) << a.out << a.err;
  const auto ref = readCsv(dir_ / "a" / "results.csv");
  ASSERT_EQ(ref.size(), 4u);

  // Seed folder b with the finished runs of tasks 0 and 3 (as if copied from another machine).
  for (int t : {0, 3}) {
    const std::string key = ref[t].at("key");
    fs::create_directories(dir_ / "b" / "runs");
    fs::copy(dir_ / "a" / "runs" / key, dir_ / "b" / "runs" / key, fs::copy_options::recursive);
  }
  const std::string seeded_json = slurp(dir_ / "b" / "runs" / ref[0].at("key") / "run.json");
  const auto seeded_time = fs::last_write_time(dir_ / "b" / "runs" / ref[0].at("key") / "run.json");
  const Result b = run("sweep --base " + base + " " + kGrid + " --jobs 2 --out " + path("b"));
  ASSERT_EQ(b.code, 0) << b.out << b.err;
  EXPECT_NE(b.out.find("2 of 4 runs already finished (0 failed); running the other 2"), std::string::npos) << b.out;
  EXPECT_EQ(slurp(dir_ / "b" / "runs" / ref[0].at("key") / "run.json"), seeded_json);
  EXPECT_EQ(fs::last_write_time(dir_ / "b" / "runs" / ref[0].at("key") / "run.json"), seeded_time);
  EXPECT_EQ(countStatusFiles(dir_ / "b"), 4u);
  expectSameResults(dir_ / "a" / "results.csv", dir_ / "b" / "results.csv");

  // A third run has nothing left to do.
  const Result c = run("sweep --base " + base + " " + kGrid + " --out " + path("b"));
  EXPECT_NE(c.out.find("4 of 4 runs already finished (0 failed); running the other 0"), std::string::npos) << c.out;
}

TEST_F(MatrixCli, KilledSweepResumesWithTheMissingRuns) {
  const std::string base = write("dr.yaml", kDeadReckoning);
  // One run at a time, killed (SIGKILL, no chance to tidy up) as soon as the first run is done.
  const std::string cmd = "exec " + kDvio + " sweep --base " + base + " " + kGrid + " --jobs 1 --out " + path("k") +
                          " >" + path("k.out") + " 2>&1 </dev/null";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (countStatusFiles(dir_ / "k") == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st)) << "the sweep ended before it could be interrupted: " << slurp(path("k.out"));
  // The run that was in flight died with its parent (PR_SET_PDEATHSIG): it never leaves a status.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::size_t done = countStatusFiles(dir_ / "k");
  ASSERT_GE(done, 1u);
  ASSERT_LT(done, 4u);
  EXPECT_FALSE(fs::exists(dir_ / "k" / "results.csv"));

  const Result r = run("sweep --base " + base + " " + kGrid + " --jobs 2 --out " + path("k"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find(std::to_string(done) + " of 4 runs already finished (0 failed); running the other " +
                       std::to_string(4 - done)),
            std::string::npos)
      << r.out;
  EXPECT_EQ(countStatusFiles(dir_ / "k"), 4u);
  // The same runs from scratch give the same table.
  ASSERT_EQ(run("sweep --base " + base + " " + kGrid + " --jobs 2 --out " + path("ref")).code, 0);
  expectSameResults(dir_ / "ref" / "results.csv", dir_ / "k" / "results.csv");
}

TEST_F(MatrixCli, EmittedSlurmArrayReproducesTheLocalResults) {
  const std::string base = write("dr.yaml", kDeadReckoning);
  ASSERT_EQ(run("sweep --base " + base + " " + kGrid + " --jobs 2 --out " + path("local")).code, 0);

  const Result e =
      run("sweep --base " + base + " " + kGrid + " --emit slurm --sbatch=--time=00:10:00 --out " + path("slurm"));
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const std::string script = path("slurm/sweep.sbatch");
  const std::string text = slurp(script);
  EXPECT_NE(text.find("#SBATCH --array=0-3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("#SBATCH --time=00:10:00\n"), std::string::npos) << text;
  EXPECT_TRUE(fs::is_regular_file(path("slurm/manifest.tsv")));
  EXPECT_EQ(countStatusFiles(dir_ / "slurm"), 0u);  // emitting runs nothing
  std::size_t configs = 0;
  for (const auto& d : fs::directory_iterator(dir_ / "slurm" / "runs")) configs += fs::exists(d.path() / "config.yaml");
  EXPECT_EQ(configs, 4u);
  EXPECT_EQ(std::system(("bash -n " + script).c_str()), 0);

  for (int t = 0; t < 4; ++t) {
    const std::string cmd = "SLURM_ARRAY_TASK_ID=" + std::to_string(t) + " bash " + script + " >/dev/null 2>&1";
    const int st = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "task " << t;
  }
  EXPECT_NE(WEXITSTATUS(std::system(("SLURM_ARRAY_TASK_ID=9 bash " + script + " 2>/dev/null").c_str())), 0);
  const Result c = run("sweep --collect " + path("slurm"));
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("4 runs: 4 ok, 0 ok with warnings, 0 failed, 0 not applicable, 0 not finished"),
            std::string::npos)
      << c.out;
  expectSameResults(dir_ / "local" / "results.csv", dir_ / "slurm" / "results.csv");

  // A finished task is not run twice; re-emitting after losing one run asks only for that one.
  const std::string key2 = readCsv(dir_ / "slurm" / "results.csv")[2].at("key");
  fs::remove(dir_ / "slurm" / "runs" / key2 / "status");
  ASSERT_EQ(run("sweep --base " + base + " " + kGrid + " --emit slurm --out " + path("slurm")).code, 0);
  EXPECT_NE(slurp(script).find("#SBATCH --array=2\n"), std::string::npos) << slurp(script);
  EXPECT_NE(run("sweep --collect " + path("slurm")).out.find("3 ok, 0 ok with warnings, 0 failed, 0 not applicable, 1 "
                                                             "not finished"),
            std::string::npos);
}

TEST_F(MatrixCli, SweepRejectsBadGridsBeforeRunning) {
  const std::string base = write("dr.yaml", kDeadReckoning);
  Result r = run("sweep --base " + base + " --grid plugins.dvl_velocity.sigmaa=1,2 --seeds 1 --out " + path("s"));
  EXPECT_EQ(r.code, 2);  // a --grid value is the command line's, as a --set one (issue 24)
  EXPECT_NE(r.err.find("--grid plugins.dvl_velocity.sigmaa: unknown key 'plugins.dvl_velocity.sigmaa' (did you mean "
                       "'sigma'?)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(countStatusFiles(dir_ / "s"), 0u);
  r = run("sweep --base " + base + " --grid nonsense --out " + path("s"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--grid 'nonsense'"), std::string::npos) << r.err;
  EXPECT_EQ(run("sweep --grid a=1 --out " + path("s")).code, 2);  // no --base
  r = run("sweep --collect " + path("nothing"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("manifest.tsv: no sweep manifest here"), std::string::npos) << r.err;
}

// ------------------------------------------------------------------ a real single-node Slurm
namespace {

bool executable(const std::string& p) { return ::access(p.c_str(), X_OK) == 0; }

/// slurmctld + slurmd + munged on this host, in a private folder with private ports; stopped (by
/// the pids they wrote) when the test ends.
class LocalSlurm {
 public:
  explicit LocalSlurm(const fs::path& dir) : dir_(dir) {}
  ~LocalSlurm() { stop(); }

  /// "" when the cluster is up, else why not.
  std::string start() {
    for (const char* p :
         {"/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/sbin/munged", "/usr/bin/sbatch", "/usr/bin/sinfo"})
      if (!executable(p)) return std::string(p) + " is not installed (Debian: apt-get install slurm-wlm munge)";
    if (::geteuid() != 0) return "slurmd must run as root here";
    char host[256] = {};
    ::gethostname(host, sizeof(host) - 1);
    std::string h = host;
    h = h.substr(0, h.find('.'));
    fs::create_directories(dir_ / "state");
    fs::create_directories(dir_ / "spool");
    {
      std::ofstream key(dir_ / "munge.key", std::ios::binary);
      std::ifstream rnd("/dev/urandom", std::ios::binary);
      char buf[1024];
      rnd.read(buf, sizeof(buf));
      key.write(buf, sizeof(buf));
    }
    ::chmod((dir_ / "munge.key").c_str(), 0600);
    const std::string d = dir_.string();
    if (!sh("/usr/sbin/munged -f --socket=" + d + "/munge.sock --key-file=" + d + "/munge.key --log-file=" + d +
            "/munged.log --pid-file=" + d + "/munged.pid --seed-file=" + d + "/munged.seed"))
      return "munged did not start: " + slurp(dir_ / "munged.log");
    const int port = 20000 + static_cast<int>(::getpid() % 20000);
    std::ofstream(dir_ / "slurm.conf")
        << "ClusterName=dviotest\nSlurmctldHost=" << h << "(127.0.0.1)\nSlurmctldPort=" << port
        << "\nSlurmdPort=" << port + 1 << "\nAuthType=auth/munge\nAuthInfo=socket=" << d
        << "/munge.sock\nCredType=cred/munge\nSlurmUser=root\nSlurmdUser=root\nStateSaveLocation=" << d
        << "/state\nSlurmdSpoolDir=" << d << "/spool\nSlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d
        << "/slurmd.pid\nSlurmctldLogFile=" << d << "/slurmctld.log\nSlurmdLogFile=" << d
        << "/slurmd.log\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
           "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\nMpiDefault=none\n"
           "ReturnToService=2\nSchedulerType=sched/builtin\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n"
           "NodeName="
        << h << " NodeAddr=127.0.0.1 CPUs=" << std::max(1u, std::thread::hardware_concurrency())
        << " State=UNKNOWN\nPartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n";
    env_ = "SLURM_CONF=" + d + "/slurm.conf";
    if (!sh(env_ + " /usr/sbin/slurmctld -f " + d + "/slurm.conf"))
      return "slurmctld did not start: " + slurp(dir_ / "slurmctld.log");
    if (!sh(env_ + " /usr/sbin/slurmd -f " + d + "/slurm.conf -N " + h))
      return "slurmd did not start: " + slurp(dir_ / "slurmd.log");
    for (int i = 0; i < 60; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const std::string state = capture(env_ + " /usr/bin/sinfo -h -o %T 2>/dev/null");
      if (state.find("idle") != std::string::npos) return "";
    }
    return "the node did not come up within 30 s: " + slurp(dir_ / "slurmd.log");
  }

  void stop() {
    for (const char* f : {"slurmd.pid", "slurmctld.pid", "munged.pid"}) {
      std::ifstream in(dir_ / f);
      long pid = 0;
      if (in >> pid && pid > 1) ::kill(static_cast<pid_t>(pid), SIGTERM);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }

  const std::string& env() const { return env_; }

  static bool sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }
  static std::string capture(const std::string& cmd) {
    std::string out;
    if (FILE* p = ::popen(cmd.c_str(), "r")) {
      char buf[512];
      std::size_t n;
      while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
      ::pclose(p);
    }
    return out;
  }

 private:
  fs::path dir_;
  std::string env_;
};

}  // namespace

TEST_F(MatrixCli, RealSingleNodeSlurmRunsTheArray) {
  LocalSlurm slurm(dir_ / "cluster");
  const std::string why = slurm.start();
  if (!why.empty()) GTEST_SKIP() << "no local Slurm cluster: " << why;

  const std::string base = write("dr.yaml", kDeadReckoning);
  ASSERT_EQ(run("sweep --base " + base + " " + kGrid + " --jobs 2 --out " + path("local")).code, 0);
  ASSERT_EQ(run("sweep --base " + base + " " + kGrid + " --emit slurm --out " + path("slurm")).code, 0);
  const std::string out = LocalSlurm::capture("cd " + path("") + " && timeout 300 env " + slurm.env() +
                                              " /usr/bin/sbatch --wait " + path("slurm/sweep.sbatch") + " 2>&1");
  EXPECT_NE(out.find("Submitted batch job"), std::string::npos) << out;
  const Result c = run("sweep --collect " + path("slurm"));
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("4 runs: 4 ok, 0 ok with warnings, 0 failed, 0 not applicable, 0 not finished"),
            std::string::npos)
      << c.out << out;
  expectSameResults(dir_ / "local" / "results.csv", dir_ / "slurm" / "results.csv");
}
