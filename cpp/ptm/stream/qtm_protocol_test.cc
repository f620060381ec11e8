#include "ptm/stream/qtm_protocol.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <random>

namespace ptm::stream {
namespace {

// Independent little-endian readers (the test must not reuse the encoder's helpers).
uint32_t U32(const std::string& b, size_t at) {
  return static_cast<uint32_t>(static_cast<uint8_t>(b[at])) | static_cast<uint32_t>(static_cast<uint8_t>(b[at + 1])) << 8 |
         static_cast<uint32_t>(static_cast<uint8_t>(b[at + 2])) << 16 |
         static_cast<uint32_t>(static_cast<uint8_t>(b[at + 3])) << 24;
}
float F32(const std::string& b, size_t at) {
  const uint32_t u = U32(b, at);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

std::array<double, 9> RotXyz(double a, double b, double c) {
  const double ca = std::cos(a), sa = std::sin(a), cb = std::cos(b), sb = std::sin(b), cc = std::cos(c),
               sc = std::sin(c);
  // Rx(a) * Ry(b) * Rz(c), row-major
  return {cb * cc,
          -cb * sc,
          sb,
          ca * sc + sa * sb * cc,
          ca * cc - sa * sb * sc,
          -sa * cb,
          sa * sc - ca * sb * cc,
          sa * cc + ca * sb * sc,
          ca * cb};
}

TEST(QtmProtocol, StringPacketIsSizeTypeTextNul) {
  const std::string p = MakeStringPacket(PacketType::kCommand, "Version set to 1.25");
  ASSERT_EQ(p.size(), 8u + 19u + 1u);
  EXPECT_EQ(U32(p, 0), p.size());
  EXPECT_EQ(U32(p, 4), 1u);
  EXPECT_EQ(p.substr(8, 19), "Version set to 1.25");
  EXPECT_EQ(p.back(), '\0');
}

TEST(QtmProtocol, EventPacketIsNineBytes) {
  const std::string p = MakeEventPacket(Event::kCaptureStarted);
  ASSERT_EQ(p.size(), 9u);
  EXPECT_EQ(U32(p, 0), 9u);
  EXPECT_EQ(U32(p, 4), 6u);
  EXPECT_EQ(p[8], 3);
}

TEST(QtmProtocol, DataPacket3dCarriesPositionsResidualsAndNaNForMissing) {
  Frame f;
  f.frame_number = 4711;
  f.timestamp_us = 1234567890123LL;
  f.points_mm = {{1.5, -2.0, 3.25}, {NAN, 0, 0}, {10, 20, 30}};
  f.residuals_mm = {0.5, 0.7, 0.9};
  const std::string p = MakeDataPacket(f, {ComponentType::k3d, ComponentType::k3dRes});
  EXPECT_EQ(U32(p, 0), p.size());
  EXPECT_EQ(U32(p, 4), 3u);
  int64_t ts;
  std::memcpy(&ts, p.data() + 8, 8);
  EXPECT_EQ(ts, 1234567890123LL);
  EXPECT_EQ(U32(p, 16), 4711u);
  EXPECT_EQ(U32(p, 20), 2u);  // components
  size_t at = 24;
  // 3D
  EXPECT_EQ(U32(p, at + 4), 1u);
  EXPECT_EQ(U32(p, at), 8u + 8u + 3u * 12u);
  EXPECT_EQ(U32(p, at + 8), 3u);
  EXPECT_FLOAT_EQ(F32(p, at + 16), 1.5f);
  EXPECT_FLOAT_EQ(F32(p, at + 20), -2.0f);
  EXPECT_FLOAT_EQ(F32(p, at + 24), 3.25f);
  EXPECT_TRUE(std::isnan(F32(p, at + 28)));
  EXPECT_TRUE(std::isnan(F32(p, at + 32)));
  EXPECT_TRUE(std::isnan(F32(p, at + 36)));
  EXPECT_FLOAT_EQ(F32(p, at + 48), 30.0f);
  at += U32(p, at);
  // 3DRes
  EXPECT_EQ(U32(p, at + 4), 9u);
  EXPECT_EQ(U32(p, at), 8u + 8u + 3u * 16u);
  EXPECT_FLOAT_EQ(F32(p, at + 16 + 12), 0.5f);
  EXPECT_TRUE(std::isnan(F32(p, at + 16 + 16 + 12)));  // missing marker: residual NaN too
  EXPECT_FLOAT_EQ(F32(p, at + 16 + 32 + 12), 0.9f);
  at += U32(p, at);
  EXPECT_EQ(at, p.size());
}

TEST(QtmProtocol, DataPacket3dNoLabelsHasIds) {
  Frame f;
  f.unlabeled_mm = {{1, 2, 3}, {4, 5, 6}};
  f.unlabeled_ids = {17, 99};
  const std::string p = MakeDataPacket(f, {ComponentType::k3dNoLabels});
  const size_t at = 24;
  EXPECT_EQ(U32(p, at + 4), 2u);
  EXPECT_EQ(U32(p, at + 8), 2u);
  EXPECT_FLOAT_EQ(F32(p, at + 16), 1.0f);
  EXPECT_EQ(U32(p, at + 16 + 12), 17u);
  EXPECT_FLOAT_EQ(F32(p, at + 32 + 8), 6.0f);
  EXPECT_EQ(U32(p, at + 32 + 12), 99u);
}

TEST(QtmProtocol, DataPacket6dIsColumnMajorAndUntrackedIsNaN) {
  Frame f;
  BodyPose b;
  b.position_mm = {100, 200, 300};
  b.rotation = RotXyz(0.3, -0.2, 1.1);
  b.residual_mm = 0.25;
  BodyPose lost;
  lost.position_mm = {NAN, NAN, NAN};
  f.bodies = {b, lost};
  const std::string p = MakeDataPacket(f, {ComponentType::k6dRes});
  size_t at = 24;
  EXPECT_EQ(U32(p, at + 4), 11u);
  EXPECT_EQ(U32(p, at + 8), 2u);
  at += 16;
  EXPECT_FLOAT_EQ(F32(p, at), 100.0f);
  for (int col = 0; col < 3; ++col)
    for (int row = 0; row < 3; ++row)
      EXPECT_FLOAT_EQ(F32(p, at + 12 + 4 * (3 * col + row)), static_cast<float>(b.rotation[3 * row + col]));
  EXPECT_FLOAT_EQ(F32(p, at + 48), 0.25f);
  at += 52;
  for (int k = 0; k < 13; ++k) EXPECT_TRUE(std::isnan(F32(p, at + 4 * k))) << k;
}

TEST(QtmProtocol, DataPacketSkeletonLocalAndGlobal) {
  // Root at (100, 0, 0) turned 90 deg about Z; child 50 mm further along world Y, turned 90 + 30.
  const double h = std::sqrt(0.5);
  Frame f;
  SkeletonPose sk;
  SegmentPose root, child, lost;
  root.position_mm = {100, 0, 0};
  root.rotation_xyzw = {0, 0, h, h};
  child.position_mm = {100, 50, 0};
  const double c = std::cos(0.5 * 120 * M_PI / 180), s = std::sin(0.5 * 120 * M_PI / 180);
  child.rotation_xyzw = {0, 0, s, c};
  lost.position_mm = {NAN, NAN, NAN};
  sk.segments = {root, child, lost};
  sk.parents = {-1, 0, 1};
  f.skeletons = {sk};
  for (const bool global : {false, true}) {
    const std::string p =
        MakeDataPacket(f, {global ? ComponentType::kSkeletonGlobal : ComponentType::kSkeleton});
    size_t at = 24;
    EXPECT_EQ(U32(p, at + 4), 18u);  // the wire type of both
    EXPECT_EQ(U32(p, at + 8), 1u);   // skeletons
    EXPECT_EQ(U32(p, at + 12), 3u);  // segments
    at += 16;
    EXPECT_EQ(U32(p, at), 1u);
    EXPECT_FLOAT_EQ(F32(p, at + 4), 100.0f);
    at += 32;
    EXPECT_EQ(U32(p, at), 2u);
    if (global) {
      EXPECT_FLOAT_EQ(F32(p, at + 8), 50.0f);
      EXPECT_NEAR(F32(p, at + 24), s, 1e-6);  // qz
      EXPECT_NEAR(F32(p, at + 28), c, 1e-6);  // qw
    } else {
      // In the root's frame the child is 50 mm along +X (the root's X is world Y), turned 30 deg.
      EXPECT_NEAR(F32(p, at + 4), 50.0f, 1e-4);
      EXPECT_NEAR(F32(p, at + 8), 0.0f, 1e-4);
      EXPECT_NEAR(F32(p, at + 24), std::sin(0.5 * 30 * M_PI / 180), 1e-6);
      EXPECT_NEAR(F32(p, at + 28), std::cos(0.5 * 30 * M_PI / 180), 1e-6);
    }
    at += 32;
    for (int k = 0; k < 7; ++k) EXPECT_TRUE(std::isnan(F32(p, at + 4 + 4 * k))) << k;
    EXPECT_EQ(p.size(), at + 32);
  }
  std::vector<ComponentType> comps;
  std::string err;
  ASSERT_TRUE(ParseComponents({"Skeleton:global", "3D", "skeleton"}, 0, &comps, &err)) << err;
  EXPECT_EQ(comps, (std::vector<ComponentType>{ComponentType::kSkeletonGlobal, ComponentType::k3d,
                                               ComponentType::kSkeleton}));
}

TEST(QtmProtocol, EulerXyzRoundTrips) {
  for (double a : {-2.5, -0.4, 0.0, 0.7, 3.0})
    for (double b : {-1.2, 0.0, 0.3, 1.4})
      for (double c : {-3.0, -0.1, 0.0, 2.2}) {
        const auto e = EulerXyzDeg(RotXyz(a, b, c));
        const auto r = RotXyz(e[0] * M_PI / 180, e[1] * M_PI / 180, e[2] * M_PI / 180);
        const auto r0 = RotXyz(a, b, c);
        for (int k = 0; k < 9; ++k) EXPECT_NEAR(r[k], r0[k], 1e-9);
        EXPECT_NEAR(e[1], b * 180 / M_PI, 1e-9);
      }
  // Gimbal lock still reproduces the matrix.
  const auto r0 = RotXyz(0.4, M_PI / 2, 0.3);
  const auto e = EulerXyzDeg(r0);
  const auto r = RotXyz(e[0] * M_PI / 180, e[1] * M_PI / 180, e[2] * M_PI / 180);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(r[k], r0[k], 1e-6);
}

TEST(QtmProtocol, DataPacket6dEulerMatchesEulerXyzDeg) {
  Frame f;
  BodyPose b;
  b.position_mm = {1, 2, 3};
  b.rotation = RotXyz(0.1, 0.2, 0.3);
  f.bodies = {b};
  const std::string p = MakeDataPacket(f, {ComponentType::k6dEuler});
  EXPECT_EQ(U32(p, 24 + 4), 6u);
  EXPECT_NEAR(F32(p, 24 + 16 + 12), 0.1 * 180 / M_PI, 1e-4);
  EXPECT_NEAR(F32(p, 24 + 16 + 16), 0.2 * 180 / M_PI, 1e-4);
  EXPECT_NEAR(F32(p, 24 + 16 + 20), 0.3 * 180 / M_PI, 1e-4);
}

TEST(QtmProtocol, ParseStreamFrames) {
  StreamRequest r;
  std::string err;
  ASSERT_TRUE(ParseStreamFrames(SplitWords("AllFrames 3D 6D"), &r, &err)) << err;
  EXPECT_EQ(r.rate.kind, StreamRate::Kind::kAllFrames);
  ASSERT_EQ(r.components.size(), 2u);
  EXPECT_EQ(r.components[1], ComponentType::k6d);
  EXPECT_FALSE(r.udp);

  ASSERT_TRUE(ParseStreamFrames(SplitWords("frequency:100 UDP:4545 3dres 6deulerres"), &r, &err)) << err;
  EXPECT_EQ(r.rate.kind, StreamRate::Kind::kFrequency);
  EXPECT_EQ(r.rate.value, 100.0);
  EXPECT_TRUE(r.udp);
  EXPECT_EQ(r.udp_port, 4545);
  EXPECT_TRUE(r.udp_address.empty());

  ASSERT_TRUE(ParseStreamFrames(SplitWords("FrequencyDivisor:4 UDP:127.0.0.1:6734 3DNoLabels"), &r, &err)) << err;
  EXPECT_EQ(r.rate.kind, StreamRate::Kind::kFrequencyDivisor);
  EXPECT_EQ(r.rate.value, 4.0);
  EXPECT_EQ(r.udp_address, "127.0.0.1");
  EXPECT_EQ(r.udp_port, 6734);

  ASSERT_TRUE(ParseStreamFrames(SplitWords("Stop"), &r, &err));
  EXPECT_TRUE(r.stop);

  for (const char* bad : {"", "Sometimes 3D", "Frequency:0 3D", "Frequency:abc 3D", "FrequencyDivisor:1.5 3D",
                          "AllFrames", "AllFrames UDP:0 3D", "AllFrames UDP:70000 3D", "AllFrames 3D bogus"}) {
    EXPECT_FALSE(ParseStreamFrames(SplitWords(bad), &r, &err)) << bad;
    EXPECT_FALSE(err.empty());
  }
  EXPECT_FALSE(ParseStreamFrames(SplitWords("AllFrames 2D"), &r, &err));
  EXPECT_NE(err.find("2D"), std::string::npos);
  EXPECT_NE(err.find("not provided"), std::string::npos);
}

TEST(QtmProtocol, VersionParsingAndRange) {
  ProtocolVersion v;
  ASSERT_TRUE(ParseVersion("1.25", &v));
  EXPECT_EQ(v.minor, 25);
  EXPECT_TRUE(IsSupportedVersion(v));
  EXPECT_TRUE(IsSupportedVersion({1, 19}));
  EXPECT_FALSE(IsSupportedVersion({1, 7}));
  EXPECT_FALSE(IsSupportedVersion({2, 0}));
  EXPECT_FALSE(ParseVersion("1.25x", &v));
  EXPECT_FALSE(ParseVersion("banana", &v));
  // Digits beyond int range were undefined behaviour in sscanf and in the range check.
  EXPECT_FALSE(ParseVersion("99999999999.1", &v));
  EXPECT_FALSE(ParseVersion("1.", &v));
  EXPECT_FALSE(ParseVersion(".25", &v));
  EXPECT_FALSE(ParseVersion("-1.25", &v));
  EXPECT_FALSE(IsSupportedVersion({2147483647, 2147483647}));
  EXPECT_TRUE(IsSupportedVersion(kMaxVersion));
  EXPECT_FALSE(IsSupportedVersion({kMaxVersion.major, kMaxVersion.minor + 1}));
}

TEST(QtmProtocol, StreamRatesOutsideTheirBoundsAreRefused) {
  StreamRequest r;
  std::string err;
  for (const char* bad : {"Frequency:1e-300 3D", "Frequency:1e300 3D", "Frequency:inf 3D", "Frequency:nan 3D",
                          "FrequencyDivisor:1e300 3D", "FrequencyDivisor:18446744073709551616 3D",
                          "FrequencyDivisor:inf 3D"}) {
    EXPECT_FALSE(ParseStreamFrames(SplitWords(bad), &r, &err)) << bad;
    EXPECT_NE(err.find("StreamFrames: bad frequency"), std::string::npos) << err;
  }
  ASSERT_TRUE(ParseStreamFrames(SplitWords("Frequency:0.001 3D"), &r, &err)) << err;
  ASSERT_TRUE(ParseStreamFrames(SplitWords("FrequencyDivisor:1000000 3D"), &r, &err)) << err;
}

// Seeded random command lines (protocol words, numbers at and beyond every bound, random bytes)
// through every parsing function the server runs on client input. Each either parses into a
// value within its documented range or fails with a message; the sanitizer pass makes any
// overflow or out-of-bounds read here a failure.
TEST(QtmProtocolFuzz, RandomCommandLinesParseOrSayWhy) {
  static const char* kWords[] = {
      "Version", "QTMVersion", "ByteOrder", "GetState", "GetParameters", "StreamFrames", "GetCurrentFrame",
      "1.25", "1.8", "1.27", "1.28", "0.0", "99999999.1", "2147483647.2147483647", "-1.5", "1.", ".", "1..2",
      "All", "General", "3D", "6D", "Image", "Skeleton:global", "Calibration", "AllFrames", "Stop",
      "Frequency:", "Frequency:100", "Frequency:1e-300", "Frequency:1e300", "Frequency:nan", "Frequency:-5",
      "FrequencyDivisor:4", "FrequencyDivisor:0", "FrequencyDivisor:1e300", "FrequencyDivisor:2.5",
      "FrequencyDivisor:18446744073709551617", "UDP", "UDP:", "UDP:1", "UDP:65536", "UDP:-1", "UDP:4545",
      "UDP:127.0.0.1:4545", "UDP:10.0.0.1:4545", "UDP:::", "udp:a:b:c", "3DRes", "3DNoLabels",
      "3DNoLabelsRes", "6DRes", "6DEuler", "6DEulerRes", "2D", "Analog:1", "", "\t", "\n"};
  Parameters params;
  params.frequency_hz = 262;
  params.labels = {"A", "B<&>\""};
  params.bones = {{"A", "B<&>\""}};
  BodyDefinition body;
  body.name = "p";
  body.point_names = {"A", "B<&>\"", "C"};
  body.points_mm = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  params.bodies = {body};
  std::mt19937_64 rng(21);
  auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  constexpr size_t kNumWords = sizeof kWords / sizeof kWords[0];
  int parsed = 0, refused = 0;
  for (int iter = 0; iter < 20000; ++iter) {
    std::string line;
    const size_t n = pick(6);
    for (size_t w = 0; w < n; ++w) {
      if (pick(8) == 0) {
        for (size_t b = pick(12); b > 0; --b) line += static_cast<char>(rng() & 0xff);
      } else {
        line += kWords[pick(kNumWords)];
      }
      line += " \t\n"[pick(3)];
    }
    const std::vector<std::string> words = SplitWords(line);
    for (const std::string& w : words) {
      ASSERT_FALSE(w.empty());
      ASSERT_TRUE(std::none_of(w.begin(), w.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); }));
    }
    std::string err;
    ProtocolVersion v;
    for (const std::string& w : words) {
      if (ParseVersion(w, &v)) {
        ASSERT_GE(v.major, 0);
        ASSERT_LE(v.major, 9999);
        ASSERT_GE(v.minor, 0);
        ASSERT_LE(v.minor, 9999);
        (void)IsSupportedVersion(v);
      }
    }
    StreamRequest r;
    err.clear();
    if (ParseStreamFrames(words, &r, &err)) {
      ++parsed;
      if (!r.stop) {
        ASSERT_FALSE(r.components.empty()) << line;
        for (ComponentType c : r.components) ASSERT_STRNE(ComponentName(c), "?") << line;
        if (r.rate.kind == StreamRate::Kind::kFrequency) {
          ASSERT_GE(r.rate.value, kMinStreamFrequencyHz) << line;
          ASSERT_LE(r.rate.value, kMaxStreamFrequencyHz) << line;
        } else if (r.rate.kind == StreamRate::Kind::kFrequencyDivisor) {
          ASSERT_GE(r.rate.value, 1.0) << line;
          ASSERT_LE(r.rate.value, kMaxFrequencyDivisor) << line;
          ASSERT_EQ(r.rate.value, std::floor(r.rate.value)) << line;
        }
        if (r.udp) {
          ASSERT_GT(r.udp_port, 0) << line;
        }
      }
    } else {
      ++refused;
      ASSERT_FALSE(err.empty()) << line;
    }
    std::vector<ComponentType> comps;
    err.clear();
    if (!ParseComponents(words, 1, &comps, &err)) {
      ASSERT_FALSE(err.empty()) << line;
    }
    std::vector<std::string> sections;
    for (size_t i = 1; i < words.size(); ++i) sections.push_back(ToLower(words[i]));
    std::string xml;
    err.clear();
    if (ParametersXml(params, sections, pick(2) ? kDefaultVersion : ProtocolVersion{1, 19}, &xml, &err)) {
      ASSERT_EQ(xml.rfind("<QTM_Parameters_Ver_", 0), 0u);
    } else {
      ASSERT_FALSE(err.empty()) << line;
    }
    const std::string reply = MakeStringPacket(PacketType::kError, err);
    ASSERT_EQ(U32(reply, 0), reply.size());
    uint16_t port = 0;
    if (ParseDiscoveryRequest(line.data(), line.size(), &port)) {
      ASSERT_NE(port, 0);
    }
  }
  // The generator reaches both outcomes (a generator that only makes garbage tests nothing).
  EXPECT_GT(parsed, 100);
  EXPECT_GT(refused, 100);
}

TEST(QtmProtocol, ParametersXmlHasLabelsBonesAndVersionedBodies) {
  Parameters p;
  p.frequency_hz = 262;
  p.labels = {"LASI", "RASI", "A&B"};
  p.bones = {{"LASI", "RASI"}};
  BodyDefinition body;
  body.name = "pelvis";
  body.point_names = {"LASI", "RASI", "SACR"};
  body.points_mm = {{0, 100, 0}, {0, -100, 0}, {-150, 0, 0}};
  p.bodies = {body};
  std::string xml, err;
  ASSERT_TRUE(ParametersXml(p, {"general", "3d", "6d"}, {1, 25}, &xml, &err)) << err;
  EXPECT_EQ(xml.rfind("<QTM_Parameters_Ver_1.25>", 0), 0u);
  EXPECT_NE(xml.find("<Frequency>262</Frequency>"), std::string::npos);
  EXPECT_NE(xml.find("<Labels>3</Labels>"), std::string::npos);
  EXPECT_NE(xml.find("<Name>LASI</Name>"), std::string::npos);
  EXPECT_NE(xml.find("<Name>A&amp;B</Name>"), std::string::npos);
  EXPECT_NE(xml.find("<Bone From=\"LASI\" To=\"RASI\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<Points><Point X=\"0\" Y=\"100\" Z=\"0\" Virtual=\"0\" PhysicalId=\"0\" Name=\"LASI\"/>"),
            std::string::npos);
  EXPECT_NE(xml.find("<Enabled>true</Enabled>"), std::string::npos);
  EXPECT_EQ(xml.find("<Bodies>"), std::string::npos);

  ASSERT_TRUE(ParametersXml(p, {"6d"}, {1, 19}, &xml, &err));
  EXPECT_NE(xml.find("<Bodies>1</Bodies>"), std::string::npos);
  EXPECT_NE(xml.find("<Point><X>0</X><Y>100</Y><Z>0</Z></Point>"), std::string::npos);
  EXPECT_EQ(xml.find("<General>"), std::string::npos);

  ASSERT_TRUE(ParametersXml(p, {"6d"}, {1, 22}, &xml, &err));
  EXPECT_EQ(xml.find("<Enabled>"), std::string::npos);  // only from 1.24

  EXPECT_FALSE(ParametersXml(p, {"bogus"}, {1, 25}, &xml, &err));
  EXPECT_NE(err.find("bogus"), std::string::npos);
  ASSERT_TRUE(ParametersXml(p, {"all"}, {1, 25}, &xml, &err));
  EXPECT_NE(xml.find("<The_6D>"), std::string::npos);
}

TEST(QtmProtocol, ParametersXmlSkeletonNestsSegmentsUnderTheirParents) {
  Parameters params;
  SkeletonDefinition sk;
  sk.name = "walker";
  sk.segments = {{"pelvis", 1, -1, {0, 0, 0}}, {"lthigh", 2, 0, {0, -60, -150}}, {"lshank", 3, 1, {0, -470, 0}}};
  params.skeletons = {sk};
  std::string xml, err;
  ASSERT_TRUE(ParametersXml(params, {"skeleton"}, ProtocolVersion{1, 25}, &xml, &err)) << err;
  const std::string want =
      "<Skeletons><Skeleton Name=\"walker\"><Solver>Global Optimization</Solver><Scale>1</Scale><Segments>"
      "<Segment Name=\"pelvis\" ID=\"1\"><Solver>";
  EXPECT_NE(xml.find(want), std::string::npos) << xml;
  const size_t thigh = xml.find("<Segment Name=\"lthigh\" ID=\"2\" Parent_ID=\"1\">");
  const size_t shank = xml.find("<Segment Name=\"lshank\" ID=\"3\" Parent_ID=\"2\">");
  ASSERT_NE(thigh, std::string::npos);
  ASSERT_NE(shank, std::string::npos);
  EXPECT_LT(thigh, shank);
  EXPECT_NE(xml.find("<Position X=\"0\" Y=\"-470\" Z=\"0\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("</Segment></Segment></Segment></Segments></Skeleton></Skeletons>"), std::string::npos);
}

TEST(QtmProtocol, DiscoveryRequestAndResponse) {
  char req[10];
  const uint32_t len = 10, type = 7;
  std::memcpy(req, &len, 4);
  std::memcpy(req + 4, &type, 4);
  req[8] = static_cast<char>(0x12);
  req[9] = static_cast<char>(0x34);
  uint16_t port = 0;
  ASSERT_TRUE(ParseDiscoveryRequest(req, 10, &port));
  EXPECT_EQ(port, 0x1234);
  EXPECT_FALSE(ParseDiscoveryRequest(req, 9, &port));
  req[4] = 1;
  EXPECT_FALSE(ParseDiscoveryRequest(req, 10, &port));

  const std::string r = MakeDiscoveryResponse("studio", 22222);
  EXPECT_EQ(U32(r, 0), r.size());
  EXPECT_EQ(U32(r, 4), 1u);
  EXPECT_EQ(r.substr(8, 6), "studio");
  EXPECT_EQ(static_cast<uint8_t>(r[r.size() - 2]) << 8 | static_cast<uint8_t>(r.back()), 22222);
}

}  // namespace
}  // namespace ptm::stream
