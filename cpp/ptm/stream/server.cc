#include "ptm/stream/server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>

namespace ptm::stream {

namespace {

using Clock = std::chrono::steady_clock;

std::string AddrText(const sockaddr_in& a) {
  char ip[INET_ADDRSTRLEN] = {0};
  inet_ntop(AF_INET, &a.sin_addr, ip, sizeof ip);
  return std::string(ip) + ":" + std::to_string(ntohs(a.sin_port));
}

bool IsLoopback(const in_addr& a) { return (ntohl(a.s_addr) >> 24) == 127; }

void SetNonBlocking(int fd) { fcntl(fd, F_SETFL, fcntl(fd, F_GETFL, 0) | O_NONBLOCK); }

// Opens a socket of `type` bound to address:port; returns -1 and fills *error.
int BindSocket(int type, const in_addr& address, int port, bool reuse, std::string* error, const char* what,
               int* bound_port) {
  const int fd = socket(AF_INET, type | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    *error = std::string("stream: cannot create ") + what + " socket: " + std::strerror(errno);
    return -1;
  }
  int one = 1;
  if (reuse) setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr = address;
  sa.sin_port = htons(static_cast<uint16_t>(port));
  if (bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
    char ip[INET_ADDRSTRLEN] = {0};
    inet_ntop(AF_INET, &address, ip, sizeof ip);
    *error = std::string("stream: cannot bind ") + what + " to " + ip + ":" + std::to_string(port) + ": " +
             std::strerror(errno);
    close(fd);
    return -1;
  }
  socklen_t len = sizeof sa;
  getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
  if (bound_port) *bound_port = ntohs(sa.sin_port);
  SetNonBlocking(fd);
  return fd;
}

std::string ComponentKey(const std::vector<ComponentType>& cs) {
  std::string k;
  for (ComponentType c : cs) {  // the whole value: Skeleton and Skeleton:global share a wire type
    const uint32_t v = static_cast<uint32_t>(c);
    k.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  return k;
}

std::string ComponentText(const std::vector<ComponentType>& cs) {
  std::string t;
  for (ComponentType c : cs) t += (t.empty() ? "" : " ") + std::string(ComponentName(c));
  return t;
}

}  // namespace

void ServerOptions::Check() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("ServerOptions: " + m); };
  in_addr a{};
  if (inet_pton(AF_INET, bind_address.c_str(), &a) != 1)
    fail("bind_address '" + bind_address + "' is not an IPv4 address");
  if (command_port < 0 || command_port > 65535) fail("command_port " + std::to_string(command_port) + " out of range");
  if (legacy_port < 0 || legacy_port > 65535) fail("legacy_port " + std::to_string(legacy_port) + " out of range");
  if (discovery_port < -1 || discovery_port > 65535)
    fail("discovery_port " + std::to_string(discovery_port) + " out of range (-1 = off)");
  if (max_clients < 1) fail("max_clients must be >= 1, got " + std::to_string(max_clients));
  if (queue_frames < 1) fail("queue_frames must be >= 1, got " + std::to_string(queue_frames));
  if (ingress_frames < 1) fail("ingress_frames must be >= 1, got " + std::to_string(ingress_frames));
  if (max_packet_bytes < 64) fail("max_packet_bytes must be >= 64, got " + std::to_string(max_packet_bytes));
  if (max_backlog_bytes < max_packet_bytes) fail("max_backlog_bytes must be >= max_packet_bytes");
  if (send_buffer_bytes < 0) fail("send_buffer_bytes must be >= 0 (0 = system default)");
  if (partial_packet_timeout_ms < 1) fail("partial_packet_timeout_ms must be >= 1");
}

