// CSV as io.csv writes it (RFC 4180): fields separated by commas, a field holding a comma, a quote, a line break
// or surrounding blanks is quoted with the quotes inside doubled. One reader for every CSV file the project
// reads (ground truth, teach commands, pose tables, results tables), so that what io.csv writes reads back.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace dichflow::csv {

// The field as it must be written: unchanged when plain, else quoted ("a,b" -> "\"a,b\"", a"b -> "a""b").
// Also quotes a field that starts or ends with a blank or starts with '#', so that a reader that trims blanks
// or skips comment lines reads it back as written.
std::string quote(std::string_view field);
// The fields quoted as needed and joined with commas (no line break).
std::string join(const std::vector<std::string>& fields);

// Bad CSV: the message is "NAME:LINE: what is wrong (what would be right)".
class ParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Options {
  bool skip_blank_lines = true;  // an empty line is no record (RFC 4180 would make it one empty field)
  bool comments = false;         // a line whose first character is '#' is no record
  bool trim = false;             // blanks (space, tab) around an unquoted field, or around a quoted one, are dropped
};

class Reader {
 public:
  // Reads `in` (kept by reference); `name` (a file name) starts every error message.
  Reader(std::istream& in, std::string name, Options options = {});
  // Opens `path`; throws std::runtime_error naming it when it cannot be opened.
  static Reader open(const std::string& path, Options options = {});
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;
  ~Reader();

  // The next record's fields (a quoted field may span lines); false at the end of the input. Throws ParseError
  // for a quote that is never closed, text after a closing quote, or a quote inside an unquoted field.
  bool next(std::vector<std::string>& fields);
  // Line (from 1) on which the record last returned by next() starts; "NAME:LINE" for messages.
  std::size_t line() const { return record_line_; }
  std::string where() const;
  const std::string& name() const { return name_; }

 private:
  std::unique_ptr<std::istream> owned_;
  std::istream* in_;
  std::string name_;
  Options options_;
  std::size_t line_ = 0, record_line_ = 0;
  std::string text_;
};

// Index of the column named `name` in a header, -1 when absent.
int column(const std::vector<std::string>& header, std::string_view name);

}  // namespace dichflow::csv
