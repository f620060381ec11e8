// What the studio knows about one frame once it is processed: the raw inputs (centroids and
// encoder samples, so the take can be re-processed offline with a better calibration or body
// model), the reconstructed points, the labels, the estimated markers and the part poses.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace ptm::studio {

// Why a camera's data is or is not in a frame.
enum class CameraState : uint8_t {
  kUsed = 0,         // centroids and pose used
  kLate = 1,         // its image came after the late-frame bound: left out
  kNoImage = 2,      // the source delivered no image (camera stopped or errored)
  kPoseUnknown = 3,  // head angles unknown (driver fault, encoder gap): centroids not used
};

struct EncoderSampleRecord {
  int64_t timestamp_ns = 0;
  double pan_rad = 0.0, tilt_rad = 0.0;
};

struct CentroidRecord {
  double x_px = 0.0, y_px = 0.0;
  uint32_t flags = 0;  // extraction BlobFlag bits
};

struct CameraRecord {
  uint16_t camera = 0;
  CameraState state = CameraState::kUsed;
  double pan_rad = 0.0, tilt_rad = 0.0;  // at the exposure time (NaN if unknown)
  bool latched = false;  // the pose is the driver's position latch (not in the take file)
  std::vector<EncoderSampleRecord> encoder;  // samples received since the previous frame
  std::vector<CentroidRecord> centroids;
};

struct PointRecord {
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
  float rms_px = 0.0f;
  float rms_mm = 0.0f;  // the reprojection residual's size at the point's depth
  float quality = 0.0f;
  int32_t label = -1;  // marker index in the body model, -1 = unlabeled
  uint16_t num_views = 0;
  // Bit k set when rig camera k contributed a ray (k < 64; the reconstruction's observations).
  uint64_t camera_mask = 0;
};

struct EstimatedRecord {
  int32_t marker = -1;
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
};

struct PartRecord {
  bool found = false;
  float rms_mm = 0.0f;
  std::array<double, 9> rotation{};  // world_from_part, row-major
  std::array<double, 3> translation_mm{};
};

// One skeleton bone in one frame (the live skeleton stage; not in the take file: the take keeps
// the part poses it is solved from, `ptmocap skeleton TAKE` re-solves it offline).
struct SegmentRecord {
  bool valid = false;      // has a pose (its part found, or estimated)
  bool estimated = false;  // its part was missing: posed by the whole-skeleton fit
  std::array<double, 9> world_from_segment{};  // row-major
  std::array<double, 3> joint_mm{};            // the segment origin (proximal joint), world, mm
  std::array<double, 3> angles_rad{};          // relative to the parent segment (root: the lab frame)
};

struct FrameRecord {
  int64_t frame_index = 0;
  int64_t timestamp_ns = 0;  // mid-exposure
  uint32_t flags = 0;        // reconstruction FrameFlag bits
  std::vector<CameraRecord> cameras;
  std::vector<PointRecord> points;
  std::vector<EstimatedRecord> estimated;
  std::vector<PartRecord> parts;
  std::vector<SegmentRecord> segments;  // per skeleton bone (empty: no skeleton stage)
};

}  // namespace ptm::studio
