// DBC parsing: the shipped reference DBC, every field of BO_ / SG_, skipped sections, and
// errors that name the file, the line, the message and the signal.
#include <osteon/firmware_bridge/dbc.hpp>

#include <gtest/gtest.h>

#include <string>

namespace {

using osteon::ErrorKind;
using osteon::Dbc;
using osteon::MuxRole;
using osteon::parse_dbc;

const std::string kSource = std::string(OSTEON_SOURCE_DIR) + "/firmware_bridge/data/osteon-mannequin.dbc";

TEST(Dbc, ReadsTheReferenceMannequinDbc) {
  auto dbc = osteon::load_dbc(kSource);
  ASSERT_TRUE(dbc) << dbc.error().message;
  ASSERT_EQ(dbc->messages.size(), 9u);
  const auto* g0 = dbc->message("Joints_G0");
  ASSERT_NE(g0, nullptr);
  EXPECT_EQ(g0->id, 0x100u);
  EXPECT_EQ(g0->dlc, 8u);
  EXPECT_EQ(g0->transmitter, "Mannequin");
  ASSERT_EQ(g0->signals.size(), 10u);
  const auto* j3 = g0->signal("Joint3_Pos");
  ASSERT_NE(j3, nullptr);
  EXPECT_EQ(j3->field.start, 36u);
  EXPECT_EQ(j3->field.length, 12u);
  EXPECT_FALSE(j3->field.motorola);
  EXPECT_EQ(j3->unit, "counts");
  EXPECT_EQ(j3->maximum, 4095.0);
  const auto* fd = dbc->message_by_id(0x120);
  ASSERT_NE(fd, nullptr);
  EXPECT_EQ(fd->name, "Joints_Fd");
  EXPECT_EQ(fd->dlc, 64u);
  EXPECT_EQ(fd->signals.size(), 66u);
  EXPECT_EQ(fd->signal("Crc")->field.start, 456u);
}

constexpr const char* kFull = R"(VERSION "1.0"

NS_ :
	NS_DESC_
	CM_
	BA_DEF_
	SG_MUL_VAL_

BS_:

BU_: Ecu Bridge Logger
VAL_TABLE_ OnOff 1 "on" 0 "off" ;

BO_ 2147484000 Ext_Mux: 4 Ecu
 SG_ Sel M : 0|8@1+ (1,0) [0|0] "" Bridge
 SG_ A m0 : 8|16@1+ (1,0) [0|0] "" Bridge
 SG_ B m1 : 8|16@1- (0.25,-3.5) [-100|100.5] "deg" Bridge,Logger
 SG_ C m12M : 31|8@0- (1e-3,+2) [0|0] "°C" Vector__XXX

CM_ SG_ 2147484000 A "a comment
over two lines; with a semicolon inside and BO_ 1 Fake: 8 X";
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_ "GenMsgCycleTime" BO_ 2147484000 10;
VAL_ 2147484000 Sel 0 "a" 1 "b" ;
SIG_VALTYPE_ 2147484000 A : 0;
BO_ 1 Std: 8 Ecu
 SG_ X : 7|64@0+ (1,0) [0|0] "" Bridge
)";

TEST(Dbc, ParsesEveryFieldAndSkipsOtherSections) {
  auto dbc = parse_dbc(kFull, "full.dbc");
  ASSERT_TRUE(dbc) << dbc.error().message;
  ASSERT_EQ(dbc->messages.size(), 2u);
  const auto& m = dbc->messages[0];
  EXPECT_EQ(m.id, 0x80000160u);  // bit 31 set: extended id 0x160
  EXPECT_TRUE(m.extended());
  EXPECT_EQ(m.name, "Ext_Mux");
  EXPECT_EQ(m.dlc, 4u);
  EXPECT_EQ(m.line, 14);
  ASSERT_EQ(m.signals.size(), 4u);
  EXPECT_EQ(m.signals[0].mux, MuxRole::multiplexor);
  EXPECT_EQ(m.signals[1].mux, MuxRole::multiplexed);
  EXPECT_EQ(m.signals[1].mux_value, 0u);
  const auto& b = m.signals[2];
  EXPECT_EQ(b.mux_value, 1u);
  EXPECT_TRUE(b.field.is_signed);
  EXPECT_EQ(b.factor, 0.25);
  EXPECT_EQ(b.offset, -3.5);
  EXPECT_EQ(b.minimum, -100.0);
  EXPECT_EQ(b.maximum, 100.5);
  EXPECT_EQ(b.unit, "deg");
  ASSERT_EQ(b.receivers.size(), 2u);
  EXPECT_EQ(b.receivers[1], "Logger");
  EXPECT_EQ(b.line, 17);
  const auto& c = m.signals[3];
  EXPECT_EQ(c.mux_value, 12u);
  EXPECT_TRUE(c.field.motorola);
  EXPECT_EQ(c.factor, 1e-3);
  EXPECT_EQ(c.offset, 2.0);
  EXPECT_EQ(c.unit, "°C");
  EXPECT_EQ(c.field.end_byte, 4u);
  const auto& s = dbc->messages[1];
  EXPECT_EQ(s.id, 1u);
  EXPECT_EQ(s.line, 26);
  EXPECT_EQ(s.signals[0].field.length, 64u);
  EXPECT_EQ(s.signals[0].field.end_byte, 8u);
}

