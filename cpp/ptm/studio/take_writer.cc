#include "ptm/studio/take_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>

namespace ptm::studio {

namespace {

const uint32_t* CrcTable() {
  static uint32_t table[256];
  static bool init = [] {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    return true;
  }();
  (void)init;
  return table;
}

template <typename T>
void Put(std::vector<uint8_t>* out, T v) {
  const size_t n = out->size();
  out->resize(n + sizeof(T));
  std::memcpy(out->data() + n, &v, sizeof(T));
}

}  // namespace

uint32_t Crc32(const uint8_t* data, size_t n, uint32_t crc) {
  const uint32_t* t = CrcTable();
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = t[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

std::string JsonQuote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}

void SerializeFrame(const FrameRecord& f, std::vector<uint8_t>* out) {
  out->clear();
  Put<int64_t>(out, f.frame_index);
  Put<int64_t>(out, f.timestamp_ns);
  Put<uint32_t>(out, f.flags);
  Put<uint16_t>(out, static_cast<uint16_t>(f.cameras.size()));
  for (const CameraRecord& c : f.cameras) {
    Put<uint16_t>(out, c.camera);
    Put<uint8_t>(out, static_cast<uint8_t>(c.state));
    Put<double>(out, c.pan_rad);
    Put<double>(out, c.tilt_rad);
    Put<uint32_t>(out, static_cast<uint32_t>(c.encoder.size()));
    for (const auto& e : c.encoder) {
      Put<int64_t>(out, e.timestamp_ns);
      Put<double>(out, e.pan_rad);
      Put<double>(out, e.tilt_rad);
    }
    Put<uint32_t>(out, static_cast<uint32_t>(c.centroids.size()));
    for (const auto& k : c.centroids) {
      Put<double>(out, k.x_px);
      Put<double>(out, k.y_px);
      Put<uint32_t>(out, k.flags);
    }
  }
  Put<uint32_t>(out, static_cast<uint32_t>(f.points.size()));
  for (const auto& p : f.points) {
    Put<double>(out, p.x_mm);
    Put<double>(out, p.y_mm);
    Put<double>(out, p.z_mm);
    Put<float>(out, p.rms_px);
    Put<float>(out, p.rms_mm);
    Put<float>(out, p.quality);
    Put<int32_t>(out, p.label);
    Put<uint16_t>(out, p.num_views);
  }
  Put<uint32_t>(out, static_cast<uint32_t>(f.estimated.size()));
  for (const auto& e : f.estimated) {
    Put<int32_t>(out, e.marker);
    Put<double>(out, e.x_mm);
    Put<double>(out, e.y_mm);
    Put<double>(out, e.z_mm);
  }
  Put<uint32_t>(out, static_cast<uint32_t>(f.parts.size()));
  for (const auto& p : f.parts) {
    Put<uint8_t>(out, p.found ? 1 : 0);
    Put<float>(out, p.rms_mm);
    for (double v : p.rotation) Put<double>(out, v);
    for (double v : p.translation_mm) Put<double>(out, v);
  }
}

TakeWriter::~TakeWriter() {
  std::string why;
  Close(&why);
}

bool TakeWriter::Open(const std::string& path, const TakeHeader& h, int flush_every,
                      std::string* why) {
  // O_EXCL: an existing take is never overwritten here (the caller decides about --force).
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) {
    *why = path + ": cannot create take file (" + std::strerror(errno) + ")";
    return false;
  }
  file_ = ::fdopen(fd, "wb");
  if (!file_) {
    ::close(fd);
    *why = path + ": fdopen failed";
    return false;
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
  path_ = path;
  flush_every_ = flush_every > 0 ? flush_every : 1;
  std::ostringstream js;
  js << "{\"format\":\"ptmocap-take\",\"version\":1,\"frame_rate_hz\":" << h.frame_rate_hz;
  auto list = [&](const char* key, const std::vector<std::string>& v) {
    js << ",\"" << key << "\":[";
    for (size_t i = 0; i < v.size(); ++i) js << (i ? "," : "") << JsonQuote(v[i]);
    js << "]";
  };
  list("camera_ids", h.camera_ids);
  list("marker_names", h.marker_names);
  list("part_names", h.part_names);
  js << ",\"metadata\":" << (h.metadata_json.empty() ? "{}" : h.metadata_json) << "}";
  const std::string header = js.str();
  const uint32_t n = static_cast<uint32_t>(header.size());
  if (std::fwrite("PTMTAKE1", 1, 8, file_) != 8 || std::fwrite(&n, 4, 1, file_) != 1 ||
      std::fwrite(header.data(), 1, n, file_) != n) {
    *why = path + ": write failed (" + std::strerror(errno) + ")";
    return false;
  }
  bytes_ = 12 + n;
  return Flush(why);
}

bool TakeWriter::Append(const FrameRecord& frame, std::string* why) {
  if (!file_) {
    *why = "take file is not open";
    return false;
  }
  SerializeFrame(frame, &scratch_);
  const uint32_t len = static_cast<uint32_t>(scratch_.size());
  const uint32_t crc = Crc32(scratch_.data(), scratch_.size());
  if (std::fwrite("FRM1", 1, 4, file_) != 4 || std::fwrite(&len, 4, 1, file_) != 1 ||
      std::fwrite(&crc, 4, 1, file_) != 1 ||
      std::fwrite(scratch_.data(), 1, len, file_) != len) {
    *why = path_ + ": write failed at frame " + std::to_string(frame.frame_index) + " (" +
           std::strerror(errno) + ")";
    return false;
  }
  bytes_ += 12 + len;
  ++frames_;
  if (frames_ % flush_every_ == 0) return Flush(why);
  return true;
}

bool TakeWriter::Flush(std::string* why) {
  if (!file_) return true;
  if (std::fflush(file_) != 0 || ::fdatasync(::fileno(file_)) != 0) {
    *why = path_ + ": flush failed (" + std::strerror(errno) + ")";
    return false;
  }
  flushed_ = frames_;
  return true;
}

bool TakeWriter::Close(std::string* why) {
  if (!file_) return true;
  const bool ok = Flush(why);
  std::fclose(file_);
  file_ = nullptr;
  return ok;
}

}  // namespace ptm::studio
