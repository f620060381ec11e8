#include "ptm/stream/qtm_protocol.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

namespace ptm::stream {

namespace {

void PutU32(std::string* out, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);  // little-endian host (x86_64/aarch64); checked in the tests
  out->append(b, 4);
}
void PutU16(std::string* out, uint16_t v) {
  char b[2];
  std::memcpy(b, &v, 2);
  out->append(b, 2);
}
void PutI64(std::string* out, int64_t v) {
  char b[8];
  std::memcpy(b, &v, 8);
  out->append(b, 8);
}
void PutF32(std::string* out, double v) {
  const float f = static_cast<float>(v);
  char b[4];
  std::memcpy(b, &f, 4);
  out->append(b, 4);
}
void SetU32(std::string* out, size_t at, uint32_t v) { std::memcpy(&(*out)[at], &v, 4); }

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool Tracked(const BodyPose& b) {
  return std::isfinite(b.position_mm[0]) && std::isfinite(b.position_mm[1]) && std::isfinite(b.position_mm[2]);
}

std::string XmlEscape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void GeneralXml(const Parameters& p, std::ostringstream& x) {
  x << "<General>";
  x << "<Frequency>" << static_cast<long>(std::lround(p.frequency_hz)) << "</Frequency>";
  x << "<Capture_Time>0</Capture_Time>";
  x << "<Start_On_External_Trigger>False</Start_On_External_Trigger>";
  x << "<Start_On_Trigger_NO>False</Start_On_Trigger_NO>";
  x << "<Start_On_Trigger_NC>False</Start_On_Trigger_NC>";
  x << "<Start_On_Trigger_Software>False</Start_On_Trigger_Software>";
  x << "<External_Time_Base><Enabled>False</Enabled></External_Time_Base>";
  x << "<Processing_Actions><PreProcessing2D>False</PreProcessing2D><Tracking>3D</Tracking>"
       "<TwinSystemMerge>False</TwinSystemMerge><SplineFill>False</SplineFill><AIM>True</AIM>"
       "<Track6DOF>True</Track6DOF><ForceData>False</ForceData><GazeVector>False</GazeVector>"
       "<ExportTSV>False</ExportTSV><ExportC3D>False</ExportC3D><ExportMatlabFile>False</ExportMatlabFile>"
       "<ExportAviFile>False</ExportAviFile></Processing_Actions>";
  for (const CameraInfo& c : p.cameras) {
    x << "<Camera><ID>" << c.id << "</ID><Model>" << XmlEscape(c.model) << "</Model>"
      << "<Underwater>False</Underwater><Supports_HW_Sync>True</Supports_HW_Sync>"
      << "<Serial>" << c.id << "</Serial><Mode>Marker</Mode>"
      << "<Video_Frequency>0</Video_Frequency>";
    x << "<Position><X>" << Num(c.position_mm[0]) << "</X><Y>" << Num(c.position_mm[1]) << "</Y><Z>"
      << Num(c.position_mm[2]) << "</Z>";
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k)
        x << "<Rot_" << r + 1 << "_" << k + 1 << ">" << Num(c.rotation[3 * r + k]) << "</Rot_" << r + 1 << "_"
          << k + 1 << ">";
    x << "</Position><Orientation>0</Orientation>";
    x << "<Marker_Res><Width>" << c.width << "</Width><Height>" << c.height << "</Height></Marker_Res>";
    x << "<Marker_FOV><Left>0</Left><Top>0</Top><Right>" << std::max(0, c.width - 1) << "</Right><Bottom>"
      << std::max(0, c.height - 1) << "</Bottom></Marker_FOV>";
    // Not part of QTM's schema: the pan-tilt state and focal length (unknown elements are
    // ignored by QTM's own clients); ptmocap's viewer draws the moving frusta from them.
    x << "<Pan_Tilt><Pan_Deg>" << Num(c.pan_rad * 180.0 / M_PI) << "</Pan_Deg><Tilt_Deg>"
      << Num(c.tilt_rad * 180.0 / M_PI) << "</Tilt_Deg><Focal_Px>" << Num(c.focal_px) << "</Focal_Px></Pan_Tilt>";
    x << "</Camera>";
  }
  x << "</General>";
}

