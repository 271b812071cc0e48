// The CSV reader against what quote()/join() (io.csv's quoting) write, and its errors.
#include <gtest/gtest.h>

#include <sstream>

#include "dichflow/csv.hpp"

namespace csv = dichflow::csv;
using Fields = std::vector<std::string>;

namespace {

std::vector<Fields> read_all(const std::string& text, csv::Options options = {}) {
  std::istringstream in(text);
  csv::Reader r(in, "t.csv", options);
  std::vector<Fields> out;
  for (Fields f; r.next(f);) out.push_back(f);
  return out;
}

std::string error_of(const std::string& text, csv::Options options = {}) {
  try {
    read_all(text, options);
  } catch (const csv::ParseError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Csv, QuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(csv::quote("plain 1.5"), "plain 1.5");
  EXPECT_EQ(csv::quote(""), "");
  EXPECT_EQ(csv::quote("a,b"), "\"a,b\"");
  EXPECT_EQ(csv::quote("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv::quote("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(csv::quote(" padded"), "\" padded\"");
  EXPECT_EQ(csv::quote("#not a comment"), "\"#not a comment\"");
}

TEST(Csv, WhatJoinWritesReadsBackUnderEveryOption) {
  const std::vector<Fields> rows = {
      {"frame", "stamp", "note", "x"},
      {"0", "0.5", "a, b and \"c\"", "-1.25"},
      {"1", "", "two\nlines\r\nand a CRLF", "nan"},
      {"2", "1", "  blanks kept  ", ""},
      {"3", "1.5", "#hash", "\"\""},
      {"", "", "", ""},
  };
  std::string text;
  for (auto& r : rows) text += csv::join(r) + "\n";
  for (bool trim : {false, true})
    for (bool comments : {false, true}) {
      SCOPED_TRACE("trim " + std::to_string(trim) + " comments " + std::to_string(comments));
      EXPECT_EQ(read_all(text, {.skip_blank_lines = true, .comments = comments, .trim = trim}), rows);
    }
}

TEST(Csv, LinesCountFromOneAndMultiLineRecordsStartWhereTheyStart) {
  std::istringstream in("a,b\n\n\"x\ny\",2\n# c\n3,4\n");
  csv::Reader r(in, "f.csv", {.comments = true});
  Fields f;
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(r.line(), 1u);
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f, (Fields{"x\ny", "2"}));
  EXPECT_EQ(r.where(), "f.csv:3");
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f, (Fields{"3", "4"}));
  EXPECT_EQ(r.line(), 6u);
  EXPECT_FALSE(r.next(f));
}

TEST(Csv, CrlfFilesTrimAndEmptyFields) {
  EXPECT_EQ(read_all("a,b\r\n1,\r\n"), (std::vector<Fields>{{"a", "b"}, {"1", ""}}));
  EXPECT_EQ(read_all(" a , \"b\" ,c\n", {.trim = true}), (std::vector<Fields>{{"a", "b", "c"}}));
  EXPECT_EQ(read_all(" a ,c\n"), (std::vector<Fields>{{" a ", "c"}}));
  EXPECT_EQ(read_all("\n", {.skip_blank_lines = false}), (std::vector<Fields>{{""}}));
  EXPECT_EQ(read_all("# x\n"), (std::vector<Fields>{{"# x"}}));  // comments only when asked
}

TEST(Csv, BadQuotingIsAnErrorNamingFileLineAndField) {
  EXPECT_EQ(error_of("a,b\n1,\"open\n2,3\n"),
            "t.csv:2: field 2: the quote opened here is never closed (the file ends inside it; a quote inside a quoted field is written \"\")");
  EXPECT_NE(error_of("a\n5\"x,1\n").find("t.csv:2: field 1: a quote inside an unquoted field"), std::string::npos);
  EXPECT_NE(error_of("\"a\"b,1\n").find("t.csv:1: field 1: 'b' after the closing quote of \"a\""), std::string::npos);
}

TEST(Csv, ColumnByName) {
  const Fields h{"frame", "x", "y"};
  EXPECT_EQ(csv::column(h, "y"), 2);
  EXPECT_EQ(csv::column(h, "z"), -1);
}

TEST(Csv, OpenNamesAMissingFile) {
  try {
    csv::Reader::open("/nonexistent/x.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "cannot open /nonexistent/x.csv");
  }
}

}  // namespace
