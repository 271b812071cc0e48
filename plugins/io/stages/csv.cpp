// io.csv: writes any message stream whose type declares its fields (MessageTraits<T>::fields) as CSV, quoted as
// dichflow/csv.hpp reads it back (libs/csv).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <dichflow/csv.hpp>
#include <dichflow/log.hpp>
#include <dichflow/message.hpp>

#include "io/io_util.hpp"
#include "stages.hpp"

namespace fs = std::filesystem;

namespace dichflow::io {
namespace {

// Collects one message's fields as (name, text) pairs.
class Row : public FieldSink {
 public:
  void number(std::string_view n, double v) override { add(n, format_number(v)); }
  void integer(std::string_view n, std::int64_t v) override { add(n, std::to_string(v)); }
  void text(std::string_view n, std::string_view v) override { add(n, csv::quote(v)); }
  std::vector<std::string> names, values;

 private:
  void add(std::string_view n, std::string v) {
    names.emplace_back(n);
    values.push_back(std::move(v));
  }
};

class CsvSink : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.csv",
                "Writes a message stream as CSV: columns frame, stamp (from the message header), then the message type's declared "
                "fields in their order (a field named frame or stamp becomes msg_frame / msg_stamp); one row per message, flushed");
    s.sink().any_input("in", "any message type that declares fields (e.g. dichflow.Odometry, dichflow.VelocityCommand, record.RecordRow)");
    s.required<std::string>("path", "output CSV file (replaced; its directory is created when missing)").path();
    s.param<bool>("header", true, "write the header line (field names of the first message)");
    return s;
  }
  void configure(const Config& c) override {
    path_ = c.get<std::string>("path");
    header_ = c.get<bool>("header");
  }
  void start() override {
    const fs::path parent = fs::path(path_).parent_path();
    std::error_code ec;
    if (!parent.empty()) fs::create_directories(parent, ec);
    file_ = std::fopen(path_.c_str(), "w");
    if (!file_) throw std::runtime_error("io.csv: cannot create " + path_ + ": " + std::strerror(errno));
  }
  void process(ProcessContext& ctx) override {
    const Message& m = ctx.input("in");
    if (!m.type() || !m.type()->fields)
      throw std::runtime_error("io.csv: message type " + std::string(m.type_name()) +
                               " declares no fields (give its MessageTraits a static fields() function) - nothing to write to " + path_);
    Row row;
    m.type()->fields(row, m.raw());
    for (auto& n : row.names)
      if (n == "frame" || n == "stamp") n = "msg_" + n;
    if (names_.empty()) {
      names_ = row.names;
      type_ = std::string(m.type_name());
      if (header_) {
        std::string line = "frame,stamp";
        for (auto& n : names_) (line += ',') += csv::quote(n);
        write_line(line);
      }
    } else if (row.names != names_) {
      throw std::runtime_error("io.csv: frame " + std::to_string(ctx.header().frame) + " brings a " + std::string(m.type_name()) +
                               " with other fields than the first message (" + type_ + "); one CSV file holds one kind of row");
    }
    std::string line = std::to_string(ctx.header().frame) + "," + format_number(ctx.header().stamp);
    for (auto& v : row.values) line += "," + v;
    write_line(line);
  }
  void stop() override {
    if (file_) std::fclose(file_);
    file_ = nullptr;
  }

 private:
  void write_line(const std::string& line) {
    // One write and a flush per row: a killed process leaves every complete row in the file.
    const std::string l = line + "\n";
    if (std::fwrite(l.data(), 1, l.size(), file_) != l.size() || std::fflush(file_) != 0)
      throw std::runtime_error("io.csv: write to " + path_ + " failed: " + std::strerror(errno));
  }
  std::string path_, type_;
  bool header_ = true;
  std::FILE* file_ = nullptr;
  std::vector<std::string> names_;
};

}  // namespace

void register_csv(PluginRegistrar& r) { r.stage<CsvSink>(); }

}  // namespace dichflow::io