void ThreeDXml(const Parameters& p, std::ostringstream& x) {
  x << "<The_3D><AxisUpwards>+Z</AxisUpwards><CalibrationTime>" << XmlEscape(p.calibration_time)
    << "</CalibrationTime><Labels>" << p.labels.size() << "</Labels>";
  for (size_t i = 0; i < p.labels.size(); ++i) {
    const uint32_t color = i < p.label_colors.size() ? p.label_colors[i] : 0x00ff00u;
    x << "<Label><Name>" << XmlEscape(p.labels[i]) << "</Name><RGBColor>" << color
      << "</RGBColor><Trajectory_Type>Measured</Trajectory_Type></Label>";
  }
  x << "<Bones>";
  for (const auto& b : p.bones)
    x << "<Bone From=\"" << XmlEscape(b.first) << "\" To=\"" << XmlEscape(b.second) << "\"/>";
  x << "</Bones></The_3D>";
}

void SixDXml(const Parameters& p, const ProtocolVersion& v, std::ostringstream& x) {
  x << "<The_6D>";
  const bool new_layout = v.major > 1 || v.minor > 20;
  if (!new_layout) {
    x << "<Bodies>" << p.bodies.size() << "</Bodies>";
    for (const BodyDefinition& b : p.bodies) {
      x << "<Body><Name>" << XmlEscape(b.name) << "</Name><RGBColor>" << b.rgb_color << "</RGBColor>";
      for (const auto& pt : b.points_mm)
        x << "<Point><X>" << Num(pt[0]) << "</X><Y>" << Num(pt[1]) << "</Y><Z>" << Num(pt[2]) << "</Z></Point>";
      x << "</Body>";
    }
    x << "<Euler><First>X</First><Second>Y</Second><Third>Z</Third></Euler>";
  } else {
    for (const BodyDefinition& b : p.bodies) {
      x << "<Body><Name>" << XmlEscape(b.name) << "</Name>";
      if (v.major > 1 || v.minor > 23) x << "<Enabled>true</Enabled>";
      x << "<Color R=\"" << (b.rgb_color & 0xff) << "\" G=\"" << ((b.rgb_color >> 8) & 0xff) << "\" B=\""
        << ((b.rgb_color >> 16) & 0xff) << "\"/>";
      x << "<MaximumResidual>10</MaximumResidual><MinimumMarkersInBody>3</MinimumMarkersInBody>"
           "<BoneLengthTolerance>5</BoneLengthTolerance><Filter Preset=\"No filter\"/>";
      x << "<Points>";
      for (size_t i = 0; i < b.points_mm.size(); ++i) {
        const std::string name = i < b.point_names.size() ? b.point_names[i] : b.name + "_" + std::to_string(i + 1);
        x << "<Point X=\"" << Num(b.points_mm[i][0]) << "\" Y=\"" << Num(b.points_mm[i][1]) << "\" Z=\""
          << Num(b.points_mm[i][2]) << "\" Virtual=\"0\" PhysicalId=\"0\" Name=\"" << XmlEscape(name) << "\"/>";
      }
      x << "</Points>";
      x << "<Data_origin X=\"0\" Y=\"0\" Z=\"0\" Relative_body=\"0\">0</Data_origin>";
      x << "<Data_orientation R11=\"1\" R12=\"0\" R13=\"0\" R21=\"0\" R22=\"1\" R23=\"0\" R31=\"0\" R32=\"0\" "
           "R33=\"1\" Relative_body=\"0\">0</Data_orientation>";
      x << "</Body>";
    }
    x << "<Euler><First>X</First><Second>Y</Second><Third>Z</Third></Euler>";
  }
  x << "</The_6D>";
}

