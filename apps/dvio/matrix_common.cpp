#include "matrix_common.hpp"

#include <CLI/CLI.hpp>

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "dvio/error.hpp"
#include "dvio/runtime/source.hpp"

namespace dvio::app {

namespace fs = std::filesystem;

namespace {
double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

// ------------------------------------------------------------------ child processes
std::string selfExecutable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot find the running executable (/proc/self/exe): " + ec.message() + ".");
  return p.string();
}

namespace {

struct Live {
  pid_t pid = -1;
  std::size_t index = 0;
  double start = 0.0;
};

/// Opens the child's files in the parent (so a bad path is reported, not lost in the child), forks
/// and execs.  Returns -1 and fills `error` on failure.
pid_t spawn(const ChildSpec& spec, std::string& error) {
  if (spec.argv.empty()) {
    error = "empty command line";
    return -1;
  }
  auto openOut = [&error](const std::string& path) {
    if (path.empty()) return ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) error = fmt::format("{}: cannot write ({})", path, std::strerror(errno));
    return fd;
  };
  const int in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const int out = openOut(spec.stdout_path);
  const int err = out < 0 ? -1 : openOut(spec.stderr_path);
  auto closeAll = [&] {
    for (int fd : {in, out, err})
      if (fd >= 0) ::close(fd);
  };
  if (in < 0 || out < 0 || err < 0) {
    if (error.empty()) error = std::string("cannot open /dev/null: ") + std::strerror(errno);
    closeAll();
    return -1;
  }
  // Everything the child needs is prepared before fork(): after it only async-signal-safe calls.
  std::vector<char*> argv;
  argv.reserve(spec.argv.size() + 1);
  for (const auto& a : spec.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const char* cwd = spec.cwd.empty() ? nullptr : spec.cwd.c_str();
  const std::string exec_msg = "dvio: cannot execute " + spec.argv[0] + "\n";
  const std::string cwd_msg = "dvio: cannot enter the run folder " + spec.cwd + "\n";
  const pid_t parent = ::getpid();

  const pid_t pid = ::fork();
  if (pid < 0) {
    error = std::string("fork failed: ") + std::strerror(errno);
    closeAll();
    return -1;
  }
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(126);  // the parent died before prctl took effect
    ::dup2(in, STDIN_FILENO);
    ::dup2(out, STDOUT_FILENO);
    ::dup2(err, STDERR_FILENO);
    if (cwd && ::chdir(cwd) != 0) {
      ssize_t w = ::write(STDERR_FILENO, cwd_msg.data(), cwd_msg.size());
      (void)w;
      ::_exit(126);
    }
    ::execv(argv[0], argv.data());
    ssize_t w = ::write(STDERR_FILENO, exec_msg.data(), exec_msg.size());
    (void)w;
    ::_exit(127);
  }
  closeAll();
  return pid;
}

ChildOutcome outcomeOf(int status, double wall) {
  ChildOutcome o;
  o.wall_s = wall;
  if (WIFEXITED(status)) o.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) o.signal = WTERMSIG(status);
  return o;
}

}  // namespace