struct Server::Client {
  int id = 0;
  int fd = -1;
  sockaddr_in peer{};
  std::string peer_text;
  std::string in;
  Clock::time_point partial_since{};
  struct Out {
    std::shared_ptr<const std::string> data;
    bool frame = false;
  };
  std::deque<Out> out;
  size_t out_offset = 0;     // bytes of out.front() already written
  size_t backlog_bytes = 0;  // bytes queued in out
  size_t control_bytes = 0;  // of which replies and events (never dropped)
  int queued_frames = 0;
  ProtocolVersion version = kDefaultVersion;
  bool streaming = false;
  StreamRequest request;
  std::string key;           // component key for the per-frame encoding cache
  sockaddr_in udp_dest{};
  bool have_next = false;
  int64_t next_send_us = 0;
  uint64_t divisor_count = 0;
  uint64_t frames_sent = 0;
  uint64_t frames_dropped = 0;
  bool dead = false;
};

struct Server::Shared {
  // Publisher -> network thread.
  std::mutex ingress_mu;
  std::deque<std::shared_ptr<const Frame>> ingress;
  std::atomic<bool> wake_pending{false};
  int wake_fd = -1;

  std::mutex params_mu;
  Parameters params;
  bool params_set = false;
  std::atomic<size_t> num_labels{0};
  std::atomic<size_t> num_bodies{0};
  std::atomic<bool> check_sizes{false};

  std::mutex events_mu;
  std::vector<Event> events;
  std::atomic<uint8_t> state{static_cast<uint8_t>(Event::kConnected)};

  std::atomic<uint64_t> frames_published{0}, frames_rejected{0}, ingress_dropped{0};
  std::atomic<uint64_t> frames_sent{0}, frames_dropped{0}, bytes_sent{0};
  std::atomic<uint64_t> clients_accepted{0}, clients_dropped{0}, commands{0}, command_errors{0};

  // Network thread state; clients_mu guards `clients` against Clients()/Stats() readers.
  mutable std::mutex clients_mu;
  std::vector<std::unique_ptr<Client>> clients;
  int next_client_id = 1;
  std::vector<int> listen_fds;
  std::vector<int> discovery_fds;
  int udp_fd = -1;
  in_addr bind_addr{};
  std::shared_ptr<const Frame> latest;
};

Server::Server(ServerOptions options) : options_(std::move(options)), shared_(std::make_unique<Shared>()) {
  options_.Check();
}

Server::~Server() {
  Stop();
  if (shared_->wake_fd >= 0) close(shared_->wake_fd);
}

bool Server::Start(std::string* error) {
  if (running_) return true;
  std::string err;
  Shared& s = *shared_;
  inet_pton(AF_INET, options_.bind_address.c_str(), &s.bind_addr);
  auto fail = [&](const std::string& m) {
    for (int fd : s.listen_fds) close(fd);
    for (int fd : s.discovery_fds) close(fd);
    if (s.udp_fd >= 0) close(s.udp_fd);
    s.listen_fds.clear();
    s.discovery_fds.clear();
    s.udp_fd = -1;
    if (error) *error = m;
    return false;
  };
  auto listen_on = [&](int port, const char* what, int* bound) {
    const int fd = BindSocket(SOCK_STREAM, s.bind_addr, port, true, &err, what, bound);
    if (fd < 0) return false;
    if (listen(fd, 16) != 0) {
      err = std::string("stream: listen on ") + what + " failed: " + std::strerror(errno);
      close(fd);
      return false;
    }
    s.listen_fds.push_back(fd);
    return true;
  };
  if (!listen_on(options_.command_port, "command port", &bound_command_port_)) return fail(err);
  if (options_.legacy_port > 0 && !listen_on(options_.legacy_port, "legacy port", &bound_legacy_port_))
    return fail(err);
  s.udp_fd = BindSocket(SOCK_DGRAM, s.bind_addr, 0, false, &err, "UDP stream socket", nullptr);
  if (s.udp_fd < 0) return fail(err);
  if (options_.discovery_port >= 0) {
    // Discovery requests are UDP broadcasts to 255.255.255.255. Listening on loopback only, the
    // server binds the limited-broadcast address (and answers loopback senders only) plus the
    // loopback unicast address; configured for another interface it binds that one.
    const bool loopback_only = IsLoopback(s.bind_addr);
    const int ufd = BindSocket(SOCK_DGRAM, s.bind_addr, options_.discovery_port, true, &err, "discovery port", &bound_discovery_port_);
    if (ufd < 0) return fail(err);
    s.discovery_fds.push_back(ufd);
    if (loopback_only) {
      in_addr bcast{};
      bcast.s_addr = htonl(INADDR_BROADCAST);
      const int bfd = BindSocket(SOCK_DGRAM, bcast, bound_discovery_port_, true, &err, "discovery broadcast", nullptr);
      if (bfd < 0) return fail(err);
      s.discovery_fds.push_back(bfd);
    }
  }
  if (s.wake_fd < 0) s.wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);  // lives until ~Server
  if (s.wake_fd < 0) return fail(std::string("stream: eventfd failed: ") + std::strerror(errno));
  stop_requested_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
  return true;
}