void SkeletonSegmentXml(const SkeletonDefinition& sk, size_t i, std::ostringstream& x) {
  const SkeletonSegmentDefinition& s = sk.segments[i];
  const uint32_t parent_id = s.parent >= 0 ? sk.segments[s.parent].id : 0;
  x << "<Segment Name=\"" << XmlEscape(s.name) << "\" ID=\"" << s.id << "\"";
  if (parent_id) x << " Parent_ID=\"" << parent_id << "\"";
  x << "><Solver>Global Optimization</Solver><Transform><Position X=\"" << Num(s.offset_mm[0]) << "\" Y=\""
    << Num(s.offset_mm[1]) << "\" Z=\"" << Num(s.offset_mm[2])
    << "\"/><Rotation X=\"0\" Y=\"0\" Z=\"0\" W=\"1\"/></Transform>";
  for (size_t c = 0; c < sk.segments.size(); ++c)
    if (sk.segments[c].parent == static_cast<int>(i)) SkeletonSegmentXml(sk, c, x);
  x << "</Segment>";
}

void SkeletonXml(const Parameters& p, std::ostringstream& x) {
  x << "<Skeletons>";
  for (const SkeletonDefinition& sk : p.skeletons) {
    x << "<Skeleton Name=\"" << XmlEscape(sk.name) << "\"><Solver>Global Optimization</Solver><Scale>1</Scale>"
      << "<Segments>";
    for (size_t i = 0; i < sk.segments.size(); ++i)
      if (sk.segments[i].parent < 0) SkeletonSegmentXml(sk, i, x);
    x << "</Segments></Skeleton>";
  }
  x << "</Skeletons>";
}

}  // namespace

bool IsSupportedVersion(const ProtocolVersion& v) {
  auto less = [](const ProtocolVersion& a, const ProtocolVersion& b) {
    return a.major != b.major ? a.major < b.major : a.minor < b.minor;
  };
  return !less(v, kMinVersion) && !less(kMaxVersion, v);
}

bool ParseVersion(const std::string& text, ProtocolVersion* v) {
  // "<major>.<minor>", each 1..4 decimal digits (sscanf's %d overflows on longer ones).
  const size_t dot = text.find('.');
  auto number = [&](size_t from, size_t to, int* out) {
    if (to <= from || to - from > 4) return false;
    int n = 0;
    for (size_t i = from; i < to; ++i) {
      if (text[i] < '0' || text[i] > '9') return false;
      n = 10 * n + (text[i] - '0');
    }
    *out = n;
    return true;
  };
  int major = 0, minor = 0;
  if (dot == std::string::npos || !number(0, dot, &major) || !number(dot + 1, text.size(), &minor)) return false;
  *v = {major, minor};
  return true;
}

std::string ToLower(const std::string& s) {
  std::string o(s);
  std::transform(o.begin(), o.end(), o.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return o;
}

std::vector<std::string> SplitWords(const std::string& s) {
  std::vector<std::string> words;
  std::string cur;
  for (char c : s) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (!cur.empty()) words.push_back(std::move(cur)), cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) words.push_back(std::move(cur));
  return words;
}

const char* ComponentName(ComponentType c) {
  switch (c) {
    case ComponentType::k3d: return "3D";
    case ComponentType::k3dNoLabels: return "3DNoLabels";
    case ComponentType::k6d: return "6D";
    case ComponentType::k6dEuler: return "6DEuler";
    case ComponentType::k3dRes: return "3DRes";
    case ComponentType::k3dNoLabelsRes: return "3DNoLabelsRes";
    case ComponentType::k6dRes: return "6DRes";
    case ComponentType::k6dEulerRes: return "6DEulerRes";
    case ComponentType::kSkeleton: return "Skeleton";
    case ComponentType::kSkeletonGlobal: return "Skeleton:global";
  }
  return "?";
}

