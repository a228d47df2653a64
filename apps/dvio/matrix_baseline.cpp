#include "matrix_baseline.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "dvio/error.hpp"
#include "dvio/runtime/config.hpp"

namespace dvio::app {

const BaselineEntry* BaselineScenario::find(const std::string& case_name) const {
  for (const auto& e : expect)
    if (e.name == case_name) return &e;
  return nullptr;
}

const BaselineScenario* Baseline::find(const std::string& name) const {
  for (const auto& s : scenarios)
    if (s.name == name) return &s;
  return nullptr;
}
BaselineScenario* Baseline::find(const std::string& name) {
  for (auto& s : scenarios)
    if (s.name == name) return &s;
  return nullptr;
}

Baseline readBaseline(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path + ": baseline file not found.");
  const ConfigNode root = loadConfigFile(path);
  Baseline b;
  if (root.isNull()) return b;
  if (!root.isMap())
    throw InputError(fmt::format("{}: a baseline file is a map with 'tolerance' and 'scenarios'.", root.where()));
  checkKeys(root, "", {"tolerance", "scenarios"});
  if (const ConfigNode* t = root.find("tolerance")) {
    b.tolerance = asDouble(*t, "tolerance");
    if (!(b.tolerance >= 0.0)) throw InputError(fmt::format("{}: key 'tolerance' must be >= 0.", t->where()));
  }
  const ConfigNode* sc = root.find("scenarios");
  if (!sc || sc->isNull()) return b;
  if (!sc->isMap())
    throw InputError(fmt::format("{}: key 'scenarios' should be a map: name -> scenario.", sc->where()));
  for (const auto& [name, n] : sc->map) {
    const std::string p = "scenarios." + name;
    if (!n.isMap()) throw InputError(fmt::format("{}: key '{}' should be a map.", n.where(), p));
    checkKeys(n, p + ".", {"seeds", "duration", "camera", "cases", "timeout", "data", "tolerance", "expect"});
    BaselineScenario s;
    s.name = name;
    if (const ConfigNode* v = n.find("seeds")) s.seeds = asString(*v, p + ".seeds");
    if (const ConfigNode* v = n.find("duration")) s.duration = asDouble(*v, p + ".duration");
    if (const ConfigNode* v = n.find("camera")) s.camera = asString(*v, p + ".camera");
    if (const ConfigNode* v = n.find("timeout")) s.timeout = asDouble(*v, p + ".timeout");
    if (const ConfigNode* v = n.find("data")) s.data = asStringList(*v, p + ".data");
    if (const ConfigNode* v = n.find("tolerance")) {
      s.tolerance = asDouble(*v, p + ".tolerance");
      if (!(s.tolerance >= 0.0)) throw InputError(fmt::format("{}: key '{}.tolerance' must be >= 0.", v->where(), p));
    }
    if (const ConfigNode* v = n.find("cases")) {
      if (v->kind == ConfigNode::Kind::Scalar) {
        if (v->scalar != "all")
          throw InputError(fmt::format("{}: key '{}.cases' should be 'all' or a list of case names.", v->where(), p));
      } else {
        s.all_cases = false;
        s.cases = asStringList(*v, p + ".cases");
      }
    }
    if (const ConfigNode* ex = n.find("expect"); ex && !ex->isNull()) {
      if (!ex->isMap())
        throw InputError(fmt::format("{}: key '{}.expect' should be a map: case -> result.", ex->where(), p));
      for (const auto& [cname, e] : ex->map) {
        const std::string q = p + ".expect." + cname;
        if (!e.isMap()) throw InputError(fmt::format("{}: key '{}' should be a map with 'status'.", e.where(), q));
        checkKeys(e, q + ".", {"status", "xy_rmse", "planar_rmse", "fail_time"});
        BaselineEntry be;
        be.name = cname;
        const ConfigNode* st = e.find("status");
        if (!st) throw InputError(fmt::format("{}: key '{}' needs a 'status' (ok, failed or n/a).", e.where(), q));
        const std::string status = asString(*st, q + ".status");
        if (status != "ok" && status != "failed" && status != "n/a")
          throw InputError(
              fmt::format("{}: key '{}.status' should be ok, failed or n/a but is '{}'.", st->where(), q, status));
        be.ok = status == "ok";
        be.not_applicable = status == "n/a";
        if (const ConfigNode* v = e.find("xy_rmse")) be.xy_rmse = asDouble(*v, q + ".xy_rmse");
        if (const ConfigNode* v = e.find("planar_rmse")) be.planar_rmse = asDouble(*v, q + ".planar_rmse");
        if (const ConfigNode* v = e.find("fail_time")) be.fail_time = asDouble(*v, q + ".fail_time");
        if (be.ok && !(std::isfinite(be.xy_rmse) && be.xy_rmse >= 0.0))
          throw InputError(
              fmt::format("{}: key '{}.xy_rmse' is required (a number >= 0) for a case with status ok.", e.where(), q));
        s.expect.push_back(be);
      }
    }
    b.scenarios.push_back(s);
  }
  return b;
}

