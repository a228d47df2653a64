// The one command-line vocabulary of `dvio` (issue 25 item 6), as a user meets it: a mistyped
// subcommand, option or plugin name is answered with the closest real one; dash and underscore
// spellings of an option are alike; --log-level, --quiet and --json mean the same on every
// subcommand that takes them.  Runs the built binary.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_test_fixture.hpp"

namespace fs = std::filesystem;

namespace {

using Result = dvio::test::CliResult;

class CliOptions : public dvio::test::CliTest {
 protected:
  /// A 1 Hz reference over 60 s and a 10 Hz estimate of the same motion with a wobble, so that
  /// interpolating the estimate and taking its nearest pose score differently.
  void writeTrajectories() const {
    std::ofstream gt(path("gt.tum")), est(path("est.tum"));
    for (int k = 0; k <= 60; ++k) gt << k << " " << 0.5 * k << " 0 0 0 0 0 1\n";
    for (int k = 0; k <= 600; ++k) {
      const double t = 0.1 * k;
      est << t << " " << 0.5 * t + 0.05 * std::sin(3.0 * t) << " 0 0 0 0 0 1\n";
    }
  }
  std::string evalFiles() const { return "eval --align none --gt " + path("gt.tum") + " --est " + path("est.tum"); }

  static long lines(const std::string& s) { return std::count(s.begin(), s.end(), '\n'); }

  /// `dvio ARGS` is a usage error (exit 2) whose whole stderr is the one line `err`.
  void expectUsageError(const std::string& args, const std::string& err) {
    const Result r = run(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(r.err, err + "\n") << args;
  }
};

TEST_F(CliOptions, AMistypedSubcommandIsAnsweredWithTheClosestOne) {
  expectUsageError("rn", "dvio: unknown subcommand 'rn'; did you mean 'run'?");
  expectUsageError("evl --gt a.tum", "dvio: unknown subcommand 'evl'; did you mean 'eval'?");
  // Nothing close: the subcommands are listed instead.
  Result r = run("frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("dvio: unknown subcommand 'frobnicate' (the subcommands: run, plugins, sim, eval, matrix, "
                       "sweep, info, convert, deadreckon)."),
            std::string::npos)
      << r.err;
  // No subcommand at all is still CLI11's own message.
  r = run("");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("A subcommand is required"), std::string::npos) << r.err;
}

TEST_F(CliOptions, AMistypedOptionIsAnsweredWithTheClosestOne) {
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {} }\n");
  expectUsageError("run " + c + " --qiet", "dvio run: unknown option '--qiet'; did you mean '--quiet'?");
  // Before the required positional too: the unknown word is the mistake, not the missing config.
  expectUsageError("run --qiet", "dvio run: unknown option '--qiet'; did you mean '--quiet'?");
  expectUsageError("eval --gt a.tum --est b.tum --align-windw 60",
                   "dvio eval: unknown option '--align-windw'; did you mean '--align-window'?");
  // An underscore spelling, mistyped.
  expectUsageError("matrix " + c + " --out m --plot_datset seed1",
                   "dvio matrix: unknown option '--plot-datset'; did you mean '--plot-dataset'?");
  expectUsageError("sim --out ds --frobnicate",
                   "dvio sim: unknown option '--frobnicate' (`dvio sim --help` lists the options).");
}

TEST_F(CliOptions, DashAndUnderscoreSpellingsAreAlike) {
  writeTrajectories();
  const Result dash = run(evalFiles() + " --max-interpolation-gap 0 --json -");
  const Result underscore = run(evalFiles() + " --max_interpolation_gap 0 --json -");
  const Result with_value = run(evalFiles() + " --max_interpolation_gap=0 --json -");
  const Result deflt = run(evalFiles() + " --json -");
  ASSERT_EQ(dash.code, 0) << dash.err;
  ASSERT_EQ(underscore.code, 0) << underscore.err;
  ASSERT_EQ(with_value.code, 0) << with_value.err;
  ASSERT_EQ(deflt.code, 0) << deflt.err;
  EXPECT_NE(dash.out.find("\"mode\": \"nearest\""), std::string::npos) << dash.out;
  EXPECT_EQ(underscore.out, dash.out);
  EXPECT_EQ(with_value.out, dash.out);
  EXPECT_NE(deflt.out, dash.out);  // the option did something: by default the estimate is interpolated
  EXPECT_EQ(run(evalFiles() + " --t_max_diff 0.03 --json -").out, run(evalFiles() + " --t-max-diff 0.03 --json -").out);
  // A value keeps its underscores (only option names are respelt).
  const std::string c = write("my_case.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {} }\n");
  const Result missing = run("run " + c + " --data " + path("no_such_folder"));
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("no_such_folder"), std::string::npos) << missing.err;
  // --help shows each option once, with dashes.
  const Result help = run("eval --help");
  ASSERT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--max-interpolation-gap"), std::string::npos) << help.out;
  EXPECT_EQ(help.out.find("--max_interpolation_gap"), std::string::npos) << help.out;
  EXPECT_EQ(help.out.find("--align_window"), std::string::npos) << help.out;
}

