// Internal: learning the types of plugin files out of process, with dichflow-plugin-scanner (like GStreamer's
// gst-plugin-scanner).
//
// A graph load must open every plugin file the types cache does not know, to learn its types. dlclose does not
// unmap the libraries a plugin pulls in (OpenCV, Qt, FFmpeg), so doing that in-process costs their memory for the
// whole run. The scanner opens those files in a child process instead; the engine then opens only the ones the
// graph needs. A plugin that crashes while loading takes the scanner down, not the engine.
//
// Protocol (stdout of `dichflow-plugin-scanner FILE...`, one line each, fields separated by tabs):
//   dichflow-plugin-scanner v1 <TAB> <engine_identity()>   the engine library the scanner runs with
//   scanning <TAB> FILE                                     before opening FILE, so that a crash names it
//   ok <TAB> FILE <TAB> NAME <TAB> STAGES <TAB> RESOURCES   types comma-separated
//   failed <TAB> FILE <TAB> MESSAGE                         the in-process loader's message, on one line
//   end                                                     after the last file
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "plugin_cache.hpp"

namespace dichflow {

inline constexpr const char* kPluginScannerHeader = "dichflow-plugin-scanner v1";

struct ScanResults {
  std::map<std::string, CachedPlugin> loaded;   // by file as given: what it registers
  std::map<std::string, std::string> crashed;   // by file as given: why it must not be opened in this process
  // Any other file (it failed to load, timed out, or the scanner could not run or talked nonsense) is for the
  // in-process loader, which reports its failures as it always did.
};

// $DICHFLOW_PLUGIN_SCANNER if set (empty when "off" or "0"), else dichflow/dichflow-plugin-scanner next to the
// engine library (<prefix>/lib/dichflow/ installed, <build>/lib/dichflow/ in a build tree). Empty when absent.
std::filesystem::path plugin_scanner_path();

// Runs the scanner on `files` (again on the files after one that crashed it). Never throws; problems with the
// scanner itself are logged at debug level and leave the files to the in-process loader.
ScanResults scan_out_of_process(const std::filesystem::path& scanner, const std::vector<std::string>& files);

}  // namespace dichflow
