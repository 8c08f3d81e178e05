// Record and replay: the log line formats (candump -L, HID, GPIO, cycles), the recorder's
// files, a replay through the same config giving bit-identical poses, and bad recordings.
#include <osteon/bridge/bridge.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>
#include <osteon/bridge/recording.hpp>
#include "../anatomy/test_util.hpp"

#include <osteon/outputs/pose_frame.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace {
using namespace osteon;
using osteon::test::TempDir;

std::string read_back(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string line_of(const CanFrame& f, std::string_view iface) {
  std::array<char, 256> buf{};
  const std::size_t n = format_candump_line(f, iface, buf);
  return {buf.data(), n};
}

TEST(RecordingFormat, CandumpLinesMatchCanUtilsAndRoundTrip) {
  CanFrame f;
  f.id = 0x123;
  f.len = 4;
  std::memcpy(f.data, "\xDE\xAD\xBE\xEF", 4);
  f.t_ns = 1'699'999'999'123'456'000;
  EXPECT_EQ(line_of(f, "can0"), "(1699999999.123456) can0 123#DEADBEEF");
  CanFrame e = f;
  e.id = 0x1ABCDEF0u | 0x80000000u;
  e.len = 0;
  e.t_ns = 5'000'001'000;
  EXPECT_EQ(line_of(e, "vcan0"), "(5.000001) vcan0 1ABCDEF0#");
  CanFrame r;
  r.id = 0x7FFu | 0x40000000u;
  r.len = 2;
  EXPECT_EQ(line_of(r, "can1"), "(0.000000) can1 7FF#R2");
  CanFrame fd;
  fd.id = 0x100;
  fd.flags = kCanFd | kCanFdBrs;
  fd.len = 12;
  for (int i = 0; i < 12; ++i) fd.data[i] = static_cast<std::uint8_t>(i * 17);
  fd.t_ns = 12'000'000;
  EXPECT_EQ(line_of(fd, "can0"), "(0.012000) can0 100##100112233445566778899AABB");
  for (const CanFrame& x : {f, e, r, fd}) {
    auto back = parse_candump_line(line_of(x, "can0"), "t:1");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->frame.id, x.id);
    EXPECT_EQ(back->frame.len, x.len);
    EXPECT_EQ(back->frame.flags, x.flags);
    EXPECT_EQ(back->frame.t_ns, to_can_resolution(x.t_ns));
    if ((x.id & 0x40000000u) == 0) {
      EXPECT_EQ(std::memcmp(back->frame.data, x.data, x.len), 0);
    }
    EXPECT_EQ(back->interface, "can0");
  }
}

