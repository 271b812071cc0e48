// Linked into every test program made by dichflow_add_gtest(): test runs keep the plugin types cache (see
// docs/architecture.md) in the build tree instead of the user's ~/.cache. Set before main(), so it also holds
// for the dichflow processes the tests start. (Not a CTest ENVIRONMENT property: gtest_discover_tests loses
// the list separators of multi-valued properties such as several LABELS, and the property after them.)
#include <cstdlib>

namespace {
const bool cache_dir_set = [] {
  ::setenv("DICHFLOW_CACHE_DIR", DICHFLOW_TEST_CACHE_DIR, /*overwrite=*/0);
  return true;
}();
}  // namespace
