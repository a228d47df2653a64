// Whole-run benchmark of the image path (issue 16; docs/performance.md "Image path, whole runs").
//
// Renders the icewater scenario once into a dataset folder of PNG images (reused by later runs;
// stored, zlib level 0, and by default without row filters, which halves the decode: --png-filter),
// then runs case 1 and case 8 on it from disk, as `dvio run` does (PNG decode included), on one
// core and on two.  Each run is a child process (this program with --child) pinned to its cores,
// so that its peak RSS is its own and the OpenCV thread pool matches the core count; the best
// (smallest wall time) of --repeat runs is reported.  The child turns on the visual plugin's
// `profile_stages`, which times every frame's stages; the table gives their median, 95th
// percentile and mean, and checks that the means add up to the whole run's wall time per frame.
// `--features-table` adds case 8 in features mode at 100, 150 and 250 tracked features per frame
// (15 clones, one core): the per-frame cost of the estimator alone, for comparisons at a fixed load.
#include <fmt/format.h>
#include <sched.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dvio/error.hpp"
#include "dvio/eval/evaluate.hpp"
#include "dvio/runtime/config.hpp"
#include "dvio/sources/folder.hpp"
#include "dvio/sources/sources.hpp"
#include "dvio/runtime/estimator.hpp"
#include "dvio/sim/scenario.hpp"
#include "dvio/sim/simulator.hpp"
#include "dvio/camera_frame.hpp"
#include "visual_msckf/klt_front_end.hpp"

extern char** environ;

namespace fs = std::filesystem;
using namespace dvio;

namespace {

const char* const kStages[] = {"decode", "clahe", "pyramid", "track", "ransac", "detect", "update", "enhancer"};

/// Pins this process to `cores` CPUs (CPU 0 first, as `taskset -c 0`) and sizes OpenCV's pool.
void pinToCores(int cores) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) throw std::runtime_error("sched_getaffinity failed");
  cpu_set_t use;
  CPU_ZERO(&use);
  int n = 0;
  for (int c = 0; c < CPU_SETSIZE && n < cores; ++c)
    if (CPU_ISSET(c, &allowed)) {
      CPU_SET(c, &use);
      ++n;
    }
  if (n < cores) throw std::runtime_error(fmt::format("only {} CPUs available, {} asked for", n, cores));
  if (sched_setaffinity(0, sizeof use, &use) != 0) throw std::runtime_error("sched_setaffinity failed");
  cv::setNumThreads(cores);
}

/// User + system CPU time of this process (all its threads), s.  On one pinned core it is the wall
/// time the run would take on an otherwise idle machine, whatever else runs meanwhile.
double processCpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

std::string scenarioDir() { return std::string(DVIO_SOURCE_DIR) + "/configs/scenarios"; }

// ---- PNG without row filters ---------------------------------------------------------------------
// libpng (under cv::imwrite) filters every row adaptively (on the rendered ice: the Average filter
// on ~99 % of rows), and undoing that filter is a byte-serial loop in the decoder: ~1.5 ms of a
// 808x620 frame's ~2.4 ms decode.  `--png-filter none` writes the same pixels as a valid 8-bit grey
// PNG with filter type None on every row and stored (level 0) deflate blocks, which cv::imread
// decodes with little more than the CRC and Adler-32 checks and a copy.

std::uint32_t crc32(const std::uint8_t* p, size_t n, std::uint32_t c = 0xFFFFFFFFu) {
  static const std::vector<std::uint32_t> table = [] {
    std::vector<std::uint32_t> t(256);
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t v = i;
      for (int k = 0; k < 8; ++k) v = (v & 1u) ? 0xEDB88320u ^ (v >> 1) : v >> 1;
      t[i] = v;
    }
    return t;
  }();
  for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c;
}