// The error for `text` (expected to fail).
std::string error_of(const std::string& text) {
  auto r = parse_dbc(text, "bad.dbc");
  EXPECT_FALSE(r);
  return r ? std::string() : r.error().message;
}

TEST(Dbc, MalformedLinesGiveFileLineMessageAndSignal) {
  const std::string head = "VERSION \"\"\n\nBU_: A\nBO_ 100 M1: 8 A\n";  // BO_ on line 4
  EXPECT_EQ(error_of(head + " SG_ S1 : 0 8@1+ (1,0) [0|0] \"\" A\n"),
            "bad.dbc:5: message 'M1': signal 'S1': expected '|' after the start bit, got '8'");
  EXPECT_EQ(error_of(head + " SG_ S1 : 0|8@1+ (1,0) [0|0] \"\" A\n SG_ S2 : 8|8@2+ (1,0) [0|0] \"\" A\n"),
            "bad.dbc:6: message 'M1': signal 'S2': expected byte order 0 (Motorola) or 1 (Intel) after '@', got '2'");
  EXPECT_EQ(error_of(head + " SG_ S1 : 0|8@1+ (1,x) [0|0] \"\" A\n"),
            "bad.dbc:5: message 'M1': signal 'S1': expected offset (a number), got 'x'");
  EXPECT_EQ(error_of(head + " SG_ S1 : 0|8@1+ (1,0) [0|0]\n"),
            "bad.dbc:5: message 'M1': signal 'S1': expected the unit string, got end of line");
  EXPECT_EQ(error_of(head + " SG_ S1 : 60|8@1+ (1,0) [0|0] \"\" A\n"),
            "bad.dbc:5: message 'M1': signal 'S1': needs 9 bytes, more than the message's DLC 8");
  EXPECT_EQ(error_of(head + " SG_ S1 : 0|0@1+ (1,0) [0|0] \"\" A\n"),
            "bad.dbc:5: message 'M1': signal 'S1': length 0 is not 1..64 bits");
  EXPECT_EQ(error_of(head + " SG_ S1 m1 : 0|8@1+ (1,0) [0|0] \"\" A\n"),
            "bad.dbc:5: message 'M1': signal 'S1': multiplexed (m1) but the message has no multiplexor (M)");
  EXPECT_EQ(error_of("BO_ 100 M1 8 A\n"), "bad.dbc:1: message 'M1': expected ':' after the message name, got '8'");
  EXPECT_EQ(error_of("BO_ 2048 M1: 8 A\n"),
            "bad.dbc:1: message 'M1': id 2048 is neither an 11-bit id nor a 29-bit id with bit 31 set");
  EXPECT_EQ(error_of(head + "BO_ 100 M2: 8 A\n"), "bad.dbc:5: message 'M2': id 0x64 already used by message 'M1' (line 4)");
  EXPECT_EQ(error_of("\n SG_ S1 : 0|8@1+ (1,0) [0|0] \"\" A\n"), "bad.dbc:2: SG_ outside a message (no BO_ before it)");
  EXPECT_EQ(error_of("CM_ \"never closed\nBO_ 1 M: 8 A\n"), "bad.dbc:1: unterminated string");
  EXPECT_EQ(error_of("BU_: A\nCM_ BO_ 1 \"no semicolon\"\nBO_ 1 M: 8 A\n"), "bad.dbc:2: CM_ statement not terminated by ';'");
  EXPECT_EQ(error_of("BU_: A\n123 garbage\n"), "bad.dbc:2: expected a keyword, got '123'");
}

TEST(Dbc, MissingFileIsAnIoError) {
  auto r = osteon::load_dbc("/nonexistent/x.dbc");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::io);
  EXPECT_EQ(r.error().message, "/nonexistent/x.dbc: cannot open");
}

}  // namespace
