// What the studio publishes to stream clients: one labeled frame and the model that names it.
//
// Units and frames: positions in mm in the studio's world frame (Z up); rotations are
// world_from_body (x_world = R x_body + t), stored row-major here and sent column-major on the
// wire as QTM does. Missing markers and untracked bodies are NaN, never zeros.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ptm::stream {

// Pose of one rigid body (a part of the labeling element model) in one frame.
struct BodyPose {
  std::array<double, 3> position_mm{};                // world_from_body translation; NaN if untracked
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // world_from_body rotation, row-major
  double residual_mm = 0.0;                           // RMS fit residual; NaN if untracked
};

// Pose of one skeleton segment (a bone of ptm::skeleton) in the world frame; NaN if untracked.
struct SegmentPose {
  std::array<double, 3> position_mm{};                // the segment origin (its proximal joint)
  std::array<double, 4> rotation_xyzw{0, 0, 0, 1};    // world_from_segment as a unit quaternion
};

// One skeleton in one frame: a pose per segment, in SkeletonDefinition::segments order.
struct SkeletonPose {
  std::vector<SegmentPose> segments;
  std::vector<int> parents;                           // per segment: its parent's index, -1 for the root
};

// One frame as the studio's labeler produced it.
struct Frame {
  uint32_t frame_number = 0;                          // the studio's frame counter
  int64_t timestamp_us = 0;                           // the studio's capture timestamp, microseconds
  std::vector<std::array<double, 3>> points_mm;       // labeled markers in Parameters::labels order; NaN missing
  std::vector<double> residuals_mm;                   // per labeled marker; empty = all 0 (NaN where missing)
  std::vector<std::array<double, 3>> unlabeled_mm;    // markers the labeler could not name
  std::vector<uint32_t> unlabeled_ids;                // per unlabeled marker; empty = 1..n
  std::vector<BodyPose> bodies;                       // in Parameters::bodies order
  std::vector<SkeletonPose> skeletons;                // in Parameters::skeletons order (may be empty)
};

// A rigid body of the model as GetParameters 6D describes it.
struct BodyDefinition {
  std::string name;                                   // unique, e.g. "pelvis"
  std::vector<std::string> point_names;               // marker labels of the body's points
  std::vector<std::array<double, 3>> points_mm;       // the points in the body frame, mm
  uint32_t rgb_color = 0x00ff00;                      // 0xBBGGRR as QTM encodes colours
};

// A skeleton as GetParameters Skeleton describes it (QTM: segments nested under their parents).
struct SkeletonSegmentDefinition {
  std::string name;                                   // unique in the skeleton, e.g. "lshank"
  uint32_t id = 0;                                    // 1-based, as QTM numbers segments
  int parent = -1;                                    // index of the parent segment; -1 for the root
  std::array<double, 3> offset_mm{};                  // the segment origin in the parent's frame (rest pose)
};
struct SkeletonDefinition {
  std::string name;
  std::vector<SkeletonSegmentDefinition> segments;    // parents before children
};

// One (pan-tilt) camera as GetParameters General describes it; the pose changes as it moves.
struct CameraInfo {
  int id = 0;                                         // 1-based as in QTM
  std::string model = "ptmocap pan-tilt";             // free text
  std::array<double, 3> position_mm{};                // optical centre in the world, mm
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // world_from_cam, row-major
  double pan_rad = 0.0;                               // current pan angle
  double tilt_rad = 0.0;                              // current tilt angle
  int width = 0;                                      // sensor width, px
  int height = 0;                                     // sensor height, px
  double focal_px = 0.0;                              // focal length, px (alpha)
};

// The model and the capture settings the stream serves as XML.
struct Parameters {
  double frequency_hz = 0.0;                          // the studio's frame rate
  std::vector<std::string> labels;                    // labeled markers, in Frame::points_mm order
  std::vector<uint32_t> label_colors;                 // per label 0xBBGGRR; empty = default
  std::vector<std::pair<std::string, std::string>> bones;  // links of the labeling element model (label pairs)
  std::vector<BodyDefinition> bodies;                 // in Frame::bodies order
  std::vector<SkeletonDefinition> skeletons;          // in Frame::skeletons order
  std::vector<CameraInfo> cameras;                    // pan-tilt cameras, may be empty
  std::string calibration_time = "";                  // free text, e.g. "2026-12-12 10:00:00"
};

}  // namespace ptm::stream
