// A plugin that crashes in a static initialiser, i.e. inside dlopen. Only ever loaded by the plugin scanner in
// the tests (tests/engine/plugin_test.cpp): loaded in-process, it would take the test program down.
#include <csignal>
#include <cstdio>

namespace {
[[maybe_unused]] const int crash_now = [] {
  std::fputs("crash_on_load: crashing in a static initialiser\n", stderr);
  std::raise(SIGSEGV);
  return 0;
}();
}  // namespace
