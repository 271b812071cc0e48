#include "sim/route_io.hpp"

#include <yaml-cpp/yaml.h>

#include <dichflow/csv.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace dichflow::sim {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(trim(cur));
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

// Strict number parse: the whole cell must be a finite number.
bool to_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno == 0 && std::isfinite(out);
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::vector<Vec2> waypoints_from_yaml(const YAML::Node& root, const std::string& path) {
  YAML::Node seq = root;
  if (root.IsMap()) {
    if (!root["waypoints"]) throw std::runtime_error(path + ": expected a list of [x, y] pairs or a mapping with key 'waypoints'");
    seq = root["waypoints"];
  }
  if (!seq.IsSequence()) throw std::runtime_error(path + ": 'waypoints' must be a list of [x, y] pairs");
  std::vector<Vec2> out;
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const YAML::Node& p = seq[i];
    const int line = p.Mark().line + 1;
    if (!p.IsSequence() || p.size() != 2)
      throw std::runtime_error(path + ":" + std::to_string(line) + ": waypoint " + std::to_string(i + 1) + " must be a pair [x, y]");
    double xy[2];
    for (int k = 0; k < 2; ++k)
      if (!p[k].IsScalar() || !to_double(p[k].Scalar(), xy[k]))
        throw std::runtime_error(path + ":" + std::to_string(line) + ": waypoint " + std::to_string(i + 1) + ": '" +
                                 (p[k].IsScalar() ? p[k].Scalar() : std::string("(not a scalar)")) + "' is not a number");
    out.push_back({xy[0], xy[1]});
  }
  return out;
}

}  // namespace

std::vector<Vec2> parse_waypoints(const std::string& text) {
  std::vector<Vec2> out;
  auto items = split(text, ';');
  if (!items.empty() && items.back().empty()) items.pop_back();  // trailing ';'
  for (std::size_t i = 0; i < items.size(); ++i) {
    const std::string where = "waypoint " + std::to_string(i + 1) + " ('" + items[i] + "')";
    auto xy = split(items[i], ',');
    if (xy.size() != 2) throw std::invalid_argument(where + ": expected 'x,y' (items are separated by ';')");
    Vec2 p;
    if (!to_double(xy[0], p.x)) throw std::invalid_argument(where + ": '" + xy[0] + "' is not a number");
    if (!to_double(xy[1], p.y)) throw std::invalid_argument(where + ": '" + xy[1] + "' is not a number");
    out.push_back(p);
  }
  if (out.empty()) throw std::invalid_argument("no waypoints given; expected 'x1,y1; x2,y2; ...'");
  return out;
}

std::vector<Vec2> load_waypoints(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the waypoint file");
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  if (ext == ".yaml" || ext == ".yml") {
    YAML::Node root;
    try {
      root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
    return waypoints_from_yaml(root, path);
  }
  // CSV: "x,y" rows, an optional x,y header, '#' comments (whole lines, or after the numbers).
  dichflow::csv::Reader csv(in, path, {.comments = true, .trim = true});
  std::vector<Vec2> out;
  std::vector<std::string> cells;
  bool first_content = true;
  while (csv.next(cells)) {
    if (auto hash = cells.back().find('#'); hash != std::string::npos) cells.back() = trim(cells.back().substr(0, hash));
    if (cells.size() == 1 && cells[0].empty()) continue;  // a comment after blanks
    const bool header = first_content && cells.size() == 2 && lower(cells[0]) == "x" && lower(cells[1]) == "y";
    first_content = false;
    if (header) continue;
    Vec2 p;
    if (cells.size() != 2 || !to_double(cells[0], p.x) || !to_double(cells[1], p.y))
      throw std::runtime_error(csv.where() + ": expected 'x,y' (two numbers), got '" + dichflow::csv::join(cells) + "'");
    out.push_back(p);
  }
  if (out.empty()) throw std::runtime_error(path + ": no waypoints in the file");
  return out;
}

TeachPoses load_teach_poses(const std::string& path_in, const std::string& columns) {
  std::string path = path_in;
  if (std::filesystem::is_directory(path)) path = (std::filesystem::path(path) / "frames.csv").string();
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the teach pose table");
  dichflow::csv::Reader csv(in, path, {.comments = true, .trim = true});
  std::vector<std::string> header, cells;
  if (!csv.next(header)) throw std::runtime_error(path + ": empty file (expected a header row such as frame,x,y,theta)");
  auto find = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (lower(header[i]) == name) return static_cast<int>(i);
    return -1;
  };
  static const std::vector<std::pair<std::string, std::string>> kinds{{"plain", ""}, {"true", "true_"}, {"gt", "gt_"}, {"odom", "odom_"}};
  int cx = -1, cy = -1, ct = -1;
  std::string used;
  for (auto& [kind, prefix] : kinds) {
    if (columns != "auto" && columns != kind) continue;
    cx = find(prefix + "x"), cy = find(prefix + "y"), ct = find(prefix + "theta");
    if (cx >= 0 && cy >= 0 && ct >= 0) {
      used = prefix + "x," + prefix + "y," + prefix + "theta";
      break;
    }
  }
  if (columns != "auto" && std::none_of(kinds.begin(), kinds.end(), [&](auto& k) { return k.first == columns; }))
    throw std::invalid_argument("teach pose columns '" + columns + "': expected auto, plain, true, gt or odom");
  if (used.empty()) {
    std::string have;
    for (auto& h : header) have += (have.empty() ? "" : ",") + h;
    throw std::runtime_error(csv.where() + ": no pose columns " +
                             (columns == "auto" ? std::string("(looked for x,y,theta / true_x,... / gt_x,... / odom_x,odom_y,odom_theta)")
                                                : "for columns=" + columns) +
                             " in the header '" + have + "'");
  }
  int cf = find("frame");
  if (cf < 0) cf = find("frame_number");
  TeachPoses out;
  out.columns = used;
  while (csv.next(cells)) {
    const int need = std::max({cx, cy, ct, cf});
    if (static_cast<int>(cells.size()) <= need)
      throw std::runtime_error(csv.where() + ": " + std::to_string(cells.size()) + " cells, the header has " +
                               std::to_string(header.size()));
    Pose2D p;
    const std::pair<int, double*> want[] = {{cx, &p.x}, {cy, &p.y}, {ct, &p.theta}};
    for (auto [c, dst] : want)
      if (!to_double(cells[c], *dst))
        throw std::runtime_error(csv.where() + ": column '" + header[c] + "': '" + cells[c] + "' is not a number");
    std::int64_t frame = static_cast<std::int64_t>(out.poses.size());
    if (cf >= 0) {
      double f = 0;
      if (!to_double(cells[cf], f) || f != std::floor(f))
        throw std::runtime_error(csv.where() + ": column '" + header[cf] + "': '" + cells[cf] + "' is not a frame number");
      frame = static_cast<std::int64_t>(f);
    }
    out.frames.push_back(frame);
    out.poses.push_back(p);
  }
  if (out.poses.empty()) throw std::runtime_error(path + ": the table has a header but no rows");
  return out;
}

}  // namespace dichflow::sim
