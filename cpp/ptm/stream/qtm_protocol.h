// The Qualisys Track Manager (QTM) real-time protocol, server side: packet framing, command
// parsing, data-packet encoding and the XML parameter documents, as pure functions.
//
// Wire format (little endian, the port QTM uses for it is 22223): every packet starts with
// [uint32 size incl. this 8-byte header][uint32 type]. Command, error and XML packets carry a
// NUL-terminated string. A data packet is [int64 timestamp_us][uint32 frame_number]
// [uint32 component_count] followed by components [uint32 size incl. 8][uint32 type][payload].
// 3D components: [uint32 marker_count][uint16 drop_rate][uint16 out_of_sync] then per marker
// x,y,z float32 (mm) (+ residual float32 for 3DRes; + uint32 id for 3DNoLabels). 6D components:
// [uint32 body_count][uint16][uint16] then per body x,y,z float32 and a 3x3 rotation (9 float32,
// column-major) or Euler angles (3 float32, degrees) (+ residual float32 for the Res variants).
// Skeleton components: [uint32 skeleton_count] then per skeleton [uint32 segment_count] and per
// segment [uint32 id] x,y,z float32 (mm) and a quaternion x,y,z,w float32, relative to the
// parent segment ("Skeleton") or in the world frame ("Skeleton:global").
// Missing markers and untracked bodies are NaN. Reference clients: the `qtm-rt` Python SDK
// (qualisys/qualisys_python_sdk, qtm_rt/packet.py) and the Qualisys C++ SDK (RTProtocol.cpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ptm/stream/frame.h"

namespace ptm::stream {

inline constexpr int kHeaderBytes = 8;
inline constexpr uint16_t kDefaultBasePort = 22222;      // QTM base port; +1 little endian
inline constexpr uint16_t kDefaultCommandPort = 22223;   // little-endian command channel
inline constexpr uint16_t kDefaultDiscoveryPort = 22226; // UDP discovery
inline constexpr char kWelcomeMessage[] = "QTM RT Interface connected";

enum class PacketType : uint32_t {
  kError = 0,
  kCommand = 1,
  kXml = 2,
  kData = 3,
  kNoMoreData = 4,
  kC3dFile = 5,
  kEvent = 6,
  kDiscover = 7,
  kQtmFile = 8,
};

enum class ComponentType : uint32_t {
  k3d = 1,
  k3dNoLabels = 2,
  k6d = 5,
  k6dEuler = 6,
  k3dRes = 9,
  k3dNoLabelsRes = 10,
  k6dRes = 11,
  k6dEulerRes = 12,
  kSkeleton = 18,  // segments relative to their parent ("Skeleton")
  // "Skeleton:global": segments in the world frame; sent with the wire type kSkeleton.
  kSkeletonGlobal = 0x10000 | 18,
};

// The component type as the data packet carries it.
inline uint32_t WireType(ComponentType c) { return static_cast<uint32_t>(c) & 0xffff; }

enum class Event : uint8_t {
  kConnected = 1,
  kConnectionClosed = 2,
  kCaptureStarted = 3,
  kCaptureStopped = 4,
  kCalibrationStarted = 6,
  kCalibrationStopped = 7,
  kRtFromFileStarted = 8,
  kRtFromFileStopped = 9,
  kCameraSettingsChanged = 11,
  kQtmShuttingDown = 12,
};

struct ProtocolVersion {
  int major = 1;
  int minor = 25;
  bool operator==(const ProtocolVersion& o) const { return major == o.major && minor == o.minor; }
};
inline constexpr ProtocolVersion kMinVersion{1, 8};    // oldest version this server speaks
inline constexpr ProtocolVersion kMaxVersion{1, 27};   // newest version this server speaks
inline constexpr ProtocolVersion kDefaultVersion{1, 25};  // until the client sends Version

// True if min <= v <= max.
bool IsSupportedVersion(const ProtocolVersion& v);
// Parses "1.25" (each part 1 to 4 digits). Returns false on anything else.
bool ParseVersion(const std::string& text, ProtocolVersion* v);

// Bounds of StreamFrames Frequency:n (Hz) and FrequencyDivisor:n; outside them the command is
// answered with an error.
inline constexpr double kMinStreamFrequencyHz = 1e-3;
inline constexpr double kMaxStreamFrequencyHz = 1e6;
inline constexpr double kMaxFrequencyDivisor = 1e6;

// How often a streaming client receives frames.
struct StreamRate {
  enum class Kind { kAllFrames, kFrequency, kFrequencyDivisor } kind = Kind::kAllFrames;
  double value = 0.0;  // Hz for kFrequency, divisor (>= 1) for kFrequencyDivisor
};

// A parsed "StreamFrames ..." command.
struct StreamRequest {
  bool stop = false;                         // "StreamFrames Stop"
  StreamRate rate;                           // AllFrames | Frequency:N | FrequencyDivisor:N
  bool udp = false;                          // UDP[:address]:port given
  std::string udp_address;                   // empty = the client's own address
  uint16_t udp_port = 0;                     // destination UDP port
  std::vector<ComponentType> components;     // in the order requested
};

// Lower-case copy, and whitespace split.
std::string ToLower(const std::string& s);
std::vector<std::string> SplitWords(const std::string& s);

// Parses component words ("3D", "6DEuler", ...; case-insensitive). On failure returns false and
// says which word and why (unknown, or a QTM component this server does not provide).
bool ParseComponents(const std::vector<std::string>& words, size_t first,
                     std::vector<ComponentType>* components, std::string* error);
// Parses the arguments after "StreamFrames".
bool ParseStreamFrames(const std::vector<std::string>& args, StreamRequest* request, std::string* error);
// The QTM name of a component ("3DRes").
const char* ComponentName(ComponentType c);

// Packets.
std::string MakeStringPacket(PacketType type, const std::string& text);
std::string MakeEventPacket(Event event);
std::string MakeNoMoreDataPacket();
// Data packet with the requested components, in order.
std::string MakeDataPacket(const Frame& frame, const std::vector<ComponentType>& components);
// Appends the same packet to *out (for reuse of a buffer).
void AppendDataPacket(const Frame& frame, const std::vector<ComponentType>& components, std::string* out);
// Discovery answer: [size][type=command][info NUL][uint16 base port, big endian].
std::string MakeDiscoveryResponse(const std::string& info, uint16_t base_port);
// If `datagram` is a discovery request, sets the port to answer to and returns true.
bool ParseDiscoveryRequest(const char* data, size_t size, uint16_t* reply_port);

// Euler angles (degrees) with R = Rx(a1) Ry(a2) Rz(a3), QTM's default "Qualisys standard"
// sequence (first X, second Y, third Z); R row-major. At gimbal lock a3 = 0.
std::array<double, 3> EulerXyzDeg(const std::array<double, 9>& rotation);

// GetParameters: XML for the given lower-case sections ("all", "general", "3d", "6d"; other
// QTM sections the studio does not have are answered empty, as QTM does for absent hardware).
// The 6D layout follows the negotiated version (<= 1.20: <Bodies> with <Point><X>..; >= 1.21:
// <Body> with <Points><Point X=..>, Data_origin, Data_orientation; >= 1.24 adds <Enabled>).
// Returns false and an error naming the section when one is not a QTM parameter section.
bool ParametersXml(const Parameters& params, const std::vector<std::string>& sections,
                   const ProtocolVersion& version, std::string* xml, std::string* error);

}  // namespace ptm::stream
