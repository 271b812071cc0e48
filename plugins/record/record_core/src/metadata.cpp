#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <fcntl.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include "dichflow/record/record.hpp"
#include "format.hpp"

namespace dichflow::record::detail {

std::string iso8601_now_utc() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void throw_errno(const std::string& what) {
  throw RecordError(ErrorKind::Io, what + ": " + std::strerror(errno));
}

namespace {

std::string type_to_string(int type) {
  if (type < 0) return "unknown";
  return cv::typeToString(type);  // e.g. "CV_8UC3"
}

int type_from_string(const std::string& text) {
  if (text == "unknown") return -1;
  static const char* depths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  for (int d = 0; d < 8; ++d) {
    for (int cn = 1; cn <= 4; ++cn) {
      const int type = CV_MAKETYPE(d, cn);
      if (text == "CV_" + std::string(depths[d]) + "C" + std::to_string(cn)) return type;
    }
  }
  throw RecordError(ErrorKind::BadMetadata, "record.yaml: unknown pixel_type '" + text + "'");
}

template <typename T>
T get_field(const YAML::Node& root, const std::string& path, const char* key) {
  const YAML::Node node = root[key];
  if (!node) throw RecordError(ErrorKind::BadMetadata, path + ": field '" + key + "' is missing");
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw RecordError(ErrorKind::BadMetadata, path + ": field '" + key + "' has the wrong type");
  }
}

}  // namespace

void write_metadata_file(const std::string& dir, const Metadata& meta) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "dichflow-record";
  out << YAML::Key << "format_version" << YAML::Value << meta.format_version;
  out << YAML::Key << "created" << YAML::Value << YAML::DoubleQuoted << meta.created;
  out << YAML::Key << "camera" << YAML::Value << YAML::DoubleQuoted << meta.camera;
  out << YAML::Key << "width" << YAML::Value << meta.width;
  out << YAML::Key << "height" << YAML::Value << meta.height;
  out << YAML::Key << "pixel_type" << YAML::Value << type_to_string(meta.pixel_type);
  out << YAML::Key << "fps" << YAML::Value << meta.fps;
  out << YAML::Key << "software_version" << YAML::Value << YAML::DoubleQuoted << meta.software_version;
  out << YAML::Key << "frames_storage" << YAML::Value << to_string(meta.frames_storage);
  out << YAML::Key << "compression_level" << YAML::Value << meta.compression_level;
  out << YAML::Key << "frames_file" << YAML::Value << kFramesFile;
  out << YAML::Key << "table_file" << YAML::Value << kTableFile;
  out << YAML::Key << "parameters" << YAML::Value << YAML::BeginMap;
  for (const auto& [key, value] : meta.parameters) {
    out << YAML::Key << YAML::DoubleQuoted << key << YAML::Value << YAML::DoubleQuoted << value;
  }
  out << YAML::EndMap;
  out << YAML::EndMap;
  std::string text = out.c_str();
  text += '\n';

  const std::string final_path = join_path(dir, kMetaFile);
  const std::string tmp_path = final_path + ".tmp";
  const int fd = ::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw_errno("cannot create " + tmp_path);
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int saved = errno;
      ::close(fd);
      errno = saved;
      throw_errno("cannot write " + tmp_path);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) throw_errno("cannot flush " + tmp_path);
  if (std::rename(tmp_path.c_str(), final_path.c_str()) != 0) throw_errno("cannot rename " + tmp_path);
}

Metadata read_metadata_file(const std::string& dir) {
  const std::string path = join_path(dir, kMetaFile);
  if (!std::filesystem::exists(path)) {
    throw RecordError(ErrorKind::MissingFile, "record '" + dir + "': " + kMetaFile + " is missing");
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw RecordError(ErrorKind::BadMetadata, path + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw RecordError(ErrorKind::BadMetadata, path + ": top level is not a map");

  Metadata meta;
  meta.format_version = get_field<int>(root, path, "format_version");
  if (meta.format_version != kFormatVersion) {
    throw RecordError(ErrorKind::UnknownVersion,
                      path + ": format_version " + std::to_string(meta.format_version) +
                          " is not supported (this library reads version " +
                          std::to_string(kFormatVersion) + ")");
  }
  meta.created = get_field<std::string>(root, path, "created");
  meta.camera = get_field<std::string>(root, path, "camera");
  meta.width = get_field<int>(root, path, "width");
  meta.height = get_field<int>(root, path, "height");
  meta.pixel_type = type_from_string(get_field<std::string>(root, path, "pixel_type"));
  meta.fps = get_field<double>(root, path, "fps");
  meta.software_version = get_field<std::string>(root, path, "software_version");
  meta.frames_storage = frame_storage_from_string(get_field<std::string>(root, path, "frames_storage"));
  if (root["compression_level"]) meta.compression_level = get_field<int>(root, path, "compression_level");
  if (const YAML::Node params = root["parameters"]) {
    if (!params.IsMap()) throw RecordError(ErrorKind::BadMetadata, path + ": 'parameters' is not a map");
    for (const auto& kv : params) meta.parameters[kv.first.as<std::string>()] = kv.second.as<std::string>();
  }
  if (meta.width < 0 || meta.height < 0) {
    throw RecordError(ErrorKind::BadMetadata, path + ": negative width/height");
  }
  return meta;
}

}  // namespace dichflow::record::detail