void runChildren(const std::vector<ChildSpec>& specs, int jobs,
                 const std::function<void(std::size_t, const ChildOutcome&)>& on_done,
                 const std::function<void(std::size_t, std::size_t)>& on_tick) {
  const std::size_t limit = static_cast<std::size_t>(std::max(1, jobs));
  std::vector<Live> live;
  std::size_t next = 0, done = 0;
  auto finish = [&](std::size_t i, const ChildOutcome& o) {
    ++done;
    if (on_done) on_done(i, o);
  };
  while (next < specs.size() || !live.empty()) {
    while (live.size() < limit && next < specs.size()) {
      std::string error;
      const double start = nowSeconds();
      const pid_t pid = spawn(specs[next], error);
      if (pid < 0) {
        ChildOutcome o;
        o.spawn_failed = true;
        o.spawn_error = error;
        finish(next, o);
      } else {
        live.push_back({pid, next, start});
      }
      ++next;
    }
    bool reaped = false;
    for (auto it = live.begin(); it != live.end();) {
      int status = 0;
      const pid_t r = ::waitpid(it->pid, &status, WNOHANG);
      const double now = nowSeconds();
      if (r == it->pid || (r < 0 && errno == ECHILD)) {
        // ECHILD: someone else reaped it (cannot happen unless SIGCHLD is ignored); the outcome
        // is then unknown and reported as an abnormal end (exit_code -1).
        ChildOutcome o;
        if (r == it->pid) o = outcomeOf(status, now - it->start);
        o.wall_s = now - it->start;
        finish(it->index, o);
        it = live.erase(it);
        reaped = true;
        continue;
      }
      const double limit_s = specs[it->index].timeout_s;
      if (limit_s > 0.0 && now - it->start > limit_s) {
        ::kill(it->pid, SIGKILL);
        ::waitpid(it->pid, &status, 0);
        ChildOutcome o = outcomeOf(status, now - it->start);
        o.timed_out = true;
        finish(it->index, o);
        it = live.erase(it);
        reaped = true;
        continue;
      }
      ++it;
    }
    if (on_tick) on_tick(done, live.size());
    if (!reaped && !live.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (on_tick) on_tick(done, 0);
}

ProgressLine::ProgressLine(bool enabled, std::string what, std::size_t total)
    : enabled_(enabled), what_(std::move(what)), total_(total), start_(nowSeconds()) {}

void ProgressLine::update(std::size_t done, std::size_t failed, std::size_t running) {
  if (!enabled_) return;
  // Redrawn when something changed, else once a second (the clock).
  const double now = nowSeconds();
  const bool changed = done != last_[0] || failed != last_[1] || running != last_[2];
  if (!changed && now - last_draw_ < 1.0) return;
  last_ = {done, failed, running};
  last_draw_ = now;
  const int s = static_cast<int>(now - start_);
  std::fprintf(stderr, "\r  %s: %zu/%zu runs done%s, %zu running, %d:%02d   ", what_.c_str(), done, total_,
               failed ? fmt::format(" ({} failed)", failed).c_str() : "", running, s / 60, s % 60);
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressLine::finish() {
  if (enabled_ && drawn_) std::fprintf(stderr, "\n");
  drawn_ = false;
}


// ------------------------------------------------------------------ datasets
std::vector<long> parseSeeds(const std::string& text, const std::string& option) {
  auto bad = [&](const std::string& why) {
    return UsageError(fmt::format("{} '{}': {} (expected e.g. 1-5 or 1,3,7).", option, text, why));
  };
  auto number = [&](const std::string& s) {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos) throw bad("'" + s + "' is not a seed");
    try {
      return std::stol(s);
    } catch (const std::exception&) {
      throw bad("'" + s + "' is too large");
    }
  };
  std::vector<long> out;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, ',')) {
    const auto dash = part.find('-');
    if (dash == std::string::npos) {
      out.push_back(number(part));
      continue;
    }
    const long a = number(part.substr(0, dash)), b = number(part.substr(dash + 1));
    if (b < a) throw bad("the range " + part + " is empty");
    if (b - a > 100000) throw bad("the range " + part + " is too long");
    for (long s = a; s <= b; ++s) out.push_back(s);
  }
  if (out.empty()) throw bad("no seed given");
  for (std::size_t i = 0; i < out.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (out[i] == out[j]) throw bad(fmt::format("seed {} is given twice", out[i]));
  return out;
}

std::string resolveDataArgument(const std::string& d) {
  if (!uriScheme(d).empty()) return d;
  std::error_code ec;
  if (fs::exists(d, ec)) return fs::absolute(d).lexically_normal().string();
  throw InputError(fmt::format("--data {}: no such file or directory (nor a scheme:... URI).", d));
}

std::string syntheticUri(const std::string& scenario, long seed, double duration, const std::string& camera) {
  std::string u = fmt::format("synthetic:{}?seed={}", scenario, seed);
  if (duration > 0.0) u += fmt::format("&duration={}", duration);
  if (!camera.empty()) u += "&camera=" + camera;
  return u;
}

// ------------------------------------------------------------------ run summary
std::string readTextFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return "";
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void writeTextFile(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError(path + ": cannot write the file.");
    f << text;
    if (!f.flush()) throw InputError(path + ": cannot write the file.");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(path + ": cannot write the file (" + ec.message() + ").");
}

RunRecord readRunJson(const std::string& path) {
  RunRecord r;
  if (!fs::is_regular_file(path)) return r;
  YAML::Node j;
  try {
    j = YAML::LoadFile(path);  // JSON is a subset of YAML's flow style
  } catch (const std::exception&) {
    return r;
  }
  if (!j.IsMap()) return r;
  auto num = [](const YAML::Node& n) {
    if (!n || !n.IsScalar()) return std::numeric_limits<double>::quiet_NaN();
    try {
      return n.as<double>();
    } catch (const std::exception&) {
      return std::numeric_limits<double>::quiet_NaN();
    }
  };
  try {
    if (!j["ok"]) return r;
    r.ok = j["ok"].as<bool>();
    r.fail_time = num(j["fail_time"]);
    if (j["failure"] && j["failure"].IsScalar()) r.failure = j["failure"].as<std::string>();
    if (j["not_applicable"] && j["not_applicable"].IsScalar()) r.not_applicable = j["not_applicable"].as<std::string>();
    if (j["warnings"] && j["warnings"].IsSequence())
      for (const auto& w : j["warnings"]) r.warnings.push_back(w.as<std::string>());
    r.wall_seconds = num(j["wall_seconds"]);
    r.end_time = num(j["end_time"]);
    const YAML::Node a = j["ate"];
    if (a && a.IsMap()) {
      r.has_ate = true;
      r.rmse_x = num(a["rmse_x_m"]);
      r.rmse_y = num(a["rmse_y_m"]);
      r.xy_paper = num(a["xy_paper_m"]);
      r.rmse_planar = num(a["rmse_planar_m"]);
      r.rmse_3d = num(a["rmse_3d_m"]);
      r.drift_percent = num(a["drift_percent"]);
      const YAML::Node nees = a["nees"];
      if (nees && nees.IsMap()) {
        r.nees_position = num(nees["position"]);
        r.nees_orientation = num(nees["orientation"]);
      }
    }
  } catch (const std::exception&) {
    return RunRecord{};
  }
  r.present = true;
  return r;
}

std::string lastErrorLine(const std::string& stderr_text) {
  std::stringstream ss(stderr_text);
  std::string line, last, last_dvio;
  while (std::getline(ss, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    const auto cr = line.rfind('\r');  // progress lines end with \r redraws
    if (cr != std::string::npos) line = line.substr(cr + 1);
    if (line.empty()) continue;
    last = line;
    if (line.rfind("dvio: ", 0) == 0) last_dvio = line.substr(6);
  }
  std::string s = !last_dvio.empty() ? last_dvio : last;
  if (s.size() > 300) s = s.substr(0, 297) + "...";
  return s;
}

RunVerdict judgeRun(int exit_code, int signal, bool timed_out, double timeout_s, const RunRecord& json,
                    const std::string& stderr_text) {
  RunVerdict v;
  auto fail = [&v](const std::string& reason, double t = std::numeric_limits<double>::quiet_NaN()) {
    v.ok = false;
    v.reason = reason;
    v.fail_time = t;
    v.message = std::isfinite(t) ? fmt::format("failed at t = {:.2f} s: {}", t, reason) : "failed: " + reason;
    return v;
  };
  if (timed_out) return fail(fmt::format("timed out after {:g} s (killed)", timeout_s));
  if (signal != 0) {
    const char* name = ::strsignal(signal);
    return fail(fmt::format("crashed (signal {}, {})", signal, name ? name : "unknown"));
  }
  if (exit_code == kExitNotApplicable) {
    // The case needs a stream the recording lacks: the JSON's short reason, else the sentence
    // `dvio run` printed.
    std::string why = json.present && !json.not_applicable.empty() ? json.not_applicable : lastErrorLine(stderr_text);
    while (!why.empty() && (why.back() == '.' || why.back() == ' ')) why.pop_back();
    v.not_applicable = true;
    v.reason = why.empty() ? std::string("the case does not apply to this recording") : why;
    v.message = "n/a (" + v.reason + ")";
    return v;
  }
  // A run that ended and said why: the filter's own account (divergence, non-finite state).
  if (json.present && !json.ok)
    return fail(json.failure.empty() ? std::string("the run reported a failure") : json.failure, json.fail_time);
  if (exit_code != 0) {
    const std::string last = lastErrorLine(stderr_text);
    return fail(last.empty() ? fmt::format("exit status {} with no message", exit_code) : last);
  }
  if (!json.present) return fail("no run summary was written (run.json missing or unreadable)");
  v.ok = true;
  v.message = "ok";
  v.warned = !json.warnings.empty();
  // The run's health warnings (docs/reliability.md) are shown with the run in every report.
  for (size_t i = 0; i < json.warnings.size(); ++i)
    v.message += (i == 0 ? ", with warnings: " : "; ") + json.warnings[i];
  return v;
}

std::string RunVerdict::status() const {
  if (not_applicable) return "n/a";
  if (!ok) return "failed";
  return warned ? "ok, with warnings" : "ok";
}

RunVerdict judgeRun(const ChildOutcome& child, double timeout_s, const RunRecord& json,
                    const std::string& stderr_text) {
  if (child.spawn_failed) {
    RunVerdict v;
    v.reason = "could not start: " + child.spawn_error;
    v.message = "failed: " + v.reason;
    return v;
  }
  return judgeRun(child.exit_code, child.signal, child.timed_out, timeout_s, json, stderr_text);
}

// ------------------------------------------------------------------ formatting
std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"') o += '"';
    o += c;
  }
  return o + "\"";
}

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string csvNumber(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string(); }