void Server::Stop() {
  if (!running_) return;
  stop_requested_ = true;
  Wake();
  if (thread_.joinable()) thread_.join();
  running_ = false;
}

void Server::Wake() {
  Shared& s = *shared_;
  if (s.wake_fd >= 0 && !s.wake_pending.exchange(true)) {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(s.wake_fd, &one, sizeof one);
  }
}

void Server::SetParameters(const Parameters& params) {
  Shared& s = *shared_;
  {
    std::lock_guard<std::mutex> lk(s.params_mu);
    s.params = params;
    s.params_set = true;
  }
  s.num_labels = params.labels.size();
  s.num_bodies = params.bodies.size();
  s.check_sizes = true;
  {
    std::lock_guard<std::mutex> lk(s.events_mu);
    s.events.push_back(Event::kCameraSettingsChanged);
  }
  Wake();
}

void Server::SetCameras(const std::vector<CameraInfo>& cameras) {
  std::lock_guard<std::mutex> lk(shared_->params_mu);
  shared_->params.cameras = cameras;
}

void Server::Publish(const Frame& frame) {
  Shared& s = *shared_;
  if (s.check_sizes.load(std::memory_order_relaxed) &&
      (frame.points_mm.size() != s.num_labels.load(std::memory_order_relaxed) ||
       frame.bodies.size() != s.num_bodies.load(std::memory_order_relaxed))) {
    s.frames_rejected.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  std::shared_ptr<const Frame> copy;
  if (!frame.skeletons.empty() && frame.skeletons.front().parents.empty()) {
    // The local Skeleton component needs each segment's parent: from the definitions.
    Frame f = frame;
    {
      std::lock_guard<std::mutex> lk(s.params_mu);
      for (size_t k = 0; k < f.skeletons.size() && k < s.params.skeletons.size(); ++k) {
        const auto& segs = s.params.skeletons[k].segments;
        f.skeletons[k].parents.resize(segs.size());
        for (size_t i = 0; i < segs.size(); ++i) f.skeletons[k].parents[i] = segs[i].parent;
      }
    }
    copy = std::make_shared<const Frame>(std::move(f));
  } else {
    copy = std::make_shared<const Frame>(frame);
  }
  {
    std::lock_guard<std::mutex> lk(s.ingress_mu);
    if (static_cast<int>(s.ingress.size()) >= options_.ingress_frames) {
      s.ingress.pop_front();
      s.ingress_dropped.fetch_add(1, std::memory_order_relaxed);
    }
    s.ingress.push_back(std::move(copy));
  }
  s.frames_published.fetch_add(1, std::memory_order_relaxed);
  Wake();
}

void Server::SendEvent(Event event) {
  Shared& s = *shared_;
  {
    std::lock_guard<std::mutex> lk(s.events_mu);
    s.events.push_back(event);
  }
  if (event != Event::kCameraSettingsChanged) s.state = static_cast<uint8_t>(event);
  Wake();
}

ServerStats Server::Stats() const {
  const Shared& s = *shared_;
  ServerStats st;
  st.frames_published = s.frames_published;
  st.frames_rejected = s.frames_rejected;
  st.ingress_dropped = s.ingress_dropped;
  st.frames_sent = s.frames_sent;
  st.frames_dropped = s.frames_dropped;
  st.bytes_sent = s.bytes_sent;
  st.clients_accepted = s.clients_accepted;
  st.clients_dropped = s.clients_dropped;
  st.commands = s.commands;
  st.command_errors = s.command_errors;
  std::lock_guard<std::mutex> lk(s.clients_mu);
  for (const auto& c : s.clients) {
    if (c->dead) continue;
    ++st.clients_connected;
    if (c->streaming) ++st.clients_streaming;
  }
  return st;
}

std::vector<ClientStats> Server::Clients() const {
  const Shared& s = *shared_;
  std::vector<ClientStats> out;
  std::lock_guard<std::mutex> lk(s.clients_mu);
  for (const auto& c : s.clients) {
    if (c->dead) continue;
    ClientStats cs;
    cs.id = c->id;
    cs.peer = c->peer_text;
    cs.streaming = c->streaming;
    cs.udp = c->streaming && c->request.udp;
    cs.components = c->streaming ? ComponentText(c->request.components) : "";
    cs.frames_sent = c->frames_sent;
    cs.frames_dropped = c->frames_dropped;
    cs.version = std::to_string(c->version.major) + "." + std::to_string(c->version.minor);
    out.push_back(cs);
  }
  return out;
}

void Server::QueueControl(Client& c, std::string packet) {
  if (c.dead) return;
  c.backlog_bytes += packet.size();
  c.control_bytes += packet.size();
  c.out.push_back({std::make_shared<const std::string>(std::move(packet)), false});
  if (c.control_bytes > static_cast<size_t>(options_.max_backlog_bytes))
    DropClient(c, "unread replies exceed max_backlog_bytes", true);
}

void Server::QueueFrame(Client& c, const std::shared_ptr<const std::string>& packet) {
  if (c.dead) return;
  if (c.queued_frames >= options_.queue_frames) {
    // Drop the oldest queued frame that is not partly written already.
    for (size_t i = 0; i < c.out.size(); ++i) {
      if (!c.out[i].frame || (i == 0 && c.out_offset > 0)) continue;
      c.backlog_bytes -= c.out[i].data->size();
      c.out.erase(c.out.begin() + static_cast<std::ptrdiff_t>(i));
      --c.queued_frames;
      ++c.frames_dropped;
      shared_->frames_dropped.fetch_add(1, std::memory_order_relaxed);
      break;
    }
  }
  c.backlog_bytes += packet->size();
  c.out.push_back({packet, true});
  ++c.queued_frames;
}

void Server::FlushWrites(Client& c) {
  while (!c.dead && !c.out.empty()) {
    const std::string& d = *c.out.front().data;
    const ssize_t n = send(c.fd, d.data() + c.out_offset, d.size() - c.out_offset, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
      DropClient(c, "send failed", false);
      return;
    }
    shared_->bytes_sent.fetch_add(static_cast<uint64_t>(n), std::memory_order_relaxed);
    c.out_offset += static_cast<size_t>(n);
    if (c.out_offset == d.size()) {
      c.backlog_bytes -= d.size();
      if (c.out.front().frame) {
        --c.queued_frames;
        ++c.frames_sent;
        shared_->frames_sent.fetch_add(1, std::memory_order_relaxed);
      } else {
        c.control_bytes -= d.size();
      }
      c.out.pop_front();
      c.out_offset = 0;
    }
  }
}

void Server::DropClient(Client& c, const char* /*why*/, bool violation) {
  if (c.dead) return;
  c.dead = true;
  if (violation) shared_->clients_dropped.fetch_add(1, std::memory_order_relaxed);
  if (c.fd >= 0) close(c.fd);
  c.fd = -1;
  c.out.clear();
  c.streaming = false;
}

void Server::HandleReadable(Client& c) {
  char buf[65536];
  // At most 4 reads per wake-up: a client flooding commands cannot starve the others or the
  // dispatch of frames (the rest is read on the next pass of the loop).
  for (int reads = 0; reads < 4; ++reads) {
    const ssize_t n = recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0) {
      DropClient(c, "peer closed", false);
      return;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
      DropClient(c, "recv failed", false);
      return;
    }
    c.in.append(buf, static_cast<size_t>(n));
    // Parse every complete packet; validate each header as soon as it is complete.
    size_t pos = 0;
    while (!c.dead && c.in.size() - pos >= static_cast<size_t>(kHeaderBytes)) {
      uint32_t size = 0, type = 0;
      std::memcpy(&size, c.in.data() + pos, 4);
      std::memcpy(&type, c.in.data() + pos + 4, 4);
      if (size < static_cast<uint32_t>(kHeaderBytes) || size > static_cast<uint32_t>(options_.max_packet_bytes)) {
        QueueControl(c, MakeStringPacket(PacketType::kError, "Packet size " + std::to_string(size) +
                                                                 " out of range; closing connection"));
        FlushWrites(c);
        DropClient(c, "bad packet size", true);
        return;
      }
      if (type != static_cast<uint32_t>(PacketType::kCommand) && type != static_cast<uint32_t>(PacketType::kXml)) {
        QueueControl(c, MakeStringPacket(PacketType::kError, "Packet type " + std::to_string(type) +
                                                                 " not accepted; closing connection"));
        FlushWrites(c);
        DropClient(c, "bad packet type", true);
        return;
      }
      if (c.in.size() - pos < size) break;
      std::string body = c.in.substr(pos + kHeaderBytes, size - kHeaderBytes);
      pos += size;
      while (!body.empty() && body.back() == '\0') body.pop_back();
      HandlePacket(c, type, body);
    }
    if (c.dead) return;
    c.in.erase(0, pos);
    if (!c.in.empty()) {
      if (pos > 0 || c.partial_since == Clock::time_point{}) c.partial_since = Clock::now();
    } else {
      c.partial_since = Clock::time_point{};
    }
    if (n < static_cast<ssize_t>(sizeof buf)) break;
  }
}