TEST_F(CliOptions, LogLevelIsAcceptedByEverySubcommand) {
  writeTrajectories();
  Result r = run(evalFiles() + " --log-level debug");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("RMSE"), std::string::npos) << r.out;
  r = run("sim --duration 4 --camera none --log-level debug --out " + path("ds"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote " + path("ds")), std::string::npos) << r.out;
  r = run("deadreckon --data " + path("ds") + " --log-level debug");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("final horizontal error"), std::string::npos) << r.out;
  r = run("info " + path("ds") + " --log_level warn");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("streams:"), std::string::npos) << r.out;
  // matrix hands the level on to its runs, in place of their --quiet: their stderr.log has the
  // info-level lines a quiet run would not print.
  const std::string c = write("case.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {} }\n");
  r = run("matrix " + c + " --data " + path("ds") + " --jobs 1 --log-level debug --out " + path("m"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const fs::path runs = path("m") + "/runs/case/ds";
  EXPECT_TRUE(fs::is_regular_file(runs / "run.json"));
  EXPECT_FALSE(dvio::test::slurp(runs / "stderr.log").empty());
  r = run("matrix " + c + " --data " + path("ds") + " --jobs 1 --out " + path("q"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_TRUE(dvio::test::slurp(fs::path(path("q")) / "runs/case/ds/stderr.log").empty());
  // sweep too, the Slurm script's runs included; without --log-level they run --quiet, and the
  // sweep's own -q drops the note naming the script it wrote.
  const std::string sweep = "sweep --base " + c + " --grid plugins.dvl_velocity.max_speed=1,2 --seeds 1 --duration 5 " +
                            "--camera none --emit slurm --out ";
  r = run(sweep + path("s1") + " --log-level debug");
  ASSERT_EQ(r.code, 0) << r.err;
  std::string script = dvio::test::slurp(path("s1") + "/sweep.sbatch");
  EXPECT_NE(script.find("'--log-level' 'debug'"), std::string::npos) << script;
  EXPECT_EQ(script.find("--quiet"), std::string::npos) << script;
  r = run(sweep + path("s2") + " -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  script = dvio::test::slurp(path("s2") + "/sweep.sbatch");
  EXPECT_NE(script.find("--quiet"), std::string::npos) << script;
  // A level that is none is a usage error naming the levels.
  r = run(evalFiles() + " --log-level loud");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("is not one of debug, info, warn, error, off"), std::string::npos) << r.err;
}

TEST_F(CliOptions, QuietKeepsWhatTheCommandFound) {
  // `run -q`: no progress and no info logs, but the run summary (the result) is printed whole.
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {}, pressure: {} }\n");
  const std::string args =
      "run " + c + " --data 'synthetic:icewater?seed=1&duration=12&camera=none' --no-eval --out " + path("t.tum");
  const Result loud = run(args);
  const Result quiet = run(args + " -q");
  ASSERT_EQ(loud.code, 0) << loud.err;
  ASSERT_EQ(quiet.code, 0) << quiet.err;
  EXPECT_NE(quiet.out.find("dvio run " + c + " on synthetic:icewater"), std::string::npos) << quiet.out;
  EXPECT_NE(quiet.out.find("  status        : ok"), std::string::npos) << quiet.out;
  EXPECT_NE(quiet.out.find("  poses written : "), std::string::npos) << quiet.out;
  EXPECT_EQ(lines(quiet.out), lines(loud.out)) << quiet.out << "\n--\n" << loud.out;
  // The notes on what was written go: sim -q writes the dataset and says nothing.
  const Result sim = run("sim --duration 2 --camera none -q --out " + path("ds"));
  ASSERT_EQ(sim.code, 0) << sim.err;
  EXPECT_TRUE(sim.out.empty()) << sim.out;
  EXPECT_TRUE(fs::is_regular_file(path("ds") + "/imu.csv"));
}

TEST_F(CliOptions, JsonHasOneFormEverywhere) {
  writeTrajectories();
  // --json FILE: the JSON into the file, the table still on stdout.
  Result r = run(evalFiles() + " --json " + path("e.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("RMSE"), std::string::npos) << r.out;
  const std::string file = dvio::test::slurp(path("e.json"));
  EXPECT_EQ(file.rfind("{", 0), 0u) << file;
  // --json -: the same JSON on stdout, in place of the table.
  r = run(evalFiles() + " --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, file);
  // Always with a value: a bare --json is a usage error, never a guess at the next word.
  r = run(evalFiles() + " --json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--json"), std::string::npos) << r.err;
  // run: the summary gives way to the JSON on stdout.
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins: { dvl_velocity: {} }\n");
  r = run("run " + c + " --json - --data 'synthetic:icewater?seed=1&duration=8&camera=none' -q --no-eval --out " +
          path("t.tum"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("{", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("\"status\": \"ok\""), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("poses written"), std::string::npos) << r.out;
  // deadreckon: --json FILE keeps the summary on stdout.
  ASSERT_EQ(run("sim --duration 4 --camera none -q --out " + path("ds")).code, 0);
  r = run("deadreckon --data " + path("ds") + " --json " + path("dr.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("dead reckoning of"), std::string::npos) << r.out;
  EXPECT_NE(dvio::test::slurp(path("dr.json")).find("\"dvl_valid\""), std::string::npos);
}

TEST_F(CliOptions, AMistypedPluginNameIsAnsweredWithTheClosestOne) {
  Result r = run("plugins --describe dvl_velocty");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no plugin named 'dvl_velocty' (did you mean 'dvl_velocity'?)"), std::string::npos) << r.err;
  const std::string c = write("c.yaml", "init: { type: dvl_imu_init }\nplugins:\n  dvl_velocty: {}\n");
  r = run("run " + c + " --data 'synthetic:icewater?seed=1&duration=8&camera=none' -q --no-eval");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no plugin named 'dvl_velocty' (did you mean 'dvl_velocity'?)"), std::string::npos) << r.err;
  // Nothing close: no guess, the plugins found are listed as before.
  r = run("plugins --describe sonar_xyz");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.find("did you mean"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("found: "), std::string::npos) << r.err;
}

}  // namespace