bool ParseComponents(const std::vector<std::string>& words, size_t first, std::vector<ComponentType>* components,
                     std::string* error) {
  static const std::pair<const char*, ComponentType> kSupported[] = {
      {"3d", ComponentType::k3d},         {"3dres", ComponentType::k3dRes},
      {"3dnolabels", ComponentType::k3dNoLabels}, {"3dnolabelsres", ComponentType::k3dNoLabelsRes},
      {"6d", ComponentType::k6d},         {"6dres", ComponentType::k6dRes},
      {"6deuler", ComponentType::k6dEuler}, {"6deulerres", ComponentType::k6dEulerRes},
      {"skeleton", ComponentType::kSkeleton}, {"skeleton:global", ComponentType::kSkeletonGlobal}};
  static const char* kQtmOnly[] = {"2d", "2dlin", "analog", "analogsingle", "force", "forcesingle", "image",
                                   "gazevector", "eyetracker", "timecode"};
  components->clear();
  for (size_t i = first; i < words.size(); ++i) {
    const std::string w = ToLower(words[i]);
    bool found = false;
    for (const auto& [name, type] : kSupported) {
      if (w == name) {
        if (std::find(components->begin(), components->end(), type) == components->end())
          components->push_back(type);
        found = true;
        break;
      }
    }
    if (found) continue;
    const std::string base = w.substr(0, w.find(':'));
    for (const char* q : kQtmOnly) {
      if (base == q) {
        *error = "Component " + words[i] + " is not provided by the ptmocap stream server "
                 "(supported: 3D 3DRes 3DNoLabels 3DNoLabelsRes 6D 6DRes 6DEuler 6DEulerRes Skeleton "
                 "Skeleton:global)";
        return false;
      }
    }
    *error = "Unknown component " + words[i];
    return false;
  }
  if (components->empty()) {
    *error = "No components requested";
    return false;
  }
  return true;
}

bool ParseStreamFrames(const std::vector<std::string>& args, StreamRequest* r, std::string* error) {
  *r = StreamRequest{};
  if (args.empty()) {
    *error = "StreamFrames: missing frame rate (AllFrames, Frequency:n, FrequencyDivisor:n or Stop)";
    return false;
  }
  const std::string rate = ToLower(args[0]);
  if (rate == "stop") {
    r->stop = true;
    return true;
  }
  // A number in [lo, hi]: the bounds keep the dispatcher's period (1e6 / Hz, in us) and divisor
  // counter within integer range.
  auto parse_in = [&](const std::string& s, double lo, double hi, double* out) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !(v >= lo && v <= hi)) return false;
    *out = v;
    return true;
  };
  if (rate == "allframes") {
    r->rate.kind = StreamRate::Kind::kAllFrames;
  } else if (rate.rfind("frequencydivisor:", 0) == 0) {
    r->rate.kind = StreamRate::Kind::kFrequencyDivisor;
    if (!parse_in(rate.substr(17), 1.0, kMaxFrequencyDivisor, &r->rate.value) ||
        r->rate.value != std::floor(r->rate.value)) {
      *error = "StreamFrames: bad frequency divisor in " + args[0].substr(0, 64) + " (expected a whole number 1.." +
               std::to_string(static_cast<int64_t>(kMaxFrequencyDivisor)) + ")";
      return false;
    }
  } else if (rate.rfind("frequency:", 0) == 0) {
    r->rate.kind = StreamRate::Kind::kFrequency;
    if (!parse_in(rate.substr(10), kMinStreamFrequencyHz, kMaxStreamFrequencyHz, &r->rate.value)) {
      *error = "StreamFrames: bad frequency in " + args[0].substr(0, 64) + " (expected " + Num(kMinStreamFrequencyHz) +
               " to " + Num(kMaxStreamFrequencyHz) + " Hz)";
      return false;
    }
  } else {
    *error = "StreamFrames: unknown frame rate " + args[0];
    return false;
  }
  size_t next = 1;
  if (next < args.size() && ToLower(args[next]).rfind("udp", 0) == 0) {
    const std::string u = args[next];
    const std::string lu = ToLower(u);
    // UDP:port or UDP:address:port
    const size_t c1 = lu.find(':');
    const size_t c2 = c1 == std::string::npos ? std::string::npos : lu.find(':', c1 + 1);
    if (lu.substr(0, 3) != "udp" || c1 != 3) {
      *error = "StreamFrames: bad UDP argument " + u + " (expected UDP:port or UDP:address:port)";
      return false;
    }
    std::string port_text;
    if (c2 == std::string::npos) {
      port_text = u.substr(c1 + 1);
    } else {
      r->udp_address = u.substr(c1 + 1, c2 - c1 - 1);
      port_text = u.substr(c2 + 1);
    }
    char* end = nullptr;
    const long port = std::strtol(port_text.c_str(), &end, 10);
    if (port_text.empty() || *end != '\0' || port <= 0 || port > 65535) {
      *error = "StreamFrames: bad UDP port in " + u;
      return false;
    }
    r->udp = true;
    r->udp_port = static_cast<uint16_t>(port);
    ++next;
  }
  return ParseComponents(args, next, &r->components, error);
}