std::string mdCell(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '|')
      o += "\\|";
    else if (c == '\n' || c == '\r')
      o += ' ';
    else
      o += c;
  }
  return o;
}

std::string shellQuote(const std::string& s) {
  std::string o = "'";
  for (char c : s) {
    if (c == '\'')
      o += "'\\''";
    else
      o += c;
  }
  return o + "'";
}

MeanStd meanStd(const std::vector<double>& values) {
  MeanStd m;
  double sum = 0.0;
  for (double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++m.n;
    }
  if (m.n == 0) return m;
  m.mean = sum / static_cast<double>(m.n);
  double ss = 0.0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - m.mean) * (v - m.mean);
  m.std = m.n > 1 ? std::sqrt(ss / static_cast<double>(m.n - 1)) : 0.0;
  return m;
}

std::string formatMeanStd(const MeanStd& m, int decimals) {
  if (m.n == 0) return "–";
  if (m.n == 1) return fmt::format("{:.{}f}", m.mean, decimals);
  return fmt::format("{:.{}f} ± {:.{}f}", m.mean, decimals, m.std, decimals);
}

std::uint64_t fnv1a64(const std::string& s) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string fileSafe(const std::string& s) {
  std::string o;
  for (char c : s) {
    const bool keep =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    o += keep ? c : '_';
  }
  if (o.empty() || o == "." || o == "..") o = "_" + o;
  return o;
}