void writeUnfilteredPng(const std::string& path, const cv::Mat& img) {
  if (img.type() != CV_8UC1) throw std::runtime_error(path + ": only 8-bit grey images");
  const auto be32 = [](std::vector<std::uint8_t>& v, std::uint32_t x) {
    for (int s = 24; s >= 0; s -= 8) v.push_back(static_cast<std::uint8_t>(x >> s));
  };
  // zlib stream of stored blocks over the rows, each row prefixed by filter type 0.
  std::vector<std::uint8_t> raw;
  raw.reserve(static_cast<size_t>(img.rows) * static_cast<size_t>(img.cols + 1));
  for (int y = 0; y < img.rows; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), img.ptr<std::uint8_t>(y), img.ptr<std::uint8_t>(y) + img.cols);
  }
  std::vector<std::uint8_t> z = {0x78, 0x01};
  for (size_t off = 0; off < raw.size() || off == 0;) {
    const size_t len = std::min<size_t>(65535, raw.size() - off);
    const bool last = off + len == raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(len & 0xFF));
    z.push_back(static_cast<std::uint8_t>(len >> 8));
    z.push_back(static_cast<std::uint8_t>(~len & 0xFF));
    z.push_back(static_cast<std::uint8_t>((~len >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(off), raw.begin() + static_cast<std::ptrdiff_t>(off + len));
    off += len;
    if (last) break;
  }
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t c : raw) {
    a = (a + c) % 65521u;
    b = (b + a) % 65521u;
  }
  be32(z, (b << 16) | a);
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  const auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    be32(out, static_cast<std::uint32_t>(data.size()));
    const size_t start = out.size();
    out.insert(out.end(), type, type + 4);
    out.insert(out.end(), data.begin(), data.end());
    be32(out, crc32(out.data() + start, out.size() - start) ^ 0xFFFFFFFFu);
  };
  std::vector<std::uint8_t> ihdr;
  be32(ihdr, static_cast<std::uint32_t>(img.cols));
  be32(ihdr, static_cast<std::uint32_t>(img.rows));
  ihdr.insert(ihdr.end(), {8, 0, 0, 0, 0});  // 8-bit grey, deflate, adaptive filtering method, no interlace
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
  if (!f) throw std::runtime_error(path + ": cannot write");
}

