#include "ypspur_api.hpp"

#include <dlfcn.h>
#include <sys/stat.h>

#include <vector>

#include "dichflow/tfrog/client.hpp"

namespace dichflow::tfrog::detail {

namespace {

constexpr const char* kInstallHint =
    "install YP-Spur (https://github.com/openspur/yp-spur: cmake, make, sudo make install, sudo ldconfig) "
    "or set the tfrog library path parameter to libypspur.so or to the directory that holds it";

bool is_directory(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string last_dlerror() {
  const char* e = ::dlerror();
  return e ? e : "(no dlerror text)";
}

template <class Fn>
void resolve(YpSpurApi& api, Fn& slot, const char* name) {
  ::dlerror();  // clear
  void* sym = ::dlsym(api.handle, name);
  if (!sym) {
    const std::string err = last_dlerror();
    throw LibraryError("'" + api.file + "' was loaded but does not export " + name + " (dlerror: " + err +
                       "): it is not YP-Spur's client library or is too old; " + kInstallHint);
  }
  slot = reinterpret_cast<Fn>(sym);
}

}  // namespace

YpSpurApi::~YpSpurApi() {
  if (handle) ::dlclose(handle);
}

void load_ypspur(YpSpurApi& api, const std::string& path) {
  std::vector<std::string> candidates;
  if (path.empty()) {
    candidates = {"libypspur.so.14", "libypspur.so"};
  } else if (is_directory(path)) {
    candidates = {path + (path.back() == '/' ? "" : "/") + "libypspur.so"};
  } else {
    candidates = {path};
  }
  std::string tried;
  for (const auto& c : candidates) {
    // RTLD_NOW: a broken install fails here with a clear message instead of at the first call.
    void* h = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (h) {
      api.handle = h;
      api.file = c;
      break;
    }
    tried += (tried.empty() ? "" : "; ") + c + ": " + last_dlerror();
  }
  if (!api.handle) throw LibraryError("cannot load libypspur (" + tried + "); " + kInstallHint);

  try {
    resolve(api, api.initex, "YPSpur_initex");
    resolve(api, api.vel, "YPSpur_vel");
    resolve(api, api.set_vel, "YPSpur_set_vel");
    resolve(api, api.set_angvel, "YPSpur_set_angvel");
    resolve(api, api.set_accel, "YPSpur_set_accel");
    resolve(api, api.set_angaccel, "YPSpur_set_angaccel");
    resolve(api, api.stop, "YPSpur_stop");
    resolve(api, api.free_wheels, "YPSpur_free");
    resolve(api, api.freeze, "YPSpur_freeze");
    resolve(api, api.unfreeze, "YPSpur_unfreeze");
    resolve(api, api.set_pos, "YPSpur_set_pos");
    resolve(api, api.get_pos, "YPSpur_get_pos");
    resolve(api, api.get_vel, "YPSpur_get_vel");
    resolve(api, api.get_error_state, "YP_get_error_state");
    resolve(api, api.get_parameter, "YP_get_parameter");
  } catch (...) {
    ::dlclose(api.handle);
    api.handle = nullptr;
    throw;
  }
}

}  // namespace dichflow::tfrog::detail
