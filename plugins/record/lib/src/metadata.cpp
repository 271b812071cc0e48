#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <fcntl.h>
#include <sys/stat.h>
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

int open_regular(const std::string& path, const std::string& record_dir, std::uint64_t max_bytes, std::uint64_t* size_out) {
  const std::string name = std::filesystem::path(path).filename().string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) throw RecordError(ErrorKind::MissingFile, "record '" + record_dir + "': " + name + " is missing");
    throw_errno("record '" + record_dir + "': cannot open " + name);
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int saved = errno;
    ::close(fd);
    errno = saved;
    throw_errno("record '" + record_dir + "': cannot stat " + name);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    const char* kind = S_ISDIR(st.st_mode) ? "a directory" : S_ISFIFO(st.st_mode) ? "a FIFO (named pipe)"
                       : S_ISCHR(st.st_mode) ? "a character device" : S_ISBLK(st.st_mode) ? "a block device"
                       : S_ISSOCK(st.st_mode) ? "a socket" : "not a file";
    throw RecordError(ErrorKind::BadMetadata, "record '" + record_dir + "': " + name + " is " + kind +
                                                  ", not a regular file (a record is a directory of three regular files: "
                                                  "record.yaml, frames.bin, frames.csv)");
  }
  if (max_bytes > 0 && static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw RecordError(ErrorKind::BadMetadata, "record '" + record_dir + "': " + name + " has " + std::to_string(st.st_size) +
                                                  " bytes, more than such a file can hold (" + std::to_string(max_bytes) +
                                                  "): is it the right file?");
  }
  // Back to blocking reads: O_NONBLOCK only had to keep the open itself from waiting.
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  if (size_out) *size_out = static_cast<std::uint64_t>(st.st_size);
  return fd;
}

std::string read_regular(const std::string& path, const std::string& record_dir, std::uint64_t max_bytes) {
  std::uint64_t size = 0;
  const int fd = open_regular(path, record_dir, max_bytes, &size);
  std::string text(static_cast<std::size_t>(size), '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int saved = errno;
      ::close(fd);
      errno = saved;
      throw_errno("record '" + record_dir + "': cannot read " + std::filesystem::path(path).filename().string());
    }
    if (n == 0) break;  // shrank while read: what is there is what counts
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  text.resize(got);
  return text;
}

bool valid_cv_type(std::uint32_t type) {
  return type < 512 && CV_MAT_DEPTH(static_cast<int>(type)) <= CV_16F && CV_MAT_CN(static_cast<int>(type)) <= 4 &&
         type == static_cast<std::uint32_t>(CV_MAKETYPE(CV_MAT_DEPTH(static_cast<int>(type)), CV_MAT_CN(static_cast<int>(type))));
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
  // The writer's record.yaml is under 1 kB plus the parameters; 1 MB is far beyond any real one.
  const std::string text = read_regular(path, dir, 1u << 20);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw RecordError(ErrorKind::BadMetadata, path + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw RecordError(ErrorKind::BadMetadata, path + ": top level is not a map");

  Metadata meta;
  // `format` names what the file is: a record.yaml of anything else must not be read as a teach record.
  if (!root["format"]) {
    throw RecordError(ErrorKind::BadMetadata, path + ": field 'format' is missing (a teach record's record.yaml says "
                                                     "`format: dichflow-record`)");
  }
  if (const std::string format = get_field<std::string>(root, path, "format"); format != "dichflow-record") {
    throw RecordError(ErrorKind::BadMetadata, path + ": format is '" + format + "', not 'dichflow-record': not a teach record");
  }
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
    for (const auto& kv : params) {
      if (!kv.first.IsScalar() || !kv.second.IsScalar())
        throw RecordError(ErrorKind::BadMetadata, path + ": 'parameters' must map names to single values");
      meta.parameters[kv.first.Scalar()] = kv.second.Scalar();
    }
  }
  if (meta.width < 0 || meta.height < 0 || meta.width > static_cast<int>(kMaxDimension) || meta.height > static_cast<int>(kMaxDimension)) {
    throw RecordError(ErrorKind::BadMetadata, path + ": width/height " + std::to_string(meta.width) + "x" + std::to_string(meta.height) +
                                                  " out of range (0 to " + std::to_string(kMaxDimension) + ")");
  }
  if ((meta.width == 0) != (meta.height == 0)) {
    throw RecordError(ErrorKind::BadMetadata, path + ": width " + std::to_string(meta.width) + " with height " +
                                                  std::to_string(meta.height) + " (both are 0 only before the first frame)");
  }
  if (!(meta.fps >= 0) || !std::isfinite(meta.fps)) {
    throw RecordError(ErrorKind::BadMetadata, path + ": fps " + std::to_string(meta.fps) + " is not a rate (0 = unknown)");
  }
  return meta;
}

}  // namespace dichflow::record::detail
