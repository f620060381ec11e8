// A QTM real-time protocol server the studio publishes labeled frames to, so that clients written
// for Qualisys (qtm-rt, the Qualisys C++ SDK, motioncapture's `qualisys` backend, Unity/Unreal
// plugins, MATLAB, ROS drivers) read ptmocap without new client code.
//
// Threads: Publish() runs on the caller's (realtime) thread and only copies the frame into a
// bounded ingress queue and wakes the network thread (no I/O, no waiting on clients). One network
// thread owns every socket (poll): it accepts clients, parses commands, encodes each frame once
// per distinct component list and queues it per client. A client's queue is bounded in frames;
// when it is full the oldest queued frame is dropped and counted, so a slow client never slows
// the publisher or other clients. A client that sends garbage (bad header, oversized or unknown
// packet type), stalls mid-packet, or lets unread replies pile up is dropped; the server goes on.
//
// Supported commands and components: see docs/streaming.md.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ptm/stream/frame.h"
#include "ptm/stream/qtm_protocol.h"

namespace ptm::stream {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";   // interface to listen on; "0.0.0.0" for all (opt in)
  int command_port = kDefaultCommandPort;   // TCP little-endian command channel; 0 = any free port
  int legacy_port = 0;                      // extra TCP port with the same protocol (QTM: 22222); 0 = off
  int discovery_port = kDefaultDiscoveryPort;  // UDP discovery; 0 = any free port, -1 = off
  int max_clients = 32;                     // further connections get an error and are closed
  int queue_frames = 64;                    // per-client bound on queued data packets
  int ingress_frames = 256;                 // bound on frames published but not yet dispatched
  int max_packet_bytes = 64 * 1024;         // larger inbound packets drop the client
  int max_backlog_bytes = 4 * 1024 * 1024;  // unread replies beyond this drop the client
  int send_buffer_bytes = 128 * 1024;      // kernel send buffer per client (SO_SNDBUF); small keeps
                                            // a slow client's backlog here, where it is dropped
                                            // oldest-first, not seconds of stale frames in the kernel;
                                            // 0 = system default
  int partial_packet_timeout_ms = 3000;     // a client stuck mid-packet this long is dropped
  bool allow_udp_redirect = false;          // allow StreamFrames UDP:address:port to another host
  std::string server_name = "ptmocap studio";  // discovery answer and QTMVersion text

  // Throws std::invalid_argument naming the bad field.
  void Check() const;
};

struct ServerStats {
  uint64_t frames_published = 0;    // Publish() calls accepted
  uint64_t frames_rejected = 0;     // Publish() calls whose sizes did not match the parameters
  uint64_t ingress_dropped = 0;     // frames the network thread never saw (ingress queue full)
  uint64_t frames_sent = 0;         // data packets written to clients (TCP + UDP)
  uint64_t frames_dropped = 0;      // data packets dropped for slow clients (oldest first)
  uint64_t bytes_sent = 0;          // all bytes written to clients
  uint64_t clients_accepted = 0;    // connections accepted
  uint64_t clients_dropped = 0;     // connections closed by the server for a protocol violation
  uint64_t commands = 0;            // command packets handled
  uint64_t command_errors = 0;      // command packets answered with an error
  int clients_connected = 0;        // now
  int clients_streaming = 0;        // now
};

struct ClientStats {
  int id = 0;                       // 1, 2, ... in order of connection
  std::string peer;                 // "127.0.0.1:50432"
  bool streaming = false;
  bool udp = false;
  std::string components;           // "3D 6D"
  std::string version;              // negotiated protocol version, "1.25"
  uint64_t frames_sent = 0;
  uint64_t frames_dropped = 0;
};

class Server {
 public:
  explicit Server(ServerOptions options = {});
  ~Server();  // Stop()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds and starts the network thread. Returns false and says which socket failed.
  bool Start(std::string* error);
  // Tells clients QTM is shutting down, closes every socket, joins the thread. Idempotent.
  void Stop();
  bool running() const { return running_.load(); }

  // Ports actually bound (useful with port 0).
  int command_port() const { return bound_command_port_; }
  int legacy_port() const { return bound_legacy_port_; }
  int discovery_port() const { return bound_discovery_port_; }

  // The model: labels (Frame::points_mm order), bones, bodies, cameras, frame rate. Thread safe.
  // Clients are sent a "camera settings changed" event when it changes while they are connected.
  void SetParameters(const Parameters& params);
  // Update only the cameras' poses (pan-tilt heads move every frame); cheap, thread safe.
  void SetCameras(const std::vector<CameraInfo>& cameras);
  // Realtime thread: queue one frame for every streaming client. Never blocks on the network.
  // A frame whose point / body counts do not match SetParameters is counted and dropped.
  void Publish(const Frame& frame);
  // Sends a QTM event to every client (e.g. kCaptureStarted / kCaptureStopped) and makes it the
  // state GetState answers.
  void SendEvent(Event event);

  ServerStats Stats() const;
  std::vector<ClientStats> Clients() const;

 private:
  struct Client;
  struct Shared;
  void Run();
  void DispatchFrames();
  void HandleReadable(Client& c);
  bool HandlePacket(Client& c, uint32_t type, const std::string& body);
  void HandleCommand(Client& c, const std::string& text);
  void HandleDiscovery(int fd);
  void QueueControl(Client& c, std::string packet);
  void QueueFrame(Client& c, const std::shared_ptr<const std::string>& packet);
  void FlushWrites(Client& c);
  void DropClient(Client& c, const char* why, bool violation);
  void Wake();

  ServerOptions options_;
  std::unique_ptr<Shared> shared_;
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_requested_{false};
  std::thread thread_;
  int bound_command_port_ = 0;
  int bound_legacy_port_ = 0;
  int bound_discovery_port_ = 0;
};

}  // namespace ptm::stream