bool Server::HandlePacket(Client& c, uint32_t type, const std::string& body) {
  shared_->commands.fetch_add(1, std::memory_order_relaxed);
  if (type == static_cast<uint32_t>(PacketType::kXml)) {
    shared_->command_errors.fetch_add(1, std::memory_order_relaxed);
    QueueControl(c, MakeStringPacket(PacketType::kError,
                                     "Setting parameters is not supported by the ptmocap stream server"));
    return false;
  }
  HandleCommand(c, body);
  return true;
}

void Server::HandleCommand(Client& c, const std::string& text) {
  Shared& s = *shared_;
  const std::vector<std::string> words = SplitWords(text);
  auto error = [&](const std::string& m) {
    s.command_errors.fetch_add(1, std::memory_order_relaxed);
    QueueControl(c, MakeStringPacket(PacketType::kError, m));
  };
  auto reply = [&](const std::string& m) { QueueControl(c, MakeStringPacket(PacketType::kCommand, m)); };
  if (words.empty()) return error("Parse error: empty command");
  const std::string cmd = ToLower(words[0]);
  auto vtext = [](const ProtocolVersion& v) { return std::to_string(v.major) + "." + std::to_string(v.minor); };

  if (cmd == "version") {
    if (words.size() == 1) return reply("Version is " + vtext(c.version));
    ProtocolVersion v;
    if (!ParseVersion(words[1], &v) || !IsSupportedVersion(v))
      return error("Version NOT supported: " + words[1] + " (ptmocap speaks " + vtext(kMinVersion) + " to " +
                   vtext(kMaxVersion) + ")");
    c.version = v;
    return reply("Version set to " + vtext(v));
  }
  if (cmd == "qtmversion") return reply("QTM Version is " + options_.server_name + " (ptmocap stream server)");
  if (cmd == "byteorder") return reply("Byte order is little endian");
  if (cmd == "getstate" || cmd == "getlastevent") {
    QueueControl(c, MakeEventPacket(static_cast<Event>(s.state.load())));
    return;
  }
  if (cmd == "getparameters") {
    std::vector<std::string> sections;
    for (size_t i = 1; i < words.size(); ++i) sections.push_back(ToLower(words[i]));
    std::string xml, err;
    bool ok;
    {
      std::lock_guard<std::mutex> lk(s.params_mu);
      ok = ParametersXml(s.params, sections, c.version, &xml, &err);
    }
    if (!ok) return error(err);
    QueueControl(c, MakeStringPacket(PacketType::kXml, xml));
    return;
  }
  if (cmd == "streamframes") {
    StreamRequest req;
    std::string err;
    if (!ParseStreamFrames(std::vector<std::string>(words.begin() + 1, words.end()), &req, &err)) return error(err);
    if (req.stop) {
      c.streaming = false;
      return;
    }
    if (req.udp) {
      sockaddr_in dest{};
      dest.sin_family = AF_INET;
      dest.sin_port = htons(req.udp_port);
      dest.sin_addr = c.peer.sin_addr;
      if (!req.udp_address.empty()) {
        in_addr a{};
        if (inet_pton(AF_INET, req.udp_address.c_str(), &a) != 1)
          return error("StreamFrames: UDP address " + req.udp_address + " is not an IPv4 address");
        if (a.s_addr != c.peer.sin_addr.s_addr && !options_.allow_udp_redirect)
          return error("StreamFrames: UDP to another host (" + req.udp_address +
                       ") is disabled; stream to the client's own address");
        dest.sin_addr = a;
      }
      c.udp_dest = dest;
    }
    c.request = req;
    c.key = ComponentKey(req.components) + (req.udp ? "u" : "t");
    c.have_next = false;
    c.divisor_count = 0;
    c.streaming = true;
    return;
  }
  if (cmd == "getcurrentframe") {
    std::vector<ComponentType> comps;
    std::string err;
    if (!ParseComponents(words, 1, &comps, &err)) return error(err);
    if (!s.latest) {
      QueueControl(c, MakeNoMoreDataPacket());
      return;
    }
    QueueControl(c, MakeDataPacket(*s.latest, comps));
    return;
  }
  if (cmd == "disconnect") {
    FlushWrites(c);
    DropClient(c, "client disconnect", false);
    return;
  }
  static const char* kControl[] = {"takecontrol", "releasecontrol", "new", "close", "start", "stop", "load",
                                   "save", "loadproject", "trig", "setqtmevent", "event", "calibrate",
                                   "getcapture", "getcapturec3d", "getcaptureqtm", "reprocess", "led",
                                   "checklicense", "quit"};
  for (const char* k : kControl)
    if (cmd == k)
      return error(words[0] + " is not supported: the ptmocap stream server is read-only (no remote control)");
  return error("Parse error: unknown command " + words[0].substr(0, 64));
}

