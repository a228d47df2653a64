// Test-only shared library that is not a dvio plugin at all.
extern "C" __attribute__((visibility("default"))) int not_a_plugin() { return 1; }
