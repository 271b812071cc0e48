#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>

#include "dichflow/teleop/script.hpp"

using namespace dichflow::teleop;

TEST(Script, ParsesNamesCharsHoldsAndComments) {
  const Script s = parse_script_text(
      "# a test drive\n"
      "forward 1.5\n"
      "\n"
      "  q 0.25\r\n"
      "up\n"
      "spin_right 2\n"
      "space\n"
      "quit\n");
  ASSERT_EQ(s.size(), 6u);
  EXPECT_EQ(s[0].keys.at(0), Key::character('w'));
  EXPECT_DOUBLE_EQ(s[0].hold_s, 1.5);
  EXPECT_EQ(s[0].line, 2);
  EXPECT_EQ(s[1].keys.at(0), Key::character('q'));
  EXPECT_DOUBLE_EQ(s[1].hold_s, 0.25);
  EXPECT_EQ(s[2].keys.at(0).kind, KeyKind::Up);
  EXPECT_DOUBLE_EQ(s[2].hold_s, 0.0);
  EXPECT_EQ(action_for(s[3].keys.at(0)), Action::SpinRight);
  EXPECT_EQ(action_for(s[4].keys.at(0)), Action::Stop);
  EXPECT_EQ(action_for(s[5].keys.at(0)), Action::Quit);
  EXPECT_DOUBLE_EQ(script_duration(s), 3.75);
}

TEST(Script, RawBytesGoThroughTheDecoder) {
  const Script s = parse_script_text("raw:\\e[A\\e[Dw 0.5\nraw:\\x1b\nraw:a\\sd\n");
  ASSERT_EQ(s.size(), 3u);
  ASSERT_EQ(s[0].keys.size(), 3u);
  EXPECT_EQ(s[0].keys[0].kind, KeyKind::Up);
  EXPECT_EQ(s[0].keys[1].kind, KeyKind::Left);
  EXPECT_EQ(s[0].keys[2], Key::character('w'));
  EXPECT_DOUBLE_EQ(s[0].hold_s, 0.5);
  ASSERT_EQ(s[1].keys.size(), 1u);
  EXPECT_EQ(s[1].keys[0].kind, KeyKind::Escape);  // trailing lone ESC
  ASSERT_EQ(s[2].keys.size(), 3u);
  EXPECT_EQ(s[2].keys[1], Key::character(' '));
}

TEST(Script, ErrorsNameTheLine) {
  auto msg = [](const std::string& text) {
    try {
      parse_script_text(text);
    } catch (const TeleopError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("forward\nsideways 1\n").find("line 2"), std::string::npos);
  EXPECT_NE(msg("forward abc\n").find("hold duration"), std::string::npos);
  EXPECT_NE(msg("forward -1\n").find("line 1"), std::string::npos);
  EXPECT_NE(msg("forward 1 2\n").find("unexpected"), std::string::npos);
  EXPECT_NE(msg("raw:\\q\n").find("unknown escape"), std::string::npos);
  EXPECT_NE(msg("raw:\\x1\n").find("two hex digits"), std::string::npos);
  EXPECT_THROW(parse_script_file("/nonexistent/keys.txt"), TeleopError);
}

TEST(Script, Timeline) {
  const auto tl = script_timeline(parse_script_text("w 1\nraw:ad 0.5\ns\n"));
  ASSERT_EQ(tl.size(), 4u);
  EXPECT_DOUBLE_EQ(tl[0].t_s, 0.0);
  EXPECT_DOUBLE_EQ(tl[1].t_s, 1.0);
  EXPECT_DOUBLE_EQ(tl[2].t_s, 1.0);
  EXPECT_DOUBLE_EQ(tl[3].t_s, 1.5);
  EXPECT_EQ(tl[3].key, Key::character('s'));
}

TEST(ScriptedKeySource, PlaysInRealTimeAndFinishes) {
  using namespace std::chrono;
  const std::string path = testing::TempDir() + "/teleop_script_test.txt";
  {
    std::ofstream f(path);
    f << "forward 0.10\nspin_left 0.10\nstop\n";
  }
  ScriptedKeySource src(parse_script_file(path));
  std::remove(path.c_str());
  const auto t0 = steady_clock::now();
  std::vector<std::pair<double, Key>> got;
  while (!src.finished()) {
    const auto before = steady_clock::now();
    for (const auto& k : src.poll(milliseconds(1000))) got.emplace_back(duration<double>(steady_clock::now() - t0).count(), k);
    // Never blocks longer than the 100 ms cap even when asked for a second.
    EXPECT_LE(duration<double>(steady_clock::now() - before).count(), 0.100 + 0.03);
    ASSERT_LT(duration<double>(steady_clock::now() - t0).count(), 2.0) << "script never finished";
  }
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(action_for(got[0].second), Action::Forward);
  EXPECT_EQ(action_for(got[1].second), Action::SpinLeft);
  EXPECT_EQ(action_for(got[2].second), Action::Stop);
  EXPECT_LT(got[0].first, 0.03);
  EXPECT_NEAR(got[1].first, 0.10, 0.03);
  EXPECT_NEAR(got[2].first, 0.20, 0.03);
}

TEST(ScriptedKeySource, TimeScale) {
  using namespace std::chrono;
  ScriptedKeySource src(parse_script_text("w 1.0\ns\n"), 0.05);  // 1 s plays in 50 ms
  const auto t0 = steady_clock::now();
  std::size_t n = 0;
  while (!src.finished() && steady_clock::now() - t0 < seconds(2)) n += src.poll(milliseconds(100)).size();
  EXPECT_EQ(n, 2u);
  EXPECT_NEAR(duration<double>(steady_clock::now() - t0).count(), 0.05, 0.03);
}
