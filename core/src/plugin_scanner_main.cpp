// dichflow-plugin-scanner FILE...: loads each plugin file with the engine's own loader, in a fresh registry, and
// prints what it registers (protocol in plugin_scanner.hpp). The engine runs it for the plugin files its types
// cache does not know, so that their libraries are mapped into this short-lived process instead of the engine's.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "plugin_cache.hpp"
#include "plugin_scanner.hpp"
#include "registry.hpp"

namespace {

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  return s;
}

// What a protocol line (and the cache) can carry unambiguously; anything else is left to the in-process loader.
bool representable(const dichflow::PluginInfo& info) {
  if (info.name.empty() || info.name.find_first_of("\t\n\r") != std::string::npos) return false;
  for (auto* list : {&info.stages, &info.resources})
    for (auto& t : *list)
      if (t.empty() || t.find_first_of("\t\n\r,") != std::string::npos) return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  // The protocol gets a descriptor of its own; what plugins print to stdout while loading goes to stderr.
  const int protocol_fd = ::dup(STDOUT_FILENO);
  if (protocol_fd < 0 || ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) return 2;
  std::FILE* protocol = ::fdopen(protocol_fd, "w");
  if (!protocol) return 2;
  // Flushed at once: when a plugin crashes the process, the engine must know which one it was.
  auto say = [&](const std::string& line) {
    std::fputs((line + "\n").c_str(), protocol);
    std::fflush(protocol);
  };
  say(std::string(dichflow::kPluginScannerHeader) + "\t" + dichflow::engine_identity());
  for (int i = 1; i < argc; ++i) {
    const std::string file = argv[i];
    if (file.find_first_of("\t\n\r") != std::string::npos) continue;  // cannot be named in the protocol
    say("scanning\t" + file);
    dichflow::Registry registry;  // fresh: a type another file also provides must not count as a conflict here
    try {
      const dichflow::PluginInfo info = registry.load_file(file, "plugin scanner");
      if (representable(info))
        say("ok\t" + file + "\t" + info.name + "\t" + dichflow::join_fields(info.stages, ',') + "\t" + dichflow::join_fields(info.resources, ','));
      else
        say("failed\t" + file + "\tits name or a type name contains a tab, comma or line break");
    } catch (const std::exception& e) {
      say("failed\t" + file + "\t" + one_line(e.what()));
    } catch (...) {
      say("failed\t" + file + "\tan exception that is not a std::exception");
    }
  }
  say("end");
  // Without running the plugins' static destructors: their results are out, and some (Qt) are slow or crash.
  std::_Exit(0);
}
