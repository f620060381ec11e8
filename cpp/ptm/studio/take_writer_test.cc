#include "ptm/studio/take_writer.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

namespace ptm::studio {
namespace {

std::string TempPath(const char* name) {
  return std::string(::testing::TempDir()) + "/" + name + "_" + std::to_string(::getpid());
}

std::vector<uint8_t> ReadAll(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

FrameRecord MakeFrame(int64_t k) {
  FrameRecord f;
  f.frame_index = k;
  f.timestamp_ns = k * 3816794;
  CameraRecord c;
  c.camera = 1;
  c.pan_rad = 0.25;
  c.tilt_rad = 0.5;
  c.encoder.push_back({k * 1000, 0.2, 0.4});
  c.centroids.push_back({10.5, 20.25, 1});
  f.cameras.push_back(c);
  f.points.push_back({1, 2, 3, 0.1f, 0.05f, 0.9f, 4, 3});
  f.estimated.push_back({7, 4, 5, 6});
  PartRecord p;
  p.found = true;
  p.rotation = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  f.parts.push_back(p);
  return f;
}

TEST(Crc32, KnownValue) {
  const char* s = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(s), 9), 0xCBF43926u);
}

TEST(TakeWriter, WritesHeaderAndFramesFlushedEveryN) {
  const std::string path = TempPath("take1.ptmt");
  ::unlink(path.c_str());
  TakeHeader h;
  h.camera_ids = {"cam0", "cam1"};
  h.marker_names = {"A", "B\"quoted\""};
  std::string why;
  TakeWriter w;
  ASSERT_TRUE(w.Open(path, h, 3, &why)) << why;
  const auto header_size = ReadAll(path).size();
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(w.Append(MakeFrame(k), &why)) << why;
  EXPECT_EQ(w.frames_flushed(), 3);
  // What is on disk now: the header and exactly the 3 flushed frames, each with a valid CRC.
  const auto bytes = ReadAll(path);
  size_t off = header_size;
  int frames = 0;
  while (off + 12 <= bytes.size()) {
    ASSERT_EQ(std::memcmp(bytes.data() + off, "FRM1", 4), 0);
    uint32_t len, crc;
    std::memcpy(&len, bytes.data() + off + 4, 4);
    std::memcpy(&crc, bytes.data() + off + 8, 4);
    ASSERT_LE(off + 12 + len, bytes.size());
    EXPECT_EQ(Crc32(bytes.data() + off + 12, len), crc);
    int64_t index;
    std::memcpy(&index, bytes.data() + off + 12, 8);
    EXPECT_EQ(index, frames);
    off += 12 + len;
    ++frames;
  }
  EXPECT_EQ(frames, 3);
  ASSERT_TRUE(w.Close(&why));
  EXPECT_GT(ReadAll(path).size(), bytes.size());  // the last 2 frames came with Close
  const std::string head(bytes.begin() + 12, bytes.begin() + header_size);
  EXPECT_NE(head.find("\"marker_names\":[\"A\",\"B\\\"quoted\\\"\"]"), std::string::npos) << head;
  ::unlink(path.c_str());
}

TEST(TakeWriter, RefusesToOverwrite) {
  const std::string path = TempPath("take2.ptmt");
  { std::ofstream(path) << "precious"; }
  TakeWriter w;
  std::string why;
  EXPECT_FALSE(w.Open(path, TakeHeader{}, 1, &why));
  EXPECT_NE(why.find(path), std::string::npos);
  std::ifstream f(path);
  std::string s;
  f >> s;
  EXPECT_EQ(s, "precious");
  ::unlink(path.c_str());
}

}  // namespace
}  // namespace ptm::studio