void Server::HandleDiscovery(int fd) {
  Shared& s = *shared_;
  for (;;) {
    char buf[512];
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = recvfrom(fd, buf, sizeof buf, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) return;
    if (IsLoopback(s.bind_addr) && !IsLoopback(from.sin_addr)) continue;  // loopback-only server
    uint16_t reply_port = 0;
    if (!ParseDiscoveryRequest(buf, static_cast<size_t>(n), &reply_port)) continue;
    size_t num_cameras;
    {
      std::lock_guard<std::mutex> lk(s.params_mu);
      num_cameras = s.params.cameras.size();
    }
    const std::string info = options_.server_name + ", ptmocap, " + std::to_string(num_cameras) + " cameras";
    const uint16_t base_port = static_cast<uint16_t>(std::max(0, bound_command_port_ - 1));
    const std::string pkt = MakeDiscoveryResponse(info, base_port);
    sockaddr_in to = from;
    to.sin_port = htons(reply_port);
    sendto(s.udp_fd, pkt.data(), pkt.size(), MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&to), sizeof to);
  }
}

void Server::DispatchFrames() {
  Shared& s = *shared_;
  std::deque<std::shared_ptr<const Frame>> frames;
  {
    std::lock_guard<std::mutex> lk(s.ingress_mu);
    frames.swap(s.ingress);
  }
  for (const auto& f : frames) {
    s.latest = f;
    std::map<std::string, std::shared_ptr<const std::string>> encoded;  // per distinct component list
    for (auto& cp : s.clients) {
      Client& c = *cp;
      if (c.dead || !c.streaming) continue;
      bool send_now = true;
      switch (c.request.rate.kind) {
        case StreamRate::Kind::kAllFrames: break;
        case StreamRate::Kind::kFrequencyDivisor:
          send_now = (c.divisor_count++ % static_cast<uint64_t>(c.request.rate.value)) == 0;
          break;
        case StreamRate::Kind::kFrequency: {
          const int64_t period = static_cast<int64_t>(std::llround(1e6 / c.request.rate.value));
          if (!c.have_next || f->timestamp_us + 10 * period < c.next_send_us) {  // first, or time went back
            c.have_next = true;
            c.next_send_us = f->timestamp_us + period;
          } else if (f->timestamp_us >= c.next_send_us) {
            c.next_send_us += period;
            if (c.next_send_us <= f->timestamp_us) c.next_send_us = f->timestamp_us + period;
          } else {
            send_now = false;
          }
          break;
        }
      }
      if (!send_now) continue;
      auto& pkt = encoded[c.key];
      if (!pkt) pkt = std::make_shared<const std::string>(MakeDataPacket(*f, c.request.components));
      if (c.request.udp) {
        const ssize_t n = sendto(s.udp_fd, pkt->data(), pkt->size(), MSG_DONTWAIT,
                                 reinterpret_cast<const sockaddr*>(&c.udp_dest), sizeof c.udp_dest);
        if (n == static_cast<ssize_t>(pkt->size())) {
          ++c.frames_sent;
          s.frames_sent.fetch_add(1, std::memory_order_relaxed);
          s.bytes_sent.fetch_add(pkt->size(), std::memory_order_relaxed);
        } else {
          ++c.frames_dropped;
          s.frames_dropped.fetch_add(1, std::memory_order_relaxed);
        }
      } else {
        QueueFrame(c, pkt);
      }
    }
  }
}