TEST(RecordingFormat, BadLinesNameTheFileAndLine) {
  for (const char* bad : {"", "(1.5) can0 123#00", "(1.000000) can0 1234#00", "(1.000000) can0 800#00", "(1.000000) can0 123#0",
                          "(1.000000) can0 123#001122334455667788", "(1.000000) can0 123##4AA", "1.000000 can0 123#00",
                          "(1.000000) can0 123#00 extra", "(1.000000) can0 12G#00"}) {
    auto r = parse_candump_line(bad, "rec/can.log:7");
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("rec/can.log:7"), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(parse_hid_line("1.000000000 0 0G", "h:1"));
  EXPECT_FALSE(parse_hid_line("1.0 0 00", "h:1"));
  EXPECT_FALSE(parse_gpio_line("1.000000000 0 64 R", "g:1"));
  EXPECT_FALSE(parse_gpio_line("1.000000000 0 3 X", "g:1"));
  EXPECT_FALSE(parse_cycle_line("100 1 2", 2, "c:1"));
  EXPECT_FALSE(parse_cycle_line("100 1 x 0", 2, "c:1"));
  auto h = parse_hid_line("12.000000042 3 01FF", "h:1");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->transport, 3);
  EXPECT_EQ(h->report.len, 2);
  EXPECT_EQ(h->report.data[1], 0xFF);
  EXPECT_EQ(h->report.t_ns, 12'000'000'042);
  auto g = parse_gpio_line("0.000000007 1 5 F", "g:1");
  ASSERT_TRUE(g);
  EXPECT_EQ(g->edge.line, 5);
  EXPECT_EQ(g->edge.rising, 0);
  EXPECT_EQ(g->edge.t_ns, 7);
}

TEST(RecordingFormat, CanTimestampsAreMicroseconds) {
  EXPECT_EQ(to_can_resolution(1'234'567'891), 1'234'567'000);
  EXPECT_EQ(to_can_resolution(999), 0);
  EXPECT_EQ(to_can_resolution(-1), -1000);
}

// Records every transport kind through the Recorder, then reads it back with Replay.
TEST(Recording, RecorderFilesReadBackCycleByCycle) {
  TempDir dir;
  RecorderOptions ro;
  ro.dir = dir.path() / "rec";
  auto rec = Recorder::start(ro, {{StreamKind::can, "vcan0"}, {StreamKind::hid, "HID x"}, {StreamKind::gpio, "GPIO y"}});
  ASSERT_TRUE(rec) << rec.error().message;
  std::vector<CanFrame> frames(3);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    frames[i].id = static_cast<std::uint32_t>(0x100 + i);
    frames[i].len = 8;
    frames[i].data[0] = static_cast<std::uint8_t>(i);
    frames[i].t_ns = 1'000'000'000 + static_cast<std::int64_t>(i) * 1000;
  }
  HidReport rep;
  rep.len = 5;
  rep.data[0] = 1;
  rep.data[4] = 0xAB;
  rep.t_ns = 1'000'000'123;
  GpioEdge edge{2, 1, 1'000'000'456};
  (*rec)->can(0, frames);
  (*rec)->hid(1, std::span(&rep, 1));
  (*rec)->end_cycle(1'000'500'000);
  (*rec)->gpio(2, std::span(&edge, 1));
  (*rec)->end_cycle(1'001'500'000);
  (*rec)->end_cycle(1'002'500'000);
  (*rec)->stop();
  EXPECT_EQ((*rec)->counters().cycles, 3u);
  EXPECT_EQ((*rec)->counters().items, 5u);
  EXPECT_EQ((*rec)->counters().lost, 0u);

  auto rp = Replay::open(ro.dir);
  ASSERT_TRUE(rp) << rp.error().message;
  ASSERT_EQ((*rp)->meta().transports.size(), 3u);
  EXPECT_EQ((*rp)->meta().transports[0].name, "vcan0");
  ASSERT_TRUE(*(*rp)->next_cycle());
  EXPECT_EQ((*rp)->wake_ns(), 1'000'500'000);
  ASSERT_EQ((*rp)->can(0).size(), 3u);
  EXPECT_EQ((*rp)->can(0)[2].id, 0x102u);
  EXPECT_EQ((*rp)->can(0)[2].t_ns, 1'000'002'000);
  ASSERT_EQ((*rp)->hid(1).size(), 1u);
  EXPECT_EQ((*rp)->hid(1)[0].data[4], 0xAB);
  EXPECT_EQ((*rp)->hid(1)[0].t_ns, 1'000'000'123);
  EXPECT_TRUE((*rp)->gpio(2).empty());
  ASSERT_TRUE(*(*rp)->next_cycle());
  ASSERT_EQ((*rp)->gpio(2).size(), 1u);
  EXPECT_EQ((*rp)->gpio(2)[0].line, 2);
  EXPECT_EQ((*rp)->gpio(2)[0].t_ns, 1'000'000'456);
  ASSERT_TRUE(*(*rp)->next_cycle());
  EXPECT_TRUE((*rp)->can(0).empty());
  EXPECT_FALSE(*(*rp)->next_cycle());
  EXPECT_EQ((*rp)->cycles_read(), 3u);
}

TEST(Recording, ARecordingCutByACrashEndsAtItsLastCompleteCycle) {
  TempDir dir;
  const auto d = dir.path();
  dir.write("meta.toml", "format = \"osteon-recording/1\"\n[[transports]]\nkind = \"can\"\nname = \"can0\"\n");
  dir.write("can.log", "(1.000000) can0 100#00\n(1.001000) can0 100#01\n(1.002000) can0 1");
  dir.write("cycles.log", "1000500000 1 0\n1001500000 1 0\n1002500000 1 0\n10035");
  dir.write("hid.log", "");
  dir.write("gpio.log", "");
  auto rp = Replay::open(d);
  ASSERT_TRUE(rp) << rp.error().message;
  ASSERT_TRUE(*(*rp)->next_cycle());
  ASSERT_TRUE(*(*rp)->next_cycle());
  auto third = (*rp)->next_cycle();  // its frame was cut in half
  ASSERT_TRUE(third);
  EXPECT_FALSE(*third);
  EXPECT_EQ((*rp)->cycles_read(), 2u);
}

TEST(Recording, BadRecordingsNameFileAndLine) {
  TempDir dir;
  dir.write("meta.toml", "format = \"osteon-recording/1\"\n[[transports]]\nkind = \"can\"\nname = \"can0\"\n");
  dir.write("can.log", "(1.000000) can0 100#00\n(1.001000) can0 100#0Z\n");
  dir.write("cycles.log", "1000500000 1 0\n1001500000 1 0\n");
  dir.write("hid.log", "");
  dir.write("gpio.log", "");
  auto rp = Replay::open(dir.path());
  ASSERT_TRUE(rp);
  ASSERT_TRUE(*(*rp)->next_cycle());
  auto r = (*rp)->next_cycle();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("can.log:2"), std::string::npos) << r.error().message;
  dir.write("meta.toml", "format = \"osteon-recording/9\"\n");
  auto bad = Replay::open(dir.path());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("meta.toml"), std::string::npos);
  std::filesystem::remove(dir.path() / "cycles.log");
  dir.write("meta.toml", "format = \"osteon-recording/1\"\n");
  auto missing = Replay::open(dir.path());
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("cycles.log"), std::string::npos);
}

// A sink that keeps every cycle's pose, bit for bit.
struct KeepPoses final : PoseSink {
  std::vector<PoseFrame> frames;
  void publish(const CycleSnapshot& s) noexcept override {
    PoseFrame f{};
    f.t_ns = s.t_ns;
    f.bone_count = s.bone_count;
    for (std::uint32_t b = 0; b < s.bone_count; ++b) f.bones[b] = {s.bones[b].position, s.bones[b].orientation, s.bones[b].flags};
    frames.push_back(f);  // (test sink: not real-time)
  }
};

std::string demo_config_with(std::string_view extra) {
  std::string text(osteon::demo_config_text());
  text.replace(text.find("protocol = \"reference\""), 0, std::string(extra));
  return text;
}

// Live cycles at recorded wake times (no clock: the test drives the cycle) -> record -> replay.
void live_then_replay(std::string_view transport_extra) {
  TempDir dir;
  const std::string text = demo_config_with(transport_extra);
  osteon::MockMannequinTransports demo_transports;
  auto live = parse_mannequin(text, "demo.toml", dir.path(), true, &demo_transports);
  ASSERT_TRUE(live) << live.error().message;
  RecorderOptions ro;
  ro.dir = dir.path() / "rec";
  std::vector<RecordedTransport> streams;
  for (const auto& s : live->sources) streams.push_back(s->stream());
  auto rec = Recorder::start(ro, streams);
  ASSERT_TRUE(rec);
  live->sources[0]->attach_recorder(rec->get(), 0);
  PoseState st(*live->model);
  KeepPoses a;
  PoseSink* sa[] = {&a};
  std::array<Reading, 1024> buf{};
  std::int64_t wake = 5'000'000'000;
  for (int k = 0; k < 1500; ++k) {
    wake += 1'000'000 + (k % 7) * 1'337;  // an uneven schedule, as a real loop has
    run_cycle(*live, st, buf, wake, sa, rec->get());
  }
  (*rec)->stop();
  ASSERT_EQ((*rec)->counters().lost, 0u);

  auto rp = Replay::open(ro.dir);
  ASSERT_TRUE(rp) << rp.error().message;
  auto factory = replay_transports(**rp);
  auto again = parse_mannequin(text, "demo.toml", dir.path(), true, factory.get());
  ASSERT_TRUE(again) << again.error().message;
  PoseState st2(*again->model);
  KeepPoses b;
  PoseSink* sb[] = {&b};
  std::atomic<bool> stop{false};
  auto n = run_replay(*again, **rp, st2, sb, {.speed = 0.0}, stop);
  ASSERT_TRUE(n) << n.error().message;
  EXPECT_EQ(*n, 1500u);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    ASSERT_EQ(a.frames[k].t_ns, b.frames[k].t_ns) << k;
    ASSERT_EQ(a.frames[k].bone_count, b.frames[k].bone_count);
    for (std::uint32_t i = 0; i < a.frames[k].bone_count; ++i) {
      const auto& x = a.frames[k].bones[i];
      const auto& y = b.frames[k].bones[i];
      // Bit for bit: memcmp of the doubles, not a tolerance.
      ASSERT_EQ(std::memcmp(x.position.data(), y.position.data(), sizeof(x.position)), 0) << "cycle " << k << " bone " << i;
      ASSERT_EQ(std::memcmp(x.rotation.data(), y.rotation.data(), sizeof(x.rotation)), 0) << "cycle " << k << " bone " << i;
      ASSERT_EQ(x.flags, y.flags);
    }
  }
  // Not trivially identical: the skeleton moved, and no bone was stale at the end.
  EXPECT_NE(a.frames.front().bones[6].rotation, a.frames.back().bones[6].rotation);
  EXPECT_EQ(a.frames.back().bones[6].flags, 0);
}

TEST(Recording, ReplayOfTheDemoIsBitIdenticalClassicCan) { live_then_replay(""); }
TEST(Recording, ReplayOfTheDemoIsBitIdenticalCanFd) { live_then_replay("fd = true\n"); }

TEST(Recording, ReplayRefusesAConfigWhoseTransportsDiffer) {
  TempDir dir;
  dir.write("meta.toml", "format = \"osteon-recording/1\"\n[[transports]]\nkind = \"hid\"\nname = \"HID\"\n");
  for (const char* f : {"can.log", "cycles.log", "hid.log", "gpio.log"}) dir.write(f, "");
  auto rp = Replay::open(dir.path());
  ASSERT_TRUE(rp);
  auto factory = replay_transports(**rp);
  auto m = parse_mannequin(osteon::demo_config_text(), "demo.toml", dir.path(), true, factory.get());
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("transports[0]"), std::string::npos) << m.error().message;
}

TEST(RecordingFormat, CycleLinesOfBothVersionsAndLinkLines) {
  auto v2 = parse_cycle_line("100 1 2 0 3", 2, "c:1");
  ASSERT_TRUE(v2) << v2.error().message;
  EXPECT_EQ(v2->merged, 3u);
  EXPECT_FALSE(v2->complete());
  EXPECT_FALSE(parse_cycle_line("100 1 2 0", 2, "c:1"));  // version 2 has MERGED
  auto v1 = parse_cycle_line("100 1 2 0", 2, "c:1", 1);
  ASSERT_TRUE(v1);
  EXPECT_TRUE(v1->complete());
  EXPECT_FALSE(parse_cycle_line("100 1 2 0 0", 2, "c:1", 1));
  auto l = parse_link_line("1000500000 2 error_passive", "l:1");
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_EQ(l->wake_ns, 1'000'500'000);
  EXPECT_EQ(l->transport, 2);
  EXPECT_EQ(l->state, LinkState::error_passive);
  for (const char* bad : {"1 0 sideways", "1 64 up", "x 0 up", "1 0", "1 0 up extra"}) {
    auto r = parse_link_line(bad, "rec/links.log:4");
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("rec/links.log:4"), std::string::npos);
  }
}

// Items the ring had no room for mark their cycle incomplete (LOST), a lost end-of-cycle marker
// the next line (MERGED: its items were read in the earlier cycle); the replay counts both. A
// ring of 2 items and 200 frames at once: the writer thread cannot keep up.
TEST(Recording, CyclesWithLostItemsAreMarkedAndTheReplayReportsThem) {
  bool saw_merged = false;
  for (int attempt = 0; attempt < 20 && !saw_merged; ++attempt) {
    TempDir dir;
    RecorderOptions ro;
    ro.dir = dir.path() / "rec";
    ro.ring_items = 2;
    auto rec = Recorder::start(ro, {{StreamKind::can, "vcan0"}});
    ASSERT_TRUE(rec) << rec.error().message;
    std::vector<CanFrame> frames(200);
    for (std::size_t i = 0; i < frames.size(); ++i) frames[i].t_ns = 1'000'000'000 + static_cast<std::int64_t>(i) * 1000;
    (*rec)->can(0, frames);
    (*rec)->end_cycle(1'000'500'000);  // the ring is likely full: its marker too may be lost
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the writer drains
    (*rec)->end_cycle(1'001'500'000);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    (*rec)->can(0, std::span(frames).first(1));
    (*rec)->end_cycle(1'002'500'000);  // complete
    (*rec)->stop();
    const auto c = (*rec)->counters();
    ASSERT_GT(c.lost, 0u);
    EXPECT_EQ(c.items + c.lost, 201u);
    auto rp = Replay::open(ro.dir);
    ASSERT_TRUE(rp) << rp.error().message;
    std::uint64_t lost = 0, incomplete = 0, items = 0;
    std::vector<bool> complete;
    while (true) {
      auto more = (*rp)->next_cycle();
      ASSERT_TRUE(more) << more.error().message;
      if (!*more) break;
      lost += (*rp)->lost_in_cycle();
      items += (*rp)->can(0).size();
      complete.push_back((*rp)->cycle_complete());
      if (!(*rp)->cycle_complete()) ++incomplete;
    }
    EXPECT_EQ(lost, c.lost);
    EXPECT_EQ(items, c.items);
    EXPECT_EQ((*rp)->incomplete_cycles(), incomplete);
    ASSERT_GE(complete.size(), 2u);
    EXPECT_FALSE(complete.front());
    EXPECT_TRUE(complete.back());
    EXPECT_EQ((*rp)->first_incomplete_wake_ns(), complete.size() == 3 ? 1'000'500'000 : 1'001'500'000);
    // A lost marker: the first cycle's items are in the second line, which says so.
    saw_merged = complete.size() == 2;
    if (saw_merged) {
      const std::string cycles = read_back(ro.dir / "cycles.log");
      EXPECT_NE(cycles.find("1001500000 " + std::to_string(c.items - 1) + " " + std::to_string(c.lost) + " 1\n"), std::string::npos) << cycles;
    }
  }
  EXPECT_TRUE(saw_merged) << "no attempt lost an end-of-cycle marker";
}

}  // namespace
