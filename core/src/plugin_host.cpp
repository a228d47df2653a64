#include "dvio/runtime/plugin_host.hpp"

#include <fmt/format.h>

#include <new>
#include <set>

#include "dvio/error.hpp"

namespace dvio {

void rethrowFromPlugin(const char* context) {
  try {
    throw;
  } catch (const RunError& e) {
    throw RunError(e.time, std::string(e.reason));
  } catch (const UsageError& e) {
    throw UsageError(std::string(e.what()));
  } catch (const NotApplicableError& e) {
    throw NotApplicableError(std::string(e.what()), std::string(e.reason));
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()));
  } catch (const Error& e) {
    throw Error(std::string(e.what()));
  } catch (const std::bad_alloc&) {
    throw std::bad_alloc();
  } catch (const std::exception& e) {
    throw Error(context ? fmt::format("{}: {}", context, e.what()) : std::string(e.what()));
  }
}

PluginHost::PluginHost(const RunConfig& cfg) : loader_(cfg.plugin_path) {
  behindPluginBoundary([&] { load(cfg); });
}

void PluginHost::load(const RunConfig& cfg) {
  // A plugin that cannot be loaded is named where the config asks for it.
  auto create = [&](const std::string& type, const ConfigNode& where) {
    try {
      return loader_.create(type);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", where.where(), e.what()));
    }
  };
  for (const auto& pc : cfg.plugins) {
    auto p = create(pc.type, pc.section);
    p->setInstanceName(pc.instance);
    ParamSchema schema;
    p->declare(schema);
    // A --set of a bare key (no plugin named) reaches every plugin that declares it.
    ConfigNode section = pc.section;
    for (const auto& [key, value] : cfg.broadcast_params)
      if (schema.find(key) && !section.find(key)) section.set(key, parseConfigText(value, "command line (" + key + ")"));
    params_.push_back(validateParams(schema, &section, "plugins." + pc.instance, pc.instance, cfg.root));
    plugins_.push_back(p);
    if (ClonePolicy* cp = p->asClonePolicy()) {
      if (clone_policy_)
        throw InputError(fmt::format("{}: two clone policies are configured ('{}' and an earlier one); keep one.",
                                     pc.section.where(), pc.instance));
      clone_policy_ = cp;
    }
    if (FeatureRefiner* fr = p->asFeatureRefiner()) refiners_.push_back(fr);
    if (p->asInitializer())
      throw InputError(fmt::format("{}: '{}' is an initializer; configure it under 'init:' instead of 'plugins:'.",
                                   pc.section.where(), pc.instance));
  }
  if (cfg.init.type.empty()) return;
  init_plugin_ = create(cfg.init.type, cfg.init.section);
  init_plugin_->setInstanceName("init");
  if (!init_plugin_->asInitializer())
    throw InputError(fmt::format("{}: init.type '{}' is not an initializer plugin.", cfg.init.section.where(),
                                 cfg.init.type));
  ParamSchema schema;
  init_plugin_->declare(schema);
  init_params_ = validateParams(schema, &cfg.init.section, "init", "init", cfg.root);
}

void PluginHost::configure(Kernel& kernel) {
  behindPluginBoundary(
      [&] {
        if (init_plugin_) init_plugin_->configure(init_params_, kernel);
        for (size_t i = 0; i < plugins_.size(); ++i) plugins_[i]->configure(params_[i], kernel);
      },
      "a plugin failed while being configured");
}

void PluginHost::bind(Kernel& kernel) {
  behindPluginBoundary(
      [&] {
        if (init_plugin_) init_plugin_->bind(kernel);
        for (auto& p : plugins_) p->bind(kernel);
      },
      "a plugin failed while binding");
}

void PluginHost::finish(Kernel& kernel, bool after_failure) {
  for (auto& p : plugins_) {
    if (!after_failure) {
      behindPluginBoundary([&] { p->finish(kernel); });
      continue;
    }
    try {
      behindPluginBoundary([&] { p->finish(kernel); });
    } catch (const std::exception& e) {
      kernel.logger().log(LogLevel::Debug, p->instanceName(),
                          fmt::format("no statistics after the failure: {}", e.what()));
    }
  }
}

}  // namespace dvio