/// The rendered dataset: generated on first use, then reused (a marker file says it is complete).
void ensureRenderedDataset(const std::string& dir, int duration, int jobs, int png_compression, int seed,
                           bool unfiltered) {
  const fs::path marker = fs::path(dir) / ".bench_image_run_complete";
  const std::string stamp =
      fmt::format("icewater seed={} duration={} camera=render png_compression={}{}\n", seed, duration, png_compression,
                  unfiltered ? " png_filter=none" : "");
  {
    std::ifstream in(marker);
    std::stringstream got;
    got << in.rdbuf();
    if (in && got.str() == stamp) return;
  }
  std::cerr << fmt::format("rendering the {} s icewater scenario into {} (once) ...\n", duration, dir);
  const auto t0 = std::chrono::steady_clock::now();
  fs::remove(marker);
  const sim::Simulator simulator(sim::loadScenario(
      sim::resolveScenario("icewater", {scenarioDir()}),
      {"seed=" + std::to_string(seed), "duration=" + std::to_string(duration), "camera.mode=render"}));
  sim::GenerateOptions go;
  go.image_paths = true;
  const Dataset ds = simulator.generate(go);
  fs::create_directories(dir);
  DatasetWriteOptions o;
  o.write_images = !unfiltered;
  o.jobs = jobs;
  o.png_compression = png_compression;
  writeDatasetDirectory(ds, dir, o);
  if (unfiltered) {
    std::vector<const CameraFrame*> frames;
    for (const auto& m : ds.streams.at(mtype::kCamera)) frames.push_back(static_cast<const CameraFrame*>(m.get()));
    for (const CameraFrame* f : frames) fs::create_directories((fs::path(dir) / f->path).parent_path());
    std::atomic<size_t> next{0};
    std::string error;
    std::mutex error_mutex;
    const auto worker = [&] {
      for (size_t i; (i = next++) < frames.size();) {
        try {
          writeUnfilteredPng((fs::path(dir) / frames[i]->path).string(), frames[i]->image());
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> lk(error_mutex);
          error = e.what();
        }
      }
    };
    std::vector<std::thread> pool;
    for (int k = 0; k < std::max(1, jobs); ++k) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    if (!error.empty()) throw std::runtime_error(error);
    // The files decode to the rendered pixels (checked on a few frames).
    for (size_t i = 0; i < frames.size(); i += std::max<size_t>(1, frames.size() / 7)) {
      const cv::Mat back = cv::imread((fs::path(dir) / frames[i]->path).string(), cv::IMREAD_GRAYSCALE);
      const cv::Mat want = frames[i]->image();
      if (back.size() != want.size() || cv::norm(back, want, cv::NORM_INF) != 0.0)
        throw std::runtime_error(frames[i]->path + ": the unfiltered PNG does not decode to the rendered image");
    }
  }
  std::ofstream(marker) << stamp;
  std::cerr << fmt::format("  done in {:.1f} s\n",
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

// ---- child: one run, results as "key value" lines on stdout --------------------------------------

int child(const std::string& config, const std::string& data, int cores, const std::vector<std::string>& sets,
          double target_features, int duration) {
  pinToCores(cores);
  std::vector<std::string> overrides = {"output.trajectory=~", "output.covariance=~",
                                        "plugins.visual_msckf.profile_stages=true"};
  overrides.insert(overrides.end(), sets.begin(), sets.end());
  const RunConfig cfg = loadRunConfig(std::string(DVIO_SOURCE_DIR) + "/configs/" + config + ".yaml", overrides);
  std::optional<Dataset> mem;
  if (target_features > 0.0) {
    // Features mode at a fixed load: scale the landmark density so that the camera sees
    // `target_features` per frame on average (measured on a pilot run of the generator with the
    // default density over the same span).
    const auto gen = [](double duration, double density) {
      std::map<std::string, std::string> q = {{"seed", "1"}, {"duration", fmt::format("{}", duration)}, {"camera", "features"}};
      if (density > 0.0) q["camera.landmark_density"] = fmt::format("{:.6g}", density);
      return sim::syntheticDataset("icewater", q, {scenarioDir()});
    };
    const double base_density = 6.0;  // configs/scenarios/icewater.yaml
    const Dataset pilot = gen(duration, base_density);
    double seen = 0.0, frames = 0.0;
    for (const auto& m : pilot.streams.at(mtype::kFeatures)) {
      seen += static_cast<double>(static_cast<const FeatureFrame&>(*m).observations.size());
      frames += 1.0;
    }
    mem = gen(duration, base_density * target_features / std::max(1.0, seen / std::max(1.0, frames)));
  }
  StderrLogger log(LogLevel::Warn);
  const double cpu0 = processCpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  Estimator est(cfg, log);
  if (mem) {
    est.open(std::move(*mem));
  } else {
    est.open(data);
  }
  const RunSummary s = est.run();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = processCpuSeconds() - cpu0;
  const Source& src = est.source();
  const std::optional<StreamInfo> imu_span = src.info(kImuStream);
  // A run that stopped early covers the data up to its stop.
  const bool spanned = imu_span && std::isfinite(imu_span->first) && std::isfinite(imu_span->last);
  const double t_first = spanned ? imu_span->first : (s.trajectory.empty() ? 0.0 : s.trajectory.front().t);
  const double t_last = spanned ? imu_span->last : (s.trajectory.empty() ? 0.0 : s.trajectory.back().t);
  const double data_s = (s.ok ? t_last : s.fail_time) - t_first;
  std::cout << fmt::format("ok {}\nwall_s {:.6f}\ncpu_s {:.6f}\ndata_s {:.6f}\n", s.ok ? 1 : 0, wall, cpu, data_s);
  if (!s.ok) std::cout << fmt::format("failure {:.2f} s: {}\n", s.fail_time, s.failure);
  for (const auto& [k, v] : s.report) std::cout << fmt::format("{} {:.9g}\n", k, v);
  const std::vector<StampedPose> gt = src.groundtruth();
  if (!gt.empty() && s.trajectory.size() > 2) {
    const eval::EvalResult r = eval::evaluate(gt, s.trajectory);
    std::cout << fmt::format("xy_rmse {:.6f}\nplanar_rmse {:.6f}\n", r.xy_paper, r.rmse_planar);
  }
  return 0;
}

// ---- front end alone on the first frames (for callgrind: per-lever instruction counts) -----------

int frontEndOnly(const std::string& data, int frames, const std::vector<std::string>& fe_sets) {
  pinToCores(1);
  visual::FrontEndOptions o;
  for (const std::string& kv : fe_sets) {
    const size_t eq = kv.find('=');
    const std::string k = kv.substr(0, eq);
    const double v = eq == std::string::npos ? std::nan("") : std::stod(kv.substr(eq + 1));
    if (k == "fb_levels") o.fb_levels = static_cast<int>(v);
    else if (k == "klt_iterations") o.klt_iterations = static_cast<int>(v);
    else if (k == "klt_window") o.klt_window = static_cast<int>(v);
    else if (k == "klt_levels") o.klt_levels = static_cast<int>(v);
    else if (k == "klt_epsilon") o.klt_epsilon = v;
    else if (k == "detect_min_missing") o.detect_min_missing = static_cast<int>(v);
    else if (k == "fast_threshold") o.fast_threshold = static_cast<int>(v);
    else if (k == "clahe") o.clahe = v != 0.0;
    else
      throw UsageError("--fe: unknown key '" + k +
                       "' (fb_levels, klt_iterations, klt_window, klt_levels, klt_epsilon, detect_min_missing, "
                       "fast_threshold, clahe)");
  }
  const Dataset ds = readDatasetDirectory(data);
  visual::KltFrontEnd fe(ds.meta.camera, o);
  const auto& cams = ds.streams.at(mtype::kCamera);
  double t[6] = {0, 0, 0, 0, 0, 0};
  double checksum = 0.0;
  long tracked = 0;
  const int n = std::min<int>(frames, static_cast<int>(cams.size()));
  const double cpu0 = processCpuSeconds();
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat img = static_cast<const CameraFrame&>(*cams[static_cast<size_t>(i)]).image();
    t[0] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (const auto& p : fe.process(img)) checksum += p.px.x + 1e-3 * p.px.y;
    tracked += static_cast<long>(fe.points().size());
    const visual::FrontEndTimes& ft = fe.lastTimes();
    t[1] += ft.clahe;
    t[2] += ft.pyramid;
    t[3] += ft.track;
    t[4] += ft.ransac;
    t[5] += ft.detect;
  }
  const double cpu = processCpuSeconds() - cpu0;
  std::cout << fmt::format("front end on {} frames: {:.1f} features per frame, checksum {:.6f}; {:.3f} ms CPU per "
                           "frame (decode included)\n",
                           n, static_cast<double>(tracked) / n, checksum, 1e3 * cpu / n);
  const char* names[] = {"decode", "clahe", "pyramid", "track", "ransac", "detect"};
  for (int k = 0; k < 6; ++k) std::cout << fmt::format("  {:<8} {:8.3f} ms per frame\n", names[k], 1e3 * t[k] / n);
  return 0;
}

// ---- parent --------------------------------------------------------------------------------------

struct RunResult {
  std::map<std::string, double> v;
  std::string failure;
  double peak_rss_mb = 0.0;
  double get(const std::string& k) const {
    const auto it = v.find(k);
    return it == v.end() ? std::nan("") : it->second;
  }
};

RunResult spawnChild(const std::vector<std::string>& args) {
  int fd[2];
  if (pipe(fd) != 0) throw std::runtime_error("pipe failed");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&fa, fd[0]);
  std::vector<std::string> all = {"/proc/self/exe", "--child"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(fd[1]);
  if (rc != 0) throw std::runtime_error("posix_spawn failed");
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = read(fd[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<size_t>(n));
  close(fd[0]);
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("the benchmark child failed: " + fmt::format("{}", fmt::join(args, " ")));
  RunResult r;
  r.peak_rss_mb = static_cast<double>(ru.ru_maxrss) / 1024.0;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    const size_t sp = line.find(' ');
    if (sp == std::string::npos) continue;
    const std::string k = line.substr(0, sp), val = line.substr(sp + 1);
    if (k == "failure") {
      r.failure = val;
      continue;
    }
    try {
      r.v[k] = std::stod(val);
    } catch (const std::exception&) {
    }
  }
  return r;
}

/// The best (smallest wall time) of `repeat` runs.
RunResult best(const std::vector<std::string>& args, int repeat) {
  std::optional<RunResult> b;
  for (int i = 0; i < repeat; ++i) {
    RunResult r = spawnChild(args);
    if (!b || r.get("wall_s") < b->get("wall_s")) b = std::move(r);
  }
  return *b;
}

std::string stageKey(const std::string& stage, const char* what) {
  return fmt::format("visual_msckf.stage_{}_{}_ms", stage, what);
}

void printRun(const std::string& label, const RunResult& r) {
  const double frames = r.get("visual_msckf.frames");
  const double per_frame = 1e3 * r.get("wall_s") / frames;
  std::cout << fmt::format("\n{}: {}, {:.1f} s of data in {:.2f} s wall = {:.2f}x real time ({:.2f} s CPU = "
                           "{:.2f}x by CPU time); {:.0f} frames, {:.3f} ms per frame all-in ({:.3f} ms CPU); XY RMSE "
                           "{:.4f} m (planar {:.4f} m); peak RSS {:.0f} MB\n",
                           label, r.get("ok") == 1.0 ? "ok" : "FAILED (" + r.failure + ")", r.get("data_s"),
                           r.get("wall_s"), r.get("data_s") / r.get("wall_s"), r.get("cpu_s"),
                           r.get("data_s") / r.get("cpu_s"), frames, per_frame, 1e3 * r.get("cpu_s") / frames,
                           r.get("xy_rmse"), r.get("planar_rmse"), r.peak_rss_mb);
  std::cout << fmt::format("  {:<10} {:>9} {:>9} {:>9}\n", "stage", "median", "p95", "mean");
  double sum = 0.0;
  for (const char* st : kStages) {
    sum += r.get(stageKey(st, "mean"));
    std::cout << fmt::format("  {:<10} {:>9.3f} {:>9.3f} {:>9.3f}\n", st, r.get(stageKey(st, "median")),
                             r.get(stageKey(st, "p95")), r.get(stageKey(st, "mean")));
  }
  std::cout << fmt::format("  {:<10} {:>9.3f} {:>9.3f} {:>9.3f}   (the visual plugin's whole frame)\n", "frame",
                           r.get(stageKey("total", "median")), r.get(stageKey("total", "p95")),
                           r.get(stageKey("total", "mean")));
  std::cout << fmt::format("  stages sum to {:.3f} ms = {:.1f} % of the {:.3f} ms per frame all-in (ms)\n", sum,
                           100.0 * sum / per_frame, per_frame);
}

}  // namespace

