#include <gtest/gtest.h>

#include "dichflow/teleop/keys.hpp"

using namespace dichflow::teleop;

namespace {
std::vector<Key> decode_all(KeyDecoder& d, const std::string& bytes, double t = 0.0) {
  std::vector<Key> out;
  for (unsigned char b : bytes) {
    auto k = d.feed(b, t);
    out.insert(out.end(), k.begin(), k.end());
  }
  return out;
}
}  // namespace

TEST(KeyDecoder, PlainCharacters) {
  KeyDecoder d;
  const auto keys = decode_all(d, "wq e");
  ASSERT_EQ(keys.size(), 4u);
  EXPECT_EQ(keys[0], Key::character('w'));
  EXPECT_EQ(keys[2], Key::character(' '));
  EXPECT_FALSE(d.pending());
}

TEST(KeyDecoder, ArrowKeysCsiAndSs3) {
  KeyDecoder d;
  const auto keys = decode_all(d, "\x1b[A\x1b[B\x1b[C\x1b[D\x1bOA\x1bOD");
  ASSERT_EQ(keys.size(), 6u);
  EXPECT_EQ(keys[0].kind, KeyKind::Up);
  EXPECT_EQ(keys[1].kind, KeyKind::Down);
  EXPECT_EQ(keys[2].kind, KeyKind::Right);
  EXPECT_EQ(keys[3].kind, KeyKind::Left);
  EXPECT_EQ(keys[4].kind, KeyKind::Up);
  EXPECT_EQ(keys[5].kind, KeyKind::Left);
}

TEST(KeyDecoder, ModifiedArrowAndOtherCsiAreConsumedWhole) {
  KeyDecoder d;
  // Ctrl+Up (ESC [ 1 ; 5 A) still reads as Up; F5 (ESC [ 1 5 ~) is Unknown; nothing leaks as chars.
  const auto keys = decode_all(d, "\x1b[1;5A\x1b[15~w");
  ASSERT_EQ(keys.size(), 3u);
  EXPECT_EQ(keys[0].kind, KeyKind::Up);
  EXPECT_EQ(keys[1].kind, KeyKind::Unknown);
  EXPECT_EQ(keys[2], Key::character('w'));
}

TEST(KeyDecoder, LoneEscapeNeedsTheTimeout) {
  KeyDecoder d(0.05);
  EXPECT_TRUE(decode_all(d, "\x1b", 1.0).empty());
  EXPECT_TRUE(d.pending());
  EXPECT_TRUE(d.flush(1.02).empty());  // too early: could still become an arrow key
  const auto k = d.flush(1.06);
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k[0].kind, KeyKind::Escape);
  EXPECT_FALSE(d.pending());
}

TEST(KeyDecoder, DoubleEscapeAndAltKey) {
  KeyDecoder d;
  auto keys = decode_all(d, "\x1b\x1b[A");
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_EQ(keys[0].kind, KeyKind::Escape);
  EXPECT_EQ(keys[1].kind, KeyKind::Up);
  keys = decode_all(d, "\x1bw");  // Alt+w must neither quit nor drive
  ASSERT_EQ(keys.size(), 1u);
  EXPECT_EQ(keys[0].kind, KeyKind::Unknown);
  EXPECT_FALSE(action_for(keys[0]).has_value());
}

TEST(KeyMap, TableMatchesActions) {
  EXPECT_EQ(action_for(Key::character('w')), Action::Forward);
  EXPECT_EQ(action_for(Key::character('W')), Action::Forward);
  EXPECT_EQ(action_for(Key::special(KeyKind::Up)), Action::Forward);
  EXPECT_EQ(action_for(Key::character('q')), Action::ForwardLeft);
  EXPECT_EQ(action_for(Key::character('e')), Action::ForwardRight);
  EXPECT_EQ(action_for(Key::character('a')), Action::SpinLeft);
  EXPECT_EQ(action_for(Key::special(KeyKind::Left)), Action::SpinLeft);
  EXPECT_EQ(action_for(Key::character('d')), Action::SpinRight);
  EXPECT_EQ(action_for(Key::special(KeyKind::Right)), Action::SpinRight);
  EXPECT_EQ(action_for(Key::character('s')), Action::Stop);
  EXPECT_EQ(action_for(Key::character('x')), Action::Stop);
  EXPECT_EQ(action_for(Key::character(' ')), Action::Stop);
  EXPECT_EQ(action_for(Key::special(KeyKind::Down)), Action::Stop);
  EXPECT_EQ(action_for(Key::special(KeyKind::Escape)), Action::Quit);
  EXPECT_EQ(action_for(Key::character('\x03')), Action::Quit);
  EXPECT_EQ(action_for(Key::character('\x04')), Action::Quit);
  EXPECT_FALSE(action_for(Key::character('z')).has_value());
  EXPECT_FALSE(action_for(Key::special(KeyKind::Unknown)).has_value());
}

