#include "ptm/skeleton/synthetic.h"

#include <random>
#include <string>

#include <Eigen/Geometry>

#include "ptm/label/scenes.h"

namespace ptm::skeleton {

label::BodyModel MakeBody15(uint64_t seed, std::vector<std::pair<std::string, HingeAxis>>* hinges) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct Seg {
    const char* name;
    int parent;  // index in this table
    Eigen::Vector3d joint;  // proximal joint at rest (world, mm); the root: its centre
    Eigen::Vector3d distal;  // distal end at rest
    bool hinge;
  };
  const std::vector<Seg> segs = {
      {"pelvis", -1, {0, 0, 1000}, {0, 0, 950}, false},
      {"trunk", 0, {0, 0, 1100}, {0, 0, 1500}, false},
      {"head", 1, {0, 0, 1500}, {0, 0, 1720}, false},
      {"lupperarm", 1, {0, 200, 1450}, {0, 200, 1150}, false},
      {"lforearm", 3, {0, 200, 1150}, {0, 200, 900}, true},
      {"lhand", 4, {0, 200, 900}, {0, 200, 780}, false},
      {"rupperarm", 1, {0, -200, 1450}, {0, -200, 1150}, false},
      {"rforearm", 6, {0, -200, 1150}, {0, -200, 900}, true},
      {"rhand", 7, {0, -200, 900}, {0, -200, 780}, false},
      {"lthigh", 0, {0, 90, 950}, {0, 90, 520}, false},
      {"lshank", 9, {0, 90, 520}, {0, 90, 90}, true},
      {"lfoot", 10, {0, 90, 90}, {160, 90, 30}, false},
      {"rthigh", 0, {0, -90, 950}, {0, -90, 520}, false},
      {"rshank", 12, {0, -90, 520}, {0, -90, 90}, true},
      {"rfoot", 13, {0, -90, 90}, {160, -90, 30}, false},
  };
  label::BodyModel m;
  std::vector<Eigen::Matrix3d> R(segs.size());
  std::vector<Eigen::Vector3d> t(segs.size());
  for (size_t s = 0; s < segs.size(); ++s) {
    label::PartModel p;
    p.name = segs[s].name;
    R[s] = label::RandomRotation(rng);
    const Eigen::Vector3d mid = 0.5 * (segs[s].joint + segs[s].distal);
    std::vector<Eigen::Vector3d> world;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d along = (k - 1.5) / 3.0 * 0.6 * (segs[s].distal - segs[s].joint);
      world.push_back(mid + along + Eigen::Vector3d(60 * u(rng), 60 * u(rng), 60 * u(rng)));
    }
    t[s] = Eigen::Vector3d::Zero();
    for (const auto& w : world) t[s] += w / 4.0;
    for (int k = 0; k < 4; ++k) {
      p.markers.push_back(m.num_markers());
      m.marker_names.push_back(std::string(segs[s].name) + "_" + std::to_string(k));
      p.local_mm.push_back(R[s].transpose() * (world[k] - t[s]));
    }
    p.tolerance_mm = 10;
    p.up_local = R[s].transpose() * Eigen::Vector3d::UnitZ();
    p.up_kappa = 5;
    m.parts.push_back(p);
  }
  for (size_t s = 1; s < segs.size(); ++s) {
    const int a = segs[s].parent, b = static_cast<int>(s);
    label::LinkModel lk;
    lk.part_a = a;
    lk.part_b = b;
    label::LinkJoint j;
    j.local_a = R[a].transpose() * (segs[s].joint - t[a]);
    j.local_b = R[b].transpose() * (segs[s].joint - t[b]);
    j.tolerance_mm = 10;
    j.sigma_mm = 1;
    lk.joints.push_back(j);
    const Eigen::Quaterniond q(Eigen::Matrix3d(R[a].transpose() * R[b]));
    lk.rel_rotation = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    lk.rel_kappa = 10;
    m.links.push_back(lk);
    if (segs[s].hinge && hinges) {
      HingeAxis h;
      h.axis_a = R[a].transpose() * Eigen::Vector3d::UnitY();
      h.axis_b = R[b].transpose() * Eigen::Vector3d::UnitY();
      h.ratio = 0;
      h.frames = 1000;
      hinges->emplace_back(segs[s].name, h);
    }
  }
  m.Check();
  return m;
}

std::vector<PartPose> PosesFromAngles(const Skeleton& sk, const Eigen::Vector3d& root_in_world,
                                      const std::vector<Eigen::Vector3d>& angles) {
  std::vector<PartPose> out(sk.num_parts);
  std::vector<Eigen::Matrix3d> seg(sk.num_bones());
  std::vector<Eigen::Vector3d> joint(sk.num_bones());
  for (int b = 0; b < sk.num_bones(); ++b) {
    const Bone& bone = sk.bones[b];
    const Eigen::Matrix3d rel = ComposeAngles(angles[b], bone.sequence);
    if (bone.parent < 0) {
      seg[b] = sk.world_from_lab * rel;
      joint[b] = root_in_world;
    } else {
      seg[b] = seg[bone.parent] * rel;
      joint[b] = joint[bone.parent] + seg[bone.parent] * bone.offset_in_parent_segment;
    }
    PartPose& p = out[bone.part];
    p.found = true;
    p.world_from_part.rotation = seg[b] * bone.part_from_segment.transpose();
    p.world_from_part.translation = joint[b] - p.world_from_part.rotation * bone.joint_in_part;
  }
  return out;
}

}  // namespace ptm::skeleton
