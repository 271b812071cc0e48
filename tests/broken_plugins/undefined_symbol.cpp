// A plugin that needs a function nobody provides (as when built against another library version).
#include <dichflow/plugin.hpp>
namespace vanished {
int helper(int);  // declared, never defined: dlopen(RTLD_NOW) must fail and name it
}
DICHFLOW_PLUGIN(r, "undefined_symbol", "1.0", "needs vanished::helper") { (void)vanished::helper(1); }
