// Plugin loader: found through DVIO_PLUGIN_PATH, loaded, called; each error case has its message.
#include <gtest/gtest.h>

#include <cstdlib>

#include "dvio/error.hpp"
#include "dvio/runtime/plugin_loader.hpp"

using namespace dvio;

namespace {
const std::string kTestPluginDir = DVIO_TEST_BUILD_DIR "/test_plugins";

std::string errorOf(const std::string& name, PluginLoader& l) {
  try {
    l.create(name);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

class LoaderTest : public ::testing::Test {
 protected:
  void SetUp() override { setenv("DVIO_PLUGIN_PATH", kTestPluginDir.c_str(), 1); }
  void TearDown() override { unsetenv("DVIO_PLUGIN_PATH"); }
};
}  // namespace

TEST_F(LoaderTest, FindsThroughEnvironmentLoadsAndCalls) {
  PluginLoader loader;
  EXPECT_EQ(loader.searchPath().front(), kTestPluginDir);
  std::shared_ptr<Plugin> p = loader.create("testsensor");
  ASSERT_TRUE(p);
  const PluginInfo info = p->info();
  EXPECT_EQ(info.name, "testsensor");
  EXPECT_EQ(info.version, "9.8.7");
  ParamSchema s;
  p->declare(s);
  ASSERT_EQ(s.specs().size(), 5u);  // gain, time_shift, stream, also, fail_at
  EXPECT_EQ(s.specs()[0].name, "gain");
  bool found = false;
  for (const auto& l : loader.discover()) found = found || l.name == "testsensor";
  EXPECT_TRUE(found);
}

TEST_F(LoaderTest, PluginOutlivesTheLoader) {
  std::shared_ptr<Plugin> p;
  {
    PluginLoader loader;
    p = loader.create("testsensor");
  }
  // The library is still loaded: the virtual call below would crash otherwise.
  EXPECT_EQ(p->info().name, "testsensor");
  p.reset();
}

TEST_F(LoaderTest, UnknownPluginSaysWhereItLookedAndWhatItFound) {
  PluginLoader loader;
  const std::string e = errorOf("nosuchplugin", loader);
  EXPECT_NE(e.find("no plugin named 'nosuchplugin'"), std::string::npos) << e;
  EXPECT_NE(e.find(kTestPluginDir), std::string::npos) << e;
  EXPECT_NE(e.find("testsensor"), std::string::npos) << e;
}

TEST_F(LoaderTest, AbiMismatchIsRefusedWithBothVersions) {
  PluginLoader loader;
  const std::string e = errorOf("badabi", loader);
  // dvio 4.0 is SDK ABI 5; the test plugin is stamped 4, as a plugin built against dvio 3.x is.
  static_assert(DVIO_SDK_ABI_MAJOR == 5, "dvio 4.0 is SDK ABI 5: update the test plugin to the previous ABI");
  EXPECT_NE(e.find("built against dvio SDK ABI 4 "), std::string::npos) << e;
  EXPECT_NE(e.find("this dvio has SDK ABI 5"), std::string::npos) << e;
}

TEST_F(LoaderTest, LibraryWithoutFactoryOrStampHasItsOwnMessage) {
  PluginLoader loader;
  const std::string e = errorOf("nofactory", loader);
  EXPECT_NE(e.find("no factory symbol 'dvio_plugin_create'"), std::string::npos) << e;
  const std::string e2 = errorOf("nothing", loader);
  EXPECT_NE(e2.find("not a dvio plugin"), std::string::npos) << e2;
}

TEST_F(LoaderTest, ExceptionInConstructorIsReported) {
  PluginLoader loader;
  const std::string e = errorOf("throwing", loader);
  EXPECT_NE(e.find("threw while being constructed: the sensor driver is missing"), std::string::npos) << e;
}

TEST_F(LoaderTest, ConfigPathIsSearchedFirst) {
  PluginLoader loader({"/nonexistent/first"});
  EXPECT_EQ(loader.searchPath()[0], "/nonexistent/first");
  EXPECT_EQ(loader.searchPath()[1], kTestPluginDir);
}
