#include "ptm/stream/server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <atomic>
#include <thread>

namespace ptm::stream {
namespace {

using namespace std::chrono_literals;

struct Packet {
  uint32_t type = 99;
  std::string body;  // after the 8-byte header
};

// A minimal blocking test client speaking the QTM framing.
class TestClient {
 public:
  explicit TestClient(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    connected_ = connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~TestClient() {
    if (fd_ >= 0) close(fd_);
  }
  bool connected() const { return connected_; }
  void SendRaw(const std::string& bytes) { (void)!send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL); }
  void Command(const std::string& text) {
    std::string p(8, '\0');
    const uint32_t size = static_cast<uint32_t>(8 + text.size() + 1), type = 1;
    std::memcpy(&p[0], &size, 4);
    std::memcpy(&p[4], &type, 4);
    p += text;
    p += '\0';
    SendRaw(p);
  }
  // Next packet, or type 99 on timeout, 98 on close.
  Packet Read(std::chrono::milliseconds timeout = 2000ms) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (buf_.size() >= 8) {
        uint32_t size, type;
        std::memcpy(&size, buf_.data(), 4);
        std::memcpy(&type, buf_.data() + 4, 4);
        if (buf_.size() >= size) {
          Packet p{type, buf_.substr(8, size - 8)};
          buf_.erase(0, size);
          return p;
        }
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return {99, ""};
      pollfd pfd{fd_, POLLIN, 0};
      if (poll(&pfd, 1, static_cast<int>(left.count())) <= 0) continue;
      char tmp[65536];
      const ssize_t n = recv(fd_, tmp, sizeof tmp, 0);
      if (n <= 0) return {98, ""};
      buf_.append(tmp, static_cast<size_t>(n));
    }
  }
  // Skips events; returns the next non-event packet.
  Packet ReadReply(std::chrono::milliseconds timeout = 2000ms) {
    for (;;) {
      Packet p = Read(timeout);
      if (p.type != 6) return p;
    }
  }
  bool ClosedWithin(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (Read(100ms).type == 98) return true;
    }
    return false;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  std::string buf_;
};

std::string Text(const Packet& p) {
  std::string s = p.body;
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

// Returns once the server has handled every command `c` sent before, and dispatched every frame
// published before: it answers one client's commands in order, and a frame published before a
// command was read is dispatched at the latest on the loop after it. Returns the packets that
// came first (without the two "ByteOrder" replies). No sleep, whatever the machine's load.
std::vector<Packet> Drain(TestClient& c) {
  std::vector<Packet> before;
  for (int round = 0; round < 2; ++round) {
    c.Command("ByteOrder");
    for (;;) {
      const Packet p = c.Read(10000ms);
      if (p.type == 99 || p.type == 98) {
        ADD_FAILURE() << (p.type == 99 ? "no answer to ByteOrder" : "closed before ByteOrder was answered");
        return before;
      }
      if (p.type == 1 && Text(p) == "Byte order is little endian") break;
      before.push_back(p);
    }
  }
  return before;
}

int CountData(const std::vector<Packet>& packets) {
  int n = 0;
  for (const Packet& p : packets) n += p.type == 3;
  return n;
}

uint32_t FrameNumber(const Packet& p) {
  uint32_t f;
  std::memcpy(&f, p.body.data() + 8, 4);
  return f;
}

ServerOptions TestOptions() {
  ServerOptions o;
  o.command_port = 0;
  o.discovery_port = 0;
  return o;
}

Parameters TwoMarkersOneBody() {
  Parameters p;
  p.frequency_hz = 100;
  p.labels = {"A", "B"};
  BodyDefinition b;
  b.name = "body";
  b.points_mm = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  p.bodies = {b};
  return p;
}

Frame MakeFrame(uint32_t n, size_t extra_unlabeled = 0) {
  Frame f;
  f.frame_number = n;
  f.timestamp_us = 10000LL * n;
  f.points_mm = {{1.0 * n, 2, 3}, {NAN, NAN, NAN}};
  f.bodies.resize(1);
  f.bodies[0].position_mm = {5, 6, 7};
  f.unlabeled_mm.assign(extra_unlabeled, {1, 2, 3});
  return f;
}

void Handshake(TestClient& c, const char* version = "1.25") {
  ASSERT_TRUE(c.connected());
  Packet w = c.Read();
  ASSERT_EQ(w.type, 1u);
  ASSERT_EQ(Text(w), "QTM RT Interface connected");
  c.Command(std::string("Version ") + version);
  Packet v = c.ReadReply();
  ASSERT_EQ(v.type, 1u) << Text(v);
  ASSERT_EQ(Text(v), std::string("Version set to ") + version);
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<Server>(TestOptions());
    std::string err;
    ASSERT_TRUE(server_->Start(&err)) << err;
    server_->SetParameters(TwoMarkersOneBody());
  }
  std::unique_ptr<Server> server_;
};

TEST_F(ServerTest, HandshakeAndSimpleCommands) {
  TestClient c(server_->command_port());
  Handshake(c);
  c.Command("ByteOrder");
  EXPECT_EQ(Text(c.ReadReply()), "Byte order is little endian");
  c.Command("QTMVersion");
  EXPECT_NE(Text(c.ReadReply()).find("QTM Version is"), std::string::npos);
  c.Command("Version");
  EXPECT_EQ(Text(c.ReadReply()), "Version is 1.25");
  c.Command("Version 1.3");
  Packet e = c.ReadReply();
  EXPECT_EQ(e.type, 0u);
  EXPECT_NE(Text(e).find("NOT supported"), std::string::npos);
  c.Command("GetState");
  Packet st = c.Read();
  ASSERT_EQ(st.type, 6u);
  ASSERT_EQ(st.body.size(), 1u);
  c.Command("TakeControl secret");
  Packet tc = c.ReadReply();
  EXPECT_EQ(tc.type, 0u);
  EXPECT_NE(Text(tc).find("read-only"), std::string::npos);
  c.Command("Bogus");
  EXPECT_EQ(c.ReadReply().type, 0u);
  c.Command("GetParameters 3D 6D");
  Packet x = c.ReadReply();
  ASSERT_EQ(x.type, 2u);
  EXPECT_NE(Text(x).find("<Name>A</Name>"), std::string::npos);
  EXPECT_NE(Text(x).find("<Name>body</Name>"), std::string::npos);
  c.Command("Disconnect");
  EXPECT_TRUE(c.ClosedWithin(1000ms));
  EXPECT_EQ(server_->Stats().clients_dropped, 0u);  // a polite disconnect is not a violation
}

TEST_F(ServerTest, StreamsEveryFrameOverTcpWithThePublishersNumbers) {
  TestClient c(server_->command_port());
  Handshake(c);
  c.Command("StreamFrames AllFrames 3D 6D");
  Drain(c);
  for (uint32_t n = 100; n < 120; ++n) server_->Publish(MakeFrame(n));
  for (uint32_t n = 100; n < 120; ++n) {
    Packet p = c.ReadReply();
    ASSERT_EQ(p.type, 3u);
    EXPECT_EQ(FrameNumber(p), n);
  }
  c.Command("StreamFrames Stop");
  Drain(c);
  server_->Publish(MakeFrame(200));
  EXPECT_EQ(CountData(Drain(c)), 0);  // nothing after Stop
}

TEST_F(ServerTest, FrequencyDivisorAndFrequencyThinTheStream) {
  TestClient a(server_->command_port()), b(server_->command_port());
  Handshake(a);
  Handshake(b);
  a.Command("StreamFrames FrequencyDivisor:4 3D");
  b.Command("StreamFrames Frequency:25 3D");  // frames are 10 ms apart -> every 4th
  Drain(a);
  Drain(b);
  for (uint32_t n = 0; n < 40; ++n) server_->Publish(MakeFrame(n));
  int got_a = 0, got_b = 0;
  for (const Packet& p : Drain(a)) {
    if (p.type != 3) continue;
    EXPECT_EQ(FrameNumber(p) % 4, 0u);
    ++got_a;
  }
  got_b = CountData(Drain(b));
  EXPECT_EQ(got_a, 10);
  EXPECT_EQ(got_b, 10);
}

TEST_F(ServerTest, StreamsOverUdpToTheClientsAddress) {
  const int udp = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(bind(udp, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  getsockname(udp, reinterpret_cast<sockaddr*>(&a), &len);
  TestClient c(server_->command_port());
  Handshake(c);
  c.Command("StreamFrames AllFrames UDP:" + std::to_string(ntohs(a.sin_port)) + " 3DRes 6DEuler");
  Drain(c);
  for (uint32_t n = 1; n <= 5; ++n) server_->Publish(MakeFrame(n));
  for (uint32_t n = 1; n <= 5; ++n) {
    pollfd pfd{udp, POLLIN, 0};
    ASSERT_EQ(poll(&pfd, 1, 2000), 1);
    char buf[2048];
    const ssize_t got = recv(udp, buf, sizeof buf, 0);
    ASSERT_GT(got, 24);
    uint32_t size, type, frame;
    std::memcpy(&size, buf, 4);
    std::memcpy(&type, buf + 4, 4);
    std::memcpy(&frame, buf + 16, 4);
    EXPECT_EQ(size, static_cast<uint32_t>(got));
    EXPECT_EQ(type, 3u);
    EXPECT_EQ(frame, n);
  }
  close(udp);
  // Redirecting UDP to another host is refused by default.
  c.Command("StreamFrames AllFrames UDP:192.0.2.77:5000 3D");
  Packet e = c.ReadReply();
  EXPECT_EQ(e.type, 0u);
  EXPECT_NE(Text(e).find("disabled"), std::string::npos);
}

TEST_F(ServerTest, GetCurrentFrameBeforeAndAfterData) {
  TestClient c(server_->command_port());
  Handshake(c);
  c.Command("GetCurrentFrame 3D");
  EXPECT_EQ(c.ReadReply().type, 4u);  // no more data
  server_->Publish(MakeFrame(7));
  Drain(c);  // frame 7 is dispatched, so it is the latest
  c.Command("GetCurrentFrame 3D 6DRes");
  Packet p = c.ReadReply();
  ASSERT_EQ(p.type, 3u);
  EXPECT_EQ(FrameNumber(p), 7u);
  c.Command("GetCurrentFrame Analog");
  Packet e = c.ReadReply();
  EXPECT_EQ(e.type, 0u);
  EXPECT_NE(Text(e).find("Analog"), std::string::npos);
}

TEST_F(ServerTest, EventsReachClientsAndSetTheState) {
  TestClient c(server_->command_port());
  Handshake(c);
  server_->SendEvent(Event::kCaptureStarted);
  Packet e = c.Read();
  ASSERT_EQ(e.type, 6u);
  EXPECT_EQ(e.body[0], 3);
  c.Command("GetState");
  Packet s = c.Read();
  ASSERT_EQ(s.type, 6u);
  EXPECT_EQ(s.body[0], 3);
}

TEST_F(ServerTest, MismatchedFramesAreRejectedAndCounted) {
  Frame f = MakeFrame(1);
  f.points_mm.pop_back();
  server_->Publish(f);
  EXPECT_EQ(server_->Stats().frames_rejected, 1u);
  EXPECT_EQ(server_->Stats().frames_published, 0u);
}

TEST_F(ServerTest, SlowClientDropsOldestAndNeverSlowsThePublisherOrOthers) {
  // A client that streams big frames but never reads, beside one that reads every frame. The
  // publisher goes in lockstep with the reading client (so its own pace never matters); the
  // slow one's queue fills and drops oldest-first. Publish's latency is in stream_benchmark.
  TestClient slow(server_->command_port());
  Handshake(slow);
  slow.Command("StreamFrames AllFrames 3DNoLabels");
  Drain(slow);
  TestClient fast(server_->command_port());
  Handshake(fast);
  fast.Command("StreamFrames AllFrames 3D");
  Drain(fast);
  const int kFrames = 600;
  for (int n = 0; n < kFrames; ++n) {
    server_->Publish(MakeFrame(static_cast<uint32_t>(n), 2000));  // ~32 kB per packet for the slow client
    const Packet p = fast.ReadReply(10000ms);
    ASSERT_EQ(p.type, 3u) << "frame " << n;
    ASSERT_EQ(FrameNumber(p), static_cast<uint32_t>(n));
  }
  const auto clients = server_->Clients();
  ASSERT_EQ(clients.size(), 2u);
  EXPECT_GT(clients[0].frames_dropped, 0u);
  EXPECT_EQ(clients[1].frames_dropped, 0u);
  EXPECT_EQ(clients[1].frames_sent, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(server_->Stats().ingress_dropped, 0u);
}

TEST_F(ServerTest, GarbageHugeAndTruncatedPacketsDropOnlyThatClient) {
  TestClient good(server_->command_port());
  Handshake(good);
  good.Command("StreamFrames AllFrames 3D");
  std::mt19937 rng(1234);
  int dropped = 0;
  for (int k = 0; k < 20; ++k) {
    TestClient bad(server_->command_port());
    ASSERT_TRUE(bad.connected());
    std::string junk(8 + rng() % 300, '\0');  // at least a header, so it is judged at once
    for (char& ch : junk) ch = static_cast<char>(rng());
    bad.SendRaw(junk);
    if (bad.ClosedWithin(10000ms)) ++dropped;  // a bound on a hang only
  }
  {  // a header claiming 2 GB
    TestClient bad(server_->command_port());
    bad.Read();
    std::string h(8, '\0');
    const uint32_t size = 0x7fffffff, type = 1;
    std::memcpy(&h[0], &size, 4);
    std::memcpy(&h[4], &type, 4);
    bad.SendRaw(h);
    Packet e = bad.Read();
    EXPECT_EQ(e.type, 0u);
    EXPECT_TRUE(bad.ClosedWithin(1000ms));
  }
  {  // truncated packet, then disconnect mid-packet
    TestClient bad(server_->command_port());
    bad.Read();
    std::string h(8, '\0');
    const uint32_t size = 100, type = 1;
    std::memcpy(&h[0], &size, 4);
    std::memcpy(&h[4], &type, 4);
    bad.SendRaw(h + "StreamFr");
  }
  // Each is dropped: an invalid header at once, a valid one as stalled mid-packet.
  EXPECT_EQ(dropped, 20);
  for (uint32_t n = 0; n < 10; ++n) server_->Publish(MakeFrame(n));
  for (uint32_t n = 0; n < 10; ++n) {
    Packet p = good.ReadReply();
    ASSERT_EQ(p.type, 3u);
    EXPECT_EQ(FrameNumber(p), n);
  }
  EXPECT_TRUE(server_->running());
}

TEST_F(ServerTest, CommandFloodDoesNotStarveOtherClients) {
  TestClient good(server_->command_port());
  Handshake(good);
  good.Command("StreamFrames AllFrames 3D");
  Drain(good);
  TestClient flood(server_->command_port());
  ASSERT_TRUE(flood.connected());
  std::string burst;
  const std::string cmd = "StreamFrames Stop";  // no reply, so no backlog limit kicks in
  for (int i = 0; i < 2000; ++i) {
    std::string p(8, '\0');
    const uint32_t size = static_cast<uint32_t>(8 + cmd.size() + 1), type = 1;
    std::memcpy(&p[0], &size, 4);
    std::memcpy(&p[4], &type, 4);
    burst += p + cmd + '\0';
  }
  std::atomic<bool> stop{false};
  std::thread flooder([&] {
    while (!stop) flood.SendRaw(burst);
  });
  // Frames go out once the flood is in full flow (counted by the server, not timed).
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (server_->Stats().commands < 10000u && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(1ms);
  ASSERT_GE(server_->Stats().commands, 10000u);
  for (uint32_t n = 0; n < 100; ++n) {
    server_->Publish(MakeFrame(n));
    std::this_thread::sleep_for(2ms);
  }
  for (uint32_t n = 0; n < 100; ++n) {
    Packet p = good.ReadReply(10000ms);
    ASSERT_EQ(p.type, 3u) << "frame " << n;
    EXPECT_EQ(FrameNumber(p), n);
  }
  stop = true;
  flooder.join();
}

// Seeded random sessions on the command port: each client sends a few packets (grammar-built
// commands with arguments at and beyond every bound, random text, random bytes, bad sizes and
// types, packets cut short), then "QTMVersion". The server must answer it or close the
// connection (a stalled or violating client is dropped), never hang, and stay up for the next
// client. Bounds are generous (seconds) and only catch a hang; nothing here measures speed.
TEST(ServerFuzz, RandomSessionsAreAnsweredOrClosedAndTheServerStaysUp) {
  ServerOptions o = TestOptions();
  o.partial_packet_timeout_ms = 50;  // packets cut short are dropped quickly
  Server server(o);
  std::string err;
  ASSERT_TRUE(server.Start(&err)) << err;
  server.SetParameters(TwoMarkersOneBody());
  server.Publish(MakeFrame(1, 2));  // so that GetCurrentFrame has data
  static const char* kCommands[] = {"Version", "QTMVersion", "ByteOrder", "GetState", "GetLastEvent",
                                    "GetParameters", "StreamFrames", "GetCurrentFrame", "TakeControl",
                                    "Start", "Quit", "Bogus", "version", "streamframes", "Disconnect"};
  static const char* kArgs[] = {
      "1.25", "1.8", "1.99", "99999999.1", "2147483647.2147483647", "-1.5", "All", "General", "3D", "6D",
      "Image", "Skeleton:global", "AllFrames", "Stop", "Frequency:1e-300", "Frequency:1e300",
      "Frequency:nan", "FrequencyDivisor:0", "FrequencyDivisor:1e300", "FrequencyDivisor:3", "UDP:",
      "UDP:65536", "UDP:127.0.0.1:9", "UDP:10.0.0.1:9", "UDP:::", "3DRes", "6DEulerRes", "3DNoLabels", "2D"};
  std::mt19937_64 rng(2121);
  auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  auto packet = [](uint32_t size, uint32_t type, const std::string& body) {
    std::string p(8, '\0');
    std::memcpy(&p[0], &size, 4);
    std::memcpy(&p[4], &type, 4);
    return p + body;
  };
  int answered = 0, closed = 0;
  for (int session = 0; session < 150; ++session) {
    TestClient c(server.command_port());
    ASSERT_TRUE(c.connected()) << "session " << session << ": the server stopped accepting";
    ASSERT_EQ(c.Read(5000ms).type, 1u) << "session " << session << ": no welcome";
    std::string sent;
    for (size_t k = 1 + pick(3); k > 0; --k) {
      std::string text;
      switch (pick(8)) {
        case 0: {  // random bytes, no framing
          for (size_t b = 1 + pick(40); b > 0; --b) text += static_cast<char>(rng() & 0xff);
          sent += text;
          continue;
        }
        case 1:  // a size out of range or below the header
          sent += packet(pick(2) ? static_cast<uint32_t>(pick(8)) : 0x7fffffffu + static_cast<uint32_t>(pick(9)), 1,
                         "Version");
          continue;
        case 2:  // an unknown or server-to-client packet type
          sent += packet(8 + 4, static_cast<uint32_t>(pick(2) ? 3 + pick(6) : rng()), "abcd");
          continue;
        case 3:  // framed random text, with NULs inside
          for (size_t b = pick(60); b > 0; --b) text += static_cast<char>(rng() & 0xff);
          break;
        default:  // a command from the grammar
          text = kCommands[pick(sizeof kCommands / sizeof kCommands[0])];
          for (size_t a = pick(4); a > 0; --a) text += std::string(" ") + kArgs[pick(sizeof kArgs / sizeof kArgs[0])];
      }
      text += '\0';
      const uint32_t type = pick(10) == 0 ? 2u : 1u;  // XML packets are refused
      std::string p = packet(static_cast<uint32_t>(8 + text.size()), type, text);
      if (pick(12) == 0) p.resize(pick(p.size()));  // cut short: the rest never comes
      sent += p;
    }
    c.SendRaw(sent);
    c.Command("QTMVersion");
    // A packet cut short can swallow the probe (it completes that packet, or waits for more):
    // without an answer, probe again. Only a server that never answers or closes exhausts these.
    bool done = false;
    int probes = 1;
    while (!done) {
      const Packet p = c.Read(2000ms);
      if (p.type == 99) {
        ASSERT_LT(probes, 20) << "session " << session << ": neither answered nor closed";
        c.Command("QTMVersion");
        ++probes;
        continue;
      }
      if (p.type == 98) {
        ++closed;
        done = true;
      } else {
        ASSERT_LE(p.type, 6u) << "session " << session;
        if (p.type == 1 && Text(p).rfind("QTM Version is", 0) == 0) {
          ++answered;
          done = true;
        }
      }
    }
  }
  EXPECT_GT(answered, 20);  // both outcomes were reached
  EXPECT_GT(closed, 20);
  TestClient after(server.command_port());
  Handshake(after);
  EXPECT_TRUE(server.running());
  EXPECT_EQ(server.Stats().clients_accepted, 151u);
}

TEST(ServerStall, ClientStuckMidPacketIsDropped) {
  ServerOptions o = TestOptions();
  o.partial_packet_timeout_ms = 200;
  Server server(o);
  std::string err;
  ASSERT_TRUE(server.Start(&err)) << err;
  TestClient c(server.command_port());
  c.Read();
  std::string h(8, '\0');
  const uint32_t size = 50, type = 1;
  std::memcpy(&h[0], &size, 4);
  std::memcpy(&h[4], &type, 4);
  c.SendRaw(h + "Get");
  EXPECT_TRUE(c.ClosedWithin(2000ms));
  EXPECT_EQ(server.Stats().clients_dropped, 1u);
}

TEST(ServerLimits, TooManyClientsAreTurnedAway) {
  ServerOptions o = TestOptions();
  o.max_clients = 2;
  Server server(o);
  std::string err;
  ASSERT_TRUE(server.Start(&err)) << err;
  TestClient a(server.command_port()), b(server.command_port());
  EXPECT_EQ(a.Read().type, 1u);
  EXPECT_EQ(b.Read().type, 1u);
  TestClient c(server.command_port());
  Packet e = c.Read();
  EXPECT_EQ(e.type, 0u);
  EXPECT_NE(Text(e).find("Too many"), std::string::npos);
}

TEST(ServerShutdown, ClientsAreToldQtmIsShuttingDown) {
  Server server(TestOptions());
  std::string err;
  ASSERT_TRUE(server.Start(&err)) << err;
  TestClient c(server.command_port());
  Handshake(c);
  server.Stop();
  Packet e = c.Read();
  ASSERT_EQ(e.type, 6u);
  EXPECT_EQ(e.body[0], static_cast<char>(Event::kQtmShuttingDown));
  EXPECT_TRUE(c.ClosedWithin(1000ms));
  EXPECT_FALSE(server.running());
}

TEST(ServerLegacyPort, ServesTheSameProtocolOnTheBasePortWhenEnabled) {
  // Find a free port for the "legacy" (QTM base) port.
  const int probe = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(bind(probe, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  getsockname(probe, reinterpret_cast<sockaddr*>(&a), &len);
  close(probe);
  ServerOptions o = TestOptions();
  o.legacy_port = ntohs(a.sin_port);
  Server server(o);
  std::string err;
  ASSERT_TRUE(server.Start(&err)) << err;
  EXPECT_EQ(server.legacy_port(), o.legacy_port);
  TestClient c(server.legacy_port());
  Handshake(c, "1.19");
}

TEST(ServerBind, ListensOnLoopbackOnlyByDefault) {
  in_addr other{};
  bool found = false;
  ifaddrs* ifs = nullptr;
  if (getifaddrs(&ifs) == 0) {
    for (ifaddrs* i = ifs; i; i = i->ifa_next) {
      if (!i->ifa_addr || i->ifa_addr->sa_family != AF_INET) continue;
      const in_addr a = reinterpret_cast<sockaddr_in*>(i->ifa_addr)->sin_addr;
      if ((ntohl(a.s_addr) >> 24) != 127) {
        other = a;
        found = true;
        break;
      }
    }
    freeifaddrs(ifs);
  }
  if (!found) GTEST_SKIP() << "no non-loopback IPv4 interface on this machine";
  Server server(TestOptions());
  std::string err;
  ASSERT_TRUE(server.Start(&err)) << err;
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr = other;
  sa.sin_port = htons(static_cast<uint16_t>(server.command_port()));
  EXPECT_NE(connect(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa), 0);
  close(fd);
  TestClient ok(server.command_port());  // while loopback works
  EXPECT_EQ(ok.Read().type, 1u);
}

TEST(ServerOptionsTest, CheckNamesTheField) {
  ServerOptions o;
  o.bind_address = "localhost-ish";
  try {
    o.Check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bind_address"), std::string::npos);
  }
  o = ServerOptions{};
  o.queue_frames = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

TEST(ServerBind, PortInUseIsReportedWithTheAddress) {
  Server a(TestOptions());
  std::string err;
  ASSERT_TRUE(a.Start(&err)) << err;
  ServerOptions o = TestOptions();
  o.command_port = a.command_port();
  Server b(o);
  EXPECT_FALSE(b.Start(&err));
  EXPECT_NE(err.find("127.0.0.1:" + std::to_string(a.command_port())), std::string::npos) << err;
}

TEST_F(ServerTest, AnswersDiscoveryLikeQtm) {
  const int udp = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in me{};
  me.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &me.sin_addr);
  ASSERT_EQ(bind(udp, reinterpret_cast<sockaddr*>(&me), sizeof me), 0);
  socklen_t len = sizeof me;
  getsockname(udp, reinterpret_cast<sockaddr*>(&me), &len);
  char req[10];
  const uint32_t size = 10, type = 7;
  std::memcpy(req, &size, 4);
  std::memcpy(req + 4, &type, 4);
  const uint16_t port = ntohs(me.sin_port);
  req[8] = static_cast<char>(port >> 8);
  req[9] = static_cast<char>(port & 0xff);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(server_->discovery_port()));
  inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
  sendto(udp, req, 10, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  pollfd pfd{udp, POLLIN, 0};
  ASSERT_EQ(poll(&pfd, 1, 2000), 1);
  char buf[512];
  const ssize_t n = recv(udp, buf, sizeof buf, 0);
  ASSERT_GT(n, 11);
  const int base = (static_cast<uint8_t>(buf[n - 2]) << 8) | static_cast<uint8_t>(buf[n - 1]);
  EXPECT_EQ(base, server_->command_port() - 1);  // QTM announces the base port; LE is base + 1
  EXPECT_NE(std::string(buf + 8).find("ptmocap"), std::string::npos);
  close(udp);
}

}  // namespace
}  // namespace ptm::stream