int main(int argc, char** argv) {
  dvio::sources::registerRecordingSources();  // the rendered dataset is a folder opened by path
  CLI::App app{"Whole-run benchmark of the image path (docs/performance.md)."};
  std::string data;
  int duration = 120, repeat = 3, png_compression = 0, seed = 1;
  std::string png_filter = "none";
  std::vector<std::string> cases = {"case01", "case08"};
  std::vector<int> core_counts = {1, 2};
  bool features_table = false, no_render = false;
  int front_end_frames = 0;
  std::vector<std::string> fe_sets;
  std::vector<std::string> sets;
  // child mode
  bool is_child = false;
  std::string child_config;
  int child_cores = 1;
  double child_features = 0.0;
  app.add_option("--data", data, "rendered dataset folder (generated there when missing)");
  app.add_option("--duration", duration, "seconds of the icewater scenario to render (>= 120)")->check(CLI::Range(120, 1200));
  app.add_option("--seed", seed, "seed of the rendered icewater scenario (the features table uses seed 1)")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--png-filter", png_filter,
                 "PNG row filters of the rendered frames: none (the default: same pixels, rows stored as they are, "
                 "a cheaper decode) or adaptive (libpng's choice, as dvio sim writes them)")
      ->check(CLI::IsMember({"adaptive", "none"}));
  app.add_option("--png-compression", png_compression, "zlib level of the rendered PNGs (0: stored)")
      ->check(CLI::Range(0, 9));
  app.add_option("--repeat", repeat, "runs per configuration; the fastest is reported")->check(CLI::Range(1, 50));
  app.add_option("--cases", cases, "configs/<case>.yaml to run on the rendered data")->delimiter(',');
  app.add_option("--cores", core_counts, "core counts to run on")->delimiter(',')->check(CLI::Range(1, 64));
  app.add_option("--set", sets, "extra config overrides for every run (key=value)");
  app.add_flag("--features-table", features_table, "also case 8 in features mode at 100/150/250 features, one core");
  app.add_flag("--no-render-runs", no_render, "skip the runs on rendered images (with --features-table)");
  app.add_option("--front-end", front_end_frames,
                 "only decode + front end on the first N frames, one thread (for callgrind)")->check(CLI::Range(1, 1000000));
  app.add_option("--fe", fe_sets, "front-end option for --front-end (key=value)");
  app.add_flag("--child", is_child, "internal: one run")->group("");
  app.add_option("--config", child_config)->group("");
  app.add_option("--child-cores", child_cores)->group("");
  app.add_option("--child-features", child_features)->group("");
  CLI11_PARSE(app, argc, argv);
  try {
    if (data.empty())
      data = fmt::format("{}/image_run/icewater_render_{}s_png{}{}{}", DVIO_BENCH_TMP, duration, png_compression,
                         seed == 1 ? "" : fmt::format("_seed{}", seed), png_filter == "none" ? "_nofilter" : "");
    if (front_end_frames > 0) {
      ensureRenderedDataset(data, duration, 2, png_compression, seed, png_filter == "none");
      return frontEndOnly(data, front_end_frames, fe_sets);
    }
    if (is_child) return child(child_config, data, child_cores, sets, child_features, duration);

    std::vector<std::string> common;
    for (const auto& s : sets) {
      common.push_back("--set");
      common.push_back(s);
    }
    if (!no_render) {
      ensureRenderedDataset(data, duration, 2, png_compression, seed, png_filter == "none");
      std::cout << fmt::format("image path, whole runs: {} ({} s of icewater seed {}, rendered 808x620 PNG, zlib level {}, "
                               "{} row filters); best of {} runs each; times in ms\n",
                               data, duration, seed, png_compression, png_filter, repeat);
      for (const auto& c : cases)
        for (int cores : core_counts) {
          std::vector<std::string> args = {"--config", c, "--data", data, "--child-cores", std::to_string(cores)};
          args.insert(args.end(), common.begin(), common.end());
          printRun(fmt::format("{} on {} core{}", c, cores, cores > 1 ? "s" : ""), best(args, repeat));
        }
    }
    if (features_table) {
      std::cout << fmt::format("\ncase08 in features mode ({} s of icewater seed 1, 15 clones, one core, best of {}); "
                               "ms per frame\n",
                               duration, repeat);
      std::cout << fmt::format("  {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8}\n", "features", "measured",
                               "median", "p95", "mean", "all-in", "all-in CPU", "RTF");
      for (int n : {100, 150, 250}) {
        std::vector<std::string> args = {"--config", "case08", "--duration", std::to_string(duration), "--child-cores", "1",
                                         "--child-features", std::to_string(n), "--set",
                                         "plugins.visual_msckf.max_clones=15", "--set",
                                         // Without DVL the position is unobservable: its standard
                                         // deviation and speed pass the divergence guard's
                                         // limits (the kernel's one).  A timing run at a fixed load goes on
                                         // (its accuracy is not the point).
                                         "filter.max_velocity=100", "--set", "filter.max_position_sigma=1e6"};
        args.insert(args.end(), common.begin(), common.end());
        const RunResult r = best(args, repeat);
        const double frames = r.get("visual_msckf.frames");
        std::cout << fmt::format("  {:>8} {:>9.1f} {:>9.3f} {:>9.3f} {:>9.3f} {:>10.3f} {:>10.3f} {:>8.1f}{}\n", n,
                                 r.get("visual_msckf.features_per_frame"), r.get(stageKey("total", "median")),
                                 r.get(stageKey("total", "p95")), r.get(stageKey("total", "mean")),
                                 1e3 * r.get("wall_s") / frames, 1e3 * r.get("cpu_s") / frames,
                                 r.get("data_s") / r.get("wall_s"),
                                 r.get("ok") == 1.0 ? "" : "  FAILED (" + r.failure + ")");
      }
    }
  } catch (const UsageError& e) {
    std::cerr << "bench_image_run: " << e.what() << "\n";
    return 2;
  } catch (const InputError& e) {
    std::cerr << "bench_image_run: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "bench_image_run: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