std::string MakeStringPacket(PacketType type, const std::string& text) {
  std::string out;
  out.reserve(kHeaderBytes + text.size() + 1);
  PutU32(&out, static_cast<uint32_t>(kHeaderBytes + text.size() + 1));
  PutU32(&out, static_cast<uint32_t>(type));
  out += text;
  out += '\0';
  return out;
}

std::string MakeEventPacket(Event event) {
  std::string out;
  PutU32(&out, kHeaderBytes + 1);
  PutU32(&out, static_cast<uint32_t>(PacketType::kEvent));
  out += static_cast<char>(event);
  return out;
}

std::string MakeNoMoreDataPacket() {
  std::string out;
  PutU32(&out, kHeaderBytes);
  PutU32(&out, static_cast<uint32_t>(PacketType::kNoMoreData));
  return out;
}

std::array<double, 3> EulerXyzDeg(const std::array<double, 9>& R) {
  // R = Rx(a) Ry(b) Rz(c): R02 = sin b, R12 = -sin a cos b, R22 = cos a cos b,
  // R01 = -cos b sin c, R00 = cos b cos c.
  constexpr double kDeg = 180.0 / M_PI;
  const double sb = std::clamp(R[2], -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-R[5], R[8]);
    c = std::atan2(-R[1], R[0]);
  } else {  // gimbal lock: only a +- c is defined; put it all in a
    c = 0.0;
    a = std::atan2(R[7], R[4]);
  }
  return {a * kDeg, b * kDeg, c * kDeg};
}

namespace {

using Quat = std::array<double, 4>;  // x, y, z, w

Quat QuatMul(const Quat& a, const Quat& b) {
  return {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1], a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
          a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3], a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
}

// v rotated by the conjugate of unit q (the parent frame's coordinates of a world vector).
std::array<double, 3> RotateInverse(const Quat& q, const std::array<double, 3>& v) {
  const Quat c{-q[0], -q[1], -q[2], q[3]};
  const Quat r = QuatMul(QuatMul(c, Quat{v[0], v[1], v[2], 0.0}), q);
  return {r[0], r[1], r[2]};
}