std::string formatBaseline(const Baseline& b) {
  std::string s;
  s += "# Regression baseline of the case matrix (tests/regression, docs/sweeps.md).\n";
  s += "# Written by `dvio matrix --write-baseline`: regenerate it with scripts/regenerate-baseline.sh\n";
  s += "# rather than editing the numbers.  A case regresses when it used to succeed and now fails, or\n";
  s += "# when its xy_rmse (the paper's RMSE(X-Y) = (RMSE X + RMSE Y) / 2, m) exceeds the value here by\n";
  s += "# more than `tolerance` (a fraction; a scenario's own `tolerance` wins).  `cases: all` runs every\n";
  s += "# configs/caseNN.yaml.  A scenario with `data:` runs on those recordings (paths relative to this\n";
  s += "# file's folder; skipped where they are absent); `n/a`: the case does not apply to them; a failed\n";
  s += "# case's `fail_time` regresses when it fails earlier by more than the tolerance.\n";
  s += fmt::format("tolerance: {:g}\n", b.tolerance);
  s += "scenarios:\n";
  for (const auto& sc : b.scenarios) {
    s += fmt::format("  {}:\n", sc.name);
    if (!sc.data.empty()) {
      s += "    data: [";
      for (std::size_t i = 0; i < sc.data.size(); ++i) s += (i ? ", " : "") + sc.data[i];
      s += "]\n";
    } else {
      s += fmt::format("    seeds: \"{}\"\n", sc.seeds);
      s += fmt::format("    duration: {:g}\n", sc.duration);
      if (!sc.camera.empty()) s += fmt::format("    camera: {}\n", sc.camera);
    }
    if (std::isfinite(sc.tolerance)) s += fmt::format("    tolerance: {:g}\n", sc.tolerance);
    if (sc.all_cases) {
      s += "    cases: all\n";
    } else {
      s += "    cases: [";
      for (std::size_t i = 0; i < sc.cases.size(); ++i) s += (i ? ", " : "") + sc.cases[i];
      s += "]\n";
    }
    if (sc.timeout > 0.0) s += fmt::format("    timeout: {:g}\n", sc.timeout);
    if (sc.expect.empty()) {
      s += "    expect: {}\n";
      continue;
    }
    s += "    expect:\n";
    for (const auto& e : sc.expect) {
      if (e.ok)
        s += fmt::format("      {}: {{ status: ok, xy_rmse: {:.6f}, planar_rmse: {:.6f} }}\n", e.name, e.xy_rmse,
                         e.planar_rmse);
      else
        s += !e.not_applicable && std::isfinite(e.fail_time)
                 ? fmt::format("      {}: {{ status: failed, fail_time: {:.2f} }}\n", e.name, e.fail_time)
                 : fmt::format("      {}: {{ status: {} }}\n", e.name, e.not_applicable ? "n/a" : "failed");
    }
  }
  return s;
}

std::string BaselineCheck::report(const std::string& scenario) const {
  std::string s;
  for (const auto& r : regressions) s += fmt::format("  REGRESSION ({}): {}\n", scenario, r);
  for (const auto& n : notes) s += fmt::format("  note ({}): {}\n", scenario, n);
  s += passed() ? fmt::format("baseline '{}': no regression.\n", scenario)
                : fmt::format("baseline '{}': {} regression(s).\n", scenario, regressions.size());
  return s;
}

