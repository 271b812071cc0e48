// libypspur's C entry points, resolved with dlsym (private to tfrog_client).
#pragma once

#include <string>

namespace dichflow::tfrog::detail {

/// YP_get_parameter ids (YP-Spur's ypparam.h).
inline constexpr int kParamMaxVel = 20;
inline constexpr int kParamMaxW = 21;
inline constexpr int kParamMaxAccV = 22;
inline constexpr int kParamMaxAccW = 23;

struct YpSpurApi {
  void* handle = nullptr;
  std::string file;  ///< what was dlopen()ed

  int (*initex)(int msq_key) = nullptr;
  int (*vel)(double v, double w) = nullptr;
  int (*set_vel)(double) = nullptr;
  int (*set_angvel)(double) = nullptr;
  int (*set_accel)(double) = nullptr;
  int (*set_angaccel)(double) = nullptr;
  int (*stop)() = nullptr;
  int (*free_wheels)() = nullptr;
  int (*freeze)() = nullptr;
  int (*unfreeze)() = nullptr;
  int (*set_pos)(int cs, double x, double y, double th) = nullptr;
  double (*get_pos)(int cs, double* x, double* y, double* th) = nullptr;
  double (*get_vel)(double* v, double* w) = nullptr;
  int (*get_error_state)() = nullptr;
  int (*get_parameter)(int id, double* value) = nullptr;

  YpSpurApi() = default;
  YpSpurApi(const YpSpurApi&) = delete;
  YpSpurApi& operator=(const YpSpurApi&) = delete;
  ~YpSpurApi();
};

/// dlopen + dlsym every entry point. path: empty (try libypspur.so.14 then libypspur.so), a file, or a
/// directory containing libypspur.so. Throws LibraryError with the file, dlerror() and what to do.
void load_ypspur(YpSpurApi& api, const std::string& path);

}  // namespace dichflow::tfrog::detail