// ------------------------------------------------------------------ shared options
void addBatchOptions(CLI::App* sub, BatchOptions& o, const std::string& seeds_help) {
  CLI::Option* data = sub->add_option("--data", o.data, "Dataset folder or URI (repeatable)");
  sub->add_option("--seeds", o.seeds, seeds_help)->excludes(data);
  sub->add_option("--duration", o.duration, "With --seeds: seconds of the scenario (default: all of it)")
      ->check(CLI::PositiveNumber)
      ->excludes(data);
  sub->add_option("--camera", o.camera, "With --seeds: camera mode of the synthetic data")
      ->check(CLI::IsMember({"features", "render", "none"}))
      ->excludes(data);
  sub->add_option("--scenario", o.scenario, "With --seeds: the synthetic scenario")
      ->capture_default_str()
      ->excludes(data);
  sub->add_option("--jobs,-j", o.jobs, "Runs at a time (default: the number of cores)")->check(CLI::Range(1, 1024));
  sub->add_option("--timeout", o.timeout, "Wall-clock limit of one run in seconds (0 = none); a run over it fails")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  addAlignmentOptions(sub, o.align, o.align_window);
  addAssociationOptions(sub, o.association);
}

int batchJobs(const BatchOptions& o) {
  return o.jobs > 0 ? o.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

std::vector<std::string> runArguments(const std::string& config, const std::string& dataset, const std::string& align,
                                      double align_window, const AssociationCli& association,
                                      const std::string& log_level) {
  std::vector<std::string> a = {"run", config, "--data", dataset, "--out", "traj.tum", "--json", "run.json"};
  // --log-level given to the matrix or sweep is the runs' (in their stderr.log), in place of
  // their --quiet, which would hold them at warn.
  if (log_level.empty()) {
    a.push_back("--quiet");
  } else {
    a.push_back("--log-level");
    a.push_back(log_level);
  }
  for (std::string s : {std::string("--align"), align, std::string("--align-window"), fmt::format("{}", align_window)})
    a.push_back(std::move(s));
  // Only options that differ from the defaults are passed: a sweep's Slurm script stays as it was.
  if (!association.isDefault())
    for (auto& s : association.runArguments()) a.push_back(std::move(s));
  return a;
}

}  // namespace dvio::app
