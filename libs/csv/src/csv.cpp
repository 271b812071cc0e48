#include "dichflow/csv.hpp"

#include <fstream>
#include <istream>

namespace dichflow::csv {

namespace {

bool blank(char c) { return c == ' ' || c == '\t'; }

}  // namespace

std::string quote(std::string_view field) {
  const bool needed = field.find_first_of(",\"\r\n") != std::string_view::npos ||
                      (!field.empty() && (blank(field.front()) || blank(field.back()) || field.front() == '#'));
  if (!needed) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

std::string join(const std::vector<std::string>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i) out += ',';
    out += quote(fields[i]);
  }
  return out;
}

Reader::Reader(std::istream& in, std::string name, Options options) : in_(&in), name_(std::move(name)), options_(options) {}

Reader Reader::open(const std::string& path, Options options) {
  auto file = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*file) throw std::runtime_error("cannot open " + path);
  Reader r(*file, path, options);
  r.owned_ = std::move(file);
  return r;
}

Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;
Reader::~Reader() = default;

std::string Reader::where() const { return name_ + ":" + std::to_string(record_line_); }

bool Reader::next(std::vector<std::string>& fields) {
  fields.clear();
  // Find the record's first line.
  for (;;) {
    if (!std::getline(*in_, text_)) return false;
    ++line_;
    const bool empty = text_.empty() || text_ == "\r";
    if (empty && options_.skip_blank_lines) continue;
    if (options_.comments && !text_.empty() && text_[0] == '#') continue;
    break;
  }
  record_line_ = line_;
  enum class State { Start, Plain, Quoted, Closed } state = State::Start;
  std::string field;
  auto fail = [&](const std::string& what) {
    throw ParseError(name_ + ":" + std::to_string(line_) + ": field " + std::to_string(fields.size() + 1) + ": " + what);
  };
  auto finish = [&] {
    if (state == State::Plain && options_.trim)
      while (!field.empty() && blank(field.back())) field.pop_back();
    fields.push_back(std::move(field));
    field.clear();
    state = State::Start;
  };
  std::size_t i = 0;
  for (;;) {
    if (i == text_.size()) {
      if (state != State::Quoted) break;
      // A line break inside quotes belongs to the field.
      if (!std::getline(*in_, text_))
        throw ParseError(name_ + ":" + std::to_string(record_line_) + ": field " + std::to_string(fields.size() + 1) +
                         ": the quote opened here is never closed (the file ends inside it; a quote inside a quoted field is written \"\")");
      ++line_;
      field += '\n';
      i = 0;
      continue;
    }
    const char c = text_[i++];
    // The CR of a CRLF line end, outside quotes, ends the line like the LF.
    if (c == '\r' && i == text_.size() && state != State::Quoted) break;
    switch (state) {
      case State::Start:
        if (c == '"') state = State::Quoted;
        else if (c == ',') finish();
        else if (!(options_.trim && blank(c))) field += c, state = State::Plain;
        break;
      case State::Plain:
        if (c == ',') finish();
        else if (c == '"') fail("a quote inside an unquoted field ('" + field + "\"...'): quote the whole field and double the quotes inside (\"a\"\"b\")");
        else field += c;
        break;
      case State::Quoted:
        if (c != '"') field += c;
        else if (i < text_.size() && text_[i] == '"') field += '"', ++i;
        else state = State::Closed;
        break;
      case State::Closed:
        if (c == ',') finish();
        else if (!(options_.trim && blank(c)))
          fail("'" + std::string(1, c) + "' after the closing quote of \"" + field + "\": a field ends at its closing quote (a quote inside is written \"\")");
        break;
    }
  }
  finish();
  return true;
}

int column(const std::vector<std::string>& header, std::string_view name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

}  // namespace dichflow::csv