BaselineCheck compareWithBaseline(const std::vector<CaseResult>& results, const BaselineScenario& scenario,
                                  double tolerance) {
  BaselineCheck c;
  const std::string regen = "run scripts/regenerate-baseline.sh to record it";
  for (const auto& r : results) {
    const BaselineEntry* e = scenario.find(r.name);
    if (!e) {
      c.notes.push_back(
          r.succeeded()          ? fmt::format("{} has no baseline yet (XY RMSE {:.3f} m); {}.", r.name, r.xy_paper, regen)
          : r.allNotApplicable() ? fmt::format("{} has no baseline yet and does not apply here ({}); {}.", r.name,
                                               r.not_applicable_reason, regen)
                                 : fmt::format("{} has no baseline yet and failed ({}); {}.", r.name, r.first_failure,
                                               regen));
      continue;
    }
    // Not applicable, now or then: a case that used to succeed and no longer applies has lost
    // its recordings (a regression); the other changes are notes.
    if (r.allNotApplicable() || e->not_applicable) {
      if (r.allNotApplicable() && e->ok)
        c.regressions.push_back(fmt::format("{} used to succeed (XY RMSE {:.3f} m) and now does not apply: {}.",
                                            r.name, e->xy_rmse, r.not_applicable_reason));
      else if (r.allNotApplicable() && !e->not_applicable)
        c.notes.push_back(fmt::format("{} now does not apply ({}) where the baseline has it failing; {}.", r.name,
                                      r.not_applicable_reason, regen));
      else if (!r.allNotApplicable())
        c.notes.push_back(fmt::format("{} now runs ({}) where the baseline has it not applicable; {}.", r.name,
                                      r.succeeded() ? fmt::format("XY RMSE {:.3f} m", r.xy_paper) : r.first_failure,
                                      regen));
      continue;
    }
    if (e->ok && !r.succeeded()) {
      c.regressions.push_back(
          fmt::format("{} used to succeed (XY RMSE {:.3f} m) and now fails: {}.", r.name, e->xy_rmse, r.first_failure));
      continue;
    }
    if (!e->ok) {
      if (r.succeeded()) {
        c.notes.push_back(fmt::format("{} now succeeds (XY RMSE {:.3f} m) where the baseline has it failing; {}.",
                                      r.name, r.xy_paper, regen));
      } else if (std::isfinite(e->fail_time) && std::isfinite(r.first_fail_time) &&
                 r.first_fail_time < e->fail_time * (1.0 - tolerance)) {
        // A case known to fail here (a VIO whose images end) that now gives up sooner.
        c.regressions.push_back(fmt::format(
            "{} fails at t = {:.2f} s, {:.0f} % earlier than the baseline's {:.2f} s (more than the {:.0f} % allowed): "
            "{}.",
            r.name, r.first_fail_time, 100.0 * (1.0 - r.first_fail_time / e->fail_time), e->fail_time,
            100.0 * tolerance, r.first_failure));
      }
      continue;
    }
    const double limit = e->xy_rmse * (1.0 + tolerance);
    const double change = e->xy_rmse > 0.0 ? (r.xy_paper - e->xy_rmse) / e->xy_rmse : 0.0;
    if (!(r.xy_paper <= limit)) {
      c.regressions.push_back(fmt::format(
          "{}: XY RMSE {:.3f} m exceeds the baseline {:.3f} m by {:.0f} % (more than the {:.0f} % allowed).", r.name,
          r.xy_paper, e->xy_rmse, 100.0 * change, 100.0 * tolerance));
    } else if (change < -tolerance) {
      c.notes.push_back(fmt::format("{}: XY RMSE {:.3f} m is {:.0f} % better than the baseline {:.3f} m; {}.", r.name,
                                    r.xy_paper, -100.0 * change, e->xy_rmse, regen));
    }
  }
  for (const auto& e : scenario.expect) {
    bool ran = false;
    for (const auto& r : results) ran = ran || r.name == e.name;
    if (!ran) c.notes.push_back(fmt::format("{} is in the baseline but was not run.", e.name));
  }
  return c;
}

std::vector<BaselineEntry> baselineEntries(const std::vector<CaseResult>& results) {
  std::vector<BaselineEntry> out;
  for (const auto& r : results) {
    BaselineEntry e;
    e.name = r.name;
    e.not_applicable = r.allNotApplicable();
    e.ok = r.succeeded() && std::isfinite(r.xy_paper);
    if (!e.ok && !e.not_applicable) e.fail_time = r.first_fail_time;
    if (e.ok) {
      e.xy_rmse = r.xy_paper;
      e.planar_rmse = r.rmse_planar;
    }
    out.push_back(e);
  }
  return out;
}

}  // namespace dvio::app