TEST(KeyMap, Velocities) {
  TeleopParams p;
  p.v = 0.3;
  p.turn_omega = 0.2;
  p.spin_omega = 0.6;
  EXPECT_EQ(velocity_for(Action::Forward, p), (Velocity{0.3, 0.0}));
  EXPECT_EQ(velocity_for(Action::ForwardLeft, p), (Velocity{0.3, 0.2}));   // left = positive omega
  EXPECT_EQ(velocity_for(Action::ForwardRight, p), (Velocity{0.3, -0.2}));
  EXPECT_EQ(velocity_for(Action::SpinLeft, p), (Velocity{0.0, 0.6}));
  EXPECT_EQ(velocity_for(Action::SpinRight, p), (Velocity{0.0, -0.6}));
  EXPECT_EQ(velocity_for(Action::Stop, p), (Velocity{0.0, 0.0}));
  EXPECT_EQ(velocity_for(Action::Quit, p), (Velocity{0.0, 0.0}));
}

TEST(TeleopState, LatchedUntilNextKey) {
  TeleopState s;
  EXPECT_EQ(s.current(0.0), (Velocity{}));
  EXPECT_EQ(s.press(Key::character('w'), 0.0), Action::Forward);
  EXPECT_EQ(s.current(100.0), (Velocity{0.3, 0.0}));
  EXPECT_FALSE(s.press(Key::character('z'), 1.0).has_value());  // unmapped keys change nothing
  EXPECT_EQ(s.current(101.0), (Velocity{0.3, 0.0}));
  s.press(Key::character(' '), 2.0);
  EXPECT_EQ(s.current(2.0), (Velocity{}));
}

TEST(TeleopState, DeadManHoldTimeout) {
  TeleopParams p;
  p.hold_timeout_s = 0.6;
  TeleopState s(p);
  s.press(Key::character('a'), 10.0);
  EXPECT_EQ(s.current(10.5), (Velocity{0.0, 0.5}));
  EXPECT_EQ(s.current(10.61), (Velocity{}));
  s.press(Key::character('a'), 10.7);  // auto-repeat keeps it alive
  EXPECT_EQ(s.current(11.2), (Velocity{0.0, 0.5}));
}

TEST(TeleopState, QuitStopsForGood) {
  TeleopState s;
  s.press(Key::character('w'), 0.0);
  s.press(Key::special(KeyKind::Escape), 1.0);
  EXPECT_TRUE(s.quit_requested());
  s.press(Key::character('w'), 2.0);
  EXPECT_EQ(s.current(2.0), (Velocity{}));
}

TEST(Help, ListsEveryBinding) {
  const std::string h = help_text(TeleopParams{});
  for (const auto& b : key_table()) {
    EXPECT_NE(h.find(b.keys), std::string::npos) << b.keys;
    EXPECT_NE(h.find(to_string(b.action)), std::string::npos);
  }
  EXPECT_NE(h.find("+0.30"), std::string::npos);
}

TEST(KeyNames, Parse) {
  EXPECT_EQ(parse_key_name("forward"), Key::character('w'));
  EXPECT_EQ(parse_key_name("Spin-Left"), Key::character('a'));
  EXPECT_EQ(parse_key_name("up"), Key::special(KeyKind::Up));
  EXPECT_EQ(parse_key_name("space"), Key::character(' '));
  EXPECT_EQ(parse_key_name("e"), Key::character('e'));
  EXPECT_EQ(action_for(parse_key_name("quit")), Action::Quit);
  EXPECT_EQ(action_for(parse_key_name("forward_right")), Action::ForwardRight);
  EXPECT_THROW(parse_key_name("sideways"), TeleopError);
}