bool Finite(const SegmentPose& s) {
  for (double v : s.position_mm)
    if (!std::isfinite(v)) return false;
  for (double v : s.rotation_xyzw)
    if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

// Local ("Skeleton"): each segment relative to its parent (parent_from_segment), the root in the
// world; the hierarchy is the frame's `parents`, set from the definitions by the publisher.
static void AppendSkeletons(const Frame& f, bool global, std::string* out) {
  PutU32(out, static_cast<uint32_t>(f.skeletons.size()));
  for (const SkeletonPose& sk : f.skeletons) {
    PutU32(out, static_cast<uint32_t>(sk.segments.size()));
    for (size_t i = 0; i < sk.segments.size(); ++i) {
      const SegmentPose& s = sk.segments[i];
      const int parent = i < sk.parents.size() ? sk.parents[i] : -1;
      std::array<double, 3> p = s.position_mm;
      Quat q = s.rotation_xyzw;
      bool ok = Finite(s);
      if (!global && parent >= 0 && static_cast<size_t>(parent) < sk.segments.size()) {
        const SegmentPose& ps = sk.segments[parent];
        ok = ok && Finite(ps);
        const Quat pc{-ps.rotation_xyzw[0], -ps.rotation_xyzw[1], -ps.rotation_xyzw[2], ps.rotation_xyzw[3]};
        p = RotateInverse(ps.rotation_xyzw, {p[0] - ps.position_mm[0], p[1] - ps.position_mm[1],
                                             p[2] - ps.position_mm[2]});
        q = QuatMul(pc, q);
      }
      PutU32(out, static_cast<uint32_t>(i + 1));
      for (int k = 0; k < 3; ++k) PutF32(out, ok ? p[k] : kNaN);
      for (int k = 0; k < 4; ++k) PutF32(out, ok ? q[k] : kNaN);
    }
  }
}

void AppendDataPacket(const Frame& f, const std::vector<ComponentType>& components, std::string* out) {
  const size_t start = out->size();
  PutU32(out, 0);  // size, patched below
  PutU32(out, static_cast<uint32_t>(PacketType::kData));
  PutI64(out, f.timestamp_us);
  PutU32(out, f.frame_number);
  PutU32(out, static_cast<uint32_t>(components.size()));
  for (ComponentType c : components) {
    const size_t cstart = out->size();
    PutU32(out, 0);
    PutU32(out, WireType(c));
    switch (c) {
      case ComponentType::k3d:
      case ComponentType::k3dRes: {
        const bool res = c == ComponentType::k3dRes;
        PutU32(out, static_cast<uint32_t>(f.points_mm.size()));
        PutU16(out, 0);
        PutU16(out, 0);
        for (size_t i = 0; i < f.points_mm.size(); ++i) {
          const auto& p = f.points_mm[i];
          const bool missing = !(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
          PutF32(out, missing ? kNaN : p[0]);
          PutF32(out, missing ? kNaN : p[1]);
          PutF32(out, missing ? kNaN : p[2]);
          if (res) PutF32(out, missing ? kNaN : (i < f.residuals_mm.size() ? f.residuals_mm[i] : 0.0));
        }
        break;
      }
      case ComponentType::k3dNoLabels:
      case ComponentType::k3dNoLabelsRes: {
        const bool res = c == ComponentType::k3dNoLabelsRes;
        PutU32(out, static_cast<uint32_t>(f.unlabeled_mm.size()));
        PutU16(out, 0);
        PutU16(out, 0);
        for (size_t i = 0; i < f.unlabeled_mm.size(); ++i) {
          const auto& p = f.unlabeled_mm[i];
          PutF32(out, p[0]);
          PutF32(out, p[1]);
          PutF32(out, p[2]);
          PutU32(out, i < f.unlabeled_ids.size() ? f.unlabeled_ids[i] : static_cast<uint32_t>(i + 1));
          if (res) PutF32(out, 0.0);
        }
        break;
      }
      case ComponentType::k6d:
      case ComponentType::k6dRes:
      case ComponentType::k6dEuler:
      case ComponentType::k6dEulerRes: {
        const bool res = c == ComponentType::k6dRes || c == ComponentType::k6dEulerRes;
        const bool euler = c == ComponentType::k6dEuler || c == ComponentType::k6dEulerRes;
        PutU32(out, static_cast<uint32_t>(f.bodies.size()));
        PutU16(out, 0);
        PutU16(out, 0);
        for (const BodyPose& b : f.bodies) {
          const bool ok = Tracked(b);
          for (int k = 0; k < 3; ++k) PutF32(out, ok ? b.position_mm[k] : kNaN);
          if (euler) {
            const auto e = EulerXyzDeg(b.rotation);
            for (int k = 0; k < 3; ++k) PutF32(out, ok ? e[k] : kNaN);
          } else {
            // column-major: R11 R21 R31 R12 ...
            for (int col = 0; col < 3; ++col)
              for (int row = 0; row < 3; ++row) PutF32(out, ok ? b.rotation[3 * row + col] : kNaN);
          }
          if (res) PutF32(out, ok ? b.residual_mm : kNaN);
        }
        break;
      }
      case ComponentType::kSkeleton:
      case ComponentType::kSkeletonGlobal:
        AppendSkeletons(f, c == ComponentType::kSkeletonGlobal, out);
        break;
    }
    SetU32(out, cstart, static_cast<uint32_t>(out->size() - cstart));
  }
  SetU32(out, start, static_cast<uint32_t>(out->size() - start));
}

std::string MakeDataPacket(const Frame& frame, const std::vector<ComponentType>& components) {
  std::string out;
  AppendDataPacket(frame, components, &out);
  return out;
}

std::string MakeDiscoveryResponse(const std::string& info, uint16_t base_port) {
  std::string out;
  PutU32(&out, static_cast<uint32_t>(kHeaderBytes + info.size() + 1 + 2));
  PutU32(&out, static_cast<uint32_t>(PacketType::kCommand));
  out += info;
  out += '\0';
  out += static_cast<char>(base_port >> 8);
  out += static_cast<char>(base_port & 0xff);
  return out;
}

bool ParseDiscoveryRequest(const char* data, size_t size, uint16_t* reply_port) {
  if (size != 10) return false;
  uint32_t len = 0, type = 0;
  std::memcpy(&len, data, 4);
  std::memcpy(&type, data + 4, 4);
  if (len != 10 || type != static_cast<uint32_t>(PacketType::kDiscover)) return false;
  *reply_port = static_cast<uint16_t>((static_cast<uint8_t>(data[8]) << 8) | static_cast<uint8_t>(data[9]));
  return *reply_port != 0;
}

bool ParametersXml(const Parameters& params, const std::vector<std::string>& sections, const ProtocolVersion& v,
                   std::string* xml, std::string* error) {
  bool general = false, three_d = false, six_d = false, skeleton = false;
  static const char* kAbsent[] = {"analog", "force", "image", "gazevector", "eyetracker", "calibration"};
  if (sections.empty()) {
    *error = "GetParameters: no parameter section given (General, 3D, 6D or All)";
    return false;
  }
  for (const std::string& s : sections) {
    if (s == "all") {
      general = three_d = six_d = skeleton = true;
    } else if (s == "skeleton" || s == "skeleton:global") {
      skeleton = true;
    } else if (s == "general") {
      general = true;
    } else if (s == "3d") {
      three_d = true;
    } else if (s == "6d") {
      six_d = true;
    } else if (std::find_if(std::begin(kAbsent), std::end(kAbsent), [&](const char* a) { return s == a; }) ==
               std::end(kAbsent)) {
      *error = "GetParameters: unknown parameter section " + s;
      return false;
    }
  }
  std::ostringstream x;
  const std::string root = "QTM_Parameters_Ver_" + std::to_string(v.major) + "." + std::to_string(v.minor);
  x << "<" << root << ">";
  if (general) GeneralXml(params, x);
  if (three_d) ThreeDXml(params, x);
  if (six_d) SixDXml(params, v, x);
  if (skeleton) SkeletonXml(params, x);
  x << "</" << root << ">";
  *xml = x.str();
  return true;
}

}  // namespace ptm::stream