void Server::Run() {
  Shared& s = *shared_;
  std::vector<pollfd> pfds;
  for (;;) {
    s.wake_pending = false;  // before draining: a Publish() after this line writes the eventfd
    const bool stopping = stop_requested_.load();
    // Events first (so a client sees "capture started" before that capture's frames).
    std::vector<Event> events;
    {
      std::lock_guard<std::mutex> lk(s.events_mu);
      events.swap(s.events);
    }
    if (stopping) events.push_back(Event::kQtmShuttingDown);
    {
      std::lock_guard<std::mutex> lk(s.clients_mu);
      for (Event e : events)
        for (auto& c : s.clients) QueueControl(*c, MakeEventPacket(e));
      DispatchFrames();
      for (auto& c : s.clients) FlushWrites(*c);
      // Stalled mid-packet?
      const auto now = Clock::now();
      for (auto& c : s.clients) {
        if (!c->dead && !c->in.empty() && c->partial_since != Clock::time_point{} &&
            now - c->partial_since > std::chrono::milliseconds(options_.partial_packet_timeout_ms))
          DropClient(*c, "stalled mid-packet", true);
      }
      s.clients.erase(std::remove_if(s.clients.begin(), s.clients.end(), [](const auto& c) { return c->dead; }),
                      s.clients.end());
    }
    if (stopping) break;

    pfds.clear();
    pfds.push_back({s.wake_fd, POLLIN, 0});
    for (int fd : s.listen_fds) pfds.push_back({fd, POLLIN, 0});
    for (int fd : s.discovery_fds) pfds.push_back({fd, POLLIN, 0});
    const size_t first_client = pfds.size();
    for (auto& c : s.clients)
      pfds.push_back({c->fd, static_cast<short>(POLLIN | (c->out.empty() ? 0 : POLLOUT)), 0});
    const int ready = poll(pfds.data(), pfds.size(), 100);
    if (ready < 0 && errno != EINTR) break;
    if (pfds[0].revents & POLLIN) {
      uint64_t v;
      while (read(s.wake_fd, &v, sizeof v) > 0) {
      }
    }
    size_t i = 1;
    for (int fd : s.listen_fds) {
      if (pfds[i++].revents & POLLIN) {
        for (;;) {
          sockaddr_in peer{};
          socklen_t len = sizeof peer;
          const int cfd = accept4(fd, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
          if (cfd < 0) break;
          int one = 1;
          setsockopt(cfd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          if (options_.send_buffer_bytes > 0)
            setsockopt(cfd, SOL_SOCKET, SO_SNDBUF, &options_.send_buffer_bytes, sizeof options_.send_buffer_bytes);
          std::lock_guard<std::mutex> lk(s.clients_mu);
          if (static_cast<int>(s.clients.size()) >= options_.max_clients) {
            const std::string e = MakeStringPacket(PacketType::kError, "Too many clients connected (max " +
                                                                           std::to_string(options_.max_clients) + ")");
            [[maybe_unused]] ssize_t n = send(cfd, e.data(), e.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
            close(cfd);
            continue;
          }
          auto c = std::make_unique<Client>();
          c->id = s.next_client_id++;
          c->fd = cfd;
          c->peer = peer;
          c->peer_text = AddrText(peer);
          s.clients_accepted.fetch_add(1, std::memory_order_relaxed);
          QueueControl(*c, MakeStringPacket(PacketType::kCommand, kWelcomeMessage));
          FlushWrites(*c);
          s.clients.push_back(std::move(c));
        }
      }
    }
    for (int fd : s.discovery_fds)
      if (pfds[i++].revents & POLLIN) HandleDiscovery(fd);
    std::lock_guard<std::mutex> lk(s.clients_mu);
    for (size_t k = first_client; k < pfds.size(); ++k) {
      Client& c = *s.clients[k - first_client];
      if (c.dead) continue;
      if (pfds[k].revents & (POLLIN | POLLHUP | POLLERR)) HandleReadable(c);
      if (!c.dead && (pfds[k].revents & POLLOUT)) FlushWrites(c);
    }
  }
  // Shutdown: best-effort flush of the shutting-down event, then close everything.
  {
    std::lock_guard<std::mutex> lk(s.clients_mu);
    for (auto& c : s.clients) {
      FlushWrites(*c);
      if (c->fd >= 0) close(c->fd);
      c->fd = -1;
      c->dead = true;
    }
    s.clients.clear();
  }
  for (int fd : s.listen_fds) close(fd);
  for (int fd : s.discovery_fds) close(fd);
  close(s.udp_fd);
  s.listen_fds.clear();
  s.discovery_fds.clear();
  s.udp_fd = -1;
}

}  // namespace ptm::stream
